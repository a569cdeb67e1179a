//! Top-down sampling (Eq. 1) and the resize to the standard 32 x 32: one sample of several
//! shapes, and every sample up to k = 28.

mod common;

use cogstereo::sampling::{resize, top_down, SampleSize, SamplingConfig};
use cogstereo::Rect;
use common::floor_ratio::{bench_floor, criterion, load, print_ratios};
use criterion::{black_box, BenchmarkId, Throughput};

fn main() {
    let work = load();
    let mut c = criterion();
    bench_floor(&mut c, &work);
    let left = &work.left;
    let (w, h) = (left.width(), left.height());
    let size = SampleSize::square(32);

    let mut g = c.benchmark_group("sampling");
    let rects = top_down(w, h, &SamplingConfig::default());
    g.throughput(Throughput::Elements(rects.len() as u64));
    g.bench_function("top-down-k28", |b| {
        b.iter(|| top_down(black_box(w), h, &SamplingConfig::default()))
    });
    g.finish();

    // The shapes k = 28 produces: the whole image, a quarter, a 1 x 28 strip, a 28 x 1 band.
    let shapes = [
        ("whole", Rect::new(0, 0, w, h)),
        ("quarter", Rect::new(w / 4, h / 4, w / 2, h / 2)),
        ("strip-1x28", Rect::new(w / 2, 0, w / 28, h)),
        ("band-28x1", Rect::new(0, h / 2, w, h / 28)),
    ];
    let mut g = c.benchmark_group("resize");
    for (name, rect) in shapes {
        g.throughput(Throughput::Elements(rect.area() as u64));
        g.bench_function(BenchmarkId::new("to-32", name), |b| {
            b.iter(|| resize(left, black_box(rect), size))
        });
    }
    g.throughput(Throughput::Elements(rects.len() as u64));
    g.bench_function("all-k28", |b| {
        b.iter(|| {
            for s in &rects {
                black_box(resize(left, s.rect, size).ok());
            }
        })
    });
    g.finish();

    c.final_summary();
    let mut ids = vec!["sampling/top-down-k28".to_string()];
    ids.extend(shapes.iter().map(|(n, _)| format!("resize/to-32/{n}")));
    ids.push("resize/all-k28".into());
    print_ratios(&ids);
}
