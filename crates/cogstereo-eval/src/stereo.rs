//! Stereo evaluation: every matching method of the project over the protocol's windows.
//!
//! The methods are one table, [`STEREO_METHODS`], mapping a name to a [`MatchConfig`]; a new
//! method is a new row. Each window is matched with the core's [`StereoMatcher`] and compared with
//! its ground truth by the definitions of [`crate::metrics`].

use crate::dataset::StereoDataset;
use crate::error::{find_method, names_of};
use crate::metrics::{auc_by_label, explained_share, percent, ErrorMetrics, WindowScore, CORRECT_PX};
use crate::windows::Window;
use crate::{EvalError, Named, Progress, Result};
use cogstereo::features::Domain;
use cogstereo::matching::{Ablation, MatchConfig, MatchMethod, StereoMatcher};
use cogstereo::pipeline::Preset;
use cogstereo::Rect;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The method `cogstereo match` uses without `--method`: the default preset's matching.
pub const DEFAULT_STEREO_METHOD: &str = "default";
/// Inverse matching with frequency-domain features slides its sub-samples with this step (px):
/// each position needs a resize and a DFT, so stride 1 would take about 16 times as long (seconds
/// per window on Motorcycle).
pub const SLOW_INVERSE_STRIDE: usize = 4;
/// Milliseconds per second, for timings.
const MS_PER_S: f64 = 1e3;

/// A named matching method: a row of [`STEREO_METHODS`].
#[derive(Debug, Clone, Copy)]
pub struct StereoMethod {
    pub name: &'static str,
    /// One line for reports and `cogstereo eval methods`.
    pub summary: &'static str,
    /// The configuration (a function, so that preset rows follow the presets as they change).
    pub config: fn() -> MatchConfig,
}

/// The paper preset's matching with another method or feature domain.
fn paper(method: MatchMethod, domain: Domain) -> MatchConfig {
    MatchConfig {
        method,
        domain,
        ..Preset::Paper.config().matching
    }
}

/// The default preset's matching with `ablation` switched back (the `voting-*` rows).
pub fn ablated(ablation: Ablation) -> MatchConfig {
    let mut config = Preset::Default.config().matching;
    config.ablations = config.ablations.with(ablation);
    config
}

