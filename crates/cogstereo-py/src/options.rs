//! The pipeline options that `locate`, `run` and `KnowledgeBase.recognize` take as keywords:
//! the CLI's `--preset`, `--max-k`, `--sampling`, `--max-disparity` and `--table-budget`.

use crate::error::{BindError, Result};
use cogstereo::matching::MemoryBudget;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::sampling::SamplingMode;

/// The CLI's pipeline options; `None` keeps the preset's value.
#[derive(Debug, Clone, Default)]
pub struct PipelineOptions<'a> {
    pub preset: &'a str,
    pub max_k: Option<usize>,
    pub sampling: Option<&'a str>,
    pub max_disparity: Option<usize>,
    pub table_budget: Option<usize>,
}

impl PipelineOptions<'_> {
    /// The preset's configuration with the options given, as `PipelineArgs::config` builds it.
    pub fn config(&self) -> Result<PipelineConfig> {
        let mut config = Preset::from_name(self.preset)?.config();
        if let Some(k) = self.max_k {
            config.sampling.max_k = k;
        }
        if let Some(mode) = self.sampling {
            config.sampling.mode = mode
                .parse::<SamplingMode>()
                .map_err(|e| BindError::argument("sampling", e))?;
        }
        if self.max_disparity.is_some() {
            config.matching.max_disparity = self.max_disparity;
        }
        if let Some(mib) = self.table_budget {
            config.matching.tables.budget = MemoryBudget::from_mib(mib);
        }
        Ok(config)
    }
}
