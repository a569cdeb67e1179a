//! `cogstereo bench`: its JSON layout, the synthetic stand-in without a dataset, and
//! a readable error for an unknown stage.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cogstereo"))
        .arg("bench")
        .args(args)
        .output()
        .expect("cogstereo runs")
}

#[test]
fn json_has_threads_and_stages_with_medians_on_the_synthetic_stand_in() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = bench(&[
        "--dataset",
        dir.path().to_str().unwrap(),
        "--stages",
        "sampling",
        "--runs",
        "2",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("synthetic"));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON value");
    assert_eq!(v["threads"], 1);
    for stage in ["floor", "sampling"] {
        let s = &v["stages"][stage];
        assert_eq!(s["runs"], 2, "{stage}");
        let (min, med, max) = (
            s["min_ms"].as_f64().unwrap(),
            s["median_ms"].as_f64().unwrap(),
            s["max_ms"].as_f64().unwrap(),
        );
        assert!(min <= med && med <= max && min > 0.0, "{stage}: {s}");
    }
    assert_eq!(v["stages"]["floor"]["floor_ratio"], 1.0);
}

#[test]
fn an_unknown_stage_is_named() {
    let out = bench(&["--stages", "nope", "--runs", "1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown stage 'nope'") && err.contains("locate"), "{err}");
}

/// `--synthetic-stream` teaches the ten entities from their boxes on
/// the first frame and runs the frames through the stream's per-frame pipeline.
#[test]
fn the_synthetic_stream_teaches_ten_entities_and_finds_them_on_its_first_frames() {
    let out = bench(&["--synthetic-stream", "2", "--threads", "2", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON value");
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(752), Some(480)));
    assert_eq!(v["frames"], 2);
    assert_eq!(v["entities"], 10, "{v}");
    // Taught on frame 0: most are found there and on the next frame.
    assert!(v["found"]["min"].as_f64().unwrap() >= 7.0, "{v}");
    for stage in ["per_frame", "detect", "match"] {
        assert!(v[stage]["median_ms"].as_f64().unwrap() > 0.0, "{stage}: {v}");
    }
}