/// Every matching method and preset of the project, the ablation steps from the paper's matching
/// to the default (`voting-*`, each the default with one or two settings changed back), and the
/// ZNCC baseline.
pub const STEREO_METHODS: &[StereoMethod] = &[
    StereoMethod {
        name: "paper-forward-time",
        summary: "paper preset: forward matching, raw time-domain features (F1..F24), sigma0 = 10",
        config: || paper(MatchMethod::Forward, Domain::Time),
    },
    StereoMethod {
        name: "paper-forward-frequency",
        summary: "paper preset, forward matching on frequency-domain features (F25..F48) at 32x32",
        config: || paper(MatchMethod::Forward, Domain::Frequency),
    },
    StereoMethod {
        name: "paper-forward-hybrid",
        summary: "paper preset, forward matching on hybrid features (F1..F48)",
        config: || paper(MatchMethod::Forward, Domain::Hybrid),
    },
    StereoMethod {
        name: "paper-inverse",
        summary: "paper preset, inverse matching (2x2 sub-samples, stride 1), time-domain features",
        config: || paper(MatchMethod::Inverse, Domain::Time),
    },
    StereoMethod {
        name: "paper-inverse-hybrid",
        summary: "paper preset, inverse matching on hybrid features; left sub-samples every 4 px (stride 4): \
                  each position costs a DFT, stride 1 would take about 16 times as long",
        config: || MatchConfig {
            inverse_stride: SLOW_INVERSE_STRIDE,
            ..paper(MatchMethod::Inverse, Domain::Hybrid)
        },
    },
    StereoMethod {
        name: "paper-combined",
        summary: "paper preset, forward and inverse side by side, the higher possibility wins",
        config: || paper(MatchMethod::Combined, Domain::Time),
    },
    StereoMethod {
        name: DEFAULT_STEREO_METHOD,
        summary: "the default preset's matching (what `cogstereo match` runs without --method)",
        config: || Preset::Default.config().matching,
    },
    StereoMethod {
        name: "voting-bare",
        summary: "ablation: default voting without left-right check and without row fill (median of all votes)",
        config: || ablated(Ablation::Bare),
    },
    StereoMethod {
        name: "voting-no-fill",
        summary: "ablation: default voting with the left-right check but without the row fill of failed votes",
        config: || ablated(Ablation::NoFill),
    },
    StereoMethod {
        name: "voting-colour",
        summary: "ablation: default voting on the three smoothed colours only (gradient weight 0)",
        config: || ablated(Ablation::Colour),
    },
    StereoMethod {
        name: "voting-support-1px",
        summary: "ablation: default voting, possibility = share of votes within 1 px (not 3) of the median",
        config: || ablated(Ablation::NarrowSupport),
    },
    StereoMethod {
        name: "voting-r2",
        summary: "ablation: default voting with 5x5 sub-samples (radius 2, not 3)",
        config: || ablated(Ablation::SmallSubSamples),
    },
    StereoMethod {
        name: "voting-r5",
        summary: "ablation: default voting with 11x11 sub-samples (radius 5, not 3)",
        config: || ablated(Ablation::LargeSubSamples),
    },
    StereoMethod {
        name: "voting-no-context",
        summary: "ablation: default voting without the larger supports of ambiguous windows",
        config: || ablated(Ablation::NoContext),
    },
    StereoMethod {
        name: "voting-no-centre",
        summary: "ablation: default voting keeping the votes' median where they split over depths, \
                  not the cluster of the window's centre",
        config: || ablated(Ablation::NoCentre),
    },
    StereoMethod {
        name: "voting-voted-peak",
        summary: "ablation: default voting answering the ZNCC peak the most votes support, not their median",
        config: || ablated(Ablation::VotedPeak),
    },
    StereoMethod {
        name: "voting-no-texture",
        summary: "ablation: default voting without the texture term (colour contrast along the rows over the \
                  camera's noise floor)",
        config: || ablated(Ablation::NoTexture),
    },
    StereoMethod {
        name: "voting-window-support",
        summary: "ablation: default voting with the window's support alone, not the lesser of the window's \
                  and its centre's (the centre carries the 3D point's ray)",
        config: || ablated(Ablation::WindowSupport),
    },
    StereoMethod {
        name: "voting-noise-votes",
        summary: "ablation: default voting with the votes' median answering windows at the noise floor, \
                  not the window's ZNCC peak",
        config: || ablated(Ablation::NoiseVotes),
    },
    StereoMethod {
        name: "voting-rival",
        summary: "ablation: default voting with half the share of the votes' second peak counted against the \
                  support (off by default)",
        config: || ablated(Ablation::Rival),
    },
    StereoMethod {
        name: "voting-plain-margin",
        summary: "ablation: default voting with the ZNCC margin measured on the plain curve, not along the \
                  rows (a horizon or a sky's gradient then correlates at every disparity)",
        config: || ablated(Ablation::PlainMargin),
    },
    StereoMethod {
        name: "voting-weak-margin",
        summary: "ablation: default voting with a margin also on windows whose ZNCC curve stays below the \
                  sure correlation at its top",
        config: || ablated(Ablation::WeakMargin),
    },
    StereoMethod {
        name: "voting-noise-support",
        summary: "ablation: default voting with the window's answer at the noise floor supported by the \
                  votes alone, not also by its curve's localisation",
        config: || ablated(Ablation::NoiseSupport),
    },
    StereoMethod {
        name: "voting-no-period",
        summary: "ablation: default voting without the period term: a window whose own pattern repeats \
                  within the range is answered and scored as any other",
        config: || ablated(Ablation::NoPeriod),
    },
    StereoMethod {
        name: "zncc",
        summary: "baseline: grey-level ZNCC along the rows (OpenCV matchTemplate TM_CCOEFF_NORMED)",
        config: || MatchConfig {
            method: MatchMethod::Zncc,
            ..MatchConfig::default()
        },
    },
];

