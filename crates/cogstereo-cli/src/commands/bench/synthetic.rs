//! `cogstereo bench --synthetic-stream` : a synthetic stereo sequence
//! of [`ENTITIES`] entities at EuRoC's size (752 x 480) on a swaying rig, each entity taught
//! from its one box on the first frame under its own label, then every frame run through the
//! stream's [`Runner`] (detection, matching, 3D, tracking: what `cogstereo run` does per
//! frame). The frames are rendered before the clock starts; the table gives the median, min and
//! max per frame of the whole `Runner::process` and of its stages, and how many of the entities
//! each frame found.

use super::stream::Spread;
use crate::output;
use anyhow::Context;
use cogstereo::cognition::{one_box, resolve_conflicts, Cognizer};
use cogstereo::pipeline::Preset;
use cogstereo::synthetic::sequence::{DepthPath, Entity, Sequence, SequenceConfig, SequenceFrame};
use cogstereo::synthetic::ObjectKind;
use cogstereo_stream::{Runner, StageTimes, StreamConfig};
use serde::Serialize;
use std::collections::BTreeSet;
use std::time::Instant;

/// Entities in the sequence (the "10 entities").
pub const ENTITIES: usize = 10;
/// EuRoC's image size, which the issue names.
pub const WIDTH: usize = 752;
pub const HEIGHT: usize = 480;
/// Frames rendered and run when `--synthetic-stream` gives no number.
pub const DEFAULT_FRAMES_ARG: &str = "30";
/// The sequence's seed (positions, drift, noise).
const SEED: u64 = 13;

/// The cast: four red buoys, three green ones and three mooring posts, from 6 to 20 m, some
/// approaching and some receding.
fn cast() -> Vec<Entity> {
    let kinds = [ObjectKind::RedBuoy, ObjectKind::GreenBuoy, ObjectKind::Post];
    (0..ENTITIES)
        .map(|i| {
            let first_m = 6.0 + 14.0 * i as f64 / (ENTITIES - 1) as f64;
            Entity {
                kind: kinds[i % kinds.len()],
                depth: DepthPath {
                    first_m,
                    last_m: if i % 2 == 0 { first_m * 0.9 } else { first_m * 1.1 },
                },
            }
        })
        .collect()
}

/// The sequence's configuration for `frames` frames.
pub fn config(frames: usize) -> SequenceConfig {
    SequenceConfig {
        width: WIDTH,
        height: HEIGHT,
        seed: SEED,
        frames,
        cast: cast(),
        camera_motion: true,
        occluder: None,
        ..SequenceConfig::harbour()
    }
}

/// Teaches every entity in view on `first` from its one box, each under a label of its own
/// (`red-buoy-3`), with the counter-examples' fields resolved against all of them, as a
/// knowledge base holding these sessions gives them.
fn teach_all(first: &SequenceFrame, preset: Preset) -> anyhow::Result<(Vec<Cognizer>, Vec<String>)> {
    let pipeline = preset.config();
    let (mut positives, mut negatives, mut labels) = (Vec::new(), Vec::new(), Vec::new());
    for t in &first.truth {
        let Some(rect) = t.rect_left else { continue };
        let label = format!("{}-{}", t.label, t.id.0);
        let taught = one_box::teach(&first.scene.left, rect, &label, &pipeline)
            .with_context(|| format!("teaching {label} from box {rect}"))?;
        let (positive, negative) = taught.cognizers(&pipeline.features, &pipeline.cognition)?;
        positives.push(positive);
        negatives.extend(negative);
        labels.push(label);
    }
    resolve_conflicts(&mut positives, &negatives, &pipeline.cognition);
    Ok((positives, labels))
}

/// What `bench --synthetic-stream --json` prints.
#[derive(Debug, Serialize)]
pub struct SyntheticProfile {
    pub width: usize,
    pub height: usize,
    pub frames: usize,
    pub threads: usize,
    /// Entities taught on the first frame (those in view).
    pub entities: usize,
    /// `Runner::process` of one frame.
    pub per_frame: Spread,
    pub detect: Spread,
    #[serde(rename = "match")]
    pub matching: Spread,
    pub track: Spread,
    /// Distinct taught labels found per frame.
    pub found: FoundCount,
}

/// How many of the taught entities a frame found: median, min and max over the frames.
#[derive(Debug, Serialize)]
pub struct FoundCount {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// Renders, teaches, runs `frames` frames in the caller's pool, and prints the profile.
pub fn profile(frames: usize, threads: usize, json: bool) -> anyhow::Result<()> {
    anyhow::ensure!(frames >= 1, "--synthetic-stream needs at least 1 frame");
    let seq = Sequence::new(config(frames)).context("laying out the synthetic sequence")?;
    let rendered: Vec<SequenceFrame> = (0..seq.len())
        .map(|i| seq.frame(i).with_context(|| format!("rendering frame {i}")))
        .collect::<anyhow::Result<_>>()?;
    let first = rendered.first().context("the sequence has no frame")?;
    let preset = Preset::Default;
    let (cognizers, labels) = teach_all(first, preset)?;
    let mut runner = Runner::new(
        &cognizers,
        Some(first.scene.rig.clone()),
        StreamConfig {
            pipeline: preset.config(),
            ..StreamConfig::default()
        },
    );
    let (mut walls, mut stages, mut found) = (Vec::new(), Vec::<StageTimes>::new(), Vec::new());
    for f in &rendered {
        let start = Instant::now();
        let report = runner
            .process(&f.scene.left, &f.scene.right)
            .with_context(|| format!("frame {}", f.index))?;
        walls.push(start.elapsed().as_secs_f64() * 1e3);
        stages.push(report.times);
        let seen: BTreeSet<&str> = report.detections.iter().map(|d| d.label.as_str()).collect();
        found.push(labels.iter().filter(|l| seen.contains(l.as_str())).count() as f64);
    }
    let of = |get: fn(&StageTimes) -> f64| Spread::of(stages.iter().map(get).collect());
    let profile = SyntheticProfile {
        width: WIDTH,
        height: HEIGHT,
        frames: rendered.len(),
        threads,
        entities: labels.len(),
        per_frame: Spread::of(walls),
        detect: of(|t| t.detect_ms),
        matching: of(|t| t.match_ms),
        track: of(|t| t.track_ms),
        found: {
            let s = Spread::of(found);
            FoundCount {
                median: s.median_ms,
                min: s.min_ms,
                max: s.max_ms,
            }
        },
    };
    if json {
        return output::json_line(&profile);
    }
    println!(
        "synthetic stream {}x{}, {} entities taught on frame 0, {} frames, {} thread(s)",
        profile.width, profile.height, profile.entities, profile.frames, profile.threads
    );
    Spread::print_table(&[
        ("detect", &profile.detect),
        ("match", &profile.matching),
        ("track", &profile.track),
        ("per frame (Runner::process)", &profile.per_frame),
    ]);
    println!(
        "entities found per frame: median {}, min {}, max {} of {}",
        profile.found.median, profile.found.min, profile.found.max, profile.entities
    );
    Ok(())
}
