//! The core's readers of outside input on hostile input: the crash inputs the fuzz
//! targets found (fuzz/, docs/security.md), kept as regressions, and the limits on what a file
//! may cost. Runs on a fresh clone, without ../shared.

use cogstereo::geometry::{parse_kitti, parse_middlebury, parse_ros_camera, yaml, KittiPair};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calib")
        .join(name)
}

const MOTORCYCLE: &str = include_str!("data/calib/middlebury-motorcycle.txt");

#[test]
fn a_calibration_claiming_a_huge_image_is_refused_naming_the_limit() {
    // Remap tables are allocated at the calibration's size: 10^6 x 10^6 would be 10^12 entries.
    let huge = MOTORCYCLE
        .replace("width=741", "width=1000000")
        .replace("height=500", "height=1000000");
    let e = parse_middlebury(&huge).unwrap_err();
    assert!(
        e.contains("'width'") && e.contains("image limit") && e.contains("--max-pixels"),
        "{e}"
    );
    assert!(parse_middlebury(MOTORCYCLE).is_ok());

    let kitti = std::fs::read_to_string(fixture("kitti-calib_cam_to_cam.txt")).unwrap();
    let line = kitti.lines().find(|l| l.starts_with("S_rect_00:")).unwrap();
    let e = parse_kitti(
        &kitti.replace(line, "S_rect_00: 1.000000e+09 1.000000e+09"),
        KittiPair::Grey,
    )
    .unwrap_err();
    assert!(e.contains("S_rect_00") && e.contains("image limit"), "{e}");
    assert!(parse_kitti(&kitti, KittiPair::Grey).is_ok());

    let ros = std::fs::read_to_string(fixture("ros-left.yaml")).unwrap();
    let width = ros.lines().find(|l| l.starts_with("image_width:")).unwrap();
    let doc = yaml::parse(&ros.replace(width, "image_width: 100000000")).unwrap();
    let e = parse_ros_camera(&doc).unwrap_err();
    assert!(e.contains("image_width") && e.contains("image limit"), "{e}");
}

#[test]
fn deeply_nested_yaml_is_an_error_not_a_stack_overflow() {
    // Before MAX_NESTING the parser recursed once per level: 100 000 levels overflowed the stack.
    let depth = 100_000;
    let flow = format!("M1: {}{}\n", "[".repeat(depth), "]".repeat(depth));
    let e = yaml::parse(&flow).unwrap_err();
    assert!(e.contains("line 1") && e.contains("MAX_NESTING"), "{e}");
    // Block maps nest by indentation: 2 000 levels (2 MB of spaces) are enough to show it.
    let block: String = (0..2_000).map(|i| format!("{}k{i}:\n", " ".repeat(i))).collect();
    let e = yaml::parse(&block).unwrap_err();
    assert!(e.contains("MAX_NESTING"), "{e}");
    // The nesting real files use still parses.
    let nested = "a:\n  b:\n    c: {rows: 1, cols: 2, data: [[1, 2], [3]]}\n";
    assert!(yaml::parse(nested).is_ok());
    assert!(yaml::parse(&format!("M1: {}{}\n", "[".repeat(30), "]".repeat(30))).is_ok());
}

#[test]
fn matrix_rows_times_cols_that_overflow_is_an_error() {
    // Found by the fuzz target `camera_info` in the smoke run (rows: 34444...4 overflowed
    // rows * cols in yaml.rs with overflow checks on).
    let doc = yaml::parse("K:\n  rows: 34444444444444444444\n  cols: 3\n  data: [1, 2, 3]\n").unwrap();
    let e = doc.matrix("K", Some((3, 3))).unwrap_err();
    assert!(e.contains("'K.data'"), "{e}");
}
