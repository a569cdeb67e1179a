//! The API through the router: health, the OpenAPI document, frames, teaching a box and
//! finding it at once, recognising an upload, Inspect, and the Knowledge page's edits.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use axum::http::StatusCode;
use cogstereo_web::Limits;
use serde_json::{json, Value};
use support::{get, iou, learn_on_frame, learn_upload, not_found, post_form, rect_text, send_json, serve};

#[tokio::test]
async fn health_and_the_openapi_document() {
    let s = serve(Limits::default(), None);
    let r = get(&s.router, "/api/health").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.json(), json!({"status": "ok"}));
    let doc = get(&s.router, "/api/openapi.json").await.json();
    assert!(doc["openapi"].as_str().unwrap().starts_with('3'), "{}", doc["openapi"]);
    let paths = doc["paths"].as_object().unwrap();
    for p in [
        "/api/health",
        "/api/entities",
        "/api/learn",
        "/api/recognize",
        "/api/frames/{i}.png",
        "/api/frames/{i}/detections",
        "/api/frames/{i}/inspect",
        "/api/entities/{label}/rename",
        "/api/sessions/{id}",
        "/api/export",
        "/api/undo",
        "/api/events",
    ] {
        assert!(paths.contains_key(p), "{p} is not in the document");
    }
}

#[tokio::test]
async fn the_source_says_the_unit_of_its_points() {
    let s = serve(Limits::default(), None);
    let source = get(&s.router, "/api/source").await.json();
    assert_eq!(source["calibrated"], true);
    // The synthetic rig's baseline is in metres.
    assert!(s.app.frames.rig().unwrap().baseline() < 1.0);
    assert_eq!(source["unit"], "m", "{source}");
}

#[tokio::test]
async fn frames_by_index_only() {
    let s = serve(Limits::default(), None);
    let r = get(&s.router, "/api/frames/0.png").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.content_type, "image/png");
    let img = image::load_from_memory(&r.bytes).unwrap();
    assert_eq!((img.width(), img.height()), (480, 360));
    let right = get(&s.router, "/api/frames/0.png?side=right").await;
    assert_eq!(right.status, StatusCode::OK);
    assert_ne!(right.bytes, r.bytes, "the right image is another image");
    let missing = [
        "/api/frames/1.png",
        "/api/frames/x.png",
        "/api/frames/0",
        "/api/frames/7/detections",
    ];
    for r in not_found(&s.router, &missing).await {
        assert!(r.json()["error"].is_string());
    }
    // Nothing learnt yet: the frame plays and shows nothing.
    let d = get(&s.router, "/api/frames/0/detections").await.json();
    assert_eq!(d["frame"], 0);
    assert_eq!(d["detections"], json!([]));
    assert!(d["ms"].as_f64().unwrap() >= 0.0);
}

