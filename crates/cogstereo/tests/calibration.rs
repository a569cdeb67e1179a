//! The calibration readers on the fixtures of `tests/data/calib` (see its README), and their
//! errors on malformed files. Runs on a fresh clone, without ../shared.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::geometry::{
    read_calibration, read_calibration_with, read_kitti, read_middlebury, read_opencv, read_ros_pair, stereo_rectify,
    write_middlebury, CalibrationOptions, KittiPair, Rectification, RectifyConfig, Side, StereoRig, UndistortConfig,
};
use cogstereo::Error;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// The chessboard sample's image size (its YAML does not say).
const SIZE: (usize, usize) = (640, 480);
/// Our R1, R2 against OpenCV's, per element (measured: 4e-13).
const ROTATION_TOL: f64 = 1e-9;
/// Our P1, P2 against OpenCV's, per element in pixels (measured: 6e-6; OpenCV measures the
/// image corners in float32).
const PROJECTION_TOL_PX: f64 = 1e-3;
/// KITTI writes 7 significant digits.
const KITTI_TOL: f64 = 1e-5;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calib")
        .join(name)
}

fn opencv_pair() -> [PathBuf; 2] {
    [
        fixture("opencv-chessboard-intrinsics.yml"),
        fixture("opencv-chessboard-extrinsics.yml"),
    ]
}

fn chessboard() -> StereoRig {
    let [i, e] = opencv_pair();
    read_opencv(i, e).unwrap().with_image_size(SIZE.0, SIZE.1).unwrap()
}

fn assert_same_pose(a: &StereoRig, b: &StereoRig, tol: f64) {
    assert!(
        (a.rotation - b.rotation).abs().max() < tol,
        "{} vs {}",
        a.rotation,
        b.rotation
    );
    let dt = (a.translation - b.translation).abs().max();
    assert!(dt < tol * a.baseline(), "T {:?} vs {:?}", a.translation, b.translation);
}

#[test]
fn opencv_yaml_reads_into_the_rig() {
    let rig = chessboard();
    assert!((rig.left.fx() - 536.073_433_178_915_7).abs() < 1e-12);
    assert!((rig.right.cy() - 246.947_350_305_538_1).abs() < 1e-12);
    assert!((rig.left.distortion.k3 - 0.252_316_200_972_811_66).abs() < 1e-15);
    assert!((rig.translation.x + 0.083_606_246_673_406_83).abs() < 1e-15);
    assert!(!rig.is_rectified());
    assert!(rig.stored_rectification.is_some());
    // The dispatcher takes the pair in either order.
    let [i, e] = opencv_pair();
    for paths in [vec![i.clone(), e.clone()], vec![e, i]] {
        let r = read_calibration(&paths).unwrap();
        assert_eq!(r.left, rig.left);
        assert_same_pose(&r, &rig, 1e-15);
    }
}

#[test]
fn our_rectification_matches_opencvs_r1_r2_p1_p2() {
    let rig = chessboard();
    let ours = stereo_rectify(&rig, &RectifyConfig::default()).unwrap();
    let theirs = Rectification::from_stored(&rig).unwrap();
    let dr = (ours.r1 - theirs.r1).abs().max().max((ours.r2 - theirs.r2).abs().max());
    let dp = (ours.p1 - theirs.p1).abs().max().max((ours.p2 - theirs.p2).abs().max());
    eprintln!("max |R - R_opencv| = {dr:.2e}, max |P - P_opencv| = {dp:.2e} px");
    assert!(dr < ROTATION_TOL, "R differs by {dr}");
    assert!(dp < PROJECTION_TOL_PX, "P differs by {dp} px");
    assert!((ours.q - theirs.q).abs().max() < PROJECTION_TOL_PX);
    // The rectified rig in Middlebury form: f, baseline (metres), doffs 0.
    let m = &ours.rectified_rig;
    assert!(m.is_rectified() && m.doffs().abs() < 1e-9);
    assert!((m.baseline() - 0.08362).abs() < 1e-4);
}

#[test]
fn opencv_yaml_1_0_header_in_one_file_with_the_size() {
    let rig = read_calibration(&[fixture("opencv-yaml10-combined.yml")]).unwrap();
    assert_eq!((rig.width, rig.height), SIZE);
    assert!(rig.stored_rectification.is_none());
    let board = chessboard();
    assert_eq!(rig.right, board.right);
    assert_same_pose(&rig, &board, 1e-15);
    // The size from the file must agree with the images.
    assert!(rig.clone().with_image_size(320, 240).is_err());
}

#[test]
fn ros_pair_gives_the_extrinsics_implied_by_r_and_p() {
    let (l, r) = (fixture("ros-left.yaml"), fixture("ros-right.yaml"));
    let rig = read_ros_pair(&l, &r).unwrap();
    let board = chessboard();
    assert_eq!((rig.width, rig.height), SIZE);
    assert_eq!(rig.left, board.left);
    // R = R2^T R1 and T = R2^T (Tx / fx', 0, 0) give back stereoCalibrate's R and T.
    assert_same_pose(&rig, &board, 1e-9);
    let via_dispatch = read_calibration(&[l, r]).unwrap();
    assert_eq!(via_dispatch, rig);
    let stored = Rectification::from_stored(&rig).unwrap();
    assert!((stored.rectified_rig.left.fx() - 520.795_605_012_013_8).abs() < 1e-9);
}

