//! The baseline: zero-mean normalised cross-correlation of grey levels along the rows, the method
//! of OpenCV's `matchTemplate` with `TM_CCOEFF_NORMED`.

use crate::Rect;
use std::sync::OnceLock;

/// Below this template or window variance (grey levels squared) the correlation is undefined and
/// taken as 0, as OpenCV does for flat windows.
const FLAT_VARIANCE: f64 = 1e-9;

/// Grey levels of one image with summed-area tables for O(1) window means and variances.
///
/// The tables (two `f64` per pixel, 5.9 MB for a 741 x 500 image) are built on the first window
/// asked for: a matcher that never runs ZNCC (voting, unless no vote survives) never pays for them.
pub struct GreyIntegral {
    width: usize,
    height: usize,
    grey: Vec<f32>,
    /// `(w+1) x (h+1)` sums of g and g^2, interleaved.
    sums: OnceLock<Vec<f64>>,
}

impl GreyIntegral {
    pub fn new(grey: Vec<f32>, width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            grey,
            sums: OnceLock::new(),
        }
    }

    /// The tables: row by row, the previous row's sums plus this row's running sums, each row
    /// appended as a copy of the row above (still in cache) and added to in place: the table's
    /// memory is written once, never zeroed first.
    fn tables(&self) -> &[f64] {
        self.sums.get_or_init(|| {
            let stride = 2 * (self.width + 1);
            let mut t = Vec::with_capacity(stride * (self.height + 1));
            t.resize(stride, 0.0);
            for row in self.grey.chunks_exact(self.width) {
                let above = t.len() - stride;
                t.extend_from_within(above..);
                let (mut r, mut r2) = (0.0, 0.0);
                for (&g, s) in row.iter().zip(t[above + stride + 2..].chunks_exact_mut(2)) {
                    let g = f64::from(g);
                    r += g;
                    r2 += g * g;
                    s[0] += r;
                    s[1] += r2;
                }
            }
            t
        })
    }

    fn window_sums(&self, r: Rect) -> (f64, f64) {
        let (t, s) = (self.tables(), 2 * (self.width + 1));
        let f = |k: usize| {
            let at = |x: usize, y: usize| t[y * s + 2 * x + k];
            at(r.right(), r.bottom()) - at(r.x, r.bottom()) - at(r.right(), r.y) + at(r.x, r.y)
        };
        (f(0), f(1))
    }

    pub fn grey(&self) -> &[f32] {
        &self.grey
    }
}

/// TM_CCOEFF_NORMED between the template `tpl` (a window of `left`) and the same-size window of
/// `right` at `cand`. Both windows must lie inside their images.
pub fn zncc(left: &GreyIntegral, tpl: Rect, right: &GreyIntegral, cand: Rect) -> f64 {
    let n = tpl.area() as f64;
    let cross = || (0..tpl.h).map(|dy| row_cross(left, tpl, right, cand, dy)).sum();
    normalised(n, left.window_sums(tpl), right.window_sums(cand), cross)
}

/// The correlation of two windows of `n` pixels from their sums `(sum g, sum g^2)` and their sum of
/// products (`cross`, asked for only where neither window is flat).
#[inline(always)]
fn normalised(n: f64, (ls, ls2): (f64, f64), (rs, rs2): (f64, f64), cross: impl FnOnce() -> f64) -> f64 {
    let lvar = ls2 - ls * ls / n;
    let rvar = rs2 - rs * rs / n;
    if lvar <= FLAT_VARIANCE * n || rvar <= FLAT_VARIANCE * n {
        return 0.0;
    }
    let cov = cross() - ls * rs / n;
    (cov / (lvar * rvar).sqrt()).clamp(-1.0, 1.0)
}