#[tokio::test]
async fn a_box_drawn_on_a_frame_is_learnt_and_found_at_once() {
    let s = serve(Limits::default(), None);
    let a = learn_on_frame(&s.router, 0, "red buoy", s.buoy).await;
    assert_eq!(a["learnt"]["label"], "red buoy");
    assert!(a["learnt"]["samples"].as_u64().unwrap() >= 10, "{a}");
    let dets = a["detections"]["detections"].as_array().unwrap();
    let found = dets
        .iter()
        .find(|d| d["label"] == "red buoy")
        .expect("the buoy is found at once");
    assert!(iou(&found["rect"], s.buoy) > 0.5, "{found} vs {:?}", s.buoy);
    assert!(found["match_rect"].is_array() && found["point"].is_array(), "{found}");
    // The same frame asked again gives the same answer.
    let again = get(&s.router, "/api/frames/0/detections").await.json();
    assert_eq!(again["detections"], a["detections"]["detections"]);

    // The entity as `entities --json` prints it.
    let list = get(&s.router, "/api/entities").await.json();
    let list = list.as_array().unwrap();
    assert_eq!(list.len(), 1);
    assert_eq!(list[0]["label"], "red buoy");

    // Inspect: the heat map is brightest near the box, the scan covers the range.
    let ins = get(&s.router, "/api/frames/0/inspect?detection=0").await;
    assert_eq!(ins.status, StatusCode::OK, "{}", String::from_utf8_lossy(&ins.bytes));
    let ins = ins.json();
    let heat = &ins["heat"];
    let (cols, step) = (
        heat["cols"].as_u64().unwrap() as usize,
        heat["step"].as_u64().unwrap() as usize,
    );
    let values: Vec<f64> = serde_json::from_value(heat["values"].clone()).unwrap();
    assert_eq!(values.len(), cols * heat["rows"].as_u64().unwrap() as usize);
    let best = (0..values.len())
        .max_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap();
    let (bx, by) = ((best % cols) * step, (best / cols) * step);
    let r = found["rect"].as_array().unwrap();
    let (fx, fy) = (r[0].as_u64().unwrap() as usize, r[1].as_u64().unwrap() as usize);
    assert!(
        bx.abs_diff(fx) <= s.buoy.w && by.abs_diff(fy) <= s.buoy.h,
        "heat peak ({bx}, {by}) vs box ({fx}, {fy})"
    );
    let scan = &ins["scan"];
    assert_eq!(
        scan["forward"].as_array().unwrap().len(),
        scan["max_disparity"].as_u64().unwrap() as usize + 1
    );
    let votes: Vec<u64> = serde_json::from_value(scan["votes"].clone()).unwrap();
    let peak = (0..votes.len()).max_by_key(|&d| votes[d]).unwrap();
    let d = ins["detection"]["disparity"].as_f64().unwrap();
    assert!((peak as f64 - d).abs() <= 1.5, "votes peak at {peak}, disparity {d}");
    assert!(ins["numbers"].as_array().unwrap().iter().any(|n| n["name"] == "p_min"));
    let none = get(&s.router, "/api/frames/0/inspect?detection=99").await;
    assert_eq!(none.status, StatusCode::NOT_FOUND);

    // A sample's thumbnail comes from the frame it was taught on.
    let entity = get(&s.router, "/api/entities/red%20buoy").await.json();
    let session = entity["sessions"][0]["id"].as_i64().unwrap();
    let thumb = get(&s.router, &format!("/api/sessions/{session}/samples/0")).await;
    assert_eq!(thumb.status, StatusCode::OK);
    let t = image::load_from_memory(&thumb.bytes).unwrap();
    assert!(t.width().max(t.height()) <= 96);
    assert_eq!(
        get(&s.router, &format!("/api/sessions/{session}/samples/999"))
            .await
            .status,
        StatusCode::NOT_FOUND
    );

    // Undo takes the whole lesson back (its counter-examples too).
    let u = send_json(&s.router, "POST", "/api/undo", Value::Null).await;
    assert_eq!(u.status, StatusCode::OK, "{}", String::from_utf8_lossy(&u.bytes));
    assert_eq!(get(&s.router, "/api/entities").await.json(), json!([]));
    assert_eq!(
        send_json(&s.router, "POST", "/api/undo", Value::Null).await.status,
        StatusCode::CONFLICT
    );
    assert_eq!(
        get(&s.router, "/api/frames/0/detections").await.json()["detections"],
        json!([])
    );
}

