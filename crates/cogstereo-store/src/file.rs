//! Checks on the file before SQLite sees it, so that a directory, an unreadable file or a file
//! that is not SQLite gives a clear error and is never touched.

use crate::error::{Access, StoreError};
use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Read};
use std::path::Path;

/// The first bytes of every SQLite 3 database.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";
/// The length of a SQLite database header.
const SQLITE_HEADER_LEN: usize = 100;

/// What is at the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FileState {
    /// Nothing: a new knowledge base may be created.
    Missing,
    /// A zero-length file (`touch kb.db`): SQLite treats it as a new database.
    Empty,
    /// A file with a SQLite header.
    Sqlite,
}

/// Inspects `path`, reading only its header; `write` also checks that it may be written.
pub(crate) fn inspect(path: &Path, write: bool) -> Result<FileState, StoreError> {
    let io = |error: std::io::Error| StoreError::Io {
        path: path.to_path_buf(),
        error,
    };
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(FileState::Missing),
        Err(e) if e.kind() == ErrorKind::PermissionDenied => {
            return Err(denied(path, Access::Read));
        }
        Err(e) => return Err(io(e)),
    };
    if meta.is_dir() {
        return Err(StoreError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let mut file = File::open(path).map_err(|e| match e.kind() {
        ErrorKind::PermissionDenied => denied(path, Access::Read),
        _ => io(e),
    })?;
    let mut header = Vec::with_capacity(SQLITE_HEADER_LEN);
    (&mut file)
        .take(SQLITE_HEADER_LEN as u64)
        .read_to_end(&mut header)
        .map_err(io)?;
    if header.is_empty() {
        check_writable(path, write)?;
        return Ok(FileState::Empty);
    }
    if !header.starts_with(SQLITE_MAGIC) {
        return Err(StoreError::NotSqlite {
            path: path.to_path_buf(),
            reason: "its first bytes are not the SQLite header".into(),
        });
    }
    if header.len() < SQLITE_HEADER_LEN {
        return Err(StoreError::Corrupt {
            path: path.to_path_buf(),
            reason: format!("truncated to {} bytes, shorter than a SQLite header", header.len()),
        });
    }
    check_writable(path, write)?;
    Ok(FileState::Sqlite)
}

/// Whether this process may write `path` (opening for writing without truncating or creating
/// changes nothing in the file).
pub(crate) fn is_writable(path: &Path) -> bool {
    OpenOptions::new().write(true).open(path).is_ok()
}

fn check_writable(path: &Path, write: bool) -> Result<(), StoreError> {
    if !write {
        return Ok(());
    }
    OpenOptions::new()
        .write(true)
        .open(path)
        .map(drop)
        .map_err(|e| match e.kind() {
            ErrorKind::PermissionDenied => denied(path, Access::Write),
            _ => StoreError::Io {
                path: path.to_path_buf(),
                error: e,
            },
        })
}

/// For a missing file: its folder must exist (SQLite would say only "unable to open").
pub(crate) fn check_parent(path: &Path) -> Result<(), StoreError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => Err(StoreError::NoParentDir {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        }),
        _ => Ok(()),
    }
}

fn denied(path: &Path, access: Access) -> StoreError {
    StoreError::PermissionDenied {
        path: path.to_path_buf(),
        access,
    }
}

/// The size of the database file plus its write-ahead log, if any.
pub(crate) fn size_with_wal(path: &Path) -> u64 {
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    size(path) + size(&wal_path(path))
}

/// SQLite's name for the write-ahead log of `path`.
pub(crate) fn wal_path(path: &Path) -> std::path::PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push("-wal");
    s.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("kb.db");
        assert_eq!(inspect(&p, true).unwrap(), FileState::Missing);
        std::fs::write(&p, b"").unwrap();
        assert_eq!(inspect(&p, true).unwrap(), FileState::Empty);
        std::fs::write(&p, b"hello, I am text").unwrap();
        assert!(matches!(inspect(&p, true), Err(StoreError::NotSqlite { .. })));
        std::fs::write(&p, b"SQLite format 3\0abc").unwrap();
        assert!(matches!(inspect(&p, true), Err(StoreError::Corrupt { .. })));
        assert!(matches!(inspect(dir.path(), true), Err(StoreError::IsDirectory { .. })));
        assert!(check_parent(&dir.path().join("no/such/kb.db")).is_err());
        assert!(check_parent(Path::new("kb.db")).is_ok());
    }
}
