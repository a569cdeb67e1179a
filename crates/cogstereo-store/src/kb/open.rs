//! Opening a knowledge base file: checks before anything is written, WAL mode, migration.

use super::KnowledgeBase;
use crate::error::{sql_err, StoreError, BUSY_TIMEOUT_MS};
use crate::file::{self, FileState};
use crate::schema::{self, KB_TABLES, SCHEMA_VERSION};
use rusqlite::{Connection, OpenFlags};
use std::path::Path;
use std::time::Duration;

/// Pause between two tries of the switch to WAL mode while another process holds the file.
const WAL_RETRY_MS: u64 = 10;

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
