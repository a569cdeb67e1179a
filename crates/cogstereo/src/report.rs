//! What the tools print: one JSON shape and one line of text per result, shared by the CLI, the
//! web UI, the Python bindings and the robot node, so that every front end says the same thing.

use crate::matching::rig::RigMatch;
use crate::pipeline::Located;
use crate::recognition::{Detection, Possibility};
use crate::sampling::{Cell, Grid};
use crate::Rect;
use serde::{Deserialize, Serialize};

/// A detection as reported: `k`, `grid` and `cell` only for a top-down sample (section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionReport {
    pub label: String,
    /// Eq. 19: the possibility of the best node of the label.
    pub possibility: Possibility,
    pub rect: Rect,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<Grid>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<Cell>,
    /// Degrees (anticlockwise) the entity is turned from how it was taught, when it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turned: Option<i32>,
}

impl From<&Detection> for DetectionReport {
    fn from(d: &Detection) -> Self {
        Self {
            label: d.label.clone(),
            possibility: d.possibility,
            rect: d.rect,
            k: d.sample.map(|s| s.k),
            grid: d.sample.map(|s| s.grid),
            cell: d.sample.map(|s| s.cell),
            turned: Some(d.turn.degrees()).filter(|&t| t != 0),
        }
    }
}

impl DetectionReport {
    /// One line: label, possibility, box, and the sample or turn when there is one.
    pub fn text(&self) -> String {
        let mut line = format!("{} P={:.3} {}", self.label, self.possibility.0, self.rect);
        if let Some(t) = self.turned {
            line.push_str(&format!(" turned {t:+} deg"));
        }
        if let (Some(k), Some(g), Some(c)) = (self.k, self.grid, self.cell) {
            line.push_str(&format!(" (k={k} grid {}x{} cell ({}, {}))", g.dv, g.dh, c.row, c.col));
        }
        line
    }
}

/// A located detection as reported (`locate`, `demo`): the detection, flattened, and its match
/// along the epipolar line with the 3D point (section 10).
#[derive(Debug, Clone, Serialize)]
pub struct LocatedReport {
    #[serde(flatten)]
    pub detection: DetectionReport,
    #[serde(rename = "match")]
    pub matched: RigMatch,
}

impl From<&Located> for LocatedReport {
    fn from(l: &Located) -> Self {
        Self {
            detection: DetectionReport::from(&l.detection),
            matched: RigMatch {
                matched: l.matched.clone(),
                rectified_rect: None,
                point: l.point,
                depth_sigma: None,
            },
        }
    }
}

impl LocatedReport {
    /// Two lines: the detection, then its match.
    pub fn text(&self) -> String {
        format!("{}\n    {}", self.detection.text(), self.matched.text())
    }
}

impl RigMatch {
    /// One line: the windows, disparity, possibility, the decision and the 3D point.
    pub fn text(&self) -> String {
        let m = &self.matched;
        let point = match (self.point, self.depth_sigma) {
            (Some(p), Some(s)) => format!("X={:.3} Y={:.3} Z={:.3} (+-{s:.3})", p.x, p.y, p.z),
            (Some(p), None) => format!("X={:.3} Y={:.3} Z={:.3}", p.x, p.y, p.z),
            _ => "no 3D point".into(),
        };
        format!(
            "{} -> {} disparity {:.2} possibility {:.3} {}{} ({}), {point}",
            m.rect,
            m.match_rect,
            m.disparity,
            m.possibility.0,
            if m.accepted { "accepted" } else { "rejected" },
            if m.at_range_edge {
                " at the edge of the range"
            } else {
                ""
            },
            m.method
        )
    }
}
