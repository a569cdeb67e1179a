//! [`KnowledgeBase`]: opening, learning, reading and editing.

use crate::error::{sql_err, StoreError, BUSY_TIMEOUT_MS};
use crate::file::{self, FileState};
use crate::model::{
    validate_label, validate_session, EntityInfo, NewSession, SampleProvenance, SessionId, SessionInfo, Stats,
    StoredSample, Timestamp,
};
use crate::rows::{crop_from_columns, crop_to_columns, vector_to_blob, NodeRow};
use crate::schema::{self, KB_TABLES, SCHEMA_VERSION};
use cogstereo::cognition::{Cognizer, Node};
use cogstereo::features::FeatureConfig;
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, Row, Transaction, TransactionBehavior};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Pause between two tries of the switch to WAL mode while another process holds the file.
const WAL_RETRY_MS: u64 = 10;

/// A knowledge base file: the learnt entities, their sessions, nodes and samples.
///
/// Durability: the file is in WAL mode with `synchronous = FULL`, and every change (a learn, an
/// import, a forget...) is one transaction, so a process killed at any point leaves either the
/// whole change or none of it. Writers wait up to [`BUSY_TIMEOUT_MS`] for each other.
pub struct KnowledgeBase {
    conn: Connection,
    path: PathBuf,
    read_only: bool,
}

/// What [`KnowledgeBase::forget_session`] removed.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ForgottenSession {
    pub id: SessionId,
    pub label: String,
    /// The entity had no other session and went with it.
    pub entity_removed: bool,
}

/// A session to insert, from a learn or an import.
pub(crate) struct SessionRecord<'a> {
    pub label: &'a str,
    /// Used only when the entity is new.
    pub entity_created: Timestamp,
    /// Used only when the entity is new.
    pub entity_notes: &'a str,
    pub uid: &'a str,
    pub created: Timestamp,
    pub preset: &'a str,
    pub features: &'a FeatureConfig,
    pub negative: bool,
    pub node: &'a Node,
    pub samples: Vec<(&'a SampleProvenance, Timestamp)>,
}

/// Makes session uids of one process distinct even when learnt in the same millisecond.
static UID_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The columns of a session and its node, in the order [`session_from_row`] reads them.
const SESSION_COLUMNS: &str = "s.id, s.uid, s.created_ms, s.negative, n.preset, n.features, \
     n.dim, n.centre, n.sigma, n.sample_count, n.cosine_spread, n.extra";

