//! A database of the previous schema version (v1) opens, migrates and keeps its data.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use cogstereo::features::FeatureConfig;
use cogstereo_store::{KnowledgeBase, StoreError, SCHEMA_VERSION};
use common::{session, snapshot, temp_kb};
use rusqlite::params;
use std::path::Path;

/// The v1 schema exactly as that version wrote it: a frozen copy, not the current code's.
const V1_SCHEMA: &str = "
CREATE TABLE entities (id INTEGER PRIMARY KEY, label TEXT NOT NULL UNIQUE,
    created_ms INTEGER NOT NULL, notes TEXT NOT NULL DEFAULT '');
CREATE TABLE sessions (id INTEGER PRIMARY KEY,
    entity_id INTEGER NOT NULL REFERENCES entities(id) ON DELETE CASCADE, created_ms INTEGER NOT NULL);
CREATE INDEX sessions_entity ON sessions(entity_id);
CREATE TABLE nodes (session_id INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
    preset TEXT NOT NULL, features TEXT NOT NULL, dim INTEGER NOT NULL, centre BLOB NOT NULL,
    sigma REAL NOT NULL, sample_count INTEGER NOT NULL, cosine_spread REAL NOT NULL);
CREATE TABLE samples (id INTEGER PRIMARY KEY,
    session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, ordinal INTEGER NOT NULL,
    source TEXT NOT NULL, crop_x INTEGER, crop_y INTEGER, crop_w INTEGER, crop_h INTEGER,
    content_hash TEXT NOT NULL, created_ms INTEGER NOT NULL, features BLOB NOT NULL,
    UNIQUE (session_id, ordinal));
PRAGMA user_version = 1;
";

const V1_CREATED_MS: i64 = 1_700_000_000_000;

fn blob(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Writes a v1 knowledge base (rollback journal, as v1 left it) with one session of "buoy".
fn write_v1(path: &Path) {
    let s = session("buoy", 2, 11, FeatureConfig::default());
    let c = rusqlite::Connection::open(path).unwrap();
    c.execute_batch(V1_SCHEMA).unwrap();
    c.execute(
        "INSERT INTO entities (id, label, created_ms, notes) VALUES (1, 'buoy', ?1, 'from v1')",
        [V1_CREATED_MS],
    )
    .unwrap();
    c.execute(
        "INSERT INTO sessions (id, entity_id, created_ms) VALUES (1, 1, ?1)",
        [V1_CREATED_MS],
    )
    .unwrap();
    c.execute(
        "INSERT INTO nodes VALUES (1, 'paper', ?1, 48, ?2, ?3, 2, ?4)",
        params![
            serde_json::to_string(&s.features).unwrap(),
            blob(&s.node.centre.0),
            s.node.sigma,
            s.node.cosine_spread
        ],
    )
    .unwrap();
    for (j, p) in s.samples.iter().enumerate() {
        c.execute(
            "INSERT INTO samples (session_id, ordinal, source, crop_x, crop_y, crop_w, crop_h, content_hash, created_ms, features)
             VALUES (1, ?1, ?2, NULL, NULL, NULL, NULL, ?3, ?4, ?5)",
            params![j as i64, p.source, p.content_hash, V1_CREATED_MS, blob(&p.features.0)],
        )
        .unwrap();
    }
}

#[test]
fn a_v1_database_migrates_and_keeps_its_data() {
    let (_dir, path) = temp_kb();
    write_v1(&path);
    let before = snapshot(path.parent().unwrap());
    let err = KnowledgeBase::open_read_only(&path).err().unwrap();
    assert!(matches!(err, StoreError::NeedsMigration { found: 1, .. }), "{err}");
    assert_eq!(snapshot(path.parent().unwrap()), before, "a read-only open wrote");

    let mut kb = KnowledgeBase::open(&path).unwrap();
    assert_eq!(kb.schema_version().unwrap(), SCHEMA_VERSION);
    let learnt = session("buoy", 2, 11, FeatureConfig::default());
    let cognizers = kb.stored_cognizers().unwrap();
    assert_eq!(cognizers.len(), 1);
    assert_eq!(cognizers[0].nodes, std::slice::from_ref(&learnt.node));
    assert!(kb.stored_negatives().unwrap().is_empty());
    let buoy = kb.entity("buoy").unwrap();
    assert_eq!(buoy.notes, "from v1");
    assert_eq!(buoy.created.unix_ms(), V1_CREATED_MS);
    let s = &buoy.sessions[0];
    assert_eq!((s.preset.as_str(), s.negative, s.uid.len()), ("paper", false, 32));
    assert_eq!(s.samples.len(), 2);
    assert_eq!(s.samples[1].source, learnt.samples[1].source);
    assert_eq!(
        kb.export().unwrap().entities[0].sessions[0].samples[1].sample.features,
        learnt.samples[1].features
    );

    // The migrated file takes new sessions, and reopening finds nothing to migrate.
    kb.learn_session(&session("buoy", 3, 12, FeatureConfig::default()))
        .unwrap();
    drop(kb);
    let kb = KnowledgeBase::open_read_only(&path).unwrap();
    assert_eq!(kb.stored_cognizers().unwrap()[0].nodes.len(), 2);
}

#[test]
fn two_copies_of_a_v1_file_migrate_to_the_same_uids() {
    // The uid of a migrated session is derived from its content, so merging two separately
    // migrated copies of one old file does not duplicate it.
    let (_a, a) = temp_kb();
    let (_b, b) = temp_kb();
    write_v1(&a);
    write_v1(&b);
    let mut kb_a = KnowledgeBase::open(&a).unwrap();
    drop(KnowledgeBase::open(&b).unwrap());
    let report = kb_a.merge(&b).unwrap();
    assert_eq!((report.sessions_added, report.sessions_skipped), (0, 1));
}
