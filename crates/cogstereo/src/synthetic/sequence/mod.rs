//! Synthetic stereo *sequences* with exact per-frame truth: the maritime world of
//! [`generate`](super::generate), animated.
//!
//! # What moves
//!
//! Each entity of [`SequenceConfig::cast`] is laid out from the seed, then, when
//! [`SequenceConfig::object_motion`] is on:
//! - buoys bob up and down ([`BOB_AMPLITUDE_M`], a seeded period and phase) and drift sideways
//!   at a seeded constant speed (up to [`MAX_DRIFT_M_S`], and slower in long sequences, so that
//!   no buoy drifts more than [`MAX_DRIFT_TOTAL_M`]);
//! - every entity moves from its first-frame depth to its last-frame depth ([`DepthPath`]) at a
//!   constant speed: approaching (its image grows as 1 / depth) or receding. The dock and posts do
//!   not bob or drift.
//!
//! When [`SequenceConfig::camera_motion`] is on, the rig sways sideways ([`SWAY_AMPLITUDE_M`]) and
//! heaves up and down ([`HEAVE_AMPLITUDE_M`]) on sine waves with seeded phases. It only
//! translates: the rig stays rectified and every surface fronto-parallel, which keeps the truth
//! exact. The water's swells run on at their deep-water speed in every sequence.
//!
//! With an [`Occluder`], a wide post (kind [`ObjectKind::Post`]) at [`OCCLUDER_DEPTH_SHARE`] of
//! its target's depth sweeps across the target in the left image at a constant image speed: it
//! starts to overlap the target about `frames / 2` frames before `frame`, covers it fully around
//! `frame` (it is [`OCCLUDER_COVER`] times as wide), and uncovers it about `frames / 2` after.
//!
//! # Truth
//!
//! A frame's [`Scene`] is what [`generate`](super::generate) gives for a single scene, at that
//! frame's poses: per-pixel disparity and right-view occlusion, and `scene.objects[i]` is the object
//! of `truth[i]`. Depths follow the motion continuously, so disparities are not whole pixels.
//! Every object is in `truth` in every frame, with the id it has in all frames: the cast's
//! entities in order (a dock as its three placards, left to right, then its backboard), then the
//! occluder. Out-of-view and fully hidden objects are kept and marked by [`Visibility`].
//!
//! An object's *footprint* is the set of left-image pixels whose centre ray meets the object above
//! the water if nothing else were in the way; it extends past the image border. The pixels it
//! *shows* are those whose centre ray sees it first, the same rays the renderer casts, so the
//! truth is exact for the rendered frame. `visible` is the share of the footprint inside the image
//! that shows (lowered by anything nearer: the occluder, another buoy, the dock's own placards on
//! its backboard); `in_image` is the share of the footprint inside the image.
//!
//! Frames are rendered on demand ([`Sequence::frame`], [`Sequence::iter`]); a sequence holds only
//! its layout, so a 10,000-frame stream costs no memory. [`Sequence::truth`] gives a frame's truth
//! without rendering it (a few object-sized patches of rays).

mod config;
#[cfg(test)]
mod tests;
mod truth;

