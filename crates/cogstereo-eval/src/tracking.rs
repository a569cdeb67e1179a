//! An entity taught from one box and followed through a monocular video with a truth box per
//! frame (the Online Tracking Benchmark's layout), through the stream runner's tracking: what
//! `cogstereo run` does on the same frames.
//!
//! **Layout.** A folder with `img/` (the frames, in name order: `0001.jpg`, ...) and
//! `groundtruth_rect.txt`, one `x y w h` line per frame, separated by tabs, commas or spaces.
//! The boxes are taken as pixels from 0, as written.
//!
//! **Protocol.** The entity is taught from the first frame's box (as `learn --crop` does, under
//! the method's preset); every frame, the first included, runs through a monocular
//! [`Runner`] ([`StreamConfig::monocular`]: tracks follow their appearance). A frame's answer is
//! the box of the track seen in the most frames so far (ties: the higher possibility): the one
//! entity a single-object tracker reports. A frame is *found* when that box has IoU >= 0.5 with
//! the truth; `found_pct` is over the frames after the first.

use crate::detection::{method_config, teach};
use crate::error::{EvalError, Result};
use cogstereo::image::image_files;
use cogstereo::tracking::AppearanceConfig;
use cogstereo::{ColorImage, Rect};
use cogstereo_stream::{Event, FrameLine, Runner, Source, StreamConfig};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The truth file of a video.
pub const TRUTH_FILE: &str = "groundtruth_rect.txt";
/// The frames' folder.
pub const FRAMES_DIR: &str = "img";
/// A frame is found from this IoU with the truth up.
pub const FOUND_IOU: f64 = 0.5;

/// A video with a truth box per frame.
#[derive(Debug, Clone)]
pub struct TruthVideo {
    pub name: String,
    pub root: PathBuf,
    pub truth: Vec<Rect>,
}

/// Whether `dir` is laid out as a video with a truth box per frame.
pub fn is_truth_video(dir: &Path) -> bool {
    dir.join(TRUTH_FILE).is_file() && dir.join(FRAMES_DIR).is_dir()
}

/// The boxes of a truth file, one a line (blank lines skipped).
pub fn parse_truth(text: &str, path: &Path) -> Result<Vec<Rect>> {
    let bad = |line: usize, reason: String| EvalError::GroundTruth {
        path: path.into(),
        reason: format!("line {line}: {reason}"),
    };
    let mut boxes = Vec::new();
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let values: Vec<f64> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|v| !v.is_empty())
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| bad(i + 1, format!("'{v}' is not a number")))
            })
            .collect::<Result<_>>()?;
        let [x, y, w, h] = values[..] else {
            return Err(bad(i + 1, format!("expected x y w h, got {} values", values.len())));
        };
        if !(x >= 0.0 && y >= 0.0 && w >= 1.0 && h >= 1.0 && [x, y, w, h].iter().all(|v| v.is_finite())) {
            return Err(bad(
                i + 1,
                format!("box [{x}, {y}, {w}, {h}] is empty or off the image"),
            ));
        }
        boxes.push(Rect::new(
            x.round() as usize,
            y.round() as usize,
            w.round() as usize,
            h.round() as usize,
        ));
    }
    if boxes.is_empty() {
        return Err(EvalError::GroundTruth {
            path: path.into(),
            reason: "no boxes".into(),
        });
    }
    Ok(boxes)
}

impl TruthVideo {
    /// Reads the folder (see the module docs); the frames and the truth lines must be as many.
    pub fn open(dir: &Path) -> Result<Self> {
        let truth_path = dir.join(TRUTH_FILE);
        let text = std::fs::read_to_string(&truth_path).map_err(|e| EvalError::Io {
            path: truth_path.clone(),
            reason: e.to_string(),
        })?;
        let truth = parse_truth(&text, &truth_path)?;
        let frames = image_files(&dir.join(FRAMES_DIR))?;
        if frames.len() != truth.len() {
            return Err(EvalError::GroundTruth {
                path: truth_path,
                reason: format!(
                    "{} boxes but {} frames in {}",
                    truth.len(),
                    frames.len(),
                    dir.join(FRAMES_DIR).display()
                ),
            });
        }
        let name = dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
        Ok(Self {
            name,
            root: dir.into(),
            truth,
        })
    }
}

/// One frame's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackedFrame {
    pub frame: usize,
    pub truth: Rect,
    /// The answer's box, `None` when no track has one.
    pub found: Option<Rect>,
    pub iou: f64,
    /// Whether the answer was found by its track's appearance (not by detection).
    pub followed: bool,
}

/// One method's result on a video.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingResult {
    pub method: String,
    /// Frames after the first.
    pub evaluated: usize,
    pub found: usize,
    pub found_pct: f64,
    /// The mean IoU of the answers over the evaluated frames (0 where none).
    pub mean_iou: f64,
    /// Of the found frames, those whose answer came from the track's appearance.
    pub found_followed: usize,
    /// Tracks started over the video.
    pub tracks: u64,
    pub ms_per_frame_median: f64,
    pub frames: Vec<TrackedFrame>,
}

/// The results of every method on a video.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingReport {
    pub video: String,
    pub teach_rect: Rect,
    pub results: Vec<TrackingResult>,
}

