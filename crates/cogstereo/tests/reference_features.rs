//! Feature values against an independent numpy/OpenCV implementation of Eq. 2-14
//! (`../shared/reference/features.json`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo_testdata as common;

use cogstereo::features::{extract_native, integral::TimeIntegrals, Domain};
use cogstereo::{ColorImage, Rect};
use serde_json::Value;

/// PNG inputs decode identically everywhere: the values must agree to rounding.
const REL_TOL_LOSSLESS: f64 = 1e-4;
/// JPEG decoders differ (the `image` crate's versus libjpeg in OpenCV, chroma upsampling and IDCT
/// rounding): the mean R of the fruits crop is 161.94 here and 161.78 with OpenCV, before any
/// feature is taken. Features of JPEG inputs are checked to this looser tolerance.
const REL_TOL_JPEG: f64 = 0.03;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

fn load() -> Option<(std::path::PathBuf, Value)> {
    let data = common::data_dir()?;
    let path = data.join("../reference/features.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Some((data, serde_json::from_str(&text).unwrap()))
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn samples_match_the_reference() {
    let Some((data, refs)) = load() else { return };
    for s in refs["samples_native"].as_array().unwrap() {
        let img = ColorImage::open(data.join(s["image"].as_str().unwrap())).unwrap();
        let img = match s["crop"].as_array() {
            Some(c) => {
                let c: Vec<usize> = c.iter().map(|v| v.as_u64().unwrap() as usize).collect();
                img.crop(Rect::new(c[0], c[1], c[2], c[3])).unwrap()
            }
            None => img,
        };
        let got = extract_native(&img, Domain::Hybrid).unwrap();
        let want = floats(&s["features"]);
        let name = s["image"].as_str().unwrap();
        let tol = if name.ends_with(".jpg") {
            REL_TOL_JPEG
        } else {
            REL_TOL_LOSSLESS
        };
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.0.iter().zip(&want).enumerate() {
            assert!(close(*g, *w, tol), "{name} F{}: got {g}, reference {w}", i + 1);
        }
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn full_image_windows_match_the_reference() {
    let Some((data, refs)) = load() else { return };
    let w = &refs["windows_of_full_image"];
    let img = ColorImage::open(data.join(w["image"].as_str().unwrap())).unwrap();
    let sat = TimeIntegrals::new(&img);
    for win in w["windows"].as_array().unwrap() {
        let r: Vec<usize> = serde_json::from_value(win["rect"].clone()).unwrap();
        let rect = Rect::new(r[0], r[1], r[2], r[3]);
        let got = sat.window_features(rect).unwrap();
        let want = floats(&win["time_features"]);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                close(*g, *w, REL_TOL_LOSSLESS),
                "{rect} F{}: got {g}, reference {w}",
                i + 1
            );
        }
    }
}
