//! A *monocular* synthetic sequence with exact poses (the monocular mode): one camera,
//! the left camera of a single [`generate`](super::generate) scene, moving sideways past its
//! buoys at a constant step per frame, never turning. Its camera-to-world poses are exact (a TUM
//! trajectory, [`MonocularSequence::trajectory`]), and so is each object's world position.
//!
//! The world frame is the scene's: the camera at rest at the origin, x right, y down, z ahead.
//! The scene's layout keeps every object inside the view of a camera anywhere between the left
//! camera and the right one [`BASELINE_M`] to its right, so the camera travels at most that far:
//! from x = 0 rightwards for a positive step, from x = [`BASELINE_M`] leftwards for a negative one.

use super::camera::{expose, render};
use super::render::Eye;
use super::{pixel_rect, Geometry, ObjectKind, SceneConfig, Staged, BASELINE_M, CAMERA_HEIGHT_M};
use crate::geometry::{Camera, CameraPose, Trajectory};
use crate::image::ColorImage;
use crate::{Error, Point3, Rect, Result};
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Frame i's sensor noise is ChaCha stream `NOISE_STREAM + i` of the seed (0 is the layout).
const NOISE_STREAM: u64 = 2;
/// The default sequence: 13 frames 5 cm apart, 0.6 m in all.
pub const DEFAULT_MONOCULAR_FRAMES: usize = 13;
pub const DEFAULT_STEP_M: f64 = 0.05;
/// Frames per second of the default sequence (its poses' clock).
pub const DEFAULT_MONOCULAR_FPS: f64 = 10.0;

/// How a monocular sequence is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonocularConfig {
    /// The scene (its layout, image size, noise); the right camera's settings are unused.
    pub scene: SceneConfig,
    pub frames: usize,
    /// The camera's sideways move per frame (m): positive to the right, negative to the left.
    pub step_m: f64,
    pub fps: f64,
}

impl Default for MonocularConfig {
    fn default() -> Self {
        Self {
            scene: SceneConfig::default(),
            frames: DEFAULT_MONOCULAR_FRAMES,
            step_m: DEFAULT_STEP_M,
            fps: DEFAULT_MONOCULAR_FPS,
        }
    }
}

/// The size of [`MonocularConfig::quick`]'s frames.
pub const QUICK_WIDTH: usize = 192;
pub const QUICK_HEIGHT: usize = 144;

impl MonocularConfig {
    /// The default sequence at [`QUICK_WIDTH`] x [`QUICK_HEIGHT`] with one ray per pixel: quick
    /// to render and to run, for tests.
    pub fn quick() -> Self {
        Self {
            scene: SceneConfig {
                width: QUICK_WIDTH,
                height: QUICK_HEIGHT,
                supersampling: 1,
                ..SceneConfig::default()
            },
            ..Self::default()
        }
    }
}

/// One object of a monocular frame with its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct MonocularObject {
    pub kind: ObjectKind,
    pub label: String,
    /// Its box above the water in the frame (clipped to the image).
    pub rect: Rect,
    /// The centre of that box on the object's surface, in the world frame (m).
    pub centre: Point3,
}

/// One rendered frame.
#[derive(Debug, Clone)]
pub struct MonocularFrame {
    pub index: usize,
    pub image: ColorImage,
    pub pose: CameraPose,
    pub objects: Vec<MonocularObject>,
}

impl MonocularFrame {
    /// The first object of `kind`.
    pub fn object(&self, kind: ObjectKind) -> Option<&MonocularObject> {
        self.objects.iter().find(|o| o.kind == kind)
    }
}

/// A lazily rendered monocular sequence: frames are independent of the order they are asked for.
pub struct MonocularSequence {
    config: MonocularConfig,
    staged: Staged,
}

