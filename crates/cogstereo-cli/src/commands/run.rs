//! `cogstereo run`: the full pipeline on every frame of a stereo stream, with tracking.

use crate::{inputs, output, overlay};
use anyhow::Context;
use cogstereo::tracking::{TrackerConfig, DEFAULT_PATIENCE};
use cogstereo_stream::runner::{FullScanEvery, DEFAULT_FULL_SCAN_EVERY};
use cogstereo_stream::{Event, FrameLine, Layout, Runner, Source, StreamConfig, Summary, VideoInput};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file).
    #[arg(long)]
    kb: PathBuf,
    #[command(flatten)]
    source: SourceArgs,
    #[command(flatten)]
    calib: inputs::CalibArgs,
    #[command(flatten)]
    pipeline: inputs::PipelineArgs,
    #[command(flatten)]
    tracking: TrackingArgs,
    /// Stop after the first N frames of the stream.
    #[arg(long)]
    max_frames: Option<usize>,
    /// Write one PNG per processed frame here (`<frame>.png`): the left image with each track's
    /// box, id, label and Z.
    #[arg(long)]
    overlay_dir: Option<PathBuf>,
    /// One JSON line per frame, then the summary.
    #[arg(long)]
    json: bool,
}

/// The stream a command plays (`run`, `serve`).
#[derive(clap::Args)]
pub struct SourceArgs {
    /// The stream: an EuRoC/ASL folder (holding mav0/, or mav0/ itself), a KITTI raw drive
    /// (image_02/data, image_03/data), a folder with left/ and right/, or a stereo video file
    /// with --layout.
    pub source: Option<PathBuf>,
    /// How a video file holds the two views (decoded with ffmpeg).
    #[arg(long, value_enum)]
    layout: Option<LayoutArg>,
    /// The left camera's video file (with --right-video), instead of SOURCE.
    #[arg(long, requires = "right_video", conflicts_with_all = ["source", "layout"])]
    pub left_video: Option<PathBuf>,
    /// The right camera's video file (with --left-video).
    #[arg(long, requires = "left_video")]
    right_video: Option<PathBuf>,
}

/// How tracks are kept (`run`, `serve`).
#[derive(clap::Args)]
pub struct TrackingArgs {
    /// Missed frames in a row after which a track ends.
    #[arg(long, default_value_t = DEFAULT_PATIENCE)]
    patience: usize,
    /// Scan the whole image at least every N frames, although the tracks were found where they
    /// were (1: every frame).
    #[arg(long, default_value_t = DEFAULT_FULL_SCAN_EVERY)]
    full_scan_every: usize,
}

impl TrackingArgs {
    /// The stream's configuration with `pipeline`.
    pub fn config(&self, pipeline: cogstereo::pipeline::PipelineConfig) -> StreamConfig {
        StreamConfig {
            pipeline,
            tracker: TrackerConfig {
                patience: self.patience,
                ..TrackerConfig::default()
            },
            full_scan_every: FullScanEvery(self.full_scan_every),
        }
    }
}

/// `--layout`: how one video file holds both views.
#[derive(Clone, Copy, clap::ValueEnum)]
enum LayoutArg {
    SideBySide,
    TopBottom,
}

impl From<LayoutArg> for Layout {
    fn from(l: LayoutArg) -> Self {
        match l {
            LayoutArg::SideBySide => Layout::SideBySide,
            LayoutArg::TopBottom => Layout::TopBottom,
        }
    }
}

/// The source the arguments name: a video (a file with --layout, or --left-video and
/// --right-video) or a folder.
pub fn open_source(args: &SourceArgs, calibration: Option<cogstereo::geometry::StereoRig>) -> anyhow::Result<Source> {
    let video = match (&args.left_video, &args.right_video, &args.source, args.layout) {
        (Some(left), Some(right), _, _) => Some(VideoInput::Pair {
            left: left.clone(),
            right: right.clone(),
        }),
        (_, _, Some(path), Some(layout)) => Some(VideoInput::Stacked {
            path: path.clone(),
            layout: layout.into(),
        }),
        _ => None,
    };
    match (video, &args.source) {
        (Some(input), _) => Ok(Source::open_video(&input, calibration)?),
        (None, Some(path)) => Ok(Source::open(path, calibration)?),
        (None, None) => anyhow::bail!("give a SOURCE, or --left-video and --right-video"),
    }
}

