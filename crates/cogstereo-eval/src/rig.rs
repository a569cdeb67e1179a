//! 3D on real rigs: windows on a calibration board seen by a raw stereo rig, matched
//! on the raw pair and on its rectified form, scored by the depth of the window centre against
//! the board's own triangulation.
//!
//! Two folder layouts:
//! - **chessboard** (OpenCV's `stereo_calib` sample): `intrinsics.yml`, `extrinsics.yml`,
//!   `leftNN.jpg` / `rightNN.jpg`, `corners.json` (the corners of every image). Four 48 x 48
//!   windows per pair, centred on the board's four outermost inner corners; the truth is their
//!   triangulation from the left and right corners with the calibration. A second truth, the
//!   *board plane*, is the same corner's point on the plane fitted to all the pair's triangulated
//!   corners (along its ray from the left camera): a corner that OpenCV located a few pixels off
//!   in one image moves its own triangulation, not the plane (left01's corner 45: 2.7 px of
//!   disparity off the plane through the other 53, whose median residual is 0.14 px).
//! - **EuRoC** (ASL layout): `mav0/cam{0,1}/sensor.yaml`, `mav0/cam{0,1}/data/*.png`,
//!   `board_truth.json` (per frame the board's centre triangulated by OpenCV, in the raw cam0
//!   frame). The data gives no corners, only that centre, and the board is tilted (its corners'
//!   depths span 2.21-2.35 m, +-3 % of the centre's), so a window anywhere but on the centre has
//!   no truth to 3 %. One 32 x 32 window per frame, centred on the centre's projection into the
//!   raw left image, in 50 frames spread evenly over the sequence; the truth is the centre.
//!
//! Those are the *chosen* windows ([`RigProtocol::Chosen`]). The *corner* protocol
//! ([`RigProtocol::Corners`]) centres windows of several sizes on every inner corner of every
//! pair, split into the board's border (the outer ring of the corner grid, where the wall
//! beside the board breaks the pattern) and its interior (only the repeating squares); the
//! truth of each is its own triangulation. On EuRoC the corners come from
//! `board_corners.json` (written by `bench/euroc_corners.py` with OpenCV's
//! `findChessboardCorners(img, (7, 6))`, the data's own recipe), as the data ships none.

pub mod curve;
pub mod split;

pub use split::{BoardSplit, SplitRow};

use crate::{EvalError, Result};
use cogstereo::geometry::{
    read_calibration, triangulate, Point2, RectifyConfig, StereoRig, TriangulationConfig, TriangulationMethod,
};
use cogstereo::matching::rig::{Rectifier, RigMatch, RigMatcher};
use cogstereo::matching::{range, MatchConfig};
use cogstereo::{ColorImage, Point3, Rect};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A depth within this share of the truth is right.
pub const DEPTH_TOLERANCE: f64 = 0.03;
/// Chessboard windows: side in pixels.
pub const CHESSBOARD_WINDOW: usize = 48;
/// EuRoC windows: side in pixels.
pub const EUROC_WINDOW: usize = 32;
/// EuRoC: frames evaluated, spread evenly over the sequence.
pub const EUROC_FRAMES: usize = 50;
/// The corner protocol's window sides in pixels.
pub const CORNER_WINDOW_SIZES: [usize; 3] = [32, 48, 64];
/// EuRoC: the board's corners per frame and camera (see the module docs).
pub const EUROC_CORNERS_FILE: &str = "board_corners.json";

/// Which windows a [`RigDataset`] holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RigProtocol {
    /// The chosen windows: four corner windows per chessboard pair, the centre per EuRoC frame.
    Chosen,
    /// A window of each of these sides on every inner corner of every pair. EuRoC's corners
    /// come from `corners`, or without it from [`EUROC_CORNERS_FILE`] in the dataset's folder.
    Corners {
        sizes: Vec<usize>,
        corners: Option<PathBuf>,
    },
}

