//! OpenCV FileStorage YAML as the `stereo_calib` sample writes it: `intrinsics.yml` with M1, D1,
//! M2, D2 and `extrinsics.yml` with R, T, R1, R2, P1, P2, Q, each an `!!opencv-matrix`
//! (`rows`, `cols`, `dt`, `data`). Both the `%YAML:1.0` header of OpenCV 3/4 and the `%YAML 1.2`
//! of OpenCV 5 are read. R and T are `stereoCalibrate`'s: X_r = R X_l + T, T in the units of the
//! calibration target (metres in OpenCV's chessboard sample).
//!
//! The files carry no image size; optional `image_width`/`image_height` (or `imageSize: [w, h]`)
//! are read where present, else [`StereoRig::with_image_size`] sets it from the images.

use super::calibration::{
    calibration_error, check_image_size, check_rotation, distortion_from, matrix3, matrix3x4, read_yaml, vector3,
};
use super::yaml::Mapping;
use super::{Camera, StereoRig, StoredRectification};
use crate::Result;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// Reads OpenCV's `intrinsics.yml` + `extrinsics.yml` (they may be the same file). The error
/// names the file, the field and the problem.
pub fn read_opencv(intrinsics: impl AsRef<Path>, extrinsics: impl AsRef<Path>) -> Result<StereoRig> {
    let (ipath, epath) = (intrinsics.as_ref(), extrinsics.as_ref());
    let idoc = read_yaml(ipath)?;
    let edoc = read_yaml(epath)?;
    let intr = parse_intrinsics(&idoc).map_err(|r| calibration_error(ipath, r))?;
    let extr = parse_extrinsics(&edoc).map_err(|r| calibration_error(epath, r))?;
    opencv_rig(intr, extr).map_err(|r| calibration_error(epath, r))
}

/// The rig of OpenCV's parsed `intrinsics.yml` and `extrinsics.yml` documents (they may be the
/// same one); the error names the field.
pub fn parse_opencv(intrinsics: &Mapping, extrinsics: &Mapping) -> Result<StereoRig, String> {
    opencv_rig(parse_intrinsics(intrinsics)?, parse_extrinsics(extrinsics)?)
}

fn opencv_rig(intr: Intrinsics, extr: Extrinsics) -> Result<StereoRig, String> {
    let (width, height) = intr.size.unwrap_or((0, 0));
    let rig = StereoRig {
        left: intr.left,
        right: intr.right,
        rotation: extr.rotation,
        translation: extr.translation,
        width,
        height,
        ndisp: None,
        stored_rectification: extr.rectification.map(|mut r| {
            (r.width, r.height) = (width, height);
            r
        }),
    };
    rig.check()?;
    Ok(rig)
}

struct Intrinsics {
    left: Camera,
    right: Camera,
    size: Option<(usize, usize)>,
}

struct Extrinsics {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    rectification: Option<StoredRectification>,
}

/// One camera from its `M` and `D` fields.
fn camera(doc: &Mapping, m: &str, d: &str) -> Result<Camera, String> {
    let k = matrix3(&doc.matrix(m, Some((3, 3)))?);
    let coefficients = doc.matrix(d, None)?.data;
    let camera = Camera {
        k,
        distortion: distortion_from(d, &coefficients)?,
    };
    camera.check().map_err(|e| format!("field '{m}': {e}"))?;
    Ok(camera)
}

fn image_size(doc: &Mapping) -> Result<Option<(usize, usize)>, String> {
    let size = if doc.contains("image_width") || doc.contains("image_height") {
        ("image_width", doc.count("image_width")?, doc.count("image_height")?)
    } else if doc.contains("imageSize") {
        match doc.numbers("imageSize")?.as_slice() {
            [w, h] if *w >= 1.0 && *h >= 1.0 => ("imageSize", *w as usize, *h as usize),
            _ => return Err("field 'imageSize': expected [width, height]".into()),
        }
    } else {
        return Ok(None);
    };
    let (field, w, h) = size;
    check_image_size(field, w, h)?;
    Ok(Some((w, h)))
}

fn parse_intrinsics(doc: &Mapping) -> Result<Intrinsics, String> {
    Ok(Intrinsics {
        left: camera(doc, "M1", "D1")?,
        right: camera(doc, "M2", "D2")?,
        size: image_size(doc)?,
    })
}

fn parse_extrinsics(doc: &Mapping) -> Result<Extrinsics, String> {
    let rotation = matrix3(&doc.matrix("R", Some((3, 3)))?);
    check_rotation("R", &rotation)?;
    let translation = vector3(&doc.matrix("T", Some((3, 1)))?);
    let stored = ["R1", "R2", "P1", "P2"];
    let rectification = if stored.iter().all(|k| doc.contains(k)) {
        let r1 = matrix3(&doc.matrix("R1", Some((3, 3)))?);
        let r2 = matrix3(&doc.matrix("R2", Some((3, 3)))?);
        check_rotation("R1", &r1)?;
        check_rotation("R2", &r2)?;
        Some(StoredRectification {
            r1,
            r2,
            p1: matrix3x4(&doc.matrix("P1", Some((3, 4)))?),
            p2: matrix3x4(&doc.matrix("P2", Some((3, 4)))?),
            width: 0,
            height: 0,
        })
    } else {
        None
    };
    Ok(Extrinsics {
        rotation,
        translation,
        rectification,
    })
}
