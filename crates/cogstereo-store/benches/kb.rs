//! Knowledge base benchmarks and their targets:
//! - `load`: open a knowledge base of 1,000 entities x 10 nodes x 48 features (10 samples per
//!   node) read-only and load its cognizers: target < 50 ms;
//! - `learn`: one session of 10 samples, features included (crop, resize to 32 x 32, hybrid
//!   features), committed durably (WAL, synchronous = FULL): target < 20 ms.
//!
//! Run with `cargo bench -p cogstereo-store --bench kb`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::{CognitionConfig, Node};
use cogstereo::features::{extract_sample, FeatureConfig, FeatureVector};
use cogstereo::{ColorImage, Rect};
use cogstereo_store::{
    content_hash, ExportEntity, ExportSample, ExportSession, KbExport, KnowledgeBase, NewSession, SampleProvenance,
    EXPORT_FORMAT, EXPORT_VERSION,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;

const ENTITIES: usize = 1_000;
const NODES_PER_ENTITY: usize = 10;
const SAMPLES_PER_NODE: usize = 10;
const SESSION_SAMPLES: usize = 10;
/// Odd sizes, to hit the tails of the feature loops.
const IMAGE_W: usize = 67;
const IMAGE_H: usize = 45;

/// A deterministic value in [0, 255) from two indices.
fn value(a: usize, b: usize) -> f64 {
    ((a.wrapping_mul(2_654_435_761) ^ b.wrapping_mul(40_503)) % 25_500) as f64 / 100.0
}

/// The knowledge base of the load target, written in one import.
fn big_kb(path: &Path) {
    let config = FeatureConfig::default();
    let dim = config.len();
    let hash = content_hash(b"bench");
    let entities = (0..ENTITIES)
        .map(|e| ExportEntity {
            label: format!("entity {e:04}"),
            created_unix_ms: 1_700_000_000_000,
            notes: String::new(),
            sessions: (0..NODES_PER_ENTITY)
                .map(|n| {
                    let id = e * NODES_PER_ENTITY + n;
                    let samples: Vec<FeatureVector> = (0..SAMPLES_PER_NODE)
                        .map(|j| FeatureVector((0..dim).map(|i| value(id * 31 + j, i)).collect()))
                        .collect();
                    ExportSession {
                        uid: format!("{id:032x}"),
                        created_unix_ms: 1_700_000_000_000 + id as i64,
                        preset: "default".into(),
                        features: config,
                        negative: false,
                        node: Node::from_session("bench", &samples, &CognitionConfig::default())
                            .expect("a valid session"),
                        samples: samples
                            .into_iter()
                            .enumerate()
                            .map(|(j, features)| ExportSample {
                                created_unix_ms: 1_700_000_000_000,
                                sample: SampleProvenance {
                                    source: format!("data/{e}/{n}/{j}.png"),
                                    crop: Some(Rect::new(1, 2, 30, 40)),
                                    content_hash: hash.clone(),
                                    features,
                                },
                            })
                            .collect(),
                    }
                })
                .collect(),
        })
        .collect();
    let data = KbExport {
        format: EXPORT_FORMAT.into(),
        version: EXPORT_VERSION,
        entities,
    };
    let mut kb = KnowledgeBase::open(path).expect("open");
    kb.import(&data, Path::new("bench")).expect("import");
}

fn load(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("big.db");
    big_kb(&path);
    let mut g = c.benchmark_group("kb");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.bench_function("load 1000x10x48 read-only", |b| {
        b.iter(|| {
            let kb = KnowledgeBase::open_read_only(&path).expect("open");
            let cognizers = kb.stored_cognizers().expect("load");
            assert_eq!(cognizers.len(), ENTITIES);
            cognizers
        })
    });
    g.bench_function("open 1000x10x48 read-write (integrity check)", |b| {
        b.iter(|| KnowledgeBase::open(&path).expect("open"))
    });
    g.finish();
}

fn learn(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut kb = KnowledgeBase::open(&dir.path().join("learn.db")).expect("open");
    let config = FeatureConfig::default();
    let images: Vec<ColorImage> = (0..SESSION_SAMPLES)
        .map(|s| {
            let planes = std::array::from_fn(|ch| {
                (0..IMAGE_W * IMAGE_H)
                    .map(|p| value(p + 1000 * s, ch) as f32)
                    .collect::<Vec<f32>>()
            });
            ColorImage::from_planes(IMAGE_W, IMAGE_H, planes).expect("an image")
        })
        .collect();
    let crop = Rect::new(3, 2, 48, 40);
    let hashes: Vec<String> = (0..SESSION_SAMPLES).map(|s| content_hash(&s.to_le_bytes())).collect();
    let mut g = c.benchmark_group("kb");
    g.sample_size(50);
    g.bench_function("learn a session of 10 samples, features included", |b| {
        b.iter(|| {
            let samples: Vec<SampleProvenance> = images
                .iter()
                .zip(&hashes)
                .map(|(img, hash)| SampleProvenance {
                    source: "bench.png".into(),
                    crop: Some(crop),
                    content_hash: hash.clone(),
                    features: extract_sample(img, crop, &config).expect("features"),
                })
                .collect();
            let vectors: Vec<FeatureVector> = samples.iter().map(|s| s.features.clone()).collect();
            let node = Node::from_session("bench", &vectors, &CognitionConfig::default()).expect("node");
            kb.learn_session(&NewSession {
                label: "bench".into(),
                preset: "default".into(),
                features: config,
                node,
                negative: false,
                samples,
            })
            .expect("learn")
        })
    });
    g.finish();
}

criterion_group!(benches, load, learn);
criterion_main!(benches);
