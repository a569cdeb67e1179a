//! The whole pipeline on synthetic maritime scenes with exact ground truth: learn the red buoy from
//! ten samples of other scenes, find it in new scenes, match it and place it in 3D. Needs no data.
//!
//! Numbers in the comments were measured with the default preset (voting matching) on seeds 1-8.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::Cognizer;
use cogstereo::features::extract_sample;
use cogstereo::matching::StereoMatcher;
use cogstereo::pipeline::{locate, Located, PipelineConfig, Preset};
use cogstereo::synthetic::{generate, training_crops, CropStyle, ObjectKind, SceneConfig, SceneObject, TrainingConfig};
use cogstereo::Rect;

const SEEDS: std::ops::RangeInclusive<u64> = 1..=8;

fn learn(kind: ObjectKind, config: &PipelineConfig) -> Cognizer {
    let training = TrainingConfig {
        crop: CropStyle::TopDown(config.sampling),
        ..TrainingConfig::default()
    };
    let samples = training_crops(kind, &training).unwrap();
    assert_eq!(samples.len(), 10, "the paper's ten samples");
    let vectors: Vec<_> = samples
        .iter()
        .map(|s| extract_sample(s, s.rect(), &config.features).unwrap())
        .collect();
    let mut c = Cognizer::new(kind.label(), config.features);
    c.learn_session(&vectors, &config.cognition).unwrap();
    c
}

/// Whether the sample holds the centre of the object's box.
fn holds(sample: Rect, object: &SceneObject) -> bool {
    let (cx, cy) = object.rect_left.centre();
    (sample.x as f64..sample.right() as f64).contains(&cx) && (sample.y as f64..sample.bottom() as f64).contains(&cy)
}

#[test]
fn red_buoy_is_recognised_matched_and_located() {
    let config = Preset::Default.config();
    let cognizer = learn(ObjectKind::RedBuoy, &config);
    let (mut top_within, mut within_1, mut within_2) = (0, 0, 0);
    for seed in SEEDS {
        let scene = generate(&SceneConfig {
            seed,
            ..SceneConfig::default()
        })
        .unwrap();
        let truth = scene.object(ObjectKind::RedBuoy).unwrap();
        let found = locate(
            &scene.left,
            &scene.right,
            Some(&scene.rig),
            std::slice::from_ref(&cognizer),
            &config,
        )
        .unwrap();
        let top = found
            .first()
            .unwrap_or_else(|| panic!("seed {seed}: nothing recognised"));
        // Measured: the most possible detection holds the buoy on every seed (P 0.81-0.94), and no
        // detection is another label (there is only one cognizer).
        assert!(
            holds(top.detection.rect, truth),
            "seed {seed}: top detection {} misses the buoy at {}",
            top.detection.rect,
            truth.rect_left
        );
        let error = |l: &Located| (l.matched.disparity - truth.disparity).abs();
        top_within += usize::from(error(top) <= 2.0);
        // The demo's answer: the most possible detection whose match is accepted (section 10,
        // step 9), else the most possible one.
        let answer = found.iter().find(|l| l.matched.accepted).unwrap_or(top);
        assert!(
            holds(answer.detection.rect, truth),
            "seed {seed}: answer misses the buoy"
        );
        let point = answer.point.unwrap_or_else(|| panic!("seed {seed}: no 3D point"));
        eprintln!(
            "seed {seed}: top {} error {:+.2} px (P {:.2}); answer error {:+.2} px, Z {:.2} m vs {:.2} m",
            top.detection.rect,
            top.matched.disparity - truth.disparity,
            top.matched.possibility.0,
            answer.matched.disparity - truth.disparity,
            point.z,
            truth.depth
        );
        within_1 += usize::from(error(answer) <= 1.0);
        within_2 += usize::from(error(answer) <= 2.0);
        // Measured: the worst answers are seed 8's, -2.26 px (an 80 x 48 sample whose upper rows
        // are far sea and right third water), and seed 3's, +2.09 px (a 46 x 80 sample whose lower
        // half is water nearer than the buoy; the histograms without the texture statistics
        // answered its 80 x 48 sample, at -2.81 px).
        assert!(
            error(answer) <= 3.0,
            "seed {seed}: disparity {} vs {}",
            answer.matched.disparity,
            truth.disparity
        );
        // Measured: the worst depth is seed 8's, 6.73 m against 6.21 m: 8.4% (the histograms
        // without the texture statistics: seed 3's, 10.7%). The vote median of a sample half water
        // lies between the two surfaces, as Motorcycle's truth (the median of a window's
        // disparities) wants: docs/EVALUATION.md, "A track's last box".
        assert!(
            (point.z - truth.depth).abs() <= 0.1 * truth.depth,
            "seed {seed}: Z {} vs {}",
            point.z,
            truth.depth
        );
    }
    // Measured on seeds 1-8 with the default: the answer is within 1 px and within 2 px on 6
    // seeds (seed 3: +2.09, seed 8: -2.26, both samples half water).
    assert!(within_1 >= 5, "answer within 1 px on only {within_1} seeds");
    assert!(within_2 >= 6, "answer within 2 px on only {within_2} seeds");
    // Measured: the most possible detection's own match is within 2 px on 6 of 8 seeds (seed 3's
    // 80 x 48 sample at -2.81 px, seed 8's).
    assert!(top_within >= 5, "top detection within 2 px on only {top_within} seeds");
}

#[test]
fn green_buoy_partly_hidden_in_the_right_view_is_matched() {
    let config = Preset::Default.config();
    for seed in 1..=5 {
        let scene = generate(&SceneConfig {
            seed,
            ..SceneConfig::default()
        })
        .unwrap();
        let green = scene.object(ObjectKind::GreenBuoy).unwrap();
        assert!(
            (0.3..0.5).contains(&green.hidden_right),
            "seed {seed}: the post hides {:.2}",
            green.hidden_right
        );
        let matcher = StereoMatcher::new(&scene.left, &scene.right, Some(&scene.rig), config.matching).unwrap();
        let m = matcher.match_window(green.rect_left, None).unwrap();
        // Measured with voting on seeds 1-5: errors +0.01..+0.37 px. (The paper's forward and
        // inverse processes land 16-22 px off, on the post: their window statistics prefer the
        // visible part of the buoy next to the post to the window that includes it.)
        let error = m.disparity - green.disparity;
        assert!(
            error.abs() <= 1.0,
            "seed {seed}: disparity {} vs {}",
            m.disparity,
            green.disparity
        );
    }
}