/// The names of the table, comma-separated, for messages.
pub fn method_names() -> String {
    names_of(STEREO_METHODS, |m| m.name)
}

/// Looks a method up by name.
pub fn stereo_method(name: &str) -> Result<&'static StereoMethod> {
    find_method(STEREO_METHODS, name, |m| m.name)
}

/// Parses a comma-separated list of method names; `all` (or an empty list) is the whole table.
pub fn parse_methods(list: &str) -> Result<Vec<&'static StereoMethod>> {
    let names: Vec<&str> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if names.is_empty() || names == ["all"] {
        return Ok(STEREO_METHODS.iter().collect());
    }
    names.into_iter().map(stereo_method).collect()
}

/// What one method returned for one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowOutcome {
    /// Predicted disparity (px).
    pub disparity: f64,
    /// The reported possibility.
    pub possibility: f64,
    /// Whether the matcher accepted the match (possibility at least its threshold).
    pub accepted: bool,
    /// Wall time of this window (ms, one thread).
    pub millis: f64,
}

/// Matches every window with one configuration, in parallel over windows. `config.max_disparity`
/// is set to `max_disparity`, the range the windows were filtered with.
pub fn run_method(
    dataset: &StereoDataset,
    windows: &[Window],
    config: MatchConfig,
    max_disparity: usize,
    progress: &dyn Progress,
) -> Result<Vec<WindowOutcome>> {
    let config = MatchConfig {
        max_disparity: Some(max_disparity),
        ..config
    };
    let matcher = StereoMatcher::new(&dataset.left, &dataset.right, dataset.rig.as_ref(), config)?;
    // The windows' summed-area tables are built once, before the windows are timed.
    let rects: Vec<Rect> = windows.iter().map(|w| w.rect).collect();
    matcher.prepare_windows(&rects)?;
    windows
        .par_iter()
        .map(|w| {
            let start = Instant::now();
            let m = matcher.match_window(w.rect, None)?;
            let millis = start.elapsed().as_secs_f64() * MS_PER_S;
            progress.advance(1);
            Ok(WindowOutcome {
                disparity: m.disparity,
                possibility: m.possibility.value(),
                accepted: m.accepted,
                millis,
            })
        })
        .collect()
}

/// A method's metrics, in the JSON form of the issue. Rates are percentages; a split without
/// windows (or an AUC without both classes) is `null`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodReport {
    pub all: Option<ErrorMetrics>,
    pub edge: Option<ErrorMetrics>,
    pub no_edge: Option<ErrorMetrics>,
    /// Mean wall time per window on one thread (ms).
    pub ms_per_window: f64,
    /// ROC AUC of the possibility at telling correct (error <= 2 px) from wrong matches.
    pub possibility_auc: Option<f64>,
    /// Share of windows the matcher accepted (%).
    pub accepted: Option<f64>,
    /// Share of the accepted matches that are correct (%).
    pub accepted_correct: Option<f64>,
}

impl MethodReport {
    /// Whether every reported number is finite (`null` splits and AUCs are allowed).
    pub fn is_finite(&self) -> bool {
        let splits = [self.all, self.edge, self.no_edge]
            .iter()
            .flatten()
            .all(ErrorMetrics::is_finite);
        let rest = [self.possibility_auc, self.accepted, self.accepted_correct]
            .iter()
            .flatten()
            .all(|v| v.is_finite());
        splits && self.ms_per_window.is_finite() && rest
    }
}

