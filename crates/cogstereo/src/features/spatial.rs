//! Time-domain features (section 6, Eq. 2-11): Gaussian smoothing (zero order) and the Sobel
//! gradient magnitude (first order) of each colour channel, then Eq. 7-10 on each of the six
//! matrices.

use super::stats::{matrix_stats, MatrixStats};
use super::{DOMAIN_LEN, MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::{ColorImage, CHANNELS};

/// Eq. 2 is separable: `[1 2 1] / 4` along each axis gives the 3x3 kernel `/ 16`.
const SMOOTH_TAP: [f32; 3] = [0.25, 0.5, 0.25];
/// Eq. 4 and 5 factor into a smoothing `[1 2 1]` and a difference `[1 0 -1]`.
pub const SOBEL_SMOOTH: [f32; 3] = [1.0, 2.0, 1.0];
pub const SOBEL_DIFF: [f32; 3] = [1.0, 0.0, -1.0];

/// OpenCV's default border, reflect-101 (`gfedcb|abcdefgh|gfedcba`): the index of `i` in `0..n`.
#[inline]
pub fn reflect101(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    // Inside, or one step outside (every 3x3 filter asks): no division.
    if (0..n as isize).contains(&i) {
        return i as usize;
    }
    if i == -1 {
        return 1;
    }
    if i == n as isize {
        return n - 2;
    }
    let n = n as isize;
    let period = 2 * (n - 1);
    let mut i = i.rem_euclid(period);
    if i >= n {
        i = period - i;
    }
    i as usize
}

/// One row correlated with a 3-tap kernel, reflect-101 at both ends. The interior is one loop over
/// three shifted slices, which the compiler vectorises.
#[inline(always)]
fn row_pass(row: &[f32], k: [f32; 3], out: &mut [f32]) {
    let w = row.len();
    if w == 1 {
        out[0] = row[0] * (k[0] + k[1] + k[2]);
        return;
    }
    out[0] = k[0] * row[1] + k[1] * row[0] + k[2] * row[1];
    for (((o, a), b), c) in out[1..w - 1]
        .iter_mut()
        .zip(&row[..w - 2])
        .zip(&row[1..w - 1])
        .zip(&row[2..])
    {
        *o = k[0] * a + k[1] * b + k[2] * c;
    }
    out[w - 1] = k[0] * row[w - 2] + k[1] * row[w - 1] + k[2] * row[w - 2];
}

/// Three rows combined with a 3-tap kernel: the column pass of a separable filter.
#[inline(always)]
fn column_pass(up: &[f32], mid: &[f32], down: &[f32], k: [f32; 3], out: &mut [f32]) {
    for (((o, a), b), c) in out.iter_mut().zip(up).zip(mid).zip(down) {
        *o = k[0] * a + k[1] * b + k[2] * c;
    }
}

/// The row passes of one kernel over the rows a column pass needs, three rows at a time: the
/// filters stream through a plane instead of writing a whole intermediate plane.
struct RowRing {
    k: [f32; 3],
    rows: [Vec<f32>; 3],
    /// The source row each slot holds (`usize::MAX`: none).
    held: [usize; 3],
}

impl RowRing {
    fn new(width: usize, k: [f32; 3]) -> Self {
        Self {
            k,
            rows: std::array::from_fn(|_| vec![0.0; width]),
            held: [usize::MAX; 3],
        }
    }

    /// The slots holding the row passes of source rows `up`, `y`, `down` (reflect-101 around `y`).
    /// Inlined into the filters so that it is compiled for AVX2 with them.
    #[inline(always)]
    fn slots(&mut self, src: &[f32], width: usize, height: usize, y: usize) -> [usize; 3] {
        let want = [
            reflect101(y as isize - 1, height),
            y,
            reflect101(y as isize + 1, height),
        ];
        let mut slots = [usize::MAX; 3];
        for (slot, &r) in slots.iter_mut().zip(&want) {
            if let Some(i) = self.held.iter().position(|&h| h == r) {
                *slot = i;
            }
        }
        for (j, &r) in want.iter().enumerate() {
            if slots[j] != usize::MAX {
                continue;
            }
            // A slot no wanted row uses.
            let free = (0..3).find(|i| !slots.contains(i)).unwrap_or(j);
            row_pass(&src[r * width..(r + 1) * width], self.k, &mut self.rows[free]);
            self.held[free] = r;
            slots[j] = free;
        }
        slots
    }
}

crate::avx2_dispatch! {
    /// Correlates a row-major plane with a separable 3-tap kernel (`kx` along rows, `ky` along
    /// columns), reflect-101 at the borders.
    pub fn separable3(src: &[f32], width: usize, height: usize, kx: [f32; 3], ky: [f32; 3]) -> Vec<f32> {
        let mut out = vec![0.0f32; width * height];
        let mut ring = RowRing::new(width, kx);
        for (y, dst) in out.chunks_exact_mut(width).enumerate() {
            let [a, b, c] = ring.slots(src, width, height, y);
            column_pass(&ring.rows[a], &ring.rows[b], &ring.rows[c], ky, dst);
        }
        out
    }
}

/// Eq. 2: 3x3 Gaussian `/16` of one channel.
pub fn smooth(src: &[f32], width: usize, height: usize) -> Vec<f32> {
    separable3(src, width, height, SMOOTH_TAP, SMOOTH_TAP)
}

crate::avx2_dispatch! {
    /// Eq. 4-6: L2 norm of the two Sobel responses of a (smoothed) channel. Both responses stream
    /// through the plane together, one row at a time, and are never stored whole.
    pub fn sobel_magnitude(src: &[f32], width: usize, height: usize) -> Vec<f32> {
        // C_h differentiates across rows, C_v across columns.
        let mut out = vec![0.0f32; width * height];
        let mut h_ring = RowRing::new(width, SOBEL_SMOOTH);
        let mut v_ring = RowRing::new(width, SOBEL_DIFF);
        let mut gv = vec![0.0f32; width];
        for (y, dst) in out.chunks_exact_mut(width).enumerate() {
            let [a, b, c] = h_ring.slots(src, width, height, y);
            column_pass(&h_ring.rows[a], &h_ring.rows[b], &h_ring.rows[c], SOBEL_DIFF, dst);
            let [a, b, c] = v_ring.slots(src, width, height, y);
            column_pass(&v_ring.rows[a], &v_ring.rows[b], &v_ring.rows[c], SOBEL_SMOOTH, &mut gv);
            for (h, v) in dst.iter_mut().zip(&gv) {
                *h = (*h * *h + v * v).sqrt();
            }
        }
        out
    }
}

/// The six time-domain matrices `[R0, G0, B0, R1, G1, B1]` (Eq. 3 and 6) of an image.
pub fn time_matrices(img: &ColorImage) -> [Vec<f32>; MATRICES_PER_DOMAIN] {
    let (w, h) = (img.width(), img.height());
    let smoothed: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| smooth(img.plane(c), w, h));
    let grads: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| sobel_magnitude(&smoothed[c], w, h));
    let [r0, g0, b0] = smoothed;
    let [r1, g1, b1] = grads;
    [r0, g0, b0, r1, g1, b1]
}

