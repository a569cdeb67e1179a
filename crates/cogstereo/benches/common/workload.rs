//! The benchmark workload, shared by the criterion benchmarks (`benches/*.rs`) and by
//! `cogstereo bench` (which includes this file with `#[path]`), so that both time the same thing.
//!
//! - The pair: a Middlebury folder (`im0.png`, `im1.png`, `calib.txt`), by default Motorcycle from
//!   `$COGSTEREO_DATA` or `../shared/data` beside the workspace; without it, a synthetic scene of
//!   Motorcycle's size (`cogstereo::synthetic`).
//! - Entities learnt from the left image itself: entity i is one top-down sample, learnt from a
//!   session of that sample and its crops shifted by [`SESSION_SHIFT_PX`], so that `detect` finds
//!   it again and `locate` has real detections to match.
//! - The pixel-reading floor: one pass of 3x3 filtering over the three channels of both images,
//!   the least work any feature needs; every timing is also given as a multiple of it.

use cogstereo::cognition::{CognitionConfig, Cognizer, Node};
use cogstereo::features::{extract_sample, spatial, FeatureConfig, FeatureVector};
use cogstereo::geometry::{read_middlebury, StereoRig};
use cogstereo::image::CHANNELS;
use cogstereo::sampling::{resize, top_down, Sample, SampleSize, SamplingConfig};
use cogstereo::synthetic::{generate, SceneConfig};
use cogstereo::{ColorImage, Rect, Result};
use std::path::{Path, PathBuf};

/// The dataset folder under the data directory.
pub const MOTORCYCLE: &str = "middlebury-motorcycle";
/// Motorcycle's size, for the synthetic stand-in.
pub const MOTORCYCLE_SIZE: (usize, usize) = (741, 500);
/// The full-pipeline setting: 10 learnt entities.
pub const LOCATE_ENTITIES: usize = 10;
/// The recognition setting: 100 entities of 10 nodes each.
pub const RECOGNITION_ENTITIES: usize = 100;
pub const RECOGNITION_NODES: usize = 10;
/// Side of the matching benchmark's window (the 64 x 64).
pub const MATCH_WINDOW: usize = 64;
/// Disparities scanned by the matching benchmarks (the 64; Motorcycle's ndisp).
pub const MATCH_DISPARITIES: usize = 64;
/// Shifts (px) of the extra crops of a learning session: the node gets a spread from them.
pub const SESSION_SHIFT_PX: [(isize, isize); 5] = [(0, 0), (-2, 0), (2, 0), (0, -2), (0, 2)];
/// Entities are drawn from samples with k in this range: small enough to be objects, large
/// enough to be distinctive.
pub const ENTITY_K: std::ops::RangeInclusive<usize> = 6..=28;

/// A rectified stereo pair to time.
pub struct Workload {
    /// Where it came from: the folder's name, or "synthetic".
    pub name: String,
    pub left: ColorImage,
    pub right: ColorImage,
    pub rig: Option<StereoRig>,
}

impl Workload {
    /// Pixels of one image.
    pub fn pixels(&self) -> usize {
        self.left.width() * self.left.height()
    }

    /// The pair resized by `scale` (area averaging when shrinking, bilinear when growing, as every
    /// sample is), with the rig's focal length, principal points and ndisp scaled alike.
    pub fn scaled(&self, scale: f64) -> Result<Workload> {
        let size = |n: usize| ((n as f64 * scale).round() as usize).max(1);
        let (w, h) = (size(self.left.width()), size(self.left.height()));
        let to = SampleSize { u: w, v: h };
        let (left, right) = (
            resize(&self.left, self.left.rect(), to)?,
            resize(&self.right, self.right.rect(), to)?,
        );
        let rig = match &self.rig {
            Some(r) => Some(StereoRig::rectified(
                r.left.fx() * scale,
                r.left.cx() * scale,
                r.right.cx() * scale,
                r.left.cy() * scale,
                r.baseline(),
                w,
                h,
                r.ndisp.map(size),
            )?),
            None => None,
        };
        Ok(Workload {
            name: format!("{} x{scale}", self.name),
            left,
            right,
            rig,
        })
    }

    /// The matching benchmarks' window: 64 x 64 at the image centre, moved right so that every one
    /// of the 64 disparities stays inside the image.
    pub fn match_window(&self) -> Rect {
        let (w, h) = (self.left.width(), self.left.height());
        let side = MATCH_WINDOW.min(w).min(h);
        let x = (w.saturating_sub(side) / 2).max(MATCH_DISPARITIES.min(w - side));
        Rect::new(x, (h - side) / 2, side, side)
    }
}