/// The sum of products of row `dy` of `tpl` in `left` and of `cand` in `right`: f32 products
/// summed per row, f64 across rows, exact enough for 8-bit data.
fn row_cross(left: &GreyIntegral, tpl: Rect, right: &GreyIntegral, cand: Rect, dy: usize) -> f64 {
    let lrow = &left.grey[(tpl.y + dy) * left.width + tpl.x..][..tpl.w];
    let rrow = &right.grey[(cand.y + dy) * right.width + cand.x..][..tpl.w];
    let row: f32 = lrow.iter().zip(rrow).map(|(a, b)| a * b).sum();
    f64::from(row)
}

/// [`zncc`] with each row's own mean removed from both windows: the correlation of what varies
/// along the rows. A disparity moves a window along its rows, so a component constant along each
/// row (a horizon, a sky's vertical gradient, a horizontal edge) correlates equally at every
/// disparity and says nothing of which one is right (the aperture problem); on a window that
/// holds one, the plain curve has high peaks at the disparity of each surface it crosses. This
/// curve has them only where something along the rows matches. 0 where either window is constant
/// along every row.
pub fn zncc_along_rows(left: &GreyIntegral, tpl: Rect, right: &GreyIntegral, cand: Rect) -> f64 {
    let w = tpl.w as f64;
    let (mut cov, mut lvar, mut rvar) = (0.0f64, 0.0f64, 0.0f64);
    for dy in 0..tpl.h {
        let (ls, ls2) = left.window_sums(Rect::new(tpl.x, tpl.y + dy, tpl.w, 1));
        let (rs, rs2) = right.window_sums(Rect::new(cand.x, cand.y + dy, tpl.w, 1));
        cov += row_cross(left, tpl, right, cand, dy) - ls * rs / w;
        lvar += ls2 - ls * ls / w;
        rvar += rs2 - rs * rs / w;
    }
    along_rows_normalised(tpl.area() as f64, cov, lvar, rvar)
}

/// [`zncc_along_rows`] from its sums over the rows.
#[inline(always)]
fn along_rows_normalised(n: f64, cov: f64, lvar: f64, rvar: f64) -> f64 {
    if lvar <= FLAT_VARIANCE * n || rvar <= FLAT_VARIANCE * n {
        return 0.0;
    }
    (cov / (lvar * rvar).sqrt()).clamp(-1.0, 1.0)
}

/// A grey correlation of two windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Correlation {
    /// [`zncc`].
    Plain,
    /// [`zncc_along_rows`].
    AlongRows,
}

impl Correlation {
    /// The correlation of `tpl` in `left` and `cand` in `right`.
    pub fn score(self, left: &GreyIntegral, tpl: Rect, right: &GreyIntegral, cand: Rect) -> f64 {
        match self {
            Self::Plain => zncc(left, tpl, right, cand),
            Self::AlongRows => zncc_along_rows(left, tpl, right, cand),
        }
    }
}

/// Candidates scored side by side by [`scores_leftward`]: one AVX2 register of `f32` row sums.
const LANES: usize = 8;

/// `out[i] = kind.score(left, tpl, right, cand_i)` for every `i` of `out`, where `cand_i` is `tpl`'s
/// size at column `x0 - i` of row `cand_y` (every one inside `right`): a curve over disparities.
/// [`LANES`] candidates at a time, each lane summing its products in the order the single score
/// does, so every value is the single score's, bit for bit.
pub fn scores_leftward(
    kind: Correlation,
    left: &GreyIntegral,
    tpl: Rect,
    right: &GreyIntegral,
    cand_y: usize,
    x0: usize,
    out: &mut [f64],
) {
    let mut done = 0;
    if tpl.w > 0 && tpl.h > 0 {
        while done + LANES <= out.len() {
            let lanes = score_lanes(kind, left, tpl, right, cand_y, x0 - (done + LANES - 1));
            for (j, o) in out[done..done + LANES].iter_mut().enumerate() {
                *o = lanes[LANES - 1 - j];
            }
            done += LANES;
        }
    }
    for (i, o) in out.iter_mut().enumerate().skip(done) {
        *o = kind.score(left, tpl, right, Rect::new(x0 - i, cand_y, tpl.w, tpl.h));
    }
}

