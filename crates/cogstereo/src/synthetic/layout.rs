//! The seeded layout of a single scene: where each object stands and at which depth.

use super::render::{Paint, Rgb, Shape, Symbol};
use super::{
    Geometry, ObjectKind, SceneConfig, BASELINE_M, BLUE, BUOY_DIAMETER_M, BUOY_FLOAT, CAMERA_HEIGHT_M, CLEARANCE_PX,
    DOCK_DEPTH_M, DOCK_TOP_M, DOCK_WIDTH_M, GREEN, GREEN_BUOY_DEPTH_M, HIDDEN_SHARE, OCCLUSION_GAP_PX,
    PLACARD_CENTRE_M, PLACARD_SIDE_M, PLACARD_SPACING_M, PLACEMENT_TRIES, POST_TOP_M, POST_WIDTH_M, RED,
    RED_BUOY_DEPTH_M, SUBMERGED_M,
};
use crate::{Error, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One object before rendering.
pub(super) struct Placed {
    pub(super) kind: ObjectKind,
    pub(super) z: f64,
    pub(super) disparity: f64,
    pub(super) shape: Shape,
    pub(super) paint: Paint,
}

/// One surface of an object, before it is placed at a depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Part {
    pub(super) kind: ObjectKind,
    pub(super) shape: Shape,
    pub(super) paint: Paint,
}

/// The colour of a buoy kind; `None` for the other kinds.
pub(super) fn buoy_colour(kind: ObjectKind) -> Option<Rgb> {
    match kind {
        ObjectKind::RedBuoy => Some(RED),
        ObjectKind::GreenBuoy => Some(GREEN),
        _ => None,
    }
}

/// A floating buoy centred on world x, seen as a disc.
pub(super) fn buoy_disc(x: f64) -> Shape {
    let r = BUOY_DIAMETER_M / 2.0;
    Shape::Disc {
        x,
        y: CAMERA_HEIGHT_M - BUOY_FLOAT * r,
        r,
    }
}

/// The dock centred on world x: its three placards (in a random order, left to right; placards
/// first, because at equal depth the first surface in the list is the one seen) and its backboard.
pub(super) fn dock_parts(x: f64, rng: &mut ChaCha8Rng) -> [Part; 4] {
    let mut symbols = [
        (ObjectKind::Triangle, Symbol::Triangle, RED),
        (ObjectKind::Cross, Symbol::Cross, GREEN),
        (ObjectKind::Circle, Symbol::Circle, BLUE),
    ];
    // Fisher-Yates with the layout's numbers.
    for i in (1..symbols.len()).rev() {
        symbols.swap(i, rng.random_range(0..=i));
    }
    let half = PLACARD_SIDE_M / 2.0;
    let cy = CAMERA_HEIGHT_M - PLACARD_CENTRE_M;
    let placard = |i: usize| {
        let (kind, symbol, colour) = symbols[i];
        let px = x + (i as f64 - 1.0) * PLACARD_SPACING_M;
        Part {
            kind,
            shape: Shape::Box {
                x0: px - half,
                y0: cy - half,
                x1: px + half,
                y1: cy + half,
            },
            paint: Paint::Placard { symbol, colour },
        }
    };
    let half_width = DOCK_WIDTH_M / 2.0;
    let board = Part {
        kind: ObjectKind::Dock,
        shape: Shape::Box {
            x0: x - half_width,
            y0: CAMERA_HEIGHT_M - DOCK_TOP_M,
            x1: x + half_width,
            y1: CAMERA_HEIGHT_M + SUBMERGED_M,
        },
        paint: Paint::Dock,
    };
    [placard(0), placard(1), placard(2), board]
}

/// Whether two left-image boxes `[u0, v0, u1, v1]`, each moved left by its disparity in the right
/// image, stay `CLEARANCE_PX` apart in both views.
pub(super) fn apart(a: [f64; 4], da: f64, b: [f64; 4], db: f64) -> bool {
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
        for _ in 0..PLACEMENT_TRIES {
            let (z, d) = self.depth(range);
            let u = self.column(BUOY_DIAMETER_M * self.geom.focal / z, d)?;
            let shape = buoy_disc(self.geom.world_x(u, z));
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
        for part in dock_parts(x, self.rng) {
            self.push(part.kind, (z, d), part.shape, part.paint);
        }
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
pub(super) fn layout(geom: Geometry, config: &SceneConfig, rng: &mut ChaCha8Rng) -> Result<Vec<Placed>> {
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
