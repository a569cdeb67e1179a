//! Bad knowledge base files through the CLI: a clear one-line error, no panic, and not a byte of
//! the folder changed. Also permission failures, run as an unprivileged user when the tests run
//! as root (where permissions do not bind).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use kb_support::{assert_clean_failure, bin, fails, images, learn, ok, s, snapshot};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::Command;

/// Every command that takes `--kb`, as it would be run on `kb`.
fn commands_on<'a>(kb: &'a str, img: &'a str, json: &'a str) -> Vec<Vec<&'a str>> {
    vec![
        vec!["learn", "--kb", kb, "--label", "x", img],
        vec!["entities", "--kb", kb],
        vec!["recognize", "--kb", kb, "--whole", img],
        vec!["kb", "list", "--kb", kb],
        vec!["kb", "show", "--kb", kb, "x"],
        vec!["kb", "stats", "--kb", kb, "--json"],
        vec!["kb", "forget", "--kb", kb, "x"],
        vec!["kb", "rename", "--kb", kb, "x", "y"],
        vec!["kb", "export", "--kb", kb, "-"],
        vec!["kb", "import", "--kb", kb, json],
    ]
}

/// Runs every command on `kb` and checks each fails cleanly, naming it, with the folder unchanged.
fn all_refuse(dir: &Path, kb: &Path, expected: &str) {
    let imgs = images(&dir.join("imgs"), "img", 1);
    let json = dir.join("imgs/export.json");
    std::fs::write(&json, r#"{"format":"cogstereo-kb","version":1,"entities":[]}"#).unwrap();
    let before = snapshot(dir);
    for args in commands_on(s(kb), s(&imgs[0]), s(&json)) {
        let line = fails(&args);
        assert!(line.contains(s(kb)) && line.contains(expected), "{args:?}: {line}");
        assert!(snapshot(dir) == before, "{args:?} changed the folder");
    }
}

fn setup() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("imgs")).unwrap();
    let kb = dir.path().join("kb.db");
    (dir, kb)
}

/// A knowledge base of some 20 pages.
fn real_kb(dir: &Path, kb: &Path) {
    let imgs = images(&dir.join("imgs"), "sample", 6);
    for i in 0..12 {
        learn(kb, &format!("entity {i}"), &imgs, &[]);
    }
}

#[test]
fn a_text_file() {
    let (dir, kb) = setup();
    std::fs::write(&kb, "this is a shopping list\n").unwrap();
    all_refuse(dir.path(), &kb, "is not a SQLite database");
}

#[test]
fn a_directory() {
    let (dir, _) = setup();
    let kb = dir.path().join("folder.db");
    std::fs::create_dir(&kb).unwrap();
    all_refuse(dir.path(), &kb, "is a directory");
}

#[test]
fn a_truncated_file() {
    let (dir, kb) = setup();
    real_kb(dir.path(), &kb);
    let len = std::fs::metadata(&kb).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&kb)
        .unwrap()
        .set_len(len / 2 + 100)
        .unwrap();
    all_refuse(dir.path(), &kb, "is damaged");
}

#[test]
fn a_corrupted_file() {
    let (dir, kb) = setup();
    real_kb(dir.path(), &kb);
    let mut bytes = std::fs::read(&kb).unwrap();
    let page = 4096;
    for (i, b) in bytes[2 * page..5 * page].iter_mut().enumerate() {
        *b = (i * 131 % 251) as u8;
    }
    std::fs::write(&kb, &bytes).unwrap();
    // Damage beyond what a read-only command reads may surface only on the pages it reads; the
    // commands that open for writing check the whole file first.
    let imgs = images(&dir.path().join("imgs"), "img", 1);
    let before = snapshot(dir.path());
    for args in [
        vec!["learn", "--kb", s(&kb), "--label", "x", s(&imgs[0])],
        vec!["kb", "forget", "--kb", s(&kb), "entity 1"],
        vec!["kb", "rename", "--kb", s(&kb), "entity 1", "y"],
        vec!["kb", "export", "--kb", s(&kb), "-"],
    ] {
        let line = fails(&args);
        assert!(line.contains("is damaged"), "{args:?}: {line}");
        assert!(snapshot(dir.path()) == before, "{args:?} changed the folder");
    }
}

/// The effective user id, from `id -u`.
fn euid() -> Option<u32> {
    let out = Command::new("id").arg("-u").output().ok()?;
    String::from_utf8(out.stdout).ok()?.trim().parse().ok()
}

/// `cogstereo` as user `nobody` where the tests run as root; as the current user otherwise.
/// `None` when that is not possible here (no setpriv, or nobody cannot run the binary).
fn unprivileged() -> Option<Command> {
    if euid()? != 0 {
        return Some(bin());
    }
    let try_it = |extra: &[&str]| {
        let mut c = Command::new("setpriv");
        c.args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            env!("CARGO_BIN_EXE_cogstereo"),
        ]);
        c.args(extra);
        c
    };
    match try_it(&["--version"]).output() {
        Ok(o) if o.status.success() => Some(try_it(&[])),
        _ => None,
    }
}

#[test]
fn permission_failures_are_named_and_read_only_files_still_recognise() {
    let (dir, kb) = setup();
    real_kb(dir.path(), &kb);
    let imgs = images(&dir.path().join("imgs"), "probe", 1);
    // The folder and images readable by anyone; the file not writable but by its owner.
    for p in [dir.path(), &dir.path().join("imgs")] {
        std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    std::fs::set_permissions(&kb, std::fs::Permissions::from_mode(0o444)).unwrap();
    let Some(_) = unprivileged() else {
        eprintln!("skipped: cannot run cogstereo as an unprivileged user here");
        return;
    };
    let as_user = |args: &[&str]| unprivileged().unwrap().args(args).output().unwrap();
    let before = snapshot(dir.path());

    let out = as_user(&["learn", "--kb", s(&kb), "--label", "x", s(&imgs[0])]);
    let line = assert_clean_failure(&out, "learn into a read-only file");
    assert!(
        line.contains("permission denied: cannot write") && line.contains(s(&kb)),
        "{line}"
    );
    let out = as_user(&["kb", "forget", "--kb", s(&kb), "entity 1"]);
    assert!(assert_clean_failure(&out, "forget").contains("permission denied"));

    // Read-only file in a folder this user cannot write: listing and recognition still work.
    let out = as_user(&["entities", "--kb", s(&kb), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 12);
    let out = as_user(&["recognize", "--kb", s(&kb), "--whole", "--json", s(&imgs[0])]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        snapshot(dir.path()) == before,
        "a refused or read-only command changed the folder"
    );

    // Unreadable: a clear error too.
    std::fs::set_permissions(&kb, std::fs::Permissions::from_mode(0o000)).unwrap();
    let out = as_user(&["kb", "list", "--kb", s(&kb)]);
    let line = assert_clean_failure(&out, "list an unreadable file");
    assert!(line.contains("permission denied: cannot read"), "{line}");
    std::fs::set_permissions(&kb, std::fs::Permissions::from_mode(0o644)).unwrap();
    ok(&["kb", "stats", "--kb", s(&kb)]);
}
