//! Voting matching: the inverse process made robust to partial views (issue on accuracy).
//!
//! Every pixel of the left sample is the centre of a small sub-sample that finds its own disparity
//! along the row; the window takes the median of the votes that survive a left-right consistency
//! check. The similarity is the paper's own "simple answer" of section 6: the six time-domain
//! matrices as one vector; with each matrix's mean removed, its cosine is a six-channel ZNCC of
//! colour and gradient. A parabola through the scores around the winner gives sub-pixel
//! disparities.

use serde::{Deserialize, Serialize};

/// Half-size of each pixel's sub-sample: 3 gives 7 x 7, small enough to keep the vote of a pixel
/// near a depth edge on its own side, large enough to be distinctive.
pub const DEFAULT_SUPPORT_RADIUS: usize = 3;
/// Gradient magnitudes span about four times the range of the smoothed colours; this weight puts
/// the two kinds of matrix on one scale before they are pooled.
pub const DEFAULT_GRADIENT_WEIGHT: f32 = 0.25;
/// A vote survives when matching its right pixel back lands within this many pixels.
pub const DEFAULT_LR_TOLERANCE: usize = 1;
/// Votes with a six-channel ZNCC below this are too weak to count.
pub const DEFAULT_MIN_SCORE: f32 = 0.3;
/// Pooled variance (grey levels squared per pixel) below which a sub-sample is textureless.
pub const DEFAULT_MIN_VARIANCE: f32 = 4.0;
/// Votes within this many pixels of the window's disparity support it: 3 px ranks correct windows
/// best on Motorcycle (possibility AUC 0.89 against 0.80 at 1 px), since slanted surfaces spread
/// their votes.
pub const DEFAULT_SUPPORT_PX: f64 = 3.0;

/// Parameters of voting matching.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VotingConfig {
    pub support_radius: usize,
    pub gradient_weight: f32,
    pub lr_tolerance: usize,
    pub min_score: f32,
    pub min_variance: f32,
    pub support_px: f64,
    /// Fill pixels without a surviving vote from their row neighbours (see [`fill_row`]).
    pub fill: bool,
}

impl Default for VotingConfig {
    fn default() -> Self {
        Self {
            support_radius: DEFAULT_SUPPORT_RADIUS,
            gradient_weight: DEFAULT_GRADIENT_WEIGHT,
            lr_tolerance: DEFAULT_LR_TOLERANCE,
            min_score: DEFAULT_MIN_SCORE,
            min_variance: DEFAULT_MIN_VARIANCE,
            support_px: DEFAULT_SUPPORT_PX,
            fill: true,
        }
    }
}

/// What the votes of one window say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoteResult {
    /// Median of the surviving votes (sub-pixel).
    pub disparity: f64,
    /// Share of the window's pixels whose surviving vote lies within `support_px` of `disparity`.
    pub support: f64,
    /// Share of the window's pixels whose vote survived.
    pub survived: f64,
}

/// Running box sums of a row-major `w` x `h` plane over `(2r+1)^2` neighbourhoods; entries whose
/// neighbourhood leaves the plane are left at 0 (callers never read them).
pub(crate) fn box_sum(src: &[f32], w: usize, h: usize, r: usize, out: &mut Vec<f32>) {
    out.clear();
    out.resize(w * h, 0.0);
    let k = 2 * r + 1;
    if w < k || h < k {
        return;
    }
    // Column sums over k rows, then row sums over k columns.
    let mut col = vec![0.0f32; w];
    for y in 0..k {
        for (c, v) in col.iter_mut().zip(&src[y * w..(y + 1) * w]) {
            *c += v;
        }
    }
    for yc in r..h - r {
        if yc > r {
            let (add, sub) = ((yc + r) * w, (yc - r - 1) * w);
            for x in 0..w {
                col[x] += src[add + x] - src[sub + x];
            }
        }
        let row = &mut out[yc * w..(yc + 1) * w];
        let mut s: f32 = col[..k].iter().sum();
        row[r] = s;
        for xc in r + 1..w - r {
            s += col[xc + r] - col[xc - r - 1];
            row[xc] = s;
        }
    }
}

/// The pixels of a region: columns `x0..x0+w`, rows `y0..y0+h` of the image.
#[derive(Debug, Clone, Copy)]
struct Region {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
}

/// Copies the region of one weighted matrix.
fn crop(mat: &[f32], width: usize, reg: Region, weight: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(reg.w * reg.h);
    for y in reg.y0..reg.y0 + reg.h {
        out.extend(mat[y * width + reg.x0..y * width + reg.x0 + reg.w].iter().map(|v| v * weight));
    }
    out
}

