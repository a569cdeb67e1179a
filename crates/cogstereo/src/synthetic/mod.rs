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

mod render;

use crate::geometry::StereoRig;
use crate::image::{ColorImage, CHANNELS};
use crate::sampling::{top_down, SamplingConfig};
use crate::{Error, Rect, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use render::{Billboard, Paint, Rgb, Shape, Symbol, Water, World};
use serde::{Deserialize, Serialize};
use std::fmt;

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
const RED: Rgb = [205.0, 32.0, 28.0];
const GREEN: Rgb = [28.0, 165.0, 62.0];
const BLUE: Rgb = [30.0, 70.0, 200.0];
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

impl fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl std::str::FromStr for ObjectKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ObjectKind::ALL.into_iter().find(|k| k.label() == s).ok_or_else(|| {
            let names: Vec<&str> = ObjectKind::ALL.iter().map(|k| k.label()).collect();
            format!("unknown object '{s}': expected one of {}", names.join(", "))
        })
    }
}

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

/// The cameras of a scene: focal length, principal point, baseline.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    focal: f64,
    cx: f64,
    cy: f64,
    width: usize,
    height: usize,
}

impl Geometry {
    fn new(config: &SceneConfig) -> Self {
        Self {
            focal: FOCAL_PER_HEIGHT * config.height as f64,
            cx: config.width as f64 / 2.0,
            cy: config.height as f64 / 2.0,
            width: config.width,
            height: config.height,
        }
    }

    /// The depth nearest to `z` whose disparity is a whole number of pixels, and that disparity.
    fn snap(&self, z: f64) -> (f64, f64) {
        let d = (self.focal * BASELINE_M / z).round().max(1.0);
        (self.focal * BASELINE_M / d, d)
    }

    /// World x (m) at depth z of left-image column u.
    fn world_x(&self, u: f64, z: f64) -> f64 {
        (u - self.cx) * z / self.focal
    }

    /// Left-image column of world x at depth z.
    fn column(&self, x: f64, z: f64) -> f64 {
        self.focal * x / z + self.cx
    }

