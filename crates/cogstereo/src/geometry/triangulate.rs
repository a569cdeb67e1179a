//! Triangulation of a matched pair of raw pixels on any calibrated rig, with the depth
//! uncertainty that a disparity (match position) uncertainty implies.
//!
//! Both methods work on undistorted normalised rays: the left camera at the origin, the right
//! camera's centre at C_r = -R^T T with its ray directions R^T x_r.
//! - [`TriangulationMethod::Midpoint`]: the midpoint of the shortest segment between the rays
//!   (Hartley & Zisserman section 12.1, "mid-point method").
//! - [`TriangulationMethod::Dlt`]: the linear (DLT) solution of x_l ~ [I | 0] X, x_r ~ [R | T] X
//!   by SVD (Hartley & Zisserman section 12.2; OpenCV `triangulatePoints`).

use super::{EpipolarLine, Point2, StereoRig, UndistortConfig};
use crate::{Error, Point3, Result};
use nalgebra::{Matrix3x4, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TriangulationMethod {
    #[default]
    Midpoint,
    Dlt,
}

/// Parameters of [`triangulate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangulationConfig {
    pub method: TriangulationMethod,
    /// The match's uncertainty along the epipolar line, in right-image pixels (the disparity
    /// uncertainty); [`TriangulatedPoint::depth_sigma`] follows from it.
    pub disparity_sigma: f64,
    pub undistort: UndistortConfig,
}

impl Default for TriangulationConfig {
    /// Half a pixel: the rounding of an integer-pixel match.
    fn default() -> Self {
        Self {
            method: TriangulationMethod::default(),
            disparity_sigma: 0.5,
            undistort: UndistortConfig::default(),
        }
    }
}

/// A triangulated point in the left camera's frame, in the calibration's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangulatedPoint {
    pub point: Point3,
    /// Depth uncertainty: |dZ/dd| * disparity_sigma, d the right pixel's position along the
    /// epipolar line (for a rectified rig, Z^2 / (f B) * sigma_d, as
    /// [`StereoRig::depth_uncertainty`]).
    pub depth_sigma: f64,
    /// The shortest distance between the two rays (0 for a perfect match), in the
    /// calibration's units.
    pub ray_gap: f64,
}

/// Minimum |sin| of the angle between the rays: below it they are taken as parallel.
const PARALLEL_SIN: f64 = 1e-12;

/// The point and the ray gap for the normalised rays `xl`, `xr`.
fn solve(rig: &StereoRig, xl: Point2, xr: Point2, method: TriangulationMethod) -> Result<(Vector3<f64>, f64)> {
    let rt = rig.rotation.transpose();
    let centre_r = -(rt * rig.translation);
    let (dl, dr) = (xl.homogeneous(), rt * xr.homogeneous());
    // Closest points centre_l + s dl and centre_r + u dr (centre_l = 0).
    let w0 = -centre_r;
    let (a, b, c) = (dl.dot(&dl), dl.dot(&dr), dr.dot(&dr));
    let (d, e) = (dl.dot(&w0), dr.dot(&w0));
    let denom = a * c - b * b;
    if denom <= PARALLEL_SIN * a * c {
        return Err(Error::Degenerate(
            "the two rays are parallel: the point is at infinity".into(),
        ));
    }
    let s = (b * e - c * d) / denom;
    let u = (a * e - b * d) / denom;
    if s <= 0.0 || u <= 0.0 {
        return Err(Error::Degenerate(
            "the rays meet behind a camera: not a valid match".into(),
        ));
    }
    let (pl, pr) = (dl * s, centre_r + dr * u);
    let gap = (pl - pr).norm();
    let point = match method {
        TriangulationMethod::Midpoint => (pl + pr) / 2.0,
        TriangulationMethod::Dlt => dlt(rig, xl, xr)?,
    };
    Ok((point, gap))
}

/// DLT: the null vector of the 4x4 system x (P row 3) - (P row 1), y (P row 3) - (P row 2).
fn dlt(rig: &StereoRig, xl: Point2, xr: Point2) -> Result<Vector3<f64>> {
    let pl = Matrix3x4::identity();
    let mut pr = Matrix3x4::zeros();
    pr.fixed_view_mut::<3, 3>(0, 0).copy_from(&rig.rotation);
    pr.set_column(3, &rig.translation);
    let mut a = Matrix4::zeros();
    for (i, (p, x)) in [(pl, xl), (pr, xr)].iter().enumerate() {
        a.set_row(2 * i, &(p.row(2) * x.x - p.row(0)));
        a.set_row(2 * i + 1, &(p.row(2) * x.y - p.row(1)));
    }
    let svd = a.svd(false, true);
    let v_t = svd
        .v_t
        .ok_or_else(|| Error::Degenerate("the DLT system has no solution".into()))?;
    let (i_min, _) = svd.singular_values.argmin();
    let h = v_t.row(i_min);
    if h[3].abs() < f64::EPSILON {
        return Err(Error::Degenerate("the point is at infinity".into()));
    }
    Ok(Vector3::new(h[0], h[1], h[2]) / h[3])
}

