//! The export format (a versioned JSON document, see `docs/knowledge-base.md`), import and merge.
//!
//! An import is checked whole before anything is written and then written in one transaction, so
//! a bad file changes nothing. Sessions carry a stable uid: one already in the knowledge base is
//! skipped, which makes importing or merging the same data twice harmless.

use crate::error::StoreError;
use crate::kb::{ensure_entity, insert_session, KnowledgeBase, SessionRecord};
use crate::model::{validate_label, validate_session, SampleProvenance, Timestamp};
use cogstereo::cognition::Node;
use cogstereo::features::FeatureConfig;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::Path;

/// The `format` field of every export.
pub const EXPORT_FORMAT: &str = "cogstereo-kb";
/// The `version` field this build writes and reads.
pub const EXPORT_VERSION: u32 = 1;

/// The largest export file [`KnowledgeBase::import_file`] reads by default: 256 MiB, some
/// hundred thousand samples, far more than any taught knowledge base, far less than would
/// exhaust memory once parsed (a parsed export takes a few times its text).
pub const DEFAULT_MAX_IMPORT_BYTES: u64 = 256 << 20;

/// What reading an export file may cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImportLimits {
    /// The most bytes an export file may have; a bigger one is refused before it is parsed.
    pub max_bytes: u64,
}

impl Default for ImportLimits {
    fn default() -> Self {
        Self {
            max_bytes: DEFAULT_MAX_IMPORT_BYTES,
        }
    }
}

/// A whole knowledge base as one JSON document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KbExport {
    /// Always [`EXPORT_FORMAT`].
    pub format: String,
    /// Always [`EXPORT_VERSION`].
    pub version: u32,
    /// Entities by label.
    pub entities: Vec<ExportEntity>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportEntity {
    pub label: String,
    pub created_unix_ms: i64,
    pub notes: String,
    /// Sessions in the order learnt.
    pub sessions: Vec<ExportSession>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportSession {
    pub uid: String,
    pub created_unix_ms: i64,
    pub preset: String,
    pub features: FeatureConfig,
    pub negative: bool,
    pub node: Node,
    pub samples: Vec<ExportSample>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportSample {
    pub created_unix_ms: i64,
    #[serde(flatten)]
    pub sample: SampleProvenance,
}

/// What an import or merge did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct ImportReport {
    pub entities_added: usize,
    pub sessions_added: usize,
    /// Sessions whose uid was already stored.
    pub sessions_skipped: usize,
}

/// Whether an export may replace an existing file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExistingFile {
    #[default]
    Refuse,
    Replace,
}

/// Only the fields that say which format a file is, read before the rest so that a file of
/// another version gets a clear error rather than a field-by-field complaint.
#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<serde_json::Value>,
}

impl KbExport {
    /// Parses and checks an export document; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, StoreError> {
        let reject = |reason: String| StoreError::ImportRejected {
            path: path.to_path_buf(),
            reason,
        };
        let header: Header =
            serde_json::from_str(text).map_err(|e| reject(format!("not valid JSON of an export: {e}")))?;
        if header.format.as_deref() != Some(EXPORT_FORMAT) {
            return Err(reject(format!(
                "its \"format\" is {}, not \"{EXPORT_FORMAT}\"",
                header.format.map_or("missing".into(), |f| format!("\"{f}\""))
            )));
        }
        if header.version != Some(serde_json::Value::from(EXPORT_VERSION)) {
            return Err(reject(format!(
                "its \"version\" is {}, but this cogstereo reads version {EXPORT_VERSION}",
                header.version.map_or("missing".into(), |v| v.to_string())
            )));
        }
        let data: KbExport = serde_json::from_str(text).map_err(|e| reject(format!("not a valid export: {e}")))?;
        data.validate().map_err(|e| reject(e.to_string()))?;
        Ok(data)
    }

    /// The document as pretty JSON, ending in a newline.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        let mut s = serde_json::to_string_pretty(self)?;
        s.push('\n');
        Ok(s)
    }

    /// Checks the whole document: labels valid and distinct, uids present and distinct, every
    /// session whole (see `validate_session`) and one feature configuration throughout.
    pub fn validate(&self) -> Result<(), StoreError> {
        let mut labels = HashSet::new();
        let mut uids = HashSet::new();
        let mut config: Option<&FeatureConfig> = None;
        for e in &self.entities {
            validate_label(&e.label)?;
            let bad = |reason: String| StoreError::InvalidSession {
                label: e.label.clone(),
                reason,
            };
            if !labels.insert(e.label.as_str()) {
                return Err(bad("the label appears twice".into()));
            }
            for s in &e.sessions {
                if s.uid.is_empty() || !uids.insert(s.uid.as_str()) {
                    return Err(bad(format!("session uid '{}' is empty or appears twice", s.uid)));
                }
                match config {
                    Some(c) if c != &s.features => {
                        return Err(bad(format!(
                            "session {} was learnt with {}, others with {c}",
                            s.uid, s.features
                        )))
                    }
                    _ => config = Some(&s.features),
                }
                validate_session(
                    &e.label,
                    &s.features,
                    &s.node,
                    s.samples
                        .iter()
                        .map(|x| (&x.sample.features, x.sample.content_hash.as_str())),
                )?;
            }
        }
        Ok(())
    }
}