    /// Left-image box `[u0, v0, u1, v1]` of world bounds at depth z, cut at the water line.
    fn project(&self, bounds: [f64; 4], z: f64) -> [f64; 4] {
        let [x0, y0, x1, y1] = bounds;
        let v = |y: f64| self.focal * y / z + self.cy;
        [
            self.column(x0, z),
            v(y0),
            self.column(x1, z),
            v(y1.min(CAMERA_HEIGHT_M)),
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

/// One object before rendering.
struct Placed {
    kind: ObjectKind,
    z: f64,
    disparity: f64,
    shape: Shape,
    paint: Paint,
}

/// Whether two left-image boxes `[u0, v0, u1, v1]`, each moved left by its disparity in the right
/// image, stay `CLEARANCE_PX` apart in both views.
fn apart(a: [f64; 4], da: f64, b: [f64; 4], db: f64) -> bool {
    let clear = |s0: f64, e0: f64, s1: f64, e1: f64| e0 + CLEARANCE_PX <= s1 || e1 + CLEARANCE_PX <= s0;
    let rows = clear(a[1], a[3], b[1], b[3]);
    rows || (clear(a[0], a[2], b[0], b[2]) && clear(a[0] - da, a[2] - da, b[0] - db, b[2] - db))
}

/// Positions and depths of every object, from the layout's random numbers.
struct Layout<'a> {
    geom: Geometry,
    rng: &'a mut ChaCha8Rng,
    placed: Vec<Placed>,
}

impl Layout<'_> {
    fn depth(&mut self, range: [f64; 2]) -> (f64, f64) {
        let z = self.rng.random_range(range[0]..range[1]);
        self.geom.snap(z)
    }

    /// A left-image centre column for an object `width_px` wide at disparity d, such that it is
    /// inside both views.
    fn column(&mut self, width_px: f64, d: f64) -> Result<f64> {
        let lo = width_px / 2.0 + d + CLEARANCE_PX;
        let hi = self.geom.width as f64 - width_px / 2.0 - CLEARANCE_PX;
        if lo >= hi {
            return Err(Error::Degenerate(format!(
                "no room for a {width_px:.0} px object at disparity {d} in a {} px wide scene",
                self.geom.width
            )));
        }
        Ok(self.rng.random_range(lo..hi))
    }

    fn push(&mut self, kind: ObjectKind, (z, disparity): (f64, f64), shape: Shape, paint: Paint) {
        self.placed.push(Placed {
            kind,
            z,
            disparity,
            shape,
            paint,
        });
    }

    fn bounds_of(&self, i: usize) -> [f64; 4] {
        let p = &self.placed[i];
        self.geom.project(p.shape.bounds(), p.z)
    }

    /// A buoy at a random depth in `range` and a random column where it keeps clear of every
    /// object nearer than the dock.
    fn buoy(&mut self, kind: ObjectKind, range: [f64; 2], colour: Rgb, avoid: &[usize]) -> Result<usize> {
        let r = BUOY_DIAMETER_M / 2.0;
        let y = CAMERA_HEIGHT_M - BUOY_FLOAT * r;
        for _ in 0..PLACEMENT_TRIES {
            let (z, d) = self.depth(range);
            let u = self.column(BUOY_DIAMETER_M * self.geom.focal / z, d)?;
            let shape = Shape::Disc {
                x: self.geom.world_x(u, z),
                y,
                r,
            };
            let b = self.geom.project(shape.bounds(), z);
            if avoid
                .iter()
                .all(|&i| apart(b, d, self.bounds_of(i), self.placed[i].disparity))
            {
                self.push(kind, (z, d), shape, Paint::Buoy { colour });
                return Ok(self.placed.len() - 1);
            }
        }
        Err(Error::Degenerate(format!(
            "found no free place for the {kind} in a {}x{} scene",
            self.geom.width, self.geom.height
        )))
    }

    /// The dock's backboard and its three placards (in a random order), all at one depth.
    fn dock(&mut self) -> Result<()> {
        let (z, d) = self.depth(DOCK_DEPTH_M);
        let u = self.column(DOCK_WIDTH_M * self.geom.focal / z, d)?;
        let x = self.geom.world_x(u, z);
        let mut symbols = [
            (ObjectKind::Triangle, Symbol::Triangle, RED),
            (ObjectKind::Cross, Symbol::Cross, GREEN),
            (ObjectKind::Circle, Symbol::Circle, BLUE),
        ];
        // Fisher-Yates with the layout's numbers.
        for i in (1..symbols.len()).rev() {
            symbols.swap(i, self.rng.random_range(0..=i));
        }
        // Placards first: at equal depth the first surface in the list is the one seen.
        let half = PLACARD_SIDE_M / 2.0;
        let cy = CAMERA_HEIGHT_M - PLACARD_CENTRE_M;
        for (i, (kind, symbol, colour)) in symbols.into_iter().enumerate() {
            let px = x + (i as f64 - 1.0) * PLACARD_SPACING_M;
            let shape = Shape::Box {
                x0: px - half,
                y0: cy - half,
                x1: px + half,
                y1: cy + half,
            };
            self.push(kind, (z, d), shape, Paint::Placard { symbol, colour });
        }
        let half_width = DOCK_WIDTH_M / 2.0;
        let board = Shape::Box {
            x0: x - half_width,
            y0: CAMERA_HEIGHT_M - DOCK_TOP_M,
            x1: x + half_width,
            y1: CAMERA_HEIGHT_M + SUBMERGED_M,
        };
        self.push(ObjectKind::Dock, (z, d), board, Paint::Dock);
        Ok(())
    }

    /// A post just right of the green buoy in the left view, near enough to the cameras that in
    /// the right view it covers [`HIDDEN_SHARE`] of the buoy.
    fn post(&mut self, buoy: usize) -> Result<usize> {
        let [_, _, u1, _] = self.bounds_of(buoy);
        let d_buoy = self.placed[buoy].disparity;
        let buoy_px = u1 - self.bounds_of(buoy)[0];
        let d = d_buoy + (HIDDEN_SHARE * buoy_px).ceil() + OCCLUSION_GAP_PX;
        let z = self.geom.focal * BASELINE_M / d;
        let x0 = self.geom.world_x(u1 + OCCLUSION_GAP_PX, z);
        let shape = Shape::Box {
            x0,
            y0: CAMERA_HEIGHT_M - POST_TOP_M,
            x1: x0 + POST_WIDTH_M,
            y1: CAMERA_HEIGHT_M + SUBMERGED_M,
        };
        let right_edge = self.geom.column(x0 + POST_WIDTH_M, z);
        if right_edge + CLEARANCE_PX > self.geom.width as f64 {
            return Err(Error::Degenerate("the occluding post would leave the image".into()));
        }
        self.push(ObjectKind::Post, (z, d), shape, Paint::Post);
        Ok(self.placed.len() - 1)
    }
}

/// Lays out the objects: the dock behind, the green buoy (and its post), then the red buoy clear
/// of both. Tries again from the next random numbers when the post would leave the image.
fn layout(geom: Geometry, config: &SceneConfig, rng: &mut ChaCha8Rng) -> Result<Vec<Placed>> {
    let mut last = None;
    for _ in 0..PLACEMENT_TRIES {
        let mut l = Layout {
            geom,
            rng: &mut *rng,
            placed: Vec::new(),
        };
        l.dock()?;
        let green = l.buoy(ObjectKind::GreenBuoy, GREEN_BUOY_DEPTH_M, GREEN, &[])?;
        let mut avoid = vec![green];
        if config.occlusion {
            match l.post(green) {
                Ok(post) => avoid.push(post),
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            }
        }
        match l.buoy(ObjectKind::RedBuoy, RED_BUOY_DEPTH_M, RED, &avoid) {
            Ok(_) => return Ok(l.placed),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| Error::Degenerate("no layout found".into())))
}

/// One rendered view: colours (before the camera response), centre-ray depth and object.
struct View {
    planes: [Vec<f32>; CHANNELS],
    depth: Vec<f64>,
    object: Vec<Option<usize>>,
}

/// One rendered row: the colours and, per pixel, the centre ray's depth and object.
type Row = (Vec<Rgb>, Vec<(f64, Option<usize>)>);

/// Renders the view of the camera at (origin_x, 0, 0): each pixel averages `ss` x `ss` rays; the
/// depth and object are those of the ray through the pixel centre.
fn render(world: &World, geom: &Geometry, origin_x: f64, ss: usize) -> View {
    let (w, h) = (geom.width, geom.height);
    let rows: Vec<Row> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut colours = Vec::with_capacity(w);
            let mut centres = Vec::with_capacity(w);
            for x in 0..w {
                let mut acc = [0.0f32; CHANNELS];
                for sy in 0..ss {
                    for sx in 0..ss {
                        let u = x as f64 + (sx as f64 + 0.5) / ss as f64;
                        let v = y as f64 + (sy as f64 + 0.5) / ss as f64;
                        let hit = world.trace(origin_x, (u - geom.cx) / geom.focal, (v - geom.cy) / geom.focal);
                        for (a, c) in acc.iter_mut().zip(hit.colour) {
                            *a += c;
                        }
                    }
                }
                let n = (ss * ss) as f32;
                colours.push(acc.map(|a| a / n));
                let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
                let centre = world.trace(origin_x, (u - geom.cx) / geom.focal, (v - geom.cy) / geom.focal);
                centres.push((centre.depth, centre.object));
            }
            (colours, centres)
        })
        .collect();
    let mut view = View {
        planes: std::array::from_fn(|_| Vec::with_capacity(w * h)),
        depth: Vec::with_capacity(w * h),
        object: Vec::with_capacity(w * h),
    };
    for (colours, centres) in rows {
        for c in colours {
            for (p, v) in view.planes.iter_mut().zip(c) {
                p.push(v);
            }
        }
        for (d, o) in centres {
            view.depth.push(d);
            view.object.push(o);
        }
    }
    view
}

