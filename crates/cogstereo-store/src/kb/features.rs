//! The one feature configuration a knowledge base is learnt with.

use super::KnowledgeBase;
use crate::error::StoreError;
use cogstereo::features::FeatureConfig;
use rusqlite::{Connection, OptionalExtension};
use std::path::Path;

impl KnowledgeBase {
    /// The feature configuration the knowledge base was learnt with; `None` while it is empty.
    pub fn feature_config(&self) -> Result<Option<FeatureConfig>, StoreError> {
        kb_feature_config(&self.conn, &self.path)
    }

    /// Errors, naming both, unless `config` is the knowledge base's configuration (an empty
    /// knowledge base accepts any).
    pub fn check_features(&self, config: &FeatureConfig) -> Result<(), StoreError> {
        check_features(&self.conn, &self.path, config)
    }
}

pub(super) fn parse_config(path: &Path, json: &str) -> Result<FeatureConfig, StoreError> {
    serde_json::from_str(json).map_err(|e| StoreError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("a stored feature configuration is unreadable ({e}): {json}"),
    })
}

pub(super) fn incompatible(path: &Path, kb: &FeatureConfig, given: &FeatureConfig) -> StoreError {
    let (mut kb_s, mut given_s) = (kb.to_string(), given.to_string());
    if kb_s == given_s {
        // Differences the display does not show: name them in full.
        kb_s = serde_json::to_string(kb).unwrap_or(kb_s);
        given_s = serde_json::to_string(given).unwrap_or(given_s);
    }
    StoreError::IncompatibleConfig {
        path: path.to_path_buf(),
        kb: kb_s,
        given: given_s,
    }
}

fn kb_feature_config(conn: &Connection, path: &Path) -> Result<Option<FeatureConfig>, StoreError> {
    let json: Option<String> = conn
        .query_row("SELECT features FROM nodes LIMIT 1", [], |r| r.get(0))
        .optional()
        .map_err(|e| StoreError::sqlite(path, "read the feature configuration", e))?;
    json.map(|j| parse_config(path, &j)).transpose()
}

pub(super) fn check_features(conn: &Connection, path: &Path, config: &FeatureConfig) -> Result<(), StoreError> {
    match kb_feature_config(conn, path)? {
        Some(kb) if kb != *config => Err(incompatible(path, &kb, config)),
        _ => Ok(()),
    }
}
