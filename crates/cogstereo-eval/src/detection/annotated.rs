//! Detection on labelled frames (an annotation file of COCO, YOLO or Pascal VOC): every box of
//! the teaching frames teaches its label, counter-examples are mined from the same frames
//! ([`cogstereo::teaching::frames`]), and every label is looked for in the test frames. Reported
//! per label as COCO does ([`average_precision`](super::average_precision)): AP at IoU 0.5, AP over
//! IoU 0.5:0.95, and the recall reached at one false box per test frame; and the time per frame
//! (decoding and detection, one frame after another).
//!
//! Truth boxes under `min_size` px on a side are ignored (COCO's area range): neither found nor
//! missed, and a detection on one, or one that small matching nothing, counts neither way.

use super::average_precision::{label_ap, match_all, ImageBoxes, Scored, Truth};
use super::{percentile, Timing, FOUND_IOU};
use crate::{EvalError, Result};
use cogstereo::pipeline::PipelineConfig;
use cogstereo::recognition::detect;
use cogstereo::teaching::annotations::{Annotations, FrameRange};
use cogstereo::teaching::frames::{teach_frames, LabelledFrame, MiningConfig, Round};
use cogstereo::{ColorImage, Rect};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Truth boxes under this many pixels on a side are ignored by default.
pub const DEFAULT_MIN_SIZE: usize = 12;

/// What to teach from and what to test on.
#[derive(Debug, Clone)]
pub struct AnnotatedConfig {
    pub teach: FrameRange,
    /// `None`: every frame after the teaching ones.
    pub test: Option<FrameRange>,
    pub min_size: usize,
    pub mining: MiningConfig,
    /// The method's name and pipeline configuration.
    pub method: String,
    pub pipeline: PipelineConfig,
}

/// One label's results.
#[derive(Debug, Clone, Serialize)]
pub struct LabelResult {
    pub label: String,
    /// Boxes taught, and counter-examples mined.
    pub taught_boxes: usize,
    pub counter_examples: usize,
    /// Truth boxes of the test frames that count, and those ignored (under `min_size`).
    pub truths: usize,
    pub ignored: usize,
    pub detections: usize,
    /// COCO AP at IoU 0.5, and averaged over IoU 0.5:0.95; `null` without a truth box to count.
    pub ap50: Option<f64>,
    pub ap50_95: Option<f64>,
    /// Recall at IoU 0.5 while the false boxes number at most one per test frame.
    pub recall_at_1_false_per_frame: Option<f64>,
}

/// The whole evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct AnnotatedReport {
    pub annotations: String,
    pub method: String,
    pub teach_frames: FrameRange,
    pub test_frames: FrameRange,
    pub min_size: usize,
    /// The false boxes each mining round found in the teaching frames.
    pub mining: Vec<Round>,
    pub teach_seconds: f64,
    pub ms_per_frame: Timing,
    pub labels: Vec<LabelResult>,
}

fn decode(path: &std::path::Path) -> Result<ColorImage> {
    Ok(ColorImage::open(path)?)
}

