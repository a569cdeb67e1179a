//! `cogstereo rectify`: undistort and rectify a raw stereo pair from its calibration, and write
//! the rectified pair with its calibration in Middlebury form, ready for `match` and `locate`.

use crate::{inputs, output};
use anyhow::{bail, Context};
use cogstereo::geometry::{
    read_calibration_with, read_ros_pair, stereo_rectify, write_middlebury, CalibrationOptions, KittiPair,
    Rectification, RectifyConfig, StereoRig,
};
use cogstereo::matching::{range, MatchConfig};
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Calibration: one Middlebury calib.txt or KITTI calib_cam_to_cam.txt, or OpenCV's
    /// intrinsics.yml and extrinsics.yml (give --calib twice).
    #[arg(long)]
    calib: Vec<PathBuf>,
    /// ROS camera_info YAML of the left camera (with --calib-right).
    #[arg(long, requires = "calib_right", conflicts_with = "calib")]
    calib_left: Option<PathBuf>,
    /// ROS camera_info YAML of the right camera (with --calib-left).
    #[arg(long, requires = "calib_left", conflicts_with = "calib")]
    calib_right: Option<PathBuf>,
    /// KITTI: the camera pair, 00-01 (grey) or 02-03 (colour).
    #[arg(long, default_value = "00-01")]
    kitti_cameras: KittiPair,
    /// Raw left image.
    #[arg(long)]
    left: PathBuf,
    /// Raw right image.
    #[arg(long)]
    right: PathBuf,
    /// Output folder: left.png, right.png, calib.txt.
    #[arg(long)]
    out: PathBuf,
    /// OpenCV's alpha: 0 crops to pixels valid in both images, 1 keeps every source pixel.
    #[arg(long, default_value_t = 0.0)]
    alpha: f64,
    /// Use the rectification the calibration file carries (OpenCV R1 R2 P1 P2, ROS R and P,
    /// KITTI R_rect and P_rect) instead of computing Bouguet's.
    #[arg(long)]
    stored: bool,
    /// ndisp to write into calib.txt (default: from --min-depth, else the calibration's, else
    /// from a nearest depth of 0.2 m).
    #[arg(long, conflicts_with = "min_depth")]
    ndisp: Option<usize>,
    /// Nearest depth of interest, in metres: sets ndisp = ceil(f B / Z - doffs), as far as the
    /// image width allows.
    #[arg(long)]
    min_depth: Option<f64>,
}

/// What `rectify` prints: the rectified rig and where the files went.
#[derive(Serialize)]
struct Summary {
    left: PathBuf,
    right: PathBuf,
    calib: PathBuf,
    focal: f64,
    baseline: f64,
    doffs: f64,
    ndisp: Option<usize>,
    /// R1, R2 (3x3), P1, P2 (3x4) and Q (4x4), row by row.
    r1: Vec<Vec<f64>>,
    r2: Vec<Vec<f64>>,
    p1: Vec<Vec<f64>>,
    p2: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
}

/// A matrix as a list of rows (nalgebra itself serialises column-major).
fn rows(n_rows: usize, n_cols: usize, at: impl Fn((usize, usize)) -> f64) -> Vec<Vec<f64>> {
    (0..n_rows).map(|i| (0..n_cols).map(|j| at((i, j))).collect()).collect()
}

fn calibration(args: &Args) -> anyhow::Result<StereoRig> {
    Ok(match (&args.calib_left, &args.calib_right) {
        (Some(l), Some(r)) => read_ros_pair(l, r)?,
        _ if args.calib.is_empty() => {
            bail!("give --calib FILE (twice for OpenCV), or --calib-left and --calib-right for ROS")
        }
        _ => read_calibration_with(
            &args.calib,
            &CalibrationOptions {
                kitti: args.kitti_cameras,
            },
        )?,
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (left, right) = inputs::pair(&args.left, &args.right)?;
    let rig = calibration(&args)?
        .with_image_size(left.width(), left.height())
        .context("the images do not fit the calibration")?;
    let mut rect = if args.stored {
        Rectification::from_stored(&rig)?
    } else {
        let config = RectifyConfig {
            alpha: args.alpha,
            ..Default::default()
        };
        stereo_rectify(&rig, &config)?
    };
    let r = &mut rect.rectified_rig;
    if let Some(z) = args.min_depth {
        if !(z.is_finite() && z > 0.0) {
            bail!("--min-depth {z} must be a positive number of metres");
        }
    }
    // The range `match` would scan on this rig, written down so that it scans the same.
    let matching = MatchConfig {
        max_disparity: args.ndisp,
        min_depth: args.min_depth,
        ..MatchConfig::default()
    };
    r.ndisp = Some(range::max_disparity(&matching, Some(r), r.width).0.max(1));
    let pair = rect.rectify_pair(&left, &right)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let summary = Summary {
        left: args.out.join("left.png"),
        right: args.out.join("right.png"),
        calib: args.out.join("calib.txt"),
        focal: rect.rectified_rig.left.fx(),
        baseline: rect.rectified_rig.baseline(),
        doffs: rect.rectified_rig.doffs(),
        ndisp: rect.rectified_rig.ndisp,
        r1: rows(3, 3, |ij| rect.r1[ij]),
        r2: rows(3, 3, |ij| rect.r2[ij]),
        p1: rows(3, 4, |ij| rect.p1[ij]),
        p2: rows(3, 4, |ij| rect.p2[ij]),
        q: rows(4, 4, |ij| rect.q[ij]),
    };
    pair.left.save(&summary.left)?;
    pair.right.save(&summary.right)?;
    write_middlebury(&summary.calib, &rect.rectified_rig)?;
    output::json_line(&summary)
}