/// Votes of every pixel of the left window `(x, y, w, h)` over disparities `0..=max_d`.
///
/// `left` and `right` are the six time-domain matrices of each image (`width` x `height`).
/// Returns `None` when no vote survives.
#[allow(clippy::too_many_arguments)]
pub fn vote(
    left: &[Vec<f32>; 6],
    right: &[Vec<f32>; 6],
    width: usize,
    height: usize,
    win: crate::Rect,
    max_d: usize,
    cfg: &VotingConfig,
) -> Option<VoteResult> {
    let r = cfg.support_radius;
    // Left pixels whose costs are needed: the window's, plus those that its right pixels may
    // match back to (left-right check), all with their sub-sample inside the image.
    let lo = win.x.saturating_sub(max_d).max(r);
    let hi = (win.right() + max_d).min(width.saturating_sub(r));
    let ylo = win.y.max(r);
    let yhi = win.bottom().min(height.saturating_sub(r));
    if lo >= hi || ylo >= yhi {
        return None;
    }
    // Region (with margins r) of the left image, and the same rows of the right image from
    // `lo - max_d` (the leftmost right pixel any of these can see).
    let lreg = Region { x0: lo - r, y0: ylo - r, w: hi - lo + 2 * r, h: yhi - ylo + 2 * r };
    let rx0 = (lo - r).saturating_sub(max_d);
    let rreg = Region { x0: rx0, y0: lreg.y0, w: lreg.x0 + lreg.w - rx0, h: lreg.h };
    let weights = [1.0, 1.0, 1.0, cfg.gradient_weight, cfg.gradient_weight, cfg.gradient_weight];
    let lm: Vec<Vec<f32>> = (0..6).map(|c| crop(&left[c], width, lreg, weights[c])).collect();
    let rm: Vec<Vec<f32>> = (0..6).map(|c| crop(&right[c], width, rreg, weights[c])).collect();
    let n = ((2 * r + 1) * (2 * r + 1)) as f32;

    // Per-channel box sums of both images (needed once), pooled variances.
    let mut tmp = Vec::new();
    let mut sq = Vec::new();
    let mut lsum: Vec<Vec<f32>> = Vec::with_capacity(6);
    let mut rsum: Vec<Vec<f32>> = Vec::with_capacity(6);
    let mut lvar = vec![0.0f32; lreg.w * lreg.h];
    let mut rvar = vec![0.0f32; rreg.w * rreg.h];
    for c in 0..6 {
        for (m, reg, sums, var) in [(&lm[c], lreg, &mut lsum, &mut lvar), (&rm[c], rreg, &mut rsum, &mut rvar)] {
            box_sum(m, reg.w, reg.h, r, &mut tmp);
            sq.clear();
            sq.extend(m.iter().map(|v| v * v));
            let mut s2 = Vec::new();
            box_sum(&sq, reg.w, reg.h, r, &mut s2);
            for ((v, s), q) in var.iter_mut().zip(&tmp).zip(&s2) {
                *v += q - s * s / n;
            }
            sums.push(tmp.clone());
        }
    }

    // Score volume over the left pixels lo..hi, rows ylo..yhi: score[(y * cols + x) * nd + d].
    let cols = hi - lo;
    let rows = yhi - ylo;
    let nd = max_d + 1;
    let mut score = vec![f32::NEG_INFINITY; rows * cols * nd];
    let mut prod = vec![0.0f32; lreg.w * lreg.h];
    let mut bprod = Vec::new();
    for d in 0..=max_d {
        // Left region column lx is image column lreg.x0 + lx; it sees right image column
        // lreg.x0 + lx - d, which is right region column lreg.x0 + lx - d - rreg.x0.
        let lx_start = (d + rreg.x0).saturating_sub(lreg.x0).min(lreg.w);
        let base = lreg.x0 + lx_start - d - rreg.x0;
        prod.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..6 {
            for y in 0..lreg.h {
                let lrow = &lm[c][y * lreg.w + lx_start..(y + 1) * lreg.w];
                let rrow = &rm[c][y * rreg.w + base..y * rreg.w + base + lrow.len()];
                for ((p, a), b) in prod[y * lreg.w + lx_start..(y + 1) * lreg.w].iter_mut().zip(lrow).zip(rrow) {
                    *p += a * b;
                }
            }
        }
        box_sum(&prod, lreg.w, lreg.h, r, &mut bprod);
        for yy in 0..rows {
            let ly = yy + r;
            for xx in 0..cols {
                let x = lo + xx;
                if x < d + r {
                    continue;
                }
                let li = ly * lreg.w + xx + r;
                // Right pixel x - d in right region coordinates (x - d >= r >= rreg.x0 offset).
                let ri = ly * rreg.w + (x - d - rreg.x0);
                let (vl, vr) = (lvar[li], rvar[ri]);
                if vl <= cfg.min_variance * n || vr <= cfg.min_variance * n {
                    continue;
                }
                let mut cross = bprod[li];
                for c in 0..6 {
                    cross -= lsum[c][li] * rsum[c][ri] / n;
                }
                score[(yy * cols + xx) * nd + d] = cross / (vl * vr).sqrt();
            }
        }
    }

    let best = |s: &[f32]| -> Option<usize> {
        let (i, v) = s.iter().enumerate().fold((0, f32::NEG_INFINITY), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        v.is_finite().then_some(i)
    };
    // Right-to-left: the best left partner of right pixel xr is the d' maximising the score of left
    // pixel xr + d' at disparity d'.
    let right_best = |yy: usize, xr: usize| -> Option<usize> {
        let mut bd = None;
        let mut bv = f32::NEG_INFINITY;
        for d in 0..=max_d {
            let x = xr + d;
            if x < lo || x >= hi {
                continue;
            }
            let v = score[(yy * cols + x - lo) * nd + d];
            if v > bv {
                (bv, bd) = (v, Some(d));
            }
        }
        bd
    };

    // Per row, the votes of every left pixel lo..hi (context beyond the window helps filling).
    let total = win.area();
    let mut votes = Vec::with_capacity(total);
    let mut survived = 0usize;
    let mut row: Vec<Option<f64>> = vec![None; cols];
    for yy in 0..rows {
        let y = ylo + yy;
        if y < win.y || y >= win.bottom() {
            continue;
        }
        for (xx, slot) in row.iter_mut().enumerate() {
            let x = lo + xx;
            let s = &score[(yy * cols + xx) * nd..(yy * cols + xx + 1) * nd];
            *slot = best(s).filter(|&d| s[d] >= cfg.min_score).and_then(|d| {
                let back = right_best(yy, x - d)?;
                (back.abs_diff(d) <= cfg.lr_tolerance).then(|| d as f64 + parabola(s, d))
            });
        }
        let (a, b) = (win.x.max(lo) - lo, win.right().min(hi) - lo);
        survived += row[a..b].iter().filter(|v| v.is_some()).count();
        if cfg.fill {
            fill_row(&mut row);
        }
        votes.extend(row[a..b].iter().flatten());
    }
    if votes.is_empty() {
        return None;
    }
    votes.sort_by(f64::total_cmp);
    let disparity = votes[votes.len() / 2];
    let near = votes.iter().filter(|v| (*v - disparity).abs() <= cfg.support_px).count();
    Some(VoteResult { disparity, support: near as f64 / total as f64, survived: survived as f64 / total as f64 })
}

/// Fills the pixels of a row whose vote did not survive with the smaller of their nearest surviving
/// neighbours' votes: a pixel that fails the left-right check is most often occluded, and occluded
/// pixels belong to the background (the farther, smaller disparity).
fn fill_row(row: &mut [Option<f64>]) {
    let n = row.len();
    let mut left = vec![None; n];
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
pub fn parabola(s: &[f32], d: usize) -> f64 {
    if d == 0 || d + 1 >= s.len() {
        return 0.0;
    }
    let (a, b, c) = (f64::from(s[d - 1]), f64::from(s[d]), f64::from(s[d + 1]));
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
mod tests {
    use super::*;

    #[test]
    fn box_sum_of_ones_counts_the_neighbourhood() {
        let (w, h, r) = (7, 5, 1);
        let mut out = Vec::new();
        box_sum(&vec![1.0; w * h], w, h, r, &mut out);
        assert_eq!(out[2 * w + 3], 9.0);
        assert_eq!(out[w + 1], 9.0);
        assert_eq!(out[0], 0.0);
    }

    #[test]
    fn parabola_finds_the_vertex() {
        // Samples of -(x - 2.3)^2 at 1, 2, 3.
        let f = |x: f64| -((x - 2.3) * (x - 2.3)) as f32;
        let s = [f(0.0), f(1.0), f(2.0), f(3.0)];
        assert!((parabola(&s, 2) - 0.3).abs() < 1e-6);
    }
}
