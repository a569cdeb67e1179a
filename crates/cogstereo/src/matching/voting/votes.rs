//! The votes: every pixel of the left window is the centre of a small sub-sample that finds its
//! own disparity along the row, checked left-right and made sub-pixel.
//!
//! The similarity is the paper's own "simple answer" of section 6: the six time-domain matrices as
//! one vector; with each matrix's mean removed, its cosine is a six-channel ZNCC of colour and
//! gradient. A parabola through the scores around the winner gives sub-pixel disparities.

use super::ballot::{centre, summarise, Ballot};
use alone::RowView;

mod alone;

/// Half-size of each pixel's sub-sample: 3 gives 7 x 7, small enough to keep the vote of a pixel
/// near a depth edge on its own side, large enough to be distinctive.
pub(crate) const SUPPORT_RADIUS: usize = 3;
/// Gradient magnitudes span about four times the range of the smoothed colours; this weight puts
/// the two kinds of matrix on one scale before they are pooled.
pub(crate) const GRADIENT_WEIGHT: f32 = 0.25;
/// A vote survives when matching its right pixel back lands within this many pixels.
pub(crate) const LR_TOLERANCE: usize = 1;
/// Votes with a six-channel ZNCC below this are too weak to count.
const MIN_SCORE: f32 = 0.3;
/// Pooled variance (grey levels squared per pixel) below which a sub-sample is textureless.
const MIN_VARIANCE: f32 = 4.0;

/// How each pixel votes (see [`vote`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VoteParams {
    /// Half-size of the sub-samples.
    pub support_radius: usize,
    /// Weight of the three gradient matrices against the colours.
    pub gradient_weight: f32,
    /// Largest left-right disagreement a surviving vote may have.
    pub lr_tolerance: usize,
    /// Weakest score that votes.
    pub min_score: f32,
    /// Pooled variance per pixel below which a sub-sample is textureless.
    pub min_variance: f32,
    /// Fill pixels without a surviving vote from their row neighbours ([`fill_row`]).
    pub fill: bool,
}

impl VoteParams {
    /// The weight of each matrix: 1 for the colours, `gradient_weight` for the gradients.
    pub(crate) fn weights(&self) -> [f32; MATRICES] {
        let gw = self.gradient_weight;
        [1.0, 1.0, 1.0, gw, gw, gw]
    }
}

