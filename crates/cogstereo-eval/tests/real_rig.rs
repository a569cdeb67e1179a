//! 3D on real rigs, on OpenCV's chessboard rig (13 raw pairs, 52 board windows) and on
//! EuRoC's raw pairs (50 windows on the board's centre): the protocol of `cogstereo eval rig`.
//! The floors are the measured results on the committed code (docs/EVALUATION.md, "3D on real
//! rigs"), so a change that loses a window fails here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::matching::MatchConfig;
use cogstereo_eval::rig::{evaluate, BoardSplit, RigDataset, RigPath, RigProtocol, RigSummary};

fn run(name: &str, path: RigPath) -> Option<RigSummary> {
    run_with(name, path, &MatchConfig::default())
}

fn run_with(name: &str, path: RigPath, config: &MatchConfig) -> Option<RigSummary> {
    let dir = cogstereo_testdata::dataset(name)?;
    let ds = RigDataset::open(&dir).unwrap();
    Some(evaluate(&ds, path, config).unwrap())
}

/// Chessboard: 49 of 52 windows within 3 % (OpenCV's NCC on the same windows gets 48), and none
/// of the misses accepted: a corner whose whole window matches 3.5 % off the corner's own
/// disparity (right against the board plane: that corner is 2.7 px of disparity off the plane
/// through the other 53), and the corner 45 of left09 and left11, periodic windows answered a
/// period off since the period's rule and rejected by it. Against the board plane 50 of 52.
fn check_chessboard(s: &RigSummary) {
    assert_eq!(s.tally.windows, 52);
    assert!(s.tally.within >= 94.0, "{:.1} % within 3 %", s.tally.within);
    let plane = s.tally.within_plane.unwrap_or(0.0);
    assert!(plane >= 96.0, "{plane:.1} % within 3 % of the board plane");
    assert_eq!(
        s.tally.wrong_accepted,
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
        assert_eq!(s.tally.windows, 50);
        assert!(s.tally.within >= 95.0, "{:.1} % within 3 %", s.tally.within);
        assert_eq!(s.tally.wrong_accepted, 0);
    }
}

/// The voted-peak ablation (`eval rig --voted-peak`, off by default because on Motorcycle the
/// largest cluster is often not the window's median nor the centre's): on the chessboard it
/// answers as the default does, 49 of 52 within 3 %, still none wrong accepted.
#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn voted_peak_answers_the_board_cluster_of_a_corner_window() {
    let config = cogstereo_eval::stereo::ablated(cogstereo::matching::Ablation::VotedPeak);
    for path in [RigPath::Raw, RigPath::Rectified] {
        let Some(s) = run_with("opencv-stereo-chessboard", path, &config) else {
            return;
        };
        assert!(s.tally.within >= 94.0, "{path:?}: {:.1} % within 3 %", s.tally.within);
        assert_eq!(s.tally.wrong_accepted, 0, "{path:?}");
    }
}

/// right02's corner 0, whose votes split between the board and the wall behind, was answered by
/// the centre's cluster (without it the votes' median, between the two, is 6 % off). Its window
/// repeats within the range, and the period's rule now answers it with the window's best peak, the
/// board's, with or without the centre's cluster (`eval rig --no-centre`): the ablation changes
/// no window of the chessboard.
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
        assert!(changed.is_empty(), "{path:?}: {changed:?}");
        // right02 is the second pair.
        let corner0 = with
            .outcomes
            .iter()
            .find(|o| o.pair == 1 && o.corner == Some(0))
            .map(|o| o.right);
        assert_eq!(corner0, Some(true), "{path:?}");
    }
}

/// The file of EuRoC's board corners, when not in the dataset's folder.
const EUROC_CORNERS_ENV: &str = "COGSTEREO_EUROC_CORNERS";

