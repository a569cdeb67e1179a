//! Damaged, foreign and inaccessible files give a clear error, never a panic, and are never
//! written: each test compares every byte of the folder before and after.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use cogstereo::features::FeatureConfig;
use cogstereo_store::{KnowledgeBase, StoreError};
use common::{session, snapshot, temp_kb};
use std::path::Path;

/// A closed knowledge base of some 30 pages, so that damage can land beyond the first page.
fn many_page_kb(path: &Path) {
    let mut kb = KnowledgeBase::open(path).unwrap();
    for seed in 0..30 {
        kb.learn_session(&session(
            &format!("entity {}", seed % 7),
            5,
            seed,
            FeatureConfig::default(),
        ))
        .unwrap();
    }
    drop(kb);
    assert!(std::fs::metadata(path).unwrap().len() > 20 * 4096);
}

/// [`assert_refused`], both errors of the kind `is` accepts.
fn assert_refused_as(path: &Path, what: &str, is: fn(&StoreError) -> bool) {
    let (rw, ro) = assert_refused(path, what);
    assert!(is(&rw), "{rw}");
    assert!(is(&ro), "{ro}");
}

/// Opening `path` both ways fails with a message naming the file, and changes nothing.
fn assert_refused(path: &Path, what: &str) -> (StoreError, StoreError) {
    let dir = path.parent().unwrap();
    let before = snapshot(dir);
    let rw = KnowledgeBase::open(path)
        .err()
        .unwrap_or_else(|| panic!("{what}: open succeeded"));
    let ro = match KnowledgeBase::open_read_only(path) {
        // A read-only open reads only what it needs; damage elsewhere shows on the first read.
        Ok(kb) => kb
            .entities()
            .and_then(|_| kb.export().map(drop))
            .err()
            .unwrap_or_else(|| panic!("{what}: read-only open and read succeeded")),
        Err(e) => e,
    };
    for e in [&rw, &ro] {
        assert!(e.to_string().contains(&path.display().to_string()), "{what}: {e}");
    }
    assert_eq!(snapshot(dir), before, "{what}: the folder changed");
    (rw, ro)
}

#[test]
fn a_text_file_is_not_sqlite() {
    let (_dir, path) = temp_kb();
    std::fs::write(&path, "label,feature\nbuoy,1.0\n").unwrap();
    assert_refused_as(&path, "text file", |e| matches!(e, StoreError::NotSqlite { .. }));
}

#[test]
fn a_directory_is_refused() {
    let (dir, _) = temp_kb();
    let err = KnowledgeBase::open(dir.path()).err().unwrap();
    assert!(matches!(err, StoreError::IsDirectory { .. }), "{err}");
    let err = KnowledgeBase::open_read_only(dir.path()).err().unwrap();
    assert!(matches!(err, StoreError::IsDirectory { .. }), "{err}");
}

#[test]
fn a_missing_folder_is_named() {
    let (dir, _) = temp_kb();
    let err = KnowledgeBase::open(&dir.path().join("no/such/kb.db")).err().unwrap();
    assert!(matches!(err, StoreError::NoParentDir { .. }), "{err}");
}

#[test]
fn truncated_files_are_refused() {
    for keep in [0.5, 0.9, 0.33] {
        let (_dir, path) = temp_kb();
        many_page_kb(&path);
        let len = std::fs::metadata(&path).unwrap().len();
        // Truncate mid-page too, not only on a page boundary.
        let cut = (len as f64 * keep) as u64 + 17;
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(cut)
            .unwrap();
        let (rw, _) = assert_refused(&path, &format!("truncated to {cut} of {len}"));
        assert!(matches!(rw, StoreError::Corrupt { .. }), "{rw}");
    }
    let (_dir, path) = temp_kb();
    many_page_kb(&path);
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .set_len(60)
        .unwrap();
    let (rw, _) = assert_refused(&path, "truncated inside the header");
    assert!(matches!(rw, StoreError::Corrupt { .. }), "{rw}");
}

#[test]
fn corrupted_files_are_refused() {
    // Garbage over pages in the middle, then over the header's page size.
    let (_dir, path) = temp_kb();
    many_page_kb(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    let mut rng = common::Rng(7);
    for b in &mut bytes[3 * 4096..8 * 4096] {
        *b = rng.next_u64() as u8;
    }
    std::fs::write(&path, &bytes).unwrap();
    let (rw, _) = assert_refused(&path, "garbage pages");
    assert!(matches!(rw, StoreError::Corrupt { .. }), "{rw}");

    let (_dir, path) = temp_kb();
    many_page_kb(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[16..24].copy_from_slice(&[0xff; 8]);
    std::fs::write(&path, &bytes).unwrap();
    assert_refused(&path, "garbage header");
}

#[test]
fn a_foreign_sqlite_database_is_not_touched() {
    let (_dir, path) = temp_kb();
    let c = rusqlite::Connection::open(&path).unwrap();
    c.execute_batch(
        "CREATE TABLE orders (id INTEGER PRIMARY KEY, item TEXT); INSERT INTO orders (item) VALUES ('rope');",
    )
    .unwrap();
    drop(c);
    assert_refused_as(&path, "foreign database", |e| {
        matches!(e, StoreError::NotAKnowledgeBase { .. })
    });
}

#[test]
fn a_newer_schema_is_not_touched() {
    let (_dir, path) = temp_kb();
    many_page_kb(&path);
    let c = rusqlite::Connection::open(&path).unwrap();
    c.pragma_update(None, "user_version", 99).unwrap();
    drop(c);
    assert_refused_as(&path, "newer schema", |e| {
        matches!(e, StoreError::TooNew { found: 99, .. })
    });
}

#[test]
fn an_empty_file_becomes_a_knowledge_base() {
    // `touch kb.db` then learn: a zero-length file holds no data to protect.
    let (_dir, path) = temp_kb();
    std::fs::write(&path, b"").unwrap();
    assert!(matches!(
        KnowledgeBase::open_read_only(&path),
        Err(StoreError::NotAKnowledgeBase { .. })
    ));
    let mut kb = KnowledgeBase::open(&path).unwrap();
    kb.learn_session(&session("buoy", 2, 1, FeatureConfig::default()))
        .unwrap();
}

#[test]
fn permission_failures_are_named() {
    use std::os::unix::fs::PermissionsExt;
    let (_dir, path) = temp_kb();
    many_page_kb(&path);
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::File::open(&path).is_ok() {
        // Running as root: permissions do not bind. `crates/cogstereo-cli/tests/kb_files.rs`
        // covers this case by running the CLI as an unprivileged user.
        eprintln!("skipped: permissions do not bind this user (root)");
        return;
    }
    let err = KnowledgeBase::open(&path).err().unwrap();
    assert!(matches!(err, StoreError::PermissionDenied { .. }), "{err}");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
    let err = KnowledgeBase::open(&path).err().unwrap();
    assert!(matches!(err, StoreError::PermissionDenied { .. }), "{err}");
    assert_eq!(
        KnowledgeBase::open_read_only(&path).unwrap().entities().unwrap().len(),
        7
    );
}
