//! `run --learn-online` (learning while running): on the synthetic buoy that
//! approaches from 24 m to 9 m (its image grows 2.7 times over 120 frames), taught from one box
//! on the first frame, the stream learns the buoy at the sizes it grows to; the buoy is found
//! as often at the end of the sequence as at its start, and at least as often as without
//! learning; each learnt session is in the knowledge base, and `kb forget --session` undoes it.
//! Pixel-heavy: `.ci/run` step 2 runs it in `--release` (`--ignored`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use cogstereo::Rect;
use kb_support::ok;
use serde_json::Value;
use std::path::Path;

fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_string()
}

/// Per frame, the possibility of the detection that covers the buoy's box (IoU >= 0.5), if one
/// does; and the summary.
fn found(out: &str, truths: &[Option<Rect>]) -> (Vec<Option<f64>>, Value) {
    let mut lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = lines.pop().unwrap()["summary"].clone();
    let mut hit = vec![None; truths.len()];
    for line in &lines {
        let i = line["frame"].as_u64().unwrap() as usize;
        let Some(truth) = truths[i] else { continue };
        hit[i] = line["detections"].as_array().unwrap().iter().find_map(|d| {
            let r: Vec<usize> = serde_json::from_value(d["rect"].clone()).unwrap();
            (Rect::new(r[0], r[1], r[2], r[3]).iou(&truth) >= 0.5).then(|| d["possibility"].as_f64().unwrap())
        });
    }
    (hit, summary)
}

/// The buoy's sessions in the knowledge base (counter-examples included).
fn sessions(kb: &str) -> usize {
    let e: Value = serde_json::from_str(ok(&["entities", "--kb", kb, "--json"]).lines().next().unwrap()).unwrap();
    let mut ids: Vec<u64> = e["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["session"].as_u64().unwrap())
        .collect();
    ids.dedup();
    ids.len()
}

#[test]
#[ignore = "pixel-heavy: run in --release by .ci/run step 2"]
fn learning_while_running_keeps_an_approaching_buoy_found_and_can_be_undone() {
    let dir = tempfile::tempdir().unwrap();
    let truths = kb_support::drifting_buoy(dir.path(), usize::MAX);
    let first = truths[0].unwrap();
    let kb = s(&dir.path().join("k.db"));
    let crop = format!("{},{},{},{}", first.x, first.y, first.w, first.h);
    let left0 = s(&dir.path().join("stream/left/000.png"));
    ok(&["learn", "--kb", &kb, "--label", "buoy", "--crop", &crop, &left0]);
    let taught = sessions(&kb);
    let (calib, folder) = (s(&dir.path().join("calib.txt")), s(&dir.path().join("stream")));
    let run = |extra: &[&str]| ok(&[&["run", "--kb", &kb, "--calib", &calib, "--json"], extra, &[&folder]].concat());

    let (without, _) = found(&run(&[]), &truths);
    let out = run(&["--learn-online"]);
    let (with, summary) = found(&out, &truths);
    let learnt = summary["learnt"].as_array().unwrap();
    // Per third of the sequence: frames found, and the mean possibility of the buoy's detection.
    let thirds = |hit: &[Option<f64>]| -> Vec<(usize, f64)> {
        let n = hit.len();
        (0..3)
            .map(|k| {
                let p: Vec<f64> = hit[k * n / 3..(k + 1) * n / 3].iter().flatten().copied().collect();
                (p.len(), p.iter().sum::<f64>() / p.len().max(1) as f64)
            })
            .collect()
    };
    let count = |hit: &[Option<f64>]| hit.iter().flatten().count();
    eprintln!(
        "found without learning {} of {} (thirds, found and mean P: {:.3?}), with {} ({:.3?}); learnt {}",
        count(&without),
        truths.len(),
        thirds(&without),
        count(&with),
        thirds(&with),
        serde_json::to_string(learnt).unwrap()
    );
    assert!(!learnt.is_empty(), "nothing learnt: {summary}");
    for l in learnt {
        assert!(l["session"].is_u64() && l["error"].is_null(), "{l}");
        assert_eq!(l["label"], "buoy");
    }
    // Each lesson is the buoy's box in its frame.
    for l in learnt {
        let r: Vec<usize> = (0..4).map(|k| l["rect"][k].as_u64().unwrap() as usize).collect();
        let truth = truths[l["frame"].as_u64().unwrap() as usize].unwrap();
        let iou = Rect::new(r[0], r[1], r[2], r[3]).iou(&truth);
        assert!(iou >= 0.4, "lesson {l} vs the buoy's box {truth}: IoU {iou:.2}");
    }
    // Accuracy does not fall over time: as many frames found in each later third as in the
    // first, with a possibility as high; learning loses nothing, and the buoy, now larger than
    // any size it was taught at, is recognised better than without it.
    let (t, t0) = (thirds(&with), thirds(&without));
    assert!(t[2].0 + 1 >= t[0].0 && t[1].0 + 1 >= t[0].0, "found per third {t:?}");
    assert!(t[2].1 >= t[0].1 - 0.02, "mean possibility per third {t:?}");
    assert!(
        count(&with) >= count(&without),
        "{} < {}",
        count(&with),
        count(&without)
    );
    assert!(
        t[2].1 > t0[2].1,
        "the last third's possibility {t:?} vs {t0:?} without learning"
    );

    // Each lesson is a session (and maybe its counter-examples), undone by `kb forget --session`.
    let ids: Vec<String> = learnt
        .iter()
        .flat_map(|l| [&l["session"], &l["counter_session"]])
        .filter_map(|v| v.as_u64())
        .map(|v| v.to_string())
        .collect();
    assert!(sessions(&kb) > taught);
    for id in &ids {
        ok(&["kb", "forget", "--kb", &kb, "--session", id]);
    }
    assert_eq!(sessions(&kb), taught);
}
