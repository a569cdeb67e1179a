//! Small value types shared by every stage.

use serde::{Deserialize, Serialize};
use std::fmt;

/// An axis-aligned rectangle in pixel coordinates: columns `x..x+w`, rows `y..y+h`.
///
/// Serialised as `[x, y, w, h]`, the form used by the CLI and the evaluation files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "[usize; 4]", into = "[usize; 4]")]
pub struct Rect {
    pub x: usize,
    pub y: usize,
    pub w: usize,
    pub h: usize,
}

impl Rect {
    pub const fn new(x: usize, y: usize, w: usize, h: usize) -> Self {
        Self { x, y, w, h }
    }

    /// One past the last column.
    pub const fn right(&self) -> usize {
        self.x + self.w
    }

    /// One past the last row.
    pub const fn bottom(&self) -> usize {
        self.y + self.h
    }

    pub const fn area(&self) -> usize {
        self.w * self.h
    }

    /// Whether the rectangle is non-empty and lies inside a `width` x `height` image.
    pub const fn fits(&self, width: usize, height: usize) -> bool {
        self.w > 0 && self.h > 0 && self.right() <= width && self.bottom() <= height
    }

    /// Checks [`Rect::fits`], naming the window in the error.
    pub fn check_inside(&self, width: usize, height: usize) -> crate::Result<()> {
        if self.w == 0 || self.h == 0 {
            return Err(crate::Error::EmptyWindow(*self));
        }
        if !self.fits(width, height) {
            return Err(crate::Error::WindowOutside {
                rect: *self,
                width,
                height,
            });
        }
        Ok(())
    }

    /// Intersection over union, in [0, 1].
    pub fn iou(&self, other: &Rect) -> f64 {
        let x0 = self.x.max(other.x);
        let y0 = self.y.max(other.y);
        let x1 = self.right().min(other.right());
        let y1 = self.bottom().min(other.bottom());
        if x1 <= x0 || y1 <= y0 {
            return 0.0;
        }
        let inter = ((x1 - x0) * (y1 - y0)) as f64;
        let union = (self.area() + other.area()) as f64 - inter;
        if union <= 0.0 {
            0.0
        } else {
            inter / union
        }
    }

    /// Centre in pixel coordinates (continuous: the centre of a 1x1 rect at 0 is 0.5).
    pub fn centre(&self) -> (f64, f64) {
        (self.x as f64 + self.w as f64 / 2.0, self.y as f64 + self.h as f64 / 2.0)
    }
}

impl From<[usize; 4]> for Rect {
    fn from(a: [usize; 4]) -> Self {
        Rect::new(a[0], a[1], a[2], a[3])
    }
}

impl From<Rect> for [usize; 4] {
    fn from(r: Rect) -> Self {
        [r.x, r.y, r.w, r.h]
    }
}

impl fmt::Display for Rect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[x={}, y={}, w={}, h={}]", self.x, self.y, self.w, self.h)
    }
}

impl std::str::FromStr for Rect {
    type Err = String;

    /// Parses `x,y,w,h`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(format!("expected x,y,w,h, got '{s}'"));
        }
        let mut v = [0usize; 4];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p
                .parse()
                .map_err(|_| format!("'{p}' in '{s}' is not a non-negative integer"))?;
        }
        Ok(Rect::from(v))
    }
}

/// The width and height of a box in pixels, without its position: the size an entity was taught at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "[usize; 2]", into = "[usize; 2]")]
pub struct Extent {
    pub w: usize,
    pub h: usize,
}

impl Extent {
    pub const fn new(w: usize, h: usize) -> Self {
        Self { w, h }
    }

    /// The same box turned by a quarter: width and height swapped.
    pub const fn transposed(self) -> Self {
        Self { w: self.h, h: self.w }
    }
}

impl From<[usize; 2]> for Extent {
    fn from(a: [usize; 2]) -> Self {
        Extent::new(a[0], a[1])
    }
}

impl From<Extent> for [usize; 2] {
    fn from(e: Extent) -> Self {
        [e.w, e.h]
    }
}

impl Rect {
    /// The rectangle's size.
    pub const fn extent(&self) -> Extent {
        Extent::new(self.w, self.h)
    }
}

/// A 3D point in the left camera's frame, in the calibration's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 3]", into = "[f64; 3]")]
pub struct Point3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<[f64; 3]> for Point3 {
    fn from(a: [f64; 3]) -> Self {
        Point3 {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
}

impl From<Point3> for [f64; 3] {
    fn from(p: Point3) -> Self {
        [p.x, p.y, p.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_identical_and_disjoint() {
        let a = Rect::new(0, 0, 10, 10);
        assert_eq!(a.iou(&a), 1.0);
        assert_eq!(a.iou(&Rect::new(10, 0, 5, 5)), 0.0);
        let b = Rect::new(5, 0, 10, 10);
        assert!((a.iou(&b) - 50.0 / 150.0).abs() < 1e-12);
    }

    #[test]
    fn parse_and_check() {
        let r: Rect = "1, 2,3,4".parse().unwrap();
        assert_eq!(r, Rect::new(1, 2, 3, 4));
        assert!("1,2,3".parse::<Rect>().is_err());
        assert!(r.check_inside(4, 6).is_ok());
        assert!(r.check_inside(3, 6).is_err());
    }
}