/// The six time-domain matrices of the left and of the right image, `width` x `height` each:
/// what the pixels vote on.
#[derive(Clone, Copy)]
pub(crate) struct Matrices<'a> {
    pub left: [&'a [f32]; MATRICES],
    pub right: [&'a [f32]; MATRICES],
    pub width: usize,
    pub height: usize,
}

impl Default for VoteParams {
    fn default() -> Self {
        Self {
            support_radius: SUPPORT_RADIUS,
            gradient_weight: GRADIENT_WEIGHT,
            lr_tolerance: LR_TOLERANCE,
            min_score: MIN_SCORE,
            min_variance: MIN_VARIANCE,
            fill: true,
        }
    }
}

/// Marks a disparity without a score: a sub-sample leaving the image, or a textureless one.
const NO_SCORE: f32 = f32::NEG_INFINITY;
/// Marks "no disparity" in the per-pixel arg-max rows.
const NO_DISPARITY: u32 = u32::MAX;
/// Subtracted from the smoothed colours before any product. The ZNCC is the same for any constant
/// shift of a channel, and values around 0 lose fewer bits to f32 rounding in the sums of products
/// than values around 128 (the gradient channels are small already).
const COLOUR_CENTRE: f32 = 128.0;
/// The colour channels of the six matrices come first: R0, G0, B0, then R1, G1, B1.
const COLOUR_MATRICES: usize = 3;
/// The six time-domain matrices.
const MATRICES: usize = 6;

/// Where the scores of one window live: left pixels `lo..hi` of rows `ylo..yhi` (every pixel whose
/// vote or left-right check the window needs), their sub-samples, and the right pixels they see.
#[derive(Debug, Clone, Copy)]
struct Span {
    /// Sub-sample side `k = 2r + 1` and its pixel count `n = k^2`.
    k: usize,
    n: f32,
    /// Disparities `0..nd`.
    nd: usize,
    lo: usize,
    hi: usize,
    ylo: usize,
    yhi: usize,
    /// Scored left pixels per row, `hi - lo`.
    cols: usize,
    /// Left columns read: `lx0 .. lx0 + lw` (`lo - r .. hi + r`).
    lx0: usize,
    lw: usize,
    /// Right columns read: `rx0 .. rx0 + rw`, from the leftmost any left column sees.
    rx0: usize,
    rw: usize,
    /// Right pixels with a sub-sample inside the image: `rp0 .. hi`.
    rp0: usize,
    /// First right pixel whose left-right check may be asked for: `lo - max_d`, clamped at 0.
    back0: usize,
    /// A row of scores per disparity holds `pad` [`NO_SCORE`]s, the `cols` scores, then `pad +
    /// LANES` more: a read at any disparity for any pixel near the row needs no bounds logic.
    pad: usize,
    stride: usize,
}

impl Span {
    fn new(width: usize, height: usize, win: crate::Rect, max_d: usize, r: usize) -> Option<Self> {
        let lo = win.x.saturating_sub(max_d).max(r);
        let hi = (win.right() + max_d).min(width.saturating_sub(r));
        let ylo = win.y.max(r);
        let yhi = win.bottom().min(height.saturating_sub(r));
        if lo >= hi || ylo >= yhi {
            return None;
        }
        let k = 2 * r + 1;
        let rx0 = (lo - r).saturating_sub(max_d);
        Some(Self {
            k,
            n: (k * k) as f32,
            nd: max_d + 1,
            lo,
            hi,
            ylo,
            yhi,
            cols: hi - lo,
            lx0: lo - r,
            lw: hi - lo + 2 * r,
            rx0,
            rw: hi + r - rx0,
            rp0: rx0 + r,
            back0: lo.saturating_sub(max_d),
            pad: max_d + 1,
            stride: hi - lo + 2 * (max_d + 1) + LANES,
        })
    }

    /// Right pixels with a sub-sample inside the image.
    fn right_count(&self) -> usize {
        self.hi - self.rp0
    }

    /// The first left pixel (index from `lo`) whose right partner at disparity `d` has its
    /// sub-sample inside the image.
    fn first_scored(&self, d: usize) -> usize {
        (d + self.rp0).saturating_sub(self.lo).min(self.cols)
    }
}

/// The working rows of one vote, kept per thread and reused: a vote runs once per window, and a
/// wide window needs a few megabytes.
#[derive(Default)]
struct Scratch {
    /// The last `k` rows of the six weighted matrices, `[row % k][matrix][column]`.
    left_rows: Vec<f32>,
    right_rows: Vec<f32>,
    /// Per disparity, the last `k` rows of six-channel products boxed along the row,
    /// `[d][row % k][left pixel - lo]`.
    products: Vec<f32>,
    /// One row of six-channel products over the left columns.
    product_row: Vec<f32>,
    /// Sub-sample statistics of the current row: left means `[matrix][pixel - lo]`, right sums
    /// `[matrix][pixel - rp0]`, and each side's `1 / sqrt(pooled variance)` (0: textureless).
    left_mean: Vec<f32>,
    left_inv: Vec<f32>,
    right_sum: Vec<f32>,
    right_inv: Vec<f32>,
    column: Vec<f32>,
    column_sq: Vec<f32>,
    /// The scores of the current row, `[d][pixel - lo]`.
    scores: Vec<f32>,
    boxed: Vec<f32>,
    /// Per left pixel its best score and disparity; per right pixel its best left partner.
    left_best: Vec<f32>,
    left_arg: Vec<u32>,
    right_arg: Vec<u32>,
    row_votes: Vec<Option<f64>>,
    fill: Vec<Option<f64>>,
    /// The ring slot of each row of the current sub-samples, top to bottom.
    slots: Vec<usize>,
    /// Per disparity, the pixels scored ([`VoteInput::scored`]).
    ranges: Vec<std::ops::Range<usize>>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Clears `v` and fills it with `len` copies of `value`, keeping its allocation.
fn reset<T: Clone>(v: &mut Vec<T>, len: usize, value: T) {
    v.clear();
    v.resize(len, value);
}

/// Sub-sample sides up to this sum their rows in registers ([`sum_rows`]); larger ones (a support
/// radius above 7) add row after row in memory.
const MAX_SIDE: usize = 15;

/// `out[j] = row(0)[j] + row(1)[j] + .. + row(k - 1)[j]`, added in that order: [`LANES`] pixels
/// at a time in registers, one store per output instead of one per term. The sides of the default
/// and of the ablations' sub-samples have their own copy, whose loop over the rows is unrolled.
#[inline(always)]
fn sum_rows<'a>(k: usize, row: impl Fn(usize) -> &'a [f32], out: &mut [f32]) {
    match k {
        5 => sum_fixed_rows::<5>(row, out),
        7 => sum_fixed_rows::<7>(row, out),
        11 => sum_fixed_rows::<11>(row, out),
        _ => sum_any_rows(k, row, out),
    }
}

/// [`sum_rows`] of `K` rows.
#[inline(always)]
fn sum_fixed_rows<'a, const K: usize>(row: impl Fn(usize) -> &'a [f32], out: &mut [f32]) {
    let n = out.len();
    let rows: [&[f32]; K] = std::array::from_fn(|t| &row(t)[..n]);
    lanes_of_rows(&rows, out);
}

