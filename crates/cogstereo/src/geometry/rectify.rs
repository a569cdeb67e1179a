//! Bouguet's stereo rectification, as OpenCV's `stereoRectify` computes it with
//! `CALIB_ZERO_DISPARITY`, and the undistort-rectify maps of `initUndistortRectifyMap`.
//!
//! `stereo_rectify` follows OpenCV's `cvStereoRectify` step by step: half of R's rotation for
//! each camera (r_r = rodrigues(-rodrigues(R) / 2), R1 = wR r_r^T, R2 = wR r_r), then the
//! rotation wR that takes the baseline onto the x axis; a common focal length, the mean of the
//! cameras' fy, and principal points that centre each undistorted image; then one scale that
//! makes the valid region of both images fill the output (alpha = 0) or keeps every source
//! pixel (alpha = 1). Horizontal rigs only (|T_x| > |T_y| after the half rotations).

use super::warp::{remap, RemapTable};
use super::{Camera, Point2, StereoRig, StoredRectification, UndistortConfig};
use crate::{ColorImage, Error, Result};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Parameters of [`stereo_rectify`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RectifyConfig {
    /// OpenCV's alpha: 0 crops to the pixels valid in both images, 1 keeps every source pixel,
    /// values between interpolate; negative leaves the focal length unscaled.
    pub alpha: f64,
    /// `CALIB_ZERO_DISPARITY`: both images share the principal point, so points at infinity
    /// have disparity 0 (doffs = 0).
    pub zero_disparity: bool,
    /// How image corners are undistorted when measuring the valid region; OpenCV's 5 iterations
    /// by default, so that P1, P2 match OpenCV's.
    pub undistort: UndistortConfig,
}

impl Default for RectifyConfig {
    fn default() -> Self {
        Self {
            alpha: 0.0,
            zero_disparity: true,
            undistort: UndistortConfig::OPENCV,
        }
    }
}

/// A stereo rectification: the rotations R1, R2 (camera frame to rectified frame), the
/// projections P1, P2 of the rectified images, the reprojection matrix Q (OpenCV's
/// `reprojectImageTo3D`: [X Y Z W]^T = Q [x y d 1]^T) and the rectified rig, in Middlebury form,
/// whose 3D points are in the rectified left camera's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rectification {
    pub r1: Matrix3<f64>,
    pub r2: Matrix3<f64>,
    pub p1: Matrix3x4<f64>,
    pub p2: Matrix3x4<f64>,
    pub q: Matrix4<f64>,
    /// The raw rig the rectification applies to.
    pub rig: StereoRig,
    pub rectified_rig: StereoRig,
}

/// Both images of a pair after [`Rectification::rectify_pair`].
#[derive(Debug, Clone, PartialEq)]
pub struct RectifiedPair {
    pub left: ColorImage,
    pub right: ColorImage,
}

/// Which camera of the pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    Left,
    Right,
}

/// Rodrigues vector of a rotation matrix (OpenCV `Rodrigues`; the matrix is first made
/// orthonormal).
fn rodrigues(r: &Matrix3<f64>) -> Vector3<f64> {
    const EPS: f64 = 1e-12;
    const MAX_ITER: usize = 100;
    Rotation3::from_matrix_eps(r, EPS, MAX_ITER, Rotation3::identity()).scaled_axis()
}

/// The pixel of the raw pixel `px` after undistortion, rotation `r` and projection `p` (OpenCV
/// `undistortPoints(src, K, D, R, P)`); `None` when the rotated ray points backwards.
pub fn undistort_rectify_point(
    camera: &Camera,
    r: &Matrix3<f64>,
    p: &Matrix3x4<f64>,
    px: Point2,
    config: &UndistortConfig,
) -> Option<Point2> {
    let ray = r * camera.undistort_pixel(px, config).homogeneous();
    Point2::from_homogeneous(&(p.fixed_view::<3, 3>(0, 0) * ray))
}

