//! Matching one 64 x 64 window over 64 disparities with each method (targets: forward
//! 50 us, inverse 1 ms), the default voting matcher on the window shapes of the evaluation, and
//! preparing a pair (`StereoMatcher::new`).

mod common;

use cogstereo::matching::{MatchConfig, MatchMethod, StereoMatcher};
use cogstereo::Rect;
use common::floor_ratio::{bench_floor, criterion, load, print_ratios};
use common::workload;
use criterion::{black_box, BenchmarkId, Throughput};

fn main() {
    let work = load();
    let mut c = criterion();
    bench_floor(&mut c, &work);
    let (left, right) = (&work.left, &work.right);
    let config = MatchConfig {
        max_disparity: Some(workload::MATCH_DISPARITIES),
        ..MatchConfig::default()
    };

    let mut g = c.benchmark_group("prepare");
    g.throughput(Throughput::Elements(2 * work.pixels() as u64));
    g.bench_function("pair", |b| {
        b.iter(|| StereoMatcher::new(left, right, None, config).map(drop))
    });
    g.finish();

    let matcher = match StereoMatcher::new(left, right, None, config) {
        Ok(m) => m,
        Err(e) => panic!("matcher: {e}"),
    };
    let window = work.match_window();
    let mut g = c.benchmark_group("match-64");
    g.throughput(Throughput::Elements((workload::MATCH_DISPARITIES + 1) as u64));
    for method in MatchMethod::ALL {
        g.bench_function(BenchmarkId::new("method", method.name()), |b| {
            b.iter(|| matcher.match_with(method, black_box(window), None))
        });
    }
    g.finish();

    // Voting on the shapes the evaluation's windows take: k = 28 strips, k = 8 cells, the window.
    let (w, h) = (left.width(), left.height());
    let shapes = [
        ("64x64", window),
        ("strip-27x500", Rect::new(w / 2, 0, w / 27, h)),
        ("cell-185x125", Rect::new(w / 2, h / 4, w / 4, h / 4)),
    ];
    let mut g = c.benchmark_group("voting");
    for (name, rect) in shapes {
        g.throughput(Throughput::Elements(rect.area() as u64));
        g.bench_function(BenchmarkId::new("window", name), |b| {
            b.iter(|| matcher.match_with(MatchMethod::Voting, black_box(rect), None))
        });
    }
    g.finish();

    c.final_summary();
    let mut ids = vec!["prepare/pair".to_string()];
    ids.extend(MatchMethod::ALL.iter().map(|m| format!("match-64/method/{}", m.name())));
    ids.extend(shapes.iter().map(|(n, _)| format!("voting/window/{n}")));
    print_ratios(&ids);
}
