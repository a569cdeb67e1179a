//! `cogstereo bench`: a quick timing table of each stage of the pipeline on a stereo pair.
//!
//! Every stage runs `--runs` times inside a rayon pool of `--threads` threads; the table gives the
//! median, min and max per operation, and each median as a multiple of the pixel-reading floor
//! (one 3x3 filtering pass over both images, see [`workload::floor`]). Stages shorter than
//! [`MIN_RUN_MS`] are repeated within a run and reported per operation. The workload (the pair,
//! the learnt entities, the 64 x 64 window) is the criterion benchmarks' own: `benches/common`.

mod memory;
mod scaling;
mod stream;
mod synthetic;
#[path = "../../../cogstereo/benches/common/workload.rs"]
#[allow(dead_code)]
mod workload;

use crate::output;
use anyhow::Context;
use cogstereo::features::{extract_each, extract_native, extract_sample, Domain, FeatureConfig};
use cogstereo::matching::{MatchConfig, MatchMethod, StereoMatcher, TableConfig};
use cogstereo::pipeline::{locate, PipelineConfig, Preset};
use cogstereo::recognition::{detect, RecognitionConfig, Recognizer};
use cogstereo::sampling::{resize, top_down, SampleSize, SamplingConfig, DEFAULT_MAX_K};
use cogstereo::Rect;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

/// Runs per stage by default: enough for a stable median on a shared machine.
pub const DEFAULT_RUNS: usize = 11;
/// A run shorter than this repeats its operation until it lasts this long (ms).
pub const MIN_RUN_MS: f64 = 20.0;
/// At most this many operations per run.
const MAX_REPS: usize = 100_000;
/// The name of the full-pipeline stage (the issue asks for it by name).
pub const LOCATE: &str = "locate";
/// The name of the floor stage.
pub const FLOOR: &str = "floor";

#[derive(clap::Args)]
pub struct Args {
    /// A Middlebury folder (im0.png, im1.png, calib.txt). Default: Motorcycle under $COGSTEREO_DATA or
    /// ../shared/data; without a pair there, a synthetic scene of Motorcycle's size.
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Threads of the rayon pool every stage runs in.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed runs per stage (the table gives their median, min and max).
    #[arg(long, default_value_t = DEFAULT_RUNS)]
    runs: usize,
    /// Only these stages (comma-separated names; the floor always runs).
    #[arg(long)]
    stages: Option<String>,
    /// Largest k of the top-down sampling in the sampling, features, detect and locate stages.
    #[arg(long, default_value_t = DEFAULT_MAX_K)]
    max_k: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Instead of the table, measure how the cost grows (max_k 1-40, image size 0.25x-2x, 1-1000
    /// entities, 1-2 threads; peak memory at 0.5x-5.7x) and write PNG plots and `scaling.md` into
    /// this folder.
    #[arg(long, value_name = "DIR")]
    scaling: Option<PathBuf>,
    /// With --scaling: only these figures (comma-separated: max_k, image_size, entities, threads,
    /// memory), their tables written to `scaling-NAMES.md`.
    #[arg(long, requires = "scaling", value_delimiter = ',')]
    series: Option<Vec<String>>,
    /// One point of the memory series, OP@SCALE: run by `--scaling` in a child process, prints
    /// the peak in MB.
    #[arg(long, hide = true)]
    memory_point: Option<String>,
    #[command(flatten)]
    stream: super::run::StreamBenchArgs,
    /// Instead of the table, time a synthetic stream of 10 entities at 752 x 480 (each taught
    /// from its box on the first frame) through the stream's per-frame pipeline, FRAMES frames.
    #[arg(long, value_name = "FRAMES", num_args = 0..=1, default_missing_value = synthetic::DEFAULT_FRAMES_ARG, conflicts_with = "stream")]
    synthetic_stream: Option<usize>,
}

/// The timings of one stage, per operation.
#[derive(Debug, Clone, Serialize)]
pub struct StageTiming {
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
    pub runs: usize,
    /// Operations per timed run (1 unless the stage is shorter than [`MIN_RUN_MS`]).
    pub ops_per_run: usize,
    /// The median as a multiple of the floor's median.
    pub floor_ratio: f64,
    /// The median as a share of `locate`'s (the whole frame), where it was timed.
    pub locate_share: Option<f64>,
    /// What one operation is.
    pub what: &'static str,
}

#[derive(Serialize)]
struct Report {
    threads: usize,
    dataset: String,
    width: usize,
    height: usize,
    max_k: usize,
    samples: usize,
    entities: usize,
    detections: usize,
    floor_ms: f64,
    stages: BTreeMap<&'static str, StageTiming>,
}

/// One timed stage: a name, what one operation is, and the operation.
struct Stage<'a> {
    name: &'static str,
    what: &'static str,
    op: Box<dyn Fn() -> cogstereo::Result<()> + 'a>,
}

