use super::*;
use crate::dataset::LabelImages;
use crate::NoProgress;
use cogstereo::cognition::NodeMode;
use cogstereo::features::layout::DEFAULT_ORIENTATIONS;
use cogstereo::features::Descriptor;

/// Two labels: dark images ramping left to right and bright ones ramping top to bottom, with
/// a little variation (HOG sees only the direction, the paper's statistics the brightness).
/// Three shots, two draws: enough for the synthetic sets of these tests.
fn quick() -> RecognitionEvalConfig {
    RecognitionEvalConfig {
        shots: 3,
        draws: 2,
        ..Default::default()
    }
}

fn two_labels(n: usize) -> LabelledSet {
    let mk = |base: f32| -> Vec<ColorImage> {
        (0..n)
            .map(|i| {
                let g: Vec<f32> = (0..64)
                    .map(|p| {
                        let ramp = if base < 128.0 { p % 8 } else { p / 8 };
                        base + 3.0 * ramp as f32 + ((p * 7 + i * 3) % 5) as f32
                    })
                    .collect();
                ColorImage::from_grey(8, 8, g).unwrap()
            })
            .collect()
    };
    LabelledSet {
        root: "tiny".into(),
        labels: vec![
            LabelImages {
                label: "dark".into(),
                images: mk(20.0),
            },
            LabelImages {
                label: "bright".into(),
                images: mk(220.0),
            },
        ],
    }
}

#[test]
fn the_method_table_has_the_presets_and_one_change_per_step() {
    assert!(crate::error::names_are_distinct(RECOGNITION_METHODS, |m| m.name));
    for p in Preset::ALL {
        assert_eq!((preset_method(p).unwrap().config)(), p.config(), "{p}");
    }
    assert!(preset_method(Preset::Default).unwrap().resolve_conflicts);
    let names_of = |v: Vec<&RecognitionMethod>| v.iter().map(|m| m.name).collect::<Vec<_>>();
    assert_eq!(names_of(preset_methods()), ["paper", "default"]);
    assert_eq!(names_of(RecognitionEvalConfig::default().methods), ["paper", "default"]);
    assert_eq!(names_of(parse_recognition_methods("").unwrap()), ["paper", "default"]);
    assert_eq!(
        parse_recognition_methods("all").unwrap().len(),
        RECOGNITION_METHODS.len()
    );
    assert_eq!(
        names_of(parse_recognition_methods(" paper+layout ,default").unwrap()),
        ["paper+layout", "default"]
    );
    let err = parse_recognition_methods("paper,hog").unwrap_err().to_string();
    assert!(err.contains("hog") && err.contains("layout+per-sample"), "{err}");
    // Each step changes one stage of the one before it.
    let cfg = |n: &str| (recognition_method(n).unwrap().config)();
    let (paper, layout, per_sample) = (cfg("paper"), cfg("paper+layout"), cfg("layout+per-sample"));
    assert!(matches!(layout.features.descriptor, Descriptor::Layout { .. }));
    assert_eq!(
        PipelineConfig {
            features: paper.features,
            ..layout
        },
        paper
    );
    assert_eq!(layout.cognition.mode, NodeMode::PerSession);
    assert_eq!(per_sample.cognition.mode, NodeMode::PerSample);
    assert_eq!(
        PipelineConfig {
            cognition: layout.cognition,
            ..per_sample
        }
        .features,
        layout.features
    );
    assert!(!recognition_method("layout+per-sample").unwrap().resolve_conflicts);
    // Conflicts resolved, then the decision: the default.
    assert_eq!(per_sample, cfg("rce-eq19"));
    assert!(recognition_method("rce-eq19").unwrap().resolve_conflicts);
    assert_eq!(per_sample.recognition.decision, Decision::HighestPossibility);
    let default = cfg("default");
    assert_eq!(default.recognition.decision, Decision::Nearest);
    assert_eq!(
        PipelineConfig {
            recognition: per_sample.recognition,
            ..default
        },
        per_sample
    );
    assert_eq!(cfg("paper").recognition.decision, Decision::HighestPossibility);
    // The default's histograms, and the ablation that changes the descriptor only.
    assert!(matches!(
        default.features.descriptor,
        Descriptor::Layout {
            orientations: DEFAULT_ORIENTATIONS,
            ..
        }
    ));
    let tensor = cfg("default-tensor");
    assert!(matches!(
        tensor.features.descriptor,
        Descriptor::Layout { orientations: 0, .. }
    ));
    assert_eq!(
        PipelineConfig {
            features: default.features,
            ..tensor
        },
        default
    );
}

#[test]
fn every_row_runs_beside_the_baselines() {
    let set = two_labels(6);
    let cfg = RecognitionEvalConfig {
        methods: parse_recognition_methods("all").unwrap(),
        ..quick()
    };
    let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
    assert_eq!(r.methods.0.len(), RECOGNITION_METHODS.len() + BASELINES);
    assert_eq!(
        progress_steps(&cfg),
        ((RECOGNITION_METHODS.len() + BASELINES) * 2) as u64
    );
    assert!(r.methods.get("paper+layout").is_some_and(RecognitionMetrics::is_finite));
}

