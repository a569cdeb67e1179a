//! Matching on real data: Middlebury Motorcycle with its ground truth.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo_testdata as common;

use cogstereo::features::Domain;
use cogstereo::matching::{MatchConfig, MatchMethod, Sigma0, StereoMatcher};
use cogstereo::pipeline::Preset;
use cogstereo_eval::dataset::{GroundTruthSource, StereoDataset};
use cogstereo_eval::windows::{Window, WindowProtocol};

fn motorcycle() -> Option<(StereoDataset, Vec<Window>, usize)> {
    let dir = common::dataset("middlebury-motorcycle")?;
    let ds = StereoDataset::open(&dir, &GroundTruthSource::MiddleburyPfm).unwrap();
    let max_d = ds.max_disparity(None);
    let windows = WindowProtocol::default().windows(&ds.ground_truth, max_d);
    Some((ds, windows, max_d))
}

/// bad-2 (%) and AUC-free summary of one configuration over `windows`.
fn bad2(ds: &StereoDataset, windows: &[Window], config: MatchConfig) -> f64 {
    let m = StereoMatcher::new(&ds.left, &ds.right, ds.rig.as_ref(), config).unwrap();
    let bad = windows
        .iter()
        .filter(|w| (m.match_window(w.rect, None).unwrap().disparity - w.gt).abs() > 2.0)
        .count();
    100.0 * bad as f64 / windows.len() as f64
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn paper_forward_time_features_away_from_depth_edges() {
    let Some((ds, windows, max_d)) = motorcycle() else {
        return;
    };
    let flat: Vec<Window> = windows.into_iter().filter(|w| !w.edge).collect();
    let config = MatchConfig {
        method: MatchMethod::Forward,
        domain: Domain::Time,
        sigma0: Sigma0::Fixed(10.0),
        max_disparity: Some(max_d),
        ..Preset::Paper.config().matching
    };
    let b = bad2(&ds, &flat, config);
    eprintln!(
        "paper forward, time features, {} non-edge windows: bad-2 {b:.1}%",
        flat.len()
    );
    // Measured: bad-2 = 44.4% on 239 windows (prototype: 45.7%). Chance over 65 disparities is ~94%.
    assert!(b < 60.0, "bad-2 {b:.1}%");
}
