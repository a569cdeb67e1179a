use crate::{Error, Point3, Result};
use nalgebra::{Matrix3, Vector3};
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

impl Distortion {
    pub fn is_zero(&self) -> bool {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
            .iter()
            .all(|v| *v == 0.0)
    }
}

/// One pinhole camera: intrinsic matrix K and lens distortion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub k: Matrix3<f64>,
    pub distortion: Distortion,
}

impl Camera {
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self {
            k: Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0),
            distortion: Distortion::default(),
        }
    }

    pub fn fx(&self) -> f64 {
        self.k[(0, 0)]
    }

    pub fn fy(&self) -> f64 {
        self.k[(1, 1)]
    }

    pub fn cx(&self) -> f64 {
        self.k[(0, 2)]
    }

    pub fn cy(&self) -> f64 {
        self.k[(1, 2)]
    }
}

/// A calibrated stereo pair. The right camera's frame is `X_r = rotation * X_l + translation`, as
/// OpenCV's `stereoCalibrate` gives R and T. Points are in the left camera's frame, in the
/// calibration's units (millimetres for Middlebury).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StereoRig {
    pub left: Camera,
    pub right: Camera,
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    pub width: usize,
    pub height: usize,
    /// The disparity search range the calibration suggests (Middlebury's ndisp).
    pub ndisp: Option<usize>,
}

impl StereoRig {
    /// A rectified rig: both cameras share rows; the right camera sits `baseline` along +x.
    #[allow(clippy::too_many_arguments)]
    pub fn rectified(
        focal: f64,
        cx0: f64,
        cx1: f64,
        cy: f64,
        baseline: f64,
        width: usize,
        height: usize,
        ndisp: Option<usize>,
    ) -> Result<Self> {
        if !(focal > 0.0 && focal.is_finite()) {
            return Err(Error::Degenerate(format!(
                "focal length {focal} must be positive"
            )));
        }
        if !(baseline > 0.0 && baseline.is_finite()) {
            return Err(Error::Degenerate(format!(
                "baseline {baseline} must be positive"
            )));
        }
        Ok(Self {
            left: Camera::new(focal, focal, cx0, cy),
            right: Camera::new(focal, focal, cx1, cy),
            rotation: Matrix3::identity(),
            translation: Vector3::new(-baseline, 0.0, 0.0),
            width,
            height,
            ndisp,
        })
    }

    /// Whether rows correspond (identity rotation, translation along x, no distortion, equal
    /// vertical intrinsics): the epipolar line of a left pixel is the same row on the right.
    pub fn is_rectified(&self) -> bool {
        const TOL: f64 = 1e-9;
        (self.rotation - Matrix3::identity()).abs().max() < TOL
            && self.translation.y.abs() < TOL
            && self.translation.z.abs() < TOL
            && self.left.distortion.is_zero()
            && self.right.distortion.is_zero()
            && (self.left.fy() - self.right.fy()).abs() < TOL
            && (self.left.cy() - self.right.cy()).abs() < TOL
    }

    /// Distance between the optical centres.
    pub fn baseline(&self) -> f64 {
        self.translation.norm()
    }

    /// `cx1 - cx0`: the disparity offset of Middlebury's calib.txt.
    pub fn doffs(&self) -> f64 {
        self.right.cx() - self.left.cx()
    }

    /// Depth of a rectified disparity: Z = f * baseline / (d + doffs).
    pub fn depth(&self, disparity: f64) -> Result<f64> {
        let denom = disparity + self.doffs();
        if !(denom > 0.0) || !disparity.is_finite() {
            return Err(Error::Degenerate(format!(
                "disparity {disparity} + doffs {} is not positive: the point would be at or behind infinity",
                self.doffs()
            )));
        }
        Ok(self.left.fx() * self.baseline() / denom)
    }

    /// 3D point (left camera frame) of left pixel (x, y) with rectified disparity d.
    pub fn point(&self, x: f64, y: f64, disparity: f64) -> Result<Point3> {
        let z = self.depth(disparity)?;
        Ok(Point3 {
            x: (x - self.left.cx()) * z / self.left.fx(),
            y: (y - self.left.cy()) * z / self.left.fy(),
            z,
        })
    }

    /// Depth uncertainty for a disparity uncertainty `sigma_d`: |dZ/dd| * sigma_d = Z^2 / (f B) * sigma_d.
    pub fn depth_uncertainty(&self, disparity: f64, sigma_d: f64) -> Result<f64> {
        let z = self.depth(disparity)?;
        Ok(z * z / (self.left.fx() * self.baseline()) * sigma_d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_and_point_of_a_rectified_rig() {
        let rig =
            StereoRig::rectified(1000.0, 300.0, 330.0, 250.0, 200.0, 640, 480, Some(64)).unwrap();
        assert!(rig.is_rectified());
        assert_eq!(rig.doffs(), 30.0);
        // Z = 1000 * 200 / (70 + 30) = 2000.
        assert!((rig.depth(70.0).unwrap() - 2000.0).abs() < 1e-9);
        let p = rig.point(400.0, 250.0, 70.0).unwrap();
        assert!((p.x - 200.0).abs() < 1e-9 && p.y.abs() < 1e-9);
        assert!(rig.depth(-30.0).is_err());
    }
}
