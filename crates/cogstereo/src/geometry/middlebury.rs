//! Middlebury 2014 `calib.txt`: `cam0=[f 0 cx0; 0 f cy; 0 0 1]`, `cam1=[...]`, `doffs`, `baseline`,
//! `width`, `height`, `ndisp` (and optional vmin/vmax/dyavg/dymax, ignored).

use super::calibration::{calibration_error, check_image_size, read_text};
use super::StereoRig;
use crate::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// Reads and parses a Middlebury `calib.txt`.
pub fn read_middlebury(path: impl AsRef<Path>) -> Result<StereoRig> {
    let path = path.as_ref();
    parse_middlebury(&read_text(path)?).map_err(|reason| calibration_error(path, reason))
}

/// The Middlebury `calib.txt` text of a rectified rig (as [`StereoRig::rectified`] builds it):
/// `cam0`, `cam1`, `doffs`, `baseline` (in the rig's units), `width`, `height` and, where known,
/// `ndisp` with `vmin`/`vmax`. Errors for an unrectified rig: rectify it first ([`stereo_rectify`](super::stereo_rectify)).
pub fn format_middlebury(rig: &StereoRig) -> Result<String> {
    const FOCAL_TOL: f64 = 1e-9;
    let horizontal = rig.translation.x < 0.0;
    if !rig.is_rectified()
        || !horizontal
        || (rig.left.fx() - rig.right.fx()).abs() > FOCAL_TOL * rig.left.fx()
        || (rig.left.fx() - rig.left.fy()).abs() > FOCAL_TOL * rig.left.fx()
    {
        return Err(Error::InvalidParameter {
            name: "rig",
            reason: "Middlebury calib.txt needs a rectified rig (one focal length, shared rows, right camera along +x): rectify it first".into(),
        });
    }
    if !rig.has_image_size() {
        return Err(Error::InvalidParameter {
            name: "rig",
            reason: "Middlebury calib.txt needs the image size".into(),
        });
    }
    let cam = |c: &super::Camera| format!("[{} 0 {}; 0 {} {}; 0 0 1]", c.fx(), c.cx(), c.fy(), c.cy());
    let mut text = format!(
        "cam0={}\ncam1={}\ndoffs={}\nbaseline={}\nwidth={}\nheight={}\n",
        cam(&rig.left),
        cam(&rig.right),
        rig.doffs(),
        rig.baseline(),
        rig.width,
        rig.height
    );
    if let Some(n) = rig.ndisp {
        // Middlebury's vmin/vmax bound the disparities for display; here they are the range the
        // matcher scans, from infinity to the nearest depth.
        text.push_str(&format!("ndisp={n}\nvmin=0\nvmax={n}\n"));
    }
    Ok(text)
}

/// Writes a rectified rig as a Middlebury `calib.txt` ([`format_middlebury`]).
pub fn write_middlebury(path: impl AsRef<Path>, rig: &StereoRig) -> Result<()> {
    let path = path.as_ref();
    std::fs::write(path, format_middlebury(rig)?).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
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
    <[f64; 9]>::try_from(vals.as_slice())
        .map_err(|_| format!("field '{name}': expected a 3x3 matrix, got {} numbers", vals.len()))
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
        return Err(format!("width and height must be positive, got {width} x {height}"));
    }
    check_image_size("width", width as usize, height as usize)?;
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

    const MOTORCYCLE: &str = include_str!("../../tests/data/calib/middlebury-motorcycle.txt");

    #[test]
    fn parses_the_motorcycle_calibration() {
        let rig = parse_middlebury(MOTORCYCLE).unwrap();
        assert!((rig.doffs() - 31.086).abs() < 1e-9);
        assert_eq!((rig.width, rig.height, rig.ndisp), (741, 500, Some(64)));
        assert!((rig.baseline() - 193.001).abs() < 1e-9);
    }

    #[test]
    fn write_then_read_is_the_same_rig() {
        let rig = parse_middlebury(MOTORCYCLE).unwrap();
        let back = parse_middlebury(&format_middlebury(&rig).unwrap()).unwrap();
        assert_eq!(back, rig);
        let mut tilted = rig.clone();
        tilted.translation.y = 1.0;
        assert!(format_middlebury(&tilted).is_err());
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse_middlebury("cam0=[1 2 3]\n").unwrap_err();
        assert!(e.contains("cam0"), "{e}");
        let e = parse_middlebury(&MOTORCYCLE.replace("baseline=193.001", "baseline=abc")).unwrap_err();
        assert!(e.contains("baseline"), "{e}");
        let e = parse_middlebury("garbage").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
    }
}
