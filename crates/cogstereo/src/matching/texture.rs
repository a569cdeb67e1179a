//! Texture: how much a window holds to match, against the camera's noise floor.
//!
//! A window whose grey levels vary along the rows no more than the sensor noise holds nothing
//! to match: every disparity correlates by chance, the votes of its sub-samples are random or
//! biased by the row fill, and yet enough of them may agree to give a high possibility. Two
//! measures flag it, both terms of the voting possibility ([`super::voting::possibility`]):
//!
//! - **Contrast over the noise floor.** The camera's noise sigma is estimated once per image and
//!   colour channel ([`noise_sigma`], Immerkaer's Laplacian-difference operator with a robust
//!   median), and the window's contrast is that of its colours *along the rows*, the only
//!   direction a disparity is searched in ([`row_contrast`]): the RMS of the horizontal
//!   differences with the noise's share (`2 sigma^2`) removed, in noise sigmas. A vertical
//!   gradient (a clear sky) has a large standard deviation and no contrast along the rows, so
//!   the window's plain standard deviation would rank such windows the wrong way round.
//! - **The votes' margin over their second peak** (the ablation `voting-rival`): the share voting
//!   for the best rival counts against the support. Random votes pile on several peaks; the
//!   votes of a textured window on one. Off by default: it also rejects right windows beside
//!   depth edges, whose second surface has votes of its own.
//!
//! A window at or below [`NOISE_CONTRAST`] keeps [`NOISE_SCALE`] of its possibility, below the
//! acceptance threshold whatever its votes say; from [`FULL_CONTRAST`] the contrast leaves it as
//! it is ([`TextureConfig::factor`]). At or below [`NOISE_CONTRAST`] the votes are random, so the
//! window's own ZNCC peak answers where it is sure ([`super::ambiguity`]): a clear sky's soft
//! clouds are structure at the window's scale, not at a sub-sample's.

use crate::{Error, Rect, Result};

/// Immerkaer's (1996) operator: the difference of two Laplacians, `[1 -2 1; -2 4 -2; 1 -2 1]`. It
/// cancels every locally linear image (a gradient holds no noise), and on white noise of sigma its
/// response has standard deviation `sigma * sqrt(36)` (the sum of the kernel's squares).
const LAPLACIAN_DIFFERENCE: [[f32; 3]; 3] = [[1.0, -2.0, 1.0], [-2.0, 4.0, -2.0], [1.0, -2.0, 1.0]];
/// `sqrt` of the sum of the kernel's squares: the response's sigma per noise sigma.
const KERNEL_NORM: f64 = 6.0;
/// The median of `|x|` for a standard normal x (the MAD's consistency constant): the median of
/// the operator's absolute response, unlike Immerkaer's mean, is not inflated by the minority of
/// pixels on edges and texture.
const NORMAL_MEDIAN_ABS: f64 = 0.674_489_750_196_081_7;
/// Noise below this (grey levels) is taken as this: rounding to 8 bits alone leaves
/// `1 / sqrt(12) ~ 0.29`, and a synthetic image without noise must not make every window look
/// infinitely textured.
const MIN_NOISE_SIGMA: f64 = 0.29;

/// A window of row contrast (noise sigmas, see [`row_contrast`]) at most this holds no texture
/// to match. Half a sigma: the contrast of pure noise, measured over a window of a few hundred
/// pixels with a noise estimate within 15 %, stays below it.
pub(crate) const NOISE_CONTRAST: f64 = 0.5;
/// From this row contrast up the texture leaves the possibility as it is; in between it is
/// scaled in proportion. Richly textured scenes lie far above it, a clear sky below
/// [`NOISE_CONTRAST`].
pub(crate) const FULL_CONTRAST: f64 = 2.0;
/// A window at the noise floor keeps this share of its possibility: below the acceptance
/// threshold [`super::DEFAULT_ACCEPT`] whatever its votes say, and above 0 so that the votes
/// still rank such windows among themselves (some are right by luck).
const NOISE_SCALE: f64 = 0.45;
/// The weight of the best rival peak's votes against the support in the ablation `voting-rival`
/// (0 by default).
pub(crate) const RIVAL_WEIGHT: f64 = 0.5;