impl MonocularSequence {
    /// Checks the config and lays the scene out (nothing is rendered).
    pub fn new(config: MonocularConfig) -> Result<Self> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        if config.frames == 0 {
            return bad("frames", "a sequence needs at least one frame".into());
        }
        if !(config.fps > 0.0 && config.fps.is_finite()) {
            return bad("fps", format!("{} must be positive", config.fps));
        }
        let travel = config.step_m.abs() * (config.frames - 1) as f64;
        if !config.step_m.is_finite() || travel > BASELINE_M + 1e-9 {
            return bad(
                "step",
                format!(
                    "{} frames of {} m travel {travel} m: at most {BASELINE_M} m keeps the scene in view",
                    config.frames, config.step_m
                ),
            );
        }
        Ok(Self {
            staged: Staged::new(&config.scene)?,
            config,
        })
    }

    pub fn len(&self) -> usize {
        self.config.frames
    }

    /// Never true: a valid sequence has a frame.
    pub fn is_empty(&self) -> bool {
        self.config.frames == 0
    }

    /// The camera (no distortion), in OpenCV's pixel convention (pixel centres at integers).
    pub fn camera(&self) -> Camera {
        let g = &self.staged.geom;
        Camera::new(g.focal, g.focal, g.cx - 0.5, g.cy - 0.5)
    }

    /// Frame `index`'s exact pose.
    pub fn pose(&self, index: usize) -> CameraPose {
        let start = if self.config.step_m < 0.0 { BASELINE_M } else { 0.0 };
        CameraPose::new(
            index as f64 / self.config.fps,
            Vector3::new(start + self.config.step_m * index as f64, 0.0, 0.0),
            UnitQuaternion::identity(),
        )
    }

    /// Every frame's pose, as a trajectory.
    pub fn trajectory(&self) -> Result<Trajectory> {
        Trajectory::new("synthetic", (0..self.len()).map(|i| self.pose(i)).collect())
    }

    /// Renders frame `index`, with its truth.
    pub fn frame(&self, index: usize) -> Result<MonocularFrame> {
        if index >= self.len() {
            return Err(Error::InvalidParameter {
                name: "frame index",
                reason: format!("{index}: the sequence has {} frames", self.len()),
            });
        }
        let pose = self.pose(index);
        let geom = Geometry {
            eye: Eye {
                x: pose.position.x,
                y: 0.0,
            },
            ..self.staged.geom
        };
        let scene = &self.config.scene;
        let view = render(&self.staged.world, &geom, 0.0, scene.supersampling);
        let mut noise = ChaCha8Rng::seed_from_u64(scene.seed);
        noise.set_stream(NOISE_STREAM.wrapping_add(index as u64));
        let image = expose(view.planes, 1.0, 0.0, scene, &mut noise, &geom)?;
        let objects = self
            .staged
            .placed
            .iter()
            .map(|p| {
                let [x0, y0, x1, y1] = p.shape.bounds();
                MonocularObject {
                    kind: p.kind,
                    label: p.kind.label().to_string(),
                    rect: pixel_rect(geom.project(p.shape.bounds(), p.z), geom.width, geom.height),
                    centre: Point3 {
                        x: (x0 + x1) / 2.0,
                        y: (y0 + y1.min(CAMERA_HEIGHT_M)) / 2.0,
                        z: p.z,
                    },
                }
            })
            .collect();
        Ok(MonocularFrame {
            index,
            image,
            pose,
            objects,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_camera_moves_sideways_and_the_objects_stay_put_in_the_world() {
        let seq = MonocularSequence::new(MonocularConfig::quick()).unwrap();
        let (a, b) = (seq.frame(0).unwrap(), seq.frame(4).unwrap());
        assert!((b.pose.position.x - 0.2).abs() < 1e-12 && (b.pose.time - 0.4).abs() < 1e-12);
        let (ra, rb) = (
            a.object(ObjectKind::RedBuoy).unwrap(),
            b.object(ObjectKind::RedBuoy).unwrap(),
        );
        assert_eq!(ra.centre, rb.centre);
        // The camera moved 0.2 m right: the buoy moved f * 0.2 / Z pixels left in the image.
        let shift = seq.camera().fx() * 0.2 / ra.centre.z;
        let moved = ra.rect.x as f64 - rb.rect.x as f64;
        assert!((moved - shift).abs() <= 1.0, "{moved} vs {shift}");
        assert_ne!(a.image, b.image);
        // The box centre projects to the box's centre.
        let c = a.pose.to_camera(ra.centre);
        let u = seq.camera().fx() * c.x / c.z + seq.camera().cx();
        let centre = ra.rect.x as f64 + (ra.rect.w as f64 - 1.0) / 2.0;
        assert!((u - centre).abs() <= 1.0, "{u} vs {centre}");
        assert!(seq.trajectory().unwrap().poses().len() == seq.len());
        // Travelling further than the layout allows is refused.
        let far = MonocularSequence::new(MonocularConfig {
            step_m: 0.2,
            ..MonocularConfig::default()
        });
        assert!(far.is_err());
    }
}
