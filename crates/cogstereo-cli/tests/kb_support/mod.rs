//! Helpers of the knowledge-base CLI tests: the built binary, synthetic images, snapshots.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `cogstereo` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cogstereo"))
}

/// Runs `cogstereo ARGS` and returns its output.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("cannot start cogstereo")
}

/// Runs `cogstereo ARGS`, asserts success and returns stdout.
pub fn ok(args: &[&str]) -> String {
    let out = run(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "cogstereo {args:?} failed: {stderr}");
    String::from_utf8(out.stdout).expect("stdout is UTF-8")
}

/// Runs `cogstereo ARGS`, asserts a clean failure (non-zero exit, one `error:` line, no panic)
/// and returns that line.
pub fn fails(args: &[&str]) -> String {
    let out = run(args);
    assert_clean_failure(&out, &format!("{args:?}"))
}

pub fn assert_clean_failure(out: &Output, what: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "{what} succeeded: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(
        out.status.code(),
        Some(1),
        "{what}: exit status {:?}: {stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "{what} panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: not one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{what}: {stderr}");
    lines[0].to_string()
}

/// Writes a `w` x `h` PNG whose colours depend on `seed`, so that images differ.
pub fn write_png(path: &Path, w: u32, h: u32, seed: u32) {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let v = |k: u32| ((x * (3 + k) + y * (5 + seed) + seed * 37 + k * 11) % 256) as u8;
        image::Rgb([v(0), v(1), v(2)])
    });
    img.save(path).expect("cannot write a test image");
}

/// `n` distinct 40 x 30 images in `dir`, named `{stem}{i}.png`.
pub fn images(dir: &Path, stem: &str, n: u32) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let p = dir.join(format!("{stem}{i}.png"));
            write_png(&p, 40, 30, i + 100 * stem.len() as u32);
            p
        })
        .collect()
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// `learn --kb KB --label LABEL IMAGES...` with extra arguments; returns stdout.
pub fn learn(kb: &Path, label: &str, imgs: &[PathBuf], extra: &[&str]) -> String {
    let mut args = vec!["learn", "--kb", s(kb), "--label", label];
    args.extend_from_slice(extra);
    args.extend(imgs.iter().map(|p| s(p)));
    ok(&args)
}

/// Every file of `dir` with its bytes, sorted: to show that a command changed nothing.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .expect("cannot list the folder")
        .map(|e| e.expect("cannot list the folder").path())
        .filter(|p| p.is_file())
        .map(|p| {
            let b = std::fs::read(&p).expect("cannot read a file");
            (p, b)
        })
        .collect();
    out.sort();
    out
}

/// The export of a knowledge base, through the CLI.
pub fn export(kb: &Path) -> serde_json::Value {
    serde_json::from_str(&ok(&["kb", "export", "--kb", s(kb), "-"])).expect("the export is JSON")
}

/// The deterministic generator of the kill points and delays.
#[allow(unused_imports)]
pub use cogstereo_testdata::Rng;

/// The first `frames` frames of the drifting buoy (it approaches slowly) as
/// `DIR/stream/left/%03d.png` and `DIR/stream/right/%03d.png`, its `DIR/calib.txt`, and the red
/// buoy's box in each left frame.
pub fn drifting_buoy(dir: &Path, frames: usize) -> Vec<Option<cogstereo::Rect>> {
    use cogstereo::synthetic::{ObjectKind, Sequence, SequenceConfig};
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    for side in ["left", "right"] {
        std::fs::create_dir_all(dir.join("stream").join(side)).unwrap();
    }
    (0..frames.min(seq.len()))
        .map(|i| {
            let f = seq.frame(i).unwrap();
            f.scene.left.save(dir.join(format!("stream/left/{i:03}.png"))).unwrap();
            f.scene
                .right
                .save(dir.join(format!("stream/right/{i:03}.png")))
                .unwrap();
            if i == 0 {
                cogstereo::geometry::write_middlebury(dir.join("calib.txt"), &f.scene.rig).unwrap();
            }
            f.rect_of(ObjectKind::RedBuoy)
        })
        .collect()
}
