//! Learning, reading and editing through the public API.

mod common;

use cogstereo::features::{Domain, FeatureConfig};
use cogstereo::sampling::SampleSize;
use cogstereo_store::{KnowledgeBase, SessionId, StoreError, SCHEMA_VERSION};
use common::{filled_kb, session, temp_kb};

#[test]
fn sessions_become_cognizers_and_negatives() {
    let (_dir, path) = temp_kb();
    let kb = filled_kb(&path);
    let cognizers = kb.stored_cognizers().unwrap();
    assert_eq!(
        cognizers.iter().map(|c| c.label.as_str()).collect::<Vec<_>>(),
        ["buoy", "placard"]
    );
    assert_eq!(cognizers[0].nodes.len(), 2);
    assert_eq!(cognizers[0].features, FeatureConfig::default());
    // The nodes come back bit for bit, in the order learnt.
    assert_eq!(
        cognizers[0].nodes[0],
        session("buoy", 3, 1, FeatureConfig::default()).node
    );
    assert_eq!(
        cognizers[0].nodes[1],
        session("buoy", 2, 2, FeatureConfig::default()).node
    );
    let negatives = kb.stored_negatives().unwrap();
    assert_eq!(negatives.len(), 1);
    assert_eq!(negatives[0].label, "buoy");
    assert_eq!(negatives[0].nodes[0].samples, 2);
    assert_eq!(kb.schema_version().unwrap(), SCHEMA_VERSION);
}

#[test]
fn entities_keep_provenance() {
    let (_dir, path) = temp_kb();
    let kb = filled_kb(&path);
    let buoy = kb.entity("buoy").unwrap();
    assert_eq!(buoy.sessions.len(), 3);
    assert_eq!(buoy.positive().count(), 2);
    assert_eq!(buoy.negative().count(), 1);
    let learnt = session("buoy", 3, 1, FeatureConfig::default());
    let s = &buoy.sessions[0];
    assert_eq!(s.preset, "default");
    assert_eq!(s.samples.len(), 3);
    for (stored, given) in s.samples.iter().zip(&learnt.samples) {
        assert_eq!(stored.source, given.source);
        assert_eq!(stored.crop, given.crop);
        assert_eq!(stored.content_hash, given.content_hash);
        assert_eq!(stored.created, s.created);
    }
    assert_eq!(s.uid.len(), 32);
    assert!(matches!(kb.entity("kayak"), Err(StoreError::UnknownLabel { .. })));
    assert_eq!(kb.entities().unwrap().len(), 2);
}

#[test]
fn an_incompatible_configuration_is_refused_naming_both() {
    let (_dir, path) = temp_kb();
    let mut kb = filled_kb(&path);
    let other = FeatureConfig {
        domain: Domain::Time,
        size: Some(SampleSize::square(16)),
        ..FeatureConfig::default()
    };
    let err = kb.learn_session(&session("kayak", 2, 9, other)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, StoreError::IncompatibleConfig { .. }), "{msg}");
    let (kb_cfg, given) = (FeatureConfig::default().to_string(), other.to_string());
    assert!(
        msg.contains(&kb_cfg) && msg.contains(&given) && kb_cfg != given,
        "{msg}"
    );
    assert!(kb.check_features(&other).is_err());
    assert!(kb.check_features(&FeatureConfig::default()).is_ok());
    assert!(kb.entity("kayak").is_err(), "nothing was written");
}

#[test]
fn invalid_sessions_write_nothing() {
    let (_dir, path) = temp_kb();
    let mut kb = KnowledgeBase::open(&path).unwrap();
    let cfg = FeatureConfig::default();
    let mut s = session("buoy", 3, 1, cfg);
    s.samples[1].features.0[5] = f64::INFINITY;
    assert!(matches!(kb.learn_session(&s), Err(StoreError::InvalidSession { .. })));
    let mut s = session("buoy", 3, 1, cfg);
    s.samples.pop();
    assert!(kb.learn_session(&s).is_err(), "sample count differs from the node's");
    let mut s = session("buoy", 3, 1, cfg);
    s.samples[0].content_hash = "abc".into();
    assert!(kb.learn_session(&s).is_err());
    let mut s = session("buoy", 3, 1, cfg);
    s.label = " buoy".into();
    assert!(matches!(kb.learn_session(&s), Err(StoreError::InvalidLabel { .. })));
    assert!(kb.entities().unwrap().is_empty());
}

