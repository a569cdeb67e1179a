//! 3D on real rigs, on OpenCV's chessboard rig (13 raw pairs, 52 board windows) and on
//! EuRoC's raw pairs (50 windows on the board's centre): the protocol of `cogstereo eval rig`.
//! The floors are the measured results on the committed code (docs/EVALUATION.md, "3D on real
//! rigs"), so a change that loses a window fails here.

use cogstereo::matching::MatchConfig;
use cogstereo_eval::rig::{evaluate, RigDataset, RigPath, RigSummary};

fn run(name: &str, path: RigPath) -> Option<RigSummary> {
    run_with(name, path, &MatchConfig::default())
}

fn run_with(name: &str, path: RigPath, config: &MatchConfig) -> Option<RigSummary> {
    let dir = cogstereo_testdata::dataset(name)?;
    let ds = RigDataset::open(&dir).unwrap();
    Some(evaluate(&ds, path, config).unwrap())
}

/// Chessboard: 50 of 52 windows within 3 % (OpenCV's NCC on the same windows gets 48: it also
/// misses right02's corner 0, whose votes split between the board and the wall behind and whose
/// centre lies on the board), and none of the misses accepted: a corner whose whole window
/// matches 3.5 % off the corner's own disparity, and one whose window sees only the repeating
/// squares. Against the board plane (the first of those corners is 2.7 px of disparity off the
/// plane through the other 53) 51 of 52.
fn check_chessboard(s: &RigSummary) {
    assert_eq!(s.windows, 52);
    assert!(s.within >= 96.0, "{:.1} % within 3 %", s.within);
    let plane = s.within_plane.unwrap_or(0.0);
    assert!(plane >= 98.0, "{plane:.1} % within 3 % of the board plane");
    assert_eq!(
        s.wrong_accepted,
        0,
        "{:?}",
        s.outcomes.iter().filter(|o| o.accepted && !o.right).collect::<Vec<_>>()
    );
    // The range comes from the geometry (0.2 m on this rig), not the 64 px default.
    assert!(s.max_disparity > 200, "{}", s.max_disparity);
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn chessboard_raw_pairs_give_trusted_depths() {
    if let Some(s) = run("opencv-stereo-chessboard", RigPath::Raw) {
        check_chessboard(&s);
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn chessboard_rectified_pairs_give_trusted_depths() {
    if let Some(s) = run("opencv-stereo-chessboard", RigPath::Rectified) {
        check_chessboard(&s);
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn raw_and_rectified_paths_agree() {
    let (Some(raw), Some(rect)) = (
        run("opencv-stereo-chessboard", RigPath::Raw),
        run("opencv-stereo-chessboard", RigPath::Rectified),
    ) else {
        return;
    };
    // The same disparity, up to the 8-bit rounding of the rectified images (which moves a sparse
    // vote's median): within 1 px on nearly every window both answer near the truth, within
    // 2 px on all.
    let mut diffs = Vec::new();
    for (a, b) in raw.outcomes.iter().zip(&rect.outcomes) {
        assert_eq!((a.pair, a.rect), (b.pair, b.rect));
        if let (Some(da), Some(db), true, true) = (a.disparity, b.disparity, a.right, b.right) {
            assert!((da - db).abs() < 2.0, "{a:?} vs {b:?}");
            diffs.push((da - db).abs());
        }
    }
    let close = diffs.iter().filter(|d| **d < 1.0).count();
    assert!(
        diffs.len() >= 48 && close as f64 >= 0.9 * diffs.len() as f64,
        "{diffs:?}"
    );
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn euroc_raw_pairs_give_trusted_depths() {
    if let Some(s) = run("euroc-micro", RigPath::Raw) {
        assert_eq!(s.windows, 50);
        assert!(s.within >= 95.0, "{:.1} % within 3 %", s.within);
        assert_eq!(s.wrong_accepted, 0);
    }
}

/// The voted-peak ablation (`eval rig --voted-peak`, off by default because on Motorcycle the
/// largest cluster is often not the window's median nor the centre's): on the chessboard it
/// answers right02's corner 0 as the default does, with the board's cluster, 50 of 52 within
/// 3 %, still none wrong accepted (that window's ZNCC margin stays negative).
#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn voted_peak_answers_the_board_cluster_of_a_corner_window() {
    let config = cogstereo_eval::stereo::ablated(cogstereo::matching::Ablation::VotedPeak);
    for path in [RigPath::Raw, RigPath::Rectified] {
        let Some(s) = run_with("opencv-stereo-chessboard", path, &config) else {
            return;
        };
        assert!(s.within >= 95.0, "{path:?}: {:.1} % within 3 %", s.within);
        assert_eq!(s.wrong_accepted, 0, "{path:?}");
    }
}

/// The centre's cluster is what answers right02's corner 0: without it (`eval rig --no-centre`)
/// the votes' median, between the board's cluster and the wall's, is 6 % off, and no other
/// window changes.
#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn split_votes_take_the_cluster_of_the_centre() {
    let median = cogstereo_eval::stereo::ablated(cogstereo::matching::Ablation::NoCentre);
    for path in [RigPath::Raw, RigPath::Rectified] {
        let (Some(with), Some(without)) = (
            run("opencv-stereo-chessboard", path),
            run_with("opencv-stereo-chessboard", path, &median),
        ) else {
            return;
        };
        let changed: Vec<_> = with
            .outcomes
            .iter()
            .zip(&without.outcomes)
            .filter(|(a, b)| a.right != b.right)
            .collect();
        assert_eq!(changed.len(), 1, "{path:?}: {changed:?}");
        assert!(changed[0].0.right && changed[0].0.pair == 1, "{path:?}: {changed:?}");
    }
}