impl Default for RigProtocol {
    fn default() -> Self {
        Self::Corners {
            sizes: CORNER_WINDOW_SIZES.to_vec(),
            corners: None,
        }
    }
}

/// One query: a window of the raw left image of pair `pair`, and the true 3D point of its
/// centre in the raw left camera's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigWindow {
    pub pair: usize,
    pub rect: Rect,
    /// The raw left pixel the window is centred on.
    pub centre: Point2,
    pub truth: Point3,
    /// The centre's point on the board plane (chessboard layout only; see the module docs).
    pub plane_truth: Option<Point3>,
    /// The inner corner the window is centred on (OpenCV's order), when it is one.
    pub corner: Option<usize>,
    /// Whether that corner is on the grid's outer ring.
    pub split: Option<BoardSplit>,
}

/// A raw stereo rig, its image pairs and the query windows.
#[derive(Debug, Clone)]
pub struct RigDataset {
    pub name: String,
    pub rig: StereoRig,
    /// (left, right) image files.
    pub pairs: Vec<(PathBuf, PathBuf)>,
    pub windows: Vec<RigWindow>,
}

/// A JSON file of the dataset (the reader of [`crate::detection`], which reads the same files).
fn read_json(path: &Path) -> Result<serde_json::Value> {
    crate::detection::read_json(path)
}