impl KnowledgeBase {
    /// Opens the knowledge base at `path` for reading and writing, creating it if missing and
    /// migrating an older schema. A damaged file, a file that is not SQLite or not a knowledge
    /// base, a directory or a permission problem is an error, and the file is left untouched:
    /// those checks all run before anything is written.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let state = file::inspect(path, true)?;
        if state == FileState::Missing {
            file::check_parent(path)?;
        }
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags).map_err(|e| StoreError::sqlite(path, "open", e))?;
        let mut kb = Self::configure(conn, path, false)?;
        if state == FileState::Sqlite {
            kb.check_integrity()?;
            kb.check_identity()?;
        }
        // SQLite answers BUSY at once (no busy handler) when another process holds the new file
        // while it switches journal mode: retry for as long as the busy timeout.
        let started = std::time::Instant::now();
        let mode: String = loop {
            match kb
                .conn
                .pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get(0))
            {
                Err(rusqlite::Error::SqliteFailure(e, _))
                    if e.code == rusqlite::ErrorCode::DatabaseBusy
                        && started.elapsed() < Duration::from_millis(BUSY_TIMEOUT_MS) =>
                {
                    std::thread::sleep(Duration::from_millis(WAL_RETRY_MS));
                }
                other => break other.map_err(kb.err("switch to WAL mode"))?,
            }
        };
        if !mode.eq_ignore_ascii_case("wal") {
            return Err(StoreError::Sqlite {
                path: kb.path.clone(),
                operation: "switch to WAL mode",
                error: rusqlite::Error::InvalidParameterName(format!("journal mode stayed {mode}")),
            });
        }
        kb.conn
            .pragma_update(None, "synchronous", "FULL")
            .map_err(kb.err("set synchronous mode"))?;
        kb.migrate()?;
        Ok(kb)
    }

    /// Opens an existing knowledge base for reading only, e.g. to recognise from a file on
    /// read-only media. It never writes, so it cannot migrate an older schema.
    pub fn open_read_only(path: &Path) -> Result<Self, StoreError> {
        match file::inspect(path, false)? {
            FileState::Missing => {
                return Err(StoreError::NotFound {
                    path: path.to_path_buf(),
                })
            }
            FileState::Empty => {
                return Err(StoreError::NotAKnowledgeBase {
                    path: path.to_path_buf(),
                    reason: "the file is empty".into(),
                })
            }
            FileState::Sqlite => {}
        }
        let conn = if file::is_writable(path) {
            // A writable file is read through a query-only read-write connection: unlike a
            // read-only one, it removes the `-wal` and `-shm` files on close, so that reading
            // leaves the folder as it was.
            let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
            let conn = Connection::open_with_flags(path, flags).map_err(|e| StoreError::sqlite(path, "open", e))?;
            conn.pragma_update(None, "query_only", true)
                .map_err(|e| StoreError::sqlite(path, "open read-only", e))?;
            conn
        } else {
            open_read_only_connection(path)?
        };
        let kb = Self::configure(conn, path, true)?;
        let version = kb.check_identity()?;
        if version < SCHEMA_VERSION {
            return Err(if version == 0 {
                StoreError::NotAKnowledgeBase {
                    path: kb.path.clone(),
                    reason: "it has no tables yet".into(),
                }
            } else {
                StoreError::NeedsMigration {
                    path: kb.path.clone(),
                    found: version,
                    current: SCHEMA_VERSION,
                }
            });
        }
        Ok(kb)
    }

    fn configure(conn: Connection, path: &Path, read_only: bool) -> Result<Self, StoreError> {
        let kb = Self {
            conn,
            path: path.to_path_buf(),
            read_only,
        };
        kb.conn
            .busy_timeout(Duration::from_millis(BUSY_TIMEOUT_MS))
            .map_err(kb.err("set the busy timeout"))?;
        kb.conn
            .pragma_update(None, "foreign_keys", true)
            .map_err(kb.err("enable foreign keys"))?;
        Ok(kb)
    }

    /// The file this knowledge base lives in.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether this knowledge base was opened with [`KnowledgeBase::open_read_only`].
    pub fn is_read_only(&self) -> bool {
        self.read_only
    }

    /// Maps a SQLite error during `operation` to a [`StoreError`] naming this file.
    pub(crate) fn err(&self, operation: &'static str) -> impl Fn(rusqlite::Error) -> StoreError + '_ {
        sql_err(&self.path, operation)
    }

    fn corrupt(&self, reason: String) -> StoreError {
        StoreError::Corrupt {
            path: self.path.clone(),
            reason,
        }
    }

    /// SQLite's `quick_check`: finds damaged pages before anything is written.
    fn check_integrity(&self) -> Result<(), StoreError> {
        let problems: Vec<String> = self
            .conn
            .prepare("PRAGMA quick_check")
            .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
            .map_err(self.err("check the file's integrity"))?;
        match problems.as_slice() {
            [ok] if ok == "ok" => Ok(()),
            _ => Err(self.corrupt(problems.join("; "))),
        }
    }

    /// The schema version, checking that the file is a knowledge base this build understands.
    fn check_identity(&self) -> Result<i64, StoreError> {
        let version = self.schema_version()?;
        let tables: Vec<String> = self
            .conn
            .prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'")
            .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
            .map_err(self.err("read the schema"))?;
        let not_kb = |reason: String| StoreError::NotAKnowledgeBase {
            path: self.path.clone(),
            reason,
        };
        if version > SCHEMA_VERSION {
            return Err(StoreError::TooNew {
                path: self.path.clone(),
                found: version,
                supported: SCHEMA_VERSION,
            });
        }
        if version == 0 && !tables.is_empty() {
            return Err(not_kb(format!(
                "it has tables ({}) but no schema version",
                tables.join(", ")
            )));
        }
        if version > 0 {
            if let Some(missing) = KB_TABLES.iter().find(|t| !tables.iter().any(|n| n == *t)) {
                return Err(not_kb(format!("schema version {version} but no table '{missing}'")));
            }
        }
        Ok(version)
    }

    /// The schema version in `PRAGMA user_version`.
    pub fn schema_version(&self) -> Result<i64, StoreError> {
        self.conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(self.err("read the schema version"))
    }

    /// Brings the schema to [`SCHEMA_VERSION`] in one transaction; a concurrent opener waits and
    /// then finds nothing left to do.
    fn migrate(&mut self) -> Result<(), StoreError> {
        if self.schema_version()? == SCHEMA_VERSION {
            return Ok(());
        }
        let (tx, path) = self.write_transaction("migrate the schema")?;
        let version: i64 = tx
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(sql_err(path, "read the schema version"))?;
        if version < SCHEMA_VERSION {
            schema::migrate(&tx, version).map_err(sql_err(path, "migrate the schema"))?;
        }
        tx.commit().map_err(sql_err(path, "commit the migration"))
    }

    pub(crate) fn require_writable(&self, operation: &'static str) -> Result<(), StoreError> {
        if self.read_only {
            return Err(StoreError::ReadOnly {
                path: self.path.clone(),
                operation,
            });
        }
        Ok(())
    }

    /// The feature configuration the knowledge base was learnt with; `None` while it is empty.
    pub fn feature_config(&self) -> Result<Option<FeatureConfig>, StoreError> {
        kb_feature_config(&self.conn, &self.path)
    }

    /// Errors, naming both, unless `config` is the knowledge base's configuration (an empty
    /// knowledge base accepts any).
    pub fn check_features(&self, config: &FeatureConfig) -> Result<(), StoreError> {
        check_features(&self.conn, &self.path, config)
    }

    /// Learns one training session in one transaction and returns its id.
    pub fn learn_session(&mut self, session: &NewSession) -> Result<SessionId, StoreError> {
        self.learn_session_observed(session, &mut |_| {})
    }

    /// [`KnowledgeBase::learn_session`], calling `observer(j)` inside the transaction after
    /// sample j is written: a progress hook, and the place where the crash tests pause a learn.
    pub fn learn_session_observed(
        &mut self,
        session: &NewSession,
        observer: &mut dyn FnMut(usize),
    ) -> Result<SessionId, StoreError> {
        let ids = self.learn_sessions_observed(std::slice::from_ref(session), observer)?;
        ids.into_iter().next().ok_or_else(|| StoreError::InvalidSession {
            label: session.label.clone(),
            reason: "the session was not stored".into(),
        })
    }

    /// Learns many sessions in one transaction: all are stored, or none (an annotation file's
    /// every box and its mined counter-examples). Returns their ids in order; `observer(j)` is
    /// called after sample j of each session is written.
    pub fn learn_sessions_observed(
        &mut self,
        sessions: &[NewSession],
        observer: &mut dyn FnMut(usize),
    ) -> Result<Vec<SessionId>, StoreError> {
        self.require_writable("learn")?;
        for session in sessions {
            validate_session(
                &session.label,
                &session.features,
                &session.node,
                session.samples.iter().map(|p| (&p.features, p.content_hash.as_str())),
            )?;
        }
        let created = Timestamp::now();
        let uids: Vec<String> = sessions.iter().map(|s| new_uid(s, created)).collect();
        let (tx, path) = self.write_transaction("learn")?;
        let mut ids = Vec::with_capacity(sessions.len());
        for (session, uid) in sessions.iter().zip(&uids) {
            let record = SessionRecord {
                label: &session.label,
                entity_created: created,
                entity_notes: "",
                uid,
                created,
                preset: &session.preset,
                features: &session.features,
                negative: session.negative,
                node: &session.node,
                samples: session.samples.iter().map(|p| (p, created)).collect(),
            };
            let id = insert_session(&tx, path, &record, observer)?.ok_or_else(|| StoreError::InvalidSession {
                label: session.label.clone(),
                reason: format!("a session with uid {uid} is already stored"),
            })?;
            ids.push(id);
        }
        tx.commit().map_err(sql_err(path, "commit the session"))?;
        Ok(ids)
    }

    /// One cognizer per label from the positive sessions as stored (one node per session), labels
    /// in order, nodes in the order learnt. To recognise, use [`KnowledgeBase::cognizers`].
    pub fn stored_cognizers(&self) -> Result<Vec<Cognizer>, StoreError> {
        self.load_cognizers(false)
    }

    /// One cognizer per label from the counter-example sessions ("not this label").
    pub fn stored_negatives(&self) -> Result<Vec<Cognizer>, StoreError> {
        self.load_cognizers(true)
    }

    fn load_cognizers(&self, negative: bool) -> Result<Vec<Cognizer>, StoreError> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT e.label, n.features, n.dim, n.centre, n.sigma, n.sample_count, n.cosine_spread, n.extra
                 FROM nodes n JOIN sessions s ON s.id = n.session_id JOIN entities e ON e.id = s.entity_id
                 WHERE s.negative = ?1 ORDER BY s.id",
            )
            .map_err(self.err("read the nodes"))?;
        let mut rows = stmt.query([negative]).map_err(self.err("read the nodes"))?;
        // Sessions in id order (a scan, no sort in SQLite: sorting the rows with their blobs by
        // label cost 3x the whole load); grouped by label here.
        let mut out: Vec<Cognizer> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut config: Option<(String, FeatureConfig)> = None;
        while let Some(row) = rows.next().map_err(self.err("read the nodes"))? {
            let read = |e| StoreError::sqlite(&self.path, "read the nodes", e);
            let label = row.get_ref(0).and_then(|v| Ok(v.as_str()?)).map_err(read)?;
            let features_json = row.get_ref(1).and_then(|v| Ok(v.as_str()?)).map_err(read)?;
            let features = match &config {
                Some((json, cfg)) if json == features_json => *cfg,
                _ => {
                    let cfg = parse_config(&self.path, features_json)?;
                    if let Some((_, first)) = &config {
                        if *first != cfg {
                            return Err(incompatible(&self.path, first, &cfg));
                        }
                    }
                    config = Some((features_json.to_string(), cfg));
                    cfg
                }
            };
            let node = node_from_row(row, 2)
                .map_err(read)?
                .into_node()
                .map_err(|r| self.corrupt(format!("a node of '{label}' is unreadable: {r}")))?;
            match index.get(label) {
                Some(&i) => out[i].nodes.push(node),
                None => {
                    index.insert(label.to_string(), out.len());
                    let mut c = Cognizer::new(label, features);
                    c.nodes.push(node);
                    out.push(c);
                }
            }
        }
        out.sort_by(|a, b| a.label.cmp(&b.label));
        Ok(out)
    }

    /// Every entity with its sessions, nodes and samples' provenance (without their vectors),
    /// labels in order, sessions in the order learnt.
    pub fn entities(&self) -> Result<Vec<EntityInfo>, StoreError> {
        self.load_entities(None)
    }

    /// One entity, as in [`KnowledgeBase::entities`].
    pub fn entity(&self, label: &str) -> Result<EntityInfo, StoreError> {
        self.load_entities(Some(label))?
            .pop()
            .ok_or_else(|| self.unknown_label(label))
    }

    fn unknown_label(&self, label: &str) -> StoreError {
        StoreError::UnknownLabel {
            path: self.path.clone(),
            label: label.to_string(),
        }
    }

    fn load_entities(&self, label: Option<&str>) -> Result<Vec<EntityInfo>, StoreError> {
        let read = self.err("read the entities");
        let sql = format!(
            "SELECT e.label, e.created_ms, e.notes, {SESSION_COLUMNS}
             FROM entities e LEFT JOIN sessions s ON s.entity_id = e.id
             LEFT JOIN nodes n ON n.session_id = s.id
             WHERE ?1 IS NULL OR e.label = ?1 ORDER BY e.label, s.id"
        );
        let mut stmt = self.conn.prepare_cached(&sql).map_err(&read)?;
        let mut rows = stmt.query([label]).map_err(&read)?;
        let mut out: Vec<EntityInfo> = Vec::new();
        let mut where_is: HashMap<i64, (usize, usize)> = HashMap::new();
        while let Some(row) = rows.next().map_err(&read)? {
            let label: String = row.get(0).map_err(&read)?;
            if out.last().map(|e| &e.label) != Some(&label) {
                out.push(EntityInfo {
                    label,
                    created: Timestamp(row.get(1).map_err(&read)?),
                    notes: row.get(2).map_err(&read)?,
                    sessions: Vec::new(),
                });
            }
            if row.get_ref(3).map_err(&read)?.data_type() == rusqlite::types::Type::Null {
                continue; // an entity without sessions
            }
            let session = session_from_row(&self.path, row, 3)?;
            let e = out.len() - 1;
            where_is.insert(session.id.0, (e, out[e].sessions.len()));
            out[e].sessions.push(session);
        }
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT sm.session_id, sm.source, sm.crop_x, sm.crop_y, sm.crop_w, sm.crop_h,
                        sm.content_hash, sm.created_ms
                 FROM samples sm JOIN sessions s ON s.id = sm.session_id JOIN entities e ON e.id = s.entity_id
                 WHERE ?1 IS NULL OR e.label = ?1 ORDER BY sm.session_id, sm.ordinal",
            )
            .map_err(&read)?;
        let mut rows = stmt.query([label]).map_err(&read)?;
        while let Some(row) = rows.next().map_err(&read)? {
            let sid: i64 = row.get(0).map_err(&read)?;
            let crop = crop_from_columns([
                row.get(2).map_err(&read)?,
                row.get(3).map_err(&read)?,
                row.get(4).map_err(&read)?,
                row.get(5).map_err(&read)?,
            ])
            .map_err(|r| self.corrupt(format!("a sample of session {sid}: {r}")))?;
            let sample = StoredSample {
                source: row.get(1).map_err(&read)?,
                crop,
                content_hash: row.get(6).map_err(&read)?,
                created: Timestamp(row.get(7).map_err(&read)?),
            };
            if let Some(&(e, s)) = where_is.get(&sid) {
                out[e].sessions[s].samples.push(sample);
            }
        }
        Ok(out)
    }

    /// Forgets an entity and all its sessions; returns how many sessions went.
    pub fn forget(&mut self, label: &str) -> Result<usize, StoreError> {
        let (tx, path) = self.write_transaction("forget an entity")?;
        let sessions: i64 = tx
            .query_row(
                "SELECT count(s.id) FROM entities e LEFT JOIN sessions s ON s.entity_id = e.id WHERE e.label = ?1",
                [label],
                |r| r.get(0),
            )
            .map_err(sql_err(path, "count the sessions"))?;
        let removed = tx
            .execute("DELETE FROM entities WHERE label = ?1", [label])
            .map_err(sql_err(path, "forget an entity"))?;
        if removed == 0 {
            return Err(StoreError::UnknownLabel {
                path: path.to_path_buf(),
                label: label.to_string(),
            });
        }
        tx.commit().map_err(sql_err(path, "commit the forget"))?;
        Ok(usize::try_from(sessions).unwrap_or(0))
    }

    /// Forgets one session (the undo of a bad learn). An entity left without sessions goes too,
    /// so that undoing an entity's first learn leaves the knowledge base as it was before.
    pub fn forget_session(&mut self, id: SessionId) -> Result<ForgottenSession, StoreError> {
        let (tx, path) = self.write_transaction("forget a session")?;
        let Some((entity_id, label)) = tx
            .query_row(
                "SELECT e.id, e.label FROM sessions s JOIN entities e ON e.id = s.entity_id WHERE s.id = ?1",
                [id.0],
                |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)),
            )
            .optional()
            .map_err(sql_err(path, "find the session"))?
        else {
            return Err(StoreError::UnknownSession {
                path: path.to_path_buf(),
                id,
            });
        };
        tx.execute("DELETE FROM sessions WHERE id = ?1", [id.0])
            .map_err(sql_err(path, "forget a session"))?;
        let entity_removed = tx
            .execute(
                "DELETE FROM entities WHERE id = ?1 AND NOT EXISTS (SELECT 1 FROM sessions WHERE entity_id = ?1)",
                [entity_id],
            )
            .map_err(sql_err(path, "forget an empty entity"))?
            > 0;
        tx.commit().map_err(sql_err(path, "commit the forget"))?;
        Ok(ForgottenSession {
            id,
            label,
            entity_removed,
        })
    }

    /// Renames an entity; the new label must be free.
    pub fn rename(&mut self, old: &str, new: &str) -> Result<(), StoreError> {
        validate_label(new)?;
        let (tx, path) = self.write_transaction("rename an entity")?;
        let taken = tx
            .query_row("SELECT 1 FROM entities WHERE label = ?1", [new], |_| Ok(()))
            .optional()
            .map_err(sql_err(path, "look up the new label"))?
            .is_some();
        if taken {
            return Err(StoreError::LabelExists {
                path: path.to_path_buf(),
                label: new.to_string(),
            });
        }
        let n = tx
            .execute("UPDATE entities SET label = ?1 WHERE label = ?2", [new, old])
            .map_err(sql_err(path, "rename an entity"))?;
        if n == 0 {
            return Err(StoreError::UnknownLabel {
                path: path.to_path_buf(),
                label: old.to_string(),
            });
        }
        tx.commit().map_err(sql_err(path, "commit the rename"))
    }

    /// Replaces an entity's notes.
    pub fn set_notes(&mut self, label: &str, notes: &str) -> Result<(), StoreError> {
        self.require_writable("edit notes")?;
        let n = self
            .conn
            .execute("UPDATE entities SET notes = ?1 WHERE label = ?2", [notes, label])
            .map_err(self.err("edit notes"))?;
        if n == 0 {
            return Err(self.unknown_label(label));
        }
        Ok(())
    }

    /// Counts and settings of the whole knowledge base.
    pub fn stats(&self) -> Result<Stats, StoreError> {
        let read = self.err("read the statistics");
        let count = |sql: &str| -> Result<u64, StoreError> {
            let n: i64 = self.conn.query_row(sql, [], |r| r.get(0)).map_err(&read)?;
            Ok(u64::try_from(n).unwrap_or(0))
        };
        let (first, last, dim): (Option<i64>, Option<i64>, Option<i64>) = self
            .conn
            .query_row(
                "SELECT min(s.created_ms), max(s.created_ms), max(n.dim)
                 FROM sessions s LEFT JOIN nodes n ON n.session_id = s.id",
                [],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .map_err(&read)?;
        let presets: Vec<String> = self
            .conn
            .prepare("SELECT DISTINCT preset FROM nodes ORDER BY preset")
            .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
            .map_err(&read)?;
        Ok(Stats {
            schema_version: self.schema_version()?,
            entities: count("SELECT count(*) FROM entities")?,
            sessions: count("SELECT count(*) FROM sessions")?,
            negative_sessions: count("SELECT count(*) FROM sessions WHERE negative = 1")?,
            samples: count("SELECT count(*) FROM samples")?,
            features: self.feature_config()?,
            dimension: dim.and_then(|d| usize::try_from(d).ok()),
            presets,
            file_bytes: file::size_with_wal(&self.path),
            first_learnt: first.map(Timestamp),
            last_learnt: last.map(Timestamp),
        })
    }

    /// Begins a write transaction for an import.
    pub(crate) fn write_transaction(
        &mut self,
        operation: &'static str,
    ) -> Result<(Transaction<'_>, &Path), StoreError> {
        self.require_writable(operation)?;
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(sql_err(&self.path, operation))?;
        Ok((tx, &self.path))
    }

    pub(crate) fn connection(&self) -> &Connection {
        &self.conn
    }
}

