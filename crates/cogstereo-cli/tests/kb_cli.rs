//! The learn / inspect / undo / export cycle through the `cogstereo` binary, and its errors.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use kb_support::{export, fails, images, learn, ok, s, snapshot};
use serde_json::Value;

fn json_lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

/// Length of the default preset's feature vectors.
fn default_dimension() -> u64 {
    cogstereo::pipeline::Preset::Default.features().len() as u64
}

#[test]
fn learn_inspect_undo_export() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("kb.db");
    let red = images(dir.path(), "red", 3);
    let green = images(dir.path(), "green", 2);

    // One session from three whole images; one from two crops; a counter-example.
    let out = learn(&kb, "red buoy", &red, &["--json"]);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["session"].as_i64(), v["samples"].as_u64(), v["dimension"].as_u64()),
        (Some(1), Some(3), Some(default_dimension()))
    );
    assert_eq!(v["preset"], "default");
    learn(
        &kb,
        "green buoy",
        &green,
        &["--crop", "2,3,20,16", "--crop", "0,0,40,30"],
    );
    // The paper preset's features differ from the default's: the knowledge base refuses them,
    // naming both configurations.
    let err = fails(&[
        "learn",
        "--kb",
        s(&kb),
        "--label",
        "green buoy",
        "--preset",
        "paper",
        s(&green[0]),
    ]);
    assert!(err.contains("layout") && err.contains("statistics"), "{err}");
    let text = learn(&kb, "green buoy", &red[..1], &["--negative", "--notes", "not red"]);
    assert!(text.contains("counter-example session 3"), "{text}");

    let entities = json_lines(&ok(&["entities", "--kb", s(&kb), "--json"]));
    assert_eq!(entities.len(), 2);
    assert_eq!(entities[0]["label"], "green buoy");
    assert_eq!(entities[0]["notes"], "not red");
    assert_eq!(
        (
            entities[0]["node_count"].as_u64(),
            entities[0]["negative_count"].as_u64()
        ),
        (Some(1), Some(1))
    );
    assert_eq!(entities[0]["nodes"][0]["preset"], "default");
    let text = ok(&["entities", "--kb", s(&kb)]);
    assert!(
        text.contains("red buoy: 1 node(s)") && text.contains("(counter-example)"),
        "{text}"
    );

    // `kb show`: node centre, sigma, sample count and provenance.
    let show: Value = serde_json::from_str(&ok(&["kb", "show", "--kb", s(&kb), "green buoy", "--json"])).unwrap();
    let first = &show["sessions"][0];
    assert_eq!(
        first["node"]["centre"].as_array().unwrap().len() as u64,
        default_dimension()
    );
    assert!(first["node"]["sigma"].as_f64().unwrap() > 0.0);
    assert_eq!(first["node"]["samples"], 2);
    assert_eq!(first["samples"][0]["crop"], serde_json::json!([2, 3, 20, 16]));
    assert_eq!(first["samples"][0]["source"], s(&green[0]));
    assert_eq!(first["samples"][0]["content_hash"].as_str().unwrap().len(), 64);
    let text = ok(&["kb", "show", "--kb", s(&kb), "green buoy"]);
    assert!(text.contains("centre [") && text.contains("sha256"), "{text}");

    let stats: Value = serde_json::from_str(&ok(&["kb", "stats", "--kb", s(&kb), "--json"])).unwrap();
    assert_eq!(
        (
            stats["entities"].as_u64(),
            stats["sessions"].as_u64(),
            stats["samples"].as_u64()
        ),
        (Some(2), Some(3), Some(6))
    );
    assert_eq!(stats["negative_sessions"], 1);
    assert_eq!(stats["presets"], serde_json::json!(["default"]));

    // Export, undo a session, then import the export back: the session returns as it was.
    let exported = dir.path().join("kb.json");
    ok(&["kb", "export", "--kb", s(&kb), s(&exported)]);
    let before = export(&kb);
    let line = fails(&["kb", "export", "--kb", s(&kb), s(&exported)]);
    assert!(line.contains("exists"), "{line}");
    let undo: Value = serde_json::from_str(&ok(&["kb", "forget", "--kb", s(&kb), "--session", "3", "--json"])).unwrap();
    assert_eq!(
        (undo["label"].as_str(), undo["entity_removed"].as_bool()),
        (Some("green buoy"), Some(false))
    );
    assert_eq!(export(&kb)["entities"][0]["sessions"].as_array().unwrap().len(), 1);
    let r: Value = serde_json::from_str(&ok(&["kb", "import", "--kb", s(&kb), s(&exported), "--json"])).unwrap();
    assert_eq!(
        (r["sessions_added"].as_u64(), r["sessions_skipped"].as_u64()),
        (Some(1), Some(2))
    );
    assert_eq!(export(&kb), before);

    // Rename, forget, merge.
    ok(&["kb", "rename", "--kb", s(&kb), "red buoy", "red"]);
    let list = json_lines(&ok(&["kb", "list", "--kb", s(&kb), "--json"]));
    assert_eq!(
        list.iter().map(|e| e["label"].as_str().unwrap()).collect::<Vec<_>>(),
        ["green buoy", "red"]
    );
    let other = dir.path().join("other.db");
    let r: Value = serde_json::from_str(&ok(&["kb", "merge", "--kb", s(&other), s(&kb), "--json"])).unwrap();
    assert_eq!(
        (r["entities_added"].as_u64(), r["sessions_added"].as_u64()),
        (Some(2), Some(3))
    );
    ok(&["kb", "forget", "--kb", s(&kb), "red"]);
    assert_eq!(json_lines(&ok(&["kb", "list", "--kb", s(&kb), "--json"])).len(), 1);
    assert_eq!(json_lines(&ok(&["kb", "list", "--kb", s(&other), "--json"])).len(), 2);
}

