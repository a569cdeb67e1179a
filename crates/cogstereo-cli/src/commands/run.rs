//! `cogstereo run`: the full pipeline on every frame of a stereo stream, with tracking.

use crate::commands::online::{Lessoned, Online};
use crate::{inputs, output, overlay};
use anyhow::Context;
use cogstereo::geometry::{read_tum, CameraCalibration, StereoRig, Trajectory, DEFAULT_POSE_TOLERANCE_S};
use cogstereo::tracking::DEFAULT_PATIENCE;
use cogstereo_ros::msg::{Header, Time};
use cogstereo_ros::{bag, output::McapOut};
use cogstereo_stream::camera::DEFAULT_CAMERA_FORMAT;
use cogstereo_stream::encode::DEFAULT_FPS;
use cogstereo_stream::learn::{DEFAULT_CONFIRM_FRAMES, DEFAULT_MAX_SESSIONS};
use cogstereo_stream::monocular::DEFAULT_MIN_BASELINE_M;
use cogstereo_stream::runner::DEFAULT_FULL_SCAN_EVERY;
use cogstereo_stream::source::frame_rate;
use cogstereo_stream::{
    run_monocular, CameraInput, CognizerUpdates, Event, FrameLine, FrameSize, Layout, MonoConfig, MonoRunner,
    MonoSource, OnlineConfig, Runner, Source, SourceKind, SourceSpec, StreamConfig, Summary, TrackingOptions,
    VideoWriter,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::Write;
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
    /// Write the detections to this MCAP file (vision_msgs Detection2DArray and
    /// Detection3DArray, foxglove_msgs ImageAnnotations; CDR), for Foxglove or rerun.
    #[arg(long)]
    mcap_out: Option<PathBuf>,
    #[command(flatten)]
    calib: inputs::CalibArgs,
    #[command(flatten)]
    pipeline: inputs::PipelineArgs,
    #[command(flatten)]
    tracking: TrackingArgs,
    #[command(flatten)]
    mono: MonoArgs,
    /// Stop after the first N frames of the stream.
    #[arg(long)]
    max_frames: Option<usize>,
    /// Write one PNG per processed frame here (`<frame>.png`): the left image with each track's
    /// box, id, label and Z.
    #[arg(long)]
    overlay_dir: Option<PathBuf>,
    /// Write the same overlays as a video (encoded by ffmpeg; the extension picks the container,
    /// .mp4 is H.264), at the source's frame rate.
    #[arg(long, value_name = "OUT.mp4")]
    video: Option<PathBuf>,
    /// One JSON line per frame, then the summary.
    #[arg(long)]
    json: bool,
    /// Threads of the rayon pool the pipeline runs in (default: one per core). The frames are
    /// decoded on one more thread, a frame ahead.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    online: OnlineArgs,
}

/// Learning while running.
#[derive(clap::Args)]
pub struct OnlineArgs {
    /// Learn a confirmed track seen at a size its entity was not taught at into --kb as the
    /// stream runs, each as a session of its own (undo one with `kb forget --session`). A track is
    /// confirmed after --learn-confirm frames in a row recognised at P >= 0.6 and matched
    /// (accepted, with 3D: it needs a calibration); a rejected match is never learnt from. Only an
    /// upright box is learnt, of the size its depth predicts (within 1.4x of the track's size
    /// times depth at the sizes its entity knows) and of the track's aspect (w / h within 1.25x).
    #[arg(long)]
    learn_online: bool,
    /// With --learn-online: frames in a row a track must be recognised and matched first.
    #[arg(long, requires = "learn_online", default_value_t = DEFAULT_CONFIRM_FRAMES)]
    learn_confirm: usize,
    /// With --learn-online: sessions learnt over the stream, at most.
    #[arg(long, requires = "learn_online", default_value_t = DEFAULT_MAX_SESSIONS)]
    learn_max: usize,
}

impl Default for OnlineArgs {
    fn default() -> Self {
        Self {
            learn_online: false,
            learn_confirm: DEFAULT_CONFIRM_FRAMES,
            learn_max: DEFAULT_MAX_SESSIONS,
        }
    }
}

