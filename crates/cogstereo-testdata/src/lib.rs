//! Where the real data lives, for the tests of every crate of the workspace.
//!
//! Tests on real data are `#[ignore]`d so that `cargo test` passes on a fresh clone; `.ci/run` runs
//! them with `--ignored` and `COGSTEREO_REQUIRE_DATA=1`, which turns a missing dataset into a
//! failure instead of a skip. The data is `$COGSTEREO_DATA`, else `../shared/data` beside the
//! checkout (see the README, "Data"). Also the tests' small deterministic generator, [`Rng`].

mod rng;

pub use rng::Rng;

use std::path::PathBuf;

/// `$COGSTEREO_DATA`, else `../shared/data` beside the workspace.
pub fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("COGSTEREO_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    if dir.is_dir() {
        Some(dir)
    } else if std::env::var_os("COGSTEREO_REQUIRE_DATA").is_some() {
        panic!(
            "real data required but {} is missing: set COGSTEREO_DATA or see README 'Data'",
            dir.display()
        );
    } else {
        eprintln!("skipping: no real data at {}", dir.display());
        None
    }
}

/// A dataset folder under the data dir; `None` (skip) or a panic when required and missing.
pub fn dataset(name: &str) -> Option<PathBuf> {
    let d = data_dir()?.join(name);
    if d.is_dir() {
        Some(d)
    } else if std::env::var_os("COGSTEREO_REQUIRE_DATA").is_some() {
        panic!("real data required but dataset {} is missing", d.display());
    } else {
        None
    }
}

/// The reference folder beside the data (`../shared/reference`).
pub fn reference_dir() -> Option<PathBuf> {
    let d = data_dir()?.join("../reference");
    d.is_dir().then_some(d)
}

/// Whether the program `name` (such as `ffmpeg`) runs (`name -version`). Missing, a test that
/// needs it skips with a note (a fresh clone's `cargo test` needs no extra system tools), or
/// panics under `COGSTEREO_REQUIRE_DATA`, as `.ci/run` installs it. `install` says how.
pub fn program(name: &str, install: &str) -> bool {
    let runs = std::process::Command::new(name)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if runs {
        true
    } else if std::env::var_os("COGSTEREO_REQUIRE_DATA").is_some() {
        panic!("{name} is required but not installed: {install}");
    } else {
        eprintln!("skipping: {name} is not installed ({install})");
        false
    }
}
