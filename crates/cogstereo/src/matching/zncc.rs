//! The baseline: zero-mean normalised cross-correlation of grey levels along the rows, the method
//! of OpenCV's `matchTemplate` with `TM_CCOEFF_NORMED`.

use crate::Rect;

/// Below this template or window variance (grey levels squared) the correlation is undefined and
/// taken as 0, as OpenCV does for flat windows.
const FLAT_VARIANCE: f64 = 1e-9;

/// Grey levels of one image with row prefix sums for O(1) window means and variances.
pub struct GreyIntegral {
    width: usize,
    grey: Vec<f32>,
    /// (w+1) x (h+1) sums of g and g^2.
    sum: Vec<f64>,
    sum2: Vec<f64>,
}

impl GreyIntegral {
    pub fn new(grey: Vec<f32>, width: usize, height: usize) -> Self {
        let stride = width + 1;
        let mut sum = vec![0.0; stride * (height + 1)];
        let mut sum2 = vec![0.0; stride * (height + 1)];
        for y in 0..height {
            let (mut r, mut r2) = (0.0, 0.0);
            for x in 0..width {
                let g = f64::from(grey[y * width + x]);
                r += g;
                r2 += g * g;
                sum[(y + 1) * stride + x + 1] = sum[y * stride + x + 1] + r;
                sum2[(y + 1) * stride + x + 1] = sum2[y * stride + x + 1] + r2;
            }
        }
        Self { width, grey, sum, sum2 }
    }

    fn window_sums(&self, r: Rect) -> (f64, f64) {
        let s = self.width + 1;
        let at = |t: &[f64], x: usize, y: usize| t[y * s + x];
        let f =
            |t: &[f64]| at(t, r.right(), r.bottom()) - at(t, r.x, r.bottom()) - at(t, r.right(), r.y) + at(t, r.x, r.y);
        (f(&self.sum), f(&self.sum2))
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
    let mut cross = 0.0f64;
    for dy in 0..tpl.h {
        let lrow = &left.grey[(tpl.y + dy) * left.width + tpl.x..][..tpl.w];
        let rrow = &right.grey[(cand.y + dy) * right.width + cand.x..][..tpl.w];
        // f32 products summed per row, f64 across rows: exact enough for 8-bit data.
        let row: f32 = lrow.iter().zip(rrow).map(|(a, b)| a * b).sum();
        cross += f64::from(row);
    }
    let cov = cross - ls * rs / n;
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
}
