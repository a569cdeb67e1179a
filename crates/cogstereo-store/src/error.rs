//! The one error type of the store. Every variant names the file and the problem, and says what the
//! user can do: the knowledge base is the product's most valuable data, so an error must never be a
//! riddle, and no error path writes to the file. Causes are part of each message (fields named
//! `error`, not `source`), so that the message alone tells the whole story and a printer of
//! error chains shows it once.

use crate::model::SessionId;
use std::path::PathBuf;

/// Everything that can go wrong with a knowledge base file or an export file.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("cannot access {path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },

    #[error("no knowledge base at {path}: no such file")]
    NotFound { path: PathBuf },

    #[error("cannot create {path}: its folder {dir} does not exist")]
    NoParentDir { path: PathBuf, dir: PathBuf },

    #[error("{path} is a directory, not a knowledge base file")]
    IsDirectory { path: PathBuf },

    #[error("permission denied: cannot {access} {path}")]
    PermissionDenied { path: PathBuf, access: Access },

    #[error("{path} is not a SQLite database ({reason}); it was left untouched")]
    NotSqlite { path: PathBuf, reason: String },

    #[error("{path} is damaged ({reason}); it was left untouched: restore a backup or re-import an export")]
    Corrupt { path: PathBuf, reason: String },

    #[error("{path} is a SQLite database but not a cogstereo knowledge base ({reason}); it was left untouched")]
    NotAKnowledgeBase { path: PathBuf, reason: String },

    #[error(
        "{path} has schema version {found}, newer than this cogstereo understands ({supported}): upgrade cogstereo"
    )]
    TooNew { path: PathBuf, found: i64, supported: i64 },

    #[error("{path} has schema version {found} and needs migrating to {current}, which a read-only open cannot do: open it once with a command that learns, or make it writable")]
    NeedsMigration { path: PathBuf, found: i64, current: i64 },

    #[error("{path} is read-only: cannot {operation}")]
    ReadOnly { path: PathBuf, operation: &'static str },

    #[error("{path} stayed locked by another process for {timeout_ms} ms while trying to {operation}")]
    Busy {
        path: PathBuf,
        operation: &'static str,
        timeout_ms: u64,
    },

    #[error("{path}: cannot {operation}: {error}")]
    Sqlite {
        path: PathBuf,
        operation: &'static str,
        error: rusqlite::Error,
    },

    #[error(
        "{path} was learnt with {kb}, but {given} was given: use the same preset/features, or another knowledge base"
    )]
    IncompatibleConfig { path: PathBuf, kb: String, given: String },

    #[error("{path} has no entity '{label}'")]
    UnknownLabel { path: PathBuf, label: String },

    #[error("{path} has no session {id}")]
    UnknownSession { path: PathBuf, id: SessionId },

    #[error("{path} already has an entity '{label}'")]
    LabelExists { path: PathBuf, label: String },

    #[error("invalid label '{label}': {reason}")]
    InvalidLabel { label: String, reason: &'static str },

    #[error("invalid session for '{label}': {reason}")]
    InvalidSession { label: String, reason: String },

    #[error("{path}: {reason}; nothing was imported")]
    ImportRejected { path: PathBuf, reason: String },

    #[error("{path} has {size} bytes, over the import limit of {limit} bytes (ImportLimits::max_bytes); nothing was imported")]
    ImportTooLarge { path: PathBuf, size: u64, limit: u64 },

    #[error("cannot write the export {path}: {error}")]
    Export { path: PathBuf, error: std::io::Error },

    #[error("cannot merge {path} into itself")]
    SameFile { path: PathBuf },

    #[error("{input}: {error}")]
    Lesson {
        input: String,
        error: Box<cogstereo::Error>,
    },

    #[error("knowledge base {path} holds no entity: learn one first (cogstereo learn)")]
    NoEntities { path: PathBuf },

    #[error("{path}: session {uid} of '{label}' cannot be rebuilt: {error}")]
    Rebuild {
        path: PathBuf,
        uid: String,
        label: String,
        error: Box<cogstereo::Error>,
    },
}

/// What a permission check was trying to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Read,
    Write,
}

impl std::fmt::Display for Access {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Access::Read => "read",
            Access::Write => "write",
        })
    }
}

/// How long a writer waits for another process's transaction before giving up.
pub const BUSY_TIMEOUT_MS: u64 = 10_000;

/// A `map_err` adapter: a SQLite error during `operation` on `path`.
pub(crate) fn sql_err<'a>(
    path: &'a std::path::Path,
    operation: &'static str,
) -> impl Fn(rusqlite::Error) -> StoreError + 'a {
    move |e| StoreError::sqlite(path, operation, e)
}

impl StoreError {
    /// Classifies a SQLite error on `path` during `operation`: damage, locking and read-only
    /// failures get their own variants so that the message says what happened.
    pub(crate) fn sqlite(path: &std::path::Path, operation: &'static str, e: rusqlite::Error) -> Self {
        use rusqlite::ErrorCode;
        let path = path.to_path_buf();
        if let rusqlite::Error::SqliteFailure(f, msg) = &e {
            let reason = msg.clone().unwrap_or_else(|| f.to_string());
            match f.code {
                ErrorCode::NotADatabase => return StoreError::NotSqlite { path, reason },
                ErrorCode::DatabaseCorrupt => return StoreError::Corrupt { path, reason },
                ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked => {
                    return StoreError::Busy {
                        path,
                        operation,
                        timeout_ms: BUSY_TIMEOUT_MS,
                    }
                }
                ErrorCode::ReadOnly => return StoreError::ReadOnly { path, operation },
                ErrorCode::PermissionDenied => {
                    return StoreError::PermissionDenied {
                        path,
                        access: Access::Write,
                    }
                }
                _ => {}
            }
        }
        StoreError::Sqlite {
            path,
            operation,
            error: e,
        }
    }
}