#[tokio::test]
async fn uploads_are_learnt_and_recognised() {
    let s = serve(Limits::default(), None);
    let rect = rect_text(s.buoy);
    let png = s.left_png.clone();
    let r = learn_upload(&s, "buoy").await;
    assert_eq!(r.status, StatusCode::OK, "{}", String::from_utf8_lossy(&r.bytes));
    assert!(r.json()["detections"].is_null());
    let found = post_form(&s.router, "/api/recognize", &[], &[("image", "a.png", &png)]).await;
    assert_eq!(found.status, StatusCode::OK);
    let found = found.json();
    assert_eq!(
        (found["width"].as_u64(), found["height"].as_u64()),
        (Some(480), Some(360))
    );
    let best = &found["detections"][0];
    assert_eq!(best["label"], "buoy");
    assert!(iou(&best["rect"], s.buoy) > 0.5, "{best}");

    // Bad forms are refused with what is wrong, never a 5xx.
    /// The form's text fields, its files, and the status it must get.
    struct Case<'a>(Vec<(&'a str, &'a str)>, Vec<(&'a str, &'a str, &'a [u8])>, StatusCode);
    let cases = vec![
        Case(
            vec![("label", "x"), ("rect", "1,2,3")],
            vec![("image", "a.png", png.as_slice())],
            StatusCode::BAD_REQUEST,
        ),
        Case(
            vec![("label", "x"), ("rect", &rect)],
            vec![("image", "a.png", b"not an image".as_slice())],
            StatusCode::BAD_REQUEST,
        ),
        Case(vec![("label", "x"), ("rect", &rect)], vec![], StatusCode::BAD_REQUEST),
        Case(
            vec![("label", "x"), ("rect", &rect), ("frame", "3")],
            vec![],
            StatusCode::NOT_FOUND,
        ),
        Case(
            vec![("label", "x"), ("rect", "470,350,40,40"), ("frame", "0")],
            vec![],
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        Case(
            vec![("label", ""), ("rect", &rect), ("frame", "0")],
            vec![],
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        Case(
            vec![("label", "x"), ("rect", &rect), ("path", "/etc/passwd")],
            vec![],
            StatusCode::BAD_REQUEST,
        ),
    ];
    for Case(texts, files, status) in cases {
        let r = post_form(&s.router, "/api/learn", &texts, &files).await;
        assert_eq!(r.status, status, "{texts:?}: {}", String::from_utf8_lossy(&r.bytes));
        assert!(!r.json()["error"].as_str().unwrap().is_empty());
    }
}

#[tokio::test]
async fn rename_forget_and_export() {
    let s = serve(Limits::default(), None);
    learn_on_frame(&s.router, 0, "buoy", s.buoy).await;
    let renamed = send_json(
        &s.router,
        "POST",
        "/api/entities/buoy/rename",
        json!({"to": "red buoy"}),
    )
    .await;
    assert_eq!(
        renamed.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&renamed.bytes)
    );
    assert_eq!(get(&s.router, "/api/entities").await.json()[0]["label"], "red buoy");
    let found = get(&s.router, "/api/frames/0/detections").await.json();
    assert_eq!(
        found["detections"][0]["label"], "red buoy",
        "the new name is used at once"
    );
    assert_eq!(
        send_json(&s.router, "POST", "/api/entities/nothing/rename", json!({"to": "x"}))
            .await
            .status,
        StatusCode::NOT_FOUND
    );

    let export = get(&s.router, "/api/export").await;
    assert_eq!(export.status, StatusCode::OK);
    let doc = export.json();
    assert_eq!(doc["entities"][0]["label"], "red buoy");

    let entity = get(&s.router, "/api/entities/red%20buoy").await.json();
    let sessions: Vec<i64> = entity["sessions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_i64().unwrap())
        .collect();
    assert!(!sessions.is_empty());
    let f = send_json(
        &s.router,
        "DELETE",
        &format!("/api/sessions/{}", sessions[0]),
        Value::Null,
    )
    .await;
    assert_eq!(f.status, StatusCode::OK);
    assert_eq!(
        send_json(
            &s.router,
            "DELETE",
            &format!("/api/sessions/{}", sessions[0]),
            Value::Null
        )
        .await
        .status,
        StatusCode::NOT_FOUND
    );
    // Forgetting the entity takes what is left.
    let left = get(&s.router, "/api/entities").await.json();
    if !left.as_array().unwrap().is_empty() {
        let f = send_json(&s.router, "DELETE", "/api/entities/red%20buoy", Value::Null).await;
        assert_eq!(f.status, StatusCode::OK);
    }
    assert_eq!(get(&s.router, "/api/entities").await.json(), json!([]));
}

#[tokio::test]
async fn the_player_steps_seeks_and_refuses_frames_past_the_end() {
    let s = serve(Limits::default(), None);
    let p = get(&s.router, "/api/player").await.json();
    assert_eq!(p, json!({"playing": false, "frame": 0, "frames": 1}));
    let seek = send_json(&s.router, "POST", "/api/player", json!({"action": "seek", "frame": 0})).await;
    assert_eq!(seek.status, StatusCode::OK);
    let past = send_json(&s.router, "POST", "/api/player", json!({"action": "seek", "frame": 5})).await;
    assert_eq!(past.status, StatusCode::NOT_FOUND);
    let bad = send_json(&s.router, "POST", "/api/player", json!({"action": "fly"})).await;
    assert!(bad.status.is_client_error(), "{}", bad.status);
    let step = send_json(&s.router, "POST", "/api/player", json!({"action": "step"}))
        .await
        .json();
    assert_eq!(step["frame"], 0, "one frame: step stays on it");
}

/// The track id of the red buoy among a frame's `detections`, found where the truth has it.
fn buoy_track(detections: &Value, truth: cogstereo::Rect) -> u64 {
    let found = detections
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["label"] == "red buoy" && iou(&d["rect"], truth) > 0.5)
        .unwrap_or_else(|| panic!("the buoy at {truth:?} in {detections}"));
    found["track"].as_u64().unwrap()
}

#[tokio::test]
async fn lessons_during_a_stream_keep_the_tracks_and_their_ids_go_on() {
    let (s, boxes) = support::serve_stream(4);
    let learn = |i: usize| learn_on_frame(&s.router, i, "red buoy", boxes[i]);
    let frame = |i: usize| {
        let router = s.router.clone();
        async move { get(&router, &format!("/api/frames/{i}/detections")).await.json()["detections"].clone() }
    };
    let first = buoy_track(&learn(0).await["detections"]["detections"], boxes[0]);
    assert_eq!(buoy_track(&frame(1).await, boxes[1]), first);
    // Forgetting the label ends its track; taught again, the buoy gets a new track, numbered on
    // from the stream's (a runner made afresh would start at 1 again).
    let u = send_json(&s.router, "POST", "/api/undo", Value::Null).await;
    assert_eq!(u.status, StatusCode::OK, "{}", String::from_utf8_lossy(&u.bytes));
    let second = buoy_track(&learn(2).await["detections"]["detections"], boxes[2]);
    assert_eq!(second, first + 1);
    assert_eq!(buoy_track(&frame(3).await, boxes[3]), second);
    // A lesson of a label already followed, on the frame shown: the track goes on.
    assert_eq!(
        buoy_track(&learn(3).await["detections"]["detections"], boxes[3]),
        second
    );
}