/// [`sum_rows`] of any number of rows.
#[inline(always)]
fn sum_any_rows<'a>(k: usize, row: impl Fn(usize) -> &'a [f32], out: &mut [f32]) {
    let n = out.len();
    if k > MAX_SIDE {
        out.copy_from_slice(&row(0)[..n]);
        for t in 1..k {
            for (o, v) in out.iter_mut().zip(&row(t)[..n]) {
                *o += v;
            }
        }
        return;
    }
    let mut rows: [&[f32]; MAX_SIDE] = [&[]; MAX_SIDE];
    for (t, r) in rows.iter_mut().take(k).enumerate() {
        *r = &row(t)[..n];
    }
    lanes_of_rows(&rows[..k], out);
}

/// `out[j] = rows[0][j] + rows[1][j] + ..`, in that order, [`LANES`] at a time (every row as long
/// as `out`).
#[inline(always)]
fn lanes_of_rows(rows: &[&[f32]], out: &mut [f32]) {
    let n = out.len();
    let mut chunks = out.chunks_exact_mut(LANES);
    for (c, o) in chunks.by_ref().enumerate() {
        let j = c * LANES;
        let mut acc = [0.0f32; LANES];
        acc.copy_from_slice(&rows[0][j..j + LANES]);
        for r in &rows[1..] {
            for (a, v) in acc.iter_mut().zip(&r[j..j + LANES]) {
                *a += v;
            }
        }
        o.copy_from_slice(&acc);
    }
    let tail = chunks.into_remainder();
    let j0 = n - tail.len();
    for (i, o) in tail.iter_mut().enumerate() {
        let mut acc = rows[0][j0 + i];
        for r in &rows[1..] {
            acc += r[j0 + i];
        }
        *o = acc;
    }
}

/// `out[j] = src[j] + src[j + 1] + .. + src[j + k - 1]`, added in that order.
#[inline(always)]
fn box_along_row(src: &[f32], k: usize, out: &mut [f32]) {
    let n = out.len();
    sum_rows(k, |t| &src[t..t + n], out);
}

/// Lanes of the arg-max over disparities: pixels handled side by side in registers (AVX2's 8).
const LANES: usize = 8;

/// For each of [`LANES`] pixels `i`, the best score over `d` of `scores[d * step + base + i]` and
/// the first `d` that reaches it; [`NO_DISPARITY`] where every score is [`NO_SCORE`]. The pixels'
/// running maxima stay in registers: written with `if` on memory, the compiler emits masked
/// stores, which are slow.
#[inline(always)]
fn lanes_argmax(scores: &[f32], step: usize, nd: usize, base: usize) -> ([f32; LANES], [u32; LANES]) {
    let mut best = [NO_SCORE; LANES];
    let mut arg = [NO_DISPARITY; LANES];
    for d in 0..nd {
        let o = d * step + base;
        let v = &scores[o..o + LANES];
        for i in 0..LANES {
            let better = v[i] > best[i];
            best[i] = if better { v[i] } else { best[i] };
            arg[i] = if better { d as u32 } else { arg[i] };
        }
    }
    (best, arg)
}

