//! Deterministic synthetic stereo scenes with exact ground truth, after the paper's maritime
//! RobotX setting (section 11): sky, textured water, red and green buoys, and a dock with
//! triangle, cross and circle placards.
//!
//! The pair is rendered by ray casting from two parallel cameras a baseline B apart (a rectified
//! rig with `doffs = 0`), so a world point at depth Z appears at `x_right = x_left - d` with
//! d = f B / Z (the inverse of [`StereoRig::depth`]). Every object is a fronto-parallel surface
//! whose depth is chosen so that its disparity is a whole number of pixels: inside an object,
//! `right(x - d, y) = gain * left(x, y) + bias` up to sensor noise and rounding. The water is a
//! horizontal plane (disparity grows with the row), the sky is at infinity (disparity 0).
//!
//! Realism that makes matching hard on purpose: sensor noise on both cameras, a gain and bias
//! between them, and a mooring post in front of the green buoy that hides part of it in the right
//! view only (the partial view that inverse matching is meant for, Fig. 3).

//!
//! [`sequence`] animates the same world over time: stereo sequences whose objects, camera and an
//! occluder move, with per-frame truth and stable object ids; [`monocular`] moves one camera
//! sideways past a scene, with its exact poses.

mod camera;
mod layout;
pub mod monocular;
mod render;
pub mod sequence;
mod training;

use crate::geometry::StereoRig;
use crate::image::ColorImage;
use crate::{Error, Rect, Result};
use camera::{expose, render, View};
use layout::{layout, Placed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use render::{Billboard, Eye, Water, World};
use serde::{Deserialize, Serialize};

pub use monocular::{MonocularConfig, MonocularFrame, MonocularObject, MonocularSequence};
pub use sequence::{
    DepthPath, Entity, Frames, Occluder, Sequence, SequenceConfig, SequenceFrame, TrackId, TrackTruth, Visibility,
};
pub use training::{
    training_crops, CropStyle, TrainingConfig, DEFAULT_TRAINING_ILLUMINATION, DEFAULT_TRAINING_SAMPLES,
};

/// The default frame: small, so that tests and the demo run in a fraction of a second.
pub const DEFAULT_WIDTH: usize = 320;
pub const DEFAULT_HEIGHT: usize = 240;
/// Smallest frame the layout has room in.
pub const MIN_HEIGHT: usize = 96;
/// Focal length in pixels per image row: a 48 degree vertical field of view.
const FOCAL_PER_HEIGHT: f64 = 1.25;
/// Distance between the two cameras (m), as on a small surface vessel.
pub const BASELINE_M: f64 = 0.6;
/// Height of the cameras above the water (m).
pub const CAMERA_HEIGHT_M: f64 = 1.5;
/// Rays per pixel along each axis: 3 x 3 supersampling softens edges as a real lens does.
pub const DEFAULT_SUPERSAMPLING: usize = 3;
/// Default camera differences: sensor noise (grey levels) and the right camera's response.
pub const DEFAULT_NOISE_SIGMA: f32 = 2.0;
pub const DEFAULT_RIGHT_GAIN: f32 = 1.12;
pub const DEFAULT_RIGHT_BIAS: f32 = -6.0;

/// Buoys: a 0.9 m ball (Polyform A-3 class) floating with its centre this many radii above water.
const BUOY_DIAMETER_M: f64 = 0.9;
const BUOY_FLOAT: f64 = 0.6;
const RED_BUOY_DEPTH_M: [f64; 2] = [4.5, 6.5];
const GREEN_BUOY_DEPTH_M: [f64; 2] = [5.0, 8.0];
const RED: render::Rgb = [205.0, 32.0, 28.0];
const GREEN: render::Rgb = [28.0, 165.0, 62.0];
const BLUE: render::Rgb = [30.0, 70.0, 200.0];
/// Dock: a backboard with three 1 m placards, 2 m apart, 1.1 to 2.1 m above the water.
const DOCK_DEPTH_M: [f64; 2] = [12.0, 16.0];
const DOCK_WIDTH_M: f64 = 6.2;
const DOCK_TOP_M: f64 = 2.4;
const PLACARD_SIDE_M: f64 = 1.0;
const PLACARD_SPACING_M: f64 = 2.0;
const PLACARD_CENTRE_M: f64 = 1.6;
/// Mooring post in front of the green buoy.
const POST_WIDTH_M: f64 = 0.3;
const POST_TOP_M: f64 = 1.5;
/// Share of the green buoy's width the post hides in the right view, and the gap between them in
/// the left view (px).
const HIDDEN_SHARE: f64 = 0.4;
const OCCLUSION_GAP_PX: f64 = 2.0;
/// Surfaces reach this far below the water line, out of sight.
const SUBMERGED_M: f64 = 0.5;
/// Free pixels kept between objects and from the image border.
const CLEARANCE_PX: f64 = 4.0;
const PLACEMENT_TRIES: usize = 500;
/// Calibrations' disparity ranges are multiples of 16 (Middlebury's ndisp, OpenCV's SGBM).
const NDISP_STEP: usize = 16;
/// Seeds the sensor noise from its own ChaCha stream, so the layout does not depend on it.
const NOISE_STREAM: u64 = 1;

/// The kinds of object in a scene. The label is the entity's conceptual meaning L_n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectKind {
    RedBuoy,
    GreenBuoy,
    Dock,
    Triangle,
    Cross,
    Circle,
    Post,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 7] = [
        ObjectKind::RedBuoy,
        ObjectKind::GreenBuoy,
        ObjectKind::Dock,
        ObjectKind::Triangle,
        ObjectKind::Cross,
        ObjectKind::Circle,
        ObjectKind::Post,
    ];

    pub const fn label(self) -> &'static str {
        match self {
            ObjectKind::RedBuoy => "red-buoy",
            ObjectKind::GreenBuoy => "green-buoy",
            ObjectKind::Dock => "dock",
            ObjectKind::Triangle => "triangle",
            ObjectKind::Cross => "cross",
            ObjectKind::Circle => "circle",
            ObjectKind::Post => "post",
        }
    }
}

