//! [`KnowledgeBase`]: the handle on one file, opened (`open`), learnt into (`learn`), read
//! (`read`) and edited (`edit`); `features` keeps one feature configuration per file.

mod edit;
mod features;
mod learn;
mod open;
mod read;

pub use edit::ForgottenSession;
pub(crate) use learn::{ensure_entity, insert_session, SessionRecord};

use crate::error::{sql_err, StoreError};
use rusqlite::{Connection, Transaction, TransactionBehavior};
use std::path::{Path, PathBuf};

/// A knowledge base file: the learnt entities, their sessions, nodes and samples.
///
/// Durability: the file is in WAL mode with `synchronous = FULL`, and every change (a learn, an
/// import, a forget...) is one transaction, so a process killed at any point leaves either the
/// whole change or none of it. Writers wait up to [`BUSY_TIMEOUT_MS`](crate::BUSY_TIMEOUT_MS) for each other.
pub struct KnowledgeBase {
    conn: Connection,
    path: PathBuf,
    read_only: bool,
}

impl KnowledgeBase {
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

    fn unknown_label(&self, label: &str) -> StoreError {
        StoreError::UnknownLabel {
            path: self.path.clone(),
            label: label.to_string(),
        }
    }

    /// The schema version in `PRAGMA user_version`.
    pub fn schema_version(&self) -> Result<i64, StoreError> {
        self.conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(self.err("read the schema version"))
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
