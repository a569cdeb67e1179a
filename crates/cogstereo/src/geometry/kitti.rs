//! KITTI raw `calib_cam_to_cam.txt` (KITTI raw data devkit, `readme.txt`): one `key: numbers`
//! line per field, for each camera xx in 00..03:
//! `S_xx` (1x2 image size before rectification), `K_xx` (3x3), `D_xx` (1x5, plumb_bob),
//! `R_xx`, `T_xx` (camera xx's pose, X_xx = R_xx X_00 + T_xx, metres), `S_rect_xx`,
//! `R_rect_xx` (3x3, camera xx's frame to the common rectified frame) and `P_rect_xx` (3x4).
//! Plus `calib_time` and `corner_dist`, ignored.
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

/// Reads a KITTI raw `calib_cam_to_cam.txt`, taking the cameras `pair` names. The error names the
/// file, the field and the problem.
pub fn read_kitti(path: impl AsRef<Path>, pair: KittiPair) -> Result<StereoRig> {
    let path = path.as_ref();
    parse_kitti(&read_text(path)?, pair).map_err(|r| calibration_error(path, r))
}
