//! A stream with a corrupt frame and a pair of mismatched sizes runs to its end: both are listed
//! in the summary's `skipped` with their reasons, and the other frames find and track the
//! entity as if the bad ones were not there.

use cogstereo::cognition::one_box;
use cogstereo::pipeline::Preset;
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::ColorImage;
use cogstereo_stream::{run, Event, Runner, Source, SourceKind, StreamConfig};
use std::sync::atomic::AtomicBool;

const FRAMES: usize = 8;
const CORRUPT: usize = 3;
const SMALLER_RIGHT: usize = 5;

#[test]
fn bad_frames_are_skipped_with_their_reason_and_the_stream_goes_on() {
    // The first frames of the 120: the buoy approaches slowly.
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    for side in ["left", "right"] {
        std::fs::create_dir(dir.path().join(side)).unwrap();
    }
    let mut truths = Vec::new();
    let first = seq.frame(0).unwrap();
    for i in 0..FRAMES {
        let f = seq.frame(i).unwrap();
        let name = format!("{i:03}.png");
        f.scene.left.save(dir.path().join("left").join(&name)).unwrap();
        f.scene.right.save(dir.path().join("right").join(&name)).unwrap();
        truths.push(f.truth[0].rect_left);
    }
    // A truncated PNG, and a right image of another size.
    let corrupt = dir.path().join(format!("left/{CORRUPT:03}.png"));
    let bytes = std::fs::read(&corrupt).unwrap();
    std::fs::write(&corrupt, &bytes[..bytes.len() / 3]).unwrap();
    let small = ColorImage::from_grey(100, 80, vec![128.0; 100 * 80]).unwrap();
    small
        .save(dir.path().join(format!("right/{SMALLER_RIGHT:03}.png")))
        .unwrap();

    let config = Preset::Default.config();
    let taught_box = truths[0].unwrap();
    let taught = one_box::teach(&first.scene.left, taught_box, &first.truth[0].label, &config).unwrap();
    let cognizers = taught.resolved(&config.features, &config.cognition).unwrap();

    let source = Source::open(dir.path(), Some(first.scene.rig.clone())).unwrap();
    assert_eq!(source.kind, SourceKind::LeftRight);
    let mut runner = Runner::new(
        &cognizers,
        source.rig.clone(),
        StreamConfig {
            pipeline: config,
            ..StreamConfig::default()
        },
    );
    let mut lines = Vec::new();
    let summary = run(&source, &mut runner, &AtomicBool::new(false), |e| {
        if let Event::Frame(line) = e {
            lines.push(line.clone());
        }
    });
    assert_eq!((summary.frames, summary.processed), (FRAMES, FRAMES - 2), "{summary:?}");
    let skipped: Vec<usize> = summary.skipped.iter().map(|s| s.frame).collect();
    assert_eq!(skipped, [CORRUPT, SMALLER_RIGHT]);
    assert!(
        summary.skipped[0].reason.contains("unreadable"),
        "{:?}",
        summary.skipped
    );
    assert!(summary.skipped[1].reason.contains("size"), "{:?}", summary.skipped);
    assert!(!summary.stopped);
    // Every other frame finds the buoy where the truth has it, under one track id, with a depth.
    let mut ids = Vec::new();
    for line in &lines {
        let truth = truths[line.frame].unwrap();
        let hit = line.detections.iter().find(|d| d.rect.iou(&truth) >= 0.5);
        let hit = hit.unwrap_or_else(|| panic!("frame {}: {:?} vs {truth}", line.frame, line.detections));
        ids.push(hit.track);
        let z = hit.point.map(|p| p.z);
        let depth = seq.truth(line.frame).unwrap()[0].depth;
        assert!(
            z.is_some_and(|z| (z - depth).abs() < 0.1 * depth),
            "frame {}: Z {z:?} vs {depth}",
            line.frame
        );
    }
    assert!(ids.windows(2).all(|w| w[0] == w[1]), "{ids:?}");
}