/// `$COGSTEREO_DATA`, else `../shared/data` beside the workspace.
pub fn data_dir() -> PathBuf {
    match std::env::var_os("COGSTEREO_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// The default dataset folder: Motorcycle under [`data_dir`].
pub fn default_dataset() -> PathBuf {
    data_dir().join(MOTORCYCLE)
}

/// Reads a Middlebury folder (`im0.png`, `im1.png`, optional `calib.txt`).
pub fn open_dataset(dir: &Path) -> Result<Workload> {
    let left = ColorImage::open(dir.join("im0.png"))?;
    let right = ColorImage::open(dir.join("im1.png"))?;
    left.check_same_size(&right)?;
    let calib = dir.join("calib.txt");
    let rig = if calib.exists() {
        Some(read_middlebury(&calib)?)
    } else {
        None
    };
    let name = dir
        .file_name()
        .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
    Ok(Workload { name, left, right, rig })
}

/// A synthetic scene of `width` x `height` (seed 1), the stand-in when no dataset is present.
pub fn synthetic(width: usize, height: usize) -> Result<Workload> {
    let scene = generate(&SceneConfig {
        width,
        height,
        ..SceneConfig::default()
    })?;
    Ok(Workload {
        name: "synthetic".into(),
        left: scene.left,
        right: scene.right,
        rig: Some(scene.rig),
    })
}

/// The folder `dir` when it holds a pair, else the synthetic stand-in; the second value says why
/// the stand-in was taken.
pub fn load_or_synthetic(dir: &Path) -> Result<(Workload, Option<String>)> {
    if dir.join("im0.png").exists() && dir.join("im1.png").exists() {
        return Ok((open_dataset(dir)?, None));
    }
    let (w, h) = MOTORCYCLE_SIZE;
    let why = format!(
        "no stereo pair in {}: timing a synthetic {w}x{h} scene instead",
        dir.display()
    );
    Ok((synthetic(w, h)?, Some(why)))
}

/// The pixel-reading floor: one 3x3 Gaussian pass over every channel of both images.
pub fn floor(left: &ColorImage, right: &ColorImage) -> f32 {
    let mut checksum = 0.0;
    for img in [left, right] {
        for c in 0..CHANNELS {
            let out = spatial::smooth(img.plane(c), img.width(), img.height());
            checksum += out[out.len() / 2];
        }
    }
    checksum
}

/// `count` samples of `img` spread evenly over the top-down samples with k in [`ENTITY_K`].
pub fn entity_samples(img: &ColorImage, count: usize) -> Vec<Sample> {
    let all: Vec<Sample> = top_down(
        img.width(),
        img.height(),
        &SamplingConfig {
            max_k: *ENTITY_K.end(),
            ..SamplingConfig::default()
        },
    )
    .into_iter()
    .filter(|s| ENTITY_K.contains(&s.k))
    .collect();
    if all.is_empty() || count == 0 {
        return Vec::new();
    }
    (0..count)
        .map(|i| all[(i * all.len() / count + all.len() / (2 * count)) % all.len()])
        .collect()
}

/// `rect` shifted by `(dx, dy)`, clamped inside the image.
fn shifted(rect: Rect, (dx, dy): (isize, isize), width: usize, height: usize) -> Rect {
    let clamp = |v: usize, d: isize, room: usize| (v as isize + d).clamp(0, room as isize) as usize;
    Rect {
        x: clamp(rect.x, dx, width - rect.w),
        y: clamp(rect.y, dy, height - rect.h),
        ..rect
    }
}

/// One node learnt from `rect` and its shifted crops.
pub fn learn_node(img: &ColorImage, rect: Rect, features: &FeatureConfig, label: &str) -> Result<Node> {
    let vectors: Vec<FeatureVector> = SESSION_SHIFT_PX
        .iter()
        .map(|&d| extract_sample(img, shifted(rect, d, img.width(), img.height()), features))
        .collect::<Result<_>>()?;
    Node::from_session(label, &vectors, &CognitionConfig::default())
}

/// `count` entities learnt from the left image (see the module documentation).
pub fn learn_entities(img: &ColorImage, count: usize, features: &FeatureConfig) -> Result<Vec<Cognizer>> {
    entity_samples(img, count)
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let label = format!("entity-{i}");
            let mut c = Cognizer::new(label.clone(), *features);
            c.nodes.push(learn_node(img, s.rect, features, &label)?);
            Ok(c)
        })
        .collect()
}

/// `entities` cognizers of `nodes` nodes each, every node learnt from a different sample of the
/// left image: the recognition benchmark's knowledge base.
pub fn many_entities(
    img: &ColorImage,
    entities: usize,
    nodes: usize,
    features: &FeatureConfig,
) -> Result<Vec<Cognizer>> {
    let samples = entity_samples(img, entities * nodes);
    let mut out: Vec<Cognizer> = (0..entities)
        .map(|i| Cognizer::new(format!("entity-{i}"), *features))
        .collect();
    for (i, s) in samples.iter().enumerate() {
        let c = &mut out[i % entities];
        let node = learn_node(img, s.rect, features, &c.label)?;
        c.nodes.push(node);
    }
    Ok(out)
}

/// Median, min and max of timings in milliseconds (sorted in place).
pub fn summary(ms: &mut [f64]) -> (f64, f64, f64) {
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    if n == 0 {
        return (0.0, 0.0, 0.0);
    }
    let median = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    (median, ms[0], ms[n - 1])
}