fn bad(path: &Path, reason: impl Into<String>) -> EvalError {
    EvalError::GroundTruth {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// The window of side `size` centred on `c`, moved inside a `width` x `height` image where it
/// overhangs (as the raw path places its rectified window); `None` when `c` is outside.
fn window_inside(c: Point2, size: usize, width: usize, height: usize) -> Option<Rect> {
    let inside = (0.0..width as f64).contains(&c.x) && (0.0..height as f64).contains(&c.y);
    if !inside || size > width || size > height {
        return None;
    }
    let half = (size as f64 - 1.0) / 2.0;
    let corner = |v: f64, limit: usize| ((v - half).round().max(0.0) as usize).min(limit - size);
    Some(Rect::new(corner(c.x, width), corner(c.y, height), size, size))
}

/// The window of side `size` centred (OpenCV's pixel-centre convention) on `c`, if it fits.
fn window_at(c: Point2, size: usize, width: usize, height: usize) -> Option<Rect> {
    let half = (size as f64 - 1.0) / 2.0;
    let (x, y) = ((c.x - half).round(), (c.y - half).round());
    let fits = x >= 0.0 && y >= 0.0 && x as usize + size <= width && y as usize + size <= height;
    fits.then(|| Rect::new(x as usize, y as usize, size, size))
}

/// The `[cols, rows]` inner-corner pattern of a corners file.
fn pattern(doc: &serde_json::Value, path: &Path) -> Result<(usize, usize)> {
    let (cols, rows) = match doc["pattern_inner_corners"].as_array().map(Vec::as_slice) {
        Some([c, r]) => (c.as_u64().unwrap_or(0) as usize, r.as_u64().unwrap_or(0) as usize),
        _ => return Err(bad(path, "no 'pattern_inner_corners' [cols, rows]")),
    };
    if cols < 2 || rows < 2 {
        return Err(bad(path, format!("pattern {cols} x {rows}: expected at least 2 x 2")));
    }
    Ok((cols, rows))
}

/// The corners of image `name` in a corners file: exactly `count` `[x, y]` points.
fn corner_list(doc: &serde_json::Value, name: &str, count: usize, path: &Path) -> Result<Vec<Point2>> {
    let list = doc["corners"][name]
        .as_array()
        .ok_or_else(|| bad(path, format!("no corners of {name}")))?;
    if list.len() != count {
        return Err(bad(path, format!("{name}: {} corners, expected {count}", list.len())));
    }
    list.iter()
        .map(|p| match (p[0].as_f64(), p[1].as_f64()) {
            (Some(x), Some(y)) => Ok(Point2::new(x, y)),
            _ => Err(bad(path, format!("{name}: a corner is not [x, y]"))),
        })
        .collect()
}

/// One pair's board: its corners in both raw images and their triangulation.
struct Board {
    left: Vec<Point2>,
    points: Vec<Point3>,
    plane: Option<Plane>,
    cols: usize,
    rows: usize,
}

impl Board {
    fn triangulated(rig: &StereoRig, left: Vec<Point2>, right: &[Point2], cols: usize, rows: usize) -> Result<Self> {
        let tri = TriangulationConfig {
            method: TriangulationMethod::Dlt,
            ..TriangulationConfig::default()
        };
        let points: Vec<Point3> = left
            .iter()
            .zip(right)
            .map(|(a, b)| Ok(triangulate(rig, *a, *b, &tri)?.point))
            .collect::<Result<_>>()?;
        Ok(Self {
            plane: Plane::fit(&points),
            left,
            points,
            cols,
            rows,
        })
    }

    /// A window of side `size` on corner `i`, if it fits the image.
    fn window(&self, pair: usize, i: usize, size: usize, rig: &StereoRig) -> Option<RigWindow> {
        let rect = window_at(self.left[i], size, rig.width, rig.height)?;
        Some(RigWindow {
            pair,
            rect,
            centre: self.left[i],
            truth: self.points[i],
            plane_truth: self.plane.and_then(|p| p.along_ray(self.points[i])),
            corner: Some(i),
            split: Some(BoardSplit::of(i, self.cols, self.rows)),
        })
    }

    /// The protocol's windows on this board: the four outermost corners at
    /// [`CHESSBOARD_WINDOW`], or every corner at every size.
    fn windows(&self, pair: usize, protocol: &RigProtocol, rig: &StereoRig) -> Vec<RigWindow> {
        let (c, r) = (self.cols, self.rows);
        match protocol {
            RigProtocol::Chosen => [0, c - 1, c * (r - 1), c * r - 1]
                .into_iter()
                .filter_map(|i| self.window(pair, i, CHESSBOARD_WINDOW, rig))
                .collect(),
            RigProtocol::Corners { sizes, .. } => sizes
                .iter()
                .flat_map(|&size| (0..c * r).filter_map(move |i| self.window(pair, i, size, rig)))
                .collect(),
        }
    }
}

impl RigDataset {
    /// Reads a folder of either layout (see the module docs) with the chosen windows.
    pub fn open(dir: &Path) -> Result<Self> {
        Self::open_with(dir, &RigProtocol::Chosen)
    }

    /// Reads a folder of either layout with the windows of `protocol`.
    pub fn open_with(dir: &Path, protocol: &RigProtocol) -> Result<Self> {
        if let RigProtocol::Corners { sizes, .. } = protocol {
            if sizes.is_empty() || sizes.contains(&0) {
                return Err(EvalError::InvalidParameter {
                    name: "window sizes",
                    reason: format!("{sizes:?}: expected one or more positive sides"),
                });
            }
        }
        if dir.join("corners.json").is_file() {
            Self::chessboard(dir, protocol)
        } else if dir.join("board_truth.json").is_file() {
            Self::euroc(dir, protocol)
        } else {
            Err(EvalError::MissingFile {
                path: dir.join("corners.json"),
                what: "rig ground truth (corners.json of the chessboard layout, or board_truth.json of EuRoC's)",
            })
        }
    }

    fn chessboard(dir: &Path, protocol: &RigProtocol) -> Result<Self> {
        let rig = read_calibration(&[dir.join("intrinsics.yml"), dir.join("extrinsics.yml")])?;
        let path = dir.join("corners.json");
        let doc = read_json(&path)?;
        let corners = doc["corners"]
            .as_object()
            .ok_or_else(|| bad(&path, "no 'corners' object"))?;
        let (cols, rows) = pattern(&doc, &path)?;
        let mut lefts: Vec<&String> = corners.keys().filter(|k| k.starts_with("left")).collect();
        lefts.sort();
        let (mut pairs, mut windows) = (Vec::new(), Vec::new());
        for left in lefts {
            let right = left.replacen("left", "right", 1);
            let l = corner_list(&doc, left, cols * rows, &path)?;
            let r = corner_list(&doc, &right, cols * rows, &path)?;
            let first = ColorImage::open(dir.join(left))?;
            let sized = rig.clone().with_image_size(first.width(), first.height())?;
            let board = Board::triangulated(&sized, l, &r, cols, rows)?;
            windows.extend(board.windows(pairs.len(), protocol, &sized));
            pairs.push((dir.join(left), dir.join(&right)));
        }
        Ok(Self {
            name: "chessboard".into(),
            rig,
            pairs,
            windows,
        })
    }

    fn euroc(dir: &Path, protocol: &RigProtocol) -> Result<Self> {
        let cam = |i: usize| dir.join(format!("mav0/cam{i}"));
        let rig = read_calibration(&[cam(0).join("sensor.yaml"), cam(1).join("sensor.yaml")])?;
        let path = dir.join("board_truth.json");
        let doc = read_json(&path)?;
        let frames = doc["frames"].as_array().ok_or_else(|| bad(&path, "no 'frames' list"))?;
        if frames.is_empty() {
            return Err(bad(&path, "no frames"));
        }
        let corners_path = match protocol {
            RigProtocol::Corners {
                corners: Some(path), ..
            } => path.clone(),
            _ => dir.join(EUROC_CORNERS_FILE),
        };
        let corners = match protocol {
            RigProtocol::Chosen => None,
            RigProtocol::Corners { .. } if !corners_path.is_file() => {
                return Err(EvalError::MissingFile {
                    path: corners_path,
                    what: "board corners (write them with bench/euroc_corners.py)",
                })
            }
            RigProtocol::Corners { .. } => {
                let doc = read_json(&corners_path)?;
                let pattern = pattern(&doc, &corners_path)?;
                Some((doc, pattern))
            }
        };
        let count = EUROC_FRAMES.min(frames.len());
        let (mut pairs, mut windows) = (Vec::new(), Vec::new());
        for k in 0..count {
            let f = &frames[k * frames.len() / count];
            let name = f["frame"]
                .as_str()
                .ok_or_else(|| bad(&path, "a frame without 'frame'"))?;
            let pair = pairs.len();
            if let Some((doc, (cols, rows))) = &corners {
                let n = cols * rows;
                let l = corner_list(doc, &format!("cam0/{name}"), n, &corners_path)?;
                let r = corner_list(doc, &format!("cam1/{name}"), n, &corners_path)?;
                let board = Board::triangulated(&rig, l, &r, *cols, *rows)?;
                windows.extend(board.windows(pair, protocol, &rig));
            } else {
                windows.extend(Self::euroc_centre(f, name, pair, &rig, &path)?);
            }
            pairs.push((cam(0).join("data").join(name), cam(1).join("data").join(name)));
        }
        Ok(Self {
            name: "euroc".into(),
            rig,
            pairs,
            windows,
        })
    }

    /// The chosen EuRoC window: on the projection of the frame's `centre_m`.
    fn euroc_centre(
        f: &serde_json::Value,
        name: &str,
        pair: usize,
        rig: &StereoRig,
        path: &Path,
    ) -> Result<Option<RigWindow>> {
        let c: Vec<f64> = f["centre_m"]
            .as_array()
            .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect())
            .unwrap_or_default();
        let [x, y, z] = <[f64; 3]>::try_from(c.as_slice())
            .map_err(|_| bad(path, format!("{name}: 'centre_m' is not [x, y, z]")))?;
        let centre = rig
            .left
            .project(&Vector3::new(x, y, z))
            .ok_or_else(|| bad(path, format!("{name}: the centre is behind the camera")))?;
        Ok(
            window_at(centre, EUROC_WINDOW, rig.width, rig.height).map(|rect| RigWindow {
                pair,
                rect,
                centre,
                truth: Point3 { x, y, z },
                plane_truth: None,
                corner: None,
                split: None,
            }),
        )
    }
}

/// A plane n . X = k (|n| = 1) through 3D points.
#[derive(Debug, Clone, Copy)]
struct Plane {
    normal: Vector3<f64>,
    offset: f64,
}

impl Plane {
    /// The least-squares plane: through the centroid, normal to the direction of least spread;
    /// `None` for fewer than 3 points.
    fn fit(points: &[Point3]) -> Option<Self> {
        if points.len() < 3 {
            return None;
        }
        let v: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::new(p.x, p.y, p.z)).collect();
        let c = v.iter().sum::<Vector3<f64>>() / v.len() as f64;
        let scatter = v
            .iter()
            .fold(nalgebra::Matrix3::zeros(), |m, p| m + (p - c) * (p - c).transpose());
        let eig = scatter.symmetric_eigen();
        let (min, _) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .fold((0, f64::INFINITY), |b, (i, &e)| if e < b.1 { (i, e) } else { b });
        let normal = eig.eigenvectors.column(min).into_owned();
        Some(Self {
            normal,
            offset: normal.dot(&c),
        })
    }

    /// Where the ray from the origin (the left camera) through `p` meets the plane.
    fn along_ray(&self, p: Point3) -> Option<Point3> {
        let v = Vector3::new(p.x, p.y, p.z);
        let along = self.normal.dot(&v);
        (along.abs() > 1e-12).then(|| {
            let q = v * (self.offset / along);
            Point3 { x: q.x, y: q.y, z: q.z }
        })
    }
}

