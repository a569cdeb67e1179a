//! Feature extraction: one 32 x 32 sample (time domain, frequency domain, hybrid) and every
//! top-down sample of the left image up to k = 28, resized first (targets: 10 us, 30 us;
//! 8 ms, 25 ms).

mod common;

use cogstereo::features::{extract_native, extract_sample, frequency, spatial, Domain, FeatureConfig};
use cogstereo::sampling::{resize, top_down, SampleSize, SamplingConfig};
use cogstereo::Rect;
use common::floor_ratio::{bench_floor, criterion, load, print_ratios};
use criterion::{black_box, BenchmarkId, Throughput};

const SIDE: usize = 32;

fn main() {
    let work = load();
    let mut c = criterion();
    bench_floor(&mut c, &work);
    let left = &work.left;
    let centre = Rect::new(left.width() / 4, left.height() / 4, left.width() / 2, left.height() / 2);
    let sample = match resize(left, centre, SampleSize::square(SIDE)) {
        Ok(s) => s,
        Err(e) => panic!("resize: {e}"),
    };

    let mut g = c.benchmark_group("features-32");
    g.throughput(Throughput::Elements((SIDE * SIDE) as u64));
    for domain in [Domain::Time, Domain::Frequency, Domain::Hybrid] {
        g.bench_function(BenchmarkId::new("extract", domain.name()), |b| {
            b.iter(|| extract_native(black_box(&sample), domain))
        });
    }
    g.bench_function("time-matrices", |b| {
        b.iter(|| spatial::time_matrices(black_box(&sample)))
    });
    g.bench_function("dft2", |b| {
        b.iter(|| frequency::dft2(black_box(sample.plane(0)), SIDE, SIDE))
    });
    g.finish();

    let samples = top_down(left.width(), left.height(), &SamplingConfig::default());
    let mut g = c.benchmark_group("features-all");
    g.throughput(Throughput::Elements(samples.len() as u64));
    for domain in [Domain::Time, Domain::Hybrid] {
        let fc = FeatureConfig {
            domain,
            ..FeatureConfig::default()
        };
        g.bench_function(BenchmarkId::new("k28", domain.name()), |b| {
            b.iter(|| {
                for s in &samples {
                    black_box(extract_sample(left, s.rect, &fc).ok());
                }
            })
        });
    }
    g.finish();

    c.final_summary();
    let mut ids: Vec<String> = ["time", "frequency", "hybrid"]
        .iter()
        .map(|d| format!("features-32/extract/{d}"))
        .collect();
    ids.extend(["features-32/time-matrices".into(), "features-32/dft2".into()]);
    ids.extend(["time", "hybrid"].iter().map(|d| format!("features-all/k28/{d}")));
    print_ratios(&ids);
}