/// The text of an export file, at most `limits.max_bytes` of it: the read stops there, so a
/// special file (`/dev/zero`) or one that grows while read is refused like a big one.
fn read_export(path: &Path, limits: &ImportLimits) -> Result<String, StoreError> {
    use std::io::Read;
    let io = |error| StoreError::Io {
        path: path.to_path_buf(),
        error,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let too_large = |size: u64| StoreError::ImportTooLarge {
        path: path.to_path_buf(),
        size,
        limit: limits.max_bytes,
    };
    let size = file.metadata().map_err(io)?.len();
    if size > limits.max_bytes {
        return Err(too_large(size));
    }
    let mut text = String::new();
    file.take(limits.max_bytes.saturating_add(1))
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > limits.max_bytes {
        return Err(too_large(text.len() as u64));
    }
    Ok(text)
}

impl KnowledgeBase {
    /// The whole knowledge base, vectors included.
    pub fn export(&self) -> Result<KbExport, StoreError> {
        let mut vectors = self.sample_vectors()?;
        let entities = self
            .entities()?
            .into_iter()
            .map(|e| ExportEntity {
                label: e.label,
                created_unix_ms: e.created.unix_ms(),
                notes: e.notes,
                sessions: e
                    .sessions
                    .into_iter()
                    .map(|s| {
                        let mut vs = vectors.remove(&s.id.0).unwrap_or_default().into_iter();
                        ExportSession {
                            uid: s.uid,
                            created_unix_ms: s.created.unix_ms(),
                            preset: s.preset,
                            features: s.features,
                            negative: s.negative,
                            node: s.node,
                            samples: s
                                .samples
                                .into_iter()
                                .map(|p| ExportSample {
                                    created_unix_ms: p.created.unix_ms(),
                                    sample: SampleProvenance {
                                        source: p.source,
                                        crop: p.crop,
                                        content_hash: p.content_hash,
                                        features: vs.next().unwrap_or_default(),
                                    },
                                })
                                .collect(),
                        }
                    })
                    .collect(),
            })
            .collect();
        Ok(KbExport {
            format: EXPORT_FORMAT.into(),
            version: EXPORT_VERSION,
            entities,
        })
    }

    /// Every sample's vector, by session, in sample order.
    fn sample_vectors(&self) -> Result<HashMap<i64, Vec<cogstereo::features::FeatureVector>>, StoreError> {
        let read = self.err("read the samples");
        let mut stmt = self
            .connection()
            .prepare("SELECT sm.session_id, n.dim, sm.features FROM samples sm JOIN nodes n ON n.session_id = sm.session_id ORDER BY sm.session_id, sm.ordinal")
            .map_err(&read)?;
        let mut rows = stmt.query([]).map_err(&read)?;
        let mut out: HashMap<i64, Vec<_>> = HashMap::new();
        while let Some(row) = rows.next().map_err(&read)? {
            let sid: i64 = row.get(0).map_err(&read)?;
            let blob = row.get_ref(2).and_then(|v| Ok(v.as_blob()?)).map_err(&read)?;
            let v = crate::rows::blob_to_vector(blob, row.get(1).map_err(&read)?).map_err(|reason| {
                StoreError::Corrupt {
                    path: self.path().to_path_buf(),
                    reason: format!("a sample of session {sid}: {reason}"),
                }
            })?;
            out.entry(sid).or_default().push(v);
        }
        Ok(out)
    }

    /// Writes [`KnowledgeBase::export`] to `out` atomically (a temporary file renamed into place).
    pub fn export_to_file(&self, out: &Path, existing: ExistingFile) -> Result<(), StoreError> {
        let fail = |error: std::io::Error| StoreError::Export {
            path: out.to_path_buf(),
            error,
        };
        if existing == ExistingFile::Refuse && out.exists() {
            return Err(fail(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "the file exists (pass --force to replace it)",
            )));
        }
        let json = self.export()?.to_json().map_err(|e| fail(std::io::Error::other(e)))?;
        let dir = match out.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        let written = std::fs::File::create(&tmp)
            .and_then(|mut f| {
                f.write_all(json.as_bytes())?;
                f.sync_all()
            })
            .and_then(|()| std::fs::rename(&tmp, out));
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            return Err(fail(e));
        }
        Ok(())
    }

    /// Reads, checks and imports an export file within the default [`ImportLimits`]; a bad file
    /// is rejected whole.
    pub fn import_file(&mut self, path: &Path) -> Result<ImportReport, StoreError> {
        self.import_file_within(path, &ImportLimits::default())
    }

    /// Reads, checks and imports an export file; a file over `limits` is refused before it is
    /// parsed, and a bad file is rejected whole.
    pub fn import_file_within(&mut self, path: &Path, limits: &ImportLimits) -> Result<ImportReport, StoreError> {
        let text = read_export(path, limits)?;
        let data = KbExport::from_json(&text, path)?;
        self.import(&data, path)
    }

    /// Imports checked data in one transaction: sessions whose uid is stored already are skipped,
    /// labels already present gain the new sessions. `source` names the data in errors.
    pub fn import(&mut self, data: &KbExport, source: &Path) -> Result<ImportReport, StoreError> {
        data.validate().map_err(|e| StoreError::ImportRejected {
            path: source.to_path_buf(),
            reason: e.to_string(),
        })?;
        let known: HashSet<String> = self.entities()?.into_iter().map(|e| e.label).collect();
        let (tx, path) = self.write_transaction("import")?;
        let mut report = ImportReport::default();
        for e in &data.entities {
            let mut added_any = false;
            if e.sessions.is_empty() {
                ensure_entity(&tx, path, &e.label, Timestamp(e.created_unix_ms), &e.notes)?;
                added_any = true;
            }
            for s in &e.sessions {
                let record = SessionRecord {
                    label: &e.label,
                    entity_created: Timestamp(e.created_unix_ms),
                    entity_notes: &e.notes,
                    uid: &s.uid,
                    created: Timestamp(s.created_unix_ms),
                    preset: &s.preset,
                    features: &s.features,
                    negative: s.negative,
                    node: &s.node,
                    samples: s
                        .samples
                        .iter()
                        .map(|x| (&x.sample, Timestamp(x.created_unix_ms)))
                        .collect(),
                };
                match insert_session(&tx, path, &record, &mut |_| {})? {
                    Some(_) => {
                        report.sessions_added += 1;
                        added_any = true;
                    }
                    None => report.sessions_skipped += 1,
                }
            }
            if added_any && !known.contains(&e.label) {
                report.entities_added += 1;
            }
        }
        tx.commit()
            .map_err(|e| StoreError::sqlite(path, "commit the import", e))?;
        Ok(report)
    }

    /// Merges another knowledge base file into this one (read-only on `other`), as an import of
    /// its export.
    pub fn merge(&mut self, other: &Path) -> Result<ImportReport, StoreError> {
        let same = match (std::fs::canonicalize(self.path()), std::fs::canonicalize(other)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if same {
            return Err(StoreError::SameFile {
                path: other.to_path_buf(),
            });
        }
        let data = KnowledgeBase::open_read_only(other)?.export()?;
        self.import(&data, other)
    }
}