#[test]
fn forget_rename_and_notes() {
    let (_dir, path) = temp_kb();
    let mut kb = filled_kb(&path);
    let buoy = kb.entity("buoy").unwrap();
    let first = buoy.sessions[0].id;
    let gone = kb.forget_session(first).unwrap();
    assert_eq!(gone.label, "buoy");
    assert!(!gone.entity_removed);
    assert_eq!(kb.entity("buoy").unwrap().sessions.len(), 2);
    assert!(matches!(
        kb.forget_session(first),
        Err(StoreError::UnknownSession { .. })
    ));
    assert!(matches!(
        kb.forget_session(SessionId(999)),
        Err(StoreError::UnknownSession { .. })
    ));

    // Undoing the only session of an entity removes the entity too.
    let only = kb.entity("placard").unwrap().sessions[0].id;
    assert!(kb.forget_session(only).unwrap().entity_removed);
    assert!(kb.entity("placard").is_err());

    kb.set_notes("buoy", "red, cylindrical").unwrap();
    kb.rename("buoy", "red buoy").unwrap();
    assert_eq!(kb.entity("red buoy").unwrap().notes, "red, cylindrical");
    assert!(matches!(kb.rename("buoy", "x"), Err(StoreError::UnknownLabel { .. })));
    kb.learn_session(&session("kayak", 2, 7, FeatureConfig::default()))
        .unwrap();
    assert!(matches!(
        kb.rename("kayak", "red buoy"),
        Err(StoreError::LabelExists { .. })
    ));
    assert!(matches!(kb.rename("kayak", ""), Err(StoreError::InvalidLabel { .. })));

    assert_eq!(kb.forget("red buoy").unwrap(), 2);
    assert!(matches!(kb.forget("red buoy"), Err(StoreError::UnknownLabel { .. })));
    let stats = kb.stats().unwrap();
    assert_eq!((stats.entities, stats.sessions, stats.samples), (1, 1, 2));
    // Cascades leave no orphan rows.
    assert_eq!(kb.export().unwrap().entities.len(), 1);
}

#[test]
fn stats_count_everything() {
    let (_dir, path) = temp_kb();
    let kb = filled_kb(&path);
    let s = kb.stats().unwrap();
    assert_eq!(s.schema_version, SCHEMA_VERSION);
    assert_eq!((s.entities, s.sessions, s.negative_sessions, s.samples), (2, 4, 1, 11));
    assert_eq!(s.features, Some(FeatureConfig::default()));
    assert_eq!(s.dimension, Some(48));
    assert_eq!(s.presets, ["default"]);
    assert!(s.file_bytes > 0);
    assert!(s.first_learnt <= s.last_learnt);
    let empty = temp_kb();
    let e = KnowledgeBase::open(&empty.1).unwrap().stats().unwrap();
    assert_eq!((e.entities, e.features, e.dimension), (0, None, None));
}

#[test]
fn a_read_only_knowledge_base_recognises_but_refuses_writes() {
    let (_dir, path) = temp_kb();
    drop(filled_kb(&path));
    let mut kb = KnowledgeBase::open_read_only(&path).unwrap();
    assert!(kb.is_read_only());
    assert_eq!(kb.stored_cognizers().unwrap().len(), 2);
    let err = kb
        .learn_session(&session("kayak", 2, 5, FeatureConfig::default()))
        .unwrap_err();
    assert!(matches!(err, StoreError::ReadOnly { .. }), "{err}");
    assert!(kb.forget("buoy").is_err());
    assert!(kb.rename("buoy", "b").is_err());
    assert!(matches!(
        KnowledgeBase::open_read_only(&path.with_file_name("missing.db")),
        Err(StoreError::NotFound { .. })
    ));
}

#[test]
fn two_writers_in_threads_both_succeed() {
    let (_dir, path) = temp_kb();
    drop(KnowledgeBase::open(&path).unwrap());
    const PER_WRITER: u64 = 15;
    let writers: Vec<_> = ["left", "right"]
        .into_iter()
        .map(|label| {
            let path = path.clone();
            std::thread::spawn(move || {
                let mut kb = KnowledgeBase::open(&path).unwrap();
                for seed in 0..PER_WRITER {
                    kb.learn_session(&session(label, 3, seed, FeatureConfig::default()))
                        .unwrap();
                }
            })
        })
        .collect();
    for w in writers {
        w.join().unwrap();
    }
    let kb = KnowledgeBase::open_read_only(&path).unwrap();
    for c in kb.stored_cognizers().unwrap() {
        assert_eq!(c.nodes.len() as u64, PER_WRITER, "{}", c.label);
    }
}
