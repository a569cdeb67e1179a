//! The named recognition methods: the presets, the ablation steps between them, and how a list
//! of names is parsed.

use crate::error::{find_method, names_of};
use crate::Result;
use cogstereo::features::Descriptor;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::recognition::Decision;

/// The recognition method of `cogstereo recognize` without `--preset`.
pub const DEFAULT_RECOGNITION_METHOD: &str = "default";
/// Baseline names.
pub const NN_FEATURES: &str = "1nn-features";
pub const NN_PIXELS: &str = "1nn-pixels";
pub const NEAREST_MEAN: &str = "nearest-mean";
pub const HOG_LOGREG: &str = "hog+logreg";
/// The number of baselines, which run beside every selection of methods.
pub const BASELINES: usize = 4;

/// A named recognition method: a row of [`RECOGNITION_METHODS`].
#[derive(Debug, Clone, Copy)]
pub struct RecognitionMethod {
    pub name: &'static str,
    /// One line for reports and `cogstereo eval methods`.
    pub summary: &'static str,
    /// Features, cognition and recognition stages (a function, so that preset rows follow the
    /// presets as they change).
    pub config: fn() -> PipelineConfig,
    /// Whether the learnt nodes' fields shrink where they overlap another label
    /// ([`resolve_conflicts`](cogstereo::cognition::resolve_conflicts), which changes only per-sample nodes).
    pub resolve_conflicts: bool,
}

/// The paper preset with the default preset's descriptor: the first ablation step.
fn paper_with_layout() -> PipelineConfig {
    PipelineConfig {
        features: Preset::Default.features(),
        ..Preset::Paper.config()
    }
}

/// The default preset with each cell's structure tensor instead of its orientation histogram
/// (the default until the histograms passed the stream tests).
pub fn default_with_tensor() -> PipelineConfig {
    let mut cfg = Preset::Default.config();
    if let Descriptor::Layout { orientations, .. } = &mut cfg.features.descriptor {
        *orientations = 0;
    }
    cfg
}

/// The default preset deciding by Eq. 19 (the highest P) instead of the three answers.
fn default_by_eq19() -> PipelineConfig {
    let mut cfg = Preset::Default.config();
    cfg.recognition.decision = Decision::HighestPossibility;
    cfg
}

/// The presets and the ablation steps from `paper` to `default`, each changing one thing.
pub const RECOGNITION_METHODS: &[RecognitionMethod] = &[
    RecognitionMethod {
        name: "paper",
        summary: "paper preset: 48 raw hybrid statistics at 32x32, one node per session, sigma0 = 10, p_min 0.5",
        config: || Preset::Paper.config(),
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "paper+layout",
        summary: "ablation: paper preset on the default descriptor (4x4 layout with orientation + log frequency \
                  statistics), still one node per session",
        config: paper_with_layout,
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "layout+per-sample",
        summary: "ablation: the default's features and per-sample nodes (field 1.05 x leave-one-out spacing, \
                  floor 0.1), fields not shrunk on conflict, Eq. 19's highest P decides",
        config: default_by_eq19,
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "rce-eq19",
        summary: "ablation: + classic RCE fields, bounded by the nearest node of another label (minimum field \
                  0.1, degenerated there); Eq. 19's highest P still decides",
        config: default_by_eq19,
        resolve_conflicts: true,
    },
    RecognitionMethod {
        name: DEFAULT_RECOGNITION_METHOD,
        summary: "the default preset: + the three answers (identified, uncertain: the nearest label, unknown)",
        config: || Preset::Default.config(),
        resolve_conflicts: true,
    },
    RecognitionMethod {
        name: "default-tensor",
        summary: "ablation: the default with each cell's structure tensor (Ch^2, Cv^2, Ch Cv per channel) instead of \
                  its histogram of 9 gradient orientations (the former default)",
        config: default_with_tensor,
        resolve_conflicts: true,
    },
];

/// The names of the table, comma-separated, for messages.
pub fn recognition_method_names() -> String {
    names_of(RECOGNITION_METHODS, |m| m.name)
}

/// Looks a method up by name.
pub fn recognition_method(name: &str) -> Result<&'static RecognitionMethod> {
    find_method(RECOGNITION_METHODS, name, |m| m.name)
}

/// The row that evaluates `preset` as `cogstereo recognize --preset` runs it.
pub fn preset_method(preset: Preset) -> Result<&'static RecognitionMethod> {
    recognition_method(preset.name())
}

/// The rows of every preset, in [`Preset::ALL`]'s order: what runs without `--methods`.
pub fn preset_methods() -> Vec<&'static RecognitionMethod> {
    Preset::ALL.iter().filter_map(|p| preset_method(*p).ok()).collect()
}

/// Parses a comma-separated list of method names; `all` is the whole table, an empty list the
/// presets ([`preset_methods`]).
pub fn parse_recognition_methods(list: &str) -> Result<Vec<&'static RecognitionMethod>> {
    let names: Vec<&str> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if names.is_empty() {
        return Ok(preset_methods());
    }
    if names == ["all"] {
        return Ok(RECOGNITION_METHODS.iter().collect());
    }
    names.into_iter().map(recognition_method).collect()
}