/// One standard normal number (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// The camera's response: `gain * illumination * radiance + bias`, sensor noise, clipping to
/// 0..255 and (optionally) rounding.
fn expose(
    planes: [Vec<f32>; CHANNELS],
    gain: f32,
    bias: f32,
    config: &SceneConfig,
    rng: &mut ChaCha8Rng,
    geom: &Geometry,
) -> Result<ColorImage> {
    let planes = planes.map(|p| {
        p.into_iter()
            .map(|v| {
                let noise = if config.noise_sigma > 0.0 {
                    config.noise_sigma * gaussian(rng)
                } else {
                    0.0
                };
                let v = (gain * config.illumination * v + bias + noise).clamp(0.0, 255.0);
                if config.quantize {
                    v.round()
                } else {
                    v
                }
            })
            .collect()
    });
    ColorImage::from_planes(geom.width, geom.height, planes)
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
            water: Water::new(swells, config.seed),
            camera_height: CAMERA_HEIGHT_M,
            seed: config.seed,
        };
        Ok(Self { geom, placed, world })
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
    let mut noise = noise_stream(config);
    let left_img = staged.left_image(left, config, &mut noise)?;
    let right_img = expose(
        right.planes,
        config.right_gain,
        config.right_bias,
        config,
        &mut noise,
        &geom,
    )?;

    let objects = staged
        .placed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let rect_left = staged.rect_left(p);
            let shift = (p.disparity as usize).min(rect_left.x);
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