/// Every corner of every pair, at one set of window sizes, on one path.
fn corners(name: &str, path: RigPath, sizes: &[usize]) -> Option<RigSummary> {
    let dir = cogstereo_testdata::dataset(name)?;
    // Where the data's folder is read-only (CI), `bench/euroc_corners.py --out` writes elsewhere.
    let corners = std::env::var_os(EUROC_CORNERS_ENV).map(std::path::PathBuf::from);
    let protocol = RigProtocol::Corners {
        sizes: sizes.to_vec(),
        corners,
    };
    let ds = RigDataset::open_with(&dir, &protocol).unwrap();
    Some(evaluate(&ds, path, &MatchConfig::default()).unwrap())
}

/// Checks each split against its measured floor (% within 3 %) and the windows that are
/// accepted though wrong against the known ones, `(size, pair, corner)`: any other fails.
fn check_splits(s: &RigSummary, floors: &[(usize, BoardSplit, usize, f64)], known_wrong: &[(usize, usize, usize)]) {
    assert_eq!(
        s.splits.len(),
        floors.len(),
        "{:?}",
        s.splits.iter().map(|r| (r.size, r.split)).collect::<Vec<_>>()
    );
    for (r, &(size, split, windows, floor)) in s.splits.iter().zip(floors) {
        assert_eq!(
            (r.size, r.split, r.tally.windows),
            (size, split, windows),
            "{:?}",
            s.path
        );
        assert!(
            r.tally.within >= floor,
            "{:?} {size} {split:?}: {:.1} % within 3 % (floor {floor})",
            s.path,
            r.tally.within
        );
        for o in &r.wrong_accepted_windows {
            let key = (size, o.pair, o.corner.unwrap_or(usize::MAX));
            assert!(
                known_wrong.contains(&key),
                "{:?}: a new wrong answer accepted: {o:?}",
                s.path
            );
            // Every wrong and accepted window carries its cost curve.
            assert!(o.curve.is_some(), "{o:?}");
        }
    }
}

/// The chessboard's 54 corners x 13 pairs at 32, 48 and 64 px, both paths: the floors are the
/// measured results, and no window is accepted wrong. Most windows see only the repeating squares:
/// the matcher finds the window's own period (its self-correlation along the rows), follows each
/// candidate peak of its curve along the row until the pattern ends for all but one, and accepts
/// only with a clear margin of the window's own curve over the peak a period away
/// (docs/EVALUATION.md, "Every corner, border and interior").
#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn chessboard_every_corner_by_split() {
    use BoardSplit::{Border, Interior};
    let floors = [
        (32, Border, 338, 98.5),
        (32, Interior, 364, 98.5),
        (48, Border, 338, 99.0),
        (48, Interior, 364, 99.0),
        (64, Border, 338, 98.0),
        (64, Interior, 364, 98.5),
    ];
    for path in [RigPath::Raw, RigPath::Rectified] {
        let Some(s) = corners("opencv-stereo-chessboard", path, &[32, 48, 64]) else {
            return;
        };
        check_splits(&s, &floors, &[]);
        assert_eq!(s.tally.wrong_accepted, 0, "{path:?}");
    }
}

/// EuRoC's 42 corners in the 50 evaluated frames (from `bench/euroc_corners.py`), raw pairs at
/// 48 px: all within 3 % and accepted, none wrong (the board, 52 x 69 px at 2.28 m, never fills a
/// window, so its surroundings break the period). The other sizes and the rectified path
/// measured the same (docs/EVALUATION.md); one size keeps the test short.
#[test]
#[ignore = "needs ../shared and bench/euroc_corners.py's board_corners.json; run by .ci/run"]
fn euroc_every_corner_by_split() {
    use BoardSplit::{Border, Interior};
    if let Some(s) = corners("euroc-micro", RigPath::Raw, &[48]) {
        check_splits(&s, &[(48, Border, 1100, 99.5), (48, Interior, 1000, 99.5)], &[]);
        assert_eq!(s.tally.wrong_accepted, 0);
        assert!(s.tally.accepted >= 99.5, "{:.1} % accepted", s.tally.accepted);
    }
}
