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

    /// The tables: row by row, the previous row's sums plus this row's running sums.
    fn tables(&self) -> &[f64] {
        self.sums.get_or_init(|| {
            let stride = 2 * (self.width + 1);
            let mut t = Vec::with_capacity(stride * (self.height + 1));
            t.resize(stride, 0.0);
            for (y, row) in self.grey.chunks_exact(self.width).enumerate() {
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
    let (ls, ls2) = left.window_sums(tpl);
    let (rs, rs2) = right.window_sums(cand);
    let lvar = ls2 - ls * ls / n;
    let rvar = rs2 - rs * rs / n;
    if lvar <= FLAT_VARIANCE * n || rvar <= FLAT_VARIANCE * n {
        return 0.0;
    }
    let cross: f64 = (0..tpl.h).map(|dy| row_cross(left, tpl, right, cand, dy)).sum();
    let cov = cross - ls * rs / n;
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
    let n = tpl.area() as f64;
    if lvar <= FLAT_VARIANCE * n || rvar <= FLAT_VARIANCE * n {
        return 0.0;
    }
    (cov / (lvar * rvar).sqrt()).clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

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
