//! How a sequence is configured, and its named presets.

use super::{DEFAULT_FRAME_RATE_HZ, DRIFTING_FRAMES, HARBOUR_FRAMES, MAX_DEPTH_M, MIN_DEPTH_M};
use crate::synthetic::{
    ObjectKind, SceneConfig, DEFAULT_HEIGHT, DEFAULT_NOISE_SIGMA, DEFAULT_RIGHT_BIAS, DEFAULT_RIGHT_GAIN,
    DEFAULT_SUPERSAMPLING, DEFAULT_WIDTH,
};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// An entity's depth (m) at the first and at the last frame; in between it moves at a constant
/// speed. `last_m < first_m` approaches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthPath {
    pub first_m: f64,
    pub last_m: f64,
}

impl DepthPath {
    /// A depth that does not change.
    pub const fn fixed(depth_m: f64) -> Self {
        Self {
            first_m: depth_m,
            last_m: depth_m,
        }
    }

    /// The depth at `share` (0 = first frame, 1 = last) of the sequence.
    pub(super) fn at(&self, share: f64) -> f64 {
        self.first_m + (self.last_m - self.first_m) * share
    }
}

/// One entity of a sequence: its kind and how its depth changes. Where it stands sideways, its
/// drift and bobbing come from the seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Entity {
    /// [`ObjectKind::RedBuoy`], [`ObjectKind::GreenBuoy`], [`ObjectKind::Dock`] (which brings its
    /// three placards) or [`ObjectKind::Post`] (a mooring post).
    pub kind: ObjectKind,
    pub depth: DepthPath,
}

/// A wide post that passes in front of one entity in the left view, then uncovers it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Occluder {
    /// Index in [`SequenceConfig::cast`] of the entity it passes in front of (for the dock, its
    /// first placard).
    pub target: usize,
    /// The frame at which it is centred on the target.
    pub frame: usize,
    /// About how many frames it overlaps the target.
    pub frames: usize,
}

/// How a sequence is generated. Everything not given here (positions, drift, phases, waves,
/// noise) follows from `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceConfig {
    pub width: usize,
    pub height: usize,
    pub seed: u64,
    /// Number of frames: at least 1.
    pub frames: usize,
    /// Frames per second: frame i is at time i / fps.
    pub fps: f64,
    /// Standard deviation of the Gaussian sensor noise of each camera, in grey levels; drawn
    /// afresh for every frame.
    pub noise_sigma: f32,
    /// The right camera's response: `right = gain * radiance + bias`.
    pub right_gain: f32,
    pub right_bias: f32,
    /// Scene brightness (the sun), 1 = nominal; both cameras.
    pub illumination: f32,
    /// Rays per pixel along each axis.
    pub supersampling: usize,
    /// Round to whole grey levels, as an 8-bit camera does.
    pub quantize: bool,
    /// The entities, in id order.
    pub cast: Vec<Entity>,
    /// Whether the rig sways and heaves.
    pub camera_motion: bool,
    /// Whether buoys bob and drift and entities follow their [`DepthPath`]; off, every entity
    /// stays where it is in the first frame.
    pub object_motion: bool,
    pub occluder: Option<Occluder>,
}

impl Default for SequenceConfig {
    /// [`SequenceConfig::harbour`].
    fn default() -> Self {
        Self::harbour()
    }
}

impl SequenceConfig {
    /// One red buoy that approaches from 24 m to 9 m (its image grows 2.7 times) while it bobs and
    /// drifts; the camera is still; 120 frames, 8 s.
    pub fn drifting_buoys() -> Self {
        Self {
            frames: DRIFTING_FRAMES,
            cast: vec![Entity {
                kind: ObjectKind::RedBuoy,
                depth: DepthPath {
                    first_m: 24.0,
                    last_m: 9.0,
                },
            }],
            camera_motion: false,
            occluder: None,
            ..Self::harbour()
        }
    }

    /// A dock at 15 m, two red buoys (one approaching from 7 to 5.5 m, one receding from 10 to
    /// 12 m) and a green buoy at 8 m, all bobbing and drifting; the rig sways and heaves; the
    /// occluder passes in front of the green buoy around frame 75 for about 16 frames; 150 frames,
    /// 10 s.
    pub fn harbour() -> Self {
        let buoy = |kind, first_m, last_m| Entity {
            kind,
            depth: DepthPath { first_m, last_m },
        };
        Self {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            seed: 1,
            frames: HARBOUR_FRAMES,
            fps: DEFAULT_FRAME_RATE_HZ,
            noise_sigma: DEFAULT_NOISE_SIGMA,
            right_gain: DEFAULT_RIGHT_GAIN,
            right_bias: DEFAULT_RIGHT_BIAS,
            illumination: 1.0,
            supersampling: DEFAULT_SUPERSAMPLING,
            quantize: true,
            cast: vec![
                Entity {
                    kind: ObjectKind::Dock,
                    depth: DepthPath::fixed(15.0),
                },
                buoy(ObjectKind::RedBuoy, 7.0, 5.5),
                buoy(ObjectKind::RedBuoy, 10.0, 12.0),
                buoy(ObjectKind::GreenBuoy, 8.0, 8.0),
            ],
            camera_motion: true,
            object_motion: true,
            occluder: Some(Occluder {
                target: 3,
                frame: HARBOUR_FRAMES / 2,
                frames: 16,
            }),
        }
    }

    /// The single-scene settings each frame is rendered and exposed with.
    pub(super) fn scene(&self) -> SceneConfig {
        SceneConfig {
            width: self.width,
            height: self.height,
            seed: self.seed,
            noise_sigma: self.noise_sigma,
            right_gain: self.right_gain,
            right_bias: self.right_bias,
            illumination: self.illumination,
            occlusion: false,
            supersampling: self.supersampling,
            quantize: self.quantize,
        }
    }

    pub(super) fn check(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        self.scene().check()?;
        if self.frames == 0 {
            return bad("frames", "a sequence needs at least one frame".into());
        }
        if !(self.fps > 0.0 && self.fps.is_finite()) {
            return bad("frame rate", format!("{} must be positive and finite", self.fps));
        }
        if self.cast.is_empty() {
            return bad("cast", "a sequence needs at least one entity".into());
        }
        for e in &self.cast {
            if !matches!(
                e.kind,
                ObjectKind::RedBuoy | ObjectKind::GreenBuoy | ObjectKind::Dock | ObjectKind::Post
            ) {
                return bad(
                    "cast",
                    format!(
                        "{}: expected a buoy, the dock or a post (placards come with the dock)",
                        e.kind
                    ),
                );
            }
            for z in [e.depth.first_m, e.depth.last_m] {
                if !(MIN_DEPTH_M..=MAX_DEPTH_M).contains(&z) {
                    return bad(
                        "entity depth",
                        format!("{z} m for the {}: expected {MIN_DEPTH_M} to {MAX_DEPTH_M} m", e.kind),
                    );
                }
            }
        }
        if let Some(o) = self.occluder {
            if o.target >= self.cast.len() || o.frame >= self.frames || o.frames == 0 {
                return bad(
                    "occluder",
                    format!(
                        "target {} of {} entities, frame {} of {}, {} frames: the target and frame must exist and it must last a frame",
                        o.target,
                        self.cast.len(),
                        o.frame,
                        self.frames,
                        o.frames
                    ),
                );
            }
        }
        Ok(())
    }
}
