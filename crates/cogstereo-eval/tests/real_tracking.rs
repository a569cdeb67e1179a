//! A pedestrian followed through OTB's Crossing, taught from the box of frame 1, through the
//! stream runner's monocular tracking; run by `.ci/run` step 2 (`--ignored`). The floor sits a
//! little below the measured number of docs/EVALUATION.md, "Tracking".

use cogstereo_eval::tracking::{evaluate, TruthVideo};
use cogstereo_testdata::dataset;

/// Measured 98.3% (117 of 119 frames), the new track's box placed on the taught samples; the
/// target is 90%.
const FLOOR_PCT: f64 = 95.0;

#[test]
#[ignore = "real data: run by .ci/run"]
fn otb_crossing_pedestrian_is_followed_through_the_video() {
    let Some(dir) = dataset("otb-crossing") else { return };
    let video = TruthVideo::open(&dir).unwrap();
    assert_eq!(video.truth.len(), 120);
    let rep = evaluate(&video, &["default"]).unwrap();
    let r = &rep.results[0];
    assert_eq!(r.evaluated, 119);
    assert!(
        r.found_pct >= FLOOR_PCT,
        "found in {:.1}% of frames: {:?}",
        r.found_pct,
        r.frames
    );
}