/// The texture terms of the voting possibility (see the module docs); the defaults, or an
/// ablation of `eval stereo` ([`super::Ablation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TextureConfig {
    /// Weight of the best rival peak's votes against the support: 0, or [`RIVAL_WEIGHT`].
    pub rival_weight: f64,
    /// At the noise floor the window's ZNCC peak answers rather than the votes' median.
    pub window_at_noise_floor: bool,
}

impl Default for TextureConfig {
    fn default() -> Self {
        Self {
            rival_weight: 0.0,
            window_at_noise_floor: true,
        }
    }
}

impl TextureConfig {
    /// The contrast's term of the possibility: [`NOISE_SCALE`] at or below [`NOISE_CONTRAST`], 1
    /// from [`FULL_CONTRAST`], linear in between; 1 where the contrast is unknown.
    pub fn factor(&self, contrast: Option<f64>) -> f64 {
        let Some(c) = contrast else {
            return 1.0;
        };
        let span = (FULL_CONTRAST - NOISE_CONTRAST).max(f64::MIN_POSITIVE);
        let ramp = ((c - NOISE_CONTRAST) / span).clamp(0.0, 1.0);
        NOISE_SCALE + (1.0 - NOISE_SCALE) * ramp
    }

    /// Whether a window of this row `contrast` holds only sensor noise to its sub-samples, and
    /// the window's own ZNCC peak is to answer ([`Self::window_at_noise_floor`]).
    pub fn window_answers(&self, contrast: Option<f64>) -> bool {
        self.window_at_noise_floor && contrast.is_some_and(|c| c <= NOISE_CONTRAST)
    }
}

/// The sensor noise sigma of a grey image (grey levels): Immerkaer's fast estimate with the
/// median of the absolute response instead of its mean, `median |I * N| / (6 * 0.6745)`, over
/// the interior pixels; at least [`MIN_NOISE_SIGMA`].
pub(crate) fn noise_sigma(grey: &[f32], width: usize, height: usize) -> Result<f64> {
    if width < 3 || height < 3 || grey.len() != width * height {
        return Err(Error::InvalidParameter {
            name: "noise estimate",
            reason: format!(
                "needs a grey image of at least 3 x 3 ({} values for {width} x {height})",
                grey.len()
            ),
        });
    }
    let mut response = Vec::with_capacity((width - 2) * (height - 2));
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let mut v = 0.0f32;
            for (ky, row) in LAPLACIAN_DIFFERENCE.iter().enumerate() {
                let line = &grey[(y + ky - 1) * width + x - 1..][..3];
                v += row[0] * line[0] + row[1] * line[1] + row[2] * line[2];
            }
            response.push(v.abs());
        }
    }
    let mid = response.len() / 2;
    let (_, median, _) = response.select_nth_unstable_by(mid, f32::total_cmp);
    Ok((f64::from(*median) / (KERNEL_NORM * NORMAL_MEDIAN_ABS)).max(MIN_NOISE_SIGMA))
}

