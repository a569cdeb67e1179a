//! Learning: sessions, their nodes and samples, each learn one transaction.

use super::features::check_features;
use super::KnowledgeBase;
use crate::error::{sql_err, StoreError};
use crate::model::{validate_session, NewSession, SampleProvenance, SessionId, Timestamp};
use crate::rows::{crop_to_columns, vector_to_blob, NodeRow};
use crate::schema;
use cogstereo::cognition::Node;
use cogstereo::features::FeatureConfig;
use rusqlite::{params, Transaction};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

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

impl KnowledgeBase {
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
