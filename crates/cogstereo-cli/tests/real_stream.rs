//! `cogstereo run` on the real EuRoC sequence, run by `.ci/run` step 2 (`--ignored`):
//! the board taught from one box on the first left frame is found, under one track id, and
//! placed in 3D near OpenCV's triangulation of its corners; and the same frames, encoded at test
//! time as a side-by-side H.264 MP4, find the board as well. The bounds are the issue's
//! targets; the measured numbers are in docs/EVALUATION.md, "Streams".
#![allow(clippy::unwrap_used, clippy::expect_used)]

use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

/// The box `learn` is taught from on the first left frame (the board; `board_truth.json` has
/// [627.24, 185.86, 51.74, 68.89] there).
const TAUGHT_BOX: &str = "627,186,52,69";

fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let (x0, y0) = (a[0].max(b[0]), a[1].max(b[1]));
    let (x1, y1) = ((a[0] + a[2]).min(b[0] + b[2]), (a[1] + a[3]).min(b[1] + b[3]));
    let inter = (x1 - x0).max(0.0) * (y1 - y0).max(0.0);
    inter / (a[2] * a[3] + b[2] * b[3] - inter)
}

fn numbers<const N: usize>(v: &Value) -> [f64; N] {
    std::array::from_fn(|i| v[i].as_f64().unwrap())
}

/// cam0's file names in `data.csv` order, and the truth of each by name.
fn names_and_truth(mav0: &Path, data: &Path) -> (Vec<String>, HashMap<String, Value>) {
    let csv = std::fs::read_to_string(mav0.join("cam0/data.csv")).unwrap();
    let names: Vec<String> = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').nth(1).unwrap().trim().to_string())
        .collect();
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(data.join("board_truth.json")).unwrap()).unwrap();
    let truth = truth["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["frame"].as_str().unwrap().to_string(), f.clone()))
        .collect();
    (names, truth)
}

/// Runs the CLI; its standard output.
fn cogstereo(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_cogstereo"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// The board taught from [`TAUGHT_BOX`] on `first` into the knowledge base `kb`.
fn teach(kb: &str, first: &Path) {
    cogstereo(&[
        "learn",
        "--kb",
        kb,
        "--label",
        "board",
        "--crop",
        TAUGHT_BOX,
        first.to_str().unwrap(),
    ]);
}

/// The `run --json` lines: the frames and the summary.
fn frames_and_summary(out: &str) -> (Vec<Value>, Value) {
    let mut lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = lines.pop().unwrap()["summary"].clone();
    (lines, summary)
}

/// A frame's detection of the board: IoU >= 0.5 with the truth box.
fn board<'a>(frame: &'a Value, names: &[String], truth: &HashMap<String, Value>) -> Option<&'a Value> {
    let name = &names[frame["frame"].as_u64().unwrap() as usize];
    let bbox = numbers::<4>(&truth[name]["bbox"]);
    frame["detections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| iou(numbers::<4>(&d["rect"]), bbox) >= 0.5)
}

/// The EuRoC folder, its frame names and truth, and a fresh knowledge base holding the board
/// taught from one box on the first left frame; `None` without the data.
struct TaughtEuroc {
    data: std::path::PathBuf,
    names: Vec<String>,
    truth: HashMap<String, Value>,
    kb: String,
    _dir: tempfile::TempDir,
}

