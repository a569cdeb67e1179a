//! A video made from the synthetic drifting buoy (it approaches from 24 m to 9 m, its box growing
//! 2.7 times, while it bobs and drifts), written in OTB's layout and followed as
//! `eval detection --dataset` follows a real one: as the runner does by default (the new track's
//! box placed on the taught samples, and re-anchored where a confident detection agrees with the
//! template), without the re-anchoring, and with neither.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::tracking::AppearanceConfig;
use cogstereo_eval::tracking::{track_with, TrackingResult, TruthVideo, FRAMES_DIR, TRUTH_FILE};
use std::fmt::Write;

/// Frames of the video: every other frame of the sequence's 120.
const FRAMES: usize = 60;
const STEP: usize = 2;

/// The buoy's video under `dir`.
fn buoy_video(dir: &std::path::Path) -> TruthVideo {
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    std::fs::create_dir(dir.join(FRAMES_DIR)).unwrap();
    let mut truth = String::new();
    for i in 0..FRAMES {
        let f = seq.frame(i * STEP).unwrap();
        f.scene
            .left
            .save(dir.join(FRAMES_DIR).join(format!("{:04}.png", i + 1)))
            .unwrap();
        let r = f.truth[0].rect_left.unwrap();
        writeln!(truth, "{},{},{},{}", r.x, r.y, r.w, r.h).unwrap();
    }
    std::fs::write(dir.join(TRUTH_FILE), truth).unwrap();
    TruthVideo::open(dir).unwrap()
}

fn followed(video: &TruthVideo, what: &str, appearance: AppearanceConfig) -> TrackingResult {
    let r = track_with(video, "default", appearance).unwrap();
    eprintln!("{what}: {}/{} (mean IoU {:.3})", r.found, r.evaluated, r.mean_iou);
    r
}

#[test]
fn the_approaching_buoy_is_followed_through_its_growth_once_its_track_re_anchors() {
    let dir = tempfile::tempdir().unwrap();
    let video = buoy_video(dir.path());
    let default = AppearanceConfig::default();
    let runner = followed(&video, "placed and re-anchored", default);
    let placed = followed(
        &video,
        "placed",
        AppearanceConfig {
            reanchor: false,
            ..default
        },
    );
    let as_found = followed(
        &video,
        "as found",
        AppearanceConfig {
            place_rounds: 0,
            ..default
        },
    );
    assert_eq!(runner.evaluated, FRAMES - 1);
    // Measured 59, 26 and 22 of 59. A template alone keeps its first size as the buoy doubles
    // (the IoU falls under 0.5 past frame 25); the confident detections at the new sizes,
    // placed, bring the box back.
    assert!(placed.found >= as_found.found, "{placed:?}\n{as_found:?}");
    assert!(runner.found >= placed.found, "{runner:?}\n{placed:?}");
    assert!(runner.found_pct >= 90.0, "{runner:?}");
}
