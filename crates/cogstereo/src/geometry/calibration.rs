//! Reading a calibration in any supported format: [`read_calibration`] looks at the files and
//! calls the reader of their format. Also the helpers that every reader shares.
//!
//! | files given | format |
//! |---|---|
//! | one `calib.txt` with `cam0=` | Middlebury 2014 ([`read_middlebury`]) |
//! | one `calib_cam_to_cam.txt` with `K_00:` | KITTI raw ([`read_kitti`], cameras by [`CalibrationOptions::kitti`]) |
//! | `intrinsics.yml` + `extrinsics.yml` (either order), or one file with both | OpenCV `stereo_calib` ([`read_opencv`]) |
//! | left + right `camera_info` YAML, in that order | ROS ([`read_ros_pair`]) |

use super::yaml::{self, Mapping, MatrixField};
use super::{read_kitti, read_middlebury, read_opencv, read_ros_pair, Distortion, KittiPair, StereoRig};
use crate::{Error, Result};
use nalgebra::{Matrix3, Matrix3x4, Vector3};
use std::path::{Path, PathBuf};

/// Choices a calibration file leaves open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CalibrationOptions {
    /// Which KITTI cameras form the pair (default: the grey pair 00/01).
    pub kitti: KittiPair,
}

/// Reads a calibration in any supported format, with default [`CalibrationOptions`].
pub fn read_calibration(paths: &[PathBuf]) -> Result<StereoRig> {
    read_calibration_with(paths, &CalibrationOptions::default())
}

/// The format of one calibration file, as its text shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Middlebury,
    Kitti,
    OpenCvIntrinsics,
    OpenCvExtrinsics,
    OpenCvBoth,
    Ros,
    Euroc,
}

fn detect(path: &Path) -> Result<Format> {
    let text = read_text(path)?;
    let has_line = |prefix: &str| text.lines().any(|l| l.trim_start().starts_with(prefix));
    if has_line("cam0=") {
        return Ok(Format::Middlebury);
    }
    if has_line("K_00:") || has_line("P_rect_00:") || has_line("K_02:") {
        return Ok(Format::Kitti);
    }
    let doc = yaml::parse(&text).map_err(|reason| calibration_error(path, reason))?;
    if super::euroc::is_euroc_sensor(&doc) {
        return Ok(Format::Euroc);
    }
    let intrinsics = doc.contains("M1") && doc.contains("M2");
    let extrinsics = doc.contains("R") && doc.contains("T");
    Ok(match (intrinsics, extrinsics) {
        (true, true) => Format::OpenCvBoth,
        (true, false) => Format::OpenCvIntrinsics,
        (false, true) => Format::OpenCvExtrinsics,
        _ if ["camera_matrix", "K", "k"].iter().any(|k| doc.contains(k)) => Format::Ros,
        _ => {
            let keys: Vec<&str> = doc.keys().collect();
            return Err(calibration_error(
                path,
                format!(
                    "unknown calibration format: no 'cam0=' (Middlebury), 'K_00:' (KITTI), 'M1'/'R' (OpenCV), 'camera_matrix' (ROS) or 'T_BS' (EuRoC sensor.yaml); keys found: {}",
                    keys.join(", ")
                ),
            ));
        }
    })
}