/// A new session's uid: unique across processes and within one (a counter), and tied to its node.
fn new_uid(session: &NewSession, created: Timestamp) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    schema::session_uid(
        &session.label,
        created.unix_ms(),
        &[
            &std::process::id().to_le_bytes(),
            &UID_COUNTER.fetch_add(1, Ordering::Relaxed).to_le_bytes(),
            &nanos.to_le_bytes(),
            &vector_to_blob(&session.node.centre),
        ],
    )
}

/// Opens read-only. A WAL database needs its `-shm` file; where the folder is not writable and
/// no writer is active (no `-wal` file), it is opened as immutable instead, which is exact then.
fn open_read_only_connection(path: &Path) -> Result<Connection, StoreError> {
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let probe = |c: &Connection| c.query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get::<_, i64>(0));
    let first = Connection::open_with_flags(path, flags).and_then(|c| probe(&c).map(|_| c));
    match first {
        Ok(c) => Ok(c),
        Err(rusqlite::Error::SqliteFailure(f, _))
            if matches!(f.code, rusqlite::ErrorCode::CannotOpen | rusqlite::ErrorCode::ReadOnly)
                && !file::wal_path(path).exists() =>
        {
            let uri = format!("file:{}?immutable=1", uri_path(path));
            Connection::open_with_flags(uri, flags | OpenFlags::SQLITE_OPEN_URI)
                .and_then(|c| probe(&c).map(|_| c))
                .map_err(|e| StoreError::sqlite(path, "open read-only", e))
        }
        Err(e) => Err(StoreError::sqlite(path, "open read-only", e)),
    }
}

