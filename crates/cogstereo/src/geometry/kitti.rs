//! KITTI raw `calib_cam_to_cam.txt` (KITTI raw data devkit, `readme.txt`): one `key: numbers`
//! line per field, for each camera xx in 00..03:
//! `S_xx` (1x2 image size before rectification), `K_xx` (3x3), `D_xx` (1x5, plumb_bob),
//! `R_xx`, `T_xx` (camera xx's pose, X_xx = R_xx X_00 + T_xx, metres), `S_rect_xx`,
//! `R_rect_xx` (3x3, camera xx's frame to the common rectified frame) and `P_rect_xx` (3x4).
//! Plus `calib_time` and `corner_dist`, ignored.
//!
//! KITTI odometry's `calib.txt` (odometry devkit, `readme.txt`) holds the rectified projection
//! matrices `P0`..`P3` (3x4, `P_x = K [I | t_x]` in camera 0's rectified frame) and `Tr` (velodyne to
//! camera 0), ignored. Its images are rectified, so its rig is a rectified one
//! ([`parse_kitti_odometry`]).
//!
//! The pair's extrinsics: from X_a = R_a X_00 + T_a and X_b = R_b X_00 + T_b,
//! X_b = R_b R_a^T X_a + (T_b - R_b R_a^T T_a).

use super::calibration::{
    calibration_error, check_image_size, check_rotation, distortion_from, matrix3, matrix3x4, read_text, vector3,
};
use super::yaml::MatrixField;
use super::{Camera, StereoRig, StoredRectification};
use crate::Result;
use std::collections::HashMap;
use std::path::Path;

/// Which two KITTI cameras form the stereo pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KittiPair {
    /// The grey cameras, 00 (left) and 01 (right).
    #[default]
    Grey,
    /// The colour cameras, 02 (left) and 03 (right).
    Colour,
}

impl KittiPair {
    /// The cameras' two-digit suffixes, left then right.
    pub fn suffixes(&self) -> [&'static str; 2] {
        match self {
            KittiPair::Grey => ["00", "01"],
            KittiPair::Colour => ["02", "03"],
        }
    }
}

impl std::str::FromStr for KittiPair {
    type Err = String;

    /// `00-01` (or `grey`) and `02-03` (or `colour`/`color`).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "00-01" | "0-1" | "grey" | "gray" => Ok(KittiPair::Grey),
            "02-03" | "2-3" | "colour" | "color" => Ok(KittiPair::Colour),
            _ => Err(format!("'{s}': expected 00-01 (grey) or 02-03 (colour)")),
        }
    }
}

/// The numeric fields of the file; non-numeric ones (`calib_time`) are skipped.
struct Fields(HashMap<String, Vec<f64>>);

impl Fields {
    fn parse(text: &str) -> Result<Self, String> {
        let mut map = HashMap::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let (key, rest) = line
                .split_once(':')
                .ok_or_else(|| format!("line {}: expected 'key: values', got '{line}'", n + 1))?;
            let values: Result<Vec<f64>, _> = rest.split_whitespace().map(str::parse).collect();
            if let Ok(values) = values {
                map.insert(key.trim().to_string(), values);
            } else if key.trim() != "calib_time" {
                return Err(format!(
                    "field '{}': '{}' is not a list of numbers",
                    key.trim(),
                    rest.trim()
                ));
            }
        }
        Ok(Self(map))
    }

    fn contains(&self, key: &str) -> bool {
        self.0.contains_key(key)
    }

    fn get(&self, key: &str, rows: usize, cols: usize) -> Result<MatrixField, String> {
        let data = self.0.get(key).ok_or_else(|| format!("field '{key}': missing"))?;
        if data.len() != rows * cols {
            return Err(format!(
                "field '{key}': {} numbers, expected {rows}x{cols} = {}",
                data.len(),
                rows * cols
            ));
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(format!("field '{key}': has a non-finite value"));
        }
        Ok(MatrixField {
            rows,
            cols,
            data: data.clone(),
        })
    }

    fn size(&self, key: &str) -> Result<(usize, usize), String> {
        let s = self.get(key, 1, 2)?.data;
        if s[0] >= 1.0 && s[1] >= 1.0 && s[0].fract() == 0.0 && s[1].fract() == 0.0 {
            let (w, h) = (s[0] as usize, s[1] as usize);
            check_image_size(key, w, h)?;
            Ok((w, h))
        } else {
            Err(format!("field '{key}': {s:?} is not a positive image size"))
        }
    }

    fn camera(&self, xx: &str) -> Result<Camera, String> {
        let key = format!("K_{xx}");
        let camera = Camera {
            k: matrix3(&self.get(&key, 3, 3)?),
            distortion: distortion_from(&format!("D_{xx}"), &self.get(&format!("D_{xx}"), 1, 5)?.data)?,
        };
        camera.check().map_err(|e| format!("field '{key}': {e}"))?;
        Ok(camera)
    }

    fn rotation(&self, key: &str) -> Result<nalgebra::Matrix3<f64>, String> {
        let r = matrix3(&self.get(key, 3, 3)?);
        check_rotation(key, &r)?;
        Ok(r)
    }
}

