//! Frequency-domain features (section 7, Eq. 12-14; note 4).
//!
//! An unnormalised 2D DFT (Eq. 13) of each raw colour channel gives A (real part) and B
//! (imaginary part). For a real image A is even and B is odd, so a centroid of the signed values
//! says nothing (note 4): the statistics of Eq. 7-10 are taken on |A| and |B|, with frequencies
//! signed and wrapped, measured from DC (numpy's `fftfreq(n) * n`).

use super::stats::matrix_stats;
use super::{DOMAIN_LEN, STATS_PER_MATRIX};
use crate::image::{ColorImage, CHANNELS};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::cell::RefCell;
use std::sync::Arc;

thread_local! {
    static PLANNER: RefCell<FftPlanner<f64>> = RefCell::new(FftPlanner::new());
}

fn plan(n: usize) -> Arc<dyn Fft<f64>> {
    PLANNER.with(|p| p.borrow_mut().plan_fft_forward(n))
}

/// Signed frequency of DFT bin `i` of `n`, from DC: `0, 1, .., -2, -1` (numpy `fftfreq(n) * n`).
#[inline]
pub fn signed_frequency(i: usize, n: usize) -> f64 {
    if i < n.div_ceil(2) {
        i as f64
    } else {
        i as f64 - n as f64
    }
}

/// Transposes a row-major `width` x `height` matrix into `out` (`height` x `width`).
fn transpose(src: &[Complex<f64>], width: usize, height: usize, out: &mut [Complex<f64>]) {
    for (y, row) in src.chunks_exact(width).enumerate() {
        for (x, &z) in row.iter().enumerate() {
            out[x * height + y] = z;
        }
    }
}

/// Eq. 13: unnormalised 2D DFT of a row-major real matrix; the result is row-major too.
///
/// rustfft transforms consecutive chunks of a buffer: every row in one call, then, after a
/// transpose, every column in one call. Each column sees the same transform as on its own.
pub fn dft2(plane: &[f32], width: usize, height: usize) -> Vec<Complex<f64>> {
    let mut data: Vec<Complex<f64>> = plane.iter().map(|&v| Complex::new(f64::from(v), 0.0)).collect();
    let row_fft = plan(width);
    let col_fft = plan(height);
    let zero = Complex::new(0.0, 0.0);
    let mut scratch = vec![zero; row_fft.get_inplace_scratch_len().max(col_fft.get_inplace_scratch_len())];
    row_fft.process_with_scratch(&mut data, &mut scratch[..row_fft.get_inplace_scratch_len()]);
    let mut columns = vec![zero; data.len()];
    transpose(&data, width, height, &mut columns);
    col_fft.process_with_scratch(&mut columns, &mut scratch[..col_fft.get_inplace_scratch_len()]);
    transpose(&columns, height, width, &mut data);
    data
}

/// F25..F48 of an image at its own size: `[|A_R|, |A_G|, |A_B|, |B_R|, |B_G|, |B_B|] x
/// [mean, std, sigma_wu, sigma_wv]` (Eq. 14 as resolved by note 4).
pub fn frequency_features(img: &ColorImage) -> [f64; DOMAIN_LEN] {
    let (w, h) = (img.width(), img.height());
    let mut out = [0.0; DOMAIN_LEN];
    let us: Vec<f64> = (0..w).map(|u| signed_frequency(u, w)).collect();
    let vs: Vec<f64> = (0..h).map(|v| signed_frequency(v, h)).collect();
    let mut weights = vec![0.0f64; w * h];
    for c in 0..CHANNELS {
        let spectrum = dft2(img.plane(c), w, h);
        for (m, part) in [(c, 0), (CHANNELS + c, 1)] {
            for (wt, z) in weights.iter_mut().zip(&spectrum) {
                *wt = if part == 0 { z.re.abs() } else { z.im.abs() };
            }
            let s = matrix_stats(&weights, w, h, |u| us[u], |v| vs[v]);
            out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&s.to_array());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_frequencies_follow_numpy() {
        let even: Vec<f64> = (0..4).map(|i| signed_frequency(i, 4)).collect();
        assert_eq!(even, [0.0, 1.0, -2.0, -1.0]);
        let odd: Vec<f64> = (0..5).map(|i| signed_frequency(i, 5)).collect();
        assert_eq!(odd, [0.0, 1.0, 2.0, -2.0, -1.0]);
    }

    #[test]
    fn constant_image_has_only_dc() {
        let img = ColorImage::filled(4, 4, [1.0, 2.0, 3.0]);
        let f = frequency_features(&img);
        // |A_R|: DC = 16, all else 0; mean 1, spreads 0 (all weight at DC).
        assert!((f[0] - 1.0).abs() < 1e-9);
        assert!((f[1] - 15f64.sqrt()).abs() < 1e-9);
        assert!(f[2].abs() < 1e-9 && f[3].abs() < 1e-9);
        // B is zero everywhere: spreads 0, not NaN.
        assert_eq!(&f[12..16], &[0.0; 4]);
    }

    #[test]
    fn dft_matches_the_definition() {
        let (w, h) = (3, 2);
        let plane = [1.0f32, 2.0, 0.5, -1.0, 4.0, 3.0];
        let got = dft2(&plane, w, h);
        for ov in 0..h {
            for ou in 0..w {
                let mut z = Complex::new(0.0, 0.0);
                for v in 0..h {
                    for u in 0..w {
                        let ang =
                            -2.0 * std::f64::consts::PI * ((ou * u) as f64 / w as f64 + (ov * v) as f64 / h as f64);
                        z += Complex::from_polar(f64::from(plane[v * w + u]), ang);
                    }
                }
                assert!((got[ov * w + ou] - z).norm() < 1e-9);
            }
        }
    }
}
