//! Short evaluations on the real data (`../shared/data`): every method must run and report
//! finite metrics, and the in-project ZNCC must agree with OpenCV's `TM_CCOEFF_NORMED`.
//! Run by `.ci/run` with `cargo test -- --ignored` and `COGSTEREO_REQUIRE_DATA=1`.

mod common;

use cogstereo_eval::dataset::{GroundTruthSource, LabelledSet, StereoDataset};
use cogstereo_eval::recognition::{evaluate_recognition, RecognitionEvalConfig, RecognitionMetrics};
use cogstereo_eval::stereo::{evaluate_stereo, parse_methods, STEREO_METHODS};
use cogstereo_eval::windows::{limit_windows, WindowProtocol};
use cogstereo_eval::NoProgress;

/// Windows of the short run of every method (an even subset of the protocol's windows).
const SHORT_WINDOWS: usize = 40;
/// OpenCV `TM_CCOEFF_NORMED` bad-2 over all protocol windows: the prototype's figure (40.5, on
/// its 1186 windows); `bench/compare_opencv.py` measures 39.0 on this protocol's 1175 windows.
const OPENCV_TM_BAD2: f64 = 40.5;
/// The tolerance for the in-project ZNCC against OpenCV (points).
const ZNCC_TOLERANCE: f64 = 5.0;

fn motorcycle() -> Option<StereoDataset> {
    let dir = common::dataset("middlebury-motorcycle")?;
    Some(StereoDataset::open(dir, &GroundTruthSource::MiddleburyPfm).expect("motorcycle opens"))
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn every_stereo_method_runs_on_a_subset_with_finite_metrics() {
    let Some(ds) = motorcycle() else { return };
    let max_d = ds.max_disparity(None);
    let all = WindowProtocol::default().windows(&ds.ground_truth, max_d);
    assert!(all.len() > 1000, "the protocol keeps {} windows", all.len());
    let windows = limit_windows(&all, SHORT_WINDOWS);
    let methods: Vec<_> = STEREO_METHODS.iter().collect();
    let report = evaluate_stereo(&ds, &windows, &methods, max_d, &NoProgress).expect("every method runs");
    assert_eq!(report.methods.0.len(), STEREO_METHODS.len());
    for (name, m) in &report.methods.0 {
        assert!(m.is_finite(), "{name}: a metric is not finite: {m:?}");
        let a = m.all.unwrap_or_else(|| panic!("{name}: no metrics over all windows"));
        assert!((0.0..=100.0).contains(&a.bad2), "{name}: bad-2 {}", a.bad2);
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn in_project_zncc_agrees_with_opencv_on_all_windows() {
    let Some(ds) = motorcycle() else { return };
    let max_d = ds.max_disparity(None);
    let windows = WindowProtocol::default().windows(&ds.ground_truth, max_d);
    let report = evaluate_stereo(&ds, &windows, &parse_methods("zncc").unwrap(), max_d, &NoProgress).unwrap();
    let bad2 = report.methods.get("zncc").and_then(|m| m.all).map(|a| a.bad2).unwrap();
    assert!(
        (bad2 - OPENCV_TM_BAD2).abs() <= ZNCC_TOLERANCE,
        "in-project ZNCC bad-2 {bad2:.1}% vs OpenCV {OPENCV_TM_BAD2}%"
    );
}

fn assert_finite(report: &cogstereo_eval::recognition::RecognitionReport) {
    for (name, m) in &report.methods.0 {
        assert!(m.is_finite(), "{name}: a metric is not finite: {m:?}");
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn lfw_one_class_faces_with_background_negatives() {
    let (Some(lfw), Some(images)) = (common::dataset("lfw-subset"), common::dataset("images")) else {
        return;
    };
    let set = LabelledSet::open(lfw).unwrap();
    let cfg = RecognitionEvalConfig {
        draws: 2,
        one_class: Some("faces".into()),
        ..Default::default()
    };
    let r = evaluate_recognition(&set, Some(&images), &cfg, &NoProgress).expect("one-class eval runs");
    assert_finite(&r);
    for (name, m) in &r.methods.0 {
        let RecognitionMetrics::OneClass(m) = m else {
            panic!("{name}: one-class metrics expected")
        };
        assert!(m.auc.is_some() && m.auc_negatives.is_some(), "{name}: {m:?}");
    }
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn digits_closed_set_with_baselines() {
    let Some(dir) = common::dataset("uci-digits-8x8") else {
        return;
    };
    let set = LabelledSet::open(dir).unwrap();
    assert_eq!(set.labels.len(), 10);
    let cfg = RecognitionEvalConfig {
        draws: 3,
        ..Default::default()
    };
    let r = evaluate_recognition(&set, None, &cfg, &NoProgress).expect("closed-set eval runs");
    assert_finite(&r);
    let RecognitionMetrics::ClosedSet(px) = r.methods.get("1nn-pixels").unwrap() else {
        panic!()
    };
    // 1-NN on pixels with 10 shots: about 90% (issue 4 measured 91.4% over 20 draws).
    assert!(px.accuracy.mean > 80.0, "1-NN pixels {:.1}%", px.accuracy.mean);
}
