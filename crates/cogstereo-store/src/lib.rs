//! The knowledge base: learnt entities in SQLite, a durable and inspectable memory.
//!
//! The paper's cognition keeps learning in the field, from a few samples, over weeks; this crate
//! keeps what it learnt. A [`KnowledgeBase`] file holds entities (label, creation time, notes),
//! their training sessions, one node per session (Eq. 16-17, with the preset and feature
//! configuration it was learnt with) and every sample's provenance (source, crop, SHA-256 of the
//! file, time) and feature vector. Counter-example sessions ("not this label") are kept apart.
//!
//! Guarantees, tested in `tests/`: every change is one transaction in WAL mode, so a killed
//! process leaves no partial session; two processes may learn into one file at once; a damaged
//! or foreign file is an error and is never written; an import is checked whole before anything
//! is written. `docs/knowledge-base.md` documents the schema and the export format.

mod error;
mod exchange;
mod file;
mod kb;
mod model;
mod ready;
pub mod report;
mod rows;
mod schema;
pub mod teach;

pub use crate::error::{Access, StoreError, BUSY_TIMEOUT_MS};
pub use crate::exchange::{
    ExistingFile, ExportEntity, ExportSample, ExportSession, ImportLimits, ImportReport, KbExport,
    DEFAULT_MAX_IMPORT_BYTES, EXPORT_FORMAT, EXPORT_VERSION,
};
pub use crate::kb::{ForgottenSession, KnowledgeBase};
pub use crate::model::{
    content_hash, validate_label, EntityInfo, NewSession, SampleProvenance, SessionId, SessionInfo, Stats,
    StoredSample, Timestamp, CONTENT_HASH_HEX_LEN, MAX_LABEL_CHARS,
};
pub use crate::schema::SCHEMA_VERSION;
