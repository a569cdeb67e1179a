//! Short evaluations on the real data (`../shared/data`): every method must run and report
//! finite metrics, the in-project ZNCC must agree with OpenCV's `TM_CCOEFF_NORMED`, and the
//! default preset must stay a little above its measured figures (regression bounds; the
//! measurements are in `docs/EVALUATION.md`).
//! Run by `.ci/run` with `cargo test -- --ignored` and `COGSTEREO_REQUIRE_DATA=1`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo_testdata as common;

use cogstereo_eval::dataset::{GroundTruthSource, LabelledSet, StereoDataset};
use cogstereo_eval::recognition::{
    evaluate_recognition, RecognitionEvalConfig, RecognitionMetrics, DEFAULT_DRAWS, DEFAULT_RECOGNITION_METHOD,
    HOG_LOGREG,
};
use cogstereo_eval::stereo::{evaluate_stereo, parse_methods, DEFAULT_STEREO_METHOD, STEREO_METHODS};
use cogstereo_eval::windows::{limit_windows, Window, WindowProtocol};
use cogstereo_eval::NoProgress;

/// Windows of the short run of every method (an even subset of the protocol's windows).
const SHORT_WINDOWS: usize = 40;
/// OpenCV `TM_CCOEFF_NORMED` bad-2 over all protocol windows: the prototype's figure (40.5, on
/// its 1186 windows); `bench/compare_opencv.py` measures 39.0 on this protocol's 1175 windows.
const OPENCV_TM_BAD2: f64 = 40.5;
/// The tolerance for the in-project ZNCC against OpenCV (points).
const ZNCC_TOLERANCE: f64 = 5.0;

/// Windows of the default matcher's regression run (an even subset, a few seconds in release).
const DEFAULT_WINDOWS: usize = 200;
/// Default matching on those windows: bad-2 all / non-edge at most (measured 10.5 / 0.0 on 38 windows).
const DEFAULT_BAD2_ALL_MAX: f64 = 12.5;
const DEFAULT_BAD2_NO_EDGE_MAX: f64 = 3.0;
/// ... possibility AUC at least (measured 0.943) and
/// accepted matches correct at least (measured 100.0 %).
const DEFAULT_POSSIBILITY_AUC_MIN: f64 = 0.90;
const DEFAULT_ACCEPTED_CORRECT_MIN: f64 = 95.0;
/// LFW one-class faces, default preset, 20 draws (measured TPR 94.8%, FPR 0.5%, AUC 0.999
/// against the other label, 0.991 against background crops; the structure tensor, before the
/// histograms and texture statistics: 91.8%, 2.85%, 0.9929, 0.955).
const LFW_TPR_MIN: f64 = 92.0;
const LFW_FPR_MAX: f64 = 2.5;
const LFW_AUC_MIN: f64 = 0.995;
const LFW_AUC_NEGATIVES_MIN: f64 = 0.985;
/// Digits closed set, default preset, 3 draws (measured 88.1%; 88.3% over 20 draws): the decided
/// label (identified, or the nearest when uncertain).
const DIGITS_ACCURACY_MIN: f64 = 85.5;
/// ... its forced label, the nearest node's, is 1-NN on the same vectors (measured 94.6%; 94.6%
/// over 20 draws; the target is 93%), and the identified vectors are right at least this
/// often (measured 97.5%; 97.5% over 20 draws).
const DIGITS_FORCED_MIN: f64 = 93.0;
const DIGITS_IDENTIFIED_ACCURACY_MIN: f64 = 96.0;
/// ... and the forced label's confidence is calibrated: expected calibration error at most this
/// many points (measured 3.0 on 3 draws, 1.4 over 20; Eq. 19's possibility: 30.2).
const DIGITS_CALIBRATION_ERROR_MAX: f64 = 5.0;
/// HOG + logistic regression on the same shots (measured 94.5% on 3 draws; 94.4% over 20).
const DIGITS_HOG_LOGREG_MIN: f64 = 92.0;
/// 1-NN on pixels with 10 shots: about 90% (measured 91.4% over 20 draws).
const DIGITS_NN_PIXELS_MIN: f64 = 80.0;

