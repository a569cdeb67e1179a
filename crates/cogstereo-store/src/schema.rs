//! The schema and its migrations. The version lives in `PRAGMA user_version`; a database of any
//! older version is migrated in one transaction when opened for writing.
//!
//! History:
//! - **v1**: entities, sessions, nodes (with preset and feature configuration), samples with
//!   provenance and vectors.
//! - **v2**: counter-example sessions (`sessions.negative`), a stable session id that survives
//!   export and merge (`sessions.uid`), and `nodes.extra` for node fields without a column.

use crate::model::hex;
use rusqlite::{params, Transaction};
use sha2::{Digest, Sha256};

/// The version this build writes.
pub const SCHEMA_VERSION: i64 = 2;

/// The tables every version has; a database holding none of them and `user_version` 0 is new.
pub(crate) const KB_TABLES: [&str; 4] = ["entities", "sessions", "nodes", "samples"];

/// One step: brings a database at version `to - 1` to version `to`.
struct Migration {
    to: i64,
    apply: fn(&Transaction) -> rusqlite::Result<()>,
}

const MIGRATIONS: [Migration; 2] = [
    Migration {
        to: 1,
        apply: create_v1,
    },
    Migration { to: 2, apply: v1_to_v2 },
];

/// Applies every migration above `from`, then records [`SCHEMA_VERSION`]. A new database is made
/// by the same steps, so the migration path is the one every database takes.
pub(crate) fn migrate(tx: &Transaction, from: i64) -> rusqlite::Result<()> {
    for m in MIGRATIONS.iter().filter(|m| m.to > from) {
        (m.apply)(tx)?;
    }
    tx.pragma_update(None, "user_version", SCHEMA_VERSION)
}

fn create_v1(tx: &Transaction) -> rusqlite::Result<()> {
    tx.execute_batch(
        "CREATE TABLE entities (
             id         INTEGER PRIMARY KEY,
             label      TEXT NOT NULL UNIQUE,
             created_ms INTEGER NOT NULL,
             notes      TEXT NOT NULL DEFAULT ''
         );
         CREATE TABLE sessions (
             id         INTEGER PRIMARY KEY,
             entity_id  INTEGER NOT NULL REFERENCES entities(id) ON DELETE CASCADE,
             created_ms INTEGER NOT NULL
         );
         CREATE INDEX sessions_entity ON sessions(entity_id);
         CREATE TABLE nodes (
             session_id    INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
             preset        TEXT NOT NULL,
             features      TEXT NOT NULL,
             dim           INTEGER NOT NULL,
             centre        BLOB NOT NULL,
             sigma         REAL NOT NULL,
             sample_count  INTEGER NOT NULL,
             cosine_spread REAL NOT NULL
         );
         CREATE TABLE samples (
             id           INTEGER PRIMARY KEY,
             session_id   INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
             ordinal      INTEGER NOT NULL,
             source       TEXT NOT NULL,
             crop_x       INTEGER,
             crop_y       INTEGER,
             crop_w       INTEGER,
             crop_h       INTEGER,
             content_hash TEXT NOT NULL,
             created_ms   INTEGER NOT NULL,
             features     BLOB NOT NULL,
             UNIQUE (session_id, ordinal)
         );",
    )
}

fn v1_to_v2(tx: &Transaction) -> rusqlite::Result<()> {
    tx.execute_batch(
        "ALTER TABLE sessions ADD COLUMN negative INTEGER NOT NULL DEFAULT 0 CHECK (negative IN (0, 1));
         ALTER TABLE sessions ADD COLUMN uid TEXT;
         ALTER TABLE nodes ADD COLUMN extra TEXT NOT NULL DEFAULT '{}';",
    )?;
    // Derive the uid of an old session from its content, so that two copies of one v1 file,
    // migrated apart, still merge without duplicates.
    let old: Vec<(i64, String, i64, Vec<u8>)> = tx
        .prepare(
            "SELECT s.id, e.label, s.created_ms, n.centre
             FROM sessions s JOIN entities e ON e.id = s.entity_id
             LEFT JOIN nodes n ON n.session_id = s.id",
        )?
        .query_map([], |r| {
            Ok((
                r.get(0)?,
                r.get(1)?,
                r.get(2)?,
                r.get::<_, Option<Vec<u8>>>(3)?.unwrap_or_default(),
            ))
        })?
        .collect::<rusqlite::Result<_>>()?;
    let mut set = tx.prepare("UPDATE sessions SET uid = ?1 WHERE id = ?2")?;
    for (id, label, created, centre) in old {
        set.execute(params![session_uid(&label, created, &[&centre]), id])?;
    }
    tx.execute_batch("CREATE UNIQUE INDEX sessions_uid ON sessions(uid);")
}

/// Hex digits of a session uid (128 bits of a SHA-256).
const UID_HEX_LEN: usize = 32;

/// A session uid: a digest of what identifies the session, cut to [`UID_HEX_LEN`] digits.
pub(crate) fn session_uid(label: &str, created_ms: i64, parts: &[&[u8]]) -> String {
    let mut h = Sha256::new();
    h.update(label.as_bytes());
    h.update([0]);
    h.update(created_ms.to_le_bytes());
    for p in parts {
        h.update(p);
    }
    let mut s = hex(&h.finalize());
    s.truncate(UID_HEX_LEN);
    s
}