/// How a window was matched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RigPath {
    /// `match` on the raw pair with its calibration.
    Raw,
    /// `rectify` (images written as 8-bit PNG), then `match` on its output, the window centred
    /// on the rectified position of the same pixel.
    Rectified,
}

/// One window's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct RigOutcome {
    pub pair: usize,
    pub rect: Rect,
    /// The window matched in the rectified left image.
    pub rectified_rect: Option<Rect>,
    pub truth_z: f64,
    /// The board plane's depth at the centre, in the same frame (chessboard layout only).
    pub plane_truth_z: Option<f64>,
    /// `None`: no point (or the window fell outside the rectified view).
    pub z: Option<f64>,
    pub accepted: bool,
    pub possibility: f64,
    pub disparity: Option<f64>,
    /// The matcher's ambiguity margin, where it measures one.
    pub margin: Option<f64>,
    pub right: bool,
    /// Right against the board plane.
    pub right_on_plane: Option<bool>,
    /// The inner corner the window is centred on, and its split.
    pub corner: Option<usize>,
    pub split: Option<BoardSplit>,
    /// The window's cost curve, for the windows that are wrong (accepted or not).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curve: Option<curve::CostCurve>,
}

/// The table row of one path.
#[derive(Debug, Clone, Serialize)]
pub struct RigSummary {
    pub path: RigPath,
    #[serde(flatten)]
    pub tally: split::Tally,
    /// The disparity range scanned (the rectified rig's, from the geometry unless given).
    pub max_disparity: usize,
    /// The corner windows by size and split ([`split::rows`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub splits: Vec<SplitRow>,
    pub outcomes: Vec<RigOutcome>,
}