/// Parses the text of a KITTI `calib_cam_to_cam.txt` for the chosen pair.
pub fn parse_kitti(text: &str, pair: KittiPair) -> Result<StereoRig, String> {
    let f = Fields::parse(text)?;
    let [a, b] = pair.suffixes();
    let (ra, rb) = (f.rotation(&format!("R_{a}"))?, f.rotation(&format!("R_{b}"))?);
    let ta = vector3(&f.get(&format!("T_{a}"), 3, 1)?);
    let tb = vector3(&f.get(&format!("T_{b}"), 3, 1)?);
    let (width, height) = f.size(&format!("S_{a}"))?;
    let right_size = f.size(&format!("S_{b}"))?;
    if right_size != (width, height) {
        return Err(format!(
            "field 'S_{b}': {right_size:?} differs from S_{a} = {:?}",
            (width, height)
        ));
    }
    let rotation = rb * ra.transpose();
    let rect_keys = [
        format!("R_rect_{a}"),
        format!("R_rect_{b}"),
        format!("P_rect_{a}"),
        format!("P_rect_{b}"),
    ];
    let stored_rectification = if rect_keys.iter().all(|k| f.contains(k)) {
        let (rw, rh) = if f.contains(&format!("S_rect_{a}")) {
            f.size(&format!("S_rect_{a}"))?
        } else {
            (width, height)
        };
        Some(StoredRectification {
            r1: f.rotation(&rect_keys[0])?,
            r2: f.rotation(&rect_keys[1])?,
            p1: matrix3x4(&f.get(&rect_keys[2], 3, 4)?),
            p2: matrix3x4(&f.get(&rect_keys[3], 3, 4)?),
            width: rw,
            height: rh,
        })
    } else {
        None
    };
    let rig = StereoRig {
        left: f.camera(a)?,
        right: f.camera(b)?,
        rotation,
        translation: tb - rotation * ta,
        width,
        height,
        ndisp: None,
        stored_rectification,
    };
    rig.check()?;
    Ok(rig)
}

/// Parses a KITTI odometry `calib.txt` for the chosen pair (P0/P1 grey, P2/P3 colour): the
/// rectified rig with f = P[0,0], the principal points of both matrices, and the baseline
/// (P_a[0,3] - P_b[0,3]) / f between the two cameras (P[0,3] = -f B_x for a camera B_x to the
/// right of camera 0). The images' size is not in the file; it comes from the first frame.
pub fn parse_kitti_odometry(text: &str, pair: KittiPair) -> Result<StereoRig, String> {
    let f = Fields::parse(text)?;
    let [a, b] = pair.suffixes().map(|s| s.trim_start_matches('0').to_string());
    let key = |x: &str| format!("P{}", if x.is_empty() { "0" } else { x });
    let (ka, kb) = (key(&a), key(&b));
    let (pa, pb) = (matrix3x4(&f.get(&ka, 3, 4)?), matrix3x4(&f.get(&kb, 3, 4)?));
    let focal = pa[(0, 0)];
    if focal.is_nan() || focal <= 0.0 || (pa[(1, 1)] - focal).abs() > ODOMETRY_FOCAL_TOLERANCE * focal {
        return Err(format!(
            "field '{ka}': {focal} and {} are not one positive focal length",
            pa[(1, 1)]
        ));
    }
    if (pb[(0, 0)] - focal).abs() > ODOMETRY_FOCAL_TOLERANCE * focal || (pb[(1, 2)] - pa[(1, 2)]).abs() > 0.5 {
        return Err(format!(
            "fields '{ka}' and '{kb}': not one rectified pair (focal lengths or rows differ)"
        ));
    }
    let baseline = (pa[(0, 3)] - pb[(0, 3)]) / focal;
    StereoRig::rectified(focal, pa[(0, 2)], pb[(0, 2)], pa[(1, 2)], baseline, 0, 0, None)
        .map_err(|e| format!("fields '{ka}' and '{kb}': {e}"))
}