/// The answer of one frame line: the detection of the track seen in the most frames so far.
fn answer<'a>(line: &'a FrameLine, hits: &BTreeMap<u64, usize>) -> Option<&'a cogstereo_stream::TrackedDetection> {
    line.detections.iter().max_by(|a, b| {
        let (ha, hb) = (hits.get(&a.track.0), hits.get(&b.track.0));
        ha.cmp(&hb).then(a.possibility.0.total_cmp(&b.possibility.0))
    })
}

/// Teaches from the first box and runs the video through the runner under `method`.
pub fn track(video: &TruthVideo, method: &str) -> Result<TrackingResult> {
    track_with(video, method, AppearanceConfig::default())
}

/// [`track`] with the tracks' appearance configured as `appearance` says.
pub fn track_with(video: &TruthVideo, method: &str, appearance: AppearanceConfig) -> Result<TrackingResult> {
    let config = method_config(method)?;
    let frames_dir = video.root.join(FRAMES_DIR);
    let source = Source::open(&frames_dir, None)?;
    let first = source.frames.first().ok_or_else(|| EvalError::EmptyLabel {
        path: frames_dir.clone(),
    })?;
    let teach_img = ColorImage::open(&first.left)?;
    let teach_rect = video.truth[0];
    teach_rect.check_inside(teach_img.width(), teach_img.height())?;
    let (cognizers, _, _) = teach(&teach_img, teach_rect, &config)?;
    let stream = StreamConfig {
        pipeline: config,
        appearance: Some(appearance),
        ..StreamConfig::default()
    };
    let mut runner = Runner::owned(cognizers, None, stream);
    let mut hits: BTreeMap<u64, usize> = BTreeMap::new();
    let mut answers: Vec<TrackedFrame> = Vec::new();
    let summary = cogstereo_stream::run_in_pool(&source, &mut runner, &AtomicBool::new(false), |event, _| {
        let Event::Frame(line) = event else {
            return;
        };
        for d in &line.detections {
            *hits.entry(d.track.0).or_default() += 1;
        }
        let truth = video.truth[line.frame];
        let best = answer(line, &hits);
        answers.push(TrackedFrame {
            frame: line.frame,
            truth,
            found: best.map(|d| d.rect),
            iou: best.map_or(0.0, |d| d.rect.iou(&truth)),
            followed: best.is_some_and(|d| d.followed),
        });
    });
    // A skipped frame is a frame with no answer.
    let evaluated = video.truth.len() - 1;
    let later: Vec<&TrackedFrame> = answers.iter().filter(|a| a.frame > 0).collect();
    let found: Vec<&&TrackedFrame> = later.iter().filter(|a| a.iou >= FOUND_IOU).collect();
    let pct = |n: usize| {
        if evaluated == 0 {
            0.0
        } else {
            100.0 * n as f64 / evaluated as f64
        }
    };
    Ok(TrackingResult {
        method: method.into(),
        evaluated,
        found: found.len(),
        found_pct: pct(found.len()),
        mean_iou: if evaluated == 0 {
            0.0
        } else {
            later.iter().map(|a| a.iou).sum::<f64>() / evaluated as f64
        },
        found_followed: found.iter().filter(|a| a.followed).count(),
        tracks: summary.tracks,
        ms_per_frame_median: summary.ms_per_frame.median,
        frames: answers,
    })
}

/// Every method on the video.
pub fn evaluate(video: &TruthVideo, methods: &[&str]) -> Result<TrackingReport> {
    let results = methods.iter().map(|m| track(video, m)).collect::<Result<_>>()?;
    Ok(TrackingReport {
        video: video.name.clone(),
        teach_rect: video.truth[0],
        results,
    })
}

/// The report as a markdown table.
pub fn markdown(report: &TrackingReport) -> String {
    let mut out = format!(
        "## Tracking: {} (taught from frame 1's box {})\n\n| method | found (IoU >= {FOUND_IOU}) | of which followed | mean IoU | tracks | ms/frame (median) |\n|---|---|---|---|---|---|\n",
        report.video, report.teach_rect
    );
    for r in &report.results {
        out.push_str(&format!(
            "| {} | {}/{} ({:.1}%) | {} | {:.3} | {} | {:.1} |\n",
            r.method, r.found, r.evaluated, r.found_pct, r.found_followed, r.mean_iou, r.tracks, r.ms_per_frame_median
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_lines_parse_with_tabs_commas_or_spaces_and_bad_ones_are_named() {
        let p = Path::new("groundtruth_rect.txt");
        let boxes = parse_truth("205\t151\t17\t50\n202,150,19,49\n\n1 2 3.4 4\n", p).unwrap();
        assert_eq!(
            boxes,
            [
                Rect::new(205, 151, 17, 50),
                Rect::new(202, 150, 19, 49),
                Rect::new(1, 2, 3, 4)
            ]
        );
        let e = parse_truth("1 2 3 4\n1 2 x 4\n", p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("'x'"), "{e}");
        let e = parse_truth("1 2 3\n", p).unwrap_err().to_string();
        assert!(e.contains("3 values"), "{e}");
        let e = parse_truth("1 2 0 4\n", p).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        assert!(parse_truth("\n", p).is_err());
    }
}