/// OpenCV `initUndistortRectifyMap`: for each pixel of the `width` x `height` rectified image, the
/// raw pixel it comes from: x = distort((P[:, :3] R)^-1 (u, v, 1)), then K.
pub fn init_undistort_rectify_map(
    camera: &Camera,
    r: &Matrix3<f64>,
    p: &Matrix3x4<f64>,
    width: usize,
    height: usize,
) -> Result<RemapTable> {
    let inverse = (p.fixed_view::<3, 3>(0, 0) * r)
        .try_inverse()
        .ok_or_else(|| Error::Degenerate("the rectifying projection is singular".into()))?;
    Ok(RemapTable::from_fn(width, height, |uv| {
        match Point2::from_homogeneous(&(inverse * uv.homogeneous())) {
            Some(n) => camera.distort_normalised(n),
            None => Point2::new(-1.0, -1.0), // behind the camera: outside the source
        }
    }))
}

/// An axis-aligned box of rectified pixels.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

/// Grid points per side when measuring the undistorted image's extent (OpenCV uses 9).
const GRID: usize = 9;

/// OpenCV's `getUndistortRectangles` (4.8 and later): the largest box inside (`inner`) and the
/// smallest box around (`outer`) the raw image once undistorted and rectified, measured on the
/// border points of a 9 x 9 grid over [0, w-1] x [0, h-1], less the four corners (where
/// undistortion is least reliable).
fn rectangles(
    camera: &Camera,
    r: &Matrix3<f64>,
    p: &Matrix3x4<f64>,
    width: usize,
    height: usize,
    config: &UndistortConfig,
) -> Result<(Bounds, Bounds)> {
    let mut inner = Bounds {
        x0: f64::MIN,
        y0: f64::MIN,
        x1: f64::MAX,
        y1: f64::MAX,
    };
    let mut outer = Bounds {
        x0: f64::MAX,
        y0: f64::MAX,
        x1: f64::MIN,
        y1: f64::MIN,
    };
    let last = GRID - 1;
    let step = Point2::new((width - 1) as f64 / last as f64, (height - 1) as f64 / last as f64);
    for j in 0..GRID {
        for i in 0..GRID {
            let on_border_x = i == 0 || i == last;
            let on_border_y = j == 0 || j == last;
            if !(on_border_x || on_border_y) || (on_border_x && on_border_y) {
                continue;
            }
            let raw = Point2::new(i as f64 * step.x, j as f64 * step.y);
            let q = undistort_rectify_point(camera, r, p, raw, config)
                .ok_or_else(|| Error::Degenerate("the rectified image turns behind the camera".into()))?;
            outer.x0 = outer.x0.min(q.x);
            outer.x1 = outer.x1.max(q.x);
            outer.y0 = outer.y0.min(q.y);
            outer.y1 = outer.y1.max(q.y);
            if i == 0 {
                inner.x0 = inner.x0.max(q.x);
            }
            if i == last {
                inner.x1 = inner.x1.min(q.x);
            }
            if j == 0 {
                inner.y0 = inner.y0.max(q.y);
            }
            if j == last {
                inner.y1 = inner.y1.min(q.y);
            }
        }
    }
    Ok((inner, outer))
}

/// The 3x4 projection [f 0 cx tx; 0 f cy 0; 0 0 1 0].
fn projection(f: f64, c: Point2, tx: f64) -> Matrix3x4<f64> {
    Matrix3x4::new(f, 0.0, c.x, tx, 0.0, f, c.y, 0.0, 0.0, 0.0, 1.0, 0.0)
}

