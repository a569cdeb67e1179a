//! A point on an image plane: a pixel position or a normalised (z = 1) image coordinate.
//!
//! Pixel convention: OpenCV's, the centre of pixel (i, j) is at (i, j). A window [`Rect`] of
//! `w` x `h` pixels at (x, y) has its centre at (x + (w - 1) / 2, y + (h - 1) / 2), see
//! [`Point2::centre_of`]; note that [`Rect::centre`] uses the continuous convention, 0.5 further.

use crate::Rect;
use serde::{Deserialize, Serialize};

/// A 2D point: pixel coordinates, or normalised image coordinates (x / z, y / z) of a ray.
///
/// Serialised as `[x, y]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Point2 {
    pub x: f64,
    pub y: f64,
}

impl Point2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// The centre of a pixel window, in OpenCV's pixel-centre convention.
    pub fn centre_of(rect: Rect) -> Self {
        Self::new(
            rect.x as f64 + (rect.w as f64 - 1.0) / 2.0,
            rect.y as f64 + (rect.h as f64 - 1.0) / 2.0,
        )
    }

    /// Euclidean distance to `other`.
    pub fn distance(&self, other: Point2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// Homogeneous coordinates (x, y, 1).
    pub fn homogeneous(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(self.x, self.y, 1.0)
    }

    /// The point of homogeneous `v` (x / z, y / z); `None` at or behind infinity (z <= 0).
    pub fn from_homogeneous(v: &nalgebra::Vector3<f64>) -> Option<Self> {
        (v.z > 0.0).then(|| Self::new(v.x / v.z, v.y / v.z))
    }
}

impl From<(f64, f64)> for Point2 {
    fn from((x, y): (f64, f64)) -> Self {
        Self::new(x, y)
    }
}

impl From<[f64; 2]> for Point2 {
    fn from([x, y]: [f64; 2]) -> Self {
        Self::new(x, y)
    }
}

impl From<Point2> for [f64; 2] {
    fn from(p: Point2) -> Self {
        [p.x, p.y]
    }
}