/// How far (relative) the focal lengths of a rectified pair's P matrices may differ.
const ODOMETRY_FOCAL_TOLERANCE: f64 = 1e-6;

/// Reads a KITTI odometry `calib.txt` ([`parse_kitti_odometry`]).
pub fn read_kitti_odometry(path: impl AsRef<Path>, pair: KittiPair) -> Result<StereoRig> {
    let path = path.as_ref();
    parse_kitti_odometry(&read_text(path)?, pair).map_err(|r| calibration_error(path, r))
}

/// Reads a KITTI raw `calib_cam_to_cam.txt`, taking the cameras `pair` names. The error names the
/// file, the field and the problem.
pub fn read_kitti(path: impl AsRef<Path>, pair: KittiPair) -> Result<StereoRig> {
    let path = path.as_ref();
    parse_kitti(&read_text(path)?, pair).map_err(|r| calibration_error(path, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `calib.txt` in the odometry devkit's layout; P2/P3 carry the small y and z offsets of the
    /// colour cameras, as KITTI's files do.
    const ODOMETRY: &str = "\
P0: 7.188560e+02 0 6.071928e+02 0 0 7.188560e+02 1.852157e+02 0 0 0 1 0
P1: 7.188560e+02 0 6.071928e+02 -3.861448e+02 0 7.188560e+02 1.852157e+02 0 0 0 1 0
P2: 7.188560e+02 0 6.071928e+02 4.538225e+01 0 7.188560e+02 1.852157e+02 -1.130887e-01 0 0 1 3.779761e-03
P3: 7.188560e+02 0 6.071928e+02 -3.372877e+02 0 7.188560e+02 1.852157e+02 2.369057e+00 0 0 1 4.915215e-03
Tr: 4.276802e-04 -9.999672e-01 -8.084491e-03 -1.198459e-02 -7.210626e-03 8.081198e-03 -9.999413e-01 -5.403984e-02 9.999738e-01 4.859485e-04 -7.206933e-03 -2.921968e-01
";

    #[test]
    fn an_odometry_calib_gives_the_rectified_rig_of_either_pair() {
        let grey = parse_kitti_odometry(ODOMETRY, KittiPair::Grey).unwrap();
        assert!(grey.is_rectified());
        assert!(
            (grey.baseline() - 386.1448 / 718.856).abs() < 1e-9,
            "{}",
            grey.baseline()
        );
        let colour = parse_kitti_odometry(ODOMETRY, KittiPair::Colour).unwrap();
        assert!((colour.baseline() - (45.38225 + 337.2877) / 718.856).abs() < 1e-9);
        assert_eq!(colour.left.fx(), 718.856);
        // Z = f B / d: 10 m for the disparity of a point 10 m away.
        let d = 718.856 * colour.baseline() / 10.0;
        assert!((colour.depth(d).unwrap() - 10.0).abs() < 1e-9);
    }

    #[test]
    fn a_broken_odometry_calib_names_the_field() {
        let missing = ODOMETRY.replace("P3:", "P9:");
        let e = parse_kitti_odometry(&missing, KittiPair::Colour).unwrap_err();
        assert!(e.contains("'P3'"), "{e}");
        let short = ODOMETRY.replace("P1: 7.188560e+02 0", "P1:");
        assert!(parse_kitti_odometry(&short, KittiPair::Grey)
            .unwrap_err()
            .contains("'P1'"));
        let left_of = ODOMETRY.replace("-3.861448e+02", "3.861448e+02");
        assert!(parse_kitti_odometry(&left_of, KittiPair::Grey)
            .unwrap_err()
            .contains("baseline"));
        assert!(parse_kitti_odometry("P0: nan", KittiPair::Grey).is_err());
    }
}
