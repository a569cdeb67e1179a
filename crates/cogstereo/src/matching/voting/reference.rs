//! The straightforward vote of every pixel (whole cost volumes, no rings, no lanes): the
//! reference that the streaming [`super::votes::vote`] must agree with in the tests.

use super::ballot::{centre, summarise, Ballot};
use super::votes::{fill_row, parabola, Matrices, VoteParams};

/// Running box sums of a row-major `w` x `h` plane over `(2r+1)^2` neighbourhoods; entries whose
/// neighbourhood leaves the plane are left at 0 (callers never read them).
pub(super) fn box_sum(src: &[f32], w: usize, h: usize, r: usize, out: &mut Vec<f32>) {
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
        out.extend(
            mat[y * width + reg.x0..y * width + reg.x0 + reg.w]
                .iter()
                .map(|v| v * weight),
        );
    }
    out
}

/// The first implementation of [`super::votes::vote`] (one ZNCC volume per window, running box sums): the
/// reference the row-streaming one must agree with.
///
/// Returns `None` when no vote survives.
pub(super) fn reference_vote(m: Matrices<'_>, win: crate::Rect, max_d: usize, cfg: &VoteParams) -> Option<Ballot> {
    let Matrices {
        left,
        right,
        width,
        height,
    } = m;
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
    let lreg = Region {
        x0: lo - r,
        y0: ylo - r,
        w: hi - lo + 2 * r,
        h: yhi - ylo + 2 * r,
    };
    let rx0 = (lo - r).saturating_sub(max_d);
    let rreg = Region {
        x0: rx0,
        y0: lreg.y0,
        w: lreg.x0 + lreg.w - rx0,
        h: lreg.h,
    };
    let weights = cfg.weights();
    let lm: Vec<Vec<f32>> = (0..6).map(|c| crop(left[c], width, lreg, weights[c])).collect();
    let rm: Vec<Vec<f32>> = (0..6).map(|c| crop(right[c], width, rreg, weights[c])).collect();
    let n = ((2 * r + 1) * (2 * r + 1)) as f32;

    // Per-channel box sums of both images (needed once), pooled variances.
    let mut tmp = Vec::new();
    let mut sq = Vec::new();
    let mut lsum: Vec<Vec<f32>> = Vec::with_capacity(6);
    let mut rsum: Vec<Vec<f32>> = Vec::with_capacity(6);
    let mut lvar = vec![0.0f32; lreg.w * lreg.h];
    let mut rvar = vec![0.0f32; rreg.w * rreg.h];
    for c in 0..6 {
        for (m, reg, sums, var) in [
            (&lm[c], lreg, &mut lsum, &mut lvar),
            (&rm[c], rreg, &mut rsum, &mut rvar),
        ] {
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
                for ((p, a), b) in prod[y * lreg.w + lx_start..(y + 1) * lreg.w]
                    .iter_mut()
                    .zip(lrow)
                    .zip(rrow)
                {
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
        let (i, v) = s
            .iter()
            .enumerate()
            .fold((0, f32::NEG_INFINITY), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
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
    let centre = centre(win);
    let mut centre_votes = Vec::new();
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
            fill_row(&mut row, &mut Vec::new());
        }
        votes.extend(row[a..b].iter().flatten());
        if (centre.y..centre.bottom()).contains(&y) {
            let (ca, cb) = (centre.x.max(lo) - lo, centre.right().min(hi).saturating_sub(lo));
            centre_votes.extend(row[ca..cb.max(ca)].iter().flatten());
        }
    }
    centre_votes.sort_by(f64::total_cmp);
    summarise(votes, centre_votes, survived, [total, centre.area()])
}
