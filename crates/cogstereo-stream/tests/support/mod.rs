//! What the stream tests share: the drifting buoy's first frames as a left/right folder with the
//! buoy taught from its box on the first frame, a run over a source, and the check that the buoy
//! is found and tracked.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::{one_box, Cognizer};
use cogstereo::geometry::StereoRig;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::Rect;
use cogstereo_stream::{run, Event, FrameLine, Runner, Source, StreamConfig, Summary};
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// A synthetic stream written to `left/%03d.png` and `right/%03d.png`, with its truth.
pub struct BuoyStream {
    /// The buoy's box in each left frame.
    pub truths: Vec<Rect>,
    /// The buoy's depth in each frame.
    pub depths: Vec<f64>,
    pub cognizers: Vec<Cognizer>,
    pub rig: StereoRig,
    pub config: PipelineConfig,
}

/// The first `frames` frames of the 120 of the drifting buoy (it approaches slowly) under `dir`.
pub fn buoy_stream(dir: &Path, frames: usize) -> BuoyStream {
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    for side in ["left", "right"] {
        std::fs::create_dir(dir.join(side)).unwrap();
    }
    let (mut truths, mut depths) = (Vec::new(), Vec::new());
    for i in 0..frames {
        let f = seq.frame(i).unwrap();
        let name = format!("{i:03}.png");
        f.scene.left.save(dir.join("left").join(&name)).unwrap();
        f.scene.right.save(dir.join("right").join(&name)).unwrap();
        truths.push(f.truth[0].rect_left.unwrap());
        depths.push(f.truth[0].depth);
    }
    let first = seq.frame(0).unwrap();
    let config = Preset::Default.config();
    let taught = one_box::teach(&first.scene.left, truths[0], &first.truth[0].label, &config).unwrap();
    BuoyStream {
        cognizers: taught.resolved(&config.features, &config.cognition).unwrap(),
        rig: first.scene.rig.clone(),
        truths,
        depths,
        config,
    }
}

impl BuoyStream {
    /// Every frame of `source` through a fresh runner: the summary and the processed frames.
    pub fn run(&self, source: &Source) -> (Summary, Vec<FrameLine>) {
        let mut runner = Runner::new(
            &self.cognizers,
            source.rig.clone(),
            StreamConfig {
                pipeline: self.config,
                ..StreamConfig::default()
            },
        );
        let mut lines = Vec::new();
        let summary = run(source, &mut runner, &AtomicBool::new(false), |e, _| {
            if let Event::Frame(line) = e {
                lines.push(line.clone());
            }
        });
        (summary, lines)
    }

    /// Each processed frame finds the buoy where the truth has it, under one track id, with a
    /// depth within 10%.
    pub fn check_tracked(&self, what: &str, lines: &[FrameLine]) {
        let mut ids = Vec::new();
        for line in lines {
            let truth = self.truths[line.frame];
            let hit = line.detections.iter().find(|d| d.rect.iou(&truth) >= 0.5);
            let hit = hit.unwrap_or_else(|| panic!("{what} frame {}: {:?} vs {truth}", line.frame, line.detections));
            ids.push(hit.track);
            let (z, depth) = (hit.point.map(|p| p.z), self.depths[line.frame]);
            assert!(
                z.is_some_and(|z| (z - depth).abs() < 0.1 * depth),
                "{what} frame {}: Z {z:?} vs {depth}",
                line.frame
            );
        }
        assert!(ids.windows(2).all(|w| w[0] == w[1]), "{what}: {ids:?}");
    }
}