display_and_parse_by_name!(ObjectKind, label, ObjectKind::ALL, |s| {
    let names: Vec<&str> = ObjectKind::ALL.iter().map(|k| k.label()).collect();
    format!("unknown object '{s}': expected one of {}", names.join(", "))
});

/// How a scene is generated. The layout (positions and depths) follows from `seed`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SceneConfig {
    pub width: usize,
    pub height: usize,
    pub seed: u64,
    /// Standard deviation of the Gaussian sensor noise of each camera, in grey levels.
    pub noise_sigma: f32,
    /// The right camera's response: `right = gain * radiance + bias`.
    pub right_gain: f32,
    pub right_bias: f32,
    /// Scene brightness (the sun), 1 = nominal; both cameras.
    pub illumination: f32,
    /// Whether a post hides part of the green buoy in the right view.
    pub occlusion: bool,
    /// Rays per pixel along each axis.
    pub supersampling: usize,
    /// Round to whole grey levels, as an 8-bit camera does.
    pub quantize: bool,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            seed: 1,
            noise_sigma: DEFAULT_NOISE_SIGMA,
            right_gain: DEFAULT_RIGHT_GAIN,
            right_bias: DEFAULT_RIGHT_BIAS,
            illumination: 1.0,
            occlusion: true,
            supersampling: DEFAULT_SUPERSAMPLING,
            quantize: true,
        }
    }
}

impl SceneConfig {
    /// Ideal cameras: no noise, identical responses, no rounding (for exactness checks).
    pub fn ideal(self) -> Self {
        Self {
            noise_sigma: 0.0,
            right_gain: 1.0,
            right_bias: 0.0,
            quantize: false,
            ..self
        }
    }

    fn check(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        if self.height < MIN_HEIGHT || self.width < self.height {
            return bad(
                "scene size",
                format!(
                    "{}x{}: the height must be at least {MIN_HEIGHT} and the width at least the height",
                    self.width, self.height
                ),
            );
        }
        if !(self.noise_sigma >= 0.0 && self.noise_sigma.is_finite()) {
            return bad(
                "noise sigma",
                format!("{} must be finite and not negative", self.noise_sigma),
            );
        }
        if !(self.right_gain > 0.0 && self.right_gain.is_finite() && self.right_bias.is_finite()) {
            return bad(
                "right camera response",
                format!(
                    "gain {} must be positive, bias {} finite",
                    self.right_gain, self.right_bias
                ),
            );
        }
        if !(self.illumination > 0.0 && self.illumination.is_finite()) {
            return bad("illumination", format!("{} must be positive", self.illumination));
        }
        if !(1..=8).contains(&self.supersampling) {
            return bad(
                "supersampling",
                format!("{} rays per side: expected 1 to 8", self.supersampling),
            );
        }
        Ok(())
    }
}

