//! Labelled frames of a real boat camera (`robotx-cam1`, COCO): the reader, and `eval detection
//! --annotations` end to end on a few frames; run by `.ci/run` step 2 (`--ignored`, release). The
//! floors sit below the numbers measured on these frames (docs/EVALUATION.md, "Detection on
//! labelled frames").
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::pipeline::Preset;
use cogstereo::teaching::annotations::{Annotations, Format, FrameRange};
use cogstereo::teaching::frames::MiningConfig;
use cogstereo_eval::detection::annotated::{evaluate_annotated, AnnotatedConfig};
use cogstereo_testdata::dataset;

fn count(a: &Annotations, range: FrameRange, label: &str) -> usize {
    a.frames(range)
        .unwrap()
        .iter()
        .flat_map(|(_, i)| &i.boxes)
        .filter(|b| b.label == label)
        .count()
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn robotx_boxes_are_read_as_labelled() {
    let Some(dir) = dataset("robotx-cam1") else { return };
    let a = Annotations::open(dir.join("annotations.json")).unwrap();
    assert_eq!(a.format, Format::Coco);
    assert_eq!(a.images.len(), 96);
    assert_eq!(a.labels(), ["buoy", "post"]);
    let all = FrameRange { first: 1, last: 96 };
    assert_eq!((count(&a, all, "buoy"), count(&a, all, "post")), (443, 54));
    // The teaching split of the issue: 46 buoys and 9 posts in frames 1-10.
    let teach = FrameRange { first: 1, last: 10 };
    assert_eq!((count(&a, teach, "buoy"), count(&a, teach, "post")), (46, 9));
    assert!(a
        .images
        .iter()
        .all(|i| (i.width, i.height) == (1280, 960) && i.path.is_file()));
    // The first box of the file, as written: [405, 471, 21, 22].
    assert_eq!(a.images[0].boxes[0].rect, cogstereo::Rect::new(405, 471, 21, 22));
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn robotx_eval_runs_end_to_end_on_a_few_frames() {
    let Some(dir) = dataset("robotx-cam1") else { return };
    let a = Annotations::open(dir.join("annotations.json")).unwrap();
    let config = AnnotatedConfig {
        teach: FrameRange { first: 4, last: 5 },
        test: Some(FrameRange { first: 20, last: 22 }),
        min_size: 12,
        mining: MiningConfig {
            rounds: 1,
            ..MiningConfig::default()
        },
        method: "default".into(),
        pipeline: Preset::Default.config(),
    };
    let rep = evaluate_annotated(&a, &config).unwrap();
    eprintln!("{}", cogstereo_eval::detection::annotated::markdown(&rep));
    let labels: Vec<&str> = rep.labels.iter().map(|l| l.label.as_str()).collect();
    assert_eq!(labels, ["buoy", "post"]);
    let (buoy, post) = (&rep.labels[0], &rep.labels[1]);
    assert_eq!((buoy.taught_boxes, post.taught_boxes), (11, 2));
    assert_eq!(rep.mining.len(), 1);
    // Frames 20-22 hold 3 buoys and 3 posts, none under 12 px.
    assert_eq!((buoy.truths, buoy.ignored, post.truths, post.ignored), (3, 0, 3, 0));
    assert!(buoy.ap50.is_some() && post.ap50_95.is_some());
    assert!(rep.ms_per_frame.median > 0.0);
    // Measured: AP50 0.0 for both labels, no detection at all in the three test frames (the
    // detector of today finds nothing here; docs/EVALUATION.md). No floor above 0 can hold yet;
    // the AP is at least well-defined and in range.
    for l in &rep.labels {
        let ap = l.ap50.unwrap();
        assert!((0.0..=1.0).contains(&ap), "{}: AP50 {ap}", l.label);
    }
}
