//! Recognition (Eq. 18-19): one feature vector against 1, 10 and 100 entities of 10 nodes (target:
//! 10 us for 100 x 10), and scene recognition of the left image with 10 learnt entities.

mod common;

use cogstereo::features::{extract_sample, FeatureConfig};
use cogstereo::recognition::{detect, recognize, RecognitionConfig, Recognizer};
use cogstereo::sampling::SamplingConfig;
use cogstereo::Rect;
use common::floor_ratio::{bench_floor, criterion, load, print_ratios};
use common::workload;
use criterion::{black_box, BenchmarkId, Throughput};

const ENTITY_COUNTS: [usize; 3] = [1, 10, 100];

fn main() {
    let work = load();
    let mut c = criterion();
    bench_floor(&mut c, &work);
    let left = &work.left;
    let fc = FeatureConfig::default();
    let centre = Rect::new(left.width() / 4, left.height() / 4, left.width() / 2, left.height() / 2);
    let (vector, many) = match (
        extract_sample(left, centre, &fc),
        workload::many_entities(left, workload::RECOGNITION_ENTITIES, workload::RECOGNITION_NODES, &fc),
    ) {
        (Ok(v), Ok(m)) => (v, m),
        (Err(e), _) | (_, Err(e)) => panic!("workload: {e}"),
    };
    let config = RecognitionConfig::default();

    let mut g = c.benchmark_group("recognize");
    for n in ENTITY_COUNTS {
        let cognizers = &many[..n.min(many.len())];
        g.throughput(Throughput::Elements((n * workload::RECOGNITION_NODES) as u64));
        g.bench_function(BenchmarkId::new("nodes-x10", n), |b| {
            b.iter(|| recognize(black_box(cognizers), &vector, &config))
        });
        // Prepared once, as `detect` does for a scene's samples.
        let recognizer = match Recognizer::new(cognizers, &config) {
            Ok(r) => r,
            Err(e) => panic!("recognizer: {e}"),
        };
        g.bench_function(BenchmarkId::new("prepared-nodes-x10", n), |b| {
            b.iter(|| recognizer.best(black_box(&vector)))
        });
    }
    // The worst case: with p_min 0 no node can be skipped, every distance is summed in full.
    let no_floor = RecognitionConfig { p_min: 0.0, ..config };
    let recognizer = match Recognizer::new(&many, &no_floor) {
        Ok(r) => r,
        Err(e) => panic!("recognizer: {e}"),
    };
    g.bench_function("prepared-nodes-x10-p-min-0/100", |b| {
        b.iter(|| recognizer.best(black_box(&vector)))
    });
    g.finish();

    let entities = match workload::learn_entities(left, workload::LOCATE_ENTITIES, &fc) {
        Ok(e) => e,
        Err(e) => panic!("entities: {e}"),
    };
    let mut g = c.benchmark_group("detect");
    g.throughput(Throughput::Elements(work.pixels() as u64));
    g.bench_function("k28-10-entities", |b| {
        b.iter(|| detect(left, &entities, &SamplingConfig::default(), &config))
    });
    g.finish();

    c.final_summary();
    let mut ids: Vec<String> = ENTITY_COUNTS
        .iter()
        .flat_map(|n| {
            [
                format!("recognize/nodes-x10/{n}"),
                format!("recognize/prepared-nodes-x10/{n}"),
            ]
        })
        .collect();
    ids.push("recognize/prepared-nodes-x10-p-min-0/100".into());
    ids.push("detect/k28-10-entities".into());
    print_ratios(&ids);
}