#[derive(Serialize)]
struct SummaryLine<'a> {
    summary: &'a Summary,
}

/// One frame as a line of text.
fn text(line: &FrameLine) -> String {
    let time = line.time.map(|t| format!(" t={t:.2}s")).unwrap_or_default();
    let mut out = format!("frame {}{time}: {} detection(s)", line.frame, line.detections.len());
    for d in &line.detections {
        out.push_str(&format!(
            "\n  #{} {} P={:.2} {}",
            d.track.0, d.label, d.possibility.0, d.rect
        ));
        if let Some(disp) = d.disparity {
            out.push_str(&format!(" d={disp:.1}{}", if d.accepted { "" } else { " (rejected)" }));
        }
        if let Some(p) = d.point {
            out.push_str(&format!(" X={:.3} Y={:.3} Z={:.3}", p.x, p.y, p.z));
        }
    }
    out
}

/// The frame's overlay, `DIR/<frame>.png`, on its left image.
fn write_overlay(left: &cogstereo::ColorImage, line: &FrameLine, dir: &std::path::Path) -> anyhow::Result<()> {
    let path = dir.join(format!("{:06}.png", line.frame));
    overlay::draw_tracks(left, &line.detections)
        .save(&path)
        .with_context(|| format!("cannot write overlay {}", path.display()))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let calibration = inputs::calibration(&args.calib)?;
    let mut source = open_source(&args.source, calibration)?;
    if let Some(n) = args.max_frames {
        source.frames.truncate(n);
    }
    let cognizers = inputs::cognizers(&args.kb)?;
    let config = args.tracking.config(args.pipeline.config()?);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).context("cannot catch Ctrl-C")?;
    if let Some(dir) = &args.overlay_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut runner = Runner::new(&cognizers, source.rig.clone(), config);
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        eprintln!(
            "{} {}: {} frames{}",
            source.kind,
            source.root.display(),
            source.frames.len(),
            if source.rig.is_some() {
                ""
            } else {
                ", no calibration (no 3D)"
            }
        );
        let bar = ProgressBar::new(source.frames.len() as u64);
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg}") {
            bar.set_style(style);
        }
        bar
    };
    let mut failed: Option<anyhow::Error> = None;
    let summary = cogstereo_stream::run(&source, &mut runner, &stop, |event, left| {
        bar.inc(1);
        if failed.is_some() {
            return;
        }
        if let (Event::Frame(line), Some(left), Some(dir)) = (event, left, &args.overlay_dir) {
            if let Err(e) = write_overlay(left, line, dir) {
                failed = Some(e);
                stop.store(true, Ordering::Relaxed);
                return;
            }
        }
        let printed = match (event, args.json) {
            (Event::Frame(line), true) => output::json_line(line),
            (Event::Frame(line), false) => {
                bar.suspend(|| println!("{}", text(line)));
                Ok(())
            }
            (Event::Skipped(s), false) => {
                bar.suspend(|| println!("frame {}: skipped: {}", s.frame, s.reason));
                Ok(())
            }
            (Event::Skipped(_), true) => Ok(()),
        };
        // A closed pipe (`| head`) stops the stream.
        if let Err(e) = printed {
            failed = Some(e);
            stop.store(true, Ordering::Relaxed);
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failed {
        return Err(e);
    }
    if args.json {
        output::json_line(&SummaryLine { summary: &summary })?;
    } else {
        println!(
            "{} of {} frames processed{}, {} skipped, {} track(s); {:.1} ms per frame (median), {:.1} (p95)",
            summary.processed,
            summary.frames,
            if summary.stopped { " (stopped)" } else { "" },
            summary.skipped.len(),
            summary.tracks,
            summary.ms_per_frame.median,
            summary.ms_per_frame.p95
        );
    }
    if summary.processed == 0 && !summary.stopped {
        anyhow::bail!(
            "no frame of {} could be read (first reason: {})",
            source.root.display(),
            summary.skipped.first().map_or("none", |s| s.reason.as_str())
        );
    }
    Ok(())
}