impl<'a> Stage<'a> {
    fn new(name: &'static str, what: &'static str, op: impl Fn() -> cogstereo::Result<()> + 'a) -> Self {
        Self {
            name,
            what,
            op: Box::new(op),
        }
    }
}

/// Times `op` `runs` times (after one warm-up call that also sizes the batch): per-operation ms.
fn time_op(
    op: &dyn Fn() -> cogstereo::Result<()>,
    runs: usize,
    bar: &ProgressBar,
) -> cogstereo::Result<(Vec<f64>, usize)> {
    let start = Instant::now();
    op()?;
    let once = start.elapsed().as_secs_f64() * 1e3;
    let reps = if once >= MIN_RUN_MS {
        1
    } else {
        ((MIN_RUN_MS / once.max(1e-6)).ceil() as usize).clamp(1, MAX_REPS)
    };
    let mut ms = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        for _ in 0..reps {
            op()?;
        }
        ms.push(start.elapsed().as_secs_f64() * 1e3 / reps as f64);
        bar.inc(1);
    }
    Ok((ms, reps))
}

/// Keeps the optimiser from dropping the work whose result this is.
fn consume<T>(value: T) {
    black_box(value);
}

/// A progress bar on stderr, hidden when stderr is not a terminal or JSON is printed.
fn progress(total: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// The pipeline configuration `locate` and `detect` run with: the default preset, `max_k`.
fn pipeline_config(max_k: usize) -> PipelineConfig {
    let mut config = Preset::Default.config();
    config.sampling.max_k = max_k;
    config
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.threads == 0 || args.runs == 0 {
        anyhow::bail!("--threads and --runs must be at least 1");
    }
    if args.stream.stream.is_some() {
        return stream::profile(args.stream, args.threads, args.runs, args.json);
    }
    if let Some(frames) = args.synthetic_stream {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?;
        return pool.install(|| synthetic::profile(frames, args.threads, args.json));
    }
    let dir = args.dataset.clone().unwrap_or_else(workload::default_dataset);
    let (work, why) = workload::load_or_synthetic(&dir).with_context(|| format!("dataset {}", dir.display()))?;
    if let Some(why) = why {
        eprintln!("note: {why}");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?;
    if let Some(point) = &args.memory_point {
        let (op, scale) = memory::parse_point(point)?;
        println!("{:.3}", pool.install(|| memory::point(&work, &op, scale))?);
        return Ok(());
    }
    if let Some(out) = &args.scaling {
        // The threads series builds its own pools; the others run in this one.
        let bar = progress(0, args.json);
        let dataset = args.dataset.as_deref();
        return pool.install(|| {
            scaling::run(
                &work,
                dataset,
                args.runs,
                args.threads,
                out,
                args.series.as_deref(),
                &bar,
            )
        });
    }
    pool.install(|| bench(&args, &work))
}

/// Every stage's name, in the order of the table.
const STAGES: [&str; 18] = [
    FLOOR,
    "sampling",
    "features-time-32",
    "features-hybrid-32",
    "resize-32",
    "features-time-all",
    "features-hybrid-all",
    "features-preset-all",
    "recognition-100x10",
    "recognition-100x10-preset",
    "detect",
    "prepare",
    "match-forward",
    "match-inverse",
    "match-zncc",
    "match-voting",
    "match-voting-detections",
    LOCATE,
];

/// The stages `--stages` asks for (all without it; the floor always).
fn wanted(list: Option<&str>) -> anyhow::Result<Vec<&'static str>> {
    let Some(list) = list else { return Ok(STAGES.to_vec()) };
    let asked: Vec<&str> = list.split(',').map(str::trim).collect();
    if let Some(bad) = asked.iter().find(|a| !STAGES.contains(a)) {
        anyhow::bail!("unknown stage '{bad}': expected some of {}", STAGES.join(", "));
    }
    Ok(STAGES
        .iter()
        .copied()
        .filter(|s| *s == FLOOR || asked.contains(s))
        .collect())
}

fn bench(args: &Args, work: &workload::Workload) -> anyhow::Result<()> {
    let names = wanted(args.stages.as_deref())?;
    let want = |prefix: &str| names.iter().any(|n| n.starts_with(prefix));
    let config = pipeline_config(args.max_k);
    let sampling = SamplingConfig {
        max_k: args.max_k,
        ..SamplingConfig::default()
    };
    // The paper's features (statistics, Eq. 7-14) at 32 x 32, and the default preset's descriptor.
    let statistics = FeatureConfig::default();
    let time = FeatureConfig {
        domain: Domain::Time,
        ..statistics
    };
    let preset = config.features;
    let size = statistics.size.unwrap_or(SampleSize::square(32));
    let (left, right) = (&work.left, &work.right);
    let samples = top_down(left.width(), left.height(), &sampling);
    let centre = Rect::new(left.width() / 4, left.height() / 4, left.width() / 2, left.height() / 2);
    let sample32 = resize(left, centre, size)?;
    let recognition = RecognitionConfig::default();
    // Costly set-up only for the stages that need it.
    let entities = if want("detect") || want(LOCATE) || want("match-voting-detections") {
        workload::learn_entities(left, workload::LOCATE_ENTITIES, &preset)?
    } else {
        Vec::new()
    };
    // The knowledge base of the recognition stages: the paper's 48 statistics and the preset's.
    let knowledge = |fc: &FeatureConfig| -> cogstereo::Result<_> {
        let many = workload::many_entities(left, workload::RECOGNITION_ENTITIES, workload::RECOGNITION_NODES, fc)?;
        Ok((many, extract_sample(left, centre, fc)?))
    };
    let (many, vector) = if want("recognition-100x10") {
        knowledge(&statistics)?
    } else {
        Default::default()
    };
    let (many_preset, vector_preset) = if want("recognition-100x10-preset") {
        knowledge(&preset)?
    } else {
        Default::default()
    };
    let (recognizer, recognizer_preset) = (
        Recognizer::new(&many, &recognition)?,
        Recognizer::new(&many_preset, &recognition)?,
    );
    // One window matched over and over: its tables are shared from the first call on (the whole
    // tables when they fit the budget), as when many windows are matched.
    let repeated = MatchConfig {
        tables: TableConfig {
            share_after: 0,
            ..config.matching.tables
        },
        ..config.matching
    };
    let matcher = if want("match") {
        Some(StereoMatcher::new(left, right, work.rig.as_ref(), repeated)?)
    } else {
        None
    };
    let detections = if want("match-voting-detections") || want(LOCATE) {
        detect(left, &entities, &sampling, &recognition)?
    } else {
        Vec::new()
    };
    let window = work.match_window();

    let features_all = |fc: FeatureConfig| {
        let samples = &samples;
        move || -> cogstereo::Result<()> {
            // As `detect` does: the samples of one band of rows share their resize's row pass.
            let rects: Vec<Rect> = samples.iter().map(|s| s.rect).collect();
            extract_each(left, &rects, &fc, |_, f| {
                black_box(f);
                Ok(())
            })
            .map(consume)
        }
    };
    let matcher = matcher.as_ref();
    let match_op = |method: MatchMethod| {
        move || match matcher {
            Some(m) => m.match_with(method, window, None).map(consume),
            None => Ok(()),
        }
    };
    let detections = &detections;
    let mut stages = vec![
        Stage::new(FLOOR, "3x3 filter of both images", || {
            black_box(workload::floor(left, right));
            Ok(())
        }),
        Stage::new("sampling", "top-down rectangles, k <= max_k", || {
            black_box(top_down(left.width(), left.height(), &sampling));
            Ok(())
        }),
        Stage::new(
            "features-time-32",
            "time features (Eq. 2-11) of one 32x32 sample",
            || extract_native(&sample32, Domain::Time).map(consume),
        ),
        Stage::new(
            "features-hybrid-32",
            "hybrid features (Eq. 2-14) of one 32x32 sample",
            || extract_native(&sample32, Domain::Hybrid).map(consume),
        ),
        Stage::new("resize-32", "resize one quarter-image sample to 32x32", || {
            resize(left, centre, size).map(consume)
        }),
        Stage::new(
            "features-time-all",
            "resize + time features of every sample",
            features_all(time),
        ),
        Stage::new(
            "features-hybrid-all",
            "resize + hybrid features of every sample",
            features_all(statistics),
        ),
        Stage::new(
            "features-preset-all",
            "resize + the default preset's descriptor, every sample",
            features_all(preset),
        ),
        Stage::new(
            "recognition-100x10",
            "one 48-value vector against 100 entities x 10 nodes (prepared)",
            || {
                black_box(recognizer.best(&vector)?);
                Ok(())
            },
        ),
        Stage::new(
            "recognition-100x10-preset",
            "the same with the preset's descriptor",
            || {
                black_box(recognizer_preset.best(&vector_preset)?);
                Ok(())
            },
        ),
        Stage::new(
            "detect",
            "sampling + preset features + recognition, 10 entities",
            || detect(left, &entities, &sampling, &recognition).map(consume),
        ),
        Stage::new("prepare", "StereoMatcher::new: both images' tables", || {
            StereoMatcher::new(left, right, work.rig.as_ref(), config.matching).map(consume)
        }),
        Stage::new(
            "match-voting-detections",
            "voting on every detection of the locate stage",
            move || {
                for d in detections {
                    if let Some(m) = matcher {
                        black_box(m.match_with(MatchMethod::Voting, d.rect, None)?);
                    }
                }
                Ok(())
            },
        ),
        Stage::new(LOCATE, "full pipeline: detect, match every detection, 3D", || {
            locate(left, right, work.rig.as_ref(), &entities, &config).map(consume)
        }),
    ];
    // The matching methods on the 64 x 64 window, inserted before the detections' voting.
    let windowed = [
        ("match-forward", "64x64 window, 64 disparities", MatchMethod::Forward),
        (
            "match-inverse",
            "64x64 window, 64 disparities, 2x2 sub-samples",
            MatchMethod::Inverse,
        ),
        (
            "match-zncc",
            "64x64 window, 64 disparities, grey ZNCC",
            MatchMethod::Zncc,
        ),
        (
            "match-voting",
            "64x64 window, 64 disparities (default matcher)",
            MatchMethod::Voting,
        ),
    ];
    let at = stages.len() - 2;
    stages.splice(
        at..at,
        windowed.map(|(name, what, method)| Stage::new(name, what, match_op(method))),
    );
    stages.retain(|s| names.contains(&s.name));
    let detections = detections.len();
    let bar = progress((stages.len() * args.runs) as u64, args.json);
    let mut timed = Vec::with_capacity(stages.len());
    for stage in &stages {
        bar.set_message(stage.name);
        let (mut ms, reps) = time_op(&*stage.op, args.runs, &bar)?;
        let (median, min, max) = workload::summary(&mut ms);
        timed.push((stage, median, min, max, reps));
    }
    bar.finish_and_clear();
    let floor_ms = timed.iter().find(|t| t.0.name == FLOOR).map_or(f64::NAN, |t| t.1);
    let locate_ms = timed.iter().find(|t| t.0.name == LOCATE).map(|t| t.1);
    let table: BTreeMap<&'static str, StageTiming> = timed
        .iter()
        .map(|(s, median, min, max, reps)| {
            let t = StageTiming {
                median_ms: *median,
                min_ms: *min,
                max_ms: *max,
                runs: args.runs,
                ops_per_run: *reps,
                floor_ratio: median / floor_ms,
                locate_share: locate_ms.map(|l| median / l),
                what: s.what,
            };
            (s.name, t)
        })
        .collect();
    let report = Report {
        threads: args.threads,
        dataset: work.name.clone(),
        width: left.width(),
        height: left.height(),
        max_k: args.max_k,
        samples: samples.len(),
        entities: entities.len(),
        detections,
        floor_ms,
        stages: table,
    };
    if args.json {
        return output::json_line(&report);
    }
    println!(
        "{} {}x{}, {} thread(s), {} runs per stage; max_k {} ({} samples), {} entities, {} detections",
        report.dataset,
        report.width,
        report.height,
        report.threads,
        args.runs,
        report.max_k,
        report.samples,
        report.entities,
        report.detections
    );
    println!("| stage | median ms | min ms | max ms | x floor | of locate | one operation |");
    println!("|---|---:|---:|---:|---:|---:|---|");
    for (s, ..) in &timed {
        let t = &report.stages[s.name];
        let share = t
            .locate_share
            .map_or_else(String::new, |v| format!("{:.1}%", 100.0 * v));
        println!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.2} | {} | {} |",
            s.name, t.median_ms, t.min_ms, t.max_ms, t.floor_ratio, share, t.what
        );
    }
    Ok(())
}