/// One object of a scene with its ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    pub kind: ObjectKind,
    pub label: String,
    /// Bounding box of the object above the water in the left image (clipped to the image).
    pub rect_left: Rect,
    /// The same box in the right image: `rect_left` moved `disparity` pixels to the left.
    pub rect_right: Rect,
    /// Depth along the optical axis, in metres (the rig's units).
    pub depth: f64,
    /// f B / Z, a whole number of pixels.
    pub disparity: f64,
    /// Share of the object's left-view pixels that the right camera cannot see.
    pub hidden_right: f64,
}

/// A rectified stereo pair with exact ground truth.
#[derive(Debug, Clone)]
pub struct Scene {
    pub left: ColorImage,
    pub right: ColorImage,
    /// Disparity of each left pixel centre, row-major. Every pixel is known: the sky is at
    /// infinity (0), so no value is NaN.
    pub disparity: Vec<f32>,
    /// Left pixels the right camera does not see (behind a nearer surface or outside its view).
    pub occluded: Vec<bool>,
    pub rig: StereoRig,
    pub objects: Vec<SceneObject>,
}

impl Scene {
    /// The first object of `kind`.
    pub fn object(&self, kind: ObjectKind) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.kind == kind)
    }

    /// Ground-truth disparity of left pixel (x, y).
    pub fn disparity_at(&self, x: usize, y: usize) -> f32 {
        self.disparity[y * self.left.width() + x]
    }
}

/// The cameras of a scene: focal length, principal point, image size, and where the left camera
/// is (the right one is [`BASELINE_M`] to its right).
#[derive(Debug, Clone, Copy)]
struct Geometry {
    focal: f64,
    cx: f64,
    cy: f64,
    width: usize,
    height: usize,
    /// The left camera's position in the world frame; the origin for a single scene.
    eye: Eye,
}

impl Geometry {
    fn new(config: &SceneConfig) -> Self {
        Self {
            focal: FOCAL_PER_HEIGHT * config.height as f64,
            cx: config.width as f64 / 2.0,
            cy: config.height as f64 / 2.0,
            width: config.width,
            height: config.height,
            eye: Eye::ORIGIN,
        }
    }

    /// The depth nearest to `z` whose disparity is a whole number of pixels, and that disparity.
    fn snap(&self, z: f64) -> (f64, f64) {
        let d = (self.focal * BASELINE_M / z).round().max(1.0);
        (self.focal * BASELINE_M / d, d)
    }

    /// World x (m) at depth z of left-image column u.
    fn world_x(&self, u: f64, z: f64) -> f64 {
        (u - self.cx) * z / self.focal + self.eye.x
    }

    /// Left-image column of world x at depth z.
    fn column(&self, x: f64, z: f64) -> f64 {
        self.focal * (x - self.eye.x) / z + self.cx
    }

    /// Left-image row of world y at depth z.
    fn row(&self, y: f64, z: f64) -> f64 {
        self.focal * (y - self.eye.y) / z + self.cy
    }

    /// The centre of projection of the camera `offset_x` to the right of the left camera (0 for
    /// the left camera, [`BASELINE_M`] for the right).
    fn camera(&self, offset_x: f64) -> Eye {
        Eye {
            x: self.eye.x + offset_x,
            y: self.eye.y,
        }
    }

    /// Horizontal slope of the ray through image column `u` (continuous).
    fn slope_x(&self, u: f64) -> f64 {
        (u - self.cx) / self.focal
    }

    /// Vertical slope (down) of the ray through image row `v` (continuous).
    fn slope_y(&self, v: f64) -> f64 {
        (v - self.cy) / self.focal
    }