crate::avx2_dispatch! {
    /// [`Correlation::score`] of `tpl` against the [`LANES`] candidates at columns `x_low + j` of
    /// row `cand_y` (lane `j`), every row's products summed in each lane in [`row_cross`]'s order
    /// (`tpl` neither empty nor thin: at least one row and one column).
    fn score_lanes(
        kind: Correlation,
        left: &GreyIntegral,
        tpl: Rect,
        right: &GreyIntegral,
        cand_y: usize,
        x_low: usize,
    ) -> [f64; LANES] {
        let w = tpl.w;
        let wf = w as f64;
        let mut cross = [0.0f64; LANES];
        let mut rvar = [0.0f64; LANES];
        let mut lvar = 0.0f64;
        for dy in 0..tpl.h {
            let lrow = &left.grey[(tpl.y + dy) * left.width + tpl.x..][..w];
            let start = (cand_y + dy) * right.width + x_low;
            let rrow = &right.grey[start..start + w + LANES - 1];
            // The first product starts each sum, as `Sum` does from -0.
            let mut acc = [0.0f32; LANES];
            for (a, r) in acc.iter_mut().zip(&rrow[..LANES]) {
                *a = lrow[0] * r;
            }
            for t in 1..w {
                let l = lrow[t];
                for (a, r) in acc.iter_mut().zip(&rrow[t..t + LANES]) {
                    *a += l * r;
                }
            }
            match kind {
                Correlation::Plain => {
                    for (c, &a) in cross.iter_mut().zip(&acc) {
                        *c = if dy == 0 { f64::from(a) } else { *c + f64::from(a) };
                    }
                }
                Correlation::AlongRows => {
                    let (ls, ls2) = left.window_sums(Rect::new(tpl.x, tpl.y + dy, w, 1));
                    lvar += ls2 - ls * ls / wf;
                    for (j, &a) in acc.iter().enumerate() {
                        let (rs, rs2) = right.window_sums(Rect::new(x_low + j, cand_y + dy, w, 1));
                        cross[j] += f64::from(a) - ls * rs / wf;
                        rvar[j] += rs2 - rs * rs / wf;
                    }
                }
            }
        }
        let n = tpl.area() as f64;
        std::array::from_fn(|j| match kind {
            Correlation::Plain => {
                let cand = Rect::new(x_low + j, cand_y, w, tpl.h);
                normalised(n, left.window_sums(tpl), right.window_sums(cand), || cross[j])
            }
            Correlation::AlongRows => along_rows_normalised(n, cross[j], lvar, rvar[j]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The tables as first written: each row's running sums on the row above's, pushed one
    /// pixel at a time.
    fn pushed_tables(grey: &[f32], width: usize) -> Vec<f64> {
        let stride = 2 * (width + 1);
        let mut t = vec![0.0; stride];
        for (y, row) in grey.chunks_exact(width).enumerate() {
            t.extend_from_slice(&[0.0, 0.0]);
            let (mut r, mut r2) = (0.0, 0.0);
            for (x, &g) in row.iter().enumerate() {
                let g = f64::from(g);
                r += g;
                r2 += g * g;
                let above = y * stride + 2 * (x + 1);
                let (s, s2) = (t[above] + r, t[above + 1] + r2);
                t.extend_from_slice(&[s, s2]);
            }
        }
        t
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The tables made a row at a time are the pushed ones, bit for bit (weighted grey
        /// levels are not integers: the order of the adds shows).
        #[test]
        fn tables_made_a_row_at_a_time_are_the_pushed_ones(w in 1usize..30, h in 1usize..20, seed in 0u32..1000) {
            let grey: Vec<f32> = (0..w * h)
                .map(|i| ((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) % 25_600) as f32 * 0.0131)
                .collect();
            let bits = |t: &[f64]| t.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            let g = GreyIntegral::new(grey.clone(), w, h);
            prop_assert_eq!(bits(g.tables()), bits(&pushed_tables(&grey, w)));
        }

        /// The curve scored side by side is every single score, bit for bit.
        #[test]
        fn scores_side_by_side_are_the_single_scores(
            seed in 0u64..1000, x in 0usize..40, y in 0usize..10, w in 1usize..24, h in 1usize..9,
            count in 0usize..30, along in any::<bool>(), flat in any::<bool>(),
        ) {
            let (iw, ih) = (64, 20);
            let value = |i: usize, k: u64| {
                let v = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seed.wrapping_mul(k);
                ((v >> 40) % 256) as f32 - 3.5
            };
            let a: Vec<f32> = (0..iw * ih).map(|i| value(i, 7)).collect();
            let b: Vec<f32> = (0..iw * ih).map(|i| if flat && i % iw < 20 { 9.0 } else { value(i, 11) }).collect();
            let (ga, gb) = (GreyIntegral::new(a, iw, ih), GreyIntegral::new(b, iw, ih));
            let tpl = Rect::new(x.min(iw - w), y.min(ih - h), w, h);
            let count = count.min(tpl.x + 1);
            let kind = if along { Correlation::AlongRows } else { Correlation::Plain };
            let mut out = vec![0.0; count];
            scores_leftward(kind, &ga, tpl, &gb, tpl.y, tpl.x, &mut out);
            for (i, v) in out.iter().enumerate() {
                let single = kind.score(&ga, tpl, &gb, Rect { x: tpl.x - i, ..tpl });
                prop_assert_eq!(v.to_bits(), single.to_bits(), "candidate {}: {} vs {}", i, v, single);
            }
        }
    }

    #[test]
    fn identical_windows_correlate_fully_and_gain_offset_is_ignored() {
        let (w, h) = (9, 4);
        let a: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 11) as f32).collect();
        let b: Vec<f32> = a.iter().map(|v| 2.0 * v + 5.0).collect();
        let (ga, gb) = (GreyIntegral::new(a, w, h), GreyIntegral::new(b, w, h));
        let r = Rect::new(2, 1, 5, 3);
        assert!((zncc(&ga, r, &gb, r) - 1.0).abs() < 1e-6);
        let flat = GreyIntegral::new(vec![3.0; w * h], w, h);
        assert_eq!(zncc(&ga, r, &flat, r), 0.0);
    }

    #[test]
    fn along_the_rows_a_vertical_gradient_correlates_at_no_shift() {
        // Rows of random texture over a strong vertical gradient, and the same shifted by 3 px.
        let (w, h) = (40, 12);
        let texture = |x: usize, y: usize| ((x * 7919 + y * 104_729) % 13) as f32;
        let a: Vec<f32> = (0..w * h)
            .map(|i| 20.0 * (i / w) as f32 + texture(i % w, i / w))
            .collect();
        let b: Vec<f32> = (0..w * h)
            .map(|i| 20.0 * (i / w) as f32 + texture((i % w + 3) % w, i / w))
            .collect();
        let (ga, gb) = (GreyIntegral::new(a, w, h), GreyIntegral::new(b, w, h));
        let tpl = Rect::new(10, 0, 20, h);
        let at = |d: usize| Rect::new(tpl.x - d, 0, tpl.w, h);
        // The plain ZNCC is high at every shift (the gradient), the one along the rows only at 3.
        assert!((0..8).all(|d| zncc(&ga, tpl, &gb, at(d)) > 0.9));
        assert!((zncc_along_rows(&ga, tpl, &gb, at(3)) - 1.0).abs() < 1e-6);
        assert!((0..8)
            .filter(|&d| d != 3)
            .all(|d| zncc_along_rows(&ga, tpl, &gb, at(d)) < 0.5));
        let rows_constant = GreyIntegral::new((0..w * h).map(|i| (i / w) as f32).collect(), w, h);
        assert_eq!(zncc_along_rows(&rows_constant, tpl, &gb, at(3)), 0.0);
    }
}
