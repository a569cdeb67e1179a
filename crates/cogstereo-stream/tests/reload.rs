//! The knowledge base reloaded mid-stream through the runner's update path (what
//! `run --learn-online`, the web UI and the node do): the tracks go on with their ids; a track of
//! a label no longer taught ends, and ids go on counting.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[allow(dead_code)]
mod support;

use cogstereo::cognition::one_box;
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo_stream::{run, CognizerUpdates, Event, FrameLine, Runner, Source, StreamConfig};
use std::sync::atomic::AtomicBool;

/// Frames of the drifting buoy played.
const FRAMES: usize = 8;
/// The frame before which the new knowledge is handed in.
const RELOAD_AT: usize = 4;

/// Plays `source` with a runner that takes `updated` before frame [`RELOAD_AT`]: the lines, the
/// tracks started and the labels of the tracks alive at the end.
fn play_reloading(
    stream: &support::BuoyStream,
    source: &Source,
    updated: Vec<cogstereo::cognition::Cognizer>,
) -> (Vec<FrameLine>, u64, Vec<String>) {
    let updates = CognizerUpdates::default();
    let config = StreamConfig {
        pipeline: stream.config,
        ..StreamConfig::default()
    };
    let mut runner = Runner::new(&stream.cognizers, source.rig.clone(), config).taking_updates(updates.clone());
    let mut lines = Vec::new();
    let mut updated = Some(updated);
    let summary = run(source, &mut runner, &AtomicBool::new(false), |e, _| {
        if let Event::Frame(line) = e {
            if line.frame + 1 == RELOAD_AT {
                *updates.lock().unwrap() = updated.take();
            }
            lines.push(line.clone());
        }
    });
    assert_eq!(summary.processed, FRAMES, "{:?}", summary.skipped);
    let alive = runner.tracker().tracks().iter().map(|t| t.label.clone()).collect();
    (lines, summary.tracks, alive)
}

#[test]
fn a_label_taught_again_mid_stream_keeps_its_track() {
    let dir = tempfile::tempdir().unwrap();
    let stream = support::buoy_stream(dir.path(), FRAMES);
    let source = Source::open(dir.path(), Some(stream.rig.clone())).unwrap();
    // The buoy taught once more, from its box on the frame before the reload (as
    // `--learn-online` adds a session): more cognizers of the same label.
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    let frame = seq.frame(RELOAD_AT - 1).unwrap();
    let label = &frame.truth[0].label;
    let again = one_box::teach(&frame.scene.left, stream.truths[RELOAD_AT - 1], label, &stream.config).unwrap();
    let mut updated = stream.cognizers.clone();
    updated.extend(
        again
            .resolved(&stream.config.features, &stream.config.cognition)
            .unwrap(),
    );
    assert!(updated.len() > stream.cognizers.len());

    let (lines, started, alive) = play_reloading(&stream, &source, updated);
    // One track follows the buoy over the reload: its id does not change, no other starts.
    stream.check_tracked("taught again", &lines);
    assert_eq!(started, 1, "{lines:?}");
    assert_eq!(alive, std::slice::from_ref(label));
}

#[test]
fn a_label_forgotten_mid_stream_ends_its_track_and_ids_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let stream = support::buoy_stream(dir.path(), FRAMES);
    let source = Source::open(dir.path(), Some(stream.rig.clone())).unwrap();
    let label = stream.cognizers[0].label.clone();
    // The same knowledge under another name: the old label is forgotten.
    let renamed: Vec<_> = stream
        .cognizers
        .iter()
        .cloned()
        .map(|mut c| {
            c.label = "renamed".into();
            c
        })
        .collect();

    let (lines, started, alive) = play_reloading(&stream, &source, renamed);
    let tracks_of = |frames: std::ops::Range<usize>| -> Vec<(String, u64)> {
        let mut t: Vec<_> = lines[frames]
            .iter()
            .flat_map(|l| &l.detections)
            .map(|d| (d.label.clone(), d.track.0))
            .collect();
        t.dedup();
        t
    };
    assert_eq!(tracks_of(0..RELOAD_AT), [(label.clone(), 1)], "{lines:?}");
    // After the reload the buoy is found under its new name by a new track, numbered on.
    assert_eq!(tracks_of(RELOAD_AT..FRAMES), [("renamed".to_string(), 2)], "{lines:?}");
    assert_eq!(started, 2);
    // The old label's track ended at the reload, not after its patience.
    assert_eq!(alive, ["renamed"]);
}
