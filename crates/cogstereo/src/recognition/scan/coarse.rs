//! The cheap stage of a window scan ([`super::ScanMethod::Windows`]): every window of every
//! size (each taught size times each scale, taught and turned aspect), stepping by
//! 1/`stride_div` of its shorter side, gets the coarse part of the default descriptor from
//! summed-area tables: per cell of the layout grid, the normalised mean of each smoothed channel
//! (one for a grey image, three for a colour one: a red buoy on blue water is only seen per
//! channel), their normalised std and the normalised mean of the grey gradient magnitude (the
//! time-domain statistics of Eq. 7-8, O(1) per cell). Each node's own coarse values are read
//! from its layout centre ([`coarse_cells`]), so nothing new is stored. Windows are ranked by
//! their distance to the nearest node. Each entity scans on its own, at each of its sizes.

use super::{Near, ScanConfig, Window, MIN_WINDOW};
use crate::cognition::Cognizer;
use crate::features::layout::{coarse_cells, STD_EPS};
use crate::features::spatial::{smooth, sobel_magnitude};
use crate::image::{ColorImage, QuarterTurn, CHANNELS};
use crate::{Extent, Rect};
use rayon::prelude::*;

/// Weights of the coarse values (each channel's mean, the std, the gradient mean), as the layout
/// weighs them against each other (mean 1, std 0.5; gradients a quarter per channel, here one
/// grey gradient).
pub(super) const COARSE_WEIGHTS: [f64; 3] = [1.0, 0.5, 0.5];
/// Nodes of one entity compared in the cheap stage: the most spread-out ones (farthest-point
/// order), since the nodes of one box's session lie close together.
const COARSE_PROTOTYPES: usize = 2;
/// The cheap stage keeps this many windows per candidate before near-duplicates are suppressed.
pub(super) const KEEP_PER_CANDIDATE: usize = 12;
/// Candidates overlapping a better one by more than this IoU are near-duplicates.
pub(super) const CANDIDATE_IOU: f64 = 0.5;
/// The cheap stage asks for the corners of the window this many steps ahead of the one it
/// computes (see [`Tables::prefetch`]).
const PREFETCH_AHEAD: usize = 4;
/// (turn, prototype) pairs whose distances to a window are computed side by side: one AVX2
/// register of f64.
const PAIR_LANES: usize = 4;

/// Summed-area tables of the cheap stage: for each of `C` smoothed channels (Eq. 2) its sum and
/// sum of squares, then the sum and sum of squares of the grey level's gradient magnitude
/// (Eq. 6), `K = 2 C + 2` values per corner. A grey image (R = G = B) needs one channel.
pub(super) struct Tables<const K: usize> {
    width: usize,
    height: usize,
    sums: Vec<[f64; K]>,
}

impl<const K: usize> Tables<K> {
    const CHANNELS: usize = (K - 2) / 2;

    fn new(img: &ColorImage) -> Self {
        let (w, h) = (img.width(), img.height());
        let channels: Vec<Vec<f32>> = if Self::CHANNELS == 1 {
            vec![smooth(&img.grey(), w, h)]
        } else {
            (0..Self::CHANNELS).map(|c| smooth(img.plane(c), w, h)).collect()
        };
        let grey = if Self::CHANNELS == 1 {
            channels[0].clone()
        } else {
            smooth(&img.grey(), w, h)
        };
        let grad = sobel_magnitude(&grey, w, h);
        let stride = w + 1;
        // Row by row, each written once (no zeroed buffer first): row 0 and column 0 are zero.
        let mut sums: Vec<[f64; K]> = Vec::with_capacity(stride * (h + 1));
        sums.resize(stride, [0.0; K]);
        for y in 0..h {
            let mut row = [0.0f64; K];
            sums.push([0.0; K]);
            for x in 0..w {
                let i = y * w + x;
                for (c, plane) in channels.iter().enumerate() {
                    let v = f64::from(plane[i]);
                    row[2 * c] += v;
                    row[2 * c + 1] += v * v;
                }
                let m = f64::from(grad[i]);
                row[K - 2] += m;
                row[K - 1] += m * m;
                let above = sums[y * stride + x + 1];
                sums.push(std::array::from_fn(|k| above[k] + row[k]));
            }
        }
        Self {
            width: w,
            height: h,
            sums,
        }
    }