fn taught_euroc() -> Option<TaughtEuroc> {
    let data = cogstereo_testdata::dataset("euroc-micro")?;
    let mav0 = data.join("mav0");
    let (names, truth) = names_and_truth(&mav0, &data);
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("k.db").to_str().unwrap().to_string();
    teach(&kb, &mav0.join("cam0/data").join(&names[0]));
    Some(TaughtEuroc {
        data,
        names,
        truth,
        kb,
        _dir: dir,
    })
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn the_euroc_board_keeps_one_track_and_its_place() {
    let Some(t) = taught_euroc() else {
        return;
    };
    let (data, names, truth, kb) = (&t.data, &t.names, &t.truth, t.kb.as_str());
    let out = cogstereo(&["run", "--kb", kb, "--json", data.to_str().unwrap()]);
    let (frames, summary) = frames_and_summary(&out);
    assert_eq!(summary["frames"], 95);
    assert_eq!(summary["processed"], 95, "{summary}");
    assert_eq!(frames.len(), 95);

    // Per frame the board's detection (IoU >= 0.5 with the truth box), its track and its point.
    let mut found: Vec<(u64, Option<[f64; 3]>, [f64; 3])> = Vec::new();
    for f in &frames {
        let t = &truth[&names[f["frame"].as_u64().unwrap() as usize]];
        if let Some(d) = board(f, names, truth) {
            let point = (!d["point"].is_null()).then(|| numbers::<3>(&d["point"]));
            found.push((d["track"].as_u64().unwrap(), point, numbers::<3>(&t["centre_m"])));
        }
    }
    let mut per_track: HashMap<u64, usize> = HashMap::new();
    for (track, _, _) in &found {
        *per_track.entry(*track).or_default() += 1;
    }
    let one_track = per_track.values().copied().max().unwrap_or(0);
    let near = found
        .iter()
        .filter(|(_, p, c)| {
            p.is_some_and(|p| {
                let err = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                err <= 0.05 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
            })
        })
        .count();
    let pct = |n: usize| 100.0 * n as f64 / 95.0;
    eprintln!(
        "found {} of 95, one track in {} ({:.1}%), point within 5% in {} ({:.1}%), tracks {per_track:?}, {summary}",
        found.len(),
        one_track,
        pct(one_track),
        near,
        pct(near)
    );
    assert!(
        pct(one_track) >= 95.0,
        "one track id in {:.1}% of frames",
        pct(one_track)
    );
    assert!(pct(near) >= 90.0, "point within 5% in {:.1}% of frames", pct(near));
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn the_euroc_frames_as_a_side_by_side_mp4_find_the_board() {
    let Some(data) = cogstereo_testdata::dataset("euroc-micro") else {
        return;
    };
    if !cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg") {
        return;
    }
    let mav0 = data.join("mav0");
    let (names, truth) = names_and_truth(&mav0, &data);
    // cam0 and cam1 paired by name, numbered for ffmpeg's image sequence input, side by side.
    let dir = tempfile::tempdir().unwrap();
    for side in ["l", "r"] {
        std::fs::create_dir(dir.path().join(side)).unwrap();
    }
    for (i, name) in names.iter().enumerate() {
        for (cam, side) in [("cam0", "l"), ("cam1", "r")] {
            let from = mav0.join(cam).join("data").join(name);
            assert!(from.is_file(), "{} is missing", from.display());
            std::os::unix::fs::symlink(&from, dir.path().join(side).join(format!("{i:03}.png"))).unwrap();
        }
    }
    let mp4 = dir.path().join("euroc-sbs.mp4");
    let status = Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-framerate", "20", "-i"])
        .arg(dir.path().join("l/%03d.png"))
        .args(["-framerate", "20", "-i"])
        .arg(dir.path().join("r/%03d.png"))
        .args([
            "-filter_complex",
            "hstack",
            "-c:v",
            "libx264",
            "-crf",
            "18",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(&mp4)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg could not encode the MP4");

    let kb = dir.path().join("k.db");
    let kb = kb.to_str().unwrap();
    teach(kb, &mav0.join("cam0/data").join(&names[0]));
    let (cam0, cam1) = (mav0.join("cam0/sensor.yaml"), mav0.join("cam1/sensor.yaml"));
    let out = cogstereo(&[
        "run",
        "--kb",
        kb,
        "--json",
        "--calib",
        cam0.to_str().unwrap(),
        "--calib",
        cam1.to_str().unwrap(),
        "--layout",
        "side-by-side",
        mp4.to_str().unwrap(),
    ]);
    let (frames, summary) = frames_and_summary(&out);
    assert_eq!(summary["frames"], names.len(), "{summary}");
    let found = frames.iter().filter(|f| board(f, &names, &truth).is_some()).count();
    let pct = 100.0 * found as f64 / names.len() as f64;
    eprintln!("mp4: board found in {found} of {} ({pct:.1}%), {summary}", names.len());
    assert!(pct >= 90.0, "board found in {pct:.1}% of the MP4's frames");
}

/// The stream on one thread (rectified through the stream's remap plans, decoded a
/// frame ahead) finds the board in every frame, with Z within 5% of the truth's in every frame;
/// `bench --stream` profiles the same stream.
#[test]
#[ignore = "real data: run by .ci/run"]
fn on_one_thread_the_euroc_board_is_found_in_every_frame_with_its_z() {
    let Some(t) = taught_euroc() else {
        return;
    };
    let (data, names, truth, kb) = (&t.data, &t.names, &t.truth, t.kb.as_str());
    let source = data.to_str().unwrap();
    let out = cogstereo(&["run", "--kb", kb, "--threads", "1", "--json", source]);
    let (frames, summary) = frames_and_summary(&out);
    assert_eq!(summary["processed"], 95, "{summary}");
    let mut z_within = 0;
    for f in &frames {
        let d = board(f, names, truth).unwrap_or_else(|| panic!("no board in frame {}", f["frame"]));
        let z = numbers::<3>(&truth[&names[f["frame"].as_u64().unwrap() as usize]]["centre_m"])[2];
        if !d["point"].is_null() && (numbers::<3>(&d["point"])[2] - z).abs() <= 0.05 * z {
            z_within += 1;
        }
    }
    assert_eq!(z_within, 95, "Z within 5% of the truth in {z_within} of 95 frames");
    let profile: Value = serde_json::from_str(&cogstereo(&[
        "bench", "--stream", source, "--kb", kb, "--runs", "1", "--json",
    ]))
    .unwrap();
    assert_eq!(profile["processed"], 95, "{profile}");
    assert!(
        profile["stages"]["rectify"]["min_ms"].as_f64().unwrap() > 0.0,
        "a raw rig: {profile}"
    );
}

/// `--learn-online` on EuRoC: the board stays at the size it was taught at (2.3 m away all
/// along), so nothing is new and nothing is learnt, and the stream finds what it finds without
/// learning: the board in every frame, nothing else. (Learning the detections recognised
/// below P 0.9 instead, mostly the board's box set off by 5-10 px, brought 7 false detections
/// and 2 misses: see `cogstereo_stream::learn`.)
#[test]
#[ignore = "real data: run by .ci/run"]
fn learning_online_on_euroc_learns_nothing_new_and_loses_nothing() {
    let Some(t) = taught_euroc() else {
        return;
    };
    let (data, names, truth, kb) = (&t.data, &t.names, &t.truth, t.kb.as_str());
    let out = cogstereo(&["run", "--kb", kb, "--learn-online", "--json", data.to_str().unwrap()]);
    let (frames, summary) = frames_and_summary(&out);
    assert_eq!(summary["processed"], 95, "{summary}");
    assert_eq!(summary["learnt"], serde_json::json!([]), "{summary}");
    let found = frames.iter().filter(|f| board(f, names, truth).is_some()).count();
    let others: usize = frames
        .iter()
        .map(|f| f["detections"].as_array().unwrap().len() - usize::from(board(f, names, truth).is_some()))
        .sum();
    assert_eq!((found, others), (95, 0), "{summary}");
}
