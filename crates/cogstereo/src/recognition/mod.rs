//! Recognition with the possibility function (section 9, Eq. 18-19).

pub mod calibration;
pub mod possibility;
pub mod pyramid;
pub mod scan;
pub mod suppression;

pub use possibility::*;
pub use suppression::*;

use crate::cognition::Cognizer;
use crate::features::{extract_each, FeatureConfig};
use crate::image::{ColorImage, QuarterTurn};
use crate::sampling::{top_down, Sample, SamplingConfig, SamplingMode};
use crate::{Rect, Result};
use serde::{Deserialize, Serialize};

/// The paper's minimum acceptable possibility (Eq. 19).
pub const DEFAULT_P_MIN: f64 = 0.5;

/// Parameters of the recognition stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecognitionConfig {
    /// p_min of Eq. 19: P = p_min means "not this entity".
    pub p_min: f64,
    /// IoU above which overlapping detections of one label are suppressed.
    pub nms_iou: f64,
    /// How the label of one vector is chosen (scene detections keep Eq. 19's winner).
    #[serde(default)]
    pub decision: Decision,
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        Self {
            p_min: DEFAULT_P_MIN,
            nms_iou: DEFAULT_NMS_IOU,
            decision: Decision::HighestPossibility,
        }
    }
}

/// An entity found in a scene: where, how possible, and for a top-down sample which one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub label: String,
    pub possibility: Possibility,
    /// The found box in the image's pixels.
    pub rect: Rect,
    /// The top-down sample (k, grid, cell) the box is, when it is one; `None` for a scanned box.
    pub sample: Option<Sample>,
    /// How the entity is turned in the box, relative to how it was taught.
    #[serde(default)]
    pub turn: QuarterTurn,
}

/// Scene recognition as `sampling.mode` says: the paper's top-down samples
/// ([`detect_top_down`]) or a scan at the taught sizes ([`scan::detect_scan`]). Detections come
/// sorted by decreasing P.
pub fn detect(
    img: &ColorImage,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    detect_seeded(img, cognizers, sampling, config, &[], None)
}

/// [`detect`], a scan also scoring and refining each of `seeds` (top-down sampling has no windows
/// to add them to).
fn detect_seeded(
    img: &ColorImage,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
    seeds: &[Rect],
    near: Option<&scan::Near>,
) -> Result<Vec<Detection>> {
    match sampling.mode {
        SamplingMode::TopDown => detect_top_down(img, cognizers, sampling, config),
        SamplingMode::Scan | SamplingMode::Pyramid => scan::detect_scan(img, cognizers, sampling, config, seeds, near),
    }
}

/// [`detect`] inside `region` of the image only, the boxes given in the image's pixels: a
/// tracked entity's narrowed search. A box inside the region gets the descriptor it gets in the
/// whole image (each window is normalised on its own; only the cheap stage's smoothing differs,
/// on the region's outermost pixels), so this finds what a full scan finds there, in the time
/// the region's area takes.
///
/// `expected`, a box of the image where the entity is expected (a track's last one), is scored
/// and refined as a window of its own when it lies inside the region (a scan's; top-down
/// sampling has no windows to add). The region's window grid starts at its corner and may miss
/// the entity's box; refined from a window nearby, a self-similar entity (a chessboard) can then
/// end on a part of itself.
pub fn detect_within(
    img: &ColorImage,
    region: Rect,
    expected: Option<Rect>,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    within(img, region, expected, None, cognizers, sampling, config)
}

/// [`detect_within`] for a tracked entity last seen at `last`: a window scan looks only at the
/// windows near `last`'s size, and hands fewer on ([`scan::NearScan`]), not at every taught
/// size from 0.5x to 2x; `last` is scored and refined as a window of its own. Top-down sampling
/// ignores `near`.
pub fn detect_tracked(
    img: &ColorImage,
    region: Rect,
    last: Rect,
    near: scan::NearScan,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    let near = scan::Near {
        size: crate::Extent::new(last.w, last.h),
        scan: near,
    };
    within(img, region, Some(last), Some(&near), cognizers, sampling, config)
}

fn within(
    img: &ColorImage,
    region: Rect,
    expected: Option<Rect>,
    near: Option<&scan::Near>,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    let crop = img.crop(region)?;
    // In the crop's pixels; one that leaves the crop to the right or below is dropped by the
    // scan, as any window that does not fit.
    let seeds: Vec<Rect> = expected
        .and_then(|e| {
            Some(Rect::new(
                e.x.checked_sub(region.x)?,
                e.y.checked_sub(region.y)?,
                e.w,
                e.h,
            ))
        })
        .into_iter()
        .collect();
    let mut found = detect_seeded(&crop, cognizers, sampling, config, &seeds, near)?;
    for d in &mut found {
        d.rect.x += region.x;
        d.rect.y += region.y;
        if let Some(s) = &mut d.sample {
            s.rect = d.rect;
        }
    }
    Ok(found)
}

/// Scene recognition by top-down sampling up to `sampling.max_k`, keeping every sample whose best P
/// exceeds p_min; then, per label, of two samples with IoU above `nms_iou` the higher P is kept.
/// Detections come sorted by decreasing P.
pub fn detect_top_down(
    img: &ColorImage,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    let samples = top_down(img.width(), img.height(), sampling);
    let rects: Vec<Rect> = samples.iter().map(|s| s.rect).collect();
    // Cognizers learnt with different feature configurations each need their own vectors.
    let mut configs: Vec<FeatureConfig> = Vec::new();
    for c in cognizers {
        if !configs.contains(&c.features) {
            configs.push(c.features);
        }
    }
    let mut found = Vec::new();
    for fc in configs {
        let group: Vec<Cognizer> = cognizers.iter().filter(|c| c.features == fc).cloned().collect();
        let recognizer = Recognizer::new(&group, config)?;
        let hits = extract_each(img, &rects, &fc, |s, f| {
            Ok(recognizer.best(&f)?.map(|(i, possibility)| Detection {
                label: group[i].label.clone(),
                possibility,
                rect: samples[s].rect,
                sample: Some(samples[s]),
                turn: QuarterTurn::None,
            }))
        })?;
        found.extend(hits.into_iter().flatten());
    }
    Ok(suppress_overlaps(found, config.nms_iou))
}