/// Which window of a training image becomes the training sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CropStyle {
    /// The top-down sample (section 5, Eq. 1) that best covers the object (highest IoU with its
    /// box): the kind of window recognition will judge in a new scene, background included. This
    /// is how the paper's ten training samples per entity are read here (section 11): samples of
    /// training images, labelled. Measured better than hand crops (see the synthetic pipeline
    /// test): recognition compares whole grid cells, not tight boxes.
    TopDown(SamplingConfig),
    /// The object's box with this share of its width and height added on each side: a person's
    /// hand crop.
    Margin(f64),
}

impl Default for CropStyle {
    fn default() -> Self {
        CropStyle::TopDown(SamplingConfig::default())
    }
}

impl CropStyle {
    /// The training window of `object` in a `width` x `height` image.
    fn window(&self, object: Rect, width: usize, height: usize) -> Result<Rect> {
        match *self {
            CropStyle::TopDown(sampling) => top_down(width, height, &sampling)
                .into_iter()
                .map(|s| s.rect)
                .filter(|r| r.iou(&object) > 0.0)
                .max_by(|a, b| a.iou(&object).total_cmp(&b.iou(&object)))
                .ok_or_else(|| Error::InvalidParameter {
                    name: "crop style",
                    reason: format!("no top-down sample up to k = {} overlaps {object}", sampling.max_k),
                }),
            CropStyle::Margin(m) if m >= 0.0 && m.is_finite() => {
                let (mx, my) = (m * object.w as f64, m * object.h as f64);
                let b = [
                    object.x as f64 - mx,
                    object.y as f64 - my,
                    object.right() as f64 + mx,
                    object.bottom() as f64 + my,
                ];
                Ok(pixel_rect(b, width, height))
            }
            CropStyle::Margin(m) => Err(Error::InvalidParameter {
                name: "crop margin",
                reason: format!("{m} must be finite and not negative"),
            }),
        }
    }
}

