//! Detection on sequences whose truth box is known: an entity is taught from one box on the first
//! frame and looked for in every other frame. Labelled frames (an annotation file, every instance
//! boxed) are evaluated by [`annotated`], with COCO's [`average_precision`].
//!
//! Sequences:
//! - the EuRoC board (`euroc-micro`: `board_truth.json` gives the box of the 7 x 6 inner corners
//!   in every raw left frame, found by OpenCV);
//! - the OpenCV stereo chessboard (`opencv-stereo-chessboard`: `corners.json` gives the 9 x 6 inner
//!   corners of every image; the box is theirs; the board turns and changes size);
//! - synthetic sequences built in memory ([`DetectionSequence::from_images`]).
//!
//! The teaching box is the first frame's truth box rounded to whole pixels. A frame counts as
//! found when the label's most possible box has IoU >= [`FOUND_IOU`] with the truth; every other
//! box of the label with IoU below it is a false detection. Time per frame is decoding plus
//! detection, one frame after another.

use crate::dataset::folder_name;
use crate::{EvalError, Result};
use cogstereo::cognition::{one_box, Cognizer};
use cogstereo::features::extract_sample;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::recognition::detect;
use cogstereo::sampling::SamplingMode;
use cogstereo::synthetic::{DepthPath, ObjectKind, Sequence, SequenceConfig};
use cogstereo::{ColorImage, Rect};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod annotated;
pub mod average_precision;

/// A box counts as the entity from this IoU with the truth up (the PASCAL VOC rule).
pub const FOUND_IOU: f64 = 0.5;
/// The label the evaluation teaches.
pub const LABEL: &str = "target";
/// The methods of [`evaluate`].
pub const DETECTION_METHODS: [&str; 3] = ["default", "top-down", "paper"];

/// A truth box in continuous pixel coordinates `[x, y, w, h]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 4]", into = "[f64; 4]")]
pub struct TruthBox {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl From<[f64; 4]> for TruthBox {
    fn from(a: [f64; 4]) -> Self {
        Self {
            x: a[0],
            y: a[1],
            w: a[2],
            h: a[3],
        }
    }
}

impl From<TruthBox> for [f64; 4] {
    fn from(b: TruthBox) -> Self {
        [b.x, b.y, b.w, b.h]
    }
}

impl From<Rect> for TruthBox {
    fn from(r: Rect) -> Self {
        Self {
            x: r.x as f64,
            y: r.y as f64,
            w: r.w as f64,
            h: r.h as f64,
        }
    }
}

impl TruthBox {
    /// The bounding box of points `(x, y)`.
    pub fn around(points: &[[f64; 2]]) -> Option<Self> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in points {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        (x1 > x0 && y1 > y0).then_some(Self {
            x: x0,
            y: y0,
            w: x1 - x0,
            h: y1 - y0,
        })
    }

    /// Rounded to whole pixels: the box a user would draw.
    pub fn rounded(&self) -> Rect {
        let r = |v: f64| v.round().max(0.0) as usize;
        Rect::new(r(self.x), r(self.y), r(self.w), r(self.h))
    }

