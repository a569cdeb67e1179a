//! Rectification on OpenCV's stereo chessboard sample (`../shared/data/opencv-stereo-chessboard`,
//! calibrated by OpenCV 5.1 itself): after our undistortion and rectification, corresponding
//! corners lie on the same row. (That our R1, R2, P1, P2 match OpenCV's is checked on the copied
//! fixture files in `calibration.rs`, without ../shared.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo_testdata as common;

use cogstereo::geometry::{read_opencv, stereo_rectify, Point2, Rectification, RectifyConfig, Side, UndistortConfig};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The sample's images are 640 x 480 (`corners.json` does not say).
const SIZE: (usize, usize) = (640, 480);
/// 13 pairs of 9 x 6 inner corners.
const CORNERS: usize = 13 * 54;
/// The bounds on |dy| over all corners.
const MAX_MEDIAN_DY: f64 = 0.3;
const MAX_P95_DY: f64 = 1.0;

#[derive(Deserialize)]
struct Corners {
    corners: BTreeMap<String, Vec<[f64; 2]>>,
}

/// |dy| of every corner pair after rectification, sorted.
fn row_errors(rect: &Rectification, dir: &Path, undistort: &UndistortConfig) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("corners.json")).unwrap();
    let corners: Corners = serde_json::from_str(&text).unwrap();
    let mut dy = Vec::new();
    for (name, left) in &corners.corners {
        let Some(id) = name.strip_prefix("left") else {
            continue;
        };
        let right = &corners.corners[&format!("right{id}")];
        assert_eq!(left.len(), right.len(), "{name}");
        for (l, r) in left.iter().zip(right) {
            let l = rect.rectify_point(Side::Left, Point2::from(*l), undistort).unwrap();
            let r = rect.rectify_point(Side::Right, Point2::from(*r), undistort).unwrap();
            dy.push((l.y - r.y).abs());
        }
    }
    dy.sort_by(f64::total_cmp);
    dy
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn chessboard_corners_share_rows_after_rectification() {
    let Some(dir) = common::dataset("opencv-stereo-chessboard") else {
        return;
    };
    let rig = read_opencv(dir.join("intrinsics.yml"), dir.join("extrinsics.yml"))
        .unwrap()
        .with_image_size(SIZE.0, SIZE.1)
        .unwrap();
    let ours = stereo_rectify(&rig, &RectifyConfig::default()).unwrap();
    let theirs = Rectification::from_stored(&rig).unwrap();
    let undistort = UndistortConfig::default();
    for (label, rect) in [("ours", &ours), ("OpenCV's", &theirs)] {
        let dy = row_errors(rect, &dir, &undistort);
        eprintln!(
            "{label} R1 R2 P1 P2: {} corners, median |dy| {:.4} px, p95 {:.4} px, max {:.4} px",
            dy.len(),
            quantile(&dy, 0.5),
            quantile(&dy, 0.95),
            dy[dy.len() - 1]
        );
    }
    let dy = row_errors(&ours, &dir, &undistort);
    assert_eq!(dy.len(), CORNERS);
    assert!(
        quantile(&dy, 0.5) <= MAX_MEDIAN_DY,
        "median |dy| {}",
        quantile(&dy, 0.5)
    );
    assert!(quantile(&dy, 0.95) <= MAX_P95_DY, "p95 |dy| {}", quantile(&dy, 0.95));
}