#[test]
fn learn_a_folder_as_one_session() {
    let dir = tempfile::tempdir().unwrap();
    let samples = dir.path().join("samples");
    std::fs::create_dir(&samples).unwrap();
    images(&samples, "placard", 4);
    std::fs::write(samples.join("README.txt"), "not an image").unwrap();
    let kb = dir.path().join("kb.db");
    let v: Value = serde_json::from_str(&ok(&[
        "learn",
        "--kb",
        s(&kb),
        "--label",
        "placard",
        "--dir",
        s(&samples),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["samples"], 4);
    let show: Value = serde_json::from_str(&ok(&["kb", "show", "--kb", s(&kb), "placard", "--json"])).unwrap();
    let sources: Vec<&str> = show["sessions"][0]["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["source"].as_str().unwrap())
        .collect();
    assert!(
        sources.windows(2).all(|w| w[0] < w[1]) && sources[0].ends_with("placard0.png"),
        "{sources:?}"
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let line = fails(&["learn", "--kb", s(&kb), "--label", "x", "--dir", s(&empty)]);
    assert!(line.contains("no PNG or JPEG"), "{line}");
}

#[test]
fn bad_learn_input_is_one_clear_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("kb.db");
    let imgs = images(dir.path(), "img", 2);
    learn(&kb, "buoy", &imgs, &[]);
    let corrupt = dir.path().join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nbroken").unwrap();
    let before = snapshot(dir.path());
    let (a, b) = (s(&imgs[0]), s(&imgs[1]));
    let k = s(&kb);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["learn", "--kb", k, "--label", "x"], "no sample images"),
        (vec!["learn", "--kb", k, "--label", "x", "missing.png"], "missing.png"),
        (vec!["learn", "--kb", k, "--label", "x", s(&corrupt)], "corrupt.png"),
        (
            vec![
                "learn", "--kb", k, "--label", "x", "--crop", "0,0,5,5", "--crop", "0,0,5,5", "--crop", "1,1,2,2", a, b,
            ],
            "3 --crop given for 2 images",
        ),
        (
            vec!["learn", "--kb", k, "--label", "x", "--crop", "30,20,20,20", a],
            "outside the 40x30 image",
        ),
        (
            vec!["learn", "--kb", k, "--label", "x", "--crop", "0,0,0,5", a],
            "empty window",
        ),
        (
            vec!["learn", "--kb", k, "--label", "x", "--preset", "fancy", a],
            "unknown preset 'fancy'",
        ),
        (vec!["learn", "--kb", k, "--label", " x", a], "white space"),
        (vec!["kb", "show", "--kb", k, "kayak"], "no entity 'kayak'"),
        (vec!["kb", "forget", "--kb", k, "kayak"], "no entity 'kayak'"),
        (vec!["kb", "forget", "--kb", k, "--session", "99"], "no session 99"),
        (vec!["kb", "rename", "--kb", k, "kayak", "canoe"], "no entity 'kayak'"),
        (
            vec!["kb", "rename", "--kb", k, "buoy", "buoy"],
            "already has an entity 'buoy'",
        ),
        (vec!["kb", "merge", "--kb", k, k], "into itself"),
        (vec!["kb", "import", "--kb", k, "missing.json"], "missing.json"),
    ];
    for (args, expected) in cases {
        let line = fails(&args);
        assert!(line.contains(expected), "{args:?}: {line}");
        assert!(snapshot(dir.path()) == before, "{args:?} changed the folder");
    }
}
