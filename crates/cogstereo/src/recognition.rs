//! Recognition with the possibility function (section 9, Eq. 18-19).

use crate::cognition::{Cognizer, Node};
use crate::features::{extract_sample, FeatureConfig, FeatureVector};
use crate::image::ColorImage;
use crate::sampling::{top_down, Sample, SamplingConfig};
use crate::Result;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The paper's minimum acceptable possibility (Eq. 19).
pub const DEFAULT_P_MIN: f64 = 0.5;
/// Of two detections of one label overlapping by more than this IoU, the weaker is dropped (note 8).
pub const DEFAULT_NMS_IOU: f64 = 0.5;

/// A degree of belief in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize, Default)]
#[serde(transparent)]
pub struct Possibility(pub f64);

impl Possibility {
    pub fn value(self) -> f64 {
        self.0
    }
}

/// Parameters of the recognition stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecognitionConfig {
    /// p_min of Eq. 19: P = p_min means "not this entity".
    pub p_min: f64,
    /// IoU above which overlapping detections of one label are suppressed.
    pub nms_iou: f64,
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        Self {
            p_min: DEFAULT_P_MIN,
            nms_iou: DEFAULT_NMS_IOU,
        }
    }
}

/// Eq. 18: possibility that `f` belongs to the entity according to node i.
pub fn node_possibility(node: &Node, f: &FeatureVector) -> Possibility {
    Possibility(node_log_possibility(node, f).exp())
}

/// The exponent of Eq. 18, `-|F - c|^2 / (2 sigma^2)`: it ranks nodes even where the possibility
/// itself underflows to 0 (far vectors, narrow nodes).
pub fn node_log_possibility(node: &Node, f: &FeatureVector) -> f64 {
    -node.centre.distance_sq(f) / (2.0 * node.sigma * node.sigma)
}

/// The label whose best node gives `f` the highest possibility, however low (the decision "even
/// below p_min"), ranked by [`node_log_possibility`] so that underflow cannot hide the winner.
pub fn best_label<'a>(cognizers: &'a [Cognizer], f: &FeatureVector) -> Option<&'a str> {
    cognizers
        .iter()
        .flat_map(|c| {
            c.nodes
                .iter()
                .map(move |n| (c.label.as_str(), node_log_possibility(n, f)))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(label, _)| label)
}

/// Eq. 19: P = max(p_min, max_i p_i). (The paper calls it Soft-Max; it is a floored max, note 3.)
pub fn cognizer_possibility(cognizer: &Cognizer, f: &FeatureVector, p_min: f64) -> Possibility {
    let best = cognizer
        .nodes
        .iter()
        .map(|n| node_possibility(n, f).0)
        .fold(0.0, f64::max);
    Possibility(best.max(p_min))
}

/// The answer for one feature vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recognition {
    /// The label with the highest P, or `None` ("unknown") when no P exceeds p_min.
    pub label: Option<String>,
    pub possibility: Possibility,
    /// P per label.
    pub scores: BTreeMap<String, Possibility>,
}

/// Recognises one feature vector against every cognizer; the highest P wins.
pub fn recognize(cognizers: &[Cognizer], f: &FeatureVector, config: &RecognitionConfig) -> Recognition {
    let mut scores = BTreeMap::new();
    let mut best: Option<(&str, Possibility)> = None;
    for c in cognizers {
        let p = cognizer_possibility(c, f, config.p_min);
        scores.insert(c.label.clone(), p);
        if best.is_none_or(|(_, bp)| p.0 > bp.0) {
            best = Some((&c.label, p));
        }
    }
    match best {
        Some((label, p)) if p.0 > config.p_min => Recognition {
            label: Some(label.to_string()),
            possibility: p,
            scores,
        },
        _ => Recognition {
            label: None,
            possibility: Possibility(config.p_min),
            scores,
        },
    }
}

/// A recognised sample of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub label: String,
    pub possibility: Possibility,
    pub sample: Sample,
}

/// Scene recognition: top-down sampling up to `sampling.max_k`, keeping every sample whose best P
/// exceeds p_min; then, per label, of two samples with IoU above `nms_iou` the higher P is kept.
/// Detections come sorted by decreasing P.
pub fn detect(
    img: &ColorImage,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
) -> Result<Vec<Detection>> {
    let samples = top_down(img.width(), img.height(), sampling);
    // Cognizers learnt with different feature configurations each need their own vectors.
    let mut configs: Vec<FeatureConfig> = Vec::new();
    for c in cognizers {
        if !configs.contains(&c.features) {
            configs.push(c.features);
        }
    }
    let mut found = Vec::new();
    for fc in configs {
        let group: Vec<Cognizer> = cognizers.iter().filter(|c| c.features == fc).cloned().collect();
        let hits: Result<Vec<Option<Detection>>> = samples
            .par_iter()
            .map(|s| {
                let f = extract_sample(img, s.rect, &fc)?;
                let r = recognize(&group, &f, config);
                Ok(r.label.map(|label| Detection {
                    label,
                    possibility: r.possibility,
                    sample: *s,
                }))
            })
            .collect();
        found.extend(hits?.into_iter().flatten());
    }
    Ok(suppress_overlaps(found, config.nms_iou))
}

