//! The calibrated stereo rig: two pinhole cameras with lens distortion and the pose of the right
//! camera in the left camera's frame.

use super::{Distortion, Point2, UndistortConfig};
use crate::{Error, Point3, Result};
use nalgebra::{Matrix3, Matrix3x4, Vector3};
use serde::{Deserialize, Serialize};

/// A baseline of at least this many calibration units is taken to be in millimetres
/// ([`StereoRig::units_per_metre`]).
pub const MILLIMETRE_BASELINE: f64 = 10.0;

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

    /// Pixel of an ideal (undistorted) normalised point: K (x, y, 1).
    pub fn to_pixel(&self, n: Point2) -> Point2 {
        Point2::new(
            self.fx() * n.x + self.k[(0, 1)] * n.y + self.cx(),
            self.fy() * n.y + self.cy(),
        )
    }

    /// Normalised point of a pixel, ignoring distortion: K^-1 (u, v, 1).
    pub fn from_pixel(&self, px: Point2) -> Point2 {
        let y = (px.y - self.cy()) / self.fy();
        Point2::new((px.x - self.cx() - self.k[(0, 1)] * y) / self.fx(), y)
    }

    /// The ideal normalised point (ray x/z, y/z) seen at the distorted pixel `px` (OpenCV
    /// `undistortPoints` with no R and no P).
    pub fn undistort_pixel(&self, px: Point2, config: &UndistortConfig) -> Point2 {
        self.distortion.undistort(self.from_pixel(px), config)
    }

    /// The distorted pixel of an ideal normalised point.
    pub fn distort_normalised(&self, n: Point2) -> Point2 {
        self.to_pixel(self.distortion.distort(n))
    }

    /// Pixel (with distortion) of a point in this camera's frame (OpenCV `projectPoints`);
    /// `None` at or behind the camera.
    pub fn project(&self, p: &Vector3<f64>) -> Option<Point2> {
        Point2::from_homogeneous(p).map(|n| self.distort_normalised(n))
    }

    /// Whether K is a finite upper-triangular pinhole matrix with positive focal lengths.
    pub fn check(&self) -> std::result::Result<(), String> {
        let k = &self.k;
        if k.iter().any(|v| !v.is_finite()) {
            return Err("has a non-finite value".into());
        }
        if !(self.fx() > 0.0 && self.fy() > 0.0) {
            return Err(format!(
                "focal lengths fx = {}, fy = {} must be positive",
                self.fx(),
                self.fy()
            ));
        }
        let bottom = [k[(1, 0)], k[(2, 0)], k[(2, 1)], k[(2, 2)] - 1.0];
        if bottom.iter().any(|v| v.abs() > 1e-9) {
            return Err("is not a camera matrix [fx s cx; 0 fy cy; 0 0 1]".into());
        }
        Ok(())
    }
}

/// Rectifying rotations and projections as a calibration file gives them: OpenCV's R1, R2, P1,
/// P2; ROS's R and P of each camera; KITTI's R_rect and P_rect. `r1` turns the left camera's
/// frame into the rectified frame; `p1`, `p2` project rectified points into the rectified
/// images, of `width` x `height` pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredRectification {
    pub r1: Matrix3<f64>,
    pub r2: Matrix3<f64>,
    pub p1: Matrix3x4<f64>,
    pub p2: Matrix3x4<f64>,
    pub width: usize,
    pub height: usize,
}