/// The Motorcycle pair, its disparity range and the protocol's windows on it.
fn motorcycle() -> Option<(StereoDataset, usize, Vec<Window>)> {
    let dir = common::dataset("middlebury-motorcycle")?;
    let ds = StereoDataset::open(dir, &GroundTruthSource::MiddleburyPfm).expect("motorcycle opens");
    let max_d = ds.max_disparity(None);
    let windows = WindowProtocol::default().windows(&ds.ground_truth, max_d);
    Some((ds, max_d, windows))
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn every_stereo_method_runs_on_a_subset_with_finite_metrics() {
    let Some((ds, max_d, all)) = motorcycle() else { return };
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
    let Some((ds, max_d, windows)) = motorcycle() else {
        return;
    };
    let report = evaluate_stereo(&ds, &windows, &parse_methods("zncc").unwrap(), max_d, &NoProgress).unwrap();
    let bad2 = report.methods.get("zncc").and_then(|m| m.all).map(|a| a.bad2).unwrap();
    assert!(
        (bad2 - OPENCV_TM_BAD2).abs() <= ZNCC_TOLERANCE,
        "in-project ZNCC bad-2 {bad2:.1}% vs OpenCV {OPENCV_TM_BAD2}%"
    );
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn default_matching_stays_above_its_measured_accuracy() {
    let Some((ds, max_d, all)) = motorcycle() else { return };
    let windows = limit_windows(&all, DEFAULT_WINDOWS);
    let methods = parse_methods(DEFAULT_STEREO_METHOD).unwrap();
    let report = evaluate_stereo(&ds, &windows, &methods, max_d, &NoProgress).unwrap();
    let m = report.methods.get(DEFAULT_STEREO_METHOD).unwrap();
    let (all, no_edge) = (m.all.unwrap(), m.no_edge.unwrap());
    assert!(all.bad2 <= DEFAULT_BAD2_ALL_MAX, "default bad-2 {:.1}%", all.bad2);
    assert!(
        no_edge.bad2 <= DEFAULT_BAD2_NO_EDGE_MAX,
        "default non-edge bad-2 {:.1}%",
        no_edge.bad2
    );
    let auc = m.possibility_auc.unwrap();
    assert!(auc >= DEFAULT_POSSIBILITY_AUC_MIN, "possibility AUC {auc:.3}");
    let correct = m.accepted_correct.unwrap();
    assert!(
        correct >= DEFAULT_ACCEPTED_CORRECT_MIN,
        "accepted correct {correct:.1}%"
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
        draws: DEFAULT_DRAWS,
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
    let Some(RecognitionMetrics::OneClass(d)) = r.methods.get(DEFAULT_RECOGNITION_METHOD) else {
        panic!("no default one-class metrics")
    };
    let (tpr, fpr) = (d.tpr.unwrap(), d.fpr.unwrap());
    assert!(
        tpr >= LFW_TPR_MIN && fpr <= LFW_FPR_MAX,
        "default TPR {tpr:.1}% FPR {fpr:.2}%"
    );
    let (auc, neg) = (d.auc.unwrap(), d.auc_negatives.unwrap());
    assert!(
        auc >= LFW_AUC_MIN && neg >= LFW_AUC_NEGATIVES_MIN,
        "default AUC {auc:.4} / {neg:.3}"
    );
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
    let closed_set = |name: &str| match r.methods.get(name) {
        Some(RecognitionMetrics::ClosedSet(m)) => m,
        other => panic!("{name}: {other:?}"),
    };
    let px = closed_set("1nn-pixels").accuracy.mean;
    assert!(px > DIGITS_NN_PIXELS_MIN, "1-NN pixels {px:.1}%");
    let hog = closed_set(HOG_LOGREG).accuracy.mean;
    assert!(hog >= DIGITS_HOG_LOGREG_MIN, "HOG + logistic regression {hog:.1}%");
    let d = closed_set(DEFAULT_RECOGNITION_METHOD);
    assert!(
        d.accuracy.mean >= DIGITS_ACCURACY_MIN,
        "default {:.1}%",
        d.accuracy.mean
    );
    assert!(
        d.accuracy_forced >= DIGITS_FORCED_MIN,
        "default forced {:.1}%",
        d.accuracy_forced
    );
    let identified = d.accuracy_identified.expect("the default has three answers");
    assert!(
        identified >= DIGITS_IDENTIFIED_ACCURACY_MIN,
        "default on identified vectors {identified:.1}%"
    );
    let calibration = d.calibration_error.expect("the default is calibrated");
    assert!(
        calibration <= DIGITS_CALIBRATION_ERROR_MAX,
        "default calibration error {calibration:.1} points"
    );
    // Every vector is in the reliability diagram.
    let bins = r
        .reliability
        .get(DEFAULT_RECOGNITION_METHOD)
        .expect("a reliability diagram");
    let tested: usize = set.labels.iter().map(|l| l.images.len() - cfg.shots).sum::<usize>() * cfg.draws;
    assert_eq!(bins.iter().map(|b| b.count).sum::<usize>(), tested);
}
