//! `cogstereo run --monocular` through the binary: a camera moving sideways past the
//! buoys with its exact TUM poses, as a folder of frames named by their timestamps and in
//! EuRoC's layout (cam0 and its sensor.yaml); the red buoy taught on frame 0 is found and its
//! world point lies near the truth; the frames before a far enough partner have no 3D; a bad
//! poses file is one clear error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use cogstereo::geometry::{format_euroc_camera, format_tum, CameraPose};
use cogstereo::synthetic::monocular::{QUICK_HEIGHT, QUICK_WIDTH};
use cogstereo::synthetic::{MonocularConfig, MonocularSequence, ObjectKind};
use cogstereo::Rect;
use kb_support::{fails, ok};
use serde_json::Value;
use std::path::Path;

const FRAMES: usize = 11;
/// Frame t pairs with frame t - 4 (0.2 m away; t - 3 is 0.15 m away).
const MIN_BASELINE: &str = "0.18";
/// EuRoC's clock: frame i at 1 s + i / fps.
const EUROC_START_NS: i64 = 1_000_000_000;

fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_string()
}

/// The sequence's frames as `frames/<t>.png` and as `flight/mav0/cam0/`, its camera as a
/// sensor.yaml, its poses on both clocks, and the red buoy taught on frame 0.
fn write_sequence(dir: &Path) -> MonocularSequence {
    let seq = MonocularSequence::new(MonocularConfig {
        frames: FRAMES,
        ..MonocularConfig::quick()
    })
    .unwrap();
    let cam0 = dir.join("flight/mav0/cam0");
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    std::fs::create_dir_all(cam0.join("data")).unwrap();
    let mut csv = String::from("#timestamp [ns],filename\n");
    for i in 0..seq.len() {
        let f = seq.frame(i).unwrap();
        f.image
            .save(dir.join(format!("frames/{:.6}.png", f.pose.time)))
            .unwrap();
        let ns = EUROC_START_NS + (f.pose.time * 1e9).round() as i64;
        f.image.save(cam0.join(format!("data/{ns}.png"))).unwrap();
        csv.push_str(&format!("{ns},{ns}.png\n"));
    }
    std::fs::write(cam0.join("data.csv"), csv).unwrap();
    let yaml = format_euroc_camera(&seq.camera(), QUICK_WIDTH, QUICK_HEIGHT);
    std::fs::write(cam0.join("sensor.yaml"), yaml).unwrap();
    let poses: Vec<CameraPose> = (0..seq.len()).map(|i| seq.pose(i)).collect();
    std::fs::write(dir.join("poses.txt"), format_tum(&poses)).unwrap();
    let shifted: Vec<CameraPose> = poses
        .iter()
        .map(|p| CameraPose {
            time: p.time + EUROC_START_NS as f64 / 1e9,
            ..*p
        })
        .collect();
    std::fs::write(dir.join("poses_euroc.txt"), format_tum(&shifted)).unwrap();
    let rect = seq.frame(0).unwrap().object(ObjectKind::RedBuoy).unwrap().rect;
    let crop = format!("{},{},{},{}", rect.x, rect.y, rect.w, rect.h);
    let first = s(&dir.join("frames/0.000000.png"));
    ok(&[
        "learn",
        "--kb",
        &s(&dir.join("k.db")),
        "--label",
        "red-buoy",
        "--crop",
        &crop,
        &first,
    ]);
    seq
}

fn rect_of(v: &Value) -> Rect {
    let n: Vec<usize> = serde_json::from_value(v.clone()).unwrap();
    Rect::new(n[0], n[1], n[2], n[3])
}

/// The lines of a monocular run: every frame found, no 3D before frame 4, a partner 4 frames back
/// after it, and the world point within 5% of the range on most of those frames.
fn check(seq: &MonocularSequence, out: &str) {
    let lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), FRAMES + 1, "{out}");
    let summary = &lines[FRAMES]["summary"];
    assert_eq!(summary["processed"], FRAMES, "{summary}");
    assert_eq!(summary["skipped"].as_array().unwrap().len(), 0, "{summary}");
    let (mut paired, mut near) = (0, 0);
    for line in &lines[..FRAMES] {
        let i = line["frame"].as_u64().unwrap() as usize;
        let truth = seq.frame(i).unwrap();
        let buoy = truth.object(ObjectKind::RedBuoy).unwrap();
        let hit = line["detections"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| rect_of(&d["rect"]).iou(&buoy.rect) >= 0.5)
            .unwrap_or_else(|| panic!("frame {i}: {line}"));
        if i < 4 {
            assert!(hit["point"].is_null() && line.get("partner").is_none(), "{line}");
            assert!(line["no_3d"].as_str().unwrap().contains("m or more away"), "{line}");
            continue;
        }
        assert_eq!(line["partner"]["frame"], i - 4, "{line}");
        assert!(line.get("no_3d").is_none(), "{line}");
        paired += 1;
        if let Some(p) = hit["point"].as_array() {
            let p: Vec<f64> = p.iter().map(|v| v.as_f64().unwrap()).collect();
            let c = buoy.centre;
            let error = ((p[0] - c.x).powi(2) + (p[1] - c.y).powi(2) + (p[2] - c.z).powi(2)).sqrt();
            let range = ((c.x - truth.pose.position.x).powi(2) + c.y.powi(2) + c.z.powi(2)).sqrt();
            near += usize::from(error < 0.05 * range);
        }
    }
    assert_eq!(paired, FRAMES - 4);
    assert!(near * 10 >= paired * 8, "{near} of {paired} frames within 5%");
}

