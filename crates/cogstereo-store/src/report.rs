//! What the tools print of a knowledge base: one JSON shape and one line of text per entity and
//! per session's node, shared by `entities`, `kb list`, the web UI and the Python bindings.

use crate::model::{EntityInfo, SessionId, SessionInfo, Timestamp};
use serde::Serialize;

/// One session's node (Eq. 16-17), as `entities` and `kb list` print it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeSummary {
    pub session: SessionId,
    pub created: Timestamp,
    pub preset: String,
    pub negative: bool,
    pub samples: usize,
    pub sigma: f64,
    pub cosine_spread: f64,
    pub dimension: usize,
}

impl NodeSummary {
    pub fn of(s: &SessionInfo) -> Self {
        Self {
            session: s.id,
            created: s.created,
            preset: s.preset.clone(),
            negative: s.negative,
            samples: s.node.samples,
            sigma: s.node.sigma,
            cosine_spread: s.node.cosine_spread,
            dimension: s.node.centre.len(),
        }
    }

    pub fn text(&self) -> String {
        format!(
            "session {:>4}  {}  {:>3} samples  sigma {:<10} preset {}{}",
            self.session,
            self.created,
            self.samples,
            short(self.sigma),
            self.preset,
            if self.negative { "  (counter-example)" } else { "" }
        )
    }
}

/// One entity and its nodes, as `entities --json` prints it and `kb list` counts it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EntitySummary {
    pub label: String,
    pub created: Timestamp,
    pub notes: String,
    /// Positive sessions: the nodes of the cognizer.
    pub node_count: usize,
    pub negative_count: usize,
    pub sample_count: usize,
    pub nodes: Vec<NodeSummary>,
}

impl EntitySummary {
    pub fn of(e: &EntityInfo) -> Self {
        Self {
            label: e.label.clone(),
            created: e.created,
            notes: e.notes.clone(),
            node_count: e.positive().count(),
            negative_count: e.negative().count(),
            sample_count: e.sessions.iter().map(|s| s.node.samples).sum(),
            nodes: e.sessions.iter().map(NodeSummary::of).collect(),
        }
    }

    /// One line: label and counts.
    pub fn text(&self) -> String {
        format!(
            "{}: {} node(s), {} counter-example(s), {} sample(s), since {}",
            self.label, self.node_count, self.negative_count, self.sample_count, self.created
        )
    }
}

/// A number for reading: four decimals, or scientific notation when that would show only zeros.
pub fn short(x: f64) -> String {
    if x == 0.0 || x.abs() >= SHORT_SCIENTIFIC_BELOW {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// Below this magnitude [`short`] switches to scientific notation.
const SHORT_SCIENTIFIC_BELOW: f64 = 1e-3;