/// `cogstereo bench --stream`'s options: those of `run` that choose the stream and the
/// pipeline (the bench plays the stream as `run --json` does, its lines thrown away).
#[derive(clap::Args)]
pub struct StreamBenchArgs {
    /// Profile a stream instead of a pair: SOURCE as `cogstereo run` takes it (a folder, a video
    /// with --layout, a bag with --left-topic and --right-topic); needs --kb.
    #[arg(long, value_name = "SOURCE")]
    pub stream: Option<PathBuf>,
    /// With --stream: the knowledge base (SQLite file).
    #[arg(long, requires = "stream")]
    kb: Option<PathBuf>,
    /// With --stream: how a video file holds the two views.
    #[arg(long, requires = "stream", value_parser = layout_parser())]
    layout: Option<Layout>,
    /// With --stream: a bag's left image topic.
    #[arg(long, requires = "right_topic")]
    left_topic: Option<String>,
    /// With --stream: a bag's right image topic.
    #[arg(long, requires = "left_topic")]
    right_topic: Option<String>,
    #[command(flatten)]
    calib: inputs::CalibArgs,
    /// With --stream: the pipeline preset (default or paper).
    #[arg(long, default_value = "default")]
    preset: String,
    #[command(flatten)]
    tracking: TrackingArgs,
    /// With --stream: only the first N frames.
    #[arg(long)]
    max_frames: Option<usize>,
}

impl StreamBenchArgs {
    /// The `run` arguments of the profiled stream (JSON lines, no files written), `None` without
    /// `--stream`.
    pub fn run_args(self, threads: usize) -> Option<Args> {
        let kb = self.kb?;
        Some(Args {
            kb,
            source: SourceArgs {
                source: Some(self.stream?),
                layout: self.layout,
                left_video: None,
                right_video: None,
                left_topic: self.left_topic,
                right_topic: self.right_topic,
                camera: None,
                camera_format: DEFAULT_CAMERA_FORMAT.into(),
                camera_size: None,
                camera_fps: None,
            },
            mcap_out: None,
            calib: self.calib,
            pipeline: inputs::PipelineArgs {
                sampling: inputs::SamplingArgs::default(),
                tables: inputs::TableArgs::default(),
                max_disparity: None,
                preset: self.preset,
            },
            tracking: self.tracking,
            mono: MonoArgs::default(),
            max_frames: self.max_frames,
            overlay_dir: None,
            video: None,
            json: true,
            threads: Some(threads),
            online: OnlineArgs::default(),
        })
    }
}

/// Runs `f` on a worker of a rayon pool of `threads` threads (rayon's default size, which
/// `RAYON_NUM_THREADS` sets, when `None`), as `cogstereo_stream::run_in_pool` does for callers
/// whose output can move between threads (stdout's lock cannot): from the main thread, every
/// `join` of a frame's stages waited on the global pool, and EuRoC's median frame took 38 ms
/// instead of 19 ms.
pub fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> anyhow::Result<T> + Send) -> anyhow::Result<T> {
    let builder = rayon::ThreadPoolBuilder::new();
    let builder = match threads {
        Some(0) => anyhow::bail!("--threads must be at least 1"),
        Some(n) => builder.num_threads(n),
        None => builder,
    };
    builder.build()?.install(f)
}

/// The stream a command plays (`run`, `serve`).
#[derive(clap::Args)]
pub struct SourceArgs {
    /// The stream: an EuRoC/ASL folder (holding mav0/, or mav0/ itself), a KITTI raw drive
    /// (image_02/data, image_03/data), a KITTI odometry sequence (image_2/, image_3/, calib.txt),
    /// a folder with left/ and right/, a stereo video file with --layout, or a ROS 2 bag
    /// (BAG.mcap) with --left-topic and --right-topic. One camera without poses: a folder of
    /// images or a video file without --layout (detected and tracked, no 3D).
    pub source: Option<PathBuf>,
    /// How a video file holds the two views (decoded with ffmpeg); mono: one view.
    #[arg(long, value_parser = layout_parser())]
    layout: Option<Layout>,
    /// The left camera's video file (with --right-video), instead of SOURCE.
    #[arg(long, requires = "right_video", conflicts_with_all = ["source", "layout"])]
    pub left_video: Option<PathBuf>,
    /// The right camera's video file (with --left-video).
    #[arg(long, requires = "left_video")]
    right_video: Option<PathBuf>,
    /// A bag's left image topic (sensor_msgs/msg/Image or CompressedImage).
    #[arg(long, requires = "right_topic")]
    left_topic: Option<String>,
    /// A bag's right image topic.
    #[arg(long, requires = "left_topic")]
    right_topic: Option<String>,
    /// A live stereo camera instead of SOURCE: a V4L2 device (/dev/videoN) whose frames hold both
    /// views (--layout, side-by-side unless given; --layout mono: one camera, no 3D), read through ffmpeg until it ends, --max-frames
    /// or Ctrl-C.
    #[arg(long, value_name = "DEVICE", conflicts_with_all = ["source", "left_video"])]
    pub camera: Option<PathBuf>,
    /// With --camera: ffmpeg's input format (v4l2; avfoundation on macOS, dshow on Windows).
    #[arg(long, requires = "camera", default_value = DEFAULT_CAMERA_FORMAT)]
    camera_format: String,
    /// With --camera: the frame size to ask for, both views together (WIDTHxHEIGHT).
    #[arg(long, requires = "camera", value_name = "WxH")]
    camera_size: Option<FrameSize>,
    /// With --camera: the frame rate to ask for.
    #[arg(long, requires = "camera", value_name = "FPS")]
    camera_fps: Option<f64>,
}

