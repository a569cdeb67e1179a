//! `cogstereo demo --sequence NAME`: the stream demo. A synthetic stereo sequence with exact
//! truth; its entity taught from one box on the first frame, as a user would draw it; every
//! shown frame detected, matched, located and tracked by the stream's runner (what
//! `cogstereo run` does); written as an animated GIF of the overlays `run --overlay-dir` draws.

use crate::{output, overlay};
use anyhow::Context;
use cogstereo::cognition::one_box;
use cogstereo::pipeline::Preset;
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::synthetic::ObjectKind;
use cogstereo::Rect;
use cogstereo_stream::{Runner, StreamConfig, TrackedDetection};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Every this many frames of the sequence is shown (and run): the GIF plays at the sequence's
/// speed divided by it, and stays small.
pub const DEFAULT_EVERY: usize = 3;

/// A frame is *found* when the taught entity's box overlaps its truth by at least this IoU.
pub const FOUND_IOU: f64 = 0.5;

/// A point is *right* when its Z is within this share of the true depth.
pub const DEPTH_TOLERANCE: f64 = 0.05;

/// The GIF encoder's speed (1-30: 1 is the best palette, 30 the fastest).
const GIF_SPEED: i32 = 10;

/// The synthetic sequences the demo plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SequenceName {
    /// A red buoy approaching from 24 to 9 m while it bobs and drifts; the camera is still.
    DriftingBuoys,
    /// A dock and three buoys on a swaying rig; a post passes in front of the green buoy, which
    /// is the one taught.
    Harbour,
}

impl SequenceName {
    fn config(self) -> SequenceConfig {
        match self {
            Self::DriftingBuoys => SequenceConfig::drifting_buoys(),
            Self::Harbour => SequenceConfig::harbour(),
        }
    }

    /// The kind taught: the occluder's target where there is one, else the first entity's.
    fn taught(config: &SequenceConfig) -> Option<ObjectKind> {
        let entity = config.occluder.map_or(0, |o| o.target);
        config.cast.get(entity).map(|e| e.kind)
    }
}

/// What the demo saw on one shown frame.
#[derive(Serialize)]
struct FrameVerdict {
    frame: usize,
    truth: Option<Rect>,
    true_depth: f64,
    /// The taught label's best box on the frame, and its track.
    found: Option<TrackedDetection>,
    iou: Option<f64>,
}

#[derive(Serialize)]
struct Output {
    sequence: SequenceName,
    label: String,
    taught_rect: Rect,
    /// Frames of the sequence run (every `every`th).
    frames: usize,
    every: usize,
    /// Shown frames where the entity shows (the truth has a box).
    visible: usize,
    /// Of those, found with IoU >= [`FOUND_IOU`].
    found: usize,
    /// Of those found, with an accepted point within [`DEPTH_TOLERANCE`] of the true depth.
    depth_right: usize,
    /// Track ids the entity had over the found frames.
    track_ids: Vec<u64>,
    ms_per_frame_median: f64,
    out: String,
    per_frame: Vec<FrameVerdict>,
}