/// Bouguet's rectification of `rig`, like OpenCV's `stereoRectify` (see the module docs). The
/// rig must know its image size ([`StereoRig::with_image_size`]).
pub fn stereo_rectify(rig: &StereoRig, config: &RectifyConfig) -> Result<Rectification> {
    if !rig.has_image_size() {
        return Err(Error::InvalidParameter {
            name: "rig",
            reason: "the image size is unknown: set it with StereoRig::with_image_size".into(),
        });
    }
    rig.check().map_err(Error::Degenerate)?;
    let (nx, ny) = (rig.width as f64, rig.height as f64);
    // Half rotations: each camera turns halfway towards the other.
    let r_r = Rotation3::new(rodrigues(&rig.rotation) * -0.5).into_inner();
    let t = r_r * rig.translation;
    if t.x.abs() <= t.y.abs() {
        return Err(Error::Degenerate(format!(
            "vertical stereo (|Tx| <= |Ty| after the half rotations, T = {:?}) is not supported",
            rig.translation.as_slice()
        )));
    }
    // The rotation taking t onto the x axis, keeping its sign.
    let uu = Vector3::new(t.x.signum(), 0.0, 0.0);
    let ww = t.cross(&uu);
    let nw = ww.norm();
    let axis = if nw > 0.0 {
        ww * ((t.x.abs() / t.norm()).acos() / nw)
    } else {
        ww
    };
    let w_r = Rotation3::new(axis).into_inner();
    let r1 = w_r * r_r.transpose();
    let r2 = w_r * r_r;
    let t = r2 * rig.translation;

    // A common focal length: the mean fy (OpenCV, for horizontal stereo).
    let mut f = (rig.left.fy() + rig.right.fy()) / 2.0;
    let centre = |camera: &Camera, r: &Matrix3<f64>| -> Result<Point2> {
        let corners = [(0.0, 0.0), (nx - 1.0, 0.0), (0.0, ny - 1.0), (nx - 1.0, ny - 1.0)];
        let mut sum = Point2::default();
        for (x, y) in corners {
            let ray = r * camera
                .undistort_pixel(Point2::new(x, y), &config.undistort)
                .homogeneous();
            let q = Point2::from_homogeneous(&ray)
                .ok_or_else(|| Error::Degenerate("an image corner turns behind the camera".into()))?;
            sum.x += f * q.x / 4.0;
            sum.y += f * q.y / 4.0;
        }
        Ok(Point2::new((nx - 1.0) / 2.0 - sum.x, (ny - 1.0) / 2.0 - sum.y))
    };
    let (mut c1, mut c2) = (centre(&rig.left, &r1)?, centre(&rig.right, &r2)?);
    if config.zero_disparity {
        let mean = Point2::new((c1.x + c2.x) / 2.0, (c1.y + c2.y) / 2.0);
        (c1, c2) = (mean, mean);
    } else {
        let cy = (c1.y + c2.y) / 2.0;
        (c1.y, c2.y) = (cy, cy);
    }

    // Scale the focal length so that the valid region fills the image (alpha = 0) or the
    // whole source fits (alpha = 1).
    if config.alpha >= 0.0 {
        let alpha = config.alpha.min(1.0);
        let p1 = projection(f, c1, 0.0);
        let p2 = projection(f, c2, t.x * f);
        let (in1, out1) = rectangles(&rig.left, &r1, &p1, rig.width, rig.height, &config.undistort)?;
        let (in2, out2) = rectangles(&rig.right, &r2, &p2, rig.width, rig.height, &config.undistort)?;
        // OpenCV's ratios: how far the output's edges are from the centre, over how far the
        // region's edges are.
        let ratios = |c: Point2, b: &Bounds| {
            [
                c.x / (c.x - b.x0),
                c.y / (c.y - b.y0),
                (nx - 1.0 - c.x) / (b.x1 - c.x),
                (ny - 1.0 - c.y) / (b.y1 - c.y),
            ]
        };
        let s0 = ratios(c1, &in1)
            .into_iter()
            .chain(ratios(c2, &in2))
            .fold(f64::MIN, f64::max);
        let s1 = ratios(c1, &out1)
            .into_iter()
            .chain(ratios(c2, &out2))
            .fold(f64::MAX, f64::min);
        let s = s0 * (1.0 - alpha) + s1 * alpha;
        if !(s > 0.0 && s.is_finite()) {
            return Err(Error::Degenerate(format!(
                "the valid region gives scale {s}: the distortion is too strong for this image size"
            )));
        }
        f *= s;
    }
    let p1 = projection(f, c1, 0.0);
    let p2 = projection(f, c2, t.x * f);
    Rectification::from_projections(rig, r1, r2, p1, p2, rig.width, rig.height)
}

