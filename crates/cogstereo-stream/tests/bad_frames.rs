//! A stream with a corrupt frame and a pair of mismatched sizes runs to its end: both are listed
//! in the summary's `skipped` with their reasons, and the other frames find and track the
//! entity as if the bad ones were not there.

mod support;

use cogstereo::ColorImage;
use cogstereo_stream::{Source, SourceKind};

const FRAMES: usize = 8;
const CORRUPT: usize = 3;
const SMALLER_RIGHT: usize = 5;

#[test]
fn bad_frames_are_skipped_with_their_reason_and_the_stream_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let stream = support::buoy_stream(dir.path(), FRAMES);
    // A truncated PNG, and a right image of another size.
    let corrupt = dir.path().join(format!("left/{CORRUPT:03}.png"));
    let bytes = std::fs::read(&corrupt).unwrap();
    std::fs::write(&corrupt, &bytes[..bytes.len() / 3]).unwrap();
    let small = ColorImage::from_grey(100, 80, vec![128.0; 100 * 80]).unwrap();
    small
        .save(dir.path().join(format!("right/{SMALLER_RIGHT:03}.png")))
        .unwrap();

    let source = Source::open(dir.path(), Some(stream.rig.clone())).unwrap();
    assert_eq!(source.kind, SourceKind::LeftRight);
    let (summary, lines) = stream.run(&source);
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
    stream.check_tracked("folder", &lines);
}