    /// The coarse values of window `r` on the cell layout `cells` (of its size), weighted, into
    /// `out` (`C + 2` a cell, as [`coarse_cells`] orders them): the cheap stage's descriptor.
    #[cfg(test)]
    fn coarse(&self, r: Rect, cells: &CellLayout, out: &mut [f64]) {
        match cells.grid {
            1 => self.coarse_on::<1>(r, cells, out),
            2 => self.coarse_on::<2>(r, cells, out),
            3 => self.coarse_on::<3>(r, cells, out),
            _ => self.coarse_on::<MAX_GRID>(r, cells, out),
        }
    }

    /// [`Tables::coarse`] on a `G` x `G` layout (`cells.grid` = `G`), its loops unrolled.
    #[inline(always)]
    fn coarse_on<const G: usize>(&self, r: Rect, cells: &CellLayout, out: &mut [f64]) {
        let c_n = Self::CHANNELS;
        let stride = self.width + 1;
        let rows: [usize; MAX_GRID + 1] = std::array::from_fn(|j| (r.y + cells.dy[j]) * stride + r.x);
        let whole = self.block(&rows, &cells.dx, (0, 0, G, G));
        let mut means = [0.0f64; CHANNELS];
        let mut scales = [0.0f64; CHANNELS];
        for c in 0..c_n {
            let (m, s) = moments(whole[2 * c], whole[2 * c + 1], cells.inv_area);
            means[c] = m;
            scales[c] = 1.0 / (s + STD_EPS);
        }
        let (gmean, gstd) = moments(whole[K - 2], whole[K - 1], cells.inv_area);
        let gscale = 1.0 / (gstd + STD_EPS);
        let per_cell = c_n + 2;
        for j in 0..G {
            for i in 0..G {
                let s = self.block(&rows, &cells.dx, (j, i, j + 1, i + 1));
                let inv = cells.inv_n[j * G + i];
                let o = &mut out[(j * G + i) * per_cell..][..per_cell];
                let mut spread = 0.0;
                for c in 0..c_n {
                    let (cm, cs) = moments(s[2 * c], s[2 * c + 1], inv);
                    o[c] = (cm - means[c]) * scales[c] * COARSE_WEIGHTS[0];
                    spread += cs * scales[c];
                }
                o[c_n] = spread / c_n as f64 * COARSE_WEIGHTS[1];
                o[c_n + 1] = (s[K - 2] * inv - gmean) * gscale * COARSE_WEIGHTS[2];
            }
        }
    }

    /// Asks the CPU to fetch the corners of the window at (`x`, `y`) into the cache, a few
    /// windows ahead of the one computed (the corners lie on rows far apart). A hint only: an
    /// address past the table is never read.
    #[inline(always)]
    fn prefetch(&self, y: usize, x: usize, cells: &CellLayout) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let stride = self.width + 1;
            for &dy in &cells.dy[..=cells.grid] {
                let base = (y + dy) * stride + x;
                for &dx in &cells.dx[..=cells.grid] {
                    let p = self.sums.as_ptr().wrapping_add(base + dx).cast::<i8>();
                    // SAFETY: a prefetch reads nothing and never faults, whatever the address.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (y, x, cells);
    }

    /// The summed-area difference of the cell rows `j0..j1` and columns `i0..i1` of a window
    /// whose corner rows start at `rows` (in the order ((a - b) - c) + d, as always). A function,
    /// not a closure: a closure was not inlined, and so not compiled for AVX2.
    #[inline(always)]
    fn block(
        &self,
        rows: &[usize; MAX_GRID + 1],
        dx: &[usize; MAX_GRID + 1],
        (j0, i0, j1, i1): (usize, usize, usize, usize),
    ) -> [f64; K] {
        let (a, b, c, d) = (
            &self.sums[rows[j1] + dx[i1]],
            &self.sums[rows[j0] + dx[i1]],
            &self.sums[rows[j1] + dx[i0]],
            &self.sums[rows[j0] + dx[i0]],
        );
        let mut out = [0.0; K];
        for k in 0..K {
            out[k] = a[k] - b[k] - c[k] + d[k];
        }
        out
    }
}

/// The mean and std of `n` values from their sum and sum of squares (`inv` = 1 / n).
#[inline(always)]
fn moments(sum: f64, sq: f64, inv: f64) -> (f64, f64) {
    let mean = sum * inv;
    (mean, (sq * inv - mean * mean).max(0.0).sqrt())
}

/// The cheap stage's tables of one image: one channel for a grey image, three for a colour one.
pub(super) enum CoarseTables {
    Grey(Tables<4>),
    Colour(Tables<8>),
}

impl CoarseTables {
    pub(super) fn new(img: &ColorImage) -> Self {
        if img.is_grey() {
            CoarseTables::Grey(Tables::new(img))
        } else {
            CoarseTables::Colour(Tables::new(img))
        }
    }