    /// Left-image box `[u0, v0, u1, v1]` of world bounds at depth z, cut at the water line.
    fn project(&self, bounds: [f64; 4], z: f64) -> [f64; 4] {
        let [x0, y0, x1, y1] = bounds;
        [
            self.column(x0, z),
            self.row(y0, z),
            self.column(x1, z),
            self.row(y1.min(CAMERA_HEIGHT_M), z),
        ]
    }
}

/// Pixel rectangle covering a continuous box, clipped to the image.
fn pixel_rect(b: [f64; 4], width: usize, height: usize) -> Rect {
    let clip = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
    let (x0, y0) = (clip(b[0].floor(), width), clip(b[1].floor(), height));
    let (x1, y1) = (clip(b[2].ceil(), width), clip(b[3].ceil(), height));
    Rect::new(x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0))
}

/// A laid-out world, ready to be rendered from either camera.
struct Staged {
    geom: Geometry,
    placed: Vec<Placed>,
    world: World,
}

impl Staged {
    fn new(config: &SceneConfig) -> Result<Self> {
        config.check()?;
        let geom = Geometry::new(config);
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let placed = layout(geom, config, &mut rng)?;
        let swells: [[f64; 2]; 3] = std::array::from_fn(|_| [rng.random(), rng.random()]);
        Ok(Self::assemble(
            geom,
            placed,
            Water::new(swells, config.seed),
            config.seed,
        ))
    }

    /// The world of `placed` objects over `water`, seen from `geom`'s eye.
    fn assemble(geom: Geometry, placed: Vec<Placed>, water: Water, seed: u64) -> Self {
        let mut billboards: Vec<Billboard> = placed
            .iter()
            .enumerate()
            .map(|(i, p)| Billboard {
                z: p.z,
                shape: p.shape,
                paint: p.paint,
                object: i,
            })
            .collect();
        // Stable: surfaces at equal depth keep the layout's order.
        billboards.sort_by(|a, b| a.z.total_cmp(&b.z));
        let world = World {
            billboards,
            water,
            camera_height: CAMERA_HEIGHT_M,
            seed,
        };
        Self { geom, placed, world }
    }

    /// The object's box in the left image.
    fn rect_left(&self, p: &Placed) -> Rect {
        pixel_rect(
            self.geom.project(p.shape.bounds(), p.z),
            self.geom.width,
            self.geom.height,
        )
    }

    /// The left camera's picture: the left view exposed with the first draws of the noise stream.
    fn left_image(&self, view: View, config: &SceneConfig, noise: &mut ChaCha8Rng) -> Result<ColorImage> {
        expose(view.planes, 1.0, 0.0, config, noise, &self.geom)
    }
}

fn noise_stream(config: &SceneConfig) -> ChaCha8Rng {
    let mut noise = ChaCha8Rng::seed_from_u64(config.seed);
    noise.set_stream(NOISE_STREAM);
    noise
}

/// Generates one scene. Deterministic: the same config gives the same bytes.
pub fn generate(config: &SceneConfig) -> Result<Scene> {
    let staged = Staged::new(config)?;
    shoot(&staged, config, &mut noise_stream(config))
}