/// `run --monocular`: one moving camera with known poses.
#[derive(clap::Args)]
pub struct MonoArgs {
    /// One moving camera: SOURCE is an EuRoC/ASL folder (its cam0) or a folder of images named by
    /// their timestamps (s; with --calib for the camera). Each frame is paired with the latest
    /// earlier frame at least --min-baseline away, the pair matched as a stereo rig from the
    /// poses; `point` is in the world frame of the poses.
    #[arg(long, requires = "poses")]
    monocular: bool,
    /// With --monocular: the camera's poses, a TUM trajectory (`timestamp tx ty tz qx qy qz qw`
    /// a line, camera to world, timestamps in s on the frames' clock).
    #[arg(long, requires = "monocular")]
    poses: Option<PathBuf>,
    /// With --monocular: the shortest baseline of a pair (m, the poses' units).
    #[arg(long, default_value_t = DEFAULT_MIN_BASELINE_M)]
    min_baseline: f64,
    /// With --monocular: how far (s) the poses around a frame may be for it to take their
    /// interpolation.
    #[arg(long, default_value_t = DEFAULT_POSE_TOLERANCE_S)]
    pose_tolerance: f64,
}

impl Default for MonoArgs {
    fn default() -> Self {
        Self {
            monocular: false,
            poses: None,
            min_baseline: DEFAULT_MIN_BASELINE_M,
            pose_tolerance: DEFAULT_POSE_TOLERANCE_S,
        }
    }
}

impl MonoArgs {
    /// The pairing's configuration; an error for a baseline or tolerance that is not positive.
    fn config(&self) -> anyhow::Result<MonoConfig> {
        for (name, v) in [
            ("--min-baseline", self.min_baseline),
            ("--pose-tolerance", self.pose_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                anyhow::bail!("{name} must be a positive number, not {v}");
            }
        }
        Ok(MonoConfig {
            min_baseline: self.min_baseline,
            pose_tolerance: self.pose_tolerance,
            ..MonoConfig::default()
        })
    }
}

/// What `play` streams: a stereo source (and a bag's headers), or a monocular one with its
/// poses and camera.
enum Opened {
    Stereo(Box<Source>, Option<Vec<Header>>),
    Mono(Box<Monocular>),
}

/// A monocular source with its poses and camera.
struct Monocular {
    source: MonoSource,
    trajectory: Trajectory,
    camera: CameraCalibration,
}

impl Opened {
    /// The source the arguments name.
    fn open(args: &Args) -> anyhow::Result<Self> {
        if !args.mono.monocular {
            let calibration = inputs::calibration(&args.calib)?;
            let (source, headers) = open_source_with_headers(&args.source, calibration)?;
            return Ok(Opened::Stereo(Box::new(source), headers));
        }
        let s = &args.source;
        if s.layout.is_some() || s.left_video.is_some() || s.left_topic.is_some() || s.camera.is_some() {
            anyhow::bail!(
                "--monocular reads an EuRoC/ASL folder or a folder of images; videos, cameras and bags are not supported yet"
            );
        }
        let Some(path) = s.source.as_deref() else {
            anyhow::bail!("give a SOURCE: an EuRoC/ASL folder or a folder of images");
        };
        let Some(poses) = args.mono.poses.as_deref() else {
            anyhow::bail!("--monocular needs --poses FILE (a TUM trajectory)");
        };
        let trajectory = read_tum(poses)?;
        let source = MonoSource::open(path, inputs::camera(&args.calib)?)?;
        let Some(camera) = source.camera else {
            anyhow::bail!(
                "{}: a monocular stream needs its camera's calibration: give --calib (an EuRoC sensor.yaml, a ROS camera_info, or a stereo calibration, whose left camera is taken)",
                path.display()
            );
        };
        Ok(Opened::Mono(Box::new(Monocular {
            source,
            trajectory,
            camera,
        })))
    }