/// How training samples of an entity are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainingConfig {
    /// The paper trains each entity on ten samples (section 11).
    pub samples: usize,
    /// Seeds the training scenes; they are mixed so they never coincide with a small test seed.
    pub seed: u64,
    pub crop: CropStyle,
    /// Scene brightness is drawn uniformly from this range for each sample.
    pub illumination: [f32; 2],
    /// Everything else about the training scenes (size, noise).
    pub scene: SceneConfig,
}

/// The paper's ten samples per entity.
pub const DEFAULT_TRAINING_SAMPLES: usize = 10;
/// +-20 % light: morning to noon.
pub const DEFAULT_TRAINING_ILLUMINATION: [f32; 2] = [0.8, 1.2];
/// Mixed into training seeds (SplitMix64's increment) to keep them apart from test seeds.
const TRAINING_SEED_MIX: u64 = 0x9E37_79B9_7F4A_7C15;

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            samples: DEFAULT_TRAINING_SAMPLES,
            seed: 0,
            crop: CropStyle::default(),
            illumination: DEFAULT_TRAINING_ILLUMINATION,
            scene: SceneConfig::default(),
        }
    }
}

/// Training samples of one entity, cut (see [`CropStyle`]) out of the left image of `samples`
/// scenes with their own seeds, so that position, depth (hence scale), background, waves, noise
/// and light all vary.
pub fn training_crops(kind: ObjectKind, config: &TrainingConfig) -> Result<Vec<ColorImage>> {
    let [lo, hi] = config.illumination;
    if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "training illumination",
            reason: format!("{lo}..{hi} must be positive and ordered"),
        });
    }
    let mut light = ChaCha8Rng::seed_from_u64(config.seed ^ TRAINING_SEED_MIX);
    (0..config.samples as u64)
        .map(|i| {
            let seed = config.seed.wrapping_add(i + 1).wrapping_mul(TRAINING_SEED_MIX);
            let illumination = if hi > lo { light.random_range(lo..hi) } else { lo };
            let scene = generate(&SceneConfig {
                seed,
                illumination,
                ..config.scene
            })?;
            let obj = scene
                .object(kind)
                .ok_or_else(|| Error::UnknownLabel(kind.label().to_string()))?;
            let window = config
                .crop
                .window(obj.rect_left, scene.left.width(), scene.left.height())?;
            scene.left.crop(window)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn training_crops_vary_and_hold_the_entity() {
        for crop in [CropStyle::default(), CropStyle::Margin(0.25)] {
            let crops = training_crops(
                ObjectKind::RedBuoy,
                &TrainingConfig {
                    crop,
                    ..TrainingConfig::default()
                },
            )
            .unwrap();
            assert_eq!(crops.len(), DEFAULT_TRAINING_SAMPLES);
            let sizes: std::collections::BTreeSet<(usize, usize)> =
                crops.iter().map(|c| (c.width(), c.height())).collect();
            assert!(sizes.len() > 2, "{crop:?}: the window should vary: {sizes:?}");
            for c in &crops {
                // At least a tenth of every sample is buoy red.
                let red = (0..c.width() * c.height())
                    .filter(|i| c.plane(0)[*i] > c.plane(1)[*i] + 80.0)
                    .count();
                assert!(
                    red * 10 > c.width() * c.height(),
                    "{crop:?}: {red} red pixels of {}x{}",
                    c.width(),
                    c.height()
                );
            }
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
        let bad = TrainingConfig {
            illumination: [1.2, 0.8],
            ..TrainingConfig::default()
        };
        assert!(training_crops(ObjectKind::Cross, &bad).is_err());
        let bad = TrainingConfig {
            crop: CropStyle::Margin(-1.0),
            ..TrainingConfig::default()
        };
        assert!(training_crops(ObjectKind::Cross, &bad).is_err());
    }
}