/// Plays `name` (at most `frames` shown frames, every `every`th), writes the GIF to `out`, and
/// prints the verdict (text, or one JSON object).
pub fn run(name: SequenceName, frames: Option<usize>, every: usize, out: &Path, json: bool) -> anyhow::Result<()> {
    anyhow::ensure!(every >= 1, "--every must be at least 1");
    let config = name.config();
    let fps = config.fps;
    let kind = SequenceName::taught(&config).context("the sequence has no entity")?;
    let seq = Sequence::new(config).context("laying out the sequence")?;
    let first = seq.frame(0).context("rendering frame 0")?;
    // Truth entries are per object part, in id order: the kind's first.
    let target = first
        .truth
        .iter()
        .position(|t| t.kind == kind)
        .with_context(|| format!("frame 0 has no {kind}"))?;
    let truth = &first.truth[target];
    let taught_rect = truth
        .rect_left
        .with_context(|| format!("the {} is not in view on frame 0", truth.label))?;
    let pipeline = Preset::Default.config();
    let taught = one_box::teach(&first.scene.left, taught_rect, &truth.label, &pipeline)
        .with_context(|| format!("teaching from box {taught_rect}"))?;
    let cognizers = taught.resolved(&pipeline.features, &pipeline.cognition)?;
    let label = truth.label.clone();
    let mut runner = Runner::new(
        &cognizers,
        Some(first.scene.rig.clone()),
        StreamConfig {
            pipeline,
            ..StreamConfig::default()
        },
    );

    let shown: Vec<usize> = (0..seq.len())
        .step_by(every)
        .take(frames.unwrap_or(usize::MAX))
        .collect();
    let file = std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut gif = GifEncoder::new_with_speed(std::io::BufWriter::new(file), GIF_SPEED);
    gif.set_repeat(Repeat::Infinite)
        .with_context(|| format!("cannot write {}", out.display()))?;
    let delay = Delay::from_numer_denom_ms((1000.0 * every as f64 / fps).round() as u32, 1);
    let (mut per_frame, mut times) = (Vec::new(), Vec::new());
    for &i in &shown {
        let f = seq.frame(i).with_context(|| format!("rendering frame {i}"))?;
        let start = Instant::now();
        let report = runner
            .process(&f.scene.left, &f.scene.right)
            .with_context(|| format!("frame {i}"))?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        let drawn = overlay::draw_tracks(&f.scene.left, &report.detections);
        gif.encode_frame(Frame::from_parts(
            image::DynamicImage::ImageRgb8(drawn).into_rgba8(),
            0,
            0,
            delay,
        ))
        .with_context(|| format!("cannot write {}", out.display()))?;
        let t = &f.truth[target];
        let found = report
            .detections
            .into_iter()
            .filter(|d| d.label == label)
            .max_by(|a, b| a.possibility.0.total_cmp(&b.possibility.0));
        per_frame.push(FrameVerdict {
            frame: i,
            truth: t.rect_left,
            true_depth: t.depth,
            iou: t.rect_left.zip(found.as_ref()).map(|(r, d)| r.iou(&d.rect)),
            found,
        });
    }
    drop(gif);

    let found: Vec<&FrameVerdict> = per_frame
        .iter()
        .filter(|v| v.iou.is_some_and(|u| u >= FOUND_IOU))
        .collect();
    let depth_right = found
        .iter()
        .filter(|v| {
            v.found.as_ref().is_some_and(|d| {
                d.accepted
                    && d.point
                        .is_some_and(|p| (p.z - v.true_depth).abs() <= DEPTH_TOLERANCE * v.true_depth)
            })
        })
        .count();
    let mut track_ids: Vec<u64> = found
        .iter()
        .filter_map(|v| v.found.as_ref())
        .map(|d| d.track.0)
        .collect();
    track_ids.sort_unstable();
    track_ids.dedup();
    let result = Output {
        sequence: name,
        label,
        taught_rect,
        frames: shown.len(),
        every,
        visible: per_frame.iter().filter(|v| v.truth.is_some()).count(),
        found: found.len(),
        depth_right,
        track_ids,
        ms_per_frame_median: cogstereo_stream::percentile(&times, 50.0),
        out: out.display().to_string(),
        per_frame,
    };
    if json {
        return output::json_line(&result);
    }
    println!(
        "{}: learnt '{}' from one box {} on frame 0; ran {} frames (one in {}, {:.0} ms per frame)",
        serde_json::to_value(name)?.as_str().unwrap_or_default(),
        result.label,
        result.taught_rect,
        result.frames,
        every,
        result.ms_per_frame_median
    );
    println!(
        "found in {} of the {} frames where it shows (IoU >= {FOUND_IOU}), Z within {:.0}% in {}, track id(s) {:?}",
        result.found,
        result.visible,
        DEPTH_TOLERANCE * 100.0,
        result.depth_right,
        result.track_ids
    );
    println!("animation: {} ({} frames)", result.out, result.frames);
    Ok(())
}
