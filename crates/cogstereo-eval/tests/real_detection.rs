//! Detection on the real sequences, taught from one box on the first frame; run by
//! `.ci/run` step 2 (`--ignored`). The bounds sit a little below the measured numbers of
//! docs/EVALUATION.md, "Detection".

use cogstereo_eval::detection::{evaluate, DetectionSequence, LABEL};
use cogstereo_testdata::dataset;

#[test]
#[ignore = "real data: run by .ci/run"]
fn euroc_board_is_found_in_nearly_every_frame() {
    let Some(dir) = dataset("euroc-micro") else { return };
    let seq = DetectionSequence::open(&dir).unwrap();
    assert_eq!(seq.frames.len(), 95);
    let rep = evaluate(&seq, &["default", "top-down"]).unwrap();
    let (default, top_down) = (&rep.methods[0], &rep.methods[1]);
    assert_eq!(rep.teach.rect, cogstereo::Rect::new(627, 186, 52, 69));
    // Measured 100% (94 of 94) with no false box; the target is 98%.
    assert!(
        default.found_pct >= 98.0,
        "found in {:.1}% of frames",
        default.found_pct
    );
    assert!(
        default.false_per_frame <= 0.1,
        "{:.2} false boxes per frame",
        default.false_per_frame
    );
    // The paper's top-down sampling does not see it: the board fills no cell of a grid.
    assert!(top_down.found_pct < 10.0, "top-down {:.1}%", top_down.found_pct);
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn opencv_chessboard_is_found_though_it_turns() {
    let Some(dir) = dataset("opencv-stereo-chessboard") else {
        return;
    };
    let seq = DetectionSequence::open(&dir).unwrap();
    assert_eq!(seq.frames.len(), 13);
    let rep = evaluate(&seq, &["default"]).unwrap();
    // Measured 9 of 12, the target (OpenCV's multi-scale matchTemplate: 2 of 12).
    assert!(rep.methods[0].found >= 9, "found in {} of 12", rep.methods[0].found);
}

#[test]
#[ignore = "real data: run by .ci/run"]
fn no_board_in_the_motorcycle_pair() {
    use cogstereo::pipeline::Preset;
    use cogstereo::recognition::detect;
    let (Some(euroc), Some(moto)) = (dataset("euroc-micro"), dataset("middlebury-motorcycle")) else {
        return;
    };
    let seq = DetectionSequence::open(&euroc).unwrap();
    let config = Preset::Default.config();
    let first = cogstereo::ColorImage::open(euroc.join("mav0/cam0/data").join(&seq.frames[0].name)).unwrap();
    let (cognizers, _, _) = cogstereo_eval::detection::teach(&first, seq.frames[0].truth.rounded(), &config).unwrap();
    for image in ["im0.png", "im1.png"] {
        let img = cogstereo::ColorImage::open(moto.join(image)).unwrap();
        let dets = detect(&img, &cognizers, &config.sampling, &config.recognition).unwrap();
        assert!(dets.iter().all(|d| d.label != LABEL), "{image}: {dets:?}");
    }
}