    /// Only the first `n` frames (a live source ends after `n`).
    fn truncate(&mut self, n: usize) {
        match self {
            Opened::Stereo(s, _) => s.truncate(n),
            Opened::Mono(m) => m.source.frames.truncate(n),
        }
    }

    /// Whether the frames come live (a camera), not listed.
    fn live(&self) -> bool {
        matches!(self, Opened::Stereo(s, _) if s.live.is_some())
    }

    fn frames(&self) -> &[cogstereo_stream::FrameEntry] {
        match self {
            Opened::Stereo(s, _) => &s.frames,
            Opened::Mono(m) => &m.source.frames,
        }
    }

    /// The source's kind and root, for messages.
    fn name(&self) -> (SourceKind, &std::path::Path) {
        match self {
            Opened::Stereo(s, _) => (s.kind, &s.root),
            Opened::Mono(m) => (m.source.kind, &m.source.root),
        }
    }

    /// The focal length in pixels, where calibrated.
    fn focal(&self) -> Option<f64> {
        match self {
            Opened::Stereo(s, _) => s.rig.as_ref().map(|r| r.left.k[(0, 0)]),
            Opened::Mono(m) => Some(m.camera.camera.fx()),
        }
    }

    fn frame_rate(&self) -> Option<f64> {
        match self {
            Opened::Stereo(s, _) => s.frame_rate(),
            Opened::Mono(m) => frame_rate(&m.source.frames),
        }
    }

    fn headers(&self) -> Option<&[Header]> {
        match self {
            Opened::Stereo(_, h) => h.as_deref(),
            Opened::Mono(_) => None,
        }
    }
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
        TrackingOptions {
            patience: self.patience,
            full_scan_every: self.full_scan_every,
        }
        .config(pipeline)
    }
}

/// `--layout`: one of the stream crate's layout names, read by its parser.
fn layout_parser() -> impl clap::builder::TypedValueParser<Value = Layout> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    let values = Layout::ALL.map(|l| match l {
        Layout::Mono => {
            PossibleValue::new(l.name()).help("One view: a monocular video or camera (detected and tracked, no 3D)")
        }
        _ => PossibleValue::new(l.name()),
    });
    PossibleValuesParser::new(values).try_map(|name| name.parse::<Layout>())
}

/// The source the arguments name: a video (a file with --layout, or --left-video and
/// --right-video), a ROS 2 bag (`.mcap`) or a folder.
pub fn open_source(args: &SourceArgs, calibration: Option<StereoRig>) -> anyhow::Result<Source> {
    open_source_with_headers(args, calibration).map(|(s, _)| s)
}

/// [`open_source`], and for a bag also its left images' headers.
fn open_source_with_headers(
    args: &SourceArgs,
    calibration: Option<StereoRig>,
) -> anyhow::Result<(Source, Option<Vec<Header>>)> {
    if let Some(path) = args.source.as_deref().filter(|p| bag::is_mcap(p)) {
        let (Some(left), Some(right)) = (&args.left_topic, &args.right_topic) else {
            anyhow::bail!("{}: a ROS 2 bag needs --left-topic and --right-topic", path.display());
        };
        let topics = bag::StereoTopics {
            left: left.clone(),
            right: right.clone(),
        };
        let opened = bag::open(path, &topics, calibration)?;
        return Ok((opened.source, Some(opened.headers)));
    }
    Ok((args.spec(calibration)?.open()?, None))
}

impl SourceArgs {
    /// The camera, video or folder source the arguments name.
    fn spec(&self, calibration: Option<StereoRig>) -> anyhow::Result<SourceSpec> {
        let path = self.left_video.as_ref().or(self.source.as_ref());
        if path.is_none() && self.camera.is_none() {
            anyhow::bail!("give a SOURCE, --left-video and --right-video, or --camera");
        }
        Ok(SourceSpec {
            path: path.cloned(),
            right_video: self.right_video.clone(),
            camera: self.camera.as_ref().map(|device| CameraInput {
                device: device.clone(),
                format: self.camera_format.clone(),
                layout: self.layout.unwrap_or(Layout::SideBySide),
                size: self.camera_size,
                fps: self.camera_fps,
            }),
            layout: self.layout,
            calibration,
            max_frames: None,
        })
    }
}

