//! Time-domain features (section 6, Eq. 2-11): Gaussian smoothing (zero order) and the Sobel
//! gradient magnitude (first order) of each colour channel, then Eq. 7-10 on each of the six
//! matrices.

use super::stats::{matrix_stats, MatrixStats};
use super::{DOMAIN_LEN, MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::{ColorImage, CHANNELS};

/// Eq. 2 is separable: `[1 2 1] / 4` along each axis gives the 3x3 kernel `/ 16`.
const SMOOTH_TAP: [f32; 3] = [0.25, 0.5, 0.25];
/// Eq. 4 and 5 factor into a smoothing `[1 2 1]` and a difference `[1 0 -1]`.
const SOBEL_SMOOTH: [f32; 3] = [1.0, 2.0, 1.0];
const SOBEL_DIFF: [f32; 3] = [1.0, 0.0, -1.0];

/// OpenCV's default border, reflect-101 (`gfedcb|abcdefgh|gfedcba`): the index of `i` in `0..n`.
#[inline]
pub fn reflect101(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let n = n as isize;
    let period = 2 * (n - 1);
    let mut i = i.rem_euclid(period);
    if i >= n {
        i = period - i;
    }
    i as usize
}

/// Correlates a row-major plane with a separable 3-tap kernel (`kx` along rows, `ky` along
/// columns), reflect-101 at the borders.
pub fn separable3(
    src: &[f32],
    width: usize,
    height: usize,
    kx: [f32; 3],
    ky: [f32; 3],
) -> Vec<f32> {
    let mut tmp = vec![0.0f32; width * height];
    for y in 0..height {
        let row = &src[y * width..(y + 1) * width];
        let out = &mut tmp[y * width..(y + 1) * width];
        if width == 1 {
            out[0] = row[0] * (kx[0] + kx[1] + kx[2]);
            continue;
        }
        out[0] = kx[0] * row[1] + kx[1] * row[0] + kx[2] * row[1];
        for x in 1..width - 1 {
            out[x] = kx[0] * row[x - 1] + kx[1] * row[x] + kx[2] * row[x + 1];
        }
        out[width - 1] = kx[0] * row[width - 2] + kx[1] * row[width - 1] + kx[2] * row[width - 2];
    }
    let mut out = vec![0.0f32; width * height];
    for y in 0..height {
        let up = reflect101(y as isize - 1, height) * width;
        let mid = y * width;
        let down = reflect101(y as isize + 1, height) * width;
        let dst = &mut out[mid..mid + width];
        for x in 0..width {
            dst[x] = ky[0] * tmp[up + x] + ky[1] * tmp[mid + x] + ky[2] * tmp[down + x];
        }
    }
    out
}

/// Eq. 2: 3x3 Gaussian `/16` of one channel.
pub fn smooth(src: &[f32], width: usize, height: usize) -> Vec<f32> {
    separable3(src, width, height, SMOOTH_TAP, SMOOTH_TAP)
}

/// Eq. 4-6: L2 norm of the two Sobel responses of a (smoothed) channel.
pub fn sobel_magnitude(src: &[f32], width: usize, height: usize) -> Vec<f32> {
    // C_h differentiates across rows, C_v across columns.
    let gh = separable3(src, width, height, SOBEL_SMOOTH, SOBEL_DIFF);
    let gv = separable3(src, width, height, SOBEL_DIFF, SOBEL_SMOOTH);
    gh.iter()
        .zip(&gv)
        .map(|(h, v)| (h * h + v * v).sqrt())
        .collect()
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
