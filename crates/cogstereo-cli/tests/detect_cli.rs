//! `learn` from one box and `recognize` by scanning, through the binary: what the
//! session made is stored and shown, the JSON carries the found box, and bad crops are refused.

mod kb_support;

use cogstereo::synthetic::{DepthPath, ObjectKind, Sequence, SequenceConfig};
use cogstereo::Rect;
use kb_support::{fails, ok, s};
use serde_json::Value;

#[test]
fn one_box_learn_then_scan_recognize() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = SequenceConfig::drifting_buoys();
    (c.width, c.height, c.supersampling, c.frames) = (480, 360, 1, 21);
    c.cast[0].depth = DepthPath {
        first_m: 14.0,
        last_m: 10.0,
    };
    let seq = Sequence::new(c).unwrap();
    let frame = |i: usize| {
        let f = seq.frame(i).unwrap();
        let path = dir.path().join(format!("frame{i}.png"));
        f.scene.left.save(&path).unwrap();
        let rect = f.rect_of(ObjectKind::RedBuoy).unwrap();
        (path, rect)
    };
    let (first, rect) = frame(0);
    let (later, truth) = frame(20);
    let kb = dir.path().join("kb.db");
    let crop = format!("{},{},{},{}", rect.x, rect.y, rect.w, rect.h);
    let out = ok(&[
        "learn",
        "--kb",
        s(&kb),
        "--label",
        "red buoy",
        "--crop",
        &crop,
        s(&first),
        "--json",
    ]);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(v["samples"].as_u64().unwrap() >= 10, "{v}");
    // `kb show` tells what was made from the box.
    let show = ok(&["kb", "show", "--kb", s(&kb), "red buoy"]);
    assert!(
        show.contains("as drawn") && show.contains("made: shifted") && show.contains("tilted"),
        "{show}"
    );

    let out = ok(&["recognize", "--kb", s(&kb), "--json", s(&later)]);
    let v: Value = serde_json::from_str(&out).unwrap();
    let dets = v["detections"].as_array().unwrap();
    let best = &dets[0];
    assert_eq!(best["label"], "red buoy");
    let r: Rect = serde_json::from_value(best["rect"].clone()).unwrap();
    assert!(r.iou(&truth) >= 0.5, "{r} vs truth {truth}");
    // k, grid and cell belong to top-down samples only.
    assert!(best.get("k").is_none() && best.get("cell").is_none(), "{best}");
    let p: Vec<f64> = dets.iter().map(|d| d["possibility"].as_f64().unwrap()).collect();
    assert!(p.windows(2).all(|w| w[0] >= w[1]), "sorted by possibility: {p:?}");
    // --sampling top-down is the paper's sampling: every box it gives is a sample with its k.
    let out = ok(&[
        "recognize",
        "--kb",
        s(&kb),
        "--json",
        "--sampling",
        "top-down",
        s(&later),
    ]);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(
        v["detections"].as_array().unwrap().iter().all(|d| d.get("k").is_some()),
        "{v}"
    );

    // A crop that leaves the image, or under 8 px, is refused by name.
    let refused = |crop: &str| fails(&["learn", "--kb", s(&kb), "--label", "x", "--crop", crop, s(&first)]);
    let err = refused("470,10,20,20");
    assert!(err.contains("470") && err.contains("outside"), "{err}");
    let err = refused("10,10,7,20");
    assert!(err.contains("smaller than 8"), "{err}");
}