    /// Intersection over union with a pixel rectangle.
    pub fn iou(&self, r: &Rect) -> f64 {
        let o = TruthBox::from(*r);
        let iw = (self.x + self.w).min(o.x + o.w) - self.x.max(o.x);
        let ih = (self.y + self.h).min(o.y + o.h) - self.y.max(o.y);
        if iw <= 0.0 || ih <= 0.0 {
            return 0.0;
        }
        let inter = iw * ih;
        inter / (self.w * self.h + o.w * o.h - inter)
    }
}

/// Where a frame's pixels are.
#[derive(Debug, Clone)]
pub enum FrameSource {
    File(PathBuf),
    Image(ColorImage),
}

impl FrameSource {
    fn load(&self) -> Result<ColorImage> {
        match self {
            FrameSource::File(p) => Ok(ColorImage::open(p)?),
            FrameSource::Image(img) => Ok(img.clone()),
        }
    }
}

/// One frame with its truth box.
#[derive(Debug, Clone)]
pub struct TruthFrame {
    pub name: String,
    pub source: FrameSource,
    pub truth: TruthBox,
}

/// A sequence: the first frame teaches, the others are searched.
#[derive(Debug, Clone)]
pub struct DetectionSequence {
    /// The folder's name.
    pub dataset: String,
    /// Which kind of sequence ("euroc-board", "opencv-chessboard", "synthetic").
    pub sequence: String,
    pub frames: Vec<TruthFrame>,
}

#[derive(Deserialize)]
struct EurocTruth {
    frames: Vec<EurocFrame>,
}

#[derive(Deserialize)]
struct EurocFrame {
    frame: String,
    bbox: [f64; 4],
}

#[derive(Deserialize)]
struct ChessboardCorners {
    corners: std::collections::BTreeMap<String, Vec<[f64; 2]>>,
}

pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| EvalError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| EvalError::GroundTruth {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

impl DetectionSequence {
    /// Opens a folder: EuRoC (`board_truth.json` beside `mav0/`) or the OpenCV chessboard
    /// (`corners.json` beside `left*.jpg`).
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let dataset = folder_name(dir);
        let euroc = dir.join("board_truth.json");
        let chess = dir.join("corners.json");
        let frames = if euroc.is_file() {
            let truth: EurocTruth = read_json(&euroc)?;
            let images = dir.join("mav0/cam0/data");
            let frames = truth
                .frames
                .into_iter()
                .map(|f| TruthFrame {
                    source: FrameSource::File(images.join(&f.frame)),
                    name: f.frame,
                    truth: TruthBox::from(f.bbox),
                })
                .collect();
            ("euroc-board", frames)
        } else if chess.is_file() {
            let corners: ChessboardCorners = read_json(&chess)?;
            let frames = corners
                .corners
                .iter()
                .filter(|(name, _)| name.starts_with("left"))
                .map(|(name, pts)| {
                    let truth = TruthBox::around(pts).ok_or_else(|| EvalError::GroundTruth {
                        path: chess.clone(),
                        reason: format!("{name}: fewer than two distinct corners"),
                    })?;
                    Ok(TruthFrame {
                        name: name.clone(),
                        source: FrameSource::File(dir.join(name)),
                        truth,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            ("opencv-chessboard", frames)
        } else {
            return Err(EvalError::MissingFile {
                path: euroc,
                what: "detection truth (board_truth.json of EuRoC, or corners.json of the OpenCV chessboard)",
            });
        };
        let (sequence, frames) = frames;
        Self::new(dataset, sequence, frames)
    }

    /// A sequence of in-memory frames (synthetic sequences).
    pub fn from_images(name: &str, frames: Vec<(String, ColorImage, TruthBox)>) -> Result<Self> {
        let frames = frames
            .into_iter()
            .map(|(name, img, truth)| TruthFrame {
                name,
                source: FrameSource::Image(img),
                truth,
            })
            .collect();
        Self::new(name.to_string(), "synthetic", frames)
    }

    /// Every `step`-th frame of a synthetic sequence, with the box of its first object of `kind`
    /// as the truth; frames where it shows no pixel are left out.
    pub fn synthetic(name: &str, sequence: &Sequence, kind: ObjectKind, step: usize) -> Result<Self> {
        let mut frames = Vec::new();
        for i in (0..sequence.len()).step_by(step.max(1)) {
            let frame = sequence.frame(i)?;
            let Some(rect) = frame.rect_of(kind) else {
                continue;
            };
            frames.push((format!("frame {i}"), frame.scene.left, TruthBox::from(rect)));
        }
        Self::from_images(name, frames)
    }

    fn new(dataset: String, sequence: &str, frames: Vec<TruthFrame>) -> Result<Self> {
        if frames.len() < 2 {
            return Err(EvalError::InvalidParameter {
                name: "sequence",
                reason: format!(
                    "{dataset} has {} frame(s): one to teach and at least one to search are needed",
                    frames.len()
                ),
            });
        }
        Ok(Self {
            dataset,
            sequence: sequence.to_string(),
            frames,
        })
    }
}

/// One searched frame.
#[derive(Debug, Clone, Serialize)]
pub struct FrameResult {
    pub frame: String,
    pub truth: TruthBox,
    /// The label's most possible box.
    pub best: Option<Rect>,
    pub iou: f64,
    pub possibility: Option<f64>,
    /// Boxes of the label with IoU below [`FOUND_IOU`].
    #[serde(rename = "false")]
    pub false_boxes: usize,
    pub ms: f64,
}

/// Milliseconds per frame.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timing {
    pub median: f64,
    pub p95: f64,
}

/// One method on one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    pub method: String,
    pub frames: usize,
    pub found: usize,
    pub found_pct: f64,
    pub false_per_frame: f64,
    pub mean_iou: f64,
    pub ms_per_frame: Timing,
    /// Samples and counter-examples the teaching made.
    pub taught_samples: usize,
    pub counter_examples: usize,
    pub per_frame: Vec<FrameResult>,
}

/// The teaching frame and box.
#[derive(Debug, Clone, Serialize)]
pub struct Teach {
    pub frame: String,
    pub rect: Rect,
}

/// The whole evaluation of one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct DetectionReport {
    pub dataset: String,
    pub sequence: String,
    pub teach: Teach,
    pub methods: Vec<MethodResult>,
}

/// The synthetic sequences' frame size: a VGA camera's, where a buoy at 16 m is some 30 px wide.
pub const SYNTHETIC_SIZE: (usize, usize) = (640, 480);

/// The synthetic sequences of `eval detection --synthetic`, with the kind of entity taught: `drifting-buoys`, a red buoy approaching from 16 to 8 m (its box doubles, the most a
/// scan from the first frame's size covers), and `harbour`, the green buoy that a post passes in
/// front of, on a swaying rig.
pub fn synthetic_preset(name: &str) -> Result<(SequenceConfig, ObjectKind)> {
    match name {
        "drifting-buoys" => {
            let mut c = SequenceConfig::drifting_buoys();
            (c.width, c.height) = SYNTHETIC_SIZE;
            c.cast[0].depth = DepthPath {
                first_m: 16.0,
                last_m: 8.0,
            };
            Ok((c, ObjectKind::RedBuoy))
        }
        "harbour" => {
            let mut c = SequenceConfig::harbour();
            (c.width, c.height) = SYNTHETIC_SIZE;
            Ok((c, ObjectKind::GreenBuoy))
        }
        _ => Err(EvalError::UnknownMethod {
            name: name.to_string(),
            known: "drifting-buoys, harbour".to_string(),
        }),
    }
}

/// The pipeline configuration of a method name.
pub fn method_config(name: &str) -> Result<PipelineConfig> {
    match name {
        "default" => Ok(Preset::Default.config()),
        "top-down" => {
            let mut c = Preset::Default.config();
            c.sampling.mode = SamplingMode::TopDown;
            Ok(c)
        }
        "paper" => Ok(Preset::Paper.config()),
        // Not in DETECTION_METHODS: the default preset with each scan, to compare them.
        "scan" | "pyramid" => {
            let mut c = Preset::Default.config();
            c.sampling.mode = name.parse().map_err(|_| EvalError::UnknownMethod {
                name: name.to_string(),
                known: DETECTION_METHODS.join(", "),
            })?;
            Ok(c)
        }
        // Not in DETECTION_METHODS: the structure tensor's ablation (the former default), run on request.
        "default-tensor" => Ok(crate::recognition::default_with_tensor()),
        _ => Err(EvalError::UnknownMethod {
            name: name.to_string(),
            known: DETECTION_METHODS.join(", "),
        }),
    }
}

/// The cognizers one box teaches under `config`, as `learn` would store and `recognize` rebuild
/// them: under the default preset the made samples and the counter-examples
/// ([`one_box::teach`]); under the paper preset one sample.
pub fn teach(img: &ColorImage, rect: Rect, config: &PipelineConfig) -> Result<(Vec<Cognizer>, usize, usize)> {
    if config.cognition.mode == cogstereo::cognition::NodeMode::PerSession {
        let mut c = Cognizer::new(LABEL, config.features);
        c.learn_session(&[extract_sample(img, rect, &config.features)?], &config.cognition)?;
        c.add_extent(rect.extent());
        return Ok((vec![c], 1, 0));
    }
    let taught = one_box::teach(img, rect, LABEL, config)?;
    let positives = taught.resolved(&config.features, &config.cognition)?;
    Ok((positives, taught.made.len(), taught.counter.len()))
}

pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Teaches on the first frame and searches the others with each method.
pub fn evaluate(seq: &DetectionSequence, methods: &[&str]) -> Result<DetectionReport> {
    let first = &seq.frames[0];
    let rect = first.truth.rounded();
    let teach_img = first.source.load()?;
    let mut results = Vec::new();
    for &name in methods {
        let config = method_config(name)?;
        let (cognizers, taught_samples, counter_examples) = teach(&teach_img, rect, &config)?;
        let mut per_frame = Vec::new();
        for f in &seq.frames[1..] {
            let t0 = Instant::now();
            let img = f.source.load()?;
            let dets = detect(&img, &cognizers, &config.sampling, &config.recognition)?;
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            let mine: Vec<_> = dets.iter().filter(|d| d.label == LABEL).collect();
            let best = mine.first();
            per_frame.push(FrameResult {
                frame: f.name.clone(),
                truth: f.truth,
                best: best.map(|d| d.rect),
                iou: best.map_or(0.0, |d| f.truth.iou(&d.rect)),
                possibility: best.map(|d| d.possibility.0),
                false_boxes: mine.iter().filter(|d| f.truth.iou(&d.rect) < FOUND_IOU).count(),
                ms,
            });
        }
        let n = per_frame.len();
        let found = per_frame.iter().filter(|r| r.iou >= FOUND_IOU).count();
        let mut ms: Vec<f64> = per_frame.iter().map(|r| r.ms).collect();
        ms.sort_by(f64::total_cmp);
        results.push(MethodResult {
            method: name.to_string(),
            frames: n,
            found,
            found_pct: 100.0 * found as f64 / n as f64,
            false_per_frame: per_frame.iter().map(|r| r.false_boxes).sum::<usize>() as f64 / n as f64,
            mean_iou: per_frame.iter().map(|r| r.iou).sum::<f64>() / n as f64,
            ms_per_frame: Timing {
                median: percentile(&ms, 0.5),
                p95: percentile(&ms, 0.95),
            },
            taught_samples,
            counter_examples,
            per_frame,
        });
    }
    Ok(DetectionReport {
        dataset: seq.dataset.clone(),
        sequence: seq.sequence.clone(),
        teach: Teach {
            frame: first.name.clone(),
            rect,
        },
        methods: results,
    })
}

/// The report as a markdown table.
pub fn markdown(report: &DetectionReport) -> String {
    let mut out = format!(
        "Detection on {} ({}), taught on {} at {}:\n\n| method | frames | found % | false / frame | mean IoU | ms / frame (median, p95) | samples + counter-examples |\n|---|---:|---:|---:|---:|---:|---:|\n",
        report.dataset, report.sequence, report.teach.frame, report.teach.rect
    );
    for m in &report.methods {
        out.push_str(&format!(
            "| {} | {} | {:.1} | {:.2} | {:.3} | {:.1}, {:.1} | {} + {} |\n",
            m.method,
            m.frames,
            m.found_pct,
            m.false_per_frame,
            m.mean_iou,
            m.ms_per_frame.median,
            m.ms_per_frame.p95,
            m.taught_samples,
            m.counter_examples
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_boxes_round_and_overlap() {
        let b = TruthBox::from([627.24, 185.86, 51.74, 68.89]);
        assert_eq!(b.rounded(), Rect::new(627, 186, 52, 69));
        assert!((b.iou(&b.rounded()) - 1.0).abs() < 0.02);
        assert_eq!(b.iou(&Rect::new(0, 0, 10, 10)), 0.0);
        let around = TruthBox::around(&[[1.0, 2.0], [5.0, 3.0], [2.0, 8.0]]).unwrap();
        assert_eq!(<[f64; 4]>::from(around), [1.0, 2.0, 4.0, 6.0]);
        assert!(TruthBox::around(&[[1.0, 1.0]]).is_none());
    }

    #[test]
    fn a_folder_without_truth_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let err = DetectionSequence::open(dir.path()).unwrap_err().to_string();
        assert!(err.contains("board_truth.json"), "{err}");
    }
}
