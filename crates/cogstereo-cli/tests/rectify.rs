//! `cogstereo rectify` on OpenCV's chessboard calibration (fixtures copied from OpenCV 5.1's
//! output, see crates/cogstereo/tests/data/calib/README.md), then `match` on its output.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../cogstereo/tests/data/calib")
        .join(name)
}

fn run(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cogstereo"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn rectified_pair_and_calib_txt_feed_match() {
    let dir = tempfile::tempdir().unwrap();
    // The chessboard rig's image size, with a texture to match on.
    let img = image::RgbImage::from_fn(640, 480, |x, y| {
        let v = ((x / 8 + y / 8) % 2 * 120 + (x * 7 + y * 3) % 50) as u8;
        image::Rgb([v, v.wrapping_add(30), 255 - v])
    });
    let (l, r, out) = (
        dir.path().join("l.png"),
        dir.path().join("r.png"),
        dir.path().join("rect"),
    );
    img.save(&l).unwrap();
    img.save(&r).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (i, e) = (
        fixture("opencv-chessboard-intrinsics.yml"),
        fixture("opencv-chessboard-extrinsics.yml"),
    );
    run(&[
        "rectify",
        "--calib",
        &s(&i),
        "--calib",
        &s(&e),
        "--left",
        &s(&l),
        "--right",
        &s(&r),
        "--out",
        &s(&out),
    ]);
    for f in ["left.png", "right.png", "calib.txt"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let rl = image::open(out.join("left.png")).unwrap();
    assert_eq!((rl.width(), rl.height()), (640, 480));
    // The rectified rig is in Middlebury form: match reads it and gives a 3D point.
    let line = run(&[
        "match",
        "--left",
        &s(&out.join("left.png")),
        "--right",
        &s(&out.join("right.png")),
        "--calib",
        &s(&out.join("calib.txt")),
        "--rect",
        "300,200,48,48",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert!(v["disparity"].as_f64().is_some(), "{line}");
    assert!(v.get("point").is_some(), "{line}");
}