use crate::synthetic::layout::{apart, buoy_colour, buoy_disc, dock_parts, Part, Placed};
use crate::synthetic::render::{Eye, Paint, Shape, Water};
use crate::synthetic::{
    shoot, Geometry, ObjectKind, Scene, SceneConfig, Staged, BASELINE_M, CAMERA_HEIGHT_M, CLEARANCE_PX,
    PLACEMENT_TRIES, POST_TOP_M, POST_WIDTH_M, SUBMERGED_M,
};
use crate::{Error, Point3, Rect, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use truth::truth_of;

pub use config::{DepthPath, Entity, Occluder, SequenceConfig};
pub use truth::{TrackId, TrackTruth, Visibility};

/// Frames per second of the presets: a machine-vision camera's streaming rate.
pub const DEFAULT_FRAME_RATE_HZ: f64 = 15.0;
/// Nearest and farthest depth an entity may have (m): nearer, a buoy fills the view.
pub const MIN_DEPTH_M: f64 = 2.0;
pub const MAX_DEPTH_M: f64 = 200.0;
/// Half the up-and-down travel of a bobbing buoy (m).
pub const BOB_AMPLITUDE_M: f64 = 0.06;
/// A buoy's bobbing period is drawn from this range (s).
const BOB_PERIOD_S: [f64; 2] = [2.0, 3.5];
/// Fastest sideways drift of a buoy (m/s); each buoy's speed and direction are drawn.
pub const MAX_DRIFT_M_S: f64 = 0.12;
/// Farthest a buoy drifts over a whole sequence (m): a 10,000-frame stream stays in view.
pub const MAX_DRIFT_TOTAL_M: f64 = 1.5;
/// The moving rig: half the sideways sway and of the heave (m), and their periods (s).
pub const SWAY_AMPLITUDE_M: f64 = 0.25;
const SWAY_PERIOD_S: f64 = 7.0;
pub const HEAVE_AMPLITUDE_M: f64 = 0.05;
const HEAVE_PERIOD_S: f64 = 2.7;
/// The occluder stands at this share of its target's depth (at the occlusion frame).
pub const OCCLUDER_DEPTH_SHARE: f64 = 0.5;
/// The occluder is this many times as wide as its target in the left image.
pub const OCCLUDER_COVER: f64 = 1.4;
/// Height of the occluder's top above the water (m): above any buoy's image.
const OCCLUDER_TOP_M: f64 = 2.2;
/// Frame i's sensor noise is ChaCha stream `FRAME_NOISE_STREAM + i` of the seed (stream 0 is the
/// layout, 1 a single scene's noise).
const FRAME_NOISE_STREAM: u64 = 2;
/// Points along a path at which the layout checks that an entity stays in view.
const PATH_SAMPLES: usize = 16;
/// Frames of the presets.
const DRIFTING_FRAMES: usize = 120;
const HARBOUR_FRAMES: usize = 150;

/// One frame of a sequence.
#[derive(Debug, Clone)]
pub struct SequenceFrame {
    pub index: usize,
    /// index / fps.
    pub time_s: f64,
    /// The left camera's position in the world frame (the left camera's frame at rest; m, y
    /// down). The rig only translates.
    pub camera: Point3,
    pub scene: Scene,
    /// One entry per object, in id order (`truth[i].id == TrackId(i)`).
    pub truth: Vec<TrackTruth>,
}

impl SequenceFrame {
    /// The left-image box of the first object of `kind`; `None` when there is none or it shows
    /// no pixel.
    pub fn rect_of(&self, kind: ObjectKind) -> Option<Rect> {
        self.truth.iter().find(|t| t.kind == kind).and_then(|t| t.rect_left)
    }
}

/// How an entity moves: its offsets from its first-frame place at time t.
#[derive(Debug, Clone, Copy)]
struct Path {
    depth: DepthPath,
    drift_m_s: f64,
    bob_amplitude_m: f64,
    bob_period_s: f64,
    bob_phase: f64,
}

impl Path {
    fn offset_x(&self, t: f64) -> f64 {
        self.drift_m_s * t
    }

    fn offset_y(&self, t: f64) -> f64 {
        self.bob_amplitude_m * (TAU * t / self.bob_period_s + self.bob_phase).sin()
    }
}

/// An entity's parts at some time, and its depth then.
#[derive(Debug, Clone)]
struct Pose {
    z: f64,
    parts: Vec<Part>,
}

/// A laid-out entity: its parts at their first-frame place, and its path.
#[derive(Debug, Clone)]
struct Actor {
    parts: Vec<Part>,
    path: Path,
}

/// The occluder, worked out from its target at the occlusion frame.
#[derive(Debug, Clone, Copy)]
struct OccluderPlan {
    /// Object index of the target's first part.
    target: usize,
    frame: usize,
    z: f64,
    half_width_m: f64,
    /// Signed image speed relative to the target (px per frame).
    speed_px: f64,
}

/// The camera's sway and heave.
#[derive(Debug, Clone, Copy)]
struct RigMotion {
    sway_m: f64,
    sway_phase: f64,
    heave_m: f64,
    heave_phase: f64,
}

impl RigMotion {
    fn eye(&self, t: f64) -> Eye {
        Eye {
            x: self.sway_m * (TAU * t / SWAY_PERIOD_S + self.sway_phase).sin(),
            y: self.heave_m * (TAU * t / HEAVE_PERIOD_S + self.heave_phase).sin(),
        }
    }
}

/// A lazily rendered synthetic stereo sequence. Frames are independent of each other and of the
/// order they are asked for in: the same config gives the same bytes.
#[derive(Debug, Clone)]
pub struct Sequence {
    config: SequenceConfig,
    scene: SceneConfig,
    geom: Geometry,
    actors: Vec<Actor>,
    occluder: Option<OccluderPlan>,
    rig: RigMotion,
    water: Water,
}

impl Sequence {
    /// Checks the config and lays the sequence out (no frame is rendered).
    pub fn new(config: SequenceConfig) -> Result<Self> {
        config.check()?;
        let scene = config.scene();
        let geom = Geometry::new(&scene);
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let rig = if config.camera_motion {
            RigMotion {
                sway_m: SWAY_AMPLITUDE_M,
                sway_phase: rng.random_range(0.0..TAU),
                heave_m: HEAVE_AMPLITUDE_M,
                heave_phase: rng.random_range(0.0..TAU),
            }
        } else {
            RigMotion {
                sway_m: 0.0,
                sway_phase: 0.0,
                heave_m: 0.0,
                heave_phase: 0.0,
            }
        };
        let swells: [[f64; 2]; 3] = std::array::from_fn(|_| [rng.random(), rng.random()]);
        let mut sequence = Self {
            geom,
            actors: Vec::with_capacity(config.cast.len()),
            occluder: None,
            rig,
            water: Water::new(swells, config.seed),
            scene,
            config,
        };
        for i in 0..sequence.config.cast.len() {
            let actor = sequence.place(i, &mut rng)?;
            sequence.actors.push(actor);
        }
        sequence.occluder = match sequence.config.occluder {
            Some(o) => Some(sequence.plan_occluder(o, &mut rng)?),
            None => None,
        };
        Ok(sequence)
    }

    pub fn config(&self) -> &SequenceConfig {
        &self.config
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.config.frames
    }

    /// Never true: a valid sequence has a frame.
    pub fn is_empty(&self) -> bool {
        self.config.frames == 0
    }

    /// Renders frame `index`, with its truth.
    pub fn frame(&self, index: usize) -> Result<SequenceFrame> {
        let staged = self.stage(index)?;
        let mut noise = ChaCha8Rng::seed_from_u64(self.config.seed);
        noise.set_stream(FRAME_NOISE_STREAM.wrapping_add(index as u64));
        let scene = shoot(&staged, &self.scene, &mut noise)?;
        let eye = staged.geom.eye;
        Ok(SequenceFrame {
            index,
            time_s: self.time(index),
            camera: Point3 {
                x: eye.x,
                y: eye.y,
                z: 0.0,
            },
            scene,
            truth: truth_of(&staged),
        })
    }

    /// The truth of frame `index` without rendering it: the same as [`Sequence::frame`]'s.
    pub fn truth(&self, index: usize) -> Result<Vec<TrackTruth>> {
        Ok(truth_of(&self.stage(index)?))
    }

    /// Every frame in order, each rendered when it is reached.
    pub fn iter(&self) -> Frames<'_> {
        Frames {
            sequence: self,
            next: 0,
        }
    }

    fn time(&self, index: usize) -> f64 {
        index as f64 / self.config.fps
    }

    /// Share of the sequence elapsed at frame `index`: 0 at the first, 1 at the last.
    fn share(&self, index: usize) -> f64 {
        if self.config.frames > 1 {
            index as f64 / (self.config.frames - 1) as f64
        } else {
            0.0
        }
    }

    /// The cameras at frame `index`.
    fn geometry(&self, index: usize) -> Geometry {
        Geometry {
            eye: self.rig.eye(self.time(index)),
            ..self.geom
        }
    }

    /// The actor at time t, share s of the sequence.
    fn pose(&self, actor: &Actor, t: f64, s: f64) -> Pose {
        let p = actor.path;
        let moving = self.config.object_motion;
        let z = if moving { p.depth.at(s) } else { p.depth.first_m };
        let (dx, dy) = if moving {
            (p.offset_x(t), p.offset_y(t))
        } else {
            (0.0, 0.0)
        };
        let parts = actor
            .parts
            .iter()
            .map(|part| Part {
                shape: part.shape.moved(dx, dy),
                ..*part
            })
            .collect();
        Pose { z, parts }
    }

    /// Every object of frame `index`, placed.
    fn placed(&self, index: usize, geom: &Geometry) -> Vec<Placed> {
        let (t, s) = (self.time(index), self.share(index));
        let fb = geom.focal * BASELINE_M;
        let mut placed = Vec::new();
        for actor in &self.actors {
            let Pose { z, parts } = self.pose(actor, t, s);
            placed.extend(parts.into_iter().map(|part| Placed {
                kind: part.kind,
                z,
                disparity: fb / z,
                shape: part.shape,
                paint: part.paint,
            }));
        }
        if let Some(o) = self.occluder {
            let target = &placed[o.target];
            let [u0, _, u1, _] = geom.project(target.shape.bounds(), target.z);
            let u = (u0 + u1) / 2.0 + o.speed_px * (index as f64 - o.frame as f64);
            let x = geom.world_x(u, o.z);
            placed.push(Placed {
                kind: ObjectKind::Post,
                z: o.z,
                disparity: fb / o.z,
                shape: Shape::Box {
                    x0: x - o.half_width_m,
                    y0: CAMERA_HEIGHT_M - OCCLUDER_TOP_M,
                    x1: x + o.half_width_m,
                    y1: CAMERA_HEIGHT_M + SUBMERGED_M,
                },
                paint: Paint::Post,
            });
        }
        placed
    }

    /// The world of frame `index`, ready to be rendered.
    fn stage(&self, index: usize) -> Result<Staged> {
        if index >= self.config.frames {
            return Err(Error::InvalidParameter {
                name: "frame index",
                reason: format!("{index}: the sequence has {} frames", self.config.frames),
            });
        }
        let geom = self.geometry(index);
        let placed = self.placed(index, &geom);
        let water = self.water.advanced(self.time(index));
        Ok(Staged::assemble(geom, placed, water, self.config.seed))
    }

    /// Lays out entity `i` of the cast: a seeded column (and drift and bobbing for a buoy) such
    /// that it stays inside both views along its whole path, whatever the sway, and starts clear
    /// of the entities laid out before it.
    fn place(&self, i: usize, rng: &mut ChaCha8Rng) -> Result<Actor> {
        let entity = self.config.cast[i];
        let z0 = entity.depth.first_m;
        let duration_s = (self.config.frames - 1) as f64 / self.config.fps;
        let max_drift = if duration_s > 0.0 {
            MAX_DRIFT_M_S.min(MAX_DRIFT_TOTAL_M / duration_s)
        } else {
            MAX_DRIFT_M_S
        };
        for _ in 0..PLACEMENT_TRIES {
            let u = rng.random_range(0.0..self.geom.width as f64);
            let x = self.geom.world_x(u, z0);
            let (parts, path) = match buoy_colour(entity.kind) {
                Some(colour) => {
                    let path = Path {
                        depth: entity.depth,
                        drift_m_s: rng.random_range(-max_drift..max_drift),
                        bob_amplitude_m: BOB_AMPLITUDE_M,
                        bob_period_s: rng.random_range(BOB_PERIOD_S[0]..BOB_PERIOD_S[1]),
                        bob_phase: rng.random_range(0.0..TAU),
                    };
                    let part = Part {
                        kind: entity.kind,
                        shape: buoy_disc(x),
                        paint: Paint::Buoy { colour },
                    };
                    (vec![part], path)
                }
                None => {
                    let parts = match entity.kind {
                        ObjectKind::Dock => dock_parts(x, rng).to_vec(),
                        _ => vec![Part {
                            kind: ObjectKind::Post,
                            shape: Shape::Box {
                                x0: x - POST_WIDTH_M / 2.0,
                                y0: CAMERA_HEIGHT_M - POST_TOP_M,
                                x1: x + POST_WIDTH_M / 2.0,
                                y1: CAMERA_HEIGHT_M + SUBMERGED_M,
                            },
                            paint: Paint::Post,
                        }],
                    };
                    let path = Path {
                        depth: entity.depth,
                        drift_m_s: 0.0,
                        bob_amplitude_m: 0.0,
                        bob_period_s: 1.0,
                        bob_phase: 0.0,
                    };
                    (parts, path)
                }
            };
            let actor = Actor { parts, path };
            if self.stays_in_view(&actor) && self.starts_clear(&actor) {
                return Ok(actor);
            }
        }
        Err(Error::Degenerate(format!(
            "found no place for the {} ({} m to {} m) in a {}x{} sequence",
            entity.kind, entity.depth.first_m, entity.depth.last_m, self.geom.width, self.geom.height
        )))
    }

    /// The actor's left-image box `[u0, v0, u1, v1]` at time t, share s and camera x.
    fn extent(&self, actor: &Actor, t: f64, s: f64, eye_x: f64) -> [f64; 4] {
        let geom = Geometry {
            eye: Eye { x: eye_x, y: 0.0 },
            ..self.geom
        };
        let pose = self.pose(actor, t, s);
        let empty = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        pose.parts.iter().fold(empty, |a, part| {
            let b = geom.project(part.shape.bounds(), pose.z);
            [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
        })
    }

    /// Whether the actor is inside both views, [`CLEARANCE_PX`] from the border, along its path.
    fn stays_in_view(&self, actor: &Actor) -> bool {
        let last = (self.config.frames - 1) as f64 / self.config.fps;
        (0..=PATH_SAMPLES).all(|k| {
            let s = k as f64 / PATH_SAMPLES as f64;
            let d = self.geom.focal * BASELINE_M / actor.path.depth.at(s);
            [-self.rig.sway_m, self.rig.sway_m].into_iter().all(|eye_x| {
                let [u0, _, u1, _] = self.extent(actor, s * last, s, eye_x);
                u0 - d >= CLEARANCE_PX && u1 + CLEARANCE_PX <= self.geom.width as f64
            })
        })
    }

    /// Whether the actor keeps clear of those laid out before it in the first frame, in both views.
    /// The dock is a background: entities may stand in front of it.
    fn starts_clear(&self, actor: &Actor) -> bool {
        let background = |a: &Actor| a.parts.iter().any(|p| p.kind == ObjectKind::Dock);
        if background(actor) {
            return true;
        }
        let disparity = |a: &Actor| self.geom.focal * BASELINE_M / a.path.depth.first_m;
        let mine = self.extent(actor, 0.0, 0.0, 0.0);
        self.actors.iter().filter(|a| !background(a)).all(|other| {
            apart(
                mine,
                disparity(actor),
                self.extent(other, 0.0, 0.0, 0.0),
                disparity(other),
            )
        })
    }

    /// The occluder's depth, width and speed, from its target at the occlusion frame.
    fn plan_occluder(&self, o: Occluder, rng: &mut ChaCha8Rng) -> Result<OccluderPlan> {
        let target: usize = self.actors[..o.target].iter().map(|a| a.parts.len()).sum();
        let geom = self.geometry(o.frame);
        let placed = self.placed(o.frame, &geom);
        let t = placed
            .get(target)
            .ok_or_else(|| Error::Degenerate("the occluder has no target".into()))?;
        let [u0, _, u1, _] = geom.project(t.shape.bounds(), t.z);
        let target_px = u1 - u0;
        let z = OCCLUDER_DEPTH_SHARE * t.z;
        let occluder_px = OCCLUDER_COVER * target_px;
        let direction = if rng.random::<bool>() { 1.0 } else { -1.0 };
        Ok(OccluderPlan {
            target,
            frame: o.frame,
            z,
            half_width_m: occluder_px / 2.0 * z / geom.focal,
            speed_px: direction * (occluder_px + target_px) / o.frames as f64,
        })
    }
}

/// The sequence's frames in order, each rendered when it is reached.
#[derive(Debug, Clone)]
pub struct Frames<'a> {
    sequence: &'a Sequence,
    next: usize,
}

impl Iterator for Frames<'_> {
    type Item = Result<SequenceFrame>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.sequence.len() {
            return None;
        }
        self.next += 1;
        Some(self.sequence.frame(self.next - 1))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.sequence.len().saturating_sub(self.next);
        (left, Some(left))
    }
}

impl ExactSizeIterator for Frames<'_> {}

impl<'a> IntoIterator for &'a Sequence {
    type Item = Result<SequenceFrame>;
    type IntoIter = Frames<'a>;

    fn into_iter(self) -> Frames<'a> {
        self.iter()
    }
}