/// Row `y`, columns `x0 .. x0 + len` of the six matrices, weighted and centred, into `slot`.
#[inline(always)]
fn load_row(mats: &[&[f32]; MATRICES], width: usize, y: usize, x0: usize, weights: &[f32; MATRICES], slot: &mut [f32]) {
    let len = slot.len() / MATRICES;
    for (c, dst) in slot.chunks_exact_mut(len).enumerate() {
        let centre = if c < COLOUR_MATRICES { COLOUR_CENTRE } else { 0.0 };
        let src = &mats[c][y * width + x0..y * width + x0 + len];
        for (d, s) in dst.iter_mut().zip(src) {
            *d = s * weights[c] - centre;
        }
    }
}

/// One row's six-channel products `sum_c L_c(x) R_c(x - d)` at disparity `d`, boxed along the row:
/// `out[j]`, for `j` in `cols` (within `sp.first_scored(d)..sp.cols`), sums left columns
/// `lo + j - r ..= lo + j + r`.
#[inline(always)]
fn boxed_products(
    sp: &Span,
    d: usize,
    cols: std::ops::Range<usize>,
    left: &[f32],
    right: &[f32],
    row: &mut [f32],
    out: &mut [f32],
) {
    let first = cols.start;
    if first >= cols.end {
        return;
    }
    // Left column index i (image column lx0 + i) meets right image column lx0 + i - d.
    let len = cols.end - first + sp.k - 1;
    let rs = sp.lx0 + first - d - sp.rx0;
    let l = |c: usize| &left[c * sp.lw + first..c * sp.lw + first + len];
    let r = |c: usize| &right[c * sp.rw + rs..c * sp.rw + rs + len];
    let (l0, l1, l2, l3, l4, l5) = (l(0), l(1), l(2), l(3), l(4), l(5));
    let (r0, r1, r2, r3, r4, r5) = (r(0), r(1), r(2), r(3), r(4), r(5));
    let row = &mut row[..len];
    for i in 0..len {
        row[i] = l0[i] * r0[i] + l1[i] * r1[i] + l2[i] * r2[i] + l3[i] * r3[i] + l4[i] * r4[i] + l5[i] * r5[i];
    }
    box_along_row(row, sp.k, &mut out[cols]);
}

/// The sub-sample statistics of one row from a ring of `k` rows of `len` columns (`top`: the slot
/// of the top row), for the `count` pixels whose sub-sample fits: per matrix the sum (divided by
/// `n` when `as_mean`), and `1 / sqrt(pooled variance)`, 0 when the variance is at most
/// `min_var` per pixel.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sub_sample_stats(
    sp: &Span,
    rows: &[f32],
    top: usize,
    count: usize,
    as_mean: bool,
    min_var: f32,
    scratch: (&mut Vec<f32>, &mut Vec<f32>),
    sums: &mut [f32],
    inv: &mut [f32],
) {
    let k = sp.k;
    let len = rows.len() / (k * MATRICES);
    let (column, column_sq) = scratch;
    reset(column, len, 0.0);
    reset(column_sq, len, 0.0);
    let var = &mut inv[..count];
    var.fill(0.0);
    for c in 0..MATRICES {
        let at = |t: usize| &rows[(((top + t) % k) * MATRICES + c) * len..][..len];
        for ((o, q), v) in column.iter_mut().zip(column_sq.iter_mut()).zip(at(0)) {
            *o = *v;
            *q = v * v;
        }
        for t in 1..k {
            for ((o, q), v) in column.iter_mut().zip(column_sq.iter_mut()).zip(at(t)) {
                *o += v;
                *q += v * v;
            }
        }
        let s = &mut sums[c * count..(c + 1) * count];
        box_along_row(column, k, s);
        // The column sums are boxed: their buffer takes the boxed squares.
        box_along_row(column_sq, k, &mut column[..count]);
        for ((v, q), s) in var.iter_mut().zip(&column[..count]).zip(s.iter_mut()) {
            *v += q - *s * *s / sp.n;
            if as_mean {
                *s /= sp.n;
            }
        }
    }
    let floor = min_var * sp.n;
    for v in var.iter_mut() {
        *v = if *v > floor { 1.0 / v.sqrt() } else { 0.0 };
    }
}

