//! A video made from the synthetic drifting buoy (it approaches from 24 m to 9 m, its box growing
//! 2.7 times, while it bobs and drifts), written in OTB's layout and followed as
//! `eval detection --dataset` follows a real one: with the new track's box placed on the taught
//! samples, and without.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::tracking::AppearanceConfig;
use cogstereo_eval::tracking::{track_with, TruthVideo, FRAMES_DIR, TRUTH_FILE};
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

#[test]
fn placing_the_first_box_follows_the_approaching_buoy_no_worse() {
    let dir = tempfile::tempdir().unwrap();
    let video = buoy_video(dir.path());
    let placed = track_with(&video, "default", AppearanceConfig::default()).unwrap();
    let as_found = track_with(
        &video,
        "default",
        AppearanceConfig {
            place_rounds: 0,
            ..AppearanceConfig::default()
        },
    )
    .unwrap();
    eprintln!(
        "placed: {}/{} (mean IoU {:.3}); as found: {}/{} (mean IoU {:.3})",
        placed.found, placed.evaluated, placed.mean_iou, as_found.found, as_found.evaluated, as_found.mean_iou
    );
    assert_eq!(placed.evaluated, FRAMES - 1);
    assert!(placed.found >= as_found.found, "{placed:?}\n{as_found:?}");
    // Measured 26 of 59 placed, 22 as found: the template keeps the first size as the buoy
    // doubles, and the IoU falls under 0.5 past frame 25 either way.
    assert!(placed.found >= 24, "{placed:?}");
}