fn outcome(w: &RigWindow, truth_z: f64, plane_truth_z: Option<f64>, m: Option<&RigMatch>) -> RigOutcome {
    let z = m.and_then(|m| m.point).map(|p| p.z);
    let near = |t: f64| z.is_some_and(|z| (z - t).abs() <= DEPTH_TOLERANCE * t);
    RigOutcome {
        pair: w.pair,
        rect: w.rect,
        rectified_rect: m.map(|m| m.rectified_rect.unwrap_or(m.matched.rect)),
        truth_z,
        z,
        accepted: m.is_some_and(|m| m.matched.accepted),
        possibility: m.map_or(0.0, |m| m.matched.possibility.0),
        disparity: m.map(|m| m.matched.disparity),
        margin: m.and_then(|m| m.matched.margin),
        right: near(truth_z),
        plane_truth_z,
        right_on_plane: plane_truth_z.map(near),
        corner: w.corner,
        split: w.split,
        curve: None,
    }
}

/// Rounds a rectified image to 8 bits, as `rectify` writes it to PNG.
fn quantised(img: ColorImage) -> Result<ColorImage> {
    let planes = img
        .planes()
        .map(|p| p.iter().map(|v| v.round().clamp(0.0, 255.0)).collect());
    Ok(ColorImage::from_planes(img.width(), img.height(), planes)?)
}