/// Percent-encodes a path for a SQLite URI.
fn uri_path(path: &Path) -> String {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = String::new();
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

fn parse_config(path: &Path, json: &str) -> Result<FeatureConfig, StoreError> {
    serde_json::from_str(json).map_err(|e| StoreError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("a stored feature configuration is unreadable ({e}): {json}"),
    })
}

fn incompatible(path: &Path, kb: &FeatureConfig, given: &FeatureConfig) -> StoreError {
    let (mut kb_s, mut given_s) = (kb.to_string(), given.to_string());
    if kb_s == given_s {
        // Differences the display does not show: name them in full.
        kb_s = serde_json::to_string(kb).unwrap_or(kb_s);
        given_s = serde_json::to_string(given).unwrap_or(given_s);
    }
    StoreError::IncompatibleConfig {
        path: path.to_path_buf(),
        kb: kb_s,
        given: given_s,
    }
}

fn kb_feature_config(conn: &Connection, path: &Path) -> Result<Option<FeatureConfig>, StoreError> {
    let json: Option<String> = conn
        .query_row("SELECT features FROM nodes LIMIT 1", [], |r| r.get(0))
        .optional()
        .map_err(|e| StoreError::sqlite(path, "read the feature configuration", e))?;
    json.map(|j| parse_config(path, &j)).transpose()
}

