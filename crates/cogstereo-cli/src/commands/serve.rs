//! `cogstereo serve`: the local web UI (crate `cogstereo-web`, docs/web.md) on a source fixed at
//! start: any stream `run` takes, or one stereo pair (a Middlebury folder, or --left/--right).

use crate::commands::run::{open_source, SourceArgs, TrackingArgs};
use crate::inputs;
use anyhow::Context;
use cogstereo::pipeline::Preset;
use cogstereo_web::{Access, Frames, Limits, Pair, ServeConfig, DEFAULT_MAX_PIXELS, DEFAULT_MAX_UPLOAD_BYTES};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// Bytes per MB of `--max-upload-mb`.
const BYTES_PER_MB: usize = 1024 * 1024;
/// A Middlebury 2014 folder's left and right images and calibration.
const MIDDLEBURY_LEFT: &str = "im0.png";
const MIDDLEBURY_RIGHT: &str = "im1.png";
const MIDDLEBURY_CALIB: &str = "calib.txt";

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file); created if missing. Every lesson, rename and forget of
    /// the page is one of its transactions.
    #[arg(long)]
    kb: PathBuf,
    #[command(flatten)]
    source: SourceArgs,
    /// The source, as a named option: the same as the positional SOURCE (a stream folder, a
    /// Middlebury folder holding im0.png and im1.png, a video file, a bag).
    #[arg(long = "source", value_name = "SOURCE", conflicts_with_all = ["source", "left_video"])]
    source_option: Option<PathBuf>,
    /// One stereo pair: the left image (with --right), instead of SOURCE.
    #[arg(long, requires = "right", conflicts_with_all = ["source", "source_option", "left_video"])]
    left: Option<PathBuf>,
    /// One stereo pair: the right image (with --left).
    #[arg(long, requires = "left")]
    right: Option<PathBuf>,
    #[command(flatten)]
    calib: inputs::CalibArgs,
    #[command(flatten)]
    pipeline: inputs::PipelineArgs,
    #[command(flatten)]
    tracking: TrackingArgs,
    /// Where to listen. Only a loopback address unless --allow-remote is given.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// Allow an address other machines can reach; every request, the page included, then needs
    /// the token.
    #[arg(long)]
    allow_remote: bool,
    /// The token for --allow-remote (default: a random one each run, printed at start). ASCII
    /// letters, digits and - . _ ~ only.
    #[arg(long, requires = "allow_remote")]
    token: Option<String>,
    /// Write this run's token to PATH (mode 0600), for scripts: they send it as
    /// `X-Cogstereo-Token: TOKEN`. Writes and private reads need it even on loopback.
    #[arg(long, value_name = "PATH")]
    token_file: Option<PathBuf>,
    /// One more name the `Host` header may give (repeatable), besides the address bound and, on
    /// loopback, localhost; any other Host is refused (DNS rebinding).
    #[arg(long = "allow-host", value_name = "HOST")]
    allow_hosts: Vec<String>,
    /// Largest upload, in MB.
    #[arg(long, default_value_t = DEFAULT_MAX_UPLOAD_BYTES / BYTES_PER_MB)]
    max_upload_mb: usize,
    /// Largest uploaded image, in pixels.
    #[arg(long, default_value_t = DEFAULT_MAX_PIXELS)]
    max_pixels: u64,
}

/// A folder holding a Middlebury pair (`im0.png`, `im1.png`).
fn middlebury(dir: &Path) -> bool {
    dir.join(MIDDLEBURY_LEFT).is_file() && dir.join(MIDDLEBURY_RIGHT).is_file()
}

/// The frames the arguments name.
fn frames(args: &Args) -> anyhow::Result<Frames> {
    let calibration = inputs::calibration(&args.calib)?;
    if let (Some(l), Some(r)) = (&args.left, &args.right) {
        return Ok(Frames::Pair(Pair::open(l.clone(), r.clone(), calibration)?));
    }
    if let Some(device) = &args.source.camera {
        anyhow::bail!(
            "{}: serve plays recorded streams, which it can pause and seek; a live --camera runs with `cogstereo run`",
            device.display()
        );
    }
    match &args.source.source {
        Some(dir) if dir.is_dir() && middlebury(dir) => {
            let calib = dir.join(MIDDLEBURY_CALIB);
            let rig = match calibration {
                Some(rig) => Some(rig),
                None if calib.is_file() => Some(
                    cogstereo::geometry::read_calibration(std::slice::from_ref(&calib))
                        .with_context(|| format!("calibration {}", calib.display()))?,
                ),
                None => None,
            };
            Ok(Frames::Pair(Pair::open(
                dir.join(MIDDLEBURY_LEFT),
                dir.join(MIDDLEBURY_RIGHT),
                rig,
            )?))
        }
        None if args.source.left_video.is_none() => {
            anyhow::bail!("give a SOURCE (positional, or --source SOURCE: a stream folder, a Middlebury folder, a video), --left and --right, or --left-video and --right-video")
        }
        _ => Ok(Frames::Stream(open_source(&args.source, calibration)?)),
    }
}

pub fn run(mut args: Args) -> anyhow::Result<()> {
    // `--source SOURCE` is the positional SOURCE by name (clap lets only one of them through).
    if let Some(source) = args.source_option.take() {
        args.source.source = Some(source);
    }
    let access = Access {
        addr: args.addr,
        allow_remote: args.allow_remote,
        token: args.token.clone(),
        token_file: args.token_file.clone(),
        allow_hosts: args.allow_hosts.clone(),
    };
    // Refused before anything is read.
    access.check()?;
    let preset = Preset::from_name(&args.pipeline.preset)?;
    let config = ServeConfig {
        kb: args.kb.clone(),
        frames: frames(&args)?,
        preset,
        stream: args.tracking.config(args.pipeline.config()?),
        limits: Limits {
            max_upload_bytes: args.max_upload_mb.saturating_mul(BYTES_PER_MB),
            max_pixels: args.max_pixels,
        },
    };
    Ok(cogstereo_web::run(config, access)?)
}