/// The six-channel ZNCC of one row at disparity `d` (see [`vote`]) for the pixels `cols` (within
/// `sp.first_scored(d)..sp.cols`); textureless ones get [`NO_SCORE`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_scores(
    sp: &Span,
    d: usize,
    cols: std::ops::Range<usize>,
    boxed: &[f32],
    left_mean: &[f32],
    left_inv: &[f32],
    right_sum: &[f32],
    right_inv: &[f32],
    out: &mut [f32],
) {
    let (n, first) = (sp.cols, cols.start);
    let len = cols.end - first;
    // Left pixel lo + j sees right pixel lo + j - d, at index lo + j - d - rp0.
    let rs = (sp.lo + first - d).saturating_sub(sp.rp0);
    let rn = sp.right_count();
    let lm = |c: usize| &left_mean[c * n + first..c * n + cols.end];
    let rm = |c: usize| &right_sum[c * rn + rs..c * rn + rs + len];
    let (l0, l1, l2, l3, l4, l5) = (lm(0), lm(1), lm(2), lm(3), lm(4), lm(5));
    let (r0, r1, r2, r3, r4, r5) = (rm(0), rm(1), rm(2), rm(3), rm(4), rm(5));
    let (li, ri, b) = (&left_inv[cols.clone()], &right_inv[rs..rs + len], &boxed[cols.clone()]);
    let out = &mut out[cols];
    for j in 0..len {
        let cross =
            b[j] - l0[j] * r0[j] - l1[j] * r1[j] - l2[j] * r2[j] - l3[j] * r3[j] - l4[j] * r4[j] - l5[j] * r5[j];
        let g = li[j] * ri[j];
        out[j] = if g > 0.0 { cross * g } else { NO_SCORE };
    }
}

/// Votes of every pixel of the left window `win` over disparities `0..=max_d`.
///
/// `left` and `right` are the six time-domain matrices of each image (`width` x `height`).
/// Returns `None` when no vote survives.
///
/// The score of left pixel (x, y) at disparity d is the ZNCC of the six matrices (colours weight
/// 1, gradients `gradient_weight`) over the `(2r+1)^2` sub-samples around (x, y) and (x - d, y):
/// `(sum LR - sum_c sum L_c sum R_c / n) / sqrt(var L var R)`, with each side's variance pooled
/// over the six matrices and at least `min_variance` per pixel. A pixel votes for its best d when
/// that score reaches `min_score` and the right pixel's own best partner lies within
/// `lr_tolerance`; a parabola through the neighbouring scores makes the vote sub-pixel.
///
/// It runs one image row at a time: per disparity, the last `2r + 1` rows of products boxed along
/// the row stay in a ring, so each product is taken once, and every sum has a fixed order (no
/// running sums), so a pixel's score does not depend on the window it is computed for.
///
/// Only the scores a window's answer can depend on are taken: at disparity `d`, the left pixels
/// that the right partners of the window's pixels (and of those within [`MARGIN`] of it) see in
/// the left-right check. A pixel farther out votes only when the filling reaches it (no vote from
/// the window's first or last pixel of a row through the margin), its missing scores then taken
/// one by one in the same order of sums: the ballot is the one of scoring every pixel.
pub(crate) fn vote(m: Matrices<'_>, win: crate::Rect, max_d: usize, cfg: &VoteParams) -> Option<Ballot> {
    vote_with(m, win, max_d, cfg, false)
}

/// [`vote`] scoring every pixel of the span at every disparity: what the skipped scores would
/// have been, for the tests.
#[cfg(test)]
pub(crate) fn vote_every_score(m: Matrices<'_>, win: crate::Rect, max_d: usize, cfg: &VoteParams) -> Option<Ballot> {
    vote_with(m, win, max_d, cfg, true)
}