#[test]
fn monocular_runs_on_a_folder_of_frames_and_on_euroc_cam0_with_world_points() {
    let dir = tempfile::tempdir().unwrap();
    let seq = write_sequence(dir.path());
    let d = |p: &str| s(&dir.path().join(p));
    let (kb, yaml) = (d("k.db"), d("flight/mav0/cam0/sensor.yaml"));
    // `run --monocular --poses POSES --min-baseline M --kb KB`, then `rest`.
    let run = |poses: &str, min_baseline: &str, rest: &[&str]| {
        let mut args = vec![
            "run",
            "--monocular",
            "--poses",
            poses,
            "--min-baseline",
            min_baseline,
            "--kb",
            kb.as_str(),
        ];
        args.extend_from_slice(rest);
        ok(&args)
    };
    let folder = run(
        &d("poses.txt"),
        MIN_BASELINE,
        &["--calib", &yaml, "--json", &d("frames")],
    );
    check(&seq, &folder);
    // EuRoC: cam0's csv and sensor.yaml; the poses on its clock.
    let euroc = run(&d("poses_euroc.txt"), MIN_BASELINE, &["--json", &d("flight")]);
    check(&seq, &euroc);
    // The text view says which frame each was paired with.
    let text = run(
        &d("poses.txt"),
        "0.09",
        &["--calib", &yaml, "--max-frames", "3", &d("frames")],
    );
    assert!(
        text.contains("paired with frame 0") && text.contains("no 3D:"),
        "{text}"
    );
}

#[test]
fn a_bad_poses_file_or_a_missing_calibration_is_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| s(&dir.path().join(p));
    std::fs::create_dir_all(dir.path().join("frames")).unwrap();
    kb_support::write_png(&dir.path().join("frames/0.0.png"), 64, 48, 1);
    ok(&[
        "learn",
        "--kb",
        &d("k.db"),
        "--label",
        "x",
        "--crop",
        "8,8,16,16",
        &d("frames/0.0.png"),
    ]);
    std::fs::write(
        d("poses.txt"),
        "# t x y z qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n",
    )
    .unwrap();
    let bad_run = || {
        fails(&[
            "run",
            "--monocular",
            "--poses",
            &d("poses.txt"),
            "--kb",
            &d("k.db"),
            &d("frames"),
        ])
    };
    let e = bad_run();
    assert!(
        e.contains("poses.txt line 3") && e.contains("expected 8 numbers"),
        "{e}"
    );
    std::fs::write(d("poses.txt"), "0.0 0 0 0 0 0 0 1\n").unwrap();
    let e = bad_run();
    assert!(e.contains("--calib"), "{e}");
    // --monocular without --poses is refused by the argument parser.
    let out = kb_support::run(&["run", "--monocular", "--kb", &d("k.db"), &d("frames")]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--poses"));
}

#[test]
fn demo_writes_a_monocular_sequence_that_run_reads() {
    let dir = tempfile::tempdir().unwrap();
    let mono = dir.path().join("mono");
    let written: Value = serde_json::from_str(&ok(&["demo", "--monocular", &s(&mono), "--json"])).unwrap();
    let crop = rect_of(&written["red_buoy"]);
    let kb = s(&dir.path().join("k.db"));
    let crop = format!("{},{},{},{}", crop.x, crop.y, crop.w, crop.h);
    let first = s(&mono.join("frames/0.000000.png"));
    ok(&["learn", "--kb", &kb, "--label", "red-buoy", "--crop", &crop, &first]);
    let (poses, camera) = (written["poses"].as_str().unwrap(), written["camera"].as_str().unwrap());
    let frames = written["frames"].as_str().unwrap();
    let out = ok(&[
        "run",
        "--monocular",
        "--poses",
        poses,
        "--kb",
        &kb,
        "--calib",
        camera,
        "--json",
        frames,
    ]);
    let lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = &lines.last().unwrap()["summary"];
    assert_eq!(
        (summary["frames"].as_u64(), summary["processed"].as_u64()),
        (Some(13), Some(13)),
        "{summary}"
    );
    // 5 cm a frame and the default 0.1 m: frame t pairs with t - 2, and the buoy gets a point.
    for line in &lines[2..13] {
        let i = line["frame"].as_u64().unwrap();
        assert_eq!(line["partner"]["frame"].as_u64(), Some(i - 2), "{line}");
    }
    let located = lines[2..13]
        .iter()
        .filter(|l| {
            l["detections"]
                .as_array()
                .unwrap()
                .iter()
                .any(|d| d["point"].is_array())
        })
        .count();
    assert!(located >= 9, "{located} of 11 frames located: {out}");
}