/// Scores a method's outcomes against the windows' ground truth.
pub fn summarise(dataset: &StereoDataset, windows: &[Window], outcomes: &[WindowOutcome]) -> MethodReport {
    let scores: Vec<WindowScore> = windows
        .iter()
        .zip(outcomes)
        .map(|(w, o)| WindowScore {
            error: (o.disparity - w.gt).abs(),
            explained: explained_share(&dataset.ground_truth.valid_in(w.rect), o.disparity, CORRECT_PX).unwrap_or(0.0),
        })
        .collect();
    let split = |edge: Option<bool>| -> Option<ErrorMetrics> {
        let s: Vec<WindowScore> = windows
            .iter()
            .zip(&scores)
            .filter(|(w, _)| edge.is_none_or(|e| w.edge == e))
            .map(|(_, s)| *s)
            .collect();
        ErrorMetrics::of(&s)
    };
    let correct: Vec<bool> = scores.iter().map(|s| s.error <= CORRECT_PX).collect();
    let possibilities: Vec<f64> = outcomes.iter().map(|o| o.possibility).collect();
    let accepted = outcomes.iter().filter(|o| o.accepted).count();
    let accepted_correct = outcomes.iter().zip(&correct).filter(|(o, c)| o.accepted && **c).count();
    MethodReport {
        all: split(None),
        edge: split(Some(true)),
        no_edge: split(Some(false)),
        ms_per_window: crate::metrics::mean(&outcomes.iter().map(|o| o.millis).collect::<Vec<_>>()).unwrap_or(0.0),
        possibility_auc: auc_by_label(&possibilities, &correct),
        accepted: percent(accepted, outcomes.len()),
        accepted_correct: percent(accepted_correct, accepted),
    }
}

/// The stereo evaluation, in the JSON form of the issue.
#[derive(Debug, Clone, Serialize)]
pub struct StereoReport {
    pub dataset: String,
    /// Number of query windows.
    pub windows: usize,
    /// The method `cogstereo match` uses without `--method`.
    pub default_method: String,
    pub methods: Named<MethodReport>,
    /// Windows per split, for the report (not part of the JSON).
    #[serde(skip)]
    pub edge_windows: usize,
    /// The disparity range scanned (not part of the JSON).
    #[serde(skip)]
    pub max_disparity: usize,
}

