//! Reading: the cognizers to recognise with, the entities with their sessions, the statistics.

use super::features::{incompatible, parse_config};
use super::KnowledgeBase;
use crate::error::StoreError;
use crate::file;
use crate::model::{EntityInfo, SessionId, SessionInfo, Stats, StoredSample, Timestamp};
use crate::rows::{crop_from_columns, NodeRow};
use cogstereo::cognition::Cognizer;
use cogstereo::features::FeatureConfig;
use rusqlite::Row;
use std::collections::HashMap;
use std::path::Path;

/// The columns of a session and its node, in the order [`session_from_row`] reads them.
const SESSION_COLUMNS: &str = "s.id, s.uid, s.created_ms, s.negative, n.preset, n.features, \
     n.dim, n.centre, n.sigma, n.sample_count, n.cosine_spread, n.extra";

impl KnowledgeBase {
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
