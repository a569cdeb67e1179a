//! `cogstereo eval`: measure matching and recognition on real data against baselines
//! (the protocol is in `crates/cogstereo-eval` and `docs/EVALUATION.md`).

use crate::output;
use anyhow::Context;
use cogstereo::matching::Ablation;
use cogstereo::pipeline::Preset;
use cogstereo::teaching::annotations::{Annotations, FrameRange};
use cogstereo::teaching::frames::{MiningConfig, DEFAULT_ROUNDS};
use cogstereo_eval::dataset::{GroundTruthSource, LabelledSet, StereoDataset};
use cogstereo_eval::detection;
use cogstereo_eval::detection::annotated;
use cogstereo_eval::recognition::{self, RecognitionEvalConfig, DEFAULT_DRAWS, DEFAULT_SHOTS, RECOGNITION_METHODS};
use cogstereo_eval::stereo::{self, STEREO_METHODS};
use cogstereo_eval::tracking;
use cogstereo_eval::windows::{limit_windows, load_windows, save_windows, WindowProtocol};
use cogstereo_eval::{report, rig, Progress};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Subcommand)]
pub enum EvalCommand {
    /// Stereo matching on a Middlebury 2014 folder (im0.png, im1.png, disp0.pfm, calib.txt).
    Stereo(StereoArgs),
    /// Recognition on a folder with one sub-folder of images per label.
    Recognition(RecognitionArgs),
    /// 3D on a real raw rig: board windows matched on the raw pairs and on their rectified form
    /// (OpenCV's chessboard folder, or an EuRoC folder with board_truth.json).
    Rig(RigArgs),
    /// Detection on a sequence with truth boxes (EuRoC board_truth.json or the OpenCV chessboard's
    /// corners.json): taught from one box on the first frame, searched in the others.
    Detection(DetectionArgs),
    /// List the stereo and recognition methods and their configurations.
    Methods,
}

#[derive(clap::Args)]
pub struct StereoArgs {
    /// The dataset folder.
    #[arg(long)]
    dataset: PathBuf,
    /// Largest disparity scanned and kept (default: the calibration's ndisp, else 64).
    #[arg(long)]
    max_disparity: Option<usize>,
    /// Comma-separated method names, or "all" (see `cogstereo eval methods`).
    #[arg(long, default_value = "all")]
    methods: String,
    /// Print the results as JSON instead of markdown.
    #[arg(long)]
    json: bool,
    /// Also write the markdown report to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write the evaluated windows as JSON (for bench/compare_opencv.py).
    #[arg(long)]
    export_windows: Option<PathBuf>,
    /// Evaluate these windows (JSON) instead of the protocol's.
    #[arg(long)]
    windows: Option<PathBuf>,
    /// Ground truth from a PNG (disparity = value / --gt-scale, 0 = unknown) instead of disp0.pfm.
    #[arg(long, requires = "gt_scale")]
    gt_png: Option<PathBuf>,
    /// Scale of --gt-png (Middlebury 2006: 1, 2 or 4 by size; KITTI: 256).
    #[arg(long, requires = "gt_png")]
    gt_scale: Option<f64>,
    /// Evaluate a deterministic, evenly spread subset of this many windows.
    #[arg(long)]
    limit: Option<usize>,
}

