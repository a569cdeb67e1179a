//! Epipolar geometry of an unrectified rig: the essential and fundamental matrices, the
//! epipolar line l' = F x of a left pixel (paper section 10, step 1: "determine the equation of
//! the epipolar line from the calibration parameters") and the points a matcher scans along it
//! (step 2: "scan the epipolar line location by location").
//!
//! With lens distortion the raw right image sees the line as a curve: [`EpipolarLine`] is the
//! line in the right camera's ideal (undistorted) pixel coordinates, and [`EpipolarScan::points`]
//! are raw (distorted) right pixels, so windows can be sampled from the raw image directly.

use super::{Point2, StereoRig, UndistortConfig};
use crate::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The skew-symmetric matrix [t]x, with [t]x v = t x v.
fn cross_matrix(t: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0)
}

impl StereoRig {
    /// The essential matrix E = [T]x R: x_r^T E x_l = 0 for normalised points (Hartley &
    /// Zisserman Eq. 9.12; OpenCV `stereoCalibrate`'s E).
    pub fn essential(&self) -> Matrix3<f64> {
        cross_matrix(&self.translation) * self.rotation
    }

    /// The fundamental matrix F = K_r^-T [T]x R K_l^-1: x_r^T F x_l = 0 for ideal (undistorted)
    /// pixels (Hartley & Zisserman Eq. 9.2; OpenCV `stereoCalibrate`'s F, up to scale).
    pub fn fundamental(&self) -> Result<Matrix3<f64>> {
        let kl = self.left.k.try_inverse();
        let kr = self.right.k.try_inverse();
        match (kl, kr) {
            (Some(kl), Some(kr)) => Ok(kr.transpose() * self.essential() * kl),
            _ => Err(Error::Degenerate("a camera matrix is singular".into())),
        }
    }
}

/// A line a x + b y + c = 0 in the right image's ideal pixel coordinates, scaled so that
/// a^2 + b^2 = 1: [`EpipolarLine::distance`] is then in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpipolarLine {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl EpipolarLine {
    /// The epipolar line l' = F x of the ideal left pixel `left` (undistorted).
    pub fn from_fundamental(f: &Matrix3<f64>, left: Point2) -> Result<Self> {
        let l = f * left.homogeneous();
        let n = l.x.hypot(l.y);
        if !(n > 0.0 && n.is_finite()) {
            return Err(Error::Degenerate(format!(
                "the epipolar line of ({}, {}) is undefined (the point is the epipole)",
                left.x, left.y
            )));
        }
        Ok(Self {
            a: l.x / n,
            b: l.y / n,
            c: l.z / n,
        })
    }

    /// Signed distance of `p` from the line, in pixels.
    pub fn distance(&self, p: Point2) -> f64 {
        self.a * p.x + self.b * p.y + self.c
    }

    /// The unit direction along the line, (-b, a).
    pub fn direction(&self) -> Point2 {
        Point2::new(-self.b, self.a)
    }
}

/// The depths a scan covers, in the calibration's units, or the disparities, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ScanRange {
    /// From `min` (> 0) to `max` (may be infinite).
    Depth { min: f64, max: f64 },
    /// Disparities `min..=max`, read as depth Z = f B / (d + doffs) ([`StereoRig::depth`]):
    /// exact for a rectified rig, the equivalent rectified disparity otherwise. d + doffs <= 0
    /// means infinitely far.
    Disparity { min: f64, max: f64 },
}

impl ScanRange {
    /// The inverse depths [near, far] reversed: (w_far, w_near), w = 1 / Z, w_far >= 0.
    fn inverse_depths(&self, rig: &StereoRig) -> Result<(f64, f64)> {
        let (far, near) = match *self {
            ScanRange::Depth { min, max } => {
                if !(min > 0.0 && max > min) {
                    return Err(Error::InvalidParameter {
                        name: "depth range",
                        reason: format!("need 0 < min < max, got {min}..{max}"),
                    });
                }
                (1.0 / max, 1.0 / min)
            }
            ScanRange::Disparity { min, max } => {
                let fb = rig.left.fx() * rig.baseline();
                let w = |d: f64| ((d + rig.doffs()) / fb).max(0.0);
                if !(max > min && w(max) > 0.0) {
                    return Err(Error::InvalidParameter {
                        name: "disparity range",
                        reason: format!("need min < max and max + doffs > 0, got {min}..{max}"),
                    });
                }
                (w(min), w(max))
            }
        };
        Ok((far, near))
    }
}

/// How [`epipolar_scan`] samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpipolarScanConfig {
    /// The spacing of the scanned points along the line, in right-image pixels.
    pub step_px: f64,
    pub undistort: UndistortConfig,
}

impl Default for EpipolarScanConfig {
    fn default() -> Self {
        Self {
            step_px: 1.0,
            undistort: UndistortConfig::default(),
        }
    }
}

/// One scanned location: the raw right pixel where the left point would be at `depth`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScanPoint {
    /// Raw (distorted) right-image pixel.
    pub right: Point2,
    /// 1 / depth in the left frame, in inverse calibration units; 0 is infinitely far.
    pub inverse_depth: f64,
}

impl ScanPoint {
    /// Depth in the left frame (infinite for `inverse_depth` 0).
    pub fn depth(&self) -> f64 {
        1.0 / self.inverse_depth
    }
}

/// The epipolar line of a left point and the right pixels along it, far to near.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpipolarScan {
    /// The raw left pixel.
    pub left: Point2,
    pub line: EpipolarLine,
    pub points: Vec<ScanPoint>,
}

/// Samples of the projection used to measure the curve's length before spacing the points.
const LENGTH_PROBES: usize = 64;