/// Runs `methods` over `windows` and scores them. Methods run one after the other, windows in
/// parallel, so that each method's timing is its own.
pub fn evaluate_stereo(
    dataset: &StereoDataset,
    windows: &[Window],
    methods: &[&StereoMethod],
    max_disparity: usize,
    progress: &dyn Progress,
) -> Result<StereoReport> {
    if windows.is_empty() {
        return Err(EvalError::NoWindows(format!(
            "no window of {} passes the protocol's filters",
            dataset.root.display()
        )));
    }
    let mut out = Vec::with_capacity(methods.len());
    for m in methods {
        let outcomes = run_method(dataset, windows, (m.config)(), max_disparity, progress)?;
        out.push((m.name.to_string(), summarise(dataset, windows, &outcomes)));
    }
    Ok(StereoReport {
        dataset: dataset.name(),
        windows: windows.len(),
        default_method: DEFAULT_STEREO_METHOD.to_string(),
        methods: Named(out),
        edge_windows: windows.iter().filter(|w| w.edge).count(),
        max_disparity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DisparityMap, GroundTruthSource};
    use crate::windows::WindowProtocol;
    use crate::NoProgress;
    use cogstereo::Rect;

    #[test]
    fn the_table_has_every_method_once_and_the_default() {
        assert!(crate::error::names_are_distinct(STEREO_METHODS, |m| m.name));
        assert!(stereo_method(DEFAULT_STEREO_METHOD).is_ok());
        assert_eq!((stereo_method("zncc").unwrap().config)().method, MatchMethod::Zncc);
        assert_eq!(
            (stereo_method("default").unwrap().config)(),
            Preset::Default.config().matching
        );
        assert_eq!(
            (stereo_method("paper-forward-time").unwrap().config)(),
            Preset::Paper.config().matching
        );
        assert_eq!(parse_methods("all").unwrap().len(), STEREO_METHODS.len());
        assert_eq!(parse_methods("zncc, paper-inverse").unwrap().len(), 2);
        let err = parse_methods("zncc,sgbm").unwrap_err().to_string();
        assert!(err.contains("sgbm") && err.contains("paper-forward-time"), "{err}");
    }

    #[test]
    fn ablation_rows_differ_from_the_default_only_in_their_ablation() {
        let default = Preset::Default.config().matching;
        let ablations: Vec<&StereoMethod> = STEREO_METHODS
            .iter()
            .filter(|m| m.name.starts_with("voting-"))
            .collect();
        assert_eq!(ablations.len(), 17);
        let mut seen = Vec::new();
        for m in ablations {
            let c = (m.config)();
            assert_ne!(c, default, "{} is the default", m.name);
            assert_eq!(
                MatchConfig {
                    ablations: default.ablations,
                    ..c
                },
                default,
                "{}",
                m.name
            );
            assert!(!seen.contains(&c.ablations), "{} repeats a row", m.name);
            seen.push(c.ablations);
        }
        assert!(default.ablations.is_empty());
        assert!((stereo_method("voting-bare").unwrap().config)()
            .ablations
            .has(Ablation::Bare));
    }

    #[test]
    fn every_matching_method_of_the_core_has_a_row() {
        for method in MatchMethod::ALL {
            assert!(
                STEREO_METHODS.iter().any(|m| (m.config)().method == method),
                "MatchMethod::{method:?} has no row in STEREO_METHODS: add one"
            );
        }
    }

    /// A known disparity map: a textured pair shifted by 6 px with ground truth 6 everywhere.
    #[test]
    fn a_known_disparity_is_found_and_scored() {
        let dir = tempfile::tempdir().unwrap();
        crate::testdata::write_tiny_middlebury(dir.path(), 90, 30, 6);
        let ds = StereoDataset::open(dir.path(), &GroundTruthSource::MiddleburyPfm).unwrap();
        let windows: Vec<Window> = [Rect::new(30, 4, 20, 16), Rect::new(60, 10, 24, 12)]
            .into_iter()
            .filter_map(|r| WindowProtocol::default().window(&ds.ground_truth, r, 16))
            .collect();
        assert_eq!(windows.len(), 2);
        assert!(windows.iter().all(|w| w.gt == 6.0 && !w.edge));
        let methods = parse_methods("zncc,paper-forward-time").unwrap();
        let report = evaluate_stereo(&ds, &windows, &methods, 16, &NoProgress).unwrap();
        let zncc = &report.methods.get("zncc").unwrap();
        let all = zncc.all.unwrap();
        assert_eq!((all.bad1, all.mae, all.explained), (0.0, 0.0, 100.0));
        assert!(zncc.edge.is_none());
        assert!(report.methods.0.iter().all(|(_, m)| m.is_finite()));
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["default_method"], "default");
        assert!(json["methods"]["zncc"]["all"]["bad2"].is_number());
        assert!(json["methods"]["zncc"]["edge"].is_null());
    }

    #[test]
    fn scoring_uses_the_window_ground_truth() {
        let gt = DisparityMap::new(4, 1, vec![10.0, 10.0, 30.0, 30.0]).unwrap();
        let ds = StereoDataset {
            root: "x".into(),
            left: cogstereo::ColorImage::filled(4, 1, [0.0; 3]),
            right: cogstereo::ColorImage::filled(4, 1, [0.0; 3]),
            ground_truth: gt,
            rig: None,
        };
        let w = [Window {
            rect: Rect::new(0, 0, 4, 1),
            gt: 20.0,
            edge: true,
        }];
        let o = [WindowOutcome {
            disparity: 11.0,
            possibility: 0.9,
            accepted: true,
            millis: 2.0,
        }];
        let r = summarise(&ds, &w, &o);
        let e = r.edge.unwrap();
        assert_eq!((e.mae, e.bad4, e.explained), (9.0, 100.0, 50.0));
        assert!(r.no_edge.is_none() && r.possibility_auc.is_none());
        assert_eq!(
            (r.accepted, r.accepted_correct, r.ms_per_window),
            (Some(100.0), Some(0.0), 2.0)
        );
    }
}