/// Per label, greedy non-maximum suppression by IoU (note 8).
pub fn suppress_overlaps(mut dets: Vec<Detection>, iou: f64) -> Vec<Detection> {
    dets.sort_by(|a, b| {
        b.possibility
            .0
            .total_cmp(&a.possibility.0)
            .then(a.sample.k.cmp(&b.sample.k))
    });
    let mut kept: Vec<Detection> = Vec::new();
    for d in dets {
        let overlaps = kept
            .iter()
            .any(|k| k.label == d.label && k.sample.rect.iou(&d.sample.rect) > iou);
        if !overlaps {
            kept.push(d);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cognition::CognitionConfig;

    fn fv(v: &[f64]) -> FeatureVector {
        FeatureVector::new(v.to_vec()).unwrap()
    }

    fn cognizer(label: &str, sessions: &[&[&[f64]]]) -> Cognizer {
        let mut c = Cognizer::new(label, FeatureConfig::default());
        for s in sessions {
            let v: Vec<FeatureVector> = s.iter().map(|x| fv(x)).collect();
            c.learn_session(&v, &CognitionConfig::default()).unwrap();
        }
        c
    }

    #[test]
    fn eq18_on_hand_computed_values() {
        // centre (1, 0), sigma 1; F = (2, 0): p = exp(-1/2).
        let c = cognizer("a", &[&[&[0.0, 0.0], &[2.0, 0.0]]]);
        let p = node_possibility(&c.nodes[0], &fv(&[2.0, 0.0]));
        assert!((p.0 - (-0.5f64).exp()).abs() < 1e-12);
        // F = (1, 2): d^2 = 4, p = exp(-2).
        let p = node_possibility(&c.nodes[0], &fv(&[1.0, 2.0]));
        assert!((p.0 - (-2.0f64).exp()).abs() < 1e-12);
        // At the centre p = 1.
        assert_eq!(node_possibility(&c.nodes[0], &fv(&[1.0, 0.0])).0, 1.0);
    }

    #[test]
    fn eq19_is_a_floored_max_over_nodes() {
        let c = cognizer("a", &[&[&[0.0, 0.0], &[2.0, 0.0]], &[&[10.0, 0.0], &[14.0, 0.0]]]);
        // Second node: centre 12, sigma 2. F = 13: p2 = exp(-1/8), p1 = exp(-144/2).
        let p = cognizer_possibility(&c, &fv(&[13.0, 0.0]), 0.5);
        assert!((p.0 - (-0.125f64).exp()).abs() < 1e-12);
        // Far from both: the floor.
        assert_eq!(cognizer_possibility(&c, &fv(&[100.0, 0.0]), 0.5).0, 0.5);
    }

    #[test]
    fn best_label_survives_underflow() {
        let a = cognizer("a", &[&[&[0.0, 0.0], &[0.002, 0.0]]]);
        let b = cognizer("b", &[&[&[10.0, 0.0], &[10.002, 0.0]]]);
        let far = fv(&[7.0, 0.0]);
        let cs = [a, b];
        assert_eq!(cognizer_possibility(&cs[0], &far, 0.0).0, 0.0, "underflows");
        assert_eq!(best_label(&cs, &far), Some("b"));
    }

    #[test]
    fn highest_p_wins_and_unknown_below_p_min() {
        let a = cognizer("a", &[&[&[0.0, 0.0], &[2.0, 0.0]]]);
        let b = cognizer("b", &[&[&[10.0, 0.0], &[12.0, 0.0]]]);
        let cfg = RecognitionConfig::default();
        let r = recognize(&[a.clone(), b.clone()], &fv(&[10.5, 0.0]), &cfg);
        assert_eq!(r.label.as_deref(), Some("b"));
        assert_eq!(r.scores.len(), 2);
        let r = recognize(&[a, b], &fv(&[50.0, 50.0]), &cfg);
        assert_eq!(r.label, None);
    }

    #[test]
    fn overlaps_of_one_label_are_suppressed() {
        use crate::sampling::{Cell, Grid};
        use crate::Rect;
        let mk = |label: &str, p: f64, rect: Rect| Detection {
            label: label.into(),
            possibility: Possibility(p),
            sample: Sample {
                k: 1,
                grid: Grid { dv: 1, dh: 1 },
                cell: Cell { row: 0, col: 0 },
                rect,
            },
        };
        let dets = vec![
            mk("a", 0.7, Rect::new(0, 0, 10, 10)),
            mk("a", 0.9, Rect::new(1, 0, 10, 10)),
            mk("b", 0.6, Rect::new(0, 0, 10, 10)),
            mk("a", 0.8, Rect::new(50, 50, 10, 10)),
        ];
        let kept = suppress_overlaps(dets, 0.5);
        let ps: Vec<f64> = kept.iter().map(|d| d.possibility.0).collect();
        assert_eq!(ps, vec![0.9, 0.8, 0.6]);
    }
}
