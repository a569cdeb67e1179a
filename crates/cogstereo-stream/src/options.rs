//! What a front end sets over a preset, made into the runner's configuration in one place: the
//! CLI's `--preset`, `--max-k`, `--sampling`, `--max-disparity`, `--table-budget`, `--patience`
//! and `--full-scan-every`, Python's keywords of the same names, and through the CLI the web UI
//! and the node.

use crate::runner::{FullScanEvery, StreamConfig, DEFAULT_FULL_SCAN_EVERY};
use cogstereo::matching::MemoryBudget;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::sampling::SamplingMode;
use cogstereo::tracking::{TrackerConfig, DEFAULT_PATIENCE};

/// The pipeline a front end asks for: a preset, and what it sets over it (`None` keeps the
/// preset's value).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PipelineOverrides {
    pub preset: Preset,
    /// Largest k of the top-down sampling (Eq. 18).
    pub max_k: Option<usize>,
    /// Where recognition looks.
    pub sampling: Option<SamplingMode>,
    /// Largest disparity scanned; the preset leaves it to the calibration.
    pub max_disparity: Option<usize>,
    /// Most memory the matcher's summed-area tables may take per image.
    pub table_budget: Option<MemoryBudget>,
}

impl PipelineOverrides {
    /// The preset with nothing set over it.
    pub fn of(preset: Preset) -> Self {
        Self {
            preset,
            ..Self::default()
        }
    }

    /// The preset's configuration with what is set.
    pub fn config(&self) -> PipelineConfig {
        let mut config = self.preset.config();
        if let Some(k) = self.max_k {
            config.sampling.max_k = k;
        }
        if let Some(mode) = self.sampling {
            config.sampling.mode = mode;
        }
        if self.max_disparity.is_some() {
            config.matching.max_disparity = self.max_disparity;
        }
        if let Some(budget) = self.table_budget {
            config.matching.tables.budget = budget;
        }
        config
    }
}

/// How a stream keeps its tracks, as a front end sets it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrackingOptions {
    /// Missed frames in a row after which a track ends.
    pub patience: usize,
    /// A full scan at least every this many frames (see [`DEFAULT_FULL_SCAN_EVERY`]).
    pub full_scan_every: usize,
}

impl Default for TrackingOptions {
    fn default() -> Self {
        Self {
            patience: DEFAULT_PATIENCE,
            full_scan_every: DEFAULT_FULL_SCAN_EVERY,
        }
    }
}

impl TrackingOptions {
    /// The stream's configuration with `pipeline`: tracks followed by detection only (a
    /// monocular source adds their appearance, [`StreamConfig::monocular`]).
    pub fn config(&self, pipeline: PipelineConfig) -> StreamConfig {
        StreamConfig {
            pipeline,
            tracker: TrackerConfig {
                patience: self.patience,
                ..TrackerConfig::default()
            },
            full_scan_every: FullScanEvery(self.full_scan_every),
            ..StreamConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_set_is_the_preset_and_what_is_set_replaces_its_value() {
        for preset in Preset::ALL {
            assert_eq!(PipelineOverrides::of(preset).config(), preset.config());
        }
        let set = PipelineOverrides {
            preset: Preset::Paper,
            max_k: Some(3),
            sampling: Some(SamplingMode::Pyramid),
            max_disparity: Some(48),
            table_budget: Some(MemoryBudget::from_mib(16)),
        }
        .config();
        let paper = Preset::Paper.config();
        assert_eq!((set.sampling.max_k, set.sampling.mode), (3, SamplingMode::Pyramid));
        assert_eq!(set.matching.max_disparity, Some(48));
        assert_eq!(set.matching.tables.budget, MemoryBudget::from_mib(16));
        assert_eq!((set.features, set.cognition), (paper.features, paper.cognition));
    }

    #[test]
    fn the_default_tracking_is_the_stream_default() {
        let c = TrackingOptions::default().config(PipelineConfig::default());
        assert_eq!(c, StreamConfig::default());
        let c = TrackingOptions {
            patience: 2,
            full_scan_every: 1,
        }
        .config(PipelineConfig::default());
        assert_eq!((c.tracker.patience, c.full_scan_every), (2, FullScanEvery(1)));
    }
}