/// The header of a frame's results: the bag's left header, else the frame's time.
fn frame_header(bag_headers: Option<&[Header]>, line: &FrameLine) -> Header {
    const NS_PER_S: f64 = 1e9;
    bag_headers
        .and_then(|h| h.get(line.frame).cloned())
        .unwrap_or_else(|| Header {
            stamp: Time::from_nanos((line.time.unwrap_or(0.0) * NS_PER_S) as i64),
            ..Header::default()
        })
}

#[derive(Serialize)]
struct SummaryLine<'a> {
    summary: SummaryWithLessons<'a>,
}

/// The stream's summary, with what `--learn-online` learnt.
#[derive(Serialize)]
struct SummaryWithLessons<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    learnt: Option<&'a [Lessoned]>,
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
    if let Some(p) = &line.partner {
        out.push_str(&format!("\n  paired with frame {} ({:.3} m away)", p.frame, p.baseline));
    }
    if let Some(why) = &line.no_3d {
        out.push_str(&format!("\n  no 3D: {why}"));
    }
    out
}

/// Where the overlays go: a PNG per frame, a video, or both.
struct Overlays<'a> {
    dir: Option<&'a std::path::Path>,
    video: Option<&'a std::path::Path>,
    fps: f64,
    writer: Option<VideoWriter>,
}

impl Overlays<'_> {
    /// The frame's overlay on its left image: `DIR/<frame>.png`, and the video's next frame.
    fn write(&mut self, left: &cogstereo::ColorImage, line: &FrameLine) -> anyhow::Result<()> {
        if self.dir.is_none() && self.video.is_none() {
            return Ok(());
        }
        let drawn = overlay::draw_tracks(left, &line.detections);
        if let Some(dir) = self.dir {
            let path = dir.join(format!("{:06}.png", line.frame));
            drawn
                .save(&path)
                .with_context(|| format!("cannot write overlay {}", path.display()))?;
        }
        if let Some(path) = self.video {
            let (w, h) = (drawn.width() as usize, drawn.height() as usize);
            let writer = match &mut self.writer {
                Some(w) => w,
                None => self.writer.insert(VideoWriter::create(path, w, h, self.fps)?),
            };
            writer.write(drawn.as_raw(), w, h)?;
        }
        Ok(())
    }

    /// Closes the video, if one was written.
    fn finish(self) -> anyhow::Result<()> {
        if let Some(w) = self.writer {
            w.finish()?;
        }
        Ok(())
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).context("cannot catch Ctrl-C")?;
    in_pool(args.threads, || play(&args, &mut std::io::stdout().lock(), &stop)).map(drop)
}

