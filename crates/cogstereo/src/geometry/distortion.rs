//! Brown-Conrady ("plumb_bob") lens distortion of normalised image points, and its iterative
//! inverse, as OpenCV's `projectPoints` and `undistortPoints` compute them.

use super::Point2;
use serde::{Deserialize, Serialize};

/// Brown-Conrady ("plumb_bob") lens distortion, OpenCV's order k1, k2, p1, p2, k3.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

/// How [`Distortion::undistort`] iterates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UndistortConfig {
    /// At most this many fixed-point iterations.
    pub max_iterations: usize,
    /// Stop once an iteration moves the point by less than this (normalised units); 0 runs
    /// every iteration.
    pub tolerance: f64,
}

impl UndistortConfig {
    /// OpenCV's `undistortPoints` default: 5 iterations, no early stop. `stereoRectify` measures
    /// its image corners with it, so [`stereo_rectify`](super::stereo_rectify) does too.
    pub const OPENCV: Self = Self {
        max_iterations: 5,
        tolerance: 0.0,
    };
}

impl Default for UndistortConfig {
    /// Iterates to convergence (OpenCV's `undistortPointsIter` with a tight criterion): far more
    /// accurate than [`UndistortConfig::OPENCV`] near the corners of a strongly distorted lens.
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-12,
        }
    }
}

impl Distortion {
    /// From OpenCV's coefficient vector `[k1, k2, p1, p2(, k3)]`; `None` unless 4 or 5 values.
    pub fn from_coefficients(c: &[f64]) -> Option<Self> {
        match *c {
            [k1, k2, p1, p2] => Some(Self {
                k1,
                k2,
                p1,
                p2,
                k3: 0.0,
            }),
            [k1, k2, p1, p2, k3] => Some(Self { k1, k2, p1, p2, k3 }),
            _ => None,
        }
    }

    pub fn is_zero(&self) -> bool {
        [self.k1, self.k2, self.p1, self.p2, self.k3].iter().all(|v| *v == 0.0)
    }

    /// Radial factor 1 + k1 r^2 + k2 r^4 + k3 r^6.
    fn radial(&self, r2: f64) -> f64 {
        1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
    }

    /// Tangential shift (2 p1 x y + p2 (r^2 + 2 x^2), p1 (r^2 + 2 y^2) + 2 p2 x y).
    fn tangential(&self, x: f64, y: f64, r2: f64) -> (f64, f64) {
        (
            2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Distorts an ideal normalised point: x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + tangential
    /// (OpenCV `projectPoints`).
    pub fn distort(&self, p: Point2) -> Point2 {
        let r2 = p.x * p.x + p.y * p.y;
        let radial = self.radial(r2);
        let (dx, dy) = self.tangential(p.x, p.y, r2);
        Point2::new(p.x * radial + dx, p.y * radial + dy)
    }

    /// The ideal normalised point whose distortion is `p`, by OpenCV's fixed-point iteration
    /// (`cvUndistortPointsInternal`): x <- (x_d - tangential(x)) / radial(x), starting at x_d.
    /// Where the radial factor turns non-positive (far outside the lens's valid field) the
    /// iteration stops and returns `p`, as OpenCV does.
    pub fn undistort(&self, p: Point2, config: &UndistortConfig) -> Point2 {
        if self.is_zero() {
            return p;
        }
        let mut q = p;
        for _ in 0..config.max_iterations {
            let r2 = q.x * q.x + q.y * q.y;
            let radial = self.radial(r2);
            if radial <= 0.0 {
                return p;
            }
            let (dx, dy) = self.tangential(q.x, q.y, r2);
            let next = Point2::new((p.x - dx) / radial, (p.y - dy) / radial);
            let step = next.distance(q);
            q = next;
            if step < config.tolerance {
                break;
            }
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chessboard sample's left lens (strong barrel distortion).
    const LENS: Distortion = Distortion {
        k1: -0.265,
        k2: -0.0467,
        p1: 0.00183,
        p2: -0.000315,
        k3: 0.252,
    };

    #[test]
    fn undistort_inverts_distort() {
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.55, 0.4), (0.6, 0.45)] {
            let ideal = Point2::new(x, y);
            let back = LENS.undistort(LENS.distort(ideal), &UndistortConfig::default());
            assert!(back.distance(ideal) < 1e-9, "{ideal:?} -> {back:?}");
        }
    }

    #[test]
    fn opencv_iteration_count_is_looser_near_the_corner() {
        let ideal = Point2::new(0.6, 0.45);
        let d = LENS.distort(ideal);
        let five = LENS.undistort(d, &UndistortConfig::OPENCV);
        assert!(five.distance(ideal) > 1e-6);
        assert_eq!(Distortion::default().undistort(d, &UndistortConfig::OPENCV), d);
    }

    #[test]
    fn coefficients_of_four_or_five() {
        assert_eq!(
            Distortion::from_coefficients(&[1.0, 2.0, 3.0, 4.0]).map(|d| d.k3),
            Some(0.0)
        );
        assert!(Distortion::from_coefficients(&[1.0; 8]).is_none());
    }
}
