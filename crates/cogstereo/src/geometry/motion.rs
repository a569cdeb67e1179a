//! The stereo rig of two views of one moving camera (the monocular mode): frame t's view
//! as the "left" camera, an earlier frame's as the "right" one, R and T from their poses. Matched
//! on the rig's Bouguet rectification exactly as a raw stereo pair is
//! ([`RigMatcher`](crate::matching::rig::RigMatcher)).
//!
//! Two cases need care:
//! - Rectification wants the right camera on the left camera's right (rectified Tx < 0). When the
//!   earlier view lies on the left of frame t's (the camera moves right), both views are *turned
//!   half a turn* about the optical axis (images rotated 180 degrees, [`QuarterTurn::Half`]): a
//!   proper rotation, so the turned cameras are an ordinary rig with the partner on the right.
//!   [`MotionRig::turned`] says so; windows and points go through [`MotionRig::turn_rect`] and
//!   [`MotionRig::unturn_point`].
//! - Motion along the optical axis puts the epipole in the image, where the rectifying rotation
//!   sends pixels to infinity: [`motion_rig`] refuses a pair whose epipole, in either view, lies
//!   in the image grown by [`EPIPOLE_MARGIN`] of its size on every side.

use super::{Camera, Point2, StereoRig};
use crate::image::QuarterTurn;
use crate::{Error, Point3, Rect, Result};
use nalgebra::{Matrix3, Rotation3, Vector3};

use super::tum::CameraPose;

/// The epipole is "in the image" when it lies within the image grown by this share of its width
/// and height on every side. Bouguet's rectification turns both views until the baseline lies
/// along x; for a centred principal point this margin refuses motion within atan(w / f) of the
/// optical axis (63 degrees for a 90-degree field of view), where that turn would send the
/// image's edge rays to about 72 degrees off the new axis: the rectified views would keep only a
/// thin band, or turn behind the camera.
pub const EPIPOLE_MARGIN: f64 = 0.5;

/// Half a turn about the optical axis: (x, y, z) -> (-x, -y, z).
fn half_turn() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0))
}

/// Two views of one camera as a stereo rig.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionRig {
    /// Frame t's camera left, the partner's right (both turned when [`MotionRig::turned`]).
    pub rig: StereoRig,
    /// Whether both views are turned half a turn: match on `image.turned(QuarterTurn::Half)`.
    pub turned: bool,
    /// Distance between the two camera centres, in the poses' units.
    pub baseline: f64,
}

impl MotionRig {
    /// How the images are turned before matching.
    pub fn turn(&self) -> QuarterTurn {
        if self.turned {
            QuarterTurn::Half
        } else {
            QuarterTurn::None
        }
    }

    /// A window of frame t's image as it lies in the turned image (and back: the same map).
    pub fn turn_rect(&self, r: Rect) -> Rect {
        if !self.turned {
            return r;
        }
        Rect {
            x: self.rig.width.saturating_sub(r.x + r.w),
            y: self.rig.height.saturating_sub(r.y + r.h),
            ..r
        }
    }

    /// A point of the (turned) left camera's frame in frame t's camera frame.
    pub fn unturn_point(&self, p: Point3) -> Point3 {
        if self.turned {
            Point3 {
                x: -p.x,
                y: -p.y,
                z: p.z,
            }
        } else {
            p
        }
    }
}

/// The camera as it sees the image turned half a turn: u' = w - 1 - u, v' = h - 1 - v, so the
/// principal point moves, and the tangential distortion changes sign (x and y both flip).
fn turned_camera(c: &Camera, width: usize, height: usize) -> Camera {
    let mut k = c.k;
    k[(0, 2)] = (width as f64 - 1.0) - c.cx();
    k[(1, 2)] = (height as f64 - 1.0) - c.cy();
    let mut distortion = c.distortion;
    distortion.p1 = -distortion.p1;
    distortion.p2 = -distortion.p2;
    Camera { k, distortion }
}

/// Where the camera centre `other` (in a camera's frame) projects in that camera's image, as the
/// epipole; `None` when it lies in the image plane (motion parallel to the image: no epipole).
fn epipole(camera: &Camera, other: &Vector3<f64>) -> Option<Point2> {
    const PARALLEL: f64 = 1e-12;
    (other.z.abs() > PARALLEL * other.norm())
        .then(|| camera.to_pixel(Point2::new(other.x / other.z, other.y / other.z)))
}

/// Whether `e` lies in the `width` x `height` image grown by [`EPIPOLE_MARGIN`].
fn near_image(e: Point2, width: usize, height: usize) -> bool {
    let (w, h) = (width as f64, height as f64);
    let (mx, my) = (EPIPOLE_MARGIN * w, EPIPOLE_MARGIN * h);
    (-mx..w + mx).contains(&e.x) && (-my..h + my).contains(&e.y)
}