/// Eq. 7-10 on one matrix in sample coordinates (u = column, v = row, from 0).
pub fn time_stats(matrix: &[f32], width: usize, height: usize) -> MatrixStats {
    matrix_stats(matrix, width, height, |u| u as f64, |v| v as f64)
}

/// F1..F24 of an image taken as one sample (filters on the sample itself).
pub fn time_features(img: &ColorImage) -> [f64; DOMAIN_LEN] {
    let (w, h) = (img.width(), img.height());
    let mut out = [0.0; DOMAIN_LEN];
    for (m, matrix) in time_matrices(img).iter().enumerate() {
        let s = time_stats(matrix, w, h).to_array();
        out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_mirrors_without_repeating_the_edge() {
        assert_eq!(reflect101(-1, 5), 1);
        assert_eq!(reflect101(-2, 5), 2);
        assert_eq!(reflect101(5, 5), 3);
        assert_eq!(reflect101(6, 5), 2);
        assert_eq!(reflect101(0, 1), 0);
        assert_eq!(reflect101(3, 1), 0);
    }

    #[test]
    fn constant_image_has_no_gradient_and_zero_std() {
        let img = ColorImage::filled(9, 6, [10.0, 20.0, 30.0]);
        let f = time_features(&img);
        for c in 0..3 {
            assert!((f[c * 4] - 10.0 * (c + 1) as f64).abs() < 1e-5);
            assert!(f[c * 4 + 1].abs() < 1e-5);
        }
        for m in 3..6 {
            assert!(f[m * 4].abs() < 1e-6, "gradient mean {}", f[m * 4]);
            // A zero matrix has no centroid: spreads are 0, not NaN.
            assert_eq!(f[m * 4 + 2], 0.0);
        }
    }

    #[test]
    fn sobel_of_a_ramp_is_eight_times_the_slope() {
        // I = x: Sobel [1 0 -1] x [1 2 1] gives 2 * 4 = 8 per unit slope inside the image.
        let (w, h) = (8, 5);
        let plane: Vec<f32> = (0..w * h).map(|i| (i % w) as f32).collect();
        let g = sobel_magnitude(&plane, w, h);
        assert!((g[2 * w + 3] - 8.0).abs() < 1e-5);
        // At the border, reflect-101 mirrors the ramp: the difference is 0.
        assert!(g[2 * w].abs() < 1e-5);
    }
}