/// A calibrated stereo pair. The right camera's frame is `X_r = rotation * X_l + translation`, as
/// OpenCV's `stereoCalibrate` gives R and T. Points are in the left camera's frame, in the
/// calibration's units (millimetres for Middlebury, metres for KITTI and OpenCV's sample).
///
/// `width` and `height` are the raw images' size; 0 where the calibration does not say (OpenCV's
/// `stereo_calib` files): [`StereoRig::with_image_size`] sets it from the images.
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
    /// The rectification the calibration file itself carries, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stored_rectification: Option<StoredRectification>,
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
            return Err(Error::Degenerate(format!("focal length {focal} must be positive")));
        }
        if !(baseline > 0.0 && baseline.is_finite()) {
            return Err(Error::Degenerate(format!("baseline {baseline} must be positive")));
        }
        Ok(Self {
            left: Camera::new(focal, focal, cx0, cy),
            right: Camera::new(focal, focal, cx1, cy),
            rotation: Matrix3::identity(),
            translation: Vector3::new(-baseline, 0.0, 0.0),
            width,
            height,
            ndisp,
            stored_rectification: None,
        })
    }

    /// The rig for images of `width` x `height`: sets the size where the calibration did not give
    /// one, and errors where it gave another.
    pub fn with_image_size(mut self, width: usize, height: usize) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::InvalidParameter {
                name: "image size",
                reason: format!("{width}x{height} is empty"),
            });
        }
        if self.has_image_size() && (self.width, self.height) != (width, height) {
            return Err(Error::InvalidParameter {
                name: "image size",
                reason: format!(
                    "the calibration is for {}x{} images but these are {width}x{height}",
                    self.width, self.height
                ),
            });
        }
        self.width = width;
        self.height = height;
        if let Some(r) = self.stored_rectification.as_mut() {
            if r.width == 0 || r.height == 0 {
                (r.width, r.height) = (width, height);
            }
        }
        Ok(self)
    }

    /// Whether the calibration gave the images' size.
    pub fn has_image_size(&self) -> bool {
        self.width > 0 && self.height > 0
    }

    /// Errors unless both cameras' K are pinhole matrices and R is a rotation.
    pub fn check(&self) -> std::result::Result<(), String> {
        self.left.check().map_err(|e| format!("left camera matrix {e}"))?;
        self.right.check().map_err(|e| format!("right camera matrix {e}"))?;
        super::calibration::check_rotation("rotation", &self.rotation)?;
        // The length too: finite components of 1e200 square past f64 (the kitti_odometry
        // fuzzer's input), and every depth divides by the baseline.
        let b = self.baseline();
        if !(b.is_finite() && b > 0.0) {
            return Err(format!(
                "the translation {:?} must be finite and non-zero (its length is {b})",
                self.translation.as_slice()
            ));
        }
        Ok(())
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

    /// Calibration units per metre, guessed from the baseline: Middlebury's `calib.txt` is in
    /// millimetres (baselines 100-600), the other formats in metres (baselines of a few
    /// centimetres to a metre). No stereo head has a baseline of [`MILLIMETRE_BASELINE`] metres.
    pub fn units_per_metre(&self) -> f64 {
        const MM_PER_M: f64 = 1000.0;
        if self.baseline() >= MILLIMETRE_BASELINE {
            MM_PER_M
        } else {
            1.0
        }
    }

    /// Distance between the optical centres.
    pub fn baseline(&self) -> f64 {
        // Scaled by the largest component, so that components past sqrt(f64::MAX) (a calib.txt
        // of 1e204, the kitti_odometry fuzzer's input) do not square to infinity.
        let m = self.translation.amax();
        if m == 0.0 || !m.is_finite() {
            return m;
        }
        m * (self.translation / m).norm()
    }

    /// `cx1 - cx0`: the disparity offset of Middlebury's calib.txt.
    pub fn doffs(&self) -> f64 {
        self.right.cx() - self.left.cx()
    }

    /// Depth of a rectified disparity: Z = f * baseline / (d + doffs).
    pub fn depth(&self, disparity: f64) -> Result<f64> {
        let denom = disparity + self.doffs();
        if !(disparity.is_finite() && denom > 0.0) {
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
        let rig = StereoRig::rectified(1000.0, 300.0, 330.0, 250.0, 200.0, 640, 480, Some(64)).unwrap();
        assert!(rig.is_rectified());
        assert_eq!(rig.doffs(), 30.0);
        // Z = 1000 * 200 / (70 + 30) = 2000.
        assert!((rig.depth(70.0).unwrap() - 2000.0).abs() < 1e-9);
        let p = rig.point(400.0, 250.0, 70.0).unwrap();
        assert!((p.x - 200.0).abs() < 1e-9 && p.y.abs() < 1e-9);
        assert!(rig.depth(-30.0).is_err());
    }

    /// The `kitti_odometry` smoke run's finding: a P1 of `-3.37e+207` gives a translation whose
    /// components are finite but whose squared length is not; its length still is.
    #[test]
    fn the_baseline_of_a_huge_translation_is_finite() {
        let mut rig = StereoRig::rectified(718.856, 607.19, 607.19, 185.22, 0.54, 1241, 376, None).unwrap();
        assert!(rig.check().is_ok());
        rig.translation.x = -4.692006465829039e204;
        assert!(
            (rig.baseline() - 4.692006465829039e204).abs() < 1e190,
            "{}",
            rig.baseline()
        );
        rig.translation.x = f64::INFINITY;
        assert!(rig.check().is_err());
    }
}
