//! The pipeline options that `locate`, `run` and `KnowledgeBase.recognize` take as keywords:
//! the CLI's `--preset`, `--max-k`, `--sampling`, `--max-disparity` and `--table-budget`.

use crate::error::{BindError, Result};
use cogstereo::matching::MemoryBudget;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::sampling::SamplingMode;
use cogstereo_stream::PipelineOverrides;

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
        let sampling = self
            .sampling
            .map(|mode| {
                mode.parse::<SamplingMode>()
                    .map_err(|e| BindError::argument("sampling", e))
            })
            .transpose()?;
        let overrides = PipelineOverrides {
            preset: Preset::from_name(self.preset)?,
            max_k: self.max_k,
            sampling,
            max_disparity: self.max_disparity,
            table_budget: self.table_budget.map(MemoryBudget::from_mib),
        };
        Ok(overrides.config())
    }
}