    pub(super) fn is_colour(&self) -> bool {
        matches!(self, CoarseTables::Colour(_))
    }

    fn size(&self) -> (usize, usize) {
        match self {
            CoarseTables::Grey(t) => (t.width, t.height),
            CoarseTables::Colour(t) => (t.width, t.height),
        }
    }

    #[cfg(test)]
    fn coarse(&self, r: Rect, cells: &CellLayout, out: &mut [f64]) {
        match self {
            CoarseTables::Grey(t) => t.coarse(r, cells, out),
            CoarseTables::Colour(t) => t.coarse(r, cells, out),
        }
    }
}

/// The largest layout grid the cheap stage handles; finer layouts are looked for top-down.
pub(super) const MAX_GRID: usize = 4;

/// Where the cells of every window of one size lie, relative to the window (as
/// [`crate::sampling::Grid`] bounds them), with their reciprocal pixel counts.
struct CellLayout {
    grid: usize,
    dx: [usize; MAX_GRID + 1],
    dy: [usize; MAX_GRID + 1],
    inv_n: [f64; MAX_GRID * MAX_GRID],
    inv_area: f64,
}

impl CellLayout {
    fn new(e: Extent, grid: usize) -> Self {
        let g = grid.clamp(1, MAX_GRID);
        let dx: [usize; MAX_GRID + 1] = std::array::from_fn(|i| i.min(g) * e.w / g);
        let dy: [usize; MAX_GRID + 1] = std::array::from_fn(|j| j.min(g) * e.h / g);
        let mut inv_n = [0.0; MAX_GRID * MAX_GRID];
        for j in 0..g {
            for i in 0..g {
                inv_n[j * g + i] = 1.0 / ((dx[i + 1] - dx[i]) * (dy[j + 1] - dy[j])).max(1) as f64;
            }
        }
        Self {
            grid: g,
            dx,
            dy,
            inv_n,
            inv_area: 1.0 / e.w.saturating_mul(e.h).max(1) as f64,
        }
    }
}

/// A window with its cheap-stage distance (smaller is better).
#[derive(Debug, Clone, Copy)]
struct Ranked {
    window: Window,
    distance: f64,
}

/// The coarse prototypes of one entity, in window cell order for each turn: a window turned by
/// `turn` is upright, so its cell (r, c) holds the upright sample's cell that `turn` moves there.
pub(super) struct Prototypes {
    grid: usize,
    by_turn: Vec<(QuarterTurn, Vec<Vec<f64>>)>,
}

impl Prototypes {
    pub(super) fn new(cognizer: &Cognizer, grid: usize, colour: bool, turns: &[QuarterTurn]) -> Option<Self> {
        let per_cell = if colour { CHANNELS + 2 } else { 3 };
        // Each channel's mean, then the std and the gradient, with their weights.
        let weight = |k: usize| COARSE_WEIGHTS[(k + 3).saturating_sub(per_cell).min(2)];
        let coarse: Vec<Vec<f64>> = cognizer
            .nodes
            .iter()
            .filter_map(|n| coarse_cells(n.centre.as_slice(), grid, colour))
            .map(|v| v.iter().enumerate().map(|(i, x)| x * weight(i % per_cell)).collect())
            .collect();
        let chosen = farthest_points(&coarse, COARSE_PROTOTYPES);
        if chosen.is_empty() {
            return None;
        }
        let by_turn = turns
            .iter()
            .map(|&turn| {
                (
                    turn,
                    chosen
                        .iter()
                        .map(|&i| in_window_order(&coarse[i], grid, per_cell, turn))
                        .collect(),
                )
            })
            .collect();
        Some(Self { grid, by_turn })
    }

