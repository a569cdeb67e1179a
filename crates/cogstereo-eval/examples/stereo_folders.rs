//! Writes stereo folders in the Middlebury 2014 layout (`im0.png`, `im1.png`, `disp0.pfm`) that
//! `cogstereo eval stereo` reads, for checking that the default matching generalises beyond the
//! data it was tuned on (`docs/EVALUATION.md`, "Does it generalise?"):
//!
//! - `stereo_folders synthetic OUT SEED [WIDTH HEIGHT]`: a synthetic maritime scene of
//!   `cogstereo::synthetic` with its exact ground truth; left pixels that the right camera does not
//!   see are unknown (`inf`), as in Middlebury;
//! - `stereo_folders downscale SRC OUT`: a Middlebury folder at half size (2 x 2 box average;
//!   a ground-truth pixel is the mean of its four, halved, and unknown unless all four are known).
//!
//! Neither writes `calib.txt`: pass `--max-disparity` to `cogstereo eval stereo`. The largest
//! ground-truth disparity is printed.

use cogstereo::synthetic::{generate, SceneConfig};
use cogstereo::ColorImage;
use cogstereo_eval::dataset::{DisparityMap, GroundTruthSource, StereoDataset, GROUND_TRUTH, LEFT_IMAGE, RIGHT_IMAGE};
use cogstereo_eval::pfm::write_pfm;
use std::path::Path;

/// Pixels per side of a block averaged by `downscale`.
const FACTOR: usize = 2;

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

/// Writes the pair and the ground truth; prints the largest known disparity.
fn write_folder(out: &Path, left: &ColorImage, right: &ColorImage, gt: &DisparityMap) -> AnyResult<()> {
    std::fs::create_dir_all(out)?;
    left.save(out.join(LEFT_IMAGE))?;
    right.save(out.join(RIGHT_IMAGE))?;
    write_pfm(out.join(GROUND_TRUTH), &gt.to_pfm())?;
    let max = (0..gt.height())
        .flat_map(|y| (0..gt.width()).filter_map(move |x| gt.get(x, y)))
        .fold(0.0, f64::max);
    println!(
        "{}: {}x{}, largest ground-truth disparity {max:.1} px",
        out.display(),
        left.width(),
        left.height()
    );
    Ok(())
}

fn synthetic(out: &Path, seed: u64, size: Option<(usize, usize)>) -> AnyResult<()> {
    let base = SceneConfig::default();
    let (width, height) = size.unwrap_or((base.width, base.height));
    let scene = generate(&SceneConfig {
        seed,
        width,
        height,
        ..base
    })?;
    write_folder(out, &scene.left, &scene.right, &DisparityMap::of_scene(&scene)?)
}

/// The 2 x 2 box average of every plane.
fn halve(img: &ColorImage) -> AnyResult<ColorImage> {
    let (w, h) = (img.width() / FACTOR, img.height() / FACTOR);
    let plane = |c: usize| -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w * FACTOR, i / w * FACTOR);
                let sum: f32 = (0..FACTOR * FACTOR)
                    .map(|k| img.get(c, x + k % FACTOR, y + k / FACTOR))
                    .sum();
                sum / (FACTOR * FACTOR) as f32
            })
            .collect()
    };
    Ok(ColorImage::from_planes(w, h, [plane(0), plane(1), plane(2)])?)
}

fn downscale(src: &Path, out: &Path) -> AnyResult<()> {
    let ds = StereoDataset::open(src, &GroundTruthSource::MiddleburyPfm)?;
    let (w, h) = (ds.left.width() / FACTOR, ds.left.height() / FACTOR);
    let gt: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w * FACTOR, i / w * FACTOR);
            let known: Option<Vec<f64>> = (0..FACTOR * FACTOR)
                .map(|k| ds.ground_truth.get(x + k % FACTOR, y + k / FACTOR))
                .collect();
            known.map_or(f32::INFINITY, |v| {
                (v.iter().sum::<f64>() / (v.len() * FACTOR) as f64) as f32
            })
        })
        .collect();
    let gt = DisparityMap::new(w, h, gt)?;
    write_folder(out, &halve(&ds.left)?, &halve(&ds.right)?, &gt)
}

const USAGE: &str = "usage: stereo_folders synthetic OUT SEED [WIDTH HEIGHT] | stereo_folders downscale SRC OUT";

fn main() -> AnyResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["synthetic", out, seed] => synthetic(Path::new(out), seed.parse()?, None),
        ["synthetic", out, seed, w, h] => synthetic(Path::new(out), seed.parse()?, Some((w.parse()?, h.parse()?))),
        ["downscale", src, out] => downscale(Path::new(src), Path::new(out)),
        _ => Err(USAGE.into()),
    }
}