/// Reads a calibration in any supported format: one Middlebury or KITTI file, OpenCV's
/// intrinsics + extrinsics pair (either order, or both in one file), or ROS's left + right
/// `camera_info` files (left first), or EuRoC's cam0 + cam1 `sensor.yaml` (left first).
pub fn read_calibration_with(paths: &[PathBuf], options: &CalibrationOptions) -> Result<StereoRig> {
    let formats = paths.iter().map(|p| detect(p)).collect::<Result<Vec<_>>>()?;
    match (paths, formats.as_slice()) {
        ([p], [Format::Middlebury]) => read_middlebury(p),
        ([p], [Format::Kitti]) => read_kitti(p, options.kitti),
        ([p], [Format::OpenCvBoth]) => read_opencv(p, p),
        ([i, e], [Format::OpenCvIntrinsics, Format::OpenCvExtrinsics]) => read_opencv(i, e),
        ([e, i], [Format::OpenCvExtrinsics, Format::OpenCvIntrinsics]) => read_opencv(i, e),
        ([l, r], [Format::Ros, Format::Ros]) => read_ros_pair(l, r),
        ([l, r], [Format::Euroc, Format::Euroc]) => super::euroc::read_euroc_pair(l, r),
        ([p], [Format::Euroc]) => Err(calibration_error(
            p,
            "an EuRoC sensor.yaml describes one camera: give cam0's and cam1's (left first)".into(),
        )),
        ([p], [Format::Ros]) => Err(calibration_error(
            p,
            "a ROS camera_info file describes one camera: give the left and the right file".into(),
        )),
        ([p], [Format::OpenCvIntrinsics]) => Err(calibration_error(
            p,
            "OpenCV intrinsics (M1, D1, M2, D2) need the extrinsics file (R, T) too".into(),
        )),
        ([p], [Format::OpenCvExtrinsics]) => Err(calibration_error(
            p,
            "OpenCV extrinsics (R, T) need the intrinsics file (M1, D1, M2, D2) too".into(),
        )),
        ([], _) => Err(Error::InvalidParameter {
            name: "calibration",
            reason: "no calibration file given".into(),
        }),
        _ => Err(Error::InvalidParameter {
            name: "calibration",
            reason: format!(
                "cannot combine {} ({formats:?}): give one Middlebury or KITTI file, OpenCV's intrinsics + extrinsics, or ROS's left + right camera_info",
                paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}

/// One camera and the size of its images (0 x 0 where the file does not say).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraCalibration {
    pub camera: super::Camera,
    pub width: usize,
    pub height: usize,
}

/// Reads the calibration of *one* camera (a monocular stream): a single EuRoC `sensor.yaml` or
/// ROS `camera_info` file gives its camera; anything [`read_calibration_with`] reads as a stereo
/// rig gives the rig's left camera.
pub fn read_camera(paths: &[PathBuf], options: &CalibrationOptions) -> Result<CameraCalibration> {
    if let [p] = paths {
        match detect(p)? {
            Format::Euroc => {
                let c = super::euroc::parse_euroc_camera(&read_yaml(p)?).map_err(|e| calibration_error(p, e))?;
                return Ok(CameraCalibration {
                    camera: c.camera,
                    width: c.width,
                    height: c.height,
                });
            }
            Format::Ros => {
                let c = super::parse_ros_camera(&read_yaml(p)?).map_err(|e| calibration_error(p, e))?;
                return Ok(CameraCalibration {
                    camera: c.camera,
                    width: c.width,
                    height: c.height,
                });
            }
            _ => {}
        }
    }
    let rig = read_calibration_with(paths, options)?;
    Ok(CameraCalibration {
        camera: rig.left,
        width: rig.width,
        height: rig.height,
    })
}

/// The calibration error of `path`.
pub(crate) fn calibration_error(path: &Path, reason: String) -> Error {
    Error::Calibration {
        path: path.to_path_buf(),
        reason,
    }
}

/// The text of a calibration file; an unreadable file is a calibration error naming it.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| calibration_error(path, e.to_string()))
}

/// Reads and parses a YAML calibration file of the supported subset.
pub(crate) fn read_yaml(path: &Path) -> Result<Mapping> {
    yaml::parse(&read_text(path)?).map_err(|reason| calibration_error(path, reason))
}

pub(crate) fn matrix3(m: &MatrixField) -> Matrix3<f64> {
    Matrix3::from_row_slice(&m.data)
}

pub(crate) fn matrix3x4(m: &MatrixField) -> Matrix3x4<f64> {
    Matrix3x4::from_row_slice(&m.data)
}

pub(crate) fn vector3(m: &MatrixField) -> Vector3<f64> {
    Vector3::from_row_slice(&m.data)
}

/// Plumb-bob distortion from OpenCV's coefficient vector of 4, 5, 8, 12 or 14 values. Longer
/// vectors (rational, thin-prism, tilted models) are accepted only when their extra terms are 0.
pub(crate) fn distortion_from(field: &str, coefficients: &[f64]) -> Result<Distortion, String> {
    const PLUMB_BOB: usize = 5;
    if coefficients.is_empty() {
        return Ok(Distortion::default());
    }
    let (head, extra) = coefficients.split_at(coefficients.len().min(PLUMB_BOB));
    if !matches!(coefficients.len(), 4 | 5 | 8 | 12 | 14) {
        return Err(format!(
            "field '{field}': {} distortion coefficients; expected 4 or 5 (k1 k2 p1 p2 [k3])",
            coefficients.len()
        ));
    }
    if extra.iter().any(|v| *v != 0.0) {
        return Err(format!(
            "field '{field}': coefficients beyond k3 are non-zero (rational/thin-prism model): only plumb_bob k1 k2 p1 p2 k3 is supported"
        ));
    }
    Distortion::from_coefficients(head).ok_or_else(|| format!("field '{field}': expected k1 k2 p1 p2 [k3]"))
}

/// Checks an image size a calibration gives against the pixel limit of
/// [`ImageLimits::current`](crate::image::ImageLimits::current): maps and tables are allocated at
/// that size, so a file claiming a huge one is refused before anything is allocated.
pub(crate) fn check_image_size(field: &str, width: usize, height: usize) -> Result<(), String> {
    let max = crate::image::ImageLimits::current().max_pixels;
    let pixels = (width as u64).saturating_mul(height as u64);
    if pixels > max {
        return Err(format!(
            "field '{field}': {width}x{height} is over the image limit of {max} pixels (ImageLimits::max_pixels, --max-pixels)"
        ));
    }
    Ok(())
}

/// Checks that `r` is a rotation matrix, naming `field`.
pub(crate) fn check_rotation(field: &str, r: &Matrix3<f64>) -> Result<(), String> {
    const TOL: f64 = 1e-3;
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if err < TOL && r.determinant() > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "field '{field}': not a rotation matrix (|R^T R - I| = {err:.2e}, det = {:.4})",
            r.determinant()
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_camera_from_a_sensor_yaml_or_from_a_stereo_calibration() {
        let dir = tempfile::tempdir().unwrap();
        let camera = super::super::Camera::new(458.5, 457.0, 367.5, 248.0);
        let yaml = dir.path().join("sensor.yaml");
        std::fs::write(&yaml, super::super::euroc::format_euroc_camera(&camera, 752, 480)).unwrap();
        let one = read_camera(&[yaml], &CalibrationOptions::default()).unwrap();
        assert_eq!((one.camera, one.width, one.height), (camera, 752, 480));
        let rig = StereoRig::rectified(700.0, 300.0, 310.0, 200.0, 0.2, 640, 480, None).unwrap();
        let calib = dir.path().join("calib.txt");
        super::super::write_middlebury(&calib, &rig).unwrap();
        let left = read_camera(&[calib], &CalibrationOptions::default()).unwrap();
        assert_eq!((left.camera.fx(), left.camera.cx(), left.width), (700.0, 300.0, 640));
    }

    #[test]
    fn distortion_vectors() {
        assert_eq!(
            distortion_from("D", &[0.1, 0.2, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
                .unwrap()
                .k3,
            0.3
        );
        let e = distortion_from("D1", &[0.1, 0.2, 0.0, 0.0, 0.3, 0.5, 0.0, 0.0]).unwrap_err();
        assert!(e.contains("D1") && e.contains("rational"), "{e}");
        assert!(distortion_from("D", &[0.1, 0.2, 0.3])
            .unwrap_err()
            .contains("3 distortion"));
    }
}