fn vote_with(m: Matrices<'_>, win: crate::Rect, max_d: usize, cfg: &VoteParams, every: bool) -> Option<Ballot> {
    let sp = Span::new(m.width, m.height, win, max_d, cfg.support_radius)?;
    let input = VoteInput {
        left: m.left,
        right: m.right,
        width: m.width,
        win,
        max_d,
        cfg,
        every,
    };
    SCRATCH.with(|scratch| vote_rows(&mut scratch.borrow_mut(), &sp, &input))
}

/// The arguments of [`vote`] that the row loop reads.
struct VoteInput<'a> {
    left: [&'a [f32]; MATRICES],
    right: [&'a [f32]; MATRICES],
    width: usize,
    win: crate::Rect,
    max_d: usize,
    cfg: &'a VoteParams,
    /// Score every pixel of the span at every disparity.
    every: bool,
}

/// Pixels on each side of the window scored like its own (every disparity, from the rows'
/// arg-max): the filling most often stops within them, and each pixel beyond costs its missing
/// scores one by one.
const MARGIN: usize = 2 * LANES;

impl VoteInput<'_> {
    /// The window's columns widened by [`MARGIN`] on each side.
    fn widened(&self) -> std::ops::Range<usize> {
        self.win.x.saturating_sub(MARGIN)..self.win.right() + MARGIN
    }

    /// The pixels (index from `sp.lo`) scored at disparity `d`: those whose right partner at `d`
    /// is the right partner of a pixel of the widened window at some disparity
    /// ([`Self::checked_right`]), and whose partner's sub-sample lies inside the image.
    fn scored(&self, sp: &Span, d: usize) -> std::ops::Range<usize> {
        let first = sp.first_scored(d);
        if self.every {
            return first..sp.cols;
        }
        let right = self.checked_right(sp);
        let lo = (right.start + d).saturating_sub(sp.lo).max(first);
        let hi = (right.end + d).saturating_sub(sp.lo).min(sp.cols);
        lo..hi.max(lo)
    }

    /// Right pixels whose best left partner the scored pixels give exactly: those of the widened
    /// window's pixels at every disparity.
    fn checked_right(&self, sp: &Span) -> std::ops::Range<usize> {
        if self.every {
            return sp.back0..sp.hi;
        }
        let w = self.widened();
        w.start.saturating_sub(self.max_d)..w.end
    }
}

crate::avx2_dispatch! {
    /// The row loop of [`vote`], compiled for AVX2 where the CPU has it.
    fn vote_rows(s: &mut Scratch, sp: &Span, input: &VoteInput) -> Option<Ballot> {
        vote_in(s, sp, input)
    }
}