#[derive(clap::Args)]
pub struct RigArgs {
    /// The dataset folder.
    #[arg(long)]
    dataset: PathBuf,
    /// Preset whose matching configuration is used.
    #[arg(long, default_value = "default")]
    preset: String,
    /// Largest disparity scanned (default: from the geometry, as `match` takes it).
    #[arg(long)]
    max_disparity: Option<usize>,
    /// Nearest depth scanned, in metres.
    #[arg(long)]
    min_depth: Option<f64>,
    /// Only this path: raw or rectified (default: both).
    #[arg(long)]
    path: Option<String>,
    /// Ablation: the votes alone, without the window's ZNCC evidence and ambiguity margin.
    #[arg(long)]
    votes_only: bool,
    /// Ablation: ambiguous windows are not looked at again over larger supports.
    #[arg(long)]
    no_context: bool,
    /// Ablation: where the votes split over depths, keep their median rather than the cluster of
    /// the window's centre.
    #[arg(long)]
    no_centre: bool,
    /// Ablation: answer the ZNCC peak the most votes support rather than the centre's.
    #[arg(long)]
    voted_peak: bool,
    /// The chosen windows (four 48 x 48 corner windows per chessboard pair, the board centre per
    /// EuRoC frame) instead of every corner at every size.
    #[arg(long)]
    chosen: bool,
    /// Corner windows: comma-separated window sides in pixels.
    #[arg(long, default_value = "32,48,64", conflicts_with = "chosen")]
    sizes: String,
    /// Corner windows on EuRoC: the board's corners as `bench/euroc_corners.py` writes them
    /// (default: `board_corners.json` in the dataset's folder).
    #[arg(long, value_name = "FILE", conflicts_with = "chosen")]
    corners: Option<PathBuf>,
    /// Print the results (with every window's outcome) as JSON instead of markdown.
    #[arg(long)]
    json: bool,
    /// Also write the markdown report to this file.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(clap::Args)]
pub struct RecognitionArgs {
    /// The dataset folder: one sub-folder of images per label.
    #[arg(long)]
    dataset: PathBuf,
    /// Training samples per label and draw (one session).
    #[arg(long, default_value_t = DEFAULT_SHOTS)]
    shots: usize,
    /// Number of random draws.
    #[arg(long, default_value_t = DEFAULT_DRAWS)]
    draws: usize,
    /// Seed of the draws and of the negative crops.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Learn only this label and measure it against the others (and --negatives).
    #[arg(long)]
    one_class: Option<String>,
    /// One-class mode: a folder of background images to take random crops from.
    #[arg(long, requires = "one_class")]
    negatives: Option<PathBuf>,
    /// Comma-separated presets to evaluate (default: all); the baselines use the first one's
    /// features when one is given, else the default preset's.
    #[arg(long, conflicts_with = "methods")]
    preset: Option<String>,
    /// Comma-separated recognition methods (presets and ablation steps, see `cogstereo eval
    /// methods`), or "all"; default: the presets. The baselines always run, on the default
    /// preset's features.
    #[arg(long)]
    methods: Option<String>,
    /// Print the results as JSON instead of markdown.
    #[arg(long)]
    json: bool,
    /// Also write the markdown report to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Closed set: draw the default method's reliability diagram (accuracy of the nearest label
    /// against its calibrated confidence) into this PNG.
    #[arg(long)]
    reliability_plot: Option<PathBuf>,
}

/// `eval detection --methods` by default (one box); with --annotations only `default` of them runs
/// unless --methods is given.
const DEFAULT_DETECTION_METHODS: &str = "default,top-down,paper";

#[derive(clap::Args)]
pub struct DetectionArgs {
    /// The sequence folder (euroc-micro or opencv-stereo-chessboard layout), or a video with a
    /// box per frame (OTB: img/ and groundtruth_rect.txt), followed through `run`'s tracking.
    #[arg(long, required_unless_present_any = ["synthetic", "annotations"])]
    dataset: Option<PathBuf>,
    /// Labelled frames instead (COCO `.json`, Pascal VOC `.xml` or folder, YOLO folder): teach
    /// from every box of --teach-frames, mine counter-examples there, and report per label COCO's
    /// AP50, AP50:95 and the recall at one false box per frame on --test-frames.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["dataset", "synthetic"], requires = "teach_frames")]
    annotations: Option<PathBuf>,
    /// With --annotations: the frames to teach from, A-B (numbered from 1 in the file's order).
    #[arg(long, value_name = "A-B", requires = "annotations")]
    teach_frames: Option<FrameRange>,
    /// With --annotations: the frames to test on (default: every frame after the teaching ones).
    #[arg(long, value_name = "C-D", requires = "annotations")]
    test_frames: Option<FrameRange>,
    /// With --annotations: truth boxes under this many pixels on a side are ignored (neither
    /// found nor missed).
    #[arg(long, default_value_t = annotated::DEFAULT_MIN_SIZE)]
    min_size: usize,
    /// With --annotations: rounds of mining counter-examples from the teaching frames (0: none).
    #[arg(long, default_value_t = DEFAULT_ROUNDS)]
    rounds: usize,
    /// A synthetic sequence instead: drifting-buoys (a red buoy approaching from 16 to 8 m,
    /// doubling in size) or harbour (the green buoy, a post passing in front of it).
    #[arg(long, conflicts_with = "dataset")]
    synthetic: Option<String>,
    /// Synthetic sequences: every this-many-th frame.
    #[arg(long, default_value_t = 5)]
    step: usize,
    /// Comma-separated methods: default (scan), top-down (the default descriptor on top-down
    /// samples), paper.
    #[arg(long, default_value = DEFAULT_DETECTION_METHODS)]
    methods: String,
    /// Print the results as JSON (with every frame) instead of markdown.
    #[arg(long)]
    json: bool,
    /// Also write the markdown report to this file.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// A progress bar on stderr, hidden when stderr is not a terminal or JSON is printed.
struct Bar(ProgressBar);

impl Bar {
    fn new(total: u64, json: bool) -> Self {
        if json || !std::io::stderr().is_terminal() {
            return Self(ProgressBar::hidden());
        }
        let bar = ProgressBar::new(total);
        if let Ok(style) = ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg} (eta {eta})") {
            bar.set_style(style.progress_chars("=> "));
        }
        Self(bar)
    }
}

