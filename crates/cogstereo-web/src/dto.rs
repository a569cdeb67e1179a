//! The JSON shapes of the API that are the web UI's own (frames, the player, Inspect); the
//! shapes the CLI prints too (entities, detections, lessons) come from the libraries. Plain
//! types so that the OpenAPI document describes them exactly.

use crate::state::Player;
use cogstereo::Rect;
use cogstereo_stream::{FrameReport, TrackedDetection};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A box `[x, y, w, h]` in pixels.
pub type BoxPx = [usize; 4];

fn px(r: Rect) -> BoxPx {
    [r.x, r.y, r.w, r.h]
}

/// `GET /api/health`.
#[derive(Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// Always "ok".
    pub status: String,
}

/// One detection of a frame: found in the left image, matched in the right, located.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FrameDetection {
    /// The entity's track id (from 1), kept from frame to frame while it is seen.
    pub track: u64,
    pub label: String,
    /// The box in the left image, `[x, y, w, h]`.
    #[schema(value_type = Vec<usize>)]
    pub rect: BoxPx,
    /// Eq. 19: how possible the label is for the box, from p_min to 1.
    pub possibility: f64,
    /// The matched box in the right image; `null` when it could not be matched.
    #[schema(value_type = Option<Vec<usize>>)]
    pub match_rect: Option<BoxPx>,
    /// x_left - x_right in the rectified pair, in pixels.
    pub disparity: Option<f64>,
    /// How possible the match is (section 10).
    pub match_possibility: Option<f64>,
    /// Whether the match is accepted (else no 3D point is trusted).
    pub accepted: bool,
    /// `[X, Y, Z]` in the left camera's frame, in the calibration's units; `null` without a
    /// calibration or a finite depth.
    #[schema(value_type = Option<Vec<f64>>)]
    pub point: Option<[f64; 3]>,
}

impl From<TrackedDetection> for FrameDetection {
    fn from(d: TrackedDetection) -> Self {
        Self {
            track: d.track.0,
            label: d.label,
            rect: px(d.rect),
            possibility: d.possibility.0,
            match_rect: d.match_rect.map(px),
            disparity: d.disparity,
            match_possibility: d.match_possibility.map(|p| p.0),
            accepted: d.accepted,
            point: d.point.map(|p| [p.x, p.y, p.z]),
        }
    }
}

/// What one frame gave.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FrameResult {
    pub frame: usize,
    /// Seconds since the first frame, where the source has timestamps.
    pub time: Option<f64>,
    /// Reading, detection, matching and tracking of this frame, in ms.
    pub ms: f64,
    /// Whether the whole image was scanned (else only where the tracks were).
    pub full_scan: bool,
    pub detections: Vec<FrameDetection>,
}

impl FrameResult {
    pub fn new(frame: usize, time: Option<f64>, ms: f64, report: FrameReport) -> Self {
        Self {
            frame,
            time,
            ms,
            full_scan: report.full_scan,
            detections: report.detections.into_iter().map(FrameDetection::from).collect(),
        }
    }
}

/// The player, as `GET /api/player` gives it and every page hears it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct PlayerState {
    pub playing: bool,
    pub frame: usize,
    pub frames: usize,
}

impl PlayerState {
    pub fn of(p: Player, frames: usize) -> Self {
        Self {
            playing: p.playing,
            frame: p.frame,
            frames,
        }
    }
}

/// What to do with the player.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlayerAction {
    Play,
    Pause,
    /// The next frame, paused.
    Step,
    /// Frame `frame`, paused.
    Seek,
}

/// `POST /api/player`.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema)]
pub struct PlayerCommand {
    pub action: PlayerAction,
    /// For `seek`: the frame, from 0.
    pub frame: Option<usize>,
}

/// `POST /api/entities/{label}/rename`.
#[derive(Debug, Clone, Deserialize, ToSchema)]
pub struct Rename {
    /// The new label.
    pub to: String,
}

/// What a write did, and the knowledge base's version after it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Changed {
    /// One line saying what changed.
    pub done: String,
    pub version: u64,
}

/// `POST /api/learn`'s answer: the lesson, then this frame looked at with what was learnt.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LearnAnswer {
    /// As `cogstereo learn --json` prints it.
    #[schema(value_type = Object)]
    pub learnt: serde_json::Value,
    pub version: u64,
    /// With `frame`: that frame's detections with the new knowledge.
    pub detections: Option<FrameResult>,
}

/// `POST /api/recognize`'s answer.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RecognizeAnswer {
    pub width: usize,
    pub height: usize,
    /// As `cogstereo recognize --json` prints them.
    #[schema(value_type = Vec<Object>)]
    pub detections: Vec<serde_json::Value>,
}

/// `GET /api/source`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SourceAnswer {
    #[serde(flatten)]
    pub source: crate::frames::SourceInfo,
    pub width: usize,
    pub height: usize,
    /// Eq. 19's floor: a possibility at p_min means "not this entity".
    pub p_min: f64,
    /// A match below this possibility is not accepted.
    pub accept: f64,
    pub preset: String,
    /// Whether every request, the page included, needs the token (`--allow-remote`).
    pub token_required: bool,
}