    /// The (turn, prototype) pairs of the turns in `turns`, for [`PairTable::nearest`].
    fn pairs(&self, turns: &[QuarterTurn]) -> PairTable {
        let chosen: Vec<(QuarterTurn, &Vec<f64>)> = self
            .by_turn
            .iter()
            .filter(|(t, _)| turns.contains(t))
            .flat_map(|(t, protos)| protos.iter().map(move |p| (*t, p)))
            .collect();
        let len = chosen.iter().map(|(_, p)| p.len()).min().unwrap_or(0);
        let groups = chosen
            .chunks(PAIR_LANES)
            .map(|group| {
                (0..len)
                    .map(|i| std::array::from_fn(|q| group.get(q).map_or(0.0, |(_, p)| p[i])))
                    .collect()
            })
            .collect();
        PairTable {
            turns: chosen.iter().map(|(t, _)| *t).collect(),
            groups,
        }
    }
}

/// The prototypes a window is compared with, one per (turn, prototype) pair, laid out value by
/// value in groups of [`PAIR_LANES`] pairs, so that the distances to a group are computed side by
/// side.
struct PairTable {
    /// The turn of each pair.
    turns: Vec<QuarterTurn>,
    /// Per group of pairs, per coarse value (as many as the shortest prototype has), that value
    /// of each pair of the group (0 past the last pair).
    groups: Vec<Vec<[f64; PAIR_LANES]>>,
}

impl PairTable {
    /// The nearest pair's squared distance to the coarse values `v` (over the shorter length),
    /// with its turn, when it is at most `limit`; of equal distances the first pair's. Each distance is
    /// [`crate::features::squared_distance`] of the prototype and `v`, bit for bit: the same
    /// four partial sums, added in the same order.
    #[inline(always)]
    fn nearest(&self, v: &[f64], limit: f64) -> Option<(QuarterTurn, f64)> {
        let mut best: Option<(QuarterTurn, f64)> = None;
        for (g, group) in self.groups.iter().enumerate() {
            let d = group_distances(group, v);
            for (q, &turn) in self.turns.iter().skip(g * PAIR_LANES).take(PAIR_LANES).enumerate() {
                let limit = best.map_or(limit, |b| b.1);
                if d[q] <= limit && best.is_none_or(|b| d[q] < b.1) {
                    best = Some((turn, d[q]));
                }
            }
        }
        best
    }
}

/// The squared distances of `v` to each pair of `group`, summed as
/// [`crate::features::squared_distance`] sums: value i into partial sum i mod 4 (the values
/// past the last whole four in order into a tail), then (s0 + s1) + (s2 + s3) + tail.
#[inline(always)]
fn group_distances(group: &[[f64; PAIR_LANES]], v: &[f64]) -> [f64; PAIR_LANES] {
    const LANES: usize = 4;
    let n = group.len().min(v.len());
    let whole = n / LANES * LANES;
    let mut acc = [[0.0f64; PAIR_LANES]; LANES];
    for (ps, xs) in group[..whole].chunks_exact(LANES).zip(v[..whole].chunks_exact(LANES)) {
        for l in 0..LANES {
            for q in 0..PAIR_LANES {
                let d = ps[l][q] - xs[l];
                acc[l][q] += d * d;
            }
        }
    }
    let mut tail = [0.0f64; PAIR_LANES];
    for (p, x) in group[whole..n].iter().zip(&v[whole..n]) {
        for q in 0..PAIR_LANES {
            let d = p[q] - x;
            tail[q] += d * d;
        }
    }
    std::array::from_fn(|q| (acc[0][q] + acc[1][q]) + (acc[2][q] + acc[3][q]) + tail[q])
}

/// The coarse values `upright` of an upright sample (`per_cell` a cell on a `grid` x `grid`
/// grid), in the cell order of a window that `turn` brings upright: the upright cell (row, col)
/// comes from the window's cell that [`QuarterTurn::source`] names.
pub(super) fn in_window_order(upright: &[f64], grid: usize, per_cell: usize, turn: QuarterTurn) -> Vec<f64> {
    let mut out = vec![0.0; upright.len()];
    for row in 0..grid {
        for col in 0..grid {
            let (sc, sr) = turn.source(col, row, grid, grid);
            let (from, to) = ((row * grid + col) * per_cell, (sr * grid + sc) * per_cell);
            out[to..to + per_cell].copy_from_slice(&upright[from..from + per_cell]);
        }
    }
    out
}

/// Up to `k` indices of `points`, the first, then each the farthest from those chosen.
pub(super) fn farthest_points(points: &[Vec<f64>], k: usize) -> Vec<usize> {
    let mut chosen: Vec<usize> = Vec::new();
    if points.is_empty() || k == 0 {
        return chosen;
    }
    chosen.push(0);
    let mut nearest: Vec<f64> = points
        .iter()
        .map(|p| crate::features::squared_distance(p, &points[0]))
        .collect();
    while chosen.len() < k.min(points.len()) {
        let Some((i, &d)) = nearest.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else {
            break;
        };
        if d <= 0.0 {
            break;
        }
        chosen.push(i);
        for (n, p) in nearest.iter_mut().zip(points) {
            *n = n.min(crate::features::squared_distance(p, &points[i]));
        }
    }
    chosen
}

/// The window sizes to scan for extents `extents`, each with the turns that bring it upright.
fn window_sizes(
    extents: &[Extent],
    config: &ScanConfig,
    width: usize,
    height: usize,
) -> Vec<(Extent, Vec<QuarterTurn>)> {
    let mut out: Vec<(Extent, Vec<QuarterTurn>)> = Vec::new();
    let mut push = |e: Extent, turn: QuarterTurn| {
        if e.w < MIN_WINDOW || e.h < MIN_WINDOW || e.w > width || e.h > height {
            return;
        }
        match out.iter_mut().find(|(x, _)| *x == e) {
            Some((_, turns)) if !turns.contains(&turn) => turns.push(turn),
            Some(_) => {}
            None => out.push((e, vec![turn])),
        }
    };
    for e in extents {
        for s in config.scales() {
            let scaled = Extent::new((e.w as f64 * s).round() as usize, (e.h as f64 * s).round() as usize);
            push(scaled, QuarterTurn::None);
            if config.quarter_turns {
                push(scaled, QuarterTurn::Half);
                push(scaled.transposed(), QuarterTurn::Clockwise);
                push(scaled.transposed(), QuarterTurn::Anticlockwise);
            }
        }
    }
    out
}

/// The window sizes to scan for a tracked entity last seen at `near.size`: that size at each of
/// `near.scan`'s scales, its shape kept, with every turn of `turns` (the box already has the aspect the
/// entity's turn gives it).
fn near_sizes(near: &Near, turns: &[QuarterTurn], width: usize, height: usize) -> Vec<(Extent, Vec<QuarterTurn>)> {
    let mut out: Vec<(Extent, Vec<QuarterTurn>)> = Vec::new();
    for s in near.scan.scales() {
        let e = Extent::new(
            (near.size.w as f64 * s).round() as usize,
            (near.size.h as f64 * s).round() as usize,
        );
        let fits = e.w >= MIN_WINDOW && e.h >= MIN_WINDOW && e.w <= width && e.h <= height;
        if fits && !out.iter().any(|(x, _)| *x == e) {
            out.push((e, turns.to_vec()));
        }
    }
    out
}

/// Step 1: the cheap stage for one entity: the best windows, near-duplicates suppressed. The
/// sizes are the entity's taught `extents` at the scan's scales, or, for a tracked entity
/// (`near`), its last size at the near scales.
pub(super) fn cheap_candidates(
    tables: &CoarseTables,
    protos: &Prototypes,
    extents: &[Extent],
    near: Option<&Near>,
    turns: &[QuarterTurn],
    config: &ScanConfig,
) -> Vec<Window> {
    let (width, height) = tables.size();
    let (sizes, min_step) = match near {
        Some(n) => (near_sizes(n, turns, width, height), n.scan.min_step.max(1)),
        None => (window_sizes(extents, config, width, height), 1),
    };
    let keep = config.candidates * KEEP_PER_CANDIDATE;
    let mut ranked: Vec<Ranked> = sizes
        .par_iter()
        .flat_map_iter(|(e, turns)| {
            let step = (e.w.min(e.h) / config.stride_div.max(1) as usize).max(min_step);
            scan_size(tables, protos, *e, turns, step, keep)
        })
        .collect();
    keep_best(&mut ranked, keep);
    ranked.sort_by(|a, b| a.distance.total_cmp(&b.distance));
    let mut out: Vec<Window> = Vec::new();
    for r in ranked {
        if out.len() >= config.candidates {
            break;
        }
        if !out.iter().any(|w| w.rect.iou(&r.window.rect) > CANDIDATE_IOU) {
            out.push(r.window);
        }
    }
    out
}

crate::avx2_dispatch! {
    /// The cheap stage at one window size `e`, every window stepping by `step`: the `keep`
    /// nearest to the prototypes over `turns` (in no order). Compiled for AVX2 where the CPU has
    /// it: a corner's `K` sums and the distances to four prototypes are one register each.
    fn scan_size(
        tables: &CoarseTables,
        protos: &Prototypes,
        e: Extent,
        turns: &[QuarterTurn],
        step: usize,
        keep: usize,
    ) -> Vec<Ranked> {
        let pairs = protos.pairs(turns);
        match (tables, protos.grid) {
            (CoarseTables::Grey(t), 1) => scan_tables::<4, 1>(t, &pairs, e, step, keep),
            (CoarseTables::Grey(t), 2) => scan_tables::<4, 2>(t, &pairs, e, step, keep),
            (CoarseTables::Grey(t), 3) => scan_tables::<4, 3>(t, &pairs, e, step, keep),
            (CoarseTables::Grey(t), _) => scan_tables::<4, MAX_GRID>(t, &pairs, e, step, keep),
            (CoarseTables::Colour(t), 1) => scan_tables::<8, 1>(t, &pairs, e, step, keep),
            (CoarseTables::Colour(t), 2) => scan_tables::<8, 2>(t, &pairs, e, step, keep),
            (CoarseTables::Colour(t), 3) => scan_tables::<8, 3>(t, &pairs, e, step, keep),
            (CoarseTables::Colour(t), _) => scan_tables::<8, MAX_GRID>(t, &pairs, e, step, keep),
        }
    }
}

/// [`scan_size`] on tables of `K` sums a corner and a `G` x `G` layout.
#[inline(always)]
fn scan_tables<const K: usize, const G: usize>(
    tables: &Tables<K>,
    pairs: &PairTable,
    e: Extent,
    step: usize,
    keep: usize,
) -> Vec<Ranked> {
    let cells = CellLayout::new(e, G);
    let mut v = vec![0.0; G * G * (Tables::<K>::CHANNELS + 2)];
    let mut best: Vec<Ranked> = Vec::new();
    // Once `keep` windows are kept, a window farther than all of them cannot enter.
    let mut limit = f64::INFINITY;
    for y in (0..=tables.height - e.h).step_by(step) {
        for x in (0..=tables.width - e.w).step_by(step) {
            let rect = Rect::new(x, y, e.w, e.h);
            tables.prefetch(y, x + PREFETCH_AHEAD * step, &cells);
            tables.coarse_on::<G>(rect, &cells, &mut v);
            if let Some((turn, distance)) = pairs.nearest(&v, limit) {
                best.push(Ranked {
                    window: Window { rect, turn },
                    distance,
                });
            }
        }
        if best.len() > 4 * keep {
            keep_best(&mut best, keep);
            limit = best.iter().map(|r| r.distance).fold(0.0, f64::max);
        }
    }
    keep_best(&mut best, keep);
    best
}

/// Keeps the `k` smallest distances (in no order).
fn keep_best(v: &mut Vec<Ranked>, k: usize) {
    if v.len() > k {
        v.select_nth_unstable_by(k, |a, b| a.distance.total_cmp(&b.distance));
        v.truncate(k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{extract_sample, Descriptor, FeatureConfig};
    use crate::recognition::scan::NearScan;

    #[test]
    fn near_scales_run_from_four_fifths_to_five_fourths_through_one() {
        let s = NearScan::default().scales();
        assert_eq!(s.len(), 5, "{s:?}");
        assert!((s[0] - 0.8).abs() < 1e-12 && (s[4] - 1.25).abs() < 1e-12, "{s:?}");
        assert_eq!(s[2], 1.0);
        assert!(s.windows(2).all(|p| p[0] < p[1]), "{s:?}");
    }

    #[test]
    fn a_tracked_entity_is_scanned_near_its_last_shape_with_every_turn() {
        let turns = QuarterTurn::ALL.to_vec();
        let near = Near {
            size: Extent::new(40, 20),
            scan: NearScan::default(),
        };
        let sizes = near_sizes(&near, &turns, 200, 100);
        let extents: Vec<Extent> = sizes.iter().map(|(e, _)| *e).collect();
        assert_eq!(extents.first(), Some(&Extent::new(32, 16)));
        assert_eq!(extents.last(), Some(&Extent::new(50, 25)));
        assert!(extents.contains(&Extent::new(40, 20)));
        assert!(
            extents.iter().all(|e| e.w.abs_diff(2 * e.h) <= 1),
            "the box keeps its shape: {extents:?}"
        );
        assert!(sizes.iter().all(|(_, t)| *t == turns));
        // Sizes that leave the image or fall under the smallest window are not scanned.
        assert!(near_sizes(&near, &turns, 45, 100).iter().all(|(e, _)| e.w <= 45));
        let tiny = Near {
            size: Extent::new(9, 9),
            ..near
        };
        assert!(near_sizes(&tiny, &turns, 200, 100)
            .iter()
            .all(|(e, _)| e.w >= MIN_WINDOW));
    }

    #[test]
    fn coarse_values_of_a_window_follow_its_layout_descriptor() {
        // A smooth pattern: the layout's cells on the 32 x 32 resize and the native cells agree.
        let (w, h) = (96, 64);
        let grey: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                100.0 + 60.0 * (x / 11.0).sin() * (y / 9.0).cos() + 0.5 * x
            })
            .collect();
        let img = ColorImage::from_grey(w, h, grey).unwrap();
        let rect = Rect::new(16, 8, 64, 48);
        let fc = FeatureConfig {
            descriptor: Descriptor::Layout {
                grid: 4,
                orientations: 0,
            },
            ..FeatureConfig::default()
        };
        let layout = extract_sample(&img, rect, &fc).unwrap();
        let protos = Prototypes::new(
            &Cognizer {
                nodes: vec![crate::cognition::Node {
                    centre: layout,
                    sigma: 1.0,
                    samples: 1,
                    cosine_spread: 0.0,
                    degenerated: false,
                }],
                ..Cognizer::new("a", fc)
            },
            4,
            false,
            &[QuarterTurn::None],
        )
        .unwrap();
        let from_layout = &protos.by_turn[0].1[0];
        let mut native = vec![0.0; 16 * 3];
        Tables::<4>::new(&img).coarse(rect, &CellLayout::new(rect.extent(), 4), &mut native);
        // Means agree closely; the std and gradient columns only roughly (other resolution).
        for (i, (a, b)) in from_layout.iter().zip(&native).enumerate() {
            let tol = if i % 3 == 0 { 0.1 } else { 0.35 };
            assert!((a - b).abs() < tol, "value {i}: layout {a} vs native {b}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// A window's coarse values, put in upright order, equal those of the window turned
        /// upright: the cheap stage compares a turned window with its upright prototypes right.
        #[test]
        fn turned_windows_match_their_upright_cells(
            cells_w in 2usize..6, cells_h in 2usize..6, seed in 0u64..1000, colour in proptest::bool::ANY,
        ) {
            let (w, h) = (4 * cells_w, 4 * cells_h);
            let noise = |i: usize, k: u64| ((i as u64 * 2654435761 + seed * 97 + k * 31) % 251) as f32;
            let plane = |k: u64| (0..w * h).map(|i| noise(i, k)).collect::<Vec<f32>>();
            let img = if colour {
                ColorImage::from_planes(w, h, [plane(0), plane(1), plane(2)]).unwrap()
            } else {
                ColorImage::from_grey(w, h, plane(0)).unwrap()
            };
            for turn in QuarterTurn::ALL {
                let upright = img.turned(turn);
                let (a, b) = (CoarseTables::new(&img), CoarseTables::new(&upright));
                let per_cell = if a.is_colour() { CHANNELS + 2 } else { 3 };
                let mut window = vec![0.0; 16 * per_cell];
                let mut turned = vec![0.0; 16 * per_cell];
                a.coarse(img.rect(), &CellLayout::new(img.rect().extent(), 4), &mut window);
                b.coarse(upright.rect(), &CellLayout::new(upright.rect().extent(), 4), &mut turned);
                let expected = in_window_order(&turned, 4, per_cell, turn);
                for (i, (x, y)) in window.iter().zip(&expected).enumerate() {
                    // The filters run in f32 on the turned planes: rounding differs by some 1e-6.
                    proptest::prop_assert!((x - y).abs() < 1e-4, "{turn:?} value {i}: {x} vs {y}");
                }
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The distances computed side by side are `squared_distance`'s bit for bit, and the
        /// nearest pair is the one the pairs compared one by one give (of equal distances the
        /// first): the cheap stage ranks windows exactly as before.
        #[test]
        fn side_by_side_distances_equal_squared_distance(
            len in 1usize..90, pairs in 1usize..9, seed in 0u64..10_000, limit in 0.0f64..200.0,
        ) {
            let value = |i: usize, k: u64| (((i as u64 * 2654435761 + seed * 97 + k * 7919) % 1999) as f64 - 999.0) / 211.0;
            let v: Vec<f64> = (0..len).map(|i| value(i, 0)).collect();
            // Pair 1 repeats pair 0, so ties are tested too.
            let protos: Vec<Vec<f64>> = (0..pairs)
                .map(|k| (0..len).map(|i| value(i, if k == 1 { 1 } else { k as u64 + 1 })).collect())
                .collect();
            let turns: Vec<QuarterTurn> = (0..pairs).map(|k| QuarterTurn::ALL[k % 4]).collect();
            let table = PairTable {
                turns: turns.clone(),
                groups: protos
                    .chunks(PAIR_LANES)
                    .map(|g| (0..len).map(|i| std::array::from_fn(|q| g.get(q).map_or(0.0, |p| p[i]))).collect())
                    .collect(),
            };
            for (g, group) in table.groups.iter().enumerate() {
                let d = group_distances(group, &v);
                for (q, p) in protos.iter().skip(g * PAIR_LANES).take(PAIR_LANES).enumerate() {
                    let expected = crate::features::squared_distance(p, &v);
                    proptest::prop_assert_eq!(d[q].to_bits(), expected.to_bits());
                }
            }
            let mut expected: Option<(QuarterTurn, f64)> = None;
            for (turn, p) in turns.iter().zip(&protos) {
                let lim = expected.map_or(limit, |b| b.1);
                if let Some(d) = crate::features::squared_distance_within(p, &v, lim) {
                    if expected.is_none_or(|b| d < b.1) {
                        expected = Some((*turn, d));
                    }
                }
            }
            let found = table.nearest(&v, limit);
            proptest::prop_assert_eq!(found.map(|(t, d)| (t, d.to_bits())), expected.map(|(t, d)| (t, d.to_bits())));
        }
    }

    #[test]
    fn window_sizes_cover_the_scale_range_and_turns() {
        let sizes = window_sizes(&[Extent::new(40, 20)], &ScanConfig::default(), 640, 480);
        let widths: Vec<usize> = sizes.iter().map(|(e, _)| e.w).collect();
        assert!(widths.contains(&20) && widths.contains(&80), "{widths:?}");
        // The turned aspect is there, with the quarter turns.
        let turned = sizes.iter().find(|(e, _)| *e == Extent::new(20, 40)).unwrap();
        assert!(turned.1.contains(&QuarterTurn::Clockwise));
        // Too small or too large windows are left out.
        let tiny = window_sizes(&[Extent::new(10, 10)], &ScanConfig::default(), 15, 15);
        assert!(tiny.iter().all(|(e, _)| e.w >= MIN_WINDOW && e.w <= 15));
    }
}
