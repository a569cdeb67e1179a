//! Synthetic stereo *sequences* with exact per-frame truth: the maritime world of
//! [`generate`](super::generate), animated.
//!
//! # What moves
//!
//! Each entity of [`SequenceConfig::cast`] is laid out from the seed, then, when
//! [`SequenceConfig::object_motion`] is on:
//! - buoys bob up and down ([`BOB_AMPLITUDE_M`], a seeded period and phase) and drift sideways
//!   at a seeded constant speed (up to [`MAX_DRIFT_M_S`]);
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

use super::layout::{apart, buoy_colour, buoy_disc, dock_parts, Part, Placed};
use super::render::{Eye, Paint, Shape, Water};
use super::{
    shoot, Geometry, ObjectKind, Scene, SceneConfig, Staged, BASELINE_M, CAMERA_HEIGHT_M, CLEARANCE_PX, DEFAULT_HEIGHT,
    DEFAULT_NOISE_SIGMA, DEFAULT_RIGHT_BIAS, DEFAULT_RIGHT_GAIN, DEFAULT_SUPERSAMPLING, DEFAULT_WIDTH, PLACEMENT_TRIES,
    POST_TOP_M, POST_WIDTH_M, SUBMERGED_M,
};
use crate::{Error, Point3, Rect, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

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
    fn at(&self, share: f64) -> f64 {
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
    /// Index in [`SequenceConfig::cast`] of the entity it passes in front of.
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
    fn scene(&self) -> SceneConfig {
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

    fn check(&self) -> Result<()> {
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

/// An object's id: the same in every frame of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct TrackId(pub usize);

/// How much of an object the left image shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Visibility {
    /// Its whole footprint is inside the image and shows.
    Full,
    /// Some of it shows; the rest is hidden or outside the image.
    Partial,
    /// Part of its footprint is inside the image, but nearer surfaces hide all of it.
    Hidden,
    /// No part of its footprint is inside the image.
    OutOfView,
}

/// The truth about one object in one frame. See the module documentation for the footprint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackTruth {
    pub id: TrackId,
    pub kind: ObjectKind,
    pub label: String,
    /// Box of the left-image pixels that show the object; `None` when none does.
    pub rect_left: Option<Rect>,
    /// Box of the object's footprint inside the left image, hidden parts included; `None` when it
    /// is out of view.
    pub rect_whole: Option<Rect>,
    /// Share of the footprint inside the image that shows, in 0..1 (0 when out of view).
    pub visible: f64,
    /// Share of the footprint inside the image, in 0..1.
    pub in_image: f64,
    pub visibility: Visibility,
    /// Depth along the optical axis (m).
    pub depth: f64,
    /// f B / depth, in pixels (not a whole number in general).
    pub disparity: f64,
    /// The object's centre in the left camera's frame (m, y down): a buoy's ball centre, the middle
    /// of the part above the water of the other objects.
    pub position: Point3,
}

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
        for _ in 0..PLACEMENT_TRIES {
            let u = rng.random_range(0.0..self.geom.width as f64);
            let x = self.geom.world_x(u, z0);
            let (parts, path) = match buoy_colour(entity.kind) {
                Some(colour) => {
                    let path = Path {
                        depth: entity.depth,
                        drift_m_s: rng.random_range(-MAX_DRIFT_M_S..MAX_DRIFT_M_S),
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

/// Smallest box holding pixel columns and rows seen so far.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    count: usize,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
        count: 0,
    };

    fn add(&mut self, x: usize, y: usize) {
        self.x0 = self.x0.min(x);
        self.y0 = self.y0.min(y);
        self.x1 = self.x1.max(x + 1);
        self.y1 = self.y1.max(y + 1);
        self.count += 1;
    }

    fn rect(&self) -> Option<Rect> {
        (self.count > 0).then(|| Rect::new(self.x0, self.y0, self.x1 - self.x0, self.y1 - self.y0))
    }
}

/// Each object's truth: its footprint's centre rays, cast as the renderer casts them.
fn truth_of(staged: &Staged) -> Vec<TrackTruth> {
    let geom = staged.geom;
    let eye = geom.camera(0.0);
    let (w, h) = (geom.width as i64, geom.height as i64);
    staged
        .placed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let [u0, v0, u1, v1] = geom.project(p.shape.bounds(), p.z);
            let (mut footprint, mut inside, mut shows) = (0usize, Bounds::EMPTY, Bounds::EMPTY);
            for y in v0.floor() as i64..v1.ceil() as i64 {
                let dy = geom.slope_y(y as f64 + 0.5);
                let water_z = if dy > 0.0 {
                    (CAMERA_HEIGHT_M - eye.y) / dy
                } else {
                    f64::INFINITY
                };
                if p.z >= water_z {
                    continue;
                }
                for x in u0.floor() as i64..u1.ceil() as i64 {
                    let dx = geom.slope_x(x as f64 + 0.5);
                    if !p.shape.contains(eye.x + p.z * dx, eye.y + p.z * dy) {
                        continue;
                    }
                    footprint += 1;
                    if (0..w).contains(&x) && (0..h).contains(&y) {
                        let (px, py) = (x as usize, y as usize);
                        inside.add(px, py);
                        if staged.world.trace(eye, dx, dy).object == Some(i) {
                            shows.add(px, py);
                        }
                    }
                }
            }
            let share = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
            let visibility = if inside.count == 0 {
                Visibility::OutOfView
            } else if shows.count == 0 {
                Visibility::Hidden
            } else if shows.count == footprint {
                Visibility::Full
            } else {
                Visibility::Partial
            };
            let [x0, y0, x1, y1] = p.shape.bounds();
            let centre = match p.shape {
                Shape::Disc { x, y, .. } => [x, y],
                Shape::Box { .. } => [(x0 + x1) / 2.0, (y0 + y1.min(CAMERA_HEIGHT_M)) / 2.0],
            };
            TrackTruth {
                id: TrackId(i),
                kind: p.kind,
                label: p.kind.label().to_string(),
                rect_left: shows.rect(),
                rect_whole: inside.rect(),
                visible: share(shows.count, inside.count),
                in_image: share(inside.count, footprint),
                visibility,
                depth: p.z,
                disparity: p.disparity,
                position: Point3 {
                    x: centre[0] - eye.x,
                    y: centre[1] - eye.y,
                    z: p.z,
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::camera::render;
    use super::*;

    /// Small frames, one ray per pixel: quick at the dev profile's opt-level.
    fn small(config: SequenceConfig) -> SequenceConfig {
        SequenceConfig {
            width: 160,
            height: 120,
            supersampling: 1,
            ..config
        }
    }

    fn is_red(scene: &Scene, x: usize, y: usize) -> bool {
        let [r, g, b] = [0, 1, 2].map(|c| scene.left.get(c, x, y));
        r > g + 30.0 && r > b + 30.0
    }

    /// The id of the first object of `kind`.
    fn id_of(truth: &[TrackTruth], kind: ObjectKind) -> usize {
        truth.iter().position(|t| t.kind == kind).unwrap()
    }

    #[test]
    fn same_config_same_bytes_in_any_order_and_seeds_differ() {
        let config = small(SequenceConfig::harbour());
        let a = Sequence::new(config.clone()).unwrap();
        let b = Sequence::new(config.clone()).unwrap();
        let late = a.frame(9).unwrap();
        let (x, y) = (a.frame(7).unwrap(), b.frame(7).unwrap());
        assert_eq!(x.scene.left, y.scene.left);
        assert_eq!(x.scene.right, y.scene.right);
        assert_eq!(x.scene.disparity, y.scene.disparity);
        assert_eq!(x.truth, y.truth);
        assert_eq!(a.frame(9).unwrap().scene.left, late.scene.left);
        // Noise and waves differ between frames.
        assert_ne!(x.scene.left, late.scene.left);
        let other = Sequence::new(SequenceConfig { seed: 2, ..config }).unwrap();
        assert_ne!(other.truth(7).unwrap(), x.truth);
    }

    #[test]
    fn truth_boxes_hold_the_rendered_buoy_and_nothing_red_around_it() {
        let seq = Sequence::new(small(SequenceConfig::drifting_buoys())).unwrap();
        for index in [0, seq.len() / 2, seq.len() - 1] {
            let frame = seq.frame(index).unwrap();
            let s = &frame.scene;
            let truth = &frame.truth[id_of(&frame.truth, ObjectKind::RedBuoy)];
            assert_eq!(truth.visibility, Visibility::Full, "frame {index}");
            let r = truth.rect_left.unwrap();
            let inside = (r.y..r.bottom())
                .flat_map(|y| (r.x..r.right()).map(move |x| (x, y)))
                .filter(|&(x, y)| is_red(s, x, y))
                .count();
            assert!(inside * 2 > r.area(), "frame {index}: {inside} red of {r}");
            // A ring 2 to 5 px around the box.
            let (w, h) = (s.left.width(), s.left.height());
            let (mut ring, mut red) = (0, 0);
            for y in r.y.saturating_sub(5)..(r.bottom() + 5).min(h) {
                for x in r.x.saturating_sub(5)..(r.right() + 5).min(w) {
                    let gap_x = (r.x.saturating_sub(x)).max((x + 1).saturating_sub(r.right()));
                    let gap_y = (r.y.saturating_sub(y)).max((y + 1).saturating_sub(r.bottom()));
                    if gap_x.max(gap_y) >= 2 {
                        ring += 1;
                        red += usize::from(is_red(s, x, y));
                    }
                }
            }
            assert!(
                ring > 0 && red * 20 < ring,
                "frame {index}: {red} red of {ring} around {r}"
            );
            let o = &s.objects[truth.id.0];
            assert_eq!((o.kind, o.depth), (truth.kind, truth.depth));
        }
    }

    #[test]
    fn truth_is_what_the_renderer_shows() {
        let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
        let o = seq.config().occluder.unwrap();
        for index in [0, o.frame - 4, o.frame] {
            let staged = seq.stage(index).unwrap();
            let view = render(&staged.world, &staged.geom, 0.0, 1);
            let w = staged.geom.width;
            for t in truth_of(&staged) {
                let mut b = Bounds::EMPTY;
                for (j, _) in view.object.iter().enumerate().filter(|(_, o)| **o == Some(t.id.0)) {
                    b.add(j % w, j / w);
                }
                assert_eq!(b.rect(), t.rect_left, "frame {index}: {} {:?}", t.label, t.id);
            }
        }
    }

    #[test]
    fn the_approaching_buoy_grows_more_than_twice_while_it_bobs_and_drifts() {
        let seq = Sequence::new(SequenceConfig::drifting_buoys()).unwrap();
        let red: Vec<TrackTruth> = (0..seq.len()).map(|i| seq.truth(i).unwrap().remove(0)).collect();
        let (first, last) = (red[0].rect_left.unwrap(), red[red.len() - 1].rect_left.unwrap());
        assert!(last.w >= 2 * first.w && last.h >= 2 * first.h, "{first} to {last}");
        assert!(red.iter().all(|t| t.visibility == Visibility::Full));
        let ys: Vec<f64> = red.iter().map(|t| t.position.y).collect();
        let swing =
            ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - ys.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(swing > BOB_AMPLITUDE_M, "bobbing {swing} m");
        let drift = (red[red.len() - 1].position.x - red[0].position.x).abs();
        assert!(drift > 0.0 && drift <= MAX_DRIFT_M_S * 8.0 + 1e-9, "drift {drift} m");
        assert!((seq.rig.eye(3.0).x, seq.rig.eye(3.0).y) == (0.0, 0.0));
        // Disparity follows the depth.
        for t in &red {
            assert!((t.disparity - seq.geom.focal * BASELINE_M / t.depth).abs() < 1e-9);
        }
    }

    #[test]
    fn the_occluder_hides_the_green_buoy_for_a_few_frames_then_uncovers_it() {
        let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
        let o = seq.config().occluder.unwrap();
        let truths: Vec<Vec<TrackTruth>> = (0..seq.len()).map(|i| seq.truth(i).unwrap()).collect();
        let green = id_of(&truths[0], ObjectKind::GreenBuoy);
        let post = truths[0].len() - 1;
        assert_eq!(truths[0][post].kind, ObjectKind::Post);
        let covered: Vec<usize> = (0..seq.len()).filter(|&i| truths[i][green].visible < 1.0).collect();
        assert!(
            covered.len() >= o.frames / 2 && covered.len() <= 2 * o.frames,
            "covered in frames {covered:?}"
        );
        assert!(covered.iter().all(|i| i.abs_diff(o.frame) <= o.frames), "{covered:?}");
        assert_eq!(truths[o.frame][green].visibility, Visibility::Hidden);
        assert_eq!(truths[o.frame][green].rect_left, None);
        for &i in &covered {
            let (g, p) = (
                truths[i][green].rect_whole.unwrap(),
                truths[i][post].rect_whole.unwrap(),
            );
            assert!(g.iou(&p) > 0.0, "frame {i}: post {p} does not cover the buoy {g}");
            assert!(truths[i][post].depth < truths[i][green].depth);
        }
        for i in [o.frame - o.frames * 2, o.frame + o.frames * 2] {
            assert_eq!(truths[i][green].visibility, Visibility::Full, "frame {i}");
        }
    }

    #[test]
    fn ids_are_stable_and_two_red_buoys_stay_apart() {
        let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
        let truths: Vec<Vec<TrackTruth>> = (0..seq.len()).map(|i| seq.truth(i).unwrap()).collect();
        let kinds: Vec<ObjectKind> = truths[0].iter().map(|t| t.kind).collect();
        let reds: Vec<usize> = (0..kinds.len()).filter(|&i| kinds[i] == ObjectKind::RedBuoy).collect();
        assert_eq!(reds.len(), 2);
        for (f, pair) in truths.windows(2).enumerate() {
            for (i, (a, b)) in pair[0].iter().zip(&pair[1]).enumerate() {
                assert_eq!((a.id, b.id, a.kind), (TrackId(i), TrackId(i), b.kind));
                let step = ((a.position.x - b.position.x).powi(2) + (a.position.y - b.position.y).powi(2)).sqrt();
                assert!(step < 0.1, "frame {f}: {} {i} jumps {step} m", a.label);
            }
            // The nearest red buoy of the next frame is the same one.
            for &r in &reds {
                let p = pair[0][r].position;
                let nearest = reds
                    .iter()
                    .min_by(|&&u, &&v| {
                        let d = |k: usize| {
                            let q = pair[1][k].position;
                            (q.x - p.x).powi(2) + (q.z - p.z).powi(2)
                        };
                        d(u).total_cmp(&d(v))
                    })
                    .copied();
                assert_eq!(nearest, Some(r));
            }
        }
    }

    #[test]
    fn objects_out_of_view_are_marked() {
        let mut seq = Sequence::new(small(SequenceConfig::drifting_buoys())).unwrap();
        for part in &mut seq.actors[0].parts {
            part.shape = part.shape.moved(100.0, 0.0);
        }
        let t = seq.truth(0).unwrap().remove(0);
        assert_eq!(t.visibility, Visibility::OutOfView);
        assert_eq!(
            (t.rect_left, t.rect_whole, t.in_image, t.visible),
            (None, None, 0.0, 0.0)
        );
        assert_eq!(seq.frame(0).unwrap().truth[0], t);
    }

    #[test]
    fn frames_come_lazily_in_order() {
        let seq = Sequence::new(SequenceConfig {
            frames: 3,
            occluder: None,
            ..small(SequenceConfig::harbour())
        })
        .unwrap();
        let frames: Vec<SequenceFrame> = seq.iter().collect::<Result<_>>().unwrap();
        assert_eq!(frames.iter().map(|f| f.index).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(frames[2].time_s, 2.0 / DEFAULT_FRAME_RATE_HZ);
        assert_ne!(frames[0].camera, frames[2].camera);
        assert_eq!(frames[1].truth.len(), frames[1].scene.objects.len());
        assert_eq!((&seq).into_iter().len(), 3);
        assert!(seq.frame(3).is_err());
    }

    #[test]
    fn still_sequences_keep_their_truth() {
        let seq = Sequence::new(SequenceConfig {
            camera_motion: false,
            object_motion: false,
            ..small(SequenceConfig::harbour())
        })
        .unwrap();
        let (first, last) = (seq.truth(0).unwrap(), seq.truth(seq.len() - 1).unwrap());
        let still = |t: &[TrackTruth]| t[..t.len() - 1].to_vec();
        assert_eq!(still(&first), still(&last));
    }

    #[test]
    fn bad_configs_are_errors_not_panics() {
        let base = SequenceConfig::harbour();
        let entity = |kind, first_m| Entity {
            kind,
            depth: DepthPath::fixed(first_m),
        };
        let bad = [
            SequenceConfig {
                frames: 0,
                ..base.clone()
            },
            SequenceConfig {
                width: 40,
                height: 30,
                ..base.clone()
            },
            SequenceConfig {
                fps: f64::NAN,
                ..base.clone()
            },
            SequenceConfig {
                noise_sigma: f32::NAN,
                ..base.clone()
            },
            SequenceConfig {
                illumination: f32::NAN,
                ..base.clone()
            },
            SequenceConfig {
                cast: vec![],
                ..base.clone()
            },
            SequenceConfig {
                cast: vec![entity(ObjectKind::RedBuoy, f64::NAN)],
                occluder: None,
                ..base.clone()
            },
            SequenceConfig {
                cast: vec![entity(ObjectKind::Cross, 8.0)],
                occluder: None,
                ..base.clone()
            },
            SequenceConfig {
                occluder: Some(Occluder {
                    target: 9,
                    frame: 1,
                    frames: 4,
                }),
                ..base.clone()
            },
            SequenceConfig {
                occluder: Some(Occluder {
                    target: 0,
                    frame: 1000,
                    frames: 4,
                }),
                ..base.clone()
            },
        ];
        for config in bad {
            let result = Sequence::new(config.clone());
            assert!(
                matches!(result, Err(Error::InvalidParameter { .. })),
                "{config:?}: {result:?}"
            );
        }
        let seq = Sequence::new(small(base)).unwrap();
        assert!(matches!(seq.truth(seq.len()), Err(Error::InvalidParameter { .. })));
    }
}
