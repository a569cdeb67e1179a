//! `cogstereo demo` end to end: no data, no arguments beyond where to write.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn demo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cogstereo"))
}

#[test]
fn demo_finds_the_buoy_within_tolerance_and_writes_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("demo.png");
    let out = demo().args(["demo", "--json", "--out"]).arg(&png).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["entity"], "red-buoy");
    // Taught from one box on another scene, where the buoy is elsewhere.
    assert!(v["training_samples"].as_u64().unwrap() >= 10, "{v}");
    let taught: cogstereo::Rect = serde_json::from_value(v["taught"]["rect"].clone()).unwrap();
    let truth: cogstereo::Rect = serde_json::from_value(v["truth"]["rect"].clone()).unwrap();
    assert!(taught.iou(&truth) < 0.5, "taught {taught}, found at {truth}");
    let verdict = &v["verdict"];
    assert_eq!(verdict["recognised"], true, "{v}");
    assert_eq!(verdict["success"], true, "{v}");
    // Measured on the default seed: +0.01 px (disparity 37.01 against 37), Z 4.86 m against 4.86 m.
    let error = verdict["disparity_error"].as_f64().unwrap();
    assert!(error.abs() <= 1.0, "disparity error {error}");
    let answer = v["answer"].as_u64().unwrap() as usize;
    let best = &v["detections"][answer];
    assert_eq!(best["label"], "red-buoy");
    let z = best["match"]["point"][2].as_f64().unwrap();
    let truth_z = v["truth"]["depth"].as_f64().unwrap();
    assert!((z - truth_z).abs() < 0.2, "Z {z} vs {truth_z}");
    // Side by side: two 320 x 240 images and a 6 px gap.
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (646, 240));
}

#[test]
fn demo_prints_readable_text_and_writes_to_the_current_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = demo().arg("demo").current_dir(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for line in [
        "truth:",
        "recognised: red-buoy",
        "matched:",
        "3D point:",
        "verdict:    OK",
    ] {
        assert!(text.contains(line), "no '{line}' in:\n{text}");
    }
    assert!(dir.path().join("cogstereo-demo.png").is_file());
}

#[test]
fn an_unknown_entity_is_one_clear_error() {
    let out = demo().args(["demo", "--entity", "whale"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("whale") && err.contains("red-buoy"), "{err}");
}

/// `demo --sequence NAME --json` into a temporary GIF: the verdict, and the GIF's frame count.
fn sequence_demo(name: &str, extra: &[&str]) -> (serde_json::Value, usize) {
    use image::AnimationDecoder;
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("demo.gif");
    let out = demo()
        .args(["demo", "--json", "--sequence", name])
        .args(extra)
        .arg("--out")
        .arg(&gif)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file).unwrap().into_frames().count();
    (v, frames)
}

#[test]
fn the_sequence_demo_tracks_the_approaching_buoy_and_writes_the_animation() {
    let (v, frames) = sequence_demo("drifting-buoys", &["--frames", "6"]);
    assert_eq!(v["label"], "red-buoy");
    assert_eq!(v["frames"], 6);
    assert_eq!(frames, 6, "the GIF has one frame per frame run");
    // Measured: found in 6 of 6, Z within 5% in 6, one track.
    assert_eq!(v["found"], 6, "{v}");
    assert!(v["depth_right"].as_u64().unwrap() >= 5, "{v}");
    assert_eq!(v["track_ids"], serde_json::json!([1]), "{v}");
}

#[test]
fn the_harbour_demo_keeps_the_green_buoys_track_through_the_occlusion() {
    let (v, frames) = sequence_demo("harbour", &["--every", "6"]);
    assert_eq!(v["label"], "green-buoy");
    assert_eq!(frames, 25);
    let per_frame = v["per_frame"].as_array().unwrap();
    let found = |f: &serde_json::Value| f["iou"].as_f64().is_some_and(|u| u >= 0.5);
    // The post hides the buoy for some frames: it is not found there, then found again.
    let lost = per_frame
        .iter()
        .position(|f| !found(f))
        .expect("the occlusion hides the buoy");
    assert!(
        per_frame[lost..].iter().any(found),
        "not found again after frame {}",
        per_frame[lost]["frame"]
    );
    // Measured at every 3rd frame: 45 of the 49 frames where it shows, the 4 others partly hidden.
    assert!(
        v["found"].as_u64().unwrap() * 10 >= v["visible"].as_u64().unwrap() * 8,
        "{v}"
    );
    // One track id before and after the occlusion.
    assert_eq!(v["track_ids"], serde_json::json!([1]), "{v}");
}
