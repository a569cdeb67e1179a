//! The full pipeline, `locate`, on the pair: k <= 28, 10 learnt entities, every detection matched
//! and placed in 3D (target: 20 ms on one thread, 12 ms on two).

mod common;

use cogstereo::pipeline::{locate, Preset};
use common::floor_ratio::{bench_floor, criterion, load, print_ratios};
use common::workload;
use criterion::{black_box, BenchmarkId, Throughput};

const THREADS: [usize; 2] = [1, 2];

fn main() {
    let work = load();
    let mut c = criterion();
    bench_floor(&mut c, &work);
    let config = Preset::Default.config();
    let entities = match workload::learn_entities(&work.left, workload::LOCATE_ENTITIES, &config.features) {
        Ok(e) => e,
        Err(e) => panic!("entities: {e}"),
    };
    let mut g = c.benchmark_group("locate");
    g.throughput(Throughput::Elements(work.pixels() as u64));
    for threads in THREADS {
        let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(p) => p,
            Err(e) => panic!("thread pool: {e}"),
        };
        g.bench_function(BenchmarkId::new("threads", threads), |b| {
            b.iter(|| {
                pool.install(|| {
                    locate(
                        &work.left,
                        &work.right,
                        work.rig.as_ref(),
                        black_box(&entities),
                        &config,
                    )
                })
            })
        });
    }
    g.finish();

    c.final_summary();
    let ids: Vec<String> = THREADS.iter().map(|t| format!("locate/threads/{t}")).collect();
    print_ratios(&ids);
}