/// A window's contrast along the rows in noise sigmas: `sqrt(max(m - n, 0) / n)`, where `m` is
/// the mean square of the differences of horizontally adjacent levels in `rect`, summed over the
/// colour `planes` (each `width` wide), and `n = 2 sum_c sigma_c^2` what the noise of
/// `noise_sigma` (per plane) alone gives them. Colour, because the votes match colour: a red buoy
/// on water of its grey level has contrast. 0 for a window narrower than 2 pixels.
pub(crate) fn row_contrast(planes: &[impl AsRef<[f32]>], width: usize, rect: Rect, noise_sigma: &[f64]) -> f64 {
    if rect.w < 2 || rect.h == 0 {
        return 0.0;
    }
    let mut sum = 0.0f64;
    for plane in planes {
        let plane = plane.as_ref();
        for y in rect.y..rect.bottom() {
            let row = &plane[y * width + rect.x..y * width + rect.right()];
            let s: f32 = row.windows(2).map(|p| (p[1] - p[0]) * (p[1] - p[0])).sum();
            sum += f64::from(s);
        }
    }
    let mean = sum / (rect.h * (rect.w - 1)) as f64;
    let noise: f64 = noise_sigma.iter().map(|s| 2.0 * s * s).sum();
    ((mean - noise).max(0.0) / noise.max(f64::MIN_POSITIVE)).sqrt()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic Gaussian noise of `sigma` on a flat grey `level` (Box-Muller on a hash).
    pub(crate) fn noisy_flat(width: usize, height: usize, level: f32, sigma: f32, seed: u64) -> Vec<f32> {
        let uniform = |i: u64| {
            let mut v = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seed.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            v ^= v >> 29;
            v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
            v ^= v >> 32;
            ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..width * height)
            .map(|i| {
                let (u1, u2) = (uniform(2 * i as u64), uniform(2 * i as u64 + 1));
                let g = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                level + sigma * g as f32
            })
            .collect()
    }

    #[test]
    fn the_noise_estimate_finds_a_known_sigma() {
        for (sigma, seed) in [(2.0f32, 1u64), (5.0, 2), (1.0, 3)] {
            let img = noisy_flat(160, 120, 128.0, sigma, seed);
            let got = noise_sigma(&img, 160, 120).unwrap();
            assert!((got / f64::from(sigma) - 1.0).abs() < 0.15, "sigma {sigma}: {got}");
        }
    }

    #[test]
    fn a_gradient_and_sparse_edges_add_no_noise() {
        // A ramp with a few vertical steps, on noise of sigma 2.
        let (w, h) = (160, 120);
        let mut img = noisy_flat(w, h, 0.0, 2.0, 7);
        for (i, v) in img.iter_mut().enumerate() {
            let (x, y) = (i % w, i / w);
            *v += 40.0 + 0.5 * x as f32 + 0.3 * y as f32 + if (x / 40) % 2 == 0 { 0.0 } else { 60.0 };
        }
        let got = noise_sigma(&img, w, h).unwrap();
        assert!((got / 2.0 - 1.0).abs() < 0.15, "{got}");
    }

    #[test]
    fn a_noiseless_image_keeps_the_floor_and_tiny_images_are_errors() {
        assert_eq!(noise_sigma(&[7.0; 25], 5, 5).unwrap(), MIN_NOISE_SIGMA);
        assert!(noise_sigma(&[1.0; 4], 2, 2).is_err());
        assert!(noise_sigma(&[1.0; 8], 3, 3).is_err());
    }

    #[test]
    fn row_contrast_ignores_vertical_gradients_and_finds_row_texture() {
        let (w, h) = (64, 48);
        let rect = Rect::new(8, 8, 40, 32);
        let noise = noisy_flat(w, h, 0.0, 2.0, 11);
        // A steep vertical gradient (a sky) on noise: no contrast along the rows.
        let sky: Vec<f32> = noise
            .iter()
            .enumerate()
            .map(|(i, n)| 60.0 + 3.0 * (i / w) as f32 + n)
            .collect();
        assert!(row_contrast(std::slice::from_ref(&sky), w, rect, &[2.0]) < NOISE_CONTRAST);
        // Vertical stripes 16 grey levels apart every 4 columns: contrast along the rows.
        let stripes: Vec<f32> = noise
            .iter()
            .enumerate()
            .map(|(i, n)| if (i % w / 4) % 2 == 0 { 100.0 } else { 116.0 } + n)
            .collect();
        assert!(row_contrast(&[stripes], w, rect, &[2.0]) > FULL_CONTRAST);
        assert_eq!(row_contrast(&[sky], w, Rect::new(0, 0, 1, 5), &[2.0]), 0.0);
    }

    #[test]
    fn the_factor_keeps_noise_windows_below_acceptance() {
        let cfg = TextureConfig::default();
        assert_eq!(cfg.factor(None), 1.0);
        assert_eq!(cfg.factor(Some(0.0)), NOISE_SCALE);
        assert_eq!(cfg.factor(Some(FULL_CONTRAST)), 1.0);
        let mid = cfg.factor(Some(0.5 * (NOISE_CONTRAST + FULL_CONTRAST)));
        assert!((mid - 0.5 * (1.0 + NOISE_SCALE)).abs() < 1e-12);
        assert!(cfg.factor(Some(0.0)) < super::super::DEFAULT_ACCEPT);
        assert!(cfg.window_answers(Some(NOISE_CONTRAST)) && !cfg.window_answers(Some(1.0)));
        assert!(!cfg.window_answers(None));
    }
}
