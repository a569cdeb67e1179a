//! The fast path for windows at native resolution: summed-area tables of I, I^2, I*x, I*x^2,
//! I*y and I*y^2 for each of the six time-domain matrices of a whole image.
//!
//! The filters run once on the whole image (reflect-101 at the image border only); the time-domain
//! features of any axis-aligned window then cost O(1). The moments about the window's origin follow
//! from the global ones: with u = x - x0, `sum I u = sum I x - x0 sum I` and
//! `sum I u^2 = sum I x^2 - 2 x0 sum I x + x0^2 sum I`. Scanning along an epipolar line uses this path.

use super::spatial::time_matrices;
use super::stats::Moments;
use super::{DOMAIN_LEN, MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::ColorImage;
use crate::{Error, Rect, Result};
use std::ops::Range;
use std::sync::OnceLock;

/// Sums kept per matrix and cell: I, I^2, I*x, I*x^2, I*y, I*y^2.
const SUMS: usize = 6;
/// Values per table cell: every sum of every matrix (`[sum][matrix]`, so that one sum of the six
/// matrices is one short vector when the tables are built), interleaved so that a window reads four
/// contiguous runs.
const CELL: usize = SUMS * MATRICES_PER_DOMAIN;

/// Bands of at most this many pixels (64 x 64, 1.2 MB of tables) are tabled at once, without
/// the copy that building later needs.
pub const EAGER_PIXELS: usize = 64 * 64;

/// Summed-area tables of the six time-domain matrices of one image, over a band of rows.
///
/// The tables hold 36 `f64` sums per pixel: 107 MB for a 741 x 500 image. Above [`EAGER_PIXELS`]
/// they are built on the first window asked for, from a copy of the band's matrices (24 bytes per
/// pixel), so that a caller that never scans windows this way never pays for them; a small image
/// (a sample) gets its tables at once. A caller that keeps the matrices anyway, such as
/// [`crate::matching::ScanImage`], defers [`TimeIntegrals::build`] instead and skips the copy.
#[derive(Debug, Clone)]
pub struct TimeIntegrals {
    width: usize,
    height: usize,
    band: Range<usize>,
    /// The band's rows of the six matrices, `[matrix][row - band.start][x]`.
    rows: Vec<f32>,
    data: OnceLock<Vec<f64>>,
}

impl TimeIntegrals {
    /// Tables over the whole image.
    pub fn new(img: &ColorImage) -> Self {
        Self::with_band(img, 0..img.height())
    }

    /// Tables over rows `band` only: windows must then lie inside the band. The filters still see
    /// the whole image, so results equal those of [`TimeIntegrals::new`].
    pub fn with_band(img: &ColorImage, band: Range<usize>) -> Self {
        Self::from_matrices(&time_matrices(img), img.width(), img.height(), band)
    }

    /// Tables over rows `band` of six already computed `w` x `h` matrices (see
    /// [`time_matrices`]), for callers that need the matrices themselves too.
    pub fn from_matrices(mats: &[Vec<f32>; MATRICES_PER_DOMAIN], w: usize, h: usize, band: Range<usize>) -> Self {
        let band = clamp_band(band, h);
        if band.len() * w <= EAGER_PIXELS {
            return Self::build(mats, w, h, band);
        }
        let planes: [&[f32]; MATRICES_PER_DOMAIN] = std::array::from_fn(|m| &mats[m][band.start * w..band.end * w]);
        Self {
            width: w,
            height: h,
            band,
            rows: planes.concat(),
            data: OnceLock::new(),
        }
    }

    /// Tables over rows `band` of six already computed matrices, built now from the matrices in
    /// place, for a caller that keeps the matrices and defers the call itself (no copy of the
    /// band's rows). Equal to [`TimeIntegrals::from_matrices`].
    pub fn build(mats: &[Vec<f32>; MATRICES_PER_DOMAIN], w: usize, h: usize, band: Range<usize>) -> Self {
        let band = clamp_band(band, h);
        let planes: [&[f32]; MATRICES_PER_DOMAIN] = std::array::from_fn(|m| &mats[m][band.start * w..band.end * w]);
        Self {
            width: w,
            height: h,
            band: band.clone(),
            rows: Vec::new(),
            data: OnceLock::from(build_tables(&planes, w, band)),
        }
    }

    /// The tables, built on first use.
    fn tables(&self) -> &[f64] {
        self.data.get_or_init(|| {
            let plane = self.band.len() * self.width;
            let planes: [&[f32]; MATRICES_PER_DOMAIN] = std::array::from_fn(|m| &self.rows[m * plane..(m + 1) * plane]);
            build_tables(&planes, self.width, self.band.clone())
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The rows the tables cover.
    pub fn band(&self) -> Range<usize> {
        self.band.clone()
    }

    /// Raw window sums of the six matrices, in window coordinates (u = x - rect.x, v = y - rect.y).
    pub fn window_moments(&self, rect: Rect) -> Result<[Moments; MATRICES_PER_DOMAIN]> {
        rect.check_inside(self.width, self.height)?;
        if rect.y < self.band.start || rect.bottom() > self.band.end {
            return Err(Error::InvalidParameter {
                name: "window",
                reason: format!(
                    "{rect} leaves the rows {}..{} that the summed-area tables cover",
                    self.band.start, self.band.end
                ),
            });
        }
        let stride = (self.width + 1) * CELL;
        let (r0, r1) = (
            (rect.y - self.band.start) * stride,
            (rect.bottom() - self.band.start) * stride,
        );
        let (c0, c1) = (rect.x * CELL, rect.right() * CELL);
        let d = self.tables();
        // The four corners' cells are contiguous runs: all 36 box sums in one loop that
        // vectorises, each still ((a - b) - c) + e.
        let corner = |at: usize| d.get(at..at + CELL).unwrap_or_default();
        let (a, b, c, e) = (corner(r1 + c1), corner(r0 + c1), corner(r1 + c0), corner(r0 + c0));
        let mut sums = [0.0f64; CELL];
        for ((((out, a), b), c), e) in sums.iter_mut().zip(a).zip(b).zip(c).zip(e) {
            *out = a - b - c + e;
        }
        let n = rect.area() as f64;
        let (x0, y0) = (rect.x as f64, rect.y as f64);
        Ok(std::array::from_fn(|m| {
            let sum = |k: usize| sums[k * MATRICES_PER_DOMAIN + m];
            let (s, s2, sx, sxx, sy, syy) = (sum(0), sum(1), sum(2), sum(3), sum(4), sum(5));
            Moments {
                n,
                s,
                s2,
                su: sx - x0 * s,
                suu: sxx - 2.0 * x0 * sx + x0 * x0 * s,
                sv: sy - y0 * s,
                svv: syy - 2.0 * y0 * sy + y0 * y0 * s,
            }
        }))
    }

    /// F1..F24 of a window at native resolution, filters taken on the whole image.
    pub fn window_features(&self, rect: Rect) -> Result<[f64; DOMAIN_LEN]> {
        let moments = self.window_moments(rect)?;
        let mut out = [0.0; DOMAIN_LEN];
        for (m, mo) in moments.iter().enumerate() {
            out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&mo.stats().to_array());
        }
        Ok(out)
    }
}

/// `band` cut to the rows `0..h` of the image (empty where it lies below).
fn clamp_band(band: Range<usize>, h: usize) -> Range<usize> {
    band.start.min(h)..band.end.min(h).max(band.start.min(h))
}

crate::avx2_dispatch! {
    /// The summed-area tables of the band's rows of the six matrices (`planes[m]`: `[row][x]`,
    /// `w` wide): a
    /// `(rows + 1) x (w + 1)` grid of [`CELL`] sums each. Each table row is built in a reused
    /// buffer and appended: nothing is zeroed but the first row and column.
    fn build_tables(planes: &[&[f32]; MATRICES_PER_DOMAIN], w: usize, band: Range<usize>) -> Vec<f64> {
        let stride = (w + 1) * CELL;
        let mut data = Vec::with_capacity((band.len() + 1) * stride);
        data.resize(stride, 0.0);
        let mut cur = vec![0.0f64; stride];
        // The six matrices' values of one row, pixel by pixel; one pixel's 36 terms; the row's
        // running sums. Slices, not arrays: the loops over 36 values then vectorise.
        let mut values = vec![0.0f64; w * MATRICES_PER_DOMAIN];
        let mut terms = vec![0.0f64; CELL];
        let mut acc = vec![0.0f64; CELL];
        for (by, y) in band.enumerate() {
            for (m, mat_row) in planes.iter().map(|p| &p[by * w..(by + 1) * w]).enumerate() {
                for (x, v) in mat_row.iter().enumerate() {
                    values[x * MATRICES_PER_DOMAIN + m] = f64::from(*v);
                }
            }
            acc.fill(0.0);
            let yf = y as f64;
            let prev = &data[by * stride..(by + 1) * stride];
            for (x, i) in values.chunks_exact(MATRICES_PER_DOMAIN).enumerate() {
                let xf = x as f64;
                let t = &mut terms[..];
                let m6 = MATRICES_PER_DOMAIN;
                for m in 0..m6 {
                    t[m] = i[m];
                    t[m6 + m] = i[m] * i[m];
                    t[2 * m6 + m] = i[m] * xf;
                    t[3 * m6 + m] = i[m] * xf * xf;
                    t[4 * m6 + m] = i[m] * yf;
                    t[5 * m6 + m] = i[m] * yf * yf;
                }
                for (a, t) in acc.iter_mut().zip(t.iter()) {
                    *a += t;
                }
                let base = (x + 1) * CELL;
                for ((c, p), a) in cur[base..base + CELL].iter_mut().zip(&prev[base..base + CELL]).zip(&acc) {
                    *c = p + a;
                }
            }
            data.extend_from_slice(&cur);
        }
        data
    }
}

/// The direct computation the fast path must equal: Eq. 7-10 over `rect` of the whole-image
/// matrices. Slow; used by tests and as the reference in benchmarks.
pub fn window_features_direct(img: &ColorImage, rect: Rect) -> Result<[f64; DOMAIN_LEN]> {
    rect.check_inside(img.width(), img.height())?;
    let mats = time_matrices(img);
    let w = img.width();
    let mut out = [0.0; DOMAIN_LEN];
    for (m, mat) in mats.iter().enumerate() {
        let window: Vec<f32> = (rect.y..rect.bottom())
            .flat_map(|y| mat[y * w + rect.x..y * w + rect.right()].iter().copied())
            .collect();
        let s = super::spatial::time_stats(&window, rect.w, rect.h).to_array();
        out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn noise_image(w: usize, h: usize, seed: u64) -> ColorImage {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 256) as f32
        };
        let planes = std::array::from_fn(|_| (0..w * h).map(|_| next()).collect());
        ColorImage::from_planes(w, h, planes).unwrap()
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1.0)
    }

    /// Relative error of every feature of a window. A spread (std, sigma_u, sigma_v) is the root of
    /// a difference of sums, so it is compared squared, relative to the second moment it came
    /// from: a 1 x 1 window's std is sqrt(rounding) ~ 1e-5 by the tables and 0 directly, while its
    /// variance error, 1e-11 against a mean of ~100 squared, is far below 1e-6.
    fn feature_errors(fast: &[f64], direct: &[f64], r: Rect) -> Vec<f64> {
        let size2 = (r.w * r.w + r.h * r.h) as f64;
        (0..fast.len())
            .map(|i| {
                let (a, b) = (fast[i], direct[i]);
                match i % STATS_PER_MATRIX {
                    0 => rel_err(a, b),
                    k => {
                        let scale = if k == 1 { direct[i - 1] * direct[i - 1] } else { size2 };
                        (a * a - b * b).abs() / (a * a).max(b * b).max(scale).max(1.0)
                    }
                }
            })
            .collect()
    }

    #[test]
    fn fast_path_equals_direct_on_a_fixed_window() {
        let img = noise_image(53, 37, 7);
        let sat = TimeIntegrals::new(&img);
        let r = Rect::new(11, 5, 23, 19);
        let fast = sat.window_features(r).unwrap();
        let direct = window_features_direct(&img, r).unwrap();
        for (i, e) in feature_errors(&fast, &direct, r).iter().enumerate() {
            assert!(*e < 1e-6, "F{}: {} vs {}", i + 1, fast[i], direct[i]);
        }
    }

    #[test]
    fn band_gives_the_same_features_and_rejects_windows_outside_it() {
        let img = noise_image(40, 30, 3);
        let full = TimeIntegrals::new(&img);
        let band = TimeIntegrals::with_band(&img, 8..20);
        let r = Rect::new(4, 9, 17, 10);
        let (a, b) = (full.window_features(r).unwrap(), band.window_features(r).unwrap());
        for (x, y) in a.iter().zip(&b) {
            assert!(rel_err(*x, *y) < 1e-9, "{x} vs {y}");
        }
        assert!(band.window_features(Rect::new(0, 0, 5, 5)).is_err());
        assert!(full.window_features(Rect::new(30, 0, 11, 5)).is_err());
    }

    #[test]
    fn tables_built_in_place_equal_the_lazy_copy_bit_for_bit() {
        // Above EAGER_PIXELS, so that from_matrices takes the lazy path with its copy of the rows.
        let img = noise_image(90, 60, 11);
        let mats = time_matrices(&img);
        for band in [0..60, 12..47] {
            let lazy = TimeIntegrals::from_matrices(&mats, 90, 60, band.clone());
            let built = TimeIntegrals::build(&mats, 90, 60, band.clone());
            assert_eq!(built.band(), lazy.band());
            for r in [Rect::new(0, band.start, 90, 13), Rect::new(37, band.start + 5, 21, 30)] {
                let (a, b) = (lazy.window_features(r).unwrap(), built.window_features(r).unwrap());
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{r}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn fast_path_equals_direct(seed in 0u64..1000, x in 0usize..30, y in 0usize..20, w in 1usize..30, h in 1usize..20) {
            let img = noise_image(61, 41, seed);
            let r = Rect::new(x, y, w, h);
            let fast = TimeIntegrals::new(&img).window_features(r).unwrap();
            let direct = window_features_direct(&img, r).unwrap();
            for (i, e) in feature_errors(&fast, &direct, r).iter().enumerate() {
                prop_assert!(*e < 1e-6, "F{}: {} vs {}", i + 1, fast[i], direct[i]);
            }
        }
    }
}
