//! Matching on the synthetic maritime scenes (`eval stereo` on `stereo_folders synthetic`,
//! 640 x 480; docs/EVALUATION.md, "Texture: the synthetic maritime scenes"): the voting
//! possibility ranks right matches above wrong ones, and the clear sky is answered by the
//! window's ZNCC peak.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::synthetic::{generate, SceneConfig};
use cogstereo::ColorImage;
use cogstereo_eval::dataset::{DisparityMap, StereoDataset};
use cogstereo_eval::stereo::{evaluate_stereo, parse_methods, MethodReport, DEFAULT_STEREO_METHOD};
use cogstereo_eval::windows::WindowProtocol;
use cogstereo_eval::NoProgress;

/// The range `eval stereo --max-disparity 112` scans on these scenes.
const MAX_DISPARITY: usize = 112;
/// The target: the voting possibility ranks right above wrong matches at this AUC.
const AUC_MIN: f64 = 0.85;

/// The scene of `stereo_folders synthetic OUT SEED 640 480`, its images through 8 bits as the
/// PNGs `eval stereo` reads, occluded pixels unknown.
fn scene(seed: u64) -> StereoDataset {
    let (width, height) = (640, 480);
    let s = generate(&SceneConfig {
        seed,
        width,
        height,
        ..SceneConfig::default()
    })
    .unwrap();
    let eight_bit = |img: &ColorImage| ColorImage::from_rgb8(width, height, img.to_rgb8().as_raw()).unwrap();
    StereoDataset {
        root: format!("synthetic seed {seed}").into(),
        left: eight_bit(&s.left),
        right: eight_bit(&s.right),
        ground_truth: DisparityMap::of_scene(&s).unwrap(),
        rig: None,
    }
}

/// The reports of `methods` (a comma-separated list) on the scene of `seed`, in that order.
fn reports(seed: u64, methods: &str) -> Vec<MethodReport> {
    let ds = scene(seed);
    let windows = WindowProtocol::default().windows(&ds.ground_truth, MAX_DISPARITY);
    let list = parse_methods(methods).unwrap();
    let report = evaluate_stereo(&ds, &windows, &list, MAX_DISPARITY, &NoProgress).unwrap();
    list.iter().map(|m| *report.methods.get(m.name).unwrap()).collect()
}

fn default_report(seed: u64) -> MethodReport {
    reports(seed, DEFAULT_STEREO_METHOD)[0]
}

/// The floors sit under what docs/EVALUATION.md ("Texture: the synthetic maritime scenes")
/// measures on seeds 1 and 2; the AUC bound is the target itself.
#[test]
#[ignore = "pixel-heavy (two 640 x 480 scenes, 2300 windows): run in release by .ci/run"]
fn the_possibility_ranks_the_synthetic_scenes_and_the_sky_is_answered() {
    for seed in [1, 2] {
        let m = default_report(seed);
        let auc = m.possibility_auc.unwrap();
        assert!(auc >= AUC_MIN, "seed {seed}: possibility AUC {auc:.3}");
        let no_edge = m.no_edge.unwrap().bad2;
        assert!(no_edge <= 20.0, "seed {seed}: non-edge bad-2 {no_edge:.1} %");
        let right = m.accepted_correct.unwrap();
        assert!(right >= 90.0, "seed {seed}: accepted right {right:.1} %");
    }
}

/// The rule for periodic windows must cost the held-out scenes (seeds 3 and 4, whose dock of
/// three placards is a pattern along the rows beside the sea) nothing: against the same matcher
/// without it (`voting-no-period`), no more bad-2 and no less AUC (docs/EVALUATION.md, "Where
/// the period rule costs the synthetic scenes").
#[test]
#[ignore = "pixel-heavy (two 640 x 480 scenes, two methods each): run in release by .ci/run"]
fn the_period_rule_costs_the_held_out_scenes_nothing() {
    for seed in [3, 4] {
        let [with, without] = reports(seed, "default,voting-no-period")[..] else {
            panic!("two reports");
        };
        let (a, b) = (with.all.unwrap().bad2, without.all.unwrap().bad2);
        assert!(
            a <= b,
            "seed {seed}: bad-2 {a:.2} % with the period rule, {b:.2} % without"
        );
        let (a, b) = (with.possibility_auc.unwrap(), without.possibility_auc.unwrap());
        assert!(a >= b, "seed {seed}: AUC {a:.4} with the period rule, {b:.4} without");
    }
}