/// Projects `x` (in the left camera's frame) into both raw cameras of `rect`'s rig and returns
/// the rows' difference |dy| after rectification.
fn row_error(rect: &Rectification, x: Vector3<f64>) -> f64 {
    let rig = &rect.rig;
    let l = rig.left.project(&x).unwrap();
    let r = rig.right.project(&(rig.rotation * x + rig.translation)).unwrap();
    let cfg = UndistortConfig::default();
    let (l, r) = (
        rect.rectify_point(Side::Left, l, &cfg).unwrap(),
        rect.rectify_point(Side::Right, r, &cfg).unwrap(),
    );
    (l.y - r.y).abs()
}

#[test]
fn kitti_pairs_and_their_stored_rectification() {
    let path = fixture("kitti-calib_cam_to_cam.txt");
    let grey = read_calibration(std::slice::from_ref(&path)).unwrap();
    assert_eq!((grey.width, grey.height), SIZE);
    assert_same_pose(&grey, &chessboard(), KITTI_TOL);

    let colour = read_calibration_with(
        std::slice::from_ref(&path),
        &CalibrationOptions {
            kitti: KittiPair::Colour,
        },
    )
    .unwrap();
    assert_eq!(colour, read_kitti(&path, KittiPair::Colour).unwrap());
    assert!((colour.baseline() - 0.54).abs() < KITTI_TOL, "{}", colour.baseline());
    assert!((colour.left.fx() - 721.0).abs() < 1e-9);
    // R_rect_xx and P_rect_xx rectify the colour pair: a point's rows agree.
    let stored = Rectification::from_stored(&colour).unwrap();
    assert!((stored.rectified_rig.baseline() - 0.54).abs() < KITTI_TOL);
    let ours = stereo_rectify(&colour, &RectifyConfig::default()).unwrap();
    for x in [
        Vector3::new(0.3, -0.2, 4.0),
        Vector3::new(-1.0, 0.5, 9.0),
        Vector3::new(0.1, 0.3, 2.5),
    ] {
        assert!(row_error(&stored, x) < 0.01, "stored: {}", row_error(&stored, x));
        assert!(row_error(&ours, x) < 1e-6, "ours: {}", row_error(&ours, x));
    }
}

#[test]
fn middlebury_written_then_read_back() {
    let rect = stereo_rectify(&chessboard(), &RectifyConfig::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calib.txt");
    write_middlebury(&path, &rect.rectified_rig).unwrap();
    let back = read_calibration(std::slice::from_ref(&path)).unwrap();
    assert_eq!(back, read_middlebury(&path).unwrap());
    assert!((back.left.fx() - rect.rectified_rig.left.fx()).abs() < 1e-9);
    assert!((back.baseline() - rect.rectified_rig.baseline()).abs() < 1e-12);
    // An unrectified rig cannot be written in Middlebury form.
    assert!(write_middlebury(&path, &chessboard()).is_err());
}

/// Writes `text` to `name` in `dir` and returns the path.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Asserts a calibration error that names `path` and each of `words`.
fn assert_calibration_error(result: cogstereo::Result<StereoRig>, path: &Path, words: &[&str]) {
    match result {
        Err(e @ Error::Calibration { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(&path.display().to_string()), "{msg}");
            for w in words {
                assert!(msg.contains(w), "'{w}' not in: {msg}");
            }
        }
        other => panic!("expected a calibration error naming {path:?}, got {other:?}"),
    }
}

#[test]
fn malformed_opencv_files_name_file_field_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let [i, e] = opencv_pair();
    let (itext, etext) = (
        std::fs::read_to_string(&i).unwrap(),
        std::fs::read_to_string(&e).unwrap(),
    );
    let short = write(dir.path(), "i1.yml", &itext.replacen("0., 0., 1. ]", "0., 0. ]", 1));
    assert_calibration_error(read_opencv(&short, &e), &short, &["M1.data", "8 numbers", "needs 9"]);
    let nan = write(dir.path(), "i2.yml", &itext.replacen("-0.2650900898273289", "abc", 1));
    assert_calibration_error(read_opencv(&nan, &e), &nan, &["D1.data[0]", "'abc' is not a number"]);
    let missing = write(dir.path(), "i3.yml", &itext.replacen("D2:", "X2:", 1));
    assert_calibration_error(read_opencv(&missing, &e), &missing, &["'D2'", "missing"]);
    let bad_r = write(dir.path(), "e1.yml", &etext.replacen("0.99998524124569321", "1.5", 1));
    assert_calibration_error(read_opencv(&i, &bad_r), &bad_r, &["'R'", "not a rotation"]);
    let unclosed = write(
        dir.path(),
        "e2.yml",
        &etext.replacen("0.0013240980967568386 ]", "0.0013", 1),
    );
    assert_calibration_error(read_opencv(&i, &unclosed), &unclosed, &["unclosed"]);
}

