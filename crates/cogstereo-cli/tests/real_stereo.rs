//! Matching on real data: Middlebury Motorcycle with its ground truth.

mod common;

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
    let bad = windows.iter().filter(|w| (m.match_window(w.rect, None).unwrap().disparity - w.gt).abs() > 2.0).count();
    100.0 * bad as f64 / windows.len() as f64
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn paper_forward_time_features_away_from_depth_edges() {
    let Some((ds, windows, max_d)) = motorcycle() else { return };
    let flat: Vec<Window> = windows.into_iter().filter(|w| !w.edge).collect();
    let config = MatchConfig {
        method: MatchMethod::Forward,
        domain: Domain::Time,
        sigma0: Sigma0::Fixed(10.0),
        max_disparity: Some(max_d),
        ..Preset::Paper.config().matching
    };
    let b = bad2(&ds, &flat, config);
    eprintln!("paper forward, time features, {} non-edge windows: bad-2 {b:.1}%", flat.len());
    // Measured: bad-2 = 44.4% on 239 windows (prototype: 45.7%). Chance over 65 disparities is ~94%.
    assert!(b < 60.0, "bad-2 {b:.1}%");
}

/// Exploration aid, not an assertion: prints bad-2 of a few configurations.
#[test]
#[ignore = "lab: cargo test --release -p cogstereo-cli --test real_stereo lab -- --ignored --nocapture"]
fn lab() {
    let Some((ds, windows, max_d)) = motorcycle() else { return };
    let base = MatchConfig { max_disparity: Some(max_d), ..MatchConfig::default() };
    let lab: Vec<(&str, MatchConfig)> = std::env::var("LAB").unwrap_or_default().split(';').filter(|s| !s.is_empty()).map(|spec| {
        let mut c = base;
        for kv in spec.split(',') {
            let (k, v) = kv.split_once('=').unwrap();
            match k {
                "r" => c.voting.support_radius = v.parse().unwrap(),
                "gw" => c.voting.gradient_weight = v.parse().unwrap(),
                "min" => c.voting.min_score = v.parse().unwrap(),
                "var" => c.voting.min_variance = v.parse().unwrap(),
                "fill" => c.voting.fill = v == "1",
                "lr" => c.voting.lr_tolerance = v.parse().unwrap(),
                "sp" => c.voting.support_px = v.parse().unwrap(),
                "m" => c.method = v.parse().unwrap(),
                _ => panic!("{k}"),
            }
        }
        (Box::leak(spec.to_string().into_boxed_str()) as &str, c)
    }).collect();
    let windows: Vec<Window> = match std::env::var("LAB_EVERY") { Ok(n) => windows.iter().copied().step_by(n.parse().unwrap()).collect(), Err(_) => windows };
    let edge: Vec<Window> = windows.iter().copied().filter(|w| w.edge).collect();
    let flat: Vec<Window> = windows.iter().copied().filter(|w| !w.edge).collect();
    for (name, cfg) in lab {
        let t = std::time::Instant::now();
        let m = StereoMatcher::new(&ds.left, &ds.right, ds.rig.as_ref(), cfg).unwrap();
        let res: Vec<(f64, f64, bool)> = windows.iter().map(|w| {
            let r = m.match_window(w.rect, None).unwrap();
            ((r.disparity - w.gt).abs(), r.possibility.0, w.edge)
        }).collect();
        let bad = |sel: &dyn Fn(&(f64, f64, bool)) -> bool| {
            let v: Vec<_> = res.iter().filter(|r| sel(r)).collect();
            100.0 * v.iter().filter(|r| r.0 > 2.0).count() as f64 / v.len() as f64
        };
        let scores: Vec<f64> = res.iter().map(|r| r.1).collect();
        let correct: Vec<bool> = res.iter().map(|r| r.0 <= 2.0).collect();
        let auc = cogstereo_eval::metrics::auc_by_label(&scores, &correct).unwrap_or(f64::NAN);
        let mut prec = String::new();
        for th in [0.2, 0.3, 0.4, 0.5, 0.6] {
            let acc: Vec<_> = res.iter().filter(|r| r.1 >= th).collect();
            let ok = acc.iter().filter(|r| r.0 <= 2.0).count();
            prec += &format!(" p>={th}: {:.0}%acc {:.1}%ok", 100.0 * acc.len() as f64 / res.len() as f64, 100.0 * ok as f64 / acc.len().max(1) as f64);
        }
        eprintln!(
            "{name}: all {:.1} edge {:.1} flat {:.1} auc {auc:.3} ({} windows, {:.1}s){prec}",
            bad(&|_| true), bad(&|r| r.2), bad(&|r| !r.2), windows.len(), t.elapsed().as_secs_f64()
        );
    }
}
