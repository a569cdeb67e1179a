//! Training samples of an entity, cut out of synthetic scenes of their own.

use super::{generate, pixel_rect, ObjectKind, SceneConfig};
use crate::image::ColorImage;
use crate::sampling::{top_down, SamplingConfig};
use crate::{Error, Rect, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which window of a training image becomes the training sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CropStyle {
    /// The top-down sample (section 5, Eq. 1) that best covers the object (highest IoU with its
    /// box): the kind of window recognition will judge in a new scene, background included. This
    /// is how the paper's ten training samples per entity are read here (section 11): samples of
    /// training images, labelled. Measured better than hand crops (see the synthetic pipeline
    /// test): recognition compares whole grid cells, not tight boxes.
    TopDown(SamplingConfig),
    /// The object's box with this share of its width and height added on each side: a person's
    /// hand crop.
    Margin(f64),
}

impl Default for CropStyle {
    fn default() -> Self {
        CropStyle::TopDown(SamplingConfig::default())
    }
}

impl CropStyle {
    /// The training window of `object` in a `width` x `height` image.
    fn window(&self, object: Rect, width: usize, height: usize) -> Result<Rect> {
        match *self {
            CropStyle::TopDown(sampling) => top_down(width, height, &sampling)
                .into_iter()
                .map(|s| s.rect)
                .filter(|r| r.iou(&object) > 0.0)
                .max_by(|a, b| a.iou(&object).total_cmp(&b.iou(&object)))
                .ok_or_else(|| Error::InvalidParameter {
                    name: "crop style",
                    reason: format!("no top-down sample up to k = {} overlaps {object}", sampling.max_k),
                }),
            CropStyle::Margin(m) if m >= 0.0 && m.is_finite() => {
                let (mx, my) = (m * object.w as f64, m * object.h as f64);
                let b = [
                    object.x as f64 - mx,
                    object.y as f64 - my,
                    object.right() as f64 + mx,
                    object.bottom() as f64 + my,
                ];
                Ok(pixel_rect(b, width, height))
            }
            CropStyle::Margin(m) => Err(Error::InvalidParameter {
                name: "crop margin",
                reason: format!("{m} must be finite and not negative"),
            }),
        }
    }
}

/// How training samples of an entity are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainingConfig {
    /// The paper trains each entity on ten samples (section 11).
    pub samples: usize,
    /// Seeds the training scenes; they are mixed so they never coincide with a small test seed.
    pub seed: u64,
    pub crop: CropStyle,
    /// Scene brightness is drawn uniformly from this range for each sample.
    pub illumination: [f32; 2],
    /// Everything else about the training scenes (size, noise).
    pub scene: SceneConfig,
}

/// The paper's ten samples per entity.
pub const DEFAULT_TRAINING_SAMPLES: usize = 10;
/// +-20 % light: morning to noon.
pub const DEFAULT_TRAINING_ILLUMINATION: [f32; 2] = [0.8, 1.2];
/// Mixed into training seeds (SplitMix64's increment) to keep them apart from test seeds.
const TRAINING_SEED_MIX: u64 = 0x9E37_79B9_7F4A_7C15;

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            samples: DEFAULT_TRAINING_SAMPLES,
            seed: 0,
            crop: CropStyle::default(),
            illumination: DEFAULT_TRAINING_ILLUMINATION,
            scene: SceneConfig::default(),
        }
    }
}

/// Training samples of one entity, cut (see [`CropStyle`]) out of the left image of `samples`
/// scenes with their own seeds, so that position, depth (hence scale), background, waves, noise
/// and light all vary.
pub fn training_crops(kind: ObjectKind, config: &TrainingConfig) -> Result<Vec<ColorImage>> {
    let [lo, hi] = config.illumination;
    if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "training illumination",
            reason: format!("{lo}..{hi} must be positive and ordered"),
        });
    }
    let mut light = ChaCha8Rng::seed_from_u64(config.seed ^ TRAINING_SEED_MIX);
    (0..config.samples as u64)
        .map(|i| {
            let seed = config.seed.wrapping_add(i + 1).wrapping_mul(TRAINING_SEED_MIX);
            let illumination = if hi > lo { light.random_range(lo..hi) } else { lo };
            let scene = generate(&SceneConfig {
                seed,
                illumination,
                ..config.scene
            })?;
            let obj = scene
                .object(kind)
                .ok_or_else(|| Error::UnknownLabel(kind.label().to_string()))?;
            let window = config
                .crop
                .window(obj.rect_left, scene.left.width(), scene.left.height())?;
            scene.left.crop(window)
        })
        .collect()
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_crops_vary_and_hold_the_entity() {
        for crop in [CropStyle::default(), CropStyle::Margin(0.25)] {
            let crops = training_crops(
                ObjectKind::RedBuoy,
                &TrainingConfig {
                    crop,
                    ..TrainingConfig::default()
                },
            )
            .unwrap();
            assert_eq!(crops.len(), DEFAULT_TRAINING_SAMPLES);
            let sizes: std::collections::BTreeSet<(usize, usize)> =
                crops.iter().map(|c| (c.width(), c.height())).collect();
            assert!(sizes.len() > 2, "{crop:?}: the window should vary: {sizes:?}");
            for c in &crops {
                // At least a tenth of every sample is buoy red.
                let red = (0..c.width() * c.height())
                    .filter(|i| c.plane(0)[*i] > c.plane(1)[*i] + 80.0)
                    .count();
                assert!(
                    red * 10 > c.width() * c.height(),
                    "{crop:?}: {red} red pixels of {}x{}",
                    c.width(),
                    c.height()
                );
            }
        }
    }
    #[test]
    fn bad_training_configs_are_errors() {
        let bad = TrainingConfig {
            illumination: [1.2, 0.8],
            ..TrainingConfig::default()
        };
        assert!(training_crops(ObjectKind::Cross, &bad).is_err());
        let bad = TrainingConfig {
            crop: CropStyle::Margin(-1.0),
            ..TrainingConfig::default()
        };
        assert!(training_crops(ObjectKind::Cross, &bad).is_err());
    }
}
