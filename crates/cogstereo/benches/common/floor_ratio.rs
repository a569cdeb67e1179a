//! The floor benchmark every bench file runs, and the table of each benchmark's median as a
//! multiple of it, read back from criterion's own estimates after the run.

use super::workload;
use criterion::{Criterion, Throughput};
use std::path::PathBuf;

/// The pair every benchmark runs on (see [`workload::load_or_synthetic`]), saying so when it is
/// the synthetic stand-in.
pub fn load() -> workload::Workload {
    match workload::load_or_synthetic(&workload::default_dataset()) {
        Ok((work, why)) => {
            if let Some(why) = why {
                eprintln!("note: {why}");
            }
            work
        }
        Err(e) => panic!("cannot load the benchmark workload: {e}"),
    }
}

/// Criterion group and function of the floor.
pub const FLOOR_GROUP: &str = "floor";
pub const FLOOR_FUNCTION: &str = "3x3-both-images";

/// Short runs: the machine is shared, so medians over a few seconds are what we can get.
pub fn criterion() -> Criterion {
    Criterion::default()
        .sample_size(15)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2))
        .configure_from_args()
}

/// The pixel-reading floor: one 3x3 filtering pass over the three channels of both images.
pub fn bench_floor(c: &mut Criterion, work: &workload::Workload) {
    let mut g = c.benchmark_group(FLOOR_GROUP);
    g.throughput(Throughput::Elements(2 * work.pixels() as u64));
    g.bench_function(FLOOR_FUNCTION, |b| b.iter(|| workload::floor(&work.left, &work.right)));
    g.finish();
}

/// Where criterion keeps its estimates: `$CRITERION_HOME`, `$CARGO_TARGET_DIR/criterion`, else the
/// `criterion` folder of the target directory this benchmark runs from.
fn criterion_dir() -> Option<PathBuf> {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return Some(PathBuf::from(home));
    }
    if let Some(target) = std::env::var_os("CARGO_TARGET_DIR") {
        return Some(PathBuf::from(target).join("criterion"));
    }
    // target/<profile>/deps/<bench>: three levels up is the target directory.
    let exe = std::env::current_exe().ok()?;
    Some(exe.ancestors().nth(3)?.join("criterion"))
}

/// The median (ns) criterion estimated for `id` ("group/function" or "group/function/parameter").
fn median_ns(dir: &std::path::Path, id: &str) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join(id).join("new").join("estimates.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["median"]["point_estimate"].as_f64()
}

/// Prints each benchmark's median and its ratio to the floor's (both measured in this run).
pub fn print_ratios(ids: &[String]) {
    let Some(dir) = criterion_dir() else { return };
    let Some(floor) = median_ns(&dir, &format!("{FLOOR_GROUP}/{FLOOR_FUNCTION}")) else {
        println!(
            "floor ratios: no floor estimate in {} (run without a filter)",
            dir.display()
        );
        return;
    };
    println!("\nmedians against the pixel-reading floor ({:.3} ms):", floor / 1e6);
    println!("| benchmark | median ms | x floor |");
    println!("|---|---:|---:|");
    for id in ids {
        if let Some(ns) = median_ns(&dir, id) {
            println!("| {id} | {:.4} | {:.3} |", ns / 1e6, ns / floor);
        }
    }
}
