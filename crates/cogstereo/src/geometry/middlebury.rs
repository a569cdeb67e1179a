//! Middlebury 2014 `calib.txt`: `cam0=[f 0 cx0; 0 f cy; 0 0 1]`, `cam1=[...]`, `doffs`, `baseline`,
//! `width`, `height`, `ndisp` (and optional vmin/vmax/dyavg/dymax, ignored).

use super::StereoRig;
use crate::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// Reads and parses a Middlebury `calib.txt`.
pub fn read_middlebury(path: impl AsRef<Path>) -> Result<StereoRig> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Calibration {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_middlebury(&text).map_err(|reason| Error::Calibration {
        path: path.to_path_buf(),
        reason,
    })
}

fn parse_matrix(name: &str, s: &str) -> Result<[f64; 9], String> {
    let inner = s.trim().trim_start_matches('[').trim_end_matches(']');
    let vals: Result<Vec<f64>, _> = inner
        .split([';', ' ', '\t', ','])
        .filter(|t| !t.is_empty())
        .map(str::parse::<f64>)
        .collect();
    let vals = vals.map_err(|e| format!("field '{name}': {e} in '{s}'"))?;
    <[f64; 9]>::try_from(vals.as_slice()).map_err(|_| {
        format!(
            "field '{name}': expected a 3x3 matrix, got {} numbers",
            vals.len()
        )
    })
}

/// Parses the text of a Middlebury `calib.txt`. The error names the field and the problem.
pub fn parse_middlebury(text: &str) -> Result<StereoRig, String> {
    let mut fields = HashMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .ok_or_else(|| format!("line {}: expected key=value, got '{line}'", n + 1))?;
        fields.insert(k.trim().to_string(), v.trim().to_string());
    }
    let get = |k: &str| fields.get(k).ok_or_else(|| format!("missing field '{k}'"));
    let num = |k: &str| -> Result<f64, String> {
        let v = get(k)?;
        v.parse::<f64>()
            .map_err(|e| format!("field '{k}': '{v}' is not a number ({e})"))
    };
    let cam0 = parse_matrix("cam0", get("cam0")?)?;
    let cam1 = parse_matrix("cam1", get("cam1")?)?;
    let baseline = num("baseline")?;
    let width = num("width")?;
    let height = num("height")?;
    let ndisp = fields.get("ndisp").map(|_| num("ndisp")).transpose()?;
    if (cam0[0] - cam1[0]).abs() > 1e-6 * cam0[0].abs() || (cam0[5] - cam1[5]).abs() > 1e-6 {
        return Err("cam0 and cam1 differ in focal length or cy: not a rectified pair".into());
    }
    if let Some(d) = fields.get("doffs") {
        let doffs: f64 = d
            .parse()
            .map_err(|e| format!("field 'doffs': '{d}' is not a number ({e})"))?;
        if (doffs - (cam1[2] - cam0[2])).abs() > 1e-2 {
            return Err(format!(
                "doffs {doffs} disagrees with cx1 - cx0 = {}",
                cam1[2] - cam0[2]
            ));
        }
    }
    if !(width >= 1.0 && height >= 1.0) {
        return Err(format!(
            "width and height must be positive, got {width} x {height}"
        ));
    }
    StereoRig::rectified(
        cam0[0],
        cam0[2],
        cam1[2],
        cam0[5],
        baseline,
        width as usize,
        height as usize,
        ndisp.map(|v| v as usize),
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MOTORCYCLE: &str = "cam0=[994.978 0 311.193; 0 994.978 254.877; 0 0 1]
cam1=[994.978 0 342.279; 0 994.978 254.877; 0 0 1]
doffs=31.086
baseline=193.001
width=741
height=500
ndisp=64
";

    #[test]
    fn parses_the_motorcycle_calibration() {
        let rig = parse_middlebury(MOTORCYCLE).unwrap();
        assert!((rig.doffs() - 31.086).abs() < 1e-9);
        assert_eq!((rig.width, rig.height, rig.ndisp), (741, 500, Some(64)));
        assert!((rig.baseline() - 193.001).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse_middlebury("cam0=[1 2 3]\n").unwrap_err();
        assert!(e.contains("cam0"), "{e}");
        let e =
            parse_middlebury(&MOTORCYCLE.replace("baseline=193.001", "baseline=abc")).unwrap_err();
        assert!(e.contains("baseline"), "{e}");
        let e = parse_middlebury("garbage").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
    }
}