#[inline(always)]
fn vote_in(s: &mut Scratch, sp: &Span, input: &VoteInput) -> Option<Ballot> {
    let VoteInput {
        left,
        right,
        width,
        win,
        cfg,
        ..
    } = *input;
    let (k, nd, cols) = (sp.k, sp.nd, sp.cols);
    let r = k / 2;
    let weights = cfg.weights();
    let rn = sp.right_count();
    let backs = sp.hi - sp.back0;
    reset(&mut s.left_rows, k * MATRICES * sp.lw, 0.0);
    reset(&mut s.right_rows, k * MATRICES * sp.rw, 0.0);
    reset(&mut s.products, nd * k * cols, 0.0);
    reset(&mut s.product_row, sp.lw, 0.0);
    reset(&mut s.left_mean, MATRICES * cols, 0.0);
    reset(&mut s.left_inv, cols, 0.0);
    reset(&mut s.right_sum, MATRICES * rn, 0.0);
    reset(&mut s.right_inv, rn, 0.0);
    reset(&mut s.scores, nd * sp.stride, NO_SCORE);
    reset(&mut s.boxed, cols, 0.0);
    s.ranges.clear();
    s.ranges.extend((0..nd).map(|d| input.scored(sp, d)));

    let total = win.area();
    let mut votes = Vec::with_capacity(total);
    let centre = centre(win);
    let mut centre_votes = Vec::with_capacity(centre.area());
    let (ca, cb) = (
        centre.x.max(sp.lo) - sp.lo,
        centre.right().min(sp.hi).saturating_sub(sp.lo),
    );
    let mut survived = 0usize;
    let (a, b) = (win.x.max(sp.lo) - sp.lo, win.right().min(sp.hi).saturating_sub(sp.lo));
    // Pixels whose vote is taken from the rows' arg-max: every one with all scores taken, else the
    // window's; the others vote only when the filling needs them.
    let (va, vb) = if input.every {
        (0, cols)
    } else {
        let w = input.widened();
        let va = w.start.max(sp.lo) - sp.lo;
        (va.min(cols), w.end.saturating_sub(sp.lo).min(cols).max(va.min(cols)))
    };
    for y in sp.ylo..sp.yhi {
        // New rows enter the rings: all 2r + 1 at the first row, then the one below.
        let first_new = if y == sp.ylo { y - r } else { y + r };
        for yn in first_new..=y + r {
            let slot = yn % k;
            let lslot = &mut s.left_rows[slot * MATRICES * sp.lw..(slot + 1) * MATRICES * sp.lw];
            load_row(&left, width, yn, sp.lx0, &weights, lslot);
            let rslot = &mut s.right_rows[slot * MATRICES * sp.rw..(slot + 1) * MATRICES * sp.rw];
            load_row(&right, width, yn, sp.rx0, &weights, rslot);
            let lslot = &s.left_rows[slot * MATRICES * sp.lw..(slot + 1) * MATRICES * sp.lw];
            let rslot = &s.right_rows[slot * MATRICES * sp.rw..(slot + 1) * MATRICES * sp.rw];
            for d in 0..nd {
                let out = &mut s.products[(d * k + slot) * cols..(d * k + slot + 1) * cols];
                boxed_products(sp, d, s.ranges[d].clone(), lslot, rslot, &mut s.product_row, out);
            }
        }
        let top = (y - r) % k;
        let cs = (&mut s.column, &mut s.column_sq);
        sub_sample_stats(
            sp,
            &s.left_rows,
            top,
            cols,
            true,
            cfg.min_variance,
            cs,
            &mut s.left_mean,
            &mut s.left_inv,
        );
        let cs = (&mut s.column, &mut s.column_sq);
        sub_sample_stats(
            sp,
            &s.right_rows,
            top,
            rn,
            false,
            cfg.min_variance,
            cs,
            &mut s.right_sum,
            &mut s.right_inv,
        );
        // The ring slot of each of the 2r + 1 rows around y, top to bottom.
        s.slots.clear();
        s.slots.extend((0..k).map(|t| (top + t) % k));
        for d in 0..nd {
            let range = s.ranges[d].clone();
            if range.is_empty() {
                continue;
            }
            let ring = &s.products[d * k * cols..(d + 1) * k * cols];
            let slots = &s.slots;
            sum_rows(
                k,
                |t| &ring[slots[t] * cols + range.start..slots[t] * cols + range.end],
                &mut s.boxed[range.clone()],
            );
            let o = d * sp.stride + sp.pad;
            let out = &mut s.scores[o..o + cols];
            row_scores(
                sp,
                d,
                range,
                &s.boxed,
                &s.left_mean,
                &s.left_inv,
                &s.right_sum,
                &s.right_inv,
                out,
            );
        }

        // Best disparity of each left pixel (the first of equal scores).
        reset(&mut s.left_best, cols.div_ceil(LANES) * LANES, NO_SCORE);
        reset(&mut s.left_arg, cols.div_ceil(LANES) * LANES, NO_DISPARITY);
        for j0 in (va / LANES * LANES..vb).step_by(LANES) {
            let (best, arg) = lanes_argmax(&s.scores, sp.stride, nd, sp.pad + j0);
            s.left_best[j0..j0 + LANES].copy_from_slice(&best);
            s.left_arg[j0..j0 + LANES].copy_from_slice(&arg);
        }
        // Right-to-left: the best left partner of right pixel xr is the d maximising the score of
        // left pixel xr + d at disparity d; outside lo..hi the padding's NO_SCORE never wins.
        reset(&mut s.right_arg, backs.div_ceil(LANES) * LANES, NO_DISPARITY);
        let checked = input.checked_right(sp);
        let (qa, qb) = (
            checked.start.max(sp.back0) - sp.back0,
            checked.end.min(sp.hi).saturating_sub(sp.back0),
        );
        for q0 in (qa / LANES * LANES..qb).step_by(LANES) {
            let (_, arg) = lanes_argmax(&s.scores, sp.stride + 1, nd, sp.pad + sp.back0 + q0 - sp.lo);
            s.right_arg[q0..q0 + LANES].copy_from_slice(&arg);
        }
        // The votes of the pixels va..vb.
        reset(&mut s.row_votes, cols, None);
        for j in va..vb {
            let d = s.left_arg[j];
            if d == NO_DISPARITY || s.left_best[j] < cfg.min_score {
                continue;
            }
            let d = d as usize;
            let back = s.right_arg[sp.lo + j - d - sp.back0];
            if back == NO_DISPARITY || (back as usize).abs_diff(d) > cfg.lr_tolerance {
                continue;
            }
            let at = |dd: usize| f64::from(s.scores[dd * sp.stride + sp.pad + j]);
            let offset = if d == 0 || d + 1 >= nd {
                0.0
            } else {
                parabola3(at(d - 1), at(d), at(d + 1))
            };
            s.row_votes[j] = Some(d as f64 + offset);
        }
        if a < b {
            survived += s.row_votes[a..b].iter().filter(|v| v.is_some()).count();
        }
        if cfg.fill {
            if !input.every && a < b {
                // The window's first (last) pixels without a vote take the nearest vote to the
                // left (right) of the window: only that one is needed.
                // Beside the window, the pixels va..vb have voted already.
                let view = RowView { sp, input, s };
                let mut found = [None, None];
                if s.row_votes[va..=a].iter().all(Option::is_none) {
                    found[0] = (0..va).rev().find_map(|j| view.vote(j).map(|v| (j, v)));
                }
                if s.row_votes[b - 1..vb].iter().all(Option::is_none) {
                    found[1] = (vb..cols).find_map(|j| view.vote(j).map(|v| (j, v)));
                }
                for (j, v) in found.into_iter().flatten() {
                    s.row_votes[j] = Some(v);
                }
            }
            fill_row(&mut s.row_votes, &mut s.fill);
        }
        if a < b {
            votes.extend(s.row_votes[a..b].iter().flatten());
        }
        if ca < cb && (centre.y..centre.bottom()).contains(&y) {
            centre_votes.extend(s.row_votes[ca..cb].iter().flatten());
        }
    }
    centre_votes.sort_unstable_by(f64::total_cmp);
    summarise(votes, centre_votes, survived, [total, centre.area()])
}

