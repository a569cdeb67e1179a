//! Imports are bounded: an export file over the size limit is refused by name before
//! it is parsed, and nothing is imported.

mod common;

use cogstereo_store::{ImportLimits, KnowledgeBase, StoreError, DEFAULT_MAX_IMPORT_BYTES};
use common::{filled_kb, temp_kb};

#[test]
fn an_export_over_the_size_limit_is_refused_and_nothing_is_imported() {
    let (dir, path) = temp_kb();
    let text = filled_kb(&path).export().unwrap().to_json().unwrap();
    let file = dir.path().join("k.json");
    std::fs::write(&file, &text).unwrap();
    let size = text.len() as u64;

    let mut kb = KnowledgeBase::open(&dir.path().join("new.db")).unwrap();
    let tight = ImportLimits { max_bytes: size - 1 };
    let err = kb.import_file_within(&file, &tight).unwrap_err();
    assert!(
        matches!(err, StoreError::ImportTooLarge { size: s, limit, .. } if s == size && limit == size - 1),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("k.json") && msg.contains("import limit") && msg.contains("max_bytes"),
        "{msg}"
    );
    assert!(kb.entities().unwrap().is_empty());

    // At exactly the limit it imports, and the default limit is far above a real export.
    let exact = ImportLimits { max_bytes: size };
    assert_eq!(kb.import_file_within(&file, &exact).unwrap().sessions_added, 4);
    assert!(size < DEFAULT_MAX_IMPORT_BYTES / 1000);
}

#[cfg(unix)]
#[test]
fn an_endless_file_is_refused_at_the_limit() {
    // /dev/zero reports size 0 but never ends: the read stops one byte past the limit.
    let (_dir, path) = temp_kb();
    let mut kb = KnowledgeBase::open(&path).unwrap();
    let err = kb
        .import_file_within(std::path::Path::new("/dev/zero"), &ImportLimits { max_bytes: 1 << 16 })
        .unwrap_err();
    assert!(matches!(err, StoreError::ImportTooLarge { limit: 65536, .. }), "{err}");
}
