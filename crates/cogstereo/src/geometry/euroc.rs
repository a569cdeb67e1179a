//! EuRoC / ASL `sensor.yaml`, one file per camera (`mav0/cam0/sensor.yaml`, `mav0/cam1/...`):
//! `T_BS` (camera-to-body, 4 x 4, row-major `{rows, cols, data}`), `intrinsics: [fu, fv, cu, cv]`,
//! `distortion_model: radial-tangential`, `distortion_coefficients: [k1, k2, p1, p2]` and
//! `resolution: [width, height]`, after a `%YAML:1.0` header.
//!
//! The stereo extrinsics follow from the two body poses: a point X_0 in camera 0 is
//! T_BS(0) X_0 in the body frame and T_BS(1)^-1 T_BS(0) X_0 in camera 1, so
//! **[rotation | translation] = T_BS(1)^-1 T_BS(0)**, in metres.

use super::calibration::{calibration_error, check_image_size, check_rotation, distortion_from, read_yaml};
use super::yaml::Mapping;
use super::{Camera, StereoRig};
use crate::Result;
use nalgebra::{Matrix4, Vector3};
use std::path::Path;

/// One camera of a `sensor.yaml`: the pinhole camera, its pose in the body frame, its image size.
#[derive(Debug, Clone, PartialEq)]
pub struct EurocCamera {
    pub camera: Camera,
    /// Camera-to-body transform `T_BS`.
    pub body_from_camera: Matrix4<f64>,
    pub width: usize,
    pub height: usize,
}

/// Whether a parsed YAML document looks like an EuRoC `sensor.yaml`.
pub fn is_euroc_sensor(doc: &Mapping) -> bool {
    doc.contains("T_BS") && doc.contains("intrinsics") && doc.contains("distortion_coefficients")
}

/// Parses one `sensor.yaml` document.
pub fn parse_euroc_camera(doc: &Mapping) -> Result<EurocCamera, String> {
    const PINHOLE: &str = "pinhole";
    const RADTAN: &str = "radial-tangential";
    if let Ok(model) = doc.text("camera_model") {
        if model != PINHOLE {
            return Err(format!(
                "field 'camera_model': '{model}' is not supported (only '{PINHOLE}')"
            ));
        }
    }
    if let Ok(model) = doc.text("distortion_model") {
        if model != RADTAN {
            return Err(format!(
                "field 'distortion_model': '{model}' is not supported (only '{RADTAN}')"
            ));
        }
    }
    let intrinsics = doc.numbers("intrinsics")?;
    let [fu, fv, cu, cv] = <[f64; 4]>::try_from(intrinsics.as_slice()).map_err(|_| {
        format!(
            "field 'intrinsics': expected [fu, fv, cu, cv], got {} numbers",
            intrinsics.len()
        )
    })?;
    let camera = Camera {
        distortion: distortion_from("distortion_coefficients", &doc.numbers("distortion_coefficients")?)?,
        ..Camera::new(fu, fv, cu, cv)
    };
    camera
        .check()
        .map_err(|e| format!("field 'intrinsics': the camera {e}"))?;
    let t = doc.matrix("T_BS", Some((4, 4)))?;
    let body_from_camera = Matrix4::from_row_slice(&t.data);
    check_rotation("T_BS", &body_from_camera.fixed_view::<3, 3>(0, 0).into_owned())?;
    let (width, height) = match doc.numbers("resolution") {
        Ok(r) if r.len() == 2 && r.iter().all(|v| *v >= 1.0 && v.fract() == 0.0) => (r[0] as usize, r[1] as usize),
        Ok(r) => return Err(format!("field 'resolution': expected [width, height], got {r:?}")),
        Err(_) => (0, 0),
    };
    check_image_size("resolution", width, height)?;
    Ok(EurocCamera {
        camera,
        body_from_camera,
        width,
        height,
    })
}