#[test]
fn draws_are_deterministic_disjoint_and_sized() {
    let d = make_draws(&[5, 7], 2, 3, 42);
    assert_eq!(d, make_draws(&[5, 7], 2, 3, 42));
    assert_ne!(d[0], d[1]);
    for draw in &d {
        assert_eq!(draw.train[1].len(), 2);
        assert_eq!(draw.test[1].len(), 5);
        assert!(draw.train[0].iter().all(|i| !draw.test[0].contains(i)));
    }
}

#[test]
fn separable_labels_are_recognised_by_every_method() {
    let set = two_labels(6);
    let cfg = quick();
    let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
    assert_eq!(r.methods.0.len(), Preset::ALL.len() + BASELINES);
    for (name, m) in &r.methods.0 {
        let RecognitionMetrics::ClosedSet(m) = m else {
            panic!("closed set expected")
        };
        assert_eq!(m.accuracy_forced, 100.0, "{name}");
        assert!(m.accuracy.mean + m.rejected <= 100.0 + 1e-9);
    }
    let json = serde_json::to_value(&r).unwrap();
    assert!(json["methods"]["1nn-pixels"]["accuracy"]["mean"].is_number());
    assert!(json["methods"][HOG_LOGREG]["accuracy"]["mean"].is_number());
    assert!(json["methods"]["1nn-pixels"].get("identified").is_none());
    let RecognitionMetrics::ClosedSet(d) = r.methods.get("default").unwrap() else {
        panic!()
    };
    assert!(d.identified.is_some_and(|v| v > 0.0 && v <= 100.0), "{d:?}");
    assert_eq!(d.accuracy_identified, Some(100.0));
    assert!(json.get("one_class").is_none());
}

#[test]
fn one_class_reports_rates_and_aucs() {
    let set = two_labels(6);
    let cfg = RecognitionEvalConfig {
        one_class: Some("dark".into()),
        ..quick()
    };
    let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
    for (name, m) in &r.methods.0 {
        let RecognitionMetrics::OneClass(m) = m else {
            panic!("one class expected")
        };
        assert_eq!(m.auc, Some(1.0), "{name}");
        assert_eq!(m.auc_negatives, None);
    }
    let RecognitionMetrics::OneClass(paper) = r.methods.get("paper").unwrap() else {
        panic!()
    };
    assert_eq!(paper.fpr, Some(0.0));
    assert!(paper.tpr.is_some());
    let RecognitionMetrics::OneClass(nn) = r.methods.get(NN_PIXELS).unwrap() else {
        panic!()
    };
    assert_eq!(nn.tpr, None);
    let bad = RecognitionEvalConfig {
        one_class: Some("cats".into()),
        ..cfg.clone()
    };
    assert!(evaluate_recognition(&set, None, &bad, &NoProgress)
        .unwrap_err()
        .to_string()
        .contains("cats"));
    let many = RecognitionEvalConfig { shots: 6, ..cfg };
    assert!(evaluate_recognition(&set, None, &many, &NoProgress)
        .unwrap_err()
        .to_string()
        .contains("dark"));
}

#[test]
fn reliability_bins_and_calibration_error() {
    let mut bins = [BinCounts::default(); RELIABILITY_BINS];
    // Ten vectors at P 0.95, nine correct; ten at P 0.55, three correct.
    bins[bin_of(0.95)] = BinCounts {
        count: 10,
        possibility: 9.5,
        correct: 9,
    };
    bins[bin_of(0.55)] = BinCounts {
        count: 10,
        possibility: 5.5,
        correct: 3,
    };
    assert_eq!(bin_of(1.0), RELIABILITY_BINS - 1);
    assert_eq!(bin_of(0.0), 0);
    let (diagram, error) = reliability(&bins);
    assert_eq!(diagram.len(), RELIABILITY_BINS);
    assert_eq!(diagram[9].accuracy, Some(90.0));
    assert_eq!(diagram[5].mean_confidence, Some(0.55));
    assert_eq!(diagram[0].accuracy, None);
    // (10 * |90 - 95| + 10 * |30 - 55|) / 20 = 15 points.
    assert!((error.unwrap() - 15.0).abs() < 1e-9);
    assert_eq!(reliability(&[BinCounts::default(); RELIABILITY_BINS]).1, None);
}

#[test]
fn negative_crops_are_reproducible_squares() {
    let imgs = vec![
        ColorImage::filled(200, 100, [1.0; 3]),
        ColorImage::filled(30, 30, [2.0; 3]),
    ];
    let a = negative_crops(&imgs, 20, 7).unwrap();
    assert_eq!(a, negative_crops(&imgs, 20, 7).unwrap());
    assert!(a
        .iter()
        .all(|c| c.width() == c.height() && c.width() >= NEGATIVE_SIDE_MIN && c.width() <= 100));
}