/// Triangulates the raw left pixel `left` with its match at the raw right pixel `right`, both
/// undistorted first. The depth uncertainty is the central difference of the depth when the
/// right point moves along its epipolar line, times `disparity_sigma`.
pub fn triangulate(
    rig: &StereoRig,
    left: Point2,
    right: Point2,
    config: &TriangulationConfig,
) -> Result<TriangulatedPoint> {
    let xl = rig.left.undistort_pixel(left, &config.undistort);
    let xr = rig.right.undistort_pixel(right, &config.undistort);
    let (p, ray_gap) = solve(rig, xl, xr, config.method)?;
    // Move the ideal right pixel by +-h along the epipolar line.
    const STEP_PX: f64 = 1e-3;
    let line = EpipolarLine::from_fundamental(&rig.fundamental()?, rig.left.to_pixel(xl))?;
    let ideal = rig.right.to_pixel(xr);
    let dir = line.direction();
    let depth_at = |h: f64| -> Result<f64> {
        let moved = rig
            .right
            .from_pixel(Point2::new(ideal.x + h * dir.x, ideal.y + h * dir.y));
        Ok(solve(rig, xl, moved, TriangulationMethod::Midpoint)?.0.z)
    };
    let slope = (depth_at(STEP_PX)? - depth_at(-STEP_PX)?) / (2.0 * STEP_PX);
    Ok(TriangulatedPoint {
        point: Point3 { x: p.x, y: p.y, z: p.z },
        depth_sigma: slope.abs() * config.disparity_sigma,
        ray_gap,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Camera, Distortion};
    use nalgebra::Rotation3;

    #[test]
    fn rectified_rig_agrees_with_disparity_depth() {
        let rig = StereoRig::rectified(1000.0, 300.0, 330.0, 250.0, 200.0, 640, 480, None).unwrap();
        let (left, d) = (Point2::new(400.0, 260.0), 70.0);
        let right = Point2::new(left.x - d, left.y);
        for method in [TriangulationMethod::Midpoint, TriangulationMethod::Dlt] {
            let config = TriangulationConfig {
                method,
                ..Default::default()
            };
            let t = triangulate(&rig, left, right, &config).unwrap();
            let want = rig.point(left.x, left.y, d).unwrap();
            assert!(
                (t.point.z - want.z).abs() < 1e-6 && (t.point.x - want.x).abs() < 1e-6,
                "{t:?}"
            );
            let sigma = rig.depth_uncertainty(d, config.disparity_sigma).unwrap();
            assert!(
                (t.depth_sigma - sigma).abs() < 1e-4 * sigma,
                "{} vs {sigma}",
                t.depth_sigma
            );
            assert!(t.ray_gap < 1e-9);
        }
    }

    #[test]
    fn unrectified_rig_recovers_the_point() {
        let mut rig = StereoRig::rectified(700.0, 320.0, 310.0, 240.0, 0.12, 640, 480, None).unwrap();
        rig.rotation = *Rotation3::from_euler_angles(-0.01, 0.03, 0.02).matrix();
        rig.translation = Vector3::new(-0.12, 0.003, -0.004);
        rig.left = Camera {
            distortion: Distortion {
                k1: -0.25,
                k2: 0.1,
                p1: 0.001,
                ..Default::default()
            },
            ..rig.left
        };
        let x = Vector3::new(0.2, -0.1, 1.7);
        let left = rig.left.project(&x).unwrap();
        let right = rig.right.project(&(rig.rotation * x + rig.translation)).unwrap();
        for method in [TriangulationMethod::Midpoint, TriangulationMethod::Dlt] {
            let config = TriangulationConfig {
                method,
                ..Default::default()
            };
            let t = triangulate(&rig, left, right, &config).unwrap();
            let p = Vector3::new(t.point.x, t.point.y, t.point.z);
            assert!((p - x).norm() < 1e-8, "{method:?}: {p:?}");
            // Z^2 / (f B) sigma is a good guide for a near-rectified rig.
            let approx = x.z * x.z / (700.0 * 0.12) * 0.5;
            assert!(
                (t.depth_sigma / approx - 1.0).abs() < 0.1,
                "{} vs {approx}",
                t.depth_sigma
            );
        }
        // Swapped pixels meet behind the cameras.
        assert!(triangulate(&rig, right, left, &TriangulationConfig::default()).is_err());
    }
}
