//! Loading what the subcommands take: images, stereo pairs, calibrations, presets.

use anyhow::{Context, Result};
use cogstereo::geometry::StereoRig;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::ColorImage;
use std::path::{Path, PathBuf};

/// Reads one image; the error names the file.
pub fn image(path: &Path) -> Result<ColorImage> {
    Ok(ColorImage::open(path)?)
}

/// Reads a stereo pair and checks that both images have one size.
pub fn pair(left: &Path, right: &Path) -> Result<(ColorImage, ColorImage)> {
    let (l, r) = (image(left)?, image(right)?);
    l.check_same_size(&r).with_context(|| format!("stereo pair {} / {}", left.display(), right.display()))?;
    Ok((l, r))
}

/// Reads the calibration files given with `--calib` (one file, or a pair such as OpenCV's
/// intrinsics.yml + extrinsics.yml).
pub fn calibration(paths: &[PathBuf]) -> Result<Option<StereoRig>> {
    match paths {
        [] => Ok(None),
        [one] => Ok(Some(cogstereo::geometry::read_middlebury(one)?)),
        _ => anyhow::bail!("{} calibration files given; this build reads one Middlebury calib.txt", paths.len()),
    }
}

/// The pipeline configuration of a preset name.
pub fn preset(name: &str) -> Result<(Preset, PipelineConfig)> {
    let p = Preset::from_name(name)?;
    Ok((p, p.config()))
}

/// The cognizers of a knowledge base, opened read-only (recognition never writes).
pub fn cognizers(kb: &Path) -> Result<Vec<cogstereo::cognition::Cognizer>> {
    let store = cogstereo_store::KnowledgeBase::open_read_only(kb)?;
    let c = store.cognizers()?;
    if c.is_empty() {
        anyhow::bail!("knowledge base {} holds no entity: learn one first (cogstereo learn)", kb.display());
    }
    Ok(c)
}