/// The stereo rig of a left and a right EuRoC camera (see the module docs).
pub fn euroc_rig(left: &EurocCamera, right: &EurocCamera) -> Result<StereoRig, String> {
    if (left.width, left.height) != (right.width, right.height) {
        return Err(format!(
            "the cameras' resolutions differ: {}x{} and {}x{}",
            left.width, left.height, right.width, right.height
        ));
    }
    let right_from_left = right
        .body_from_camera
        .try_inverse()
        .ok_or("field 'T_BS': the right camera's pose is singular")?
        * left.body_from_camera;
    let rig = StereoRig {
        left: left.camera,
        right: right.camera,
        rotation: right_from_left.fixed_view::<3, 3>(0, 0).into_owned(),
        translation: Vector3::new(
            right_from_left[(0, 3)],
            right_from_left[(1, 3)],
            right_from_left[(2, 3)],
        ),
        width: left.width,
        height: left.height,
        ndisp: None,
        stored_rectification: None,
    };
    rig.check()?;
    Ok(rig)
}

/// One camera as the text of an EuRoC `sensor.yaml` (at the body origin, unturned: `T_BS` the
/// identity), which [`parse_euroc_camera`] reads back.
pub fn format_euroc_camera(camera: &Camera, width: usize, height: usize) -> String {
    let d = camera.distortion;
    format!(
        "%YAML:1.0\nsensor_type: camera\ncomment: written by cogstereo\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\nresolution: [{width}, {height}]\ncamera_model: pinhole\nintrinsics: [{}, {}, {}, {}] #fu, fv, cu, cv\ndistortion_model: radial-tangential\ndistortion_coefficients: [{}, {}, {}, {}]\n",
        camera.fx(),
        camera.fy(),
        camera.cx(),
        camera.cy(),
        d.k1,
        d.k2,
        d.p1,
        d.p2
    )
}

/// Reads the left and right `sensor.yaml` of an EuRoC camera pair; the error names the file.
pub fn read_euroc_pair(left: impl AsRef<Path>, right: impl AsRef<Path>) -> Result<StereoRig> {
    let (lp, rp) = (left.as_ref(), right.as_ref());
    let l = parse_euroc_camera(&read_yaml(lp)?).map_err(|e| calibration_error(lp, e))?;
    let r = parse_euroc_camera(&read_yaml(rp)?).map_err(|e| calibration_error(rp, e))?;
    euroc_rig(&l, &r).map_err(|e| calibration_error(rp, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::yaml;

    /// A sensor.yaml in EuRoC's layout, header and comments included.
    fn sensor(t_bs: &str, fu: f64) -> String {
        format!(
            "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: test\n\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{t_bs}]\n\nrate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\nintrinsics: [{fu}, 457.0, 367.0, 248.0] #fu, fv, cu, cv\ndistortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 0.00002]\n"
        )
    }

    #[test]
    fn the_extrinsics_are_the_relative_body_poses() {
        // Camera 0 at the body origin, camera 1 11 cm along the body's x axis, both unrotated:
        // a point of camera 0 is 11 cm further left (x - 0.11) in camera 1.
        let l = sensor("1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1", 458.0);
        let r = sensor("1, 0, 0, 0.11, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1", 457.5);
        let lc = parse_euroc_camera(&yaml::parse(&l).unwrap()).unwrap();
        let rc = parse_euroc_camera(&yaml::parse(&r).unwrap()).unwrap();
        assert_eq!((lc.width, lc.height), (752, 480));
        assert_eq!(lc.camera.fx(), 458.0);
        assert_eq!(lc.camera.distortion.k1, -0.28);
        let rig = euroc_rig(&lc, &rc).unwrap();
        assert!((rig.translation - Vector3::new(-0.11, 0.0, 0.0)).norm() < 1e-12);
        assert!((rig.baseline() - 0.11).abs() < 1e-12);
        assert!(!rig.is_rectified());
    }

    #[test]
    fn a_written_camera_reads_back() {
        let mut camera = Camera::new(458.5, 457.25, 367.5, 248.125);
        camera.distortion.k1 = -0.28;
        camera.distortion.p2 = 1e-5;
        let text = format_euroc_camera(&camera, 752, 480);
        let back = parse_euroc_camera(&yaml::parse(&text).unwrap()).unwrap();
        assert_eq!((back.camera, back.width, back.height), (camera, 752, 480));
    }

    #[test]
    fn other_models_are_refused_by_name() {
        let text =
            sensor("1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1", 458.0).replace("radial-tangential", "equidistant");
        let e = parse_euroc_camera(&yaml::parse(&text).unwrap()).unwrap_err();
        assert!(e.contains("equidistant"), "{e}");
    }
}