impl Progress for Bar {
    fn advance(&self, steps: u64) {
        self.0.inc(steps);
    }
}

/// Prints the report (JSON or markdown) and writes the markdown file when asked.
fn emit<T: serde::Serialize>(value: &T, markdown: &str, json: bool, path: Option<&Path>) -> anyhow::Result<()> {
    if json {
        output::json_line(value)?;
    } else {
        print!("{markdown}");
    }
    if let Some(p) = path {
        std::fs::write(p, markdown).with_context(|| format!("cannot write report {}", p.display()))?;
    }
    Ok(())
}

fn run_stereo(args: StereoArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let gt = match (&args.gt_png, args.gt_scale) {
        (Some(path), Some(scale)) => GroundTruthSource::Png {
            path: path.clone(),
            scale,
        },
        _ => GroundTruthSource::MiddleburyPfm,
    };
    let ds = StereoDataset::open(&args.dataset, &gt)?;
    let max_d = ds.max_disparity(args.max_disparity);
    let mut windows = match &args.windows {
        Some(p) => load_windows(p, ds.left.width(), ds.left.height())?,
        None => WindowProtocol::default().windows(&ds.ground_truth, max_d),
    };
    if let Some(n) = args.limit {
        windows = limit_windows(&windows, n);
    }
    if let Some(p) = &args.export_windows {
        save_windows(p, &windows)?;
    }
    let methods = stereo::parse_methods(&args.methods)?;
    let bar = Bar::new((windows.len() * methods.len()) as u64, args.json);
    let rep = stereo::evaluate_stereo(&ds, &windows, &methods, max_d, &bar)?;
    bar.0.finish_and_clear();
    emit(&rep, &report::stereo_markdown(&rep), args.json, args.report.as_deref())?;
    eprintln!(
        "evaluated {} windows x {} methods in {:.1} s",
        windows.len(),
        methods.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_recognition(args: RecognitionArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let (methods, baseline_features) = match (&args.preset, &args.methods) {
        (Some(list), _) => {
            let presets: Vec<Preset> = list
                .split(',')
                .map(|p| Preset::from_name(p.trim()))
                .collect::<Result<_, _>>()?;
            let methods = presets
                .iter()
                .map(|p| recognition::preset_method(*p))
                .collect::<Result<Vec<_>, _>>()?;
            (methods, presets.first().copied().unwrap_or_default().features())
        }
        (None, list) => (
            recognition::parse_recognition_methods(list.as_deref().unwrap_or_default())?,
            Preset::Default.features(),
        ),
    };
    let config = RecognitionEvalConfig {
        shots: args.shots,
        draws: args.draws,
        seed: args.seed,
        methods,
        baseline_features,
        one_class: args.one_class.clone(),
        ..RecognitionEvalConfig::default()
    };
    let set = LabelledSet::open(&args.dataset)?;
    let bar = Bar::new(recognition::progress_steps(&config), args.json);
    let rep = recognition::evaluate_recognition(&set, args.negatives.as_deref(), &config, &bar)?;
    bar.0.finish_and_clear();
    if let Some(path) = &args.reliability_plot {
        let bins = rep.reliability.get(&rep.default_method).with_context(|| {
            format!(
                "no reliability diagram of '{}': it needs the closed set (no --one-class) and the default method",
                rep.default_method
            )
        })?;
        reliability_plot(bins, &format!("{}: {}", rep.dataset, rep.default_method), path)?;
    }
    emit(
        &rep,
        &report::recognition_markdown(&rep),
        args.json,
        args.report.as_deref(),
    )?;
    eprintln!(
        "evaluated {} draws in {:.1} s",
        config.draws,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_rig(args: RigArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let protocol = if args.chosen {
        rig::RigProtocol::Chosen
    } else {
        let sizes = args
            .sizes
            .split(',')
            .map(|s| s.trim().parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .with_context(|| {
                format!(
                    "--sizes {}: expected comma-separated window sides in pixels",
                    args.sizes
                )
            })?;
        rig::RigProtocol::Corners {
            sizes,
            corners: args.corners.clone(),
        }
    };
    let ds = rig::RigDataset::open_with(&args.dataset, &protocol)?;
    let mut config = crate::inputs::preset(&args.preset)?.1.matching;
    config.max_disparity = args.max_disparity;
    let ablations = [
        (args.votes_only, Ablation::VotesOnly),
        (args.no_context, Ablation::NoContext),
        (args.no_centre, Ablation::NoCentre),
        (args.voted_peak, Ablation::VotedPeak),
    ];
    for (_, ablation) in ablations.into_iter().filter(|(on, _)| *on) {
        config.ablations = config.ablations.with(ablation);
    }
    if let Some(z) = args.min_depth {
        anyhow::ensure!(
            z.is_finite() && z > 0.0,
            "--min-depth {z} must be a positive number of metres"
        );
        config.min_depth = Some(z);
    }
    let paths = match args.path.as_deref() {
        None => vec![rig::RigPath::Raw, rig::RigPath::Rectified],
        Some("raw") => vec![rig::RigPath::Raw],
        Some("rectified") => vec![rig::RigPath::Rectified],
        Some(other) => anyhow::bail!("--path {other}: expected raw or rectified"),
    };
    let rows = paths
        .into_iter()
        .map(|p| rig::evaluate(&ds, p, &config))
        .collect::<Result<Vec<_>, _>>()?;
    let markdown = match protocol {
        rig::RigProtocol::Chosen => rig::table(&ds.name, &rows),
        rig::RigProtocol::Corners { .. } => rig::split::table(&ds.name, &rows),
    };
    emit(&rows, &markdown, args.json, args.report.as_deref())?;
    eprintln!(
        "evaluated {} windows of {} pairs in {:.1} s",
        ds.windows.len(),
        ds.pairs.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `eval detection` on a video with a box per frame: taught from the first box, run through the
/// stream runner's tracking.
fn run_tracking(dir: &Path, args: &DetectionArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let video = tracking::TruthVideo::open(dir)?;
    let methods: Vec<&str> = args.methods.split(',').map(str::trim).collect();
    let rep = tracking::evaluate(&video, &methods)?;
    emit(&rep, &tracking::markdown(&rep), args.json, args.report.as_deref())?;
    eprintln!(
        "tracked {} frames x {} methods in {:.1} s",
        video.truth.len(),
        methods.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_detection(args: DetectionArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    if let Some(dir) = args.dataset.as_deref().filter(|d| tracking::is_truth_video(d)) {
        return run_tracking(dir, &args);
    }
    if let (Some(file), Some(teach)) = (&args.annotations, args.teach_frames) {
        let annotations = Annotations::open(file)?;
        let mut reports = Vec::new();
        for name in args.methods.split(',').map(str::trim) {
            // The one-box methods' list is the default; labelled frames are taught by the scan.
            if args.methods == DEFAULT_DETECTION_METHODS && name != "default" {
                continue;
            }
            let config = annotated::AnnotatedConfig {
                teach,
                test: args.test_frames,
                min_size: args.min_size,
                mining: MiningConfig {
                    rounds: args.rounds,
                    ..MiningConfig::default()
                },
                method: name.to_string(),
                pipeline: detection::method_config(name)?,
            };
            reports.push(annotated::evaluate_annotated(&annotations, &config)?);
        }
        let text: Vec<String> = reports.iter().map(annotated::markdown).collect();
        emit(&reports, &text.join("\n"), args.json, args.report.as_deref())?;
        eprintln!("evaluated {} in {:.1} s", file.display(), start.elapsed().as_secs_f64());
        return Ok(());
    }
    let seq = match (&args.dataset, args.synthetic.as_deref()) {
        (Some(dir), _) => detection::DetectionSequence::open(dir)?,
        (None, Some(name)) => {
            let (config, kind) = detection::synthetic_preset(name)?;
            let sequence = cogstereo::synthetic::Sequence::new(config)?;
            detection::DetectionSequence::synthetic(name, &sequence, kind, args.step)?
        }
        (None, None) => anyhow::bail!("give --dataset DIR or --synthetic NAME"),
    };
    let methods: Vec<&str> = args.methods.split(',').map(str::trim).collect();
    let rep = detection::evaluate(&seq, &methods)?;
    emit(&rep, &detection::markdown(&rep), args.json, args.report.as_deref())?;
    eprintln!(
        "evaluated {} frames x {} methods in {:.1} s",
        seq.frames.len() - 1,
        methods.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Size of the reliability diagram (px).
const RELIABILITY_PLOT_SIZE: (u32, u32) = (560, 520);

/// The reliability diagram: each non-empty bin's accuracy at its mean confidence (the dot's
/// size grows with its share of the vectors), beside the diagonal of perfect calibration.
fn reliability_plot(bins: &[recognition::ReliabilityBin], title: &str, path: &Path) -> anyhow::Result<()> {
    use plotters::prelude::*;
    crate::plot::write_png(path, RELIABILITY_PLOT_SIZE, |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("Reliability, {title}"), ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
        chart
            .configure_mesh()
            .x_desc("confidence of the nearest label")
            .y_desc("share correct")
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                [(0.0, 0.0), (1.0, 1.0)],
                BLACK.mix(0.5).stroke_width(1),
            ))?
            .label("perfectly calibrated")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        let total: usize = bins.iter().map(|b| b.count).sum();
        let points: Vec<(f64, f64, usize)> = bins
            .iter()
            .filter_map(|b| Some((b.mean_confidence?, b.accuracy? / 100.0, b.count)))
            .collect();
        chart
            .draw_series(LineSeries::new(points.iter().map(|p| (p.0, p.1)), BLUE.stroke_width(2)))?
            .label("measured (dot area: share of vectors)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart.draw_series(points.iter().map(|&(x, y, n)| {
            let share = n as f64 / total.max(1) as f64;
            Circle::new((x, y), (3.0 + 25.0 * share.sqrt()) as i32, BLUE.mix(0.6).filled())
        }))?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

pub fn run(cmd: EvalCommand) -> anyhow::Result<()> {
    match cmd {
        EvalCommand::Stereo(a) => run_stereo(a),
        EvalCommand::Rig(a) => run_rig(a),
        EvalCommand::Recognition(a) => run_recognition(a),
        EvalCommand::Detection(a) => run_detection(a),
        EvalCommand::Methods => {
            println!("stereo (eval stereo --methods):");
            for m in STEREO_METHODS {
                println!("  {:<24} {}", m.name, m.summary);
            }
            println!("recognition (eval recognition --methods; baselines always run):");
            for m in RECOGNITION_METHODS {
                println!("  {:<24} {}", m.name, m.summary);
            }
            Ok(())
        }
    }
}
