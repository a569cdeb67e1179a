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

/// Eq. 13: unnormalised 2D DFT of a row-major real matrix; the result is row-major too.
pub fn dft2(plane: &[f32], width: usize, height: usize) -> Vec<Complex<f64>> {
    let mut data: Vec<Complex<f64>> = plane
        .iter()
        .map(|&v| Complex::new(f64::from(v), 0.0))
        .collect();
    let row_fft = plan(width);
    let mut scratch = vec![Complex::new(0.0, 0.0); row_fft.get_inplace_scratch_len()];
    // rustfft transforms consecutive chunks of the buffer: every row in one call.
    row_fft.process_with_scratch(&mut data, &mut scratch);
    let col_fft = plan(height);
    let mut column = vec![Complex::new(0.0, 0.0); height];
    scratch.resize(col_fft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
    for x in 0..width {
        for (y, c) in column.iter_mut().enumerate() {
            *c = data[y * width + x];
        }
        col_fft.process_with_scratch(&mut column, &mut scratch);
        for (y, c) in column.iter().enumerate() {
            data[y * width + x] = *c;
        }
    }
    data
}

/// F25..F48 of an image at its own size: `[|A_R|, |A_G|, |A_B|, |B_R|, |B_G|, |B_B|] x
/// [mean, std, sigma_wu, sigma_wv]` (Eq. 14 as resolved by note 4).
pub fn frequency_features(img: &ColorImage) -> [f64; DOMAIN_LEN] {
    let (w, h) = (img.width(), img.height());
    let mut out = [0.0; DOMAIN_LEN];
    for c in 0..CHANNELS {
        let spectrum = dft2(img.plane(c), w, h);
        let abs_a: Vec<f64> = spectrum.iter().map(|z| z.re.abs()).collect();
        let abs_b: Vec<f64> = spectrum.iter().map(|z| z.im.abs()).collect();
        for (m, weights) in [(c, abs_a), (CHANNELS + c, abs_b)] {
            let s = matrix_stats(
                &weights,
                w,
                h,
                |u| signed_frequency(u, w),
                |v| signed_frequency(v, h),
            );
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
                        let ang = -2.0
                            * std::f64::consts::PI
                            * ((ou * u) as f64 / w as f64 + (ov * v) as f64 / h as f64);
                        z += Complex::from_polar(f64::from(plane[v * w + u]), ang);
                    }
                }
                assert!((got[ov * w + ou] - z).norm() < 1e-9);
            }
        }
    }
}