/// Teaches from `config.teach`'s frames and evaluates on `config.test`'s.
pub fn evaluate_annotated(annotations: &Annotations, config: &AnnotatedConfig) -> Result<AnnotatedReport> {
    let test = config.test.unwrap_or(FrameRange {
        first: config.teach.last + 1,
        last: annotations.images.len(),
    });
    if test.first > test.last || (config.teach.first <= test.last && test.first <= config.teach.last) {
        return Err(EvalError::InvalidParameter {
            name: "test frames",
            reason: format!(
                "test frames {test} must be a range that does not overlap the teaching frames {}",
                config.teach
            ),
        });
    }
    let teach_images = annotations.frames(config.teach)?;
    let test_images = annotations.frames(test)?;
    let t0 = Instant::now();
    let frames = teach_images
        .par_iter()
        .map(|(_, a)| {
            Ok(LabelledFrame {
                name: a.path.display().to_string(),
                image: decode(&a.path)?,
                boxes: a.boxes.clone(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let taught = teach_frames(&frames, &config.pipeline, &config.mining)?;
    let cognizers = taught.cognizers(&config.pipeline.features, &config.pipeline.cognition)?;
    let teach_seconds = t0.elapsed().as_secs_f64();
    let labels: Vec<String> = taught.labels().into_iter().map(String::from).collect();

    let mut per_label: Vec<Vec<ImageBoxes>> = vec![Vec::new(); labels.len()];
    let mut ms = Vec::with_capacity(test_images.len());
    for (_, a) in &test_images {
        let t = Instant::now();
        let img = decode(&a.path)?;
        let dets = detect(
            &img,
            &cognizers,
            &config.pipeline.sampling,
            &config.pipeline.recognition,
        )?;
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        let small = |r: &Rect| r.w.min(r.h) < config.min_size;
        for (l, label) in labels.iter().enumerate() {
            per_label[l].push(ImageBoxes {
                truths: a
                    .boxes
                    .iter()
                    .filter(|b| &b.label == label)
                    .map(|b| Truth {
                        rect: b.rect,
                        ignored: small(&b.rect),
                    })
                    .collect(),
                detections: dets
                    .iter()
                    .filter(|d| &d.label == label)
                    .map(|d| Scored {
                        rect: d.rect,
                        score: d.possibility.0,
                        ignored_if_unmatched: small(&d.rect),
                    })
                    .collect(),
            });
        }
    }
    let results = labels
        .iter()
        .zip(&per_label)
        .map(|(label, images)| {
            let ap = label_ap(images);
            let truths = images.iter().flat_map(|i| &i.truths);
            LabelResult {
                label: label.clone(),
                taught_boxes: taught.boxes.iter().filter(|b| &b.label == label).count(),
                counter_examples: taught
                    .mined
                    .iter()
                    .filter(|s| &s.label == label)
                    .map(|s| s.samples.len())
                    .sum(),
                truths: truths.clone().filter(|t| !t.ignored).count(),
                ignored: truths.filter(|t| t.ignored).count(),
                detections: images.iter().map(|i| i.detections.len()).sum(),
                ap50: ap.ap50,
                ap50_95: ap.ap50_95,
                recall_at_1_false_per_frame: match_all(images, FOUND_IOU).recall_at_false(images.len()),
            }
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    Ok(AnnotatedReport {
        annotations: annotations.source.display().to_string(),
        method: config.method.clone(),
        teach_frames: config.teach,
        test_frames: test,
        min_size: config.min_size,
        mining: taught.rounds,
        teach_seconds,
        ms_per_frame: Timing {
            median: percentile(&ms, 0.5),
            p95: percentile(&ms, 0.95),
        },
        labels: results,
    })
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{:.1}", 100.0 * v))
}

/// The report as a markdown table.
pub fn markdown(r: &AnnotatedReport) -> String {
    let rounds: Vec<String> = r.mining.iter().map(|m| m.total().to_string()).collect();
    let mut out = format!(
        "Detection on {} ({}), taught on frames {} (false boxes per mining round: {}; {:.1} s), tested on frames {}, boxes under {} px ignored, {:.0} ms per frame (median; p95 {:.0}):\n\n| label | taught | counter-examples | truth (ignored) | detections | AP50 % | AP50:95 % | recall @ 1 false/frame % |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
        r.annotations,
        r.method,
        r.teach_frames,
        if rounds.is_empty() { "none".to_string() } else { rounds.join(", ") },
        r.teach_seconds,
        r.test_frames,
        r.min_size,
        r.ms_per_frame.median,
        r.ms_per_frame.p95
    );
    for l in &r.labels {
        out.push_str(&format!(
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} |\n",
            l.label,
            l.taught_boxes,
            l.counter_examples,
            l.truths,
            l.ignored,
            l.detections,
            pct(l.ap50),
            pct(l.ap50_95),
            pct(l.recall_at_1_false_per_frame)
        ));
    }
    out
}
