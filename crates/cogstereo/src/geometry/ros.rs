//! ROS `camera_info` YAML, one file per camera, as `camera_calibration` writes it
//! (`camera_calibration_parsers` layout: `image_width`, `image_height`, `camera_matrix`,
//! `distortion_model`, `distortion_coefficients`, `rectification_matrix`, `projection_matrix`,
//! each matrix a `{rows, cols, data}` map) or as a `sensor_msgs/CameraInfo` message dumps it
//! (`width`, `height`, `K`, `D`, `R`, `P`, lower case in ROS 2).
//!
//! ROS stores no stereo extrinsics: they are implied by the rectification. After
//! `sensor_msgs/CameraInfo`'s documentation, R_i turns camera i's frame into the common rectified
//! frame, and P_i = K'_i [I | t_i] projects rectified points into image i; for the right camera
//! of a horizontal pair t = (Tx / fx', 0, 0) with Tx = -fx' B (B the baseline). So a point at X_l
//! in the left frame is at R_1 X_l in the rectified frame, at R_1 X_l + (t_2 - t_1) in the right
//! camera's rectified frame and at X_r = R_2^T (R_1 X_l + t_2 - t_1) in the right frame:
//! **rotation = R_2^T R_1, translation = R_2^T (t_2 - t_1)**, with t_i = K'_i^-1 P_i[:, 3].
//! Units are the calibration target's (metres for `camera_calibration`).

use super::calibration::{calibration_error, check_image_size, check_rotation, distortion_from, read_yaml};
use super::yaml::Mapping;
use super::{Camera, StereoRig, StoredRectification};
use crate::Result;
use nalgebra::{Matrix3, Matrix3x4, Vector3};
use std::path::Path;

/// One camera of a ROS `camera_info` file.
#[derive(Debug, Clone, PartialEq)]
pub struct RosCamera {
    pub camera: Camera,
    /// The rectification rotation R (camera frame to rectified frame).
    pub rectification: Matrix3<f64>,
    /// The rectified projection P = K' [I | t].
    pub projection: Matrix3x4<f64>,
    pub width: usize,
    pub height: usize,
}

impl RosCamera {
    /// t = K'^-1 P[:, 3]: the camera's offset in the rectified frame.
    fn offset(&self) -> Result<Vector3<f64>, String> {
        let k = self.projection.fixed_view::<3, 3>(0, 0).into_owned();
        k.try_inverse()
            .map(|ki| ki * self.projection.column(3))
            .ok_or_else(|| "field 'projection_matrix': its left 3x3 part is singular".into())
    }
}

/// The first of `names` the file has (the layouts spell fields differently).
fn pick<'a>(doc: &Mapping, names: &[&'a str]) -> Result<&'a str, String> {
    names
        .iter()
        .find(|n| doc.contains(n))
        .copied()
        .ok_or_else(|| format!("field '{}': missing", names[0]))
}

/// The fields of one camera's `camera_info`, as a file or a `sensor_msgs/msg/CameraInfo`
/// message holds them (matrices row-major).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraInfoFields<'a> {
    pub width: usize,
    pub height: usize,
    /// `plumb_bob`, `rational_polynomial` or empty.
    pub distortion_model: &'a str,
    pub d: &'a [f64],
    pub k: &'a [f64; 9],
    pub r: &'a [f64; 9],
    pub p: &'a [f64; 12],
}

/// The names a source gives the fields, for its error messages: `[d, k, r, p]`.
type FieldNames<'a> = [&'a str; 4];

impl RosCamera {
    /// Checks and converts one camera's fields; an error names the field (by its message name).
    pub fn from_fields(f: &CameraInfoFields<'_>) -> Result<Self, String> {
        Self::checked(f, ["d", "k", "r", "p"])
    }

    fn checked(f: &CameraInfoFields<'_>, [df, kf, rf, pf]: FieldNames<'_>) -> Result<Self, String> {
        check_image_size("image_width", f.width, f.height)?;
        if !matches!(f.distortion_model, "plumb_bob" | "rational_polynomial" | "") {
            return Err(format!(
                "field 'distortion_model': '{}' is not supported (plumb_bob only)",
                f.distortion_model
            ));
        }
        let camera = Camera {
            k: Matrix3::from_row_slice(f.k),
            distortion: distortion_from(df, f.d)?,
        };
        camera.check().map_err(|e| format!("field '{kf}': {e}"))?;
        let rectification = Matrix3::from_row_slice(f.r);
        check_rotation(rf, &rectification)?;
        let projection = Matrix3x4::from_row_slice(f.p);
        if !(projection[(0, 0)] > 0.0 && projection[(1, 1)] > 0.0) {
            return Err(format!("field '{pf}': fx' and fy' must be positive"));
        }
        Ok(RosCamera {
            camera,
            rectification,
            projection,
            width: f.width,
            height: f.height,
        })
    }
}