/// Fills the pixels of a row whose vote did not survive with the smaller of their nearest surviving
/// neighbours' votes: a pixel that fails the left-right check is most often occluded, and occluded
/// pixels belong to the background (the farther, smaller disparity).
pub(crate) fn fill_row(row: &mut [Option<f64>], left: &mut Vec<Option<f64>>) {
    let n = row.len();
    reset(left, n, None);
    let mut last = None;
    for i in 0..n {
        if row[i].is_some() {
            last = row[i];
        }
        left[i] = last;
    }
    let mut next = None;
    for i in (0..n).rev() {
        if row[i].is_some() {
            next = row[i];
            continue;
        }
        row[i] = match (left[i], next) {
            (Some(a), Some(b)) => Some(f64::min(a, b)),
            (a, b) => a.or(b),
        };
    }
}

/// Sub-pixel offset of the peak at `d` from a parabola through its neighbours, in [-0.5, 0.5].
#[cfg(test)]
pub(crate) fn parabola(s: &[f32], d: usize) -> f64 {
    if d == 0 || d + 1 >= s.len() {
        return 0.0;
    }
    parabola3(f64::from(s[d - 1]), f64::from(s[d]), f64::from(s[d + 1]))
}

/// The vertex offset of the parabola through (-1, a), (0, b), (1, c), in [-0.5, 0.5]; 0 when a
/// neighbour has no score or the three points are not a peak.
pub(crate) fn parabola3(a: f64, b: f64, c: f64) -> f64 {
    if !(a.is_finite() && c.is_finite()) {
        return 0.0;
    }
    let denom = a - 2.0 * b + c;
    if denom >= 0.0 {
        return 0.0;
    }
    (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
}

#[cfg(test)]
mod tests;