#[test]
fn malformed_ros_files_name_file_field_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let (l, r) = (fixture("ros-left.yaml"), fixture("ros-right.yaml"));
    let rtext = std::fs::read_to_string(&r).unwrap();
    let no_p = write(
        dir.path(),
        "r1.yaml",
        &rtext.replacen("projection_matrix", "projection", 1),
    );
    assert_calibration_error(read_ros_pair(&l, &no_p), &no_p, &["projection_matrix", "missing"]);
    let fisheye = write(dir.path(), "r2.yaml", &rtext.replacen("plumb_bob", "equidistant", 1));
    assert_calibration_error(
        read_ros_pair(&l, &fisheye),
        &fisheye,
        &["distortion_model", "equidistant"],
    );
    let mono = write(dir.path(), "r3.yaml", &rtext.replacen("-43.5506140016883", "0.0", 1));
    assert_calibration_error(read_ros_pair(&l, &mono), &mono, &["projection_matrix", "Tx"]);
    let indent = write(dir.path(), "r4.yaml", &rtext.replacen("  cols: 3", "     cols: 3", 1));
    assert_calibration_error(read_ros_pair(&l, &indent), &indent, &["line 7", "indentation"]);
    // One ROS file alone is not a stereo calibration.
    assert_calibration_error(read_calibration(std::slice::from_ref(&l)), &l, &["left and the right"]);
}

#[test]
fn malformed_kitti_files_name_file_field_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("kitti-calib_cam_to_cam.txt")).unwrap();
    let k01 = text.lines().find(|l| l.starts_with("K_01:")).unwrap();
    let short = write(dir.path(), "k1.txt", &text.replacen(k01, &k01[..k01.len() - 13], 1));
    assert_calibration_error(read_kitti(&short, KittiPair::Grey), &short, &["K_01", "8 numbers"]);
    let t01 = text.lines().find(|l| l.starts_with("T_01:")).unwrap();
    let missing = write(dir.path(), "k2.txt", &text.replacen(t01, "", 1));
    assert_calibration_error(read_kitti(&missing, KittiPair::Grey), &missing, &["T_01", "missing"]);
    let word = write(dir.path(), "k3.txt", &text.replacen("D_00: ", "D_00: x ", 1));
    assert_calibration_error(
        read_kitti(&word, KittiPair::Grey),
        &word,
        &["D_00", "not a list of numbers"],
    );
    // The grey pair does not need the colour cameras' fields, and the other way round.
    let no_colour = write(dir.path(), "k4.txt", &text.replacen("K_03:", "K_09:", 1));
    assert!(read_kitti(&no_colour, KittiPair::Grey).is_ok());
    assert_calibration_error(
        read_kitti(&no_colour, KittiPair::Colour),
        &no_colour,
        &["K_03", "missing"],
    );
}

#[test]
fn malformed_middlebury_and_unknown_files() {
    let dir = tempfile::tempdir().unwrap();
    let m = write(
        dir.path(),
        "calib.txt",
        "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\nbaseline=abc\nwidth=10\nheight=10\n",
    );
    assert_calibration_error(read_calibration(std::slice::from_ref(&m)), &m, &["baseline", "'abc'"]);
    let unknown = write(dir.path(), "x.yml", "foo: 1\nbar: [1, 2]\n");
    assert_calibration_error(
        read_calibration(std::slice::from_ref(&unknown)),
        &unknown,
        &["unknown calibration format", "foo"],
    );
    let [i, _] = opencv_pair();
    assert_calibration_error(read_calibration(std::slice::from_ref(&i)), &i, &["extrinsics"]);
    let missing = dir.path().join("none.yml");
    assert_calibration_error(read_calibration(std::slice::from_ref(&missing)), &missing, &[]);
    assert!(matches!(read_calibration(&[]), Err(Error::InvalidParameter { .. })));
}

#[test]
fn epipolar_scan_on_the_real_calibration_meets_the_projected_match() {
    use cogstereo::geometry::{epipolar_scan, EpipolarScanConfig, ScanRange};
    let rig = chessboard();
    let x = Vector3::new(0.05, -0.03, 0.6);
    let l = rig.left.project(&x).unwrap();
    let r = rig.right.project(&(rig.rotation * x + rig.translation)).unwrap();
    let scan = epipolar_scan(
        &rig,
        l,
        ScanRange::Depth { min: 0.2, max: 5.0 },
        &EpipolarScanConfig::default(),
    )
    .unwrap();
    let nearest = scan
        .points
        .iter()
        .map(|s| s.right.distance(r))
        .fold(f64::INFINITY, f64::min);
    assert!(nearest < 0.6, "{nearest}");
    let ideal = rig
        .right
        .to_pixel(rig.right.undistort_pixel(r, &UndistortConfig::default()));
    assert!(scan.line.distance(ideal).abs() < 1e-6);
    assert!(ideal.is_finite() && scan.points.iter().all(|s| s.right.is_finite()));
}
