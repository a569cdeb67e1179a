//! The pipeline: top-down sampling, features, recognition in the left image, matching in the
//! right, and 3D location, with named presets.

use crate::cognition::{CognitionConfig, Cognizer, NodeMode, DEFAULT_FIELD_SCALE, PAPER_SIGMA_FLOOR};
use crate::features::layout::{DEFAULT_LAYOUT_GRID, DEFAULT_ORIENTATIONS};
use crate::features::{Descriptor, Domain, FeatureConfig, DEFAULT_SAMPLE_SIZE};

/// The default preset's sigma floor: in the normalised layout space a node narrower than this
/// (about a tenth of the typical sibling distance of a session) recognises only itself.
pub const DEFAULT_SIGMA_FLOOR: f64 = 0.1;
use crate::geometry::StereoRig;
use crate::image::ColorImage;
use crate::matching::rig::RigMatcher;
use crate::matching::{Match, MatchConfig, MatchMethod, Sigma0, PAPER_SIGMA0};
use crate::recognition::{detect, Decision, Detection, RecognitionConfig, DEFAULT_P_MIN};
use crate::sampling::{SamplingConfig, SamplingMode};
use crate::{Error, Point3, Rect, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Every stage's parameters. `Default` is the default preset ([`Preset::Default`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PipelineConfig {
    pub sampling: SamplingConfig,
    pub features: FeatureConfig,
    pub cognition: CognitionConfig,
    pub recognition: RecognitionConfig,
    pub matching: MatchConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Preset::Default.config()
    }
}

/// Named configurations. `paper` is the paper-faithful one and must stay as it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Raw hybrid features at 32 x 32 (the paper gives no size; 32 measured as good as 16 and
    /// better than 64), sigma0 = 10, p_min = 0.5, no sigma floor beyond avoiding a division by
    /// zero, forward matching with time-domain features.
    Paper,
    /// The product's defaults.
    #[default]
    Default,
}

impl Preset {
    pub const ALL: [Preset; 2] = [Preset::Paper, Preset::Default];

    pub fn from_name(name: &str) -> Result<Self> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| Error::InvalidParameter {
                name: "preset",
                reason: format!("unknown preset '{name}': expected one of paper, default"),
            })
    }

    pub const fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Default => "default",
        }
    }

    pub fn config(self) -> PipelineConfig {
        match self {
            Preset::Paper => PipelineConfig {
                sampling: SamplingConfig::default(),
                features: FeatureConfig {
                    domain: Domain::Hybrid,
                    size: Some(DEFAULT_SAMPLE_SIZE),
                    descriptor: Descriptor::Statistics,
                },
                cognition: CognitionConfig {
                    sigma_floor: PAPER_SIGMA_FLOOR,
                    mode: NodeMode::PerSession,
                    ..CognitionConfig::default()
                },
                recognition: RecognitionConfig {
                    p_min: DEFAULT_P_MIN,
                    ..RecognitionConfig::default()
                },
                matching: MatchConfig {
                    method: MatchMethod::Forward,
                    domain: Domain::Time,
                    sigma0: Sigma0::Fixed(PAPER_SIGMA0),
                    reject_range_edge: false,
                    ..MatchConfig::default()
                },
            },
            // Each setting and its reason: docs/EVALUATION.md, "The default preset".
            Preset::Default => PipelineConfig {
                // A scan at the taught sizes finds an entity anywhere; the pyramid scan
                // (`--sampling pyramid`) is not yet as good (docs/EVALUATION.md, "Detection").
                sampling: SamplingConfig {
                    mode: SamplingMode::Scan,
                    ..SamplingConfig::default()
                },
                // The paper's statistics on a 4 x 4 sub-grid with each cell's histogram of 9
                // gradient orientations (better than the structure tensor in every recognition
                // measure, and on the EuRoC stream once a track's last box is scored as a window
                // of its own: docs/EVALUATION.md), normalised per sample, plus the
                // log-compressed frequency statistics (both domains kept).
                features: FeatureConfig {
                    domain: Domain::Hybrid,
                    size: Some(DEFAULT_SAMPLE_SIZE),
                    descriptor: Descriptor::Layout {
                        grid: DEFAULT_LAYOUT_GRID,
                        orientations: DEFAULT_ORIENTATIONS,
                    },
                },
                // A node per sample, fields from the session's own spacing, shrunk on conflict.
                cognition: CognitionConfig {
                    sigma_floor: DEFAULT_SIGMA_FLOOR,
                    mode: NodeMode::PerSample,
                    field_scale: DEFAULT_FIELD_SCALE,
                },
                // The RCE network's three answers; an uncertain vector takes the nearest label.
                recognition: RecognitionConfig {
                    decision: Decision::Nearest,
                    ..RecognitionConfig::default()
                },
                // Voting: every pixel's sub-sample votes, left-right checked, sub-pixel.
                matching: MatchConfig {
                    method: MatchMethod::Voting,
                    ..MatchConfig::default()
                },
            },
        }
    }

    pub fn features(self) -> FeatureConfig {
        self.config().features
    }

    pub fn cognition(self) -> CognitionConfig {
        self.config().cognition
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One entity found in the left image, matched in the right and placed in 3D.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Located {
    pub detection: Detection,
    #[serde(rename = "match")]
    pub matched: Match,
    /// The window centre in the left camera's frame; `None` without a calibration or when the
    /// disparity gives no finite depth.
    pub point: Option<Point3>,
}

/// The whole pipeline over one stereo pair: recognise every learnt entity in the left image
/// (top-down sampling up to max_k), match each detection along its epipolar line, locate it.
pub fn locate(
    left: &ColorImage,
    right: &ColorImage,
    rig: Option<&StereoRig>,
    cognizers: &[Cognizer],
    config: &PipelineConfig,
) -> Result<Vec<Located>> {
    left.check_same_size(right)?;
    // The matcher's tables do not depend on the detections: with two threads they are built
    // (a raw pair rectified first) while the samples are recognised.
    let (detections, matcher) = rayon::join(
        || detect(left, cognizers, &config.sampling, &config.recognition),
        || RigMatcher::new(left, right, rig, config.matching),
    );
    let (detections, matcher) = (detections?, matcher?);
    let windows: Vec<Rect> = detections.iter().map(|d| d.rect).collect();
    matcher.prepare_windows(&windows)?;
    detections
        .into_par_iter()
        .map(|d| {
            let m = matcher.match_window(d.rect, None)?;
            Ok(Located {
                detection: d,
                matched: m.matched,
                point: m.point,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_by_name() {
        assert_eq!(Preset::from_name("paper").unwrap(), Preset::Paper);
        assert!(Preset::from_name("nope").unwrap_err().to_string().contains("nope"));
        let p = Preset::Paper.config();
        assert_eq!(p.matching.sigma0, Sigma0::Fixed(10.0));
        assert_eq!(p.recognition.p_min, 0.5);
        assert_eq!(p.features.size, Some(DEFAULT_SAMPLE_SIZE));
        assert_eq!(p.features.domain, Domain::Hybrid);
    }

    #[test]
    fn the_default_config_is_the_default_preset() {
        assert_eq!(PipelineConfig::default(), Preset::Default.config());
        assert_ne!(PipelineConfig::default(), Preset::Paper.config());
    }
}
