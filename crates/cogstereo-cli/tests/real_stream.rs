//! `cogstereo run` on the real EuRoC sequence (issue 12), run by `.ci/run` step 2 (`--ignored`):
//! the board taught from one box on the first left frame is found, under one track id, and
//! placed in 3D near OpenCV's triangulation of its corners. The bounds are the targets;
//! the measured numbers are in docs/EVALUATION.md, "Streams".

use serde_json::Value;
use std::collections::HashMap;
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

#[test]
#[ignore = "real data: run by .ci/run"]
fn the_euroc_board_keeps_one_track_and_its_place() {
    let Some(data) = cogstereo_testdata::dataset("euroc-micro") else {
        return;
    };
    let mav0 = data.join("mav0");
    let csv = std::fs::read_to_string(mav0.join("cam0/data.csv")).unwrap();
    let names: Vec<String> = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').nth(1).unwrap().trim().to_string())
        .collect();
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(data.join("board_truth.json")).unwrap()).unwrap();
    let truth: HashMap<String, &Value> = truth["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["frame"].as_str().unwrap().to_string(), f))
        .collect();

    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("k.db");
    let kb = kb.to_str().unwrap();
    let first = mav0.join("cam0/data").join(&names[0]);
    let cogstereo = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_cogstereo"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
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
    let out = cogstereo(&["run", "--kb", kb, "--json", data.to_str().unwrap()]);
    let lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let (summary, frames) = lines.split_last().unwrap();
    let summary = &summary["summary"];
    assert_eq!(summary["frames"], 95);
    assert_eq!(summary["processed"], 95, "{summary}");
    assert_eq!(frames.len(), 95);

    // Per frame the board's detection (IoU >= 0.5 with the truth box), its track and its point.
    let mut found: Vec<(u64, Option<[f64; 3]>, [f64; 3])> = Vec::new();
    for f in frames {
        let name = &names[f["frame"].as_u64().unwrap() as usize];
        let t = truth[name];
        let bbox = numbers::<4>(&t["bbox"]);
        let board = f["detections"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| iou(numbers::<4>(&d["rect"]), bbox) >= 0.5);
        if let Some(d) = board {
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
