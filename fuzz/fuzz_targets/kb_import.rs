//! Knowledge-base export JSON (`kb import`): a document that is accepted writes back
//! (`to_json`) to one that reads as the same data, and imports whole into an empty knowledge
//! base whose export is the same data again.
#![no_main]

use cogstereo_fuzz::text;
use cogstereo_store::{KbExport, KnowledgeBase};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let Ok(export) = KbExport::from_json(text, Path::new("fuzz.json")) else {
        return;
    };
    let json = export.to_json().expect("an accepted export serialises");
    let back = KbExport::from_json(&json, Path::new("back.json")).expect("a written export reads back");
    assert_eq!(back, export);

    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut kb = KnowledgeBase::open(&dir.path().join("kb.db")).expect("a new knowledge base");
    let report = kb
        .import(&export, Path::new("fuzz.json"))
        .expect("an accepted export imports");
    let sessions: usize = export.entities.iter().map(|e| e.sessions.len()).sum();
    assert_eq!(report.sessions_added, sessions);
    let stored = kb.export().expect("the knowledge base exports");
    assert_eq!(stored.entities.len(), export.entities.len());
    for e in &export.entities {
        let s = stored
            .entities
            .iter()
            .find(|s| s.label == e.label)
            .expect("every label is stored");
        assert_eq!(s.sessions.len(), e.sessions.len(), "{}", e.label);
    }
});
