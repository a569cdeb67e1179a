//! The scores of a vote taken one at a time, for the few pixels beside the window that the
//! filling reaches and the rows did not score (see [`super::vote`]).

use super::{parabola3, Scratch, Span, VoteInput, MATRICES, NO_DISPARITY, NO_SCORE};

/// One score of the current row, computed alone in the order the rows' sums take it (see
/// [`RowView::score`]).
pub(super) struct RowView<'a> {
    pub sp: &'a Span,
    pub input: &'a VoteInput<'a>,
    pub s: &'a Scratch,
}

impl RowView<'_> {
    /// The score of left pixel `lo + j` at disparity `d`: the stored one where it was taken,
    /// else the same sums one by one (products left to right, boxed along the row, then down the
    /// ring's rows); [`NO_SCORE`] outside the span or where the partner's sub-sample leaves the
    /// image.
    fn score(&self, j: usize, d: usize) -> f32 {
        let (sp, s) = (self.sp, self.s);
        if j >= sp.cols || d >= sp.nd || j < sp.first_scored(d) {
            return NO_SCORE;
        }
        if s.ranges[d].contains(&j) {
            return s.scores[d * sp.stride + sp.pad + j];
        }
        let k = sp.k;
        let product = |slot: usize, i: usize| {
            let l = |c: usize| s.left_rows[(slot * MATRICES + c) * sp.lw + i];
            let r = |c: usize| s.right_rows[(slot * MATRICES + c) * sp.rw + sp.lx0 + i - d - sp.rx0];
            l(0) * r(0) + l(1) * r(1) + l(2) * r(2) + l(3) * r(3) + l(4) * r(4) + l(5) * r(5)
        };
        let boxed_row = |slot: usize| {
            let mut acc = product(slot, j);
            for u in 1..k {
                acc += product(slot, j + u);
            }
            acc
        };
        let mut b = boxed_row(s.slots[0]);
        for &slot in &s.slots[1..k] {
            b += boxed_row(slot);
        }
        let (cols, rn) = (sp.cols, sp.right_count());
        let q = sp.lo + j - d - sp.rp0;
        let lm = |c: usize| s.left_mean[c * cols + j];
        let rm = |c: usize| s.right_sum[c * rn + q];
        let cross = b - lm(0) * rm(0) - lm(1) * rm(1) - lm(2) * rm(2) - lm(3) * rm(3) - lm(4) * rm(4) - lm(5) * rm(5);
        let g = s.left_inv[j] * s.right_inv[q];
        if g > 0.0 {
            cross * g
        } else {
            NO_SCORE
        }
    }

    /// The best left partner of right pixel `xr` (image column): the first `d` maximising the
    /// score of left pixel `xr + d` at `d`, as the rows' arg-max takes it.
    fn right_partner(&self, xr: usize) -> u32 {
        let sp = self.sp;
        if self.input.checked_right(sp).contains(&xr) && (sp.back0..sp.hi).contains(&xr) {
            return self.s.right_arg[xr - sp.back0];
        }
        let mut best = NO_SCORE;
        let mut arg = NO_DISPARITY;
        for d in 0..sp.nd {
            let x = xr + d;
            let v = if x < sp.lo { NO_SCORE } else { self.score(x - sp.lo, d) };
            if v > best {
                best = v;
                arg = d as u32;
            }
        }
        arg
    }

    /// The vote of left pixel `lo + j` (see [`vote`]), every score it needs taken.
    pub(super) fn vote(&self, j: usize) -> Option<f64> {
        let (sp, cfg) = (self.sp, self.input.cfg);
        let mut best = NO_SCORE;
        let mut arg = NO_DISPARITY;
        for d in 0..sp.nd {
            let v = self.score(j, d);
            if v > best {
                best = v;
                arg = d as u32;
            }
        }
        if arg == NO_DISPARITY || best < cfg.min_score {
            return None;
        }
        let d = arg as usize;
        let back = self.right_partner(sp.lo + j - d);
        if back == NO_DISPARITY || (back as usize).abs_diff(d) > cfg.lr_tolerance {
            return None;
        }
        let at = |dd: usize| f64::from(self.score(j, dd));
        let offset = if d == 0 || d + 1 >= sp.nd {
            0.0
        } else {
            parabola3(at(d - 1), at(d), at(d + 1))
        };
        Some(d as f64 + offset)
    }
}