fn check_features(conn: &Connection, path: &Path, config: &FeatureConfig) -> Result<(), StoreError> {
    match kb_feature_config(conn, path)? {
        Some(kb) if kb != *config => Err(incompatible(path, &kb, config)),
        _ => Ok(()),
    }
}

/// Reads the node columns `dim, centre, sigma, sample_count, cosine_spread, extra` from `first` on.
fn node_from_row(row: &Row, first: usize) -> rusqlite::Result<NodeRow> {
    Ok(NodeRow {
        dim: row.get(first)?,
        centre: row.get(first + 1)?,
        sigma: row.get(first + 2)?,
        sample_count: row.get(first + 3)?,
        cosine_spread: row.get(first + 4)?,
        extra: row.get(first + 5)?,
    })
}

/// Reads [`SESSION_COLUMNS`] from `first` on (samples left empty).
fn session_from_row(path: &Path, row: &Row, first: usize) -> Result<SessionInfo, StoreError> {
    let read = |e| StoreError::sqlite(path, "read a session", e);
    let id = SessionId(row.get(first).map_err(read)?);
    let corrupt = |reason: String| StoreError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("session {id}: {reason}"),
    };
    let preset: Option<String> = row.get(first + 4).map_err(read)?;
    let Some(preset) = preset else {
        return Err(corrupt("it has no node".into()));
    };
    let features: String = row.get(first + 5).map_err(read)?;
    Ok(SessionInfo {
        id,
        uid: row
            .get::<_, Option<String>>(first + 1)
            .map_err(read)?
            .unwrap_or_default(),
        created: Timestamp(row.get(first + 2).map_err(read)?),
        negative: row.get(first + 3).map_err(read)?,
        preset,
        features: parse_config(path, &features)?,
        node: node_from_row(row, first + 6)
            .map_err(read)?
            .into_node()
            .map_err(corrupt)?,
        samples: Vec::new(),
    })
}