/// A matrix field as a fixed array (its shape checked by [`Mapping::matrix`]).
fn fixed<const N: usize>(doc: &Mapping, field: &str, shape: (usize, usize)) -> Result<[f64; N], String> {
    let data = doc.matrix(field, Some(shape))?.data;
    data.try_into()
        .map_err(|d: Vec<f64>| format!("field '{field}': {} values, expected {N}", d.len()))
}

/// Parses one `camera_info` document.
pub fn parse_ros_camera(doc: &Mapping) -> Result<RosCamera, String> {
    let width = doc.count(pick(doc, &["image_width", "width"])?)?;
    let height = doc.count(pick(doc, &["image_height", "height"])?)?;
    let kf = pick(doc, &["camera_matrix", "K", "k"])?;
    let k = fixed::<9>(doc, kf, (3, 3))?;
    let model = pick(doc, &["distortion_model", "camera_model"])
        .and_then(|f| doc.text(f))
        .unwrap_or("");
    let df = pick(doc, &["distortion_coefficients", "D", "d"])?;
    let d = doc.matrix(df, None)?.data;
    let rf = pick(doc, &["rectification_matrix", "R", "r"])?;
    let r = fixed::<9>(doc, rf, (3, 3))?;
    let pf = pick(doc, &["projection_matrix", "P", "p"])?;
    let p = fixed::<12>(doc, pf, (3, 4))?;
    let fields = CameraInfoFields {
        width,
        height,
        distortion_model: model,
        d: &d,
        k: &k,
        r: &r,
        p: &p,
    };
    RosCamera::checked(&fields, [df, kf, rf, pf])
}

/// Reads a ROS stereo calibration: the left and the right camera's `camera_info` files. The
/// extrinsics come from R and P as the module documentation derives; the file's own
/// rectification is kept in [`StereoRig::stored_rectification`].
pub fn read_ros_pair(left: impl AsRef<Path>, right: impl AsRef<Path>) -> Result<StereoRig> {
    let (lpath, rpath) = (left.as_ref(), right.as_ref());
    let l = parse_ros_camera(&read_yaml(lpath)?).map_err(|r| calibration_error(lpath, r))?;
    let r = parse_ros_camera(&read_yaml(rpath)?).map_err(|r| calibration_error(rpath, r))?;
    stereo_from_ros(l, r).map_err(|e| calibration_error(rpath, e))
}

/// The rig of a left and a right ROS camera (module documentation); an error says what is wrong
/// (sizes that differ, no baseline).
pub fn stereo_from_ros(l: RosCamera, r: RosCamera) -> Result<StereoRig, String> {
    if (l.width, l.height) != (r.width, r.height) {
        return Err(format!(
            "field 'image_width'/'image_height': {}x{} differs from the left camera's {}x{}",
            r.width, r.height, l.width, l.height
        ));
    }
    let t1 = l.offset().map_err(|e| format!("the left camera's {e}"))?;
    let t2 = r.offset()?;
    let offset = t2 - t1;
    const NO_BASELINE: f64 = 1e-12;
    if offset.norm() < NO_BASELINE {
        return Err(
            "field 'projection_matrix': Tx = Ty = 0 in both cameras, so they give no baseline; the right camera's P must hold Tx = -fx' * B".into(),
        );
    }
    let r2t = r.rectification.transpose();
    let rig = StereoRig {
        left: l.camera,
        right: r.camera,
        rotation: r2t * l.rectification,
        translation: r2t * offset,
        width: l.width,
        height: l.height,
        ndisp: None,
        stored_rectification: Some(StoredRectification {
            r1: l.rectification,
            r2: r.rectification,
            p1: l.projection,
            p2: r.projection,
            width: l.width,
            height: l.height,
        }),
    };
    rig.check()?;
    Ok(rig)
}