impl Rectification {
    /// A rectification from given rotations and projections (the output images being
    /// `width` x `height`), for a horizontal rig: both projections share f and cy and the right
    /// camera lies along +x (P2's Tx - P1's Tx = -f B < 0).
    pub fn from_projections(
        rig: &StereoRig,
        r1: Matrix3<f64>,
        r2: Matrix3<f64>,
        p1: Matrix3x4<f64>,
        p2: Matrix3x4<f64>,
        width: usize,
        height: usize,
    ) -> Result<Self> {
        const SHARED_TOL: f64 = 1e-6;
        let f = p1[(0, 0)];
        let cy = p1[(1, 2)];
        let same = |a: f64, b: f64| (a - b).abs() <= SHARED_TOL * a.abs().max(1.0);
        if !(same(f, p1[(1, 1)]) && same(f, p2[(0, 0)]) && same(f, p2[(1, 1)]) && same(cy, p2[(1, 2)])) {
            return Err(Error::Degenerate(
                "P1 and P2 must share the focal length and cy (a horizontal rectification)".into(),
            ));
        }
        // Tx = f * t_x, t the right camera's offset in the rectified frame (negative: +x).
        let tx = (p2[(0, 3)] - p1[(0, 3)]) / f;
        let baseline = -tx;
        if !(baseline.is_finite() && baseline > 0.0) {
            return Err(Error::Degenerate(format!(
                "the right camera is not to the right of the left (rectified Tx = {tx}): are left and right swapped?"
            )));
        }
        let (cx1, cx2) = (p1[(0, 2)], p2[(0, 2)]);
        // OpenCV's Q for horizontal stereo.
        let q = Matrix4::new(
            1.0,
            0.0,
            0.0,
            -cx1, //
            0.0,
            1.0,
            0.0,
            -cy, //
            0.0,
            0.0,
            0.0,
            f, //
            0.0,
            0.0,
            -1.0 / tx,
            (cx1 - cx2) / tx,
        );
        let rectified_rig = StereoRig::rectified(f, cx1, cx2, cy, baseline, width, height, rig.ndisp)?;
        Ok(Self {
            r1,
            r2,
            p1,
            p2,
            q,
            rig: rig.clone(),
            rectified_rig,
        })
    }

    /// The rectification the calibration file carries (OpenCV's R1 R2 P1 P2, ROS's R and P,
    /// KITTI's R_rect and P_rect); an error when it carries none.
    pub fn from_stored(rig: &StereoRig) -> Result<Self> {
        let s: &StoredRectification = rig
            .stored_rectification
            .as_ref()
            .ok_or_else(|| Error::InvalidParameter {
                name: "rig",
                reason: "the calibration carries no rectification (R1/R2/P1/P2, R/P or R_rect/P_rect)".into(),
            })?;
        if s.width == 0 || s.height == 0 {
            return Err(Error::InvalidParameter {
                name: "rig",
                reason: "the image size is unknown: set it with StereoRig::with_image_size".into(),
            });
        }
        Self::from_projections(rig, s.r1, s.r2, s.p1, s.p2, s.width, s.height)
    }

    fn side(&self, side: Side) -> (&Camera, &Matrix3<f64>, &Matrix3x4<f64>) {
        match side {
            Side::Left => (&self.rig.left, &self.r1, &self.p1),
            Side::Right => (&self.rig.right, &self.r2, &self.p2),
        }
    }

    /// A raw pixel's position in the rectified image (OpenCV `undistortPoints` with R and P).
    pub fn rectify_point(&self, side: Side, px: Point2, config: &UndistortConfig) -> Option<Point2> {
        let (camera, r, p) = self.side(side);
        undistort_rectify_point(camera, r, p, px, config)
    }

    /// The remap table of one camera (OpenCV `initUndistortRectifyMap`).
    pub fn map(&self, side: Side) -> Result<RemapTable> {
        let (camera, r, p) = self.side(side);
        init_undistort_rectify_map(camera, r, p, self.rectified_rig.width, self.rectified_rig.height)
    }

    /// Undistorts and rectifies both raw images (bilinear `remap`).
    pub fn rectify_pair(&self, left: &ColorImage, right: &ColorImage) -> Result<RectifiedPair> {
        left.check_same_size(right)?;
        Ok(RectifiedPair {
            left: remap(left, &self.map(Side::Left)?)?,
            right: remap(right, &self.map(Side::Right)?)?,
        })
    }
}
