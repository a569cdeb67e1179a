//! Loading what the subcommands take: images, stereo pairs, calibrations, presets.

use anyhow::{Context, Result};
use cogstereo::cognition::Cognizer;
use cogstereo::geometry::{
    read_calibration_with, read_camera, read_ros_pair, CalibrationOptions, CameraCalibration, KittiPair, StereoRig,
};
use cogstereo::matching::MemoryBudget;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::sampling::SamplingMode;
use cogstereo::ColorImage;
use cogstereo_stream::PipelineOverrides;
use std::path::{Path, PathBuf};

/// Reads one image; the error names the file.
pub fn image(path: &Path) -> Result<ColorImage> {
    Ok(ColorImage::open(path)?)
}

/// Reads a stereo pair and checks that both images have one size.
pub fn pair(left: &Path, right: &Path) -> Result<(ColorImage, ColorImage)> {
    let (l, r) = (image(left)?, image(right)?);
    l.check_same_size(&r)
        .with_context(|| format!("stereo pair {} / {}", left.display(), right.display()))?;
    Ok((l, r))
}

/// The calibration options shared by `match` and `locate`.
#[derive(clap::Args, Debug, Default)]
pub struct CalibArgs {
    /// Calibration file: Middlebury calib.txt, KITTI calib_cam_to_cam.txt, or OpenCV YAML
    /// (repeat for intrinsics.yml + extrinsics.yml).
    #[arg(long)]
    pub calib: Vec<PathBuf>,
    /// ROS camera_info YAML of the left camera (with --calib-right).
    #[arg(long, requires = "calib_right", conflicts_with = "calib")]
    pub calib_left: Option<PathBuf>,
    /// ROS camera_info YAML of the right camera (with --calib-left).
    #[arg(long, requires = "calib_left")]
    pub calib_right: Option<PathBuf>,
    /// KITTI camera pair: 00-01 (grey, default) or 02-03 (colour).
    #[arg(long)]
    pub kitti_cameras: Option<KittiPair>,
}

/// A stereo pair and its calibration, as `match` and `locate` take them.
#[derive(clap::Args, Debug)]
pub struct PairArgs {
    #[arg(long)]
    pub left: PathBuf,
    #[arg(long)]
    pub right: PathBuf,
    #[command(flatten)]
    pub calib: CalibArgs,
}

impl PairArgs {
    /// The two images (checked to have one size), then the calibration, if any.
    pub fn read(&self) -> Result<(ColorImage, ColorImage, Option<StereoRig>)> {
        let (left, right) = pair(&self.left, &self.right)?;
        Ok((left, right, calibration(&self.calib)?))
    }
}

/// Reads the calibration the options name, if any.
pub fn calibration(args: &CalibArgs) -> Result<Option<StereoRig>> {
    if let (Some(l), Some(r)) = (&args.calib_left, &args.calib_right) {
        return Ok(Some(read_ros_pair(l, r)?));
    }
    if args.calib.is_empty() {
        return Ok(None);
    }
    let options = CalibrationOptions {
        kitti: args.kitti_cameras.unwrap_or_default(),
    };
    Ok(Some(read_calibration_with(&args.calib, &options)?))
}

/// The calibration of one camera (a monocular stream) the options name, if any: one EuRoC
/// `sensor.yaml` or ROS `camera_info`, or a stereo calibration's left camera.
pub fn camera(args: &CalibArgs) -> Result<Option<CameraCalibration>> {
    let options = CalibrationOptions {
        kitti: args.kitti_cameras.unwrap_or_default(),
    };
    let paths = match &args.calib_left {
        Some(left) => vec![left.clone()],
        None => args.calib.clone(),
    };
    if paths.is_empty() {
        return Ok(None);
    }
    Ok(Some(read_camera(&paths, &options)?))
}

/// The memory of forward and inverse matching, shared by `match` and `locate`.
#[derive(clap::Args, Debug, Default)]
pub struct TableArgs {
    /// Most memory (MiB) the summed-area tables of forward and inverse matching may take per
    /// image; a window that needs more is refused (default: 128).
    #[arg(long, value_name = "MIB")]
    pub table_budget: Option<usize>,
}

impl TableArgs {
    /// Sets what was given over the preset.
    pub fn apply(&self, overrides: &mut PipelineOverrides) {
        overrides.table_budget = self.table_budget.map(MemoryBudget::from_mib);
    }
}

/// Where recognition looks, shared by `recognize` and `locate`.
#[derive(clap::Args, Debug, Default)]
pub struct SamplingArgs {
    /// Largest k of the top-down sampling.
    #[arg(long)]
    pub max_k: Option<usize>,
    /// Where to look: scan (the whole image at the taught sizes, 0.5x to 2x; the default
    /// preset's), pyramid (one feature pyramid per frame shared by every entity, windows stepped
    /// by a cell) or top-down (the paper's samples S_1..S_max_k; the paper preset's).
    #[arg(long, value_name = "top-down|scan|pyramid")]
    pub sampling: Option<SamplingMode>,
}

impl SamplingArgs {
    /// Sets what was given over the preset.
    pub fn apply(&self, overrides: &mut PipelineOverrides) {
        (overrides.max_k, overrides.sampling) = (self.max_k, self.sampling);
    }
}

/// The pipeline configuration of a preset name.
pub fn preset(name: &str) -> Result<(Preset, PipelineConfig)> {
    let p = Preset::from_name(name)?;
    Ok((p, p.config()))
}

/// The preset of a name, with nothing set over it yet.
pub fn overrides(name: &str) -> Result<PipelineOverrides> {
    Ok(PipelineOverrides::of(Preset::from_name(name)?))
}

/// The pipeline options of `locate` and `run`: the preset, where to look, the disparity range.
#[derive(clap::Args, Debug)]
pub struct PipelineArgs {
    #[command(flatten)]
    pub sampling: SamplingArgs,
    #[command(flatten)]
    pub tables: TableArgs,
    /// Largest disparity scanned (default: from the calibration, as `match` takes it).
    #[arg(long)]
    pub max_disparity: Option<usize>,
    #[arg(long, default_value = "default")]
    pub preset: String,
}

impl PipelineArgs {
    /// The preset's configuration with the options given.
    pub fn config(&self) -> Result<PipelineConfig> {
        let mut overrides = overrides(&self.preset)?;
        self.sampling.apply(&mut overrides);
        overrides.max_disparity = self.max_disparity;
        self.tables.apply(&mut overrides);
        Ok(overrides.config())
    }
}

/// The cognizers of a knowledge base, opened read-only (recognition never writes), ready to
/// recognise ([`cogstereo_store::KnowledgeBase::cognizers`]).
pub fn cognizers(kb: &Path) -> Result<Vec<Cognizer>> {
    Ok(cogstereo_store::KnowledgeBase::open_read_only(kb)?.cognizers()?)
}
