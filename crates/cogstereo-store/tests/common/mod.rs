//! Shared helpers of the store's integration tests: synthetic sessions, no images needed.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::{CognitionConfig, Node};
use cogstereo::features::{FeatureConfig, FeatureVector};
use cogstereo::Rect;
use cogstereo_store::{content_hash, KnowledgeBase, NewSession, SampleProvenance};
use std::path::{Path, PathBuf};

pub use cogstereo_testdata::Rng;

/// A session of `n` samples of `config`'s length, scattered around a centre set by `seed`.
pub fn session(label: &str, n: usize, seed: u64, config: FeatureConfig) -> NewSession {
    let mut rng = Rng(seed);
    let dim = config.len();
    let centre: Vec<f64> = (0..dim).map(|_| 255.0 * rng.unit()).collect();
    let vectors: Vec<FeatureVector> = (0..n)
        .map(|_| FeatureVector(centre.iter().map(|c| c + 10.0 * (rng.unit() - 0.5)).collect()))
        .collect();
    let node = Node::from_session(label, &vectors, &CognitionConfig::default()).unwrap();
    let samples = vectors
        .into_iter()
        .enumerate()
        .map(|(j, features)| SampleProvenance {
            source: format!("images/{label}-{seed}-{j}.png"),
            crop: (j % 2 == 0).then(|| Rect::new(j, 2 * j, 16 + j, 20)),
            content_hash: content_hash(format!("{label}{seed}{j}").as_bytes()),
            features,
        })
        .collect();
    NewSession {
        label: label.into(),
        preset: "default".into(),
        features: config,
        node,
        negative: false,
        samples,
    }
}

/// A temporary folder and a knowledge base path inside it.
pub fn temp_kb() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("kb.db");
    (dir, path)
}

/// A knowledge base with two labels, three sessions and one counter-example.
pub fn filled_kb(path: &Path) -> KnowledgeBase {
    let mut kb = KnowledgeBase::open(path).unwrap();
    let cfg = FeatureConfig::default();
    kb.learn_session(&session("buoy", 3, 1, cfg)).unwrap();
    kb.learn_session(&session("buoy", 2, 2, cfg)).unwrap();
    kb.learn_session(&session("placard", 4, 3, cfg)).unwrap();
    let mut neg = session("buoy", 2, 4, cfg);
    neg.negative = true;
    kb.learn_session(&neg).unwrap();
    kb
}

/// Every file in `dir` with its length and SHA-256: to show that a failed open changed nothing.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, u64, String)> {
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b.len() as u64, content_hash(&b))
        })
        .collect();
    out.sort();
    out
}