/// Matches every window of `ds` on one path with `config`; the windows that are wrong get their
/// cost curve ([`curve::CostCurve`]), accepted or not.
pub fn evaluate(ds: &RigDataset, path: RigPath, config: &MatchConfig) -> Result<RigSummary> {
    let first = ColorImage::open(&ds.pairs[0].0)?;
    let rectifier = Arc::new(Rectifier::new(
        &ds.rig,
        first.width(),
        first.height(),
        &RectifyConfig::default(),
    )?);
    let rect = rectifier.rectification();
    // The rectified rig as `rectify` writes it: with the range `match` would scan.
    let mut rectified_rig = rect.rectified_rig.clone();
    rectified_rig.ndisp = Some(range::max_disparity(config, Some(&rectified_rig), rectified_rig.width).0);
    let max_disparity = rectified_rig.ndisp.unwrap_or(0);
    let turned = |p: Point3| (rect.r1 * Vector3::new(p.x, p.y, p.z)).z;
    let outcomes: Vec<Vec<RigOutcome>> = ds
        .pairs
        .par_iter()
        .enumerate()
        .map(|(i, (lp, rp))| -> Result<Vec<RigOutcome>> {
            let (left, right) = (ColorImage::open(lp)?, ColorImage::open(rp)?);
            let windows: Vec<&RigWindow> = ds.windows.iter().filter(|w| w.pair == i).collect();
            let (l, r) = rectifier.rectify_pair(&left, &right)?;
            // The images the matcher sees (and the cost curves are measured on).
            let (l, r) = match path {
                RigPath::Raw => (l, r),
                RigPath::Rectified => (quantised(l)?, quantised(r)?),
            };
            let mut outcomes: Vec<RigOutcome> = match path {
                RigPath::Raw => {
                    let m = RigMatcher::rectified(l.clone(), r.clone(), rectifier.clone(), *config)?;
                    windows
                        .iter()
                        .map(|w| {
                            let plane_z = w.plane_truth.map(|p| p.z);
                            outcome(w, w.truth.z, plane_z, m.match_window(w.rect, None).ok().as_ref())
                        })
                        .collect()
                }
                RigPath::Rectified => {
                    let m = RigMatcher::new(&l, &r, Some(&rectified_rig), *config)?;
                    windows
                        .iter()
                        .map(|w| {
                            let c = rectifier.rectified_left(w.centre);
                            let found = c
                                .and_then(|c| window_inside(c, w.rect.w, l.width(), l.height()))
                                .and_then(|r| m.match_window(r, None).ok());
                            outcome(w, turned(w.truth), w.plane_truth.map(turned), found.as_ref())
                        })
                        .collect()
                }
            };
            let mut grey = None;
            for (o, w) in outcomes.iter_mut().zip(&windows) {
                let (Some(at), Some(d), false) = (o.rectified_rect, o.disparity, o.right) else {
                    continue;
                };
                let pair = grey.get_or_insert_with(|| curve::GreyPair::new(&l, &r));
                let truth_d = curve::disparity_of(&rectified_rig, turned(w.truth));
                o.curve = Some(curve::CostCurve::measure(pair, at, max_disparity, d, truth_d));
            }
            Ok(outcomes)
        })
        .collect::<Result<_>>()?;
    Ok(summarise(path, max_disparity, outcomes.into_iter().flatten().collect()))
}

fn summarise(path: RigPath, max_disparity: usize, outcomes: Vec<RigOutcome>) -> RigSummary {
    RigSummary {
        path,
        tally: split::Tally::of(&outcomes),
        max_disparity,
        splits: split::rows(&outcomes),
        outcomes,
    }
}

