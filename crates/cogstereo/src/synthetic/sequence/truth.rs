//! The per-frame truth of a sequence's objects: what the left image shows of each.

use crate::synthetic::render::Shape;
use crate::synthetic::{ObjectKind, Staged, CAMERA_HEIGHT_M};
use crate::{Point3, Rect};
use serde::{Deserialize, Serialize};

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

/// Smallest box holding pixel columns and rows seen so far.
#[derive(Debug, Clone, Copy)]
pub(super) struct Bounds {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    count: usize,
}

impl Bounds {
    pub(super) const EMPTY: Bounds = Bounds {
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
        count: 0,
    };

    pub(super) fn add(&mut self, x: usize, y: usize) {
        self.x0 = self.x0.min(x);
        self.y0 = self.y0.min(y);
        self.x1 = self.x1.max(x + 1);
        self.y1 = self.y1.max(y + 1);
        self.count += 1;
    }

    pub(super) fn rect(&self) -> Option<Rect> {
        (self.count > 0).then(|| Rect::new(self.x0, self.y0, self.x1 - self.x0, self.y1 - self.y0))
    }
}

/// Each object's truth: its footprint's centre rays, cast as the renderer casts them.
pub(super) fn truth_of(staged: &Staged) -> Vec<TrackTruth> {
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
