//! `cogstereo bench --stream SOURCE`, the stream's profile: it is played `--runs` times as
//! `cogstereo run --json` plays it ([`run::play`], its lines thrown away), and per stage the
//! median, min and max per frame of the times the stream loop measured ([`StageTimes`]), over
//! every processed frame of every run; besides, the wall time per frame of each whole run
//! (opening the source and the knowledge base included).

use super::workload;
use crate::commands::run;
use crate::output;
use cogstereo_stream::StageTimes;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// How a stage's time is read from a frame's times.
type StageOf = fn(&StageTimes) -> f64;

/// The stages in the order of the table.
const STAGES: [(&str, StageOf); 8] = [
    ("decode", |t| t.decode_ms),
    ("rectify", |t| t.rectify_ms),
    ("detect", |t| t.detect_ms),
    ("match", |t| t.match_ms),
    ("match_tables", |t| t.match_tables_ms),
    ("track", |t| t.track_ms),
    ("output", |t| t.output_ms),
    ("total", |t| t.total_ms),
];

/// Median, min and max of one quantity, in ms.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

impl Spread {
    /// Prints `rows` as a Markdown table of median, min and max.
    pub fn print_table(rows: &[(&str, &Spread)]) {
        println!("| stage | median ms | min ms | max ms |");
        println!("|---|---:|---:|---:|");
        for (name, s) in rows {
            println!("| {name} | {:.2} | {:.2} | {:.2} |", s.median_ms, s.min_ms, s.max_ms);
        }
    }

    /// Median, min and max of `values` (ms).
    pub fn of(mut values: Vec<f64>) -> Self {
        let (median_ms, min_ms, max_ms) = workload::summary(&mut values);
        Self {
            median_ms,
            min_ms,
            max_ms,
        }
    }
}

/// What `bench --stream --json` prints.
#[derive(Debug, Serialize)]
pub struct Profile {
    pub source: String,
    pub threads: usize,
    pub runs: usize,
    /// Frames the source lists (after --max-frames), and processed per run.
    pub frames: usize,
    pub processed: usize,
    /// Per stage, over every processed frame of every run.
    pub stages: BTreeMap<&'static str, Spread>,
    /// Each run's summary median (`cogstereo run`'s "ms per frame (median)"), over the runs.
    pub summary_median: Spread,
    /// Each whole run's wall time divided by its processed frames, over the runs.
    pub wall_per_frame: Spread,
}

/// Plays the stream `runs` times in a pool of `threads` threads and prints the profile.
pub fn profile(args: run::StreamBenchArgs, threads: usize, runs: usize, json: bool) -> anyhow::Result<()> {
    let source = args
        .stream
        .as_ref()
        .map_or_else(String::new, |p| p.display().to_string());
    let Some(args) = args.run_args(threads) else {
        anyhow::bail!("--stream needs --kb");
    };
    let stop = AtomicBool::new(false);
    let (mut frames, mut processed) = (0, 0);
    let (mut per_frame, mut medians, mut walls) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        let start = Instant::now();
        let summary = run::in_pool(Some(threads), || run::play(&args, &mut std::io::sink(), &stop))?;
        let wall_ms = start.elapsed().as_secs_f64() * 1e3;
        if summary.processed == 0 {
            anyhow::bail!("{source}: no frame was processed");
        }
        (frames, processed) = (summary.frames, summary.processed);
        walls.push(wall_ms / summary.processed as f64);
        medians.push(summary.ms_per_frame.median);
        per_frame.extend(summary.stages);
    }
    let stages = STAGES
        .iter()
        .map(|(name, get)| (*name, Spread::of(per_frame.iter().map(get).collect())))
        .collect();
    let profile = Profile {
        source,
        threads,
        runs,
        frames,
        processed,
        stages,
        summary_median: Spread::of(medians),
        wall_per_frame: Spread::of(walls),
    };
    if json {
        return output::json_line(&profile);
    }
    println!(
        "{}: {} of {} frames processed, {} thread(s), {} runs",
        profile.source, profile.processed, profile.frames, profile.threads, profile.runs
    );
    let mut rows: Vec<(&str, &Spread)> = STAGES.iter().map(|(name, _)| (*name, &profile.stages[name])).collect();
    rows.push(("summary median (per run)", &profile.summary_median));
    rows.push(("wall per frame (per run)", &profile.wall_per_frame));
    Spread::print_table(&rows);
    Ok(())
}
