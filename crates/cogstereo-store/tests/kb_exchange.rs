//! Export, import and merge: exact round trips, and bad files rejected whole.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use cogstereo::cognition::Node;
use cogstereo::features::{Descriptor, Domain, FeatureConfig, FeatureVector};
use cogstereo::sampling::SampleSize;
use cogstereo::Rect;
use cogstereo_store::{
    ExistingFile, ExportEntity, ExportSample, ExportSession, KbExport, KnowledgeBase, SampleProvenance, StoreError,
    EXPORT_FORMAT, EXPORT_VERSION,
};
use common::{filled_kb, session, temp_kb};
use proptest::prelude::*;
use std::path::Path;

fn export_text(kb: &KnowledgeBase) -> String {
    kb.export().unwrap().to_json().unwrap()
}

#[test]
fn export_import_export_is_identical_and_idempotent() {
    let (dir, path) = temp_kb();
    let kb = filled_kb(&path);
    let out = dir.path().join("out.json");
    kb.export_to_file(&out, ExistingFile::Refuse).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text, export_text(&kb));

    let copy = dir.path().join("copy.db");
    let mut kb2 = KnowledgeBase::open(&copy).unwrap();
    let report = kb2.import_file(&out).unwrap();
    assert_eq!(
        (report.entities_added, report.sessions_added, report.sessions_skipped),
        (2, 4, 0)
    );
    assert_eq!(export_text(&kb2), text);
    // The same file again adds nothing.
    let again = kb2.import_file(&out).unwrap();
    assert_eq!(
        (again.entities_added, again.sessions_added, again.sessions_skipped),
        (0, 0, 4)
    );
    assert_eq!(export_text(&kb2), text);
    // An existing export is not replaced unless asked.
    let err = kb.export_to_file(&out, ExistingFile::Refuse).unwrap_err();
    assert!(err.to_string().contains("exists"), "{err}");
    kb.export_to_file(&out, ExistingFile::Replace).unwrap();
}

#[test]
fn merge_adds_the_other_file_once() {
    let (dir, path) = temp_kb();
    let mut kb = filled_kb(&path);
    let other_path = dir.path().join("other.db");
    let mut other = KnowledgeBase::open(&other_path).unwrap();
    other
        .learn_session(&session("buoy", 2, 20, FeatureConfig::default()))
        .unwrap();
    other
        .learn_session(&session("kayak", 3, 21, FeatureConfig::default()))
        .unwrap();
    drop(other);
    let r = kb.merge(&other_path).unwrap();
    assert_eq!((r.entities_added, r.sessions_added, r.sessions_skipped), (1, 2, 0));
    assert_eq!(kb.entity("buoy").unwrap().sessions.len(), 4);
    let r = kb.merge(&other_path).unwrap();
    assert_eq!((r.sessions_added, r.sessions_skipped), (0, 2));
    assert!(matches!(kb.merge(&path), Err(StoreError::SameFile { .. })));
    let other_cfg = dir.path().join("time.db");
    let mut t = KnowledgeBase::open(&other_cfg).unwrap();
    let time = FeatureConfig {
        domain: Domain::Time,
        size: None,
        ..FeatureConfig::default()
    };
    t.learn_session(&session("buoy", 2, 30, time)).unwrap();
    drop(t);
    let before = export_text(&kb);
    assert!(matches!(
        kb.merge(&other_cfg),
        Err(StoreError::IncompatibleConfig { .. })
    ));
    assert_eq!(export_text(&kb), before);
}

/// Writes `text` as an import file, imports it into a filled knowledge base and checks that it
/// was rejected with nothing written. Returns the error message.
fn rejected(text: &str) -> String {
    let (dir, path) = temp_kb();
    let mut kb = filled_kb(&path);
    let before = export_text(&kb);
    let file = dir.path().join("in.json");
    std::fs::write(&file, text).unwrap();
    let err = kb.import_file(&file).unwrap_err();
    assert_eq!(export_text(&kb), before, "an import was partly written: {err}");
    err.to_string()
}

/// A valid export of another filled knowledge base (so every session uid is new), with its
/// second entity renamed "kayak", as JSON to be spoiled by the caller.
fn valid_export() -> serde_json::Value {
    let (_dir, path) = temp_kb();
    let mut data = filled_kb(&path).export().unwrap();
    data.entities[1].label = "kayak".into();
    serde_json::to_value(&data).unwrap()
}