/// The rig of frame t's view (`current`) and an earlier one (`partner`) of `camera`, for
/// `width` x `height` images: X_partner = R X_t + T with R = R_p^T R_t and T = R_p^T (c_t - c_p).
/// An error when the views are the same place, or when the epipole is in or near either image
/// (motion along the optical axis, see the module docs).
pub fn motion_rig(
    camera: &Camera,
    current: &CameraPose,
    partner: &CameraPose,
    width: usize,
    height: usize,
) -> Result<MotionRig> {
    let rp_t = partner.rotation.inverse();
    let rotation = (rp_t * current.rotation).to_rotation_matrix().into_inner();
    let translation = rp_t * (current.position - partner.position);
    let baseline = translation.norm();
    if !(baseline > 0.0 && baseline.is_finite()) {
        return Err(Error::Degenerate(format!(
            "the frames at {} s and {} s were taken from the same place: no baseline",
            partner.time, current.time
        )));
    }
    // The partner's centre in frame t's camera, and frame t's in the partner's.
    let in_current = -(rotation.transpose() * translation);
    for (e, which) in [
        (epipole(camera, &in_current), "frame t's"),
        (epipole(camera, &translation), "the partner's"),
    ] {
        if let Some(e) = e.filter(|e| near_image(*e, width, height)) {
            return Err(Error::Degenerate(format!(
                "the epipole ({:.0}, {:.0}) is in or near {which} image: the camera moved along its optical axis, where rectification degenerates",
                e.x, e.y
            )));
        }
    }
    // Bouguet's half rotations decide which side the partner lands on (stereo_rectify).
    let half = Rotation3::from_matrix(&rotation).scaled_axis() * -0.5;
    let turned = (Rotation3::new(half) * translation).x > 0.0;
    let (rotation, translation, cam) = if turned {
        let h = half_turn();
        (h * rotation * h, h * translation, turned_camera(camera, width, height))
    } else {
        (rotation, translation, *camera)
    };
    let rig = StereoRig {
        left: cam,
        right: cam,
        rotation,
        translation,
        width,
        height,
        ndisp: None,
        stored_rectification: None,
    };
    Ok(MotionRig { rig, turned, baseline })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{stereo_rectify, RectifyConfig};
    use nalgebra::UnitQuaternion;

    fn pose(x: f64, z: f64) -> CameraPose {
        CameraPose::new(0.0, Vector3::new(x, 0.0, z), UnitQuaternion::identity())
    }

    #[test]
    fn sideways_motion_gives_a_rig_that_rectifies_either_way() {
        let cam = Camera::new(200.0, 200.0, 95.5, 71.5);
        // Moving left: the earlier view is on the right, as a stereo rig's right camera.
        let left_move = motion_rig(&cam, &pose(0.0, 0.0), &pose(0.2, 0.0), 192, 144).unwrap();
        assert!(!left_move.turned);
        assert!((left_move.rig.translation - Vector3::new(-0.2, 0.0, 0.0)).norm() < 1e-12);
        // Moving right: turned half a turn, the partner is then on the right too.
        let right_move = motion_rig(&cam, &pose(0.2, 0.0), &pose(0.0, 0.0), 192, 144).unwrap();
        assert!(right_move.turned);
        assert!((right_move.rig.translation - Vector3::new(-0.2, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(right_move.rig.left.cx(), 191.0 - 95.5);
        for m in [&left_move, &right_move] {
            let r = stereo_rectify(&m.rig, &RectifyConfig::default()).unwrap();
            assert!((r.rectified_rig.baseline() - 0.2).abs() < 1e-9);
        }
        // A turned window and point go back where they were.
        let rect = Rect::new(10, 20, 30, 40);
        assert_eq!(right_move.turn_rect(right_move.turn_rect(rect)), rect);
        assert_eq!(right_move.turn_rect(rect), Rect::new(152, 84, 30, 40));
        let p = right_move.unturn_point(Point3 { x: 1.0, y: 2.0, z: 3.0 });
        assert_eq!((p.x, p.y, p.z), (-1.0, -2.0, 3.0));
    }

    #[test]
    fn forward_motion_and_no_motion_are_refused_with_their_reason() {
        let cam = Camera::new(200.0, 200.0, 95.5, 71.5);
        let e = motion_rig(&cam, &pose(0.0, 0.3), &pose(0.02, 0.0), 192, 144).unwrap_err();
        assert!(e.to_string().contains("epipole"), "{e}");
        let e = motion_rig(&cam, &pose(0.0, 0.0), &pose(0.0, 0.0), 192, 144).unwrap_err();
        assert!(e.to_string().contains("no baseline"), "{e}");
        // Mostly sideways with some forward motion: the epipole is far outside, the pair is used.
        assert!(motion_rig(&cam, &pose(0.0, 0.05), &pose(0.3, 0.0), 192, 144).is_ok());
    }
}