/// Renders a staged world from both cameras, exposes both pictures with `noise` (left first) and
/// works out the per-pixel and per-object truth.
fn shoot(staged: &Staged, config: &SceneConfig, noise: &mut ChaCha8Rng) -> Result<Scene> {
    let (geom, world) = (staged.geom, &staged.world);
    let mut left = render(world, &geom, 0.0, config.supersampling);
    let right = render(world, &geom, BASELINE_M, config.supersampling);
    let fb = geom.focal * BASELINE_M;
    let to_disparity = |z: f64| if z.is_finite() { (fb / z) as f32 } else { 0.0 };
    let disparity: Vec<f32> = left.depth.iter().map(|&z| to_disparity(z)).collect();
    let right_disparity: Vec<f32> = right.depth.iter().map(|&z| to_disparity(z)).collect();
    // Rows are shared; a left pixel is hidden when its right counterpart sees something nearer.
    const SAME_SURFACE_PX: f32 = 1e-3;
    let (w, h) = (geom.width, geom.height);
    let occluded: Vec<bool> = (0..w * h)
        .map(|i| {
            let xr = (i % w) as f32 + 0.5 - disparity[i];
            xr < 0.0 || right_disparity[i - i % w + xr as usize] > disparity[i] + SAME_SURFACE_PX
        })
        .collect();

    let left_object = std::mem::take(&mut left.object);
    let left_img = staged.left_image(left, config, noise)?;
    let right_img = expose(right.planes, config.right_gain, config.right_bias, config, noise, &geom)?;

    let objects = staged
        .placed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let rect_left = staged.rect_left(p);
            let shift = (p.disparity.round() as usize).min(rect_left.x);
            let rect_right = Rect {
                x: rect_left.x - shift,
                ..rect_left
            };
            let (mut seen, mut hidden) = (0usize, 0usize);
            for (j, o) in left_object.iter().enumerate() {
                if *o == Some(i) {
                    seen += 1;
                    hidden += usize::from(occluded[j]);
                }
            }
            SceneObject {
                kind: p.kind,
                label: p.kind.label().to_string(),
                rect_left,
                rect_right,
                depth: p.z,
                disparity: p.disparity,
                hidden_right: if seen == 0 { 0.0 } else { hidden as f64 / seen as f64 },
            }
        })
        .collect();
    let max_d = disparity.iter().chain(&right_disparity).fold(0.0f32, |a, &b| a.max(b));
    let ndisp = (max_d.ceil() as usize / NDISP_STEP + 1) * NDISP_STEP;
    let rig = StereoRig::rectified(geom.focal, geom.cx, geom.cx, geom.cy, BASELINE_M, w, h, Some(ndisp))?;
    Ok(Scene {
        left: left_img,
        right: right_img,
        disparity,
        occluded,
        rig,
        objects,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::CHANNELS;
    use camera::render;

    fn ideal(seed: u64) -> Scene {
        generate(
            &SceneConfig {
                seed,
                ..SceneConfig::default()
            }
            .ideal(),
        )
        .unwrap()
    }

    /// One ray per pixel: layout checks need no anti-aliasing.
    fn quick(seed: u64, occlusion: bool) -> Scene {
        generate(&SceneConfig {
            seed,
            supersampling: 1,
            occlusion,
            ..SceneConfig::default()
        })
        .unwrap()
    }

    #[test]
    fn same_seed_same_bytes() {
        let a = generate(&SceneConfig::default()).unwrap();
        let b = generate(&SceneConfig::default()).unwrap();
        assert_eq!(a.left, b.left);
        assert_eq!(a.right, b.right);
        assert_eq!(a.objects, b.objects);
        let c = generate(&SceneConfig {
            seed: 2,
            ..SceneConfig::default()
        })
        .unwrap();
        assert_ne!(a.left, c.left);
    }

    #[test]
    fn every_kind_is_present_and_inside_both_views() {
        for seed in 0..12 {
            let s = quick(seed, true);
            let (w, h) = (s.left.width(), s.left.height());
            for kind in ObjectKind::ALL {
                let o = s.object(kind).unwrap_or_else(|| panic!("seed {seed}: no {kind}"));
                assert!(
                    o.rect_left.fits(w, h) && o.rect_right.fits(w, h),
                    "seed {seed}: {kind} {o:?}"
                );
                assert_eq!(
                    o.rect_left.x - o.rect_right.x,
                    o.disparity as usize,
                    "seed {seed}: {kind}"
                );
                assert_eq!(o.disparity.fract(), 0.0);
                assert!((s.rig.depth(o.disparity).unwrap() - o.depth).abs() < 1e-9);
            }
            // The learnable entities are never cut by the image border.
            for kind in [ObjectKind::RedBuoy, ObjectKind::GreenBuoy, ObjectKind::Triangle] {
                let r = s.object(kind).unwrap().rect_left;
                assert!(r.x > 0 && r.right() < w && r.bottom() < h, "seed {seed}: {kind} {r}");
            }
        }
    }

    #[test]
    fn right_pixel_at_the_disparity_sees_the_same_colour() {
        for seed in [1, 7] {
            let s = ideal(seed);
            let w = s.left.width();
            let mut checked = 0;
            for o in &s.objects {
                let d = o.disparity as usize;
                let r = o.rect_left;
                for y in r.y + 1..r.bottom() - 1 {
                    for x in r.x + 1..r.right() - 1 {
                        // Interior pixels only: the 3x3 neighbourhood is on surfaces at this
                        // disparity (so every ray of the pixel is), and the right camera sees it.
                        let same = (y - 1..=y + 1).all(|yy| {
                            (x - 1..=x + 1)
                                .all(|xx| s.disparity_at(xx, yy) == o.disparity as f32 && !s.occluded[yy * w + xx])
                        });
                        if !same {
                            continue;
                        }
                        for c in 0..CHANNELS {
                            let (l, rt) = (s.left.get(c, x, y), s.right.get(c, x - d, y));
                            assert!(
                                (l - rt).abs() < 1e-3,
                                "seed {seed} {} ({x},{y}) c{c}: {l} vs {rt}",
                                o.label
                            );
                        }
                        checked += 1;
                    }
                }
            }
            assert!(checked > 2000, "only {checked} interior pixels");
        }
    }

    #[test]
    fn gain_and_bias_apply_to_the_right_camera_only() {
        let base = SceneConfig::default().ideal();
        let plain = generate(&base).unwrap();
        let lit = generate(&SceneConfig {
            right_gain: 1.1,
            right_bias: -5.0,
            ..base
        })
        .unwrap();
        assert_eq!(plain.left, lit.left);
        for (a, b) in plain.right.plane(1).iter().zip(lit.right.plane(1)) {
            let expected = (1.1 * a - 5.0).clamp(0.0, 255.0);
            assert!((expected - b).abs() < 1e-3);
        }
    }

    #[test]
    fn water_and_sky_disparity_follow_the_geometry() {
        let s = ideal(3);
        let (w, h) = (s.left.width(), s.left.height());
        let f = s.rig.left.fy();
        let cy = s.rig.left.cy();
        // The top-left corner is sky (infinitely far), the bottom-left water: d = B (v - cy) / h.
        assert_eq!(s.disparity_at(0, 0), 0.0);
        let v = (h - 1) as f64 + 0.5;
        let expected = BASELINE_M * (v - cy) / CAMERA_HEIGHT_M;
        assert!((s.disparity_at(0, h - 1) as f64 - expected).abs() < 1e-4);
        let z = s.rig.depth(s.disparity_at(0, h - 1) as f64).unwrap();
        assert!((z - f * CAMERA_HEIGHT_M / (v - cy)).abs() < 1e-3);
        assert!(s.disparity.iter().all(|d| d.is_finite()));
        assert!((s.rig.ndisp.unwrap() as f32) > s.disparity.iter().fold(0.0f32, |a, &b| a.max(b)));
        assert_eq!(s.disparity.len(), w * h);
    }

    #[test]
    fn the_post_hides_part_of_the_green_buoy_in_the_right_view_only() {
        for seed in 0..6 {
            let s = quick(seed, true);
            let green = s.object(ObjectKind::GreenBuoy).unwrap();
            assert!(
                (0.2..0.6).contains(&green.hidden_right),
                "seed {seed}: {}",
                green.hidden_right
            );
            let red = s.object(ObjectKind::RedBuoy).unwrap();
            assert!(red.hidden_right < 0.02, "seed {seed}: {}", red.hidden_right);
            let open = quick(seed, false);
            assert!(open.object(ObjectKind::Post).is_none());
            assert!(open.object(ObjectKind::GreenBuoy).unwrap().hidden_right < 0.02);
        }
    }

    #[test]
    fn the_left_view_alone_is_the_scene_s_left_image() {
        let config = SceneConfig {
            seed: 5,
            ..SceneConfig::default()
        };
        let staged = Staged::new(&config).unwrap();
        let view = render(&staged.world, &staged.geom, 0.0, config.supersampling);
        let left = staged.left_image(view, &config, &mut noise_stream(&config)).unwrap();
        let scene = generate(&config).unwrap();
        assert_eq!(left, scene.left);
        assert_eq!(staged.rect_left(&staged.placed[0]), scene.objects[0].rect_left);
    }

    #[test]
    fn bad_configs_are_errors() {
        assert!(generate(&SceneConfig {
            width: 50,
            ..SceneConfig::default()
        })
        .is_err());
        assert!(generate(&SceneConfig {
            noise_sigma: -1.0,
            ..SceneConfig::default()
        })
        .is_err());
        assert!(generate(&SceneConfig {
            supersampling: 0,
            ..SceneConfig::default()
        })
        .is_err());
    }
}