/// The id of the entity `label`, adding it with `created` and `notes` if it is new.
pub(crate) fn ensure_entity(
    tx: &Transaction,
    path: &Path,
    label: &str,
    created: Timestamp,
    notes: &str,
) -> Result<i64, StoreError> {
    tx.prepare_cached(
        "INSERT INTO entities (label, created_ms, notes) VALUES (?1, ?2, ?3) ON CONFLICT (label) DO NOTHING",
    )
    .and_then(|mut s| s.execute(params![label, created.unix_ms(), notes]))
    .map_err(sql_err(path, "add an entity"))?;
    tx.prepare_cached("SELECT id FROM entities WHERE label = ?1")
        .and_then(|mut s| s.query_row([label], |r| r.get(0)))
        .map_err(sql_err(path, "find an entity"))
}

/// Inserts one session, its node and samples inside `tx`, creating the entity if needed.
/// Returns `None`, writing nothing, when a session with the same uid is already stored.
pub(crate) fn insert_session(
    tx: &Transaction,
    path: &Path,
    rec: &SessionRecord,
    observer: &mut dyn FnMut(usize),
) -> Result<Option<SessionId>, StoreError> {
    let invalid = |reason: String| StoreError::InvalidSession {
        label: rec.label.to_string(),
        reason,
    };
    let known = tx
        .prepare_cached("SELECT 1 FROM sessions WHERE uid = ?1")
        .and_then(|mut s| s.exists([rec.uid]))
        .map_err(sql_err(path, "look up a session"))?;
    if known {
        return Ok(None);
    }
    check_features(tx, path, rec.features)?;
    let entity_id = ensure_entity(tx, path, rec.label, rec.entity_created, rec.entity_notes)?;
    tx.prepare_cached("INSERT INTO sessions (entity_id, created_ms, negative, uid) VALUES (?1, ?2, ?3, ?4)")
        .and_then(|mut s| s.execute(params![entity_id, rec.created.unix_ms(), rec.negative, rec.uid]))
        .map_err(sql_err(path, "add a session"))?;
    let session_id = tx.last_insert_rowid();
    let node = NodeRow::from_node(rec.node).map_err(invalid)?;
    let features_json = serde_json::to_string(rec.features).map_err(|e| invalid(e.to_string()))?;
    tx.prepare_cached(
        "INSERT INTO nodes (session_id, preset, features, dim, centre, sigma, sample_count, cosine_spread, extra)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
    )
    .and_then(|mut s| {
        s.execute(params![
            session_id,
            rec.preset,
            features_json,
            node.dim,
            node.centre,
            node.sigma,
            node.sample_count,
            node.cosine_spread,
            node.extra
        ])
    })
    .map_err(sql_err(path, "add a node"))?;
    let mut insert = tx
        .prepare_cached(
            "INSERT INTO samples (session_id, ordinal, source, crop_x, crop_y, crop_w, crop_h, content_hash, created_ms, features)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
        )
        .map_err(sql_err(path, "add a sample"))?;
    for (j, (sample, created)) in rec.samples.iter().enumerate() {
        let [x, y, w, h] = crop_to_columns(sample.crop).map_err(invalid)?;
        insert
            .execute(params![
                session_id,
                j as i64,
                sample.source,
                x,
                y,
                w,
                h,
                sample.content_hash,
                created.unix_ms(),
                vector_to_blob(&sample.features)
            ])
            .map_err(sql_err(path, "add a sample"))?;
        observer(j);
    }
    Ok(Some(SessionId(session_id)))
}
