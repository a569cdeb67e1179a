//! A monocular source without poses: one camera's frames in a plain folder, the red buoy taught
//! from its box on frame 0, detected and tracked with no 3D.

use cogstereo::cognition::one_box;
use cogstereo::pipeline::Preset;
use cogstereo::synthetic::{MonocularConfig, MonocularSequence, ObjectKind};
use cogstereo_stream::source::MONOCULAR_NO_3D;
use cogstereo_stream::{run, Event, FrameLine, Runner, Source, SourceKind, StreamConfig};
use std::sync::atomic::AtomicBool;

/// Frames of the sequence: 0.6 m of travel at 5 cm a frame.
const FRAMES: usize = 13;

#[test]
fn a_folder_of_frames_is_detected_and_tracked_with_no_3d_and_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let seq = MonocularSequence::new(MonocularConfig {
        frames: FRAMES,
        ..MonocularConfig::quick()
    })
    .unwrap();
    let mut truths = Vec::new();
    for i in 0..seq.len() {
        let f = seq.frame(i).unwrap();
        f.image.save(dir.path().join(format!("frame{i:03}.png"))).unwrap();
        truths.push(f.object(ObjectKind::RedBuoy).unwrap().rect);
    }
    let first = seq.frame(0).unwrap();
    let config = Preset::Default.config();
    let taught = one_box::teach(&first.image, truths[0], "red-buoy", &config).unwrap();
    let cognizers = taught.resolved(&config.features, &config.cognition).unwrap();

    let source = Source::open(dir.path(), None).unwrap();
    assert_eq!(
        (source.kind, source.monocular, source.frames.len()),
        (SourceKind::Images, true, FRAMES)
    );
    let stream = StreamConfig {
        pipeline: config,
        ..StreamConfig::default()
    }
    .monocular();
    let mut runner = Runner::new(&cognizers, None, stream);
    let mut lines: Vec<FrameLine> = Vec::new();
    let summary = run(&source, &mut runner, &AtomicBool::new(false), |e, _| {
        if let Event::Frame(l) = e {
            lines.push(l.clone());
        }
    });
    assert_eq!(summary.processed, FRAMES, "{:?}", summary.skipped);
    let mut track = None;
    let mut found = 0;
    for (line, truth) in lines.iter().zip(&truths) {
        assert_eq!(line.no_3d.as_deref(), Some(MONOCULAR_NO_3D));
        assert!(line
            .detections
            .iter()
            .all(|d| d.point.is_none() && d.disparity.is_none()));
        let json = serde_json::to_value(line).unwrap();
        assert_eq!(json["no_3d"], MONOCULAR_NO_3D);
        if let Some(d) = line.detections.iter().find(|d| d.rect.iou(truth) >= 0.5) {
            found += 1;
            // One track follows the buoy from the first frame to the last.
            assert_eq!(*track.get_or_insert(d.track), d.track, "frame {}", line.frame);
            assert!(json["detections"]
                .as_array()
                .unwrap()
                .iter()
                .all(|d| d["point"].is_null()));
        }
    }
    assert_eq!(found, FRAMES, "the buoy is found in every frame: {lines:?}");
}
