//! Bad input: each case gives one clear error line naming the input, a non-zero exit, no panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn cogstereo(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cogstereo"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    (out.status.success(), stderr)
}

/// A small textured PNG.
fn png(dir: &Path, name: &str, w: u32, h: u32) -> PathBuf {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 7 % 256) as u8, (y * 13 % 256) as u8, ((x + y) * 5 % 256) as u8])
    });
    let p = dir.join(name);
    img.save(&p).unwrap();
    p
}

fn fails_naming(args: &[&str], needle: &str) {
    let (ok, err) = cogstereo(args);
    assert!(!ok, "expected failure for {args:?}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "error should name '{needle}': {err}");
}

#[test]
fn missing_and_corrupt_images() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.png");
    fails_naming(&["features", missing.to_str().unwrap()], "nope.png");
    let corrupt = dir.path().join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    fails_naming(&["features", corrupt.to_str().unwrap()], "corrupt.png");
}

#[test]
fn size_mismatch_and_window_outside() {
    let dir = tempfile::tempdir().unwrap();
    let l = png(dir.path(), "l.png", 64, 48);
    let r = png(dir.path(), "r.png", 60, 48);
    let (l, r) = (l.to_str().unwrap(), r.to_str().unwrap());
    fails_naming(
        &["match", "--left", l, "--right", r, "--rect", "0,0,8,8"],
        "differ in size",
    );
    let r2 = png(dir.path(), "r2.png", 64, 48);
    fails_naming(
        &[
            "match",
            "--left",
            l,
            "--right",
            r2.to_str().unwrap(),
            "--rect",
            "60,40,10,10",
        ],
        "outside",
    );
}

#[test]
fn empty_session_unknown_label_and_bad_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("k.db");
    let kb = kb.to_str().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (ok, err) = cogstereo(&["learn", "--kb", kb, "--label", "buoy", "--dir", empty.to_str().unwrap()]);
    assert!(!ok && err.contains("empty"), "{err}");
    let img = png(dir.path(), "a.png", 32, 32);
    let (ok, err) = cogstereo(&["learn", "--kb", kb, "--label", "buoy", img.to_str().unwrap()]);
    assert!(ok, "{err}");
    fails_naming(&["kb", "show", "--kb", kb, "no-such-label"], "no-such-label");
    let calib = dir.path().join("calib.txt");
    std::fs::write(&calib, "cam0=[1 2 3]\nbaseline=abc\n").unwrap();
    let l = png(dir.path(), "l.png", 64, 48);
    let l = l.to_str().unwrap();
    fails_naming(
        &[
            "match",
            "--left",
            l,
            "--right",
            l,
            "--calib",
            calib.to_str().unwrap(),
            "--rect",
            "0,0,8,8",
        ],
        "calib.txt",
    );
}

#[test]
fn an_image_over_max_pixels_is_refused_naming_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let p = png(dir.path(), "wide.png", 64, 48);
    let p = p.to_str().unwrap();
    fails_naming(
        &["features", "--max-pixels", "3071", p],
        "over the limit of 3071 pixels",
    );
    fails_naming(&["--max-pixels", "3071", "features", p], "--max-pixels");
    let (ok, err) = cogstereo(&["features", "--max-pixels", "3072", p]);
    assert!(ok, "{err}");
}