#[test]
fn bad_import_files_are_rejected_whole() {
    let good = valid_export().to_string();
    // The good file imports, so each failure below is due to its spoiling.
    {
        let (dir, path) = temp_kb();
        let mut kb = filled_kb(&path);
        let file = dir.path().join("in.json");
        std::fs::write(&file, &good).unwrap();
        assert_eq!(kb.import_file(&file).unwrap().sessions_added, 4);
    }
    let msg = rejected(&good[..good.len() / 2]);
    assert!(msg.contains("not valid JSON") && msg.contains("in.json"), "{msg}");
    assert!(rejected("[1, 2, 3]").contains("JSON"));

    let with = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = valid_export();
        f(&mut v);
        v.to_string()
    };
    let msg = rejected(&with(&|v| v["version"] = 2.into()));
    assert!(msg.contains("\"version\" is 2"), "{msg}");
    assert!(rejected(&with(&|v| v["version"] = "1".into())).contains("version"));
    assert!(rejected(&with(&|v| v["format"] = "something-else".into())).contains("format"));
    assert!(rejected(&with(&|v| {
        v.as_object_mut().unwrap().remove("version");
    }))
    .contains("missing"));

    // JSON has no NaN or infinity: literal tokens and overflowing numbers are both refused.
    let centre = "\"centre\":[";
    let at = good.find(centre).unwrap() + centre.len();
    for token in ["NaN", "Infinity", "-Infinity", "1e999"] {
        let spoilt = format!("{}{token},{}", &good[..at], &good[at..]);
        let msg = rejected(&spoilt);
        assert!(msg.contains("in.json"), "{token}: {msg}");
    }

    let msg = rejected(&with(&|v| {
        v["entities"][1]["sessions"][0]["node"]["centre"]
            .as_array_mut()
            .unwrap()
            .pop();
    }));
    assert!(msg.contains("47 values"), "{msg}");
    let msg = rejected(&with(&|v| {
        v["entities"][1]["sessions"][0]["samples"][2]["features"]
            .as_array_mut()
            .unwrap()
            .push(1.0.into());
    }));
    assert!(msg.contains("sample 2 has 49"), "{msg}");
    let msg = rejected(&with(&|v| {
        v["entities"][1]["sessions"][0]["samples"].as_array_mut().unwrap().pop();
    }));
    assert!(msg.contains("counts 4 samples"), "{msg}");
    let msg = rejected(&with(&|v| {
        v["entities"][1]["sessions"][0]["node"]["sigma"] = (-1.0).into()
    }));
    assert!(msg.contains("sigma"), "{msg}");
    let msg = rejected(&with(&|v| v["entities"][1]["label"] = "buoy".into()));
    assert!(msg.contains("twice"), "{msg}");
    let msg = rejected(&with(&|v| {
        v["entities"][1]["sessions"][0]["features"] = serde_json::json!({"domain": "time", "size": null});
    }));
    assert!(msg.contains("learnt with"), "{msg}");
    // A whole file in another configuration than the knowledge base: refused by the store.
    let msg = rejected(&with(&|v| {
        for e in v["entities"].as_array_mut().unwrap() {
            for s in e["sessions"].as_array_mut().unwrap() {
                s["features"] = serde_json::json!({"domain": "hybrid", "size": {"u": 16, "v": 16}});
            }
        }
    }));
    assert!(msg.contains("16x16") && msg.contains("32x32"), "{msg}");
}

#[test]
fn non_finite_values_built_in_code_are_rejected() {
    let (_dir, path) = temp_kb();
    let mut kb = filled_kb(&path);
    let before = export_text(&kb);
    let mut data = kb.export().unwrap();
    data.entities[0].sessions[0].uid = "new".into();
    data.entities[0].sessions[0].samples[0].sample.features.0[3] = f64::NAN;
    let err = kb.import(&data, Path::new("memory")).unwrap_err();
    assert!(err.to_string().contains("NaN or infinite"), "{err}");
    data.entities[0].sessions[0].samples[0].sample.features.0[3] = 1.0;
    data.entities[0].sessions[0].node.centre.0[0] = f64::INFINITY;
    assert!(kb.import(&data, Path::new("memory")).is_err());
    assert_eq!(export_text(&kb), before);
}

fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64;
    f64::NORMAL | f64::SUBNORMAL | f64::ZERO
}

fn hex_string(len: usize) -> impl Strategy<Value = String> {
    proptest::collection::vec(0u8..16, len).prop_map(|d| d.iter().map(|x| format!("{x:x}")).collect())
}

fn config() -> impl Strategy<Value = FeatureConfig> {
    (
        prop_oneof![Just(Domain::Time), Just(Domain::Frequency), Just(Domain::Hybrid)],
        proptest::option::of((1usize..100, 1usize..100).prop_map(|(u, v)| SampleSize { u, v })),
        prop_oneof![
            Just(Descriptor::Statistics),
            (1usize..4, 0usize..3).prop_map(|(grid, orientations)| Descriptor::Layout { grid, orientations })
        ],
    )
        .prop_map(|(domain, size, descriptor)| FeatureConfig {
            domain,
            size,
            descriptor,
        })
}

fn sample(dim: usize) -> impl Strategy<Value = ExportSample> {
    (
        0i64..4_000_000_000_000,
        "\\PC{0,20}",
        proptest::option::of((0usize..5000, 0usize..5000, 1usize..5000, 1usize..5000)),
        hex_string(64),
        proptest::collection::vec(finite(), dim),
    )
        .prop_map(|(created_unix_ms, source, crop, content_hash, v)| ExportSample {
            created_unix_ms,
            sample: SampleProvenance {
                source,
                crop: crop.map(|(x, y, w, h)| Rect::new(x, y, w, h)),
                content_hash,
                features: FeatureVector(v),
            },
        })
}

fn export_session(config: FeatureConfig) -> impl Strategy<Value = ExportSession> {
    let dim = config.len();
    (
        hex_string(32),
        0i64..4_000_000_000_000,
        "[a-z]{1,8}",
        any::<bool>(),
        proptest::collection::vec(finite(), dim),
        (1e-12f64..1e12, 0.0f64..2.0),
        proptest::collection::vec(sample(dim), 1..4),
    )
        .prop_map(
            move |(uid, created_unix_ms, preset, negative, centre, (sigma, cosine_spread), samples)| ExportSession {
                uid,
                created_unix_ms,
                preset,
                features: config,
                negative,
                node: Node {
                    centre: FeatureVector(centre),
                    sigma,
                    samples: samples.len(),
                    cosine_spread,
                    degenerated: false,
                },
                samples,
            },
        )
}

fn export_data() -> impl Strategy<Value = KbExport> {
    config().prop_flat_map(|cfg| {
        proptest::collection::vec(
            (
                "\\PC{1,12}".prop_filter("a valid label", |l| cogstereo_store::validate_label(l).is_ok()),
                0i64..4_000_000_000_000,
                "\\PC{0,30}",
                proptest::collection::vec(export_session(cfg), 0..3),
            ),
            1..4,
        )
        .prop_map(|entities| {
            let mut seen = std::collections::HashSet::new();
            let mut uids = std::collections::HashSet::new();
            let mut entities: Vec<ExportEntity> = entities
                .into_iter()
                .filter(|e| seen.insert(e.0.clone()))
                .map(|(label, created_unix_ms, notes, sessions)| ExportEntity {
                    label,
                    created_unix_ms,
                    notes,
                    sessions: sessions.into_iter().filter(|s| uids.insert(s.uid.clone())).collect(),
                })
                .collect();
            entities.sort_by(|a, b| a.label.cmp(&b.label));
            KbExport {
                format: EXPORT_FORMAT.into(),
                version: EXPORT_VERSION,
                entities,
            }
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// Export, import, export: the two exports are byte-identical, and equal the data imported.
    #[test]
    fn export_import_export_is_identical(data in export_data()) {
        let dir = tempfile::tempdir().unwrap();
        let mut first = KnowledgeBase::open(&dir.path().join("a.db")).unwrap();
        first.import(&data, Path::new("generated")).unwrap();
        let exported = first.export().unwrap();
        prop_assert_eq!(&exported, &data);
        let text = exported.to_json().unwrap();
        let file = dir.path().join("a.json");
        std::fs::write(&file, &text).unwrap();
        let mut second = KnowledgeBase::open(&dir.path().join("b.db")).unwrap();
        second.import_file(&file).unwrap();
        prop_assert_eq!(second.export().unwrap().to_json().unwrap(), text);
    }
}