/// The right pixels to scan for the raw left pixel `left`: the left ray's points X(w) = x / w
/// (x the undistorted ray with z = 1) projected into the raw right image, with w evenly spaced
/// over the range's inverse depths, about `step_px` apart. Points behind the right camera or
/// outside the right image (when the rig knows its size) are left out.
pub fn epipolar_scan(
    rig: &StereoRig,
    left: Point2,
    range: ScanRange,
    config: &EpipolarScanConfig,
) -> Result<EpipolarScan> {
    if !(config.step_px.is_finite() && config.step_px > 0.0) {
        return Err(Error::InvalidParameter {
            name: "step_px",
            reason: format!("{} must be positive", config.step_px),
        });
    }
    let ray = rig.left.undistort_pixel(left, &config.undistort);
    let line = EpipolarLine::from_fundamental(&rig.fundamental()?, rig.left.to_pixel(ray))?;
    let (w_far, w_near) = range.inverse_depths(rig)?;
    let rd = rig.rotation * ray.homogeneous();
    // X_r(w) = (R x + w T) / w; its projection does not depend on the positive factor 1 / w.
    let project = |w: f64| rig.right.project(&(rd + rig.translation * w));
    let probe = |i: usize| project(w_far + (w_near - w_far) * i as f64 / LENGTH_PROBES as f64);
    let probes: Vec<Option<Point2>> = (0..=LENGTH_PROBES).map(probe).collect();
    let length: f64 = probes.windows(2).filter_map(|p| Some(p[0]?.distance(p[1]?))).sum();
    const MAX_POINTS: f64 = 1e6;
    let n = ((length / config.step_px).ceil().min(MAX_POINTS) as usize).max(1) + 1;
    let inside = |p: &Point2| {
        !rig.has_image_size()
            || (p.x >= 0.0 && p.y >= 0.0 && p.x <= (rig.width - 1) as f64 && p.y <= (rig.height - 1) as f64)
    };
    let points = (0..n)
        .filter_map(|i| {
            let w = w_far + (w_near - w_far) * i as f64 / (n - 1) as f64;
            project(w).filter(inside).map(|right| ScanPoint {
                right,
                inverse_depth: w,
            })
        })
        .collect();
    Ok(EpipolarScan { left, line, points })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Camera, Distortion};
    use nalgebra::Rotation3;

    fn tilted_rig() -> StereoRig {
        let mut rig = StereoRig::rectified(800.0, 320.0, 330.0, 240.0, 0.1, 640, 480, None).unwrap();
        rig.rotation = *Rotation3::from_euler_angles(0.01, -0.02, 0.015).matrix();
        rig.translation = Vector3::new(-0.1, 0.004, 0.002);
        rig.right = Camera {
            distortion: Distortion {
                k1: -0.2,
                k2: 0.05,
                ..Default::default()
            },
            ..rig.right
        };
        rig
    }

    #[test]
    fn fundamental_holds_for_projected_points() {
        let rig = tilted_rig();
        let f = rig.fundamental().unwrap();
        for p in [Vector3::new(0.3, -0.2, 2.0), Vector3::new(-0.5, 0.4, 5.0)] {
            let xl = rig.left.to_pixel(Point2::from_homogeneous(&p).unwrap());
            let pr = rig.rotation * p + rig.translation;
            let xr = rig.right.to_pixel(Point2::from_homogeneous(&pr).unwrap());
            let line = EpipolarLine::from_fundamental(&f, xl).unwrap();
            assert!(line.distance(xr).abs() < 1e-9);
        }
    }

    #[test]
    fn scan_passes_through_the_true_match_about_a_pixel_apart() {
        let rig = tilted_rig();
        let p = Vector3::new(0.3, -0.2, 2.0);
        let xl = rig.left.project(&p).unwrap();
        let xr = rig.right.project(&(rig.rotation * p + rig.translation)).unwrap();
        let range = ScanRange::Depth { min: 0.5, max: 50.0 };
        let scan = epipolar_scan(&rig, xl, range, &EpipolarScanConfig::default()).unwrap();
        let nearest = scan
            .points
            .iter()
            .map(|s| s.right.distance(xr))
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.6, "nearest scanned point {nearest} px from the match");
        let steps: Vec<f64> = scan
            .points
            .windows(2)
            .map(|w| w[0].right.distance(w[1].right))
            .collect();
        assert!(
            steps.iter().all(|s| *s < 1.5),
            "max step {:?}",
            steps.iter().cloned().fold(0.0, f64::max)
        );
        // Every ideal (undistorted) scanned point lies on the line.
        for s in &scan.points {
            let ideal = rig
                .right
                .to_pixel(rig.right.undistort_pixel(s.right, &UndistortConfig::default()));
            assert!(scan.line.distance(ideal).abs() < 1e-6);
        }
    }

    #[test]
    fn rectified_scan_is_the_row_over_the_disparities() {
        let rig = StereoRig::rectified(800.0, 320.0, 330.0, 240.0, 0.1, 640, 480, None).unwrap();
        let range = ScanRange::Disparity { min: 0.0, max: 40.0 };
        let scan = epipolar_scan(&rig, Point2::new(400.0, 100.0), range, &EpipolarScanConfig::default()).unwrap();
        assert_eq!(scan.points.len(), 41);
        assert!(scan.points.iter().all(|s| (s.right.y - 100.0).abs() < 1e-9));
        // x_r = x_l - d - ... here with doffs: x_r = x_l + doffs - (d + doffs) = x_l - d.
        assert!((scan.points[0].right.x - 400.0).abs() < 1e-9);
        assert!((scan.points[40].right.x - 360.0).abs() < 1e-9);
        assert!(scan.line.b.abs() > 0.999);
    }
}