/// The markdown table of some summaries.
pub fn table(dataset: &str, rows: &[RigSummary]) -> String {
    let mut out = String::from(
        "| dataset | path | windows | range (px) | Z within 3 % | Z within 3 % of the board plane | wrong but accepted | accepted % | right and accepted % | median Z error % |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {dataset} | {} | {} | 0..{} | {:.1} % | {} | {} | {:.1} | {:.1} | {:.2} |\n",
            match r.path {
                RigPath::Raw => "raw pair",
                RigPath::Rectified => "rectify, then match",
            },
            r.tally.windows,
            r.max_disparity,
            r.tally.within,
            r.tally.within_plane.map_or("n/a".to_string(), |v| format!("{v:.1} %")),
            r.tally.wrong_accepted,
            r.tally.accepted,
            r.tally.right_accepted,
            r.tally.median_error
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_centred_on_the_pixel_and_must_fit() {
        assert_eq!(
            window_at(Point2::new(23.5, 23.5), 48, 100, 100),
            Some(Rect::new(0, 0, 48, 48))
        );
        assert_eq!(
            window_at(Point2::new(30.2, 40.0), 4, 100, 100),
            Some(Rect::new(29, 39, 4, 4))
        );
        assert_eq!(window_at(Point2::new(10.0, 50.0), 48, 100, 100), None);
        assert_eq!(window_at(Point2::new(90.0, 50.0), 48, 100, 100), None);
        assert_eq!(
            window_inside(Point2::new(90.0, 50.0), 48, 100, 100),
            Some(Rect::new(52, 27, 48, 48))
        );
        assert_eq!(window_inside(Point2::new(100.5, 50.0), 48, 100, 100), None);
    }

    #[test]
    fn the_summary_counts_wrong_accepted_windows() {
        let o = |z: Option<f64>, accepted| RigOutcome {
            pair: 0,
            rect: Rect::new(0, 0, 1, 1),
            truth_z: 1.0,
            plane_truth_z: None,
            rectified_rect: None,
            z,
            accepted,
            possibility: 0.0,
            disparity: None,
            margin: None,
            right: z.is_some_and(|z: f64| (z - 1.0).abs() <= DEPTH_TOLERANCE),
            right_on_plane: None,
            corner: None,
            split: None,
            curve: None,
        };
        let s = summarise(
            RigPath::Raw,
            10,
            vec![
                o(Some(1.01), true),
                o(Some(1.5), true),
                o(None, false),
                o(Some(0.99), false),
            ],
        );
        assert_eq!(s.tally.within, 50.0);
        assert_eq!(s.tally.wrong_accepted, 1);
        assert_eq!(s.tally.accepted, 50.0);
        assert_eq!(s.tally.right_accepted, 50.0);
        assert_eq!(s.tally.within_plane, None);
        assert!(s.splits.is_empty());
    }

    #[test]
    fn the_plane_truth_lies_on_the_fitted_plane_along_the_ray() {
        // Points of the plane z = 1 + 0.5 x, one of them pushed off it along its ray.
        let on = |x: f64, y: f64| Point3 { x, y, z: 1.0 + 0.5 * x };
        let mut pts: Vec<Point3> = (0..5)
            .flat_map(|i| (0..4).map(move |j| on(i as f64 * 0.1, j as f64 * 0.1)))
            .collect();
        let plane = Plane::fit(&pts).unwrap();
        let q = on(0.2, 0.1);
        pts[0] = Point3 {
            x: q.x * 1.1,
            y: q.y * 1.1,
            z: q.z * 1.1,
        };
        let back = plane.along_ray(pts[0]).unwrap();
        assert!(
            (back.x - q.x).abs() < 1e-9 && (back.y - q.y).abs() < 1e-9 && (back.z - q.z).abs() < 1e-9,
            "{back:?}"
        );
        assert!(Plane::fit(&pts[..2]).is_none());
    }
}