/// The stream the arguments name, played: its lines written to `out` (text, or JSON with
/// `--json`), overlays and MCAP where asked, until the end or until `stop` is set; the summary.
pub fn play(args: &Args, out: &mut dyn Write, stop: &AtomicBool) -> anyhow::Result<Summary> {
    if let Some(video) = &args.video {
        // Refused before the stream starts, not after its first frame.
        let dir = video.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir.filter(|d| !d.is_dir()) {
            anyhow::bail!(
                "cannot write video {}: folder {} does not exist",
                video.display(),
                dir.display()
            );
        }
    }
    let mut opened = Opened::open(args)?;
    if let Some(n) = args.max_frames {
        opened.truncate(n);
    }
    let mono = args.mono.config()?;
    let cognizers = inputs::cognizers(&args.kb)?;
    let mut config = args.tracking.config(args.pipeline.config()?);
    if matches!(&opened, Opened::Stereo(s, _) if s.monocular) {
        config = config.monocular();
    }
    if let Some(dir) = &args.overlay_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut mcap_out = args.mcap_out.as_deref().map(McapOut::create).transpose()?;
    let focal = opened.focal();
    let (kind, root) = opened.name();
    let live = opened.live();
    let frames = opened.frames().len();
    let updates = CognizerUpdates::default();
    let mut online = match args.online.learn_online {
        true => Some(Online::open(
            &args.kb,
            inputs::preset(&args.pipeline.preset)?.0,
            root,
            OnlineConfig {
                confirm_frames: args.online.learn_confirm,
                max_sessions: args.online.learn_max,
                ..OnlineConfig::default()
            },
            updates.clone(),
        )?),
        false => None,
    };
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        let length = match live {
            true => "live".to_string(),
            false => format!("{frames} frames"),
        };
        eprintln!(
            "{kind} {}: {length}{}{}",
            root.display(),
            if focal.is_some() {
                ""
            } else {
                ", no calibration (no 3D)"
            },
            match &opened {
                Opened::Mono(_) => ", monocular",
                Opened::Stereo(s, _) if s.monocular => ", monocular (no poses: no 3D)",
                Opened::Stereo(..) => "",
            }
        );
        // A live source has no length: a spinner counts its frames.
        let (bar, template) = match live {
            true => (ProgressBar::new_spinner(), "{spinner} {pos} frames {msg}"),
            false => (ProgressBar::new(frames as u64), "{bar:40} {pos}/{len} frames {msg}"),
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        bar
    };
    let mut overlays = Overlays {
        dir: args.overlay_dir.as_deref(),
        video: args.video.as_deref(),
        fps: opened.frame_rate().unwrap_or(DEFAULT_FPS),
        writer: None,
    };
    let mut failed: Option<anyhow::Error> = None;
    let bag_headers = opened.headers();
    let on_event = |event: &Event, left: Option<&cogstereo::ColorImage>| {
        bar.inc(1);
        if failed.is_some() {
            return;
        }
        if let (Event::Frame(line), Some(left)) = (event, left) {
            if let Err(e) = overlays.write(left, line) {
                failed = Some(e);
                stop.store(true, Ordering::Relaxed);
                return;
            }
            if let Some(online) = online.as_mut() {
                let before = online.learnt.len();
                online.observe(line, left);
                if !args.json {
                    for l in &online.learnt[before..] {
                        let said = match (&l.session, &l.error) {
                            (Some(s), _) => format!("learnt session {s}"),
                            (None, e) => format!("not learnt: {}", e.as_deref().unwrap_or("")),
                        };
                        bar.suspend(|| {
                            eprintln!("frame {}: track #{} {} {}: {said}", l.frame, l.track.0, l.label, l.rect)
                        });
                    }
                }
            }
        }
        if let (Event::Frame(line), Some(out)) = (event, mcap_out.as_mut()) {
            let header = frame_header(bag_headers, line);
            if let Err(e) = out.write(&header, &line.detections, focal) {
                failed = Some(e.into());
                stop.store(true, Ordering::Relaxed);
                return;
            }
        }
        let printed = match (event, args.json) {
            (Event::Frame(line), true) => output::json_line_to(out, line),
            (Event::Frame(line), false) => bar.suspend(|| writeln!(out, "{}", text(line))).map_err(Into::into),
            (Event::Skipped(s), false) => bar
                .suspend(|| writeln!(out, "frame {}: skipped: {}", s.frame, s.reason))
                .map_err(Into::into),
            (Event::Skipped(_), true) => Ok(()),
        };
        // A closed pipe (`| head`) stops the stream.
        if let Err(e) = printed {
            failed = Some(e);
            stop.store(true, Ordering::Relaxed);
        }
    };
    let summary = match &opened {
        Opened::Stereo(source, _) => {
            let mut runner = Runner::new(&cognizers, source.rig.clone(), config).taking_updates(updates);
            cogstereo_stream::run(source, &mut runner, stop, on_event)
        }
        Opened::Mono(m) => {
            let mut runner =
                MonoRunner::new(&cognizers, m.camera, m.trajectory.clone(), config, mono).taking_updates(updates);
            run_monocular(&m.source, &mut runner, stop, on_event)
        }
    };
    bar.finish_and_clear();
    if let Some(e) = failed {
        return Err(e);
    }
    overlays.finish()?;
    if let Some(out) = mcap_out {
        out.finish()?;
    }
    let learnt = online.as_ref().map(|o| o.learnt.as_slice());
    if args.json {
        let summary = SummaryWithLessons {
            summary: &summary,
            learnt,
        };
        output::json_line_to(out, &SummaryLine { summary })?;
    } else {
        writeln!(
            out,
            "{} of {} frames processed{}, {} skipped, {} track(s); {:.1} ms per frame (median), {:.1} (p95)",
            summary.processed,
            summary.frames,
            if summary.stopped { " (stopped)" } else { "" },
            summary.skipped.len(),
            summary.tracks,
            summary.ms_per_frame.median,
            summary.ms_per_frame.p95
        )?;
        if let Some(learnt) = learnt {
            let ok = learnt.iter().filter(|l| l.session.is_some()).count();
            writeln!(out, "learnt online: {ok} session(s) into {}", args.kb.display())?;
        }
    }
    summary.check_read(root)?;
    Ok(summary)
}
