//! `match` and `rectify` on OpenCV's real chessboard rig.

use std::process::Command;

/// `match` on a raw pair and `match` on `rectify`'s output give the same JSON shape and the same
/// point: the raw window is matched on the rectified images, its point turned into
/// the raw left camera's frame.
#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn raw_and_rectified_match_give_the_same_point() {
    let Some(d) = cogstereo_testdata::dataset("opencv-stereo-chessboard") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let p = |f: &str| d.join(f).to_str().unwrap().to_string();
    let out = dir.path().join("rect");
    let calib = [p("intrinsics.yml"), p("extrinsics.yml")];
    let json = |args: &[&str]| -> serde_json::Value {
        let o = Command::new(env!("CARGO_BIN_EXE_cogstereo"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (left, right) = (p("left01.jpg"), p("right01.jpg"));
    let pair = [
        "--left", &left, "--right", &right, "--calib", &calib[0], "--calib", &calib[1],
    ];
    let summary = json(&[&["rectify", "--out", out.to_str().unwrap()], &pair[..]].concat());
    let raw = json(&[&["match", "--rect", "250,200,48,48", "--json"], &pair[..]].concat());
    let r = raw["rectified_rect"].as_array().unwrap();
    let rect = format!("{},{},48,48", r[0], r[1]);
    let s = |f: &str| out.join(f).to_str().unwrap().to_string();
    let rectified = json(&[
        "match",
        "--left",
        &s("left.png"),
        "--right",
        &s("right.png"),
        "--calib",
        &s("calib.txt"),
        "--rect",
        &rect,
        "--json",
    ]);
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&raw), keys(&rectified));
    // The rectified point in the raw left frame: R1^T X.
    let r1: Vec<Vec<f64>> = serde_json::from_value(summary["r1"].clone()).unwrap();
    let x: Vec<f64> = serde_json::from_value(rectified["point"].clone()).unwrap();
    let back: Vec<f64> = (0..3).map(|j| (0..3).map(|i| r1[i][j] * x[i]).sum()).collect();
    let got: Vec<f64> = serde_json::from_value(raw["point"].clone()).unwrap();
    // Left01 at 250,200: the truth is Z = 0.41-0.42 m.
    assert!((0.40..0.43).contains(&got[2]), "{got:?}");
    // Within 1 % of depth: the two differ by the 8-bit rounding of `rectify`'s PNGs and the
    // rectified window's sub-pixel centre.
    for k in 0..3 {
        assert!((got[k] - back[k]).abs() < 0.01 * got[2], "{got:?} vs {back:?}");
    }
    assert!(raw["depth_sigma"].as_f64().unwrap() > 0.0);
}
