//! The possibility function (Eq. 18-19) and the RCE network's three answers for one feature
//! vector: the functions, and a [`Recognizer`] prepared once for many vectors.

use super::{calibration, RecognitionConfig};
use crate::cognition::{Cognizer, Node};
use crate::features::{squared_distance, squared_distance_within, FeatureVector};
use crate::image::ColorImage;
use crate::Result;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A degree of belief in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize, Default)]
#[serde(transparent)]
pub struct Possibility(pub f64);

impl Possibility {
    pub fn value(self) -> f64 {
        self.0
    }
}

/// The three answers of an RCE network (NeuroMem's RBF + KNN): where a vector lies among the
/// learnt fields. A vector is inside a node's field when the node's possibility (Eq. 18)
/// exceeds p_min.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Inside the fields of one label only, one of them not degenerated.
    Identified,
    /// Inside the fields of several labels, or of degenerated nodes only: the nearest node's
    /// label is the best guess.
    Uncertain,
    /// Outside every field.
    Unknown,
}

impl Status {
    pub const fn name(self) -> &'static str {
        match self {
            Status::Identified => "identified",
            Status::Uncertain => "uncertain",
            Status::Unknown => "unknown",
        }
    }
}

/// How a [`Recognition`]'s label is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Decision {
    /// Eq. 19: the label with the highest possibility, when it exceeds p_min (the paper).
    #[default]
    HighestPossibility,
    /// The RCE network's answer ([`Status`]): an identified vector's label; for an uncertain one
    /// the label of the nearest node (Euclidean), what a user who must decide takes; none when
    /// unknown.
    Nearest,
}
/// A node is skipped once its partial distance is this much (relative) beyond the distance at
/// which its possibility falls to p_min: far enough that rounding in `exp` cannot lift a skipped
/// node back to p_min.
const SKIP_MARGIN: f64 = 1e-9;

/// Eq. 18: possibility that `f` belongs to the entity according to node i.
pub fn node_possibility(node: &Node, f: &FeatureVector) -> Possibility {
    Possibility(node_log_possibility(node, f).exp())
}

/// The exponent of Eq. 18, `-|F - c|^2 / (2 sigma^2)`: it ranks nodes even where the possibility
/// itself underflows to 0 (far vectors, narrow nodes).
pub fn node_log_possibility(node: &Node, f: &FeatureVector) -> f64 {
    log_possibility(node.centre.distance_sq(f), node.sigma)
}

/// The exponent of Eq. 18 from the squared distance.
#[inline]
fn log_possibility(distance_sq: f64, sigma: f64) -> f64 {
    -distance_sq / (2.0 * sigma * sigma)
}

/// `2 ln(1 / p_min) (1 + SKIP_MARGIN)`: a node of spread sigma gives less than p_min beyond the
/// squared distance `sigma^2` times this (Eq. 18 solved for |F - c|^2); infinite when p_min is 0.
fn skip_factor(p_min: f64) -> f64 {
    if p_min > 0.0 {
        2.0 * (-p_min.ln()).max(0.0) * (1.0 + SKIP_MARGIN)
    } else {
        f64::INFINITY
    }
}

/// The highest exponent of Eq. 18 among nodes `(centre, sigma)` that give `f` at least p_min
/// (`skip` from [`skip_factor`]), or `None` when none does. Nodes below p_min cannot change Eq. 19's
/// floored max, so each one is dropped as soon as its partial distance shows it
/// ([`squared_distance_within`]).
fn best_log_possibility<'n>(nodes: impl Iterator<Item = (&'n [f64], f64)>, f: &[f64], skip: f64) -> Option<f64> {
    nodes
        .filter_map(|(centre, sigma)| {
            squared_distance_within(centre, f, skip * sigma * sigma).map(|d2| log_possibility(d2, sigma))
        })
        .max_by(f64::total_cmp)
}

/// Relative slack of the norm bound in [`Recognizer`]: some 1e6 times the rounding of a norm.
const NORM_SLACK: f64 = 1e-10;

/// Euclidean norm.
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Eq. 19 from the best exponent: exp is monotone, so one exp of the best node equals the max of
/// every node's exp.
fn floored(best: Option<f64>, p_min: f64) -> Possibility {
    Possibility(best.map_or(0.0, f64::exp).max(p_min))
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
    let nodes = cognizer.nodes.iter().map(|n| (n.centre.as_slice(), n.sigma));
    floored(best_log_possibility(nodes, f.as_slice(), skip_factor(p_min)), p_min)
}

/// The answer for one feature vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recognition {
    /// The decided label ([`Decision`]), or `None` ("unknown") when no P exceeds p_min.
    pub label: Option<String>,
    /// P of `label` (Eq. 19), p_min when there is none.
    pub possibility: Possibility,
    /// P per label.
    pub scores: BTreeMap<String, Possibility>,
    /// Identified, uncertain or unknown.
    pub status: Status,
    /// The label of the nearest node (Euclidean), whatever the status: the forced choice.
    /// `None` without nodes.
    pub nearest: Option<String>,
    /// The probability that `nearest` is right, from the knowledge's own leave-one-out
    /// ([`calibration`]); `None` without a calibration (fewer than two labels).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
}

/// Where a vector lies among the nodes, from every node's `(cognizer, squared distance, sigma,
/// degenerated)`: the [`Status`] and the nearest node's cognizer.
fn locate_among(nodes: impl Iterator<Item = (usize, f64, f64, bool)>, p_min: f64) -> (Status, Option<usize>) {
    let mut nearest: Option<(usize, f64)> = None;
    // The first cognizer seen inside a field, and whether a second one was.
    let (mut inside, mut several, mut strong) = (None::<usize>, false, false);
    for (c, d2, sigma, degenerated) in nodes {
        if nearest.is_none_or(|(_, best)| d2 < best) {
            nearest = Some((c, d2));
        }
        // The very test of Eq. 19's floored max (`P > p_min`).
        if log_possibility(d2, sigma).exp() > p_min {
            match inside {
                None => inside = Some(c),
                Some(i) if i != c => several = true,
                Some(_) => {}
            }
            strong |= !degenerated;
        }
    }
    let status = match inside {
        None => Status::Unknown,
        Some(_) if several || !strong => Status::Uncertain,
        Some(_) => Status::Identified,
    };
    (status, nearest.map(|(c, _)| c))
}

/// The winner of Eq. 19 over `scores` (one P per cognizer): the first highest P, if it exceeds p_min.
fn winner(scores: impl Iterator<Item = Possibility>, p_min: f64) -> Option<(usize, Possibility)> {
    let mut best: Option<(usize, Possibility)> = None;
    for (i, p) in scores.enumerate() {
        if best.is_none_or(|(_, bp)| p.0 > bp.0) {
            best = Some((i, p));
        }
    }
    best.filter(|(_, p)| p.0 > p_min)
}

/// The [`Recognition`] from one P per cognizer and the vector's place among the nodes
/// ([`locate_among`]).
fn recognition_of(
    cognizers: &[Cognizer],
    scores: &[Possibility],
    (status, nearest): (Status, Option<usize>),
    config: &RecognitionConfig,
) -> Recognition {
    let chosen = match config.decision {
        Decision::HighestPossibility => winner(scores.iter().copied(), config.p_min).map(|(i, _)| i),
        Decision::Nearest => match status {
            Status::Identified => winner(scores.iter().copied(), config.p_min).map(|(i, _)| i),
            Status::Uncertain => nearest,
            Status::Unknown => None,
        },
    };
    Recognition {
        label: chosen.map(|i| cognizers[i].label.clone()),
        possibility: chosen.map_or(Possibility(config.p_min), |i| scores[i]),
        scores: cognizers
            .iter()
            .map(|c| c.label.clone())
            .zip(scores.iter().copied())
            .collect(),
        status,
        nearest: nearest.map(|i| cognizers[i].label.clone()),
        confidence: None,
    }
}

/// Recognises one feature vector against every cognizer, as `config.decision` says.
pub fn recognize(cognizers: &[Cognizer], f: &FeatureVector, config: &RecognitionConfig) -> Recognition {
    let scores: Vec<Possibility> = cognizers
        .iter()
        .map(|c| cognizer_possibility(c, f, config.p_min))
        .collect();
    let nodes = cognizers.iter().enumerate().flat_map(|(i, c)| {
        c.nodes
            .iter()
            .map(move |n| (i, n.centre.distance_sq(f), n.sigma, n.degenerated))
    });
    let place = locate_among(nodes, config.p_min);
    recognition_of(cognizers, &scores, place, config)
}

/// The whole image taken as one sample (section 9 without sampling; `recognize --whole`): its
/// feature vector in the cognizers' configuration, then Eq. 18-19, and the confidence of the
/// nearest label when a `calibration` ([`calibration::Calibration::fit`] on the same cognizers)
/// is given. Every cognizer must share one feature configuration, so that P compares across
/// labels; none gives `InvalidParameter`.
pub fn recognize_whole(
    img: &ColorImage,
    cognizers: &[Cognizer],
    config: &RecognitionConfig,
    calibration: Option<&calibration::Calibration>,
) -> Result<Recognition> {
    let first = cognizers.first().ok_or_else(|| crate::Error::InvalidParameter {
        name: "cognizers",
        reason: "no entity is learnt: there is nothing to recognise".into(),
    })?;
    let fc = first.features;
    for c in cognizers {
        c.check_config(&fc)?;
    }
    let f = crate::features::extract(img, &fc)?;
    let mut r = recognize(cognizers, &f, config);
    if let Some(cal) = calibration {
        r.confidence = cal.confidence_of(cognizers, &f);
    }
    Ok(r)
}

/// Recognition against a fixed set of cognizers, prepared once for many feature vectors (a
/// scene's samples, a video's frames): every node's centre in one row-major matrix, with its
/// spread and the distance at which it falls below p_min. It gives the same P as [`recognize`].
#[derive(Debug, Clone)]
pub struct Recognizer<'a> {
    cognizers: &'a [Cognizer],
    config: RecognitionConfig,
    p_min: f64,
    skip: f64,
    dim: usize,
    centres: Vec<f64>,
    /// Each centre's norm, for the bound that passes over far nodes.
    norms: Vec<f64>,
    sigmas: Vec<f64>,
    degenerated: Vec<bool>,
    /// The nodes of cognizer i are `nodes[i]` (rows of `centres`).
    nodes: Vec<std::ops::Range<usize>>,
}

impl<'a> Recognizer<'a> {
    /// Packs the nodes; every node must have one length (one feature configuration).
    pub fn new(cognizers: &'a [Cognizer], config: &RecognitionConfig) -> Result<Self> {
        let dim = cognizers
            .iter()
            .flat_map(|c| &c.nodes)
            .next()
            .map_or(0, |n| n.centre.len());
        let (mut centres, mut norms, mut sigmas, mut degenerated) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut nodes = Vec::with_capacity(cognizers.len());
        for c in cognizers {
            let first = sigmas.len();
            for n in &c.nodes {
                n.centre.check_len(dim)?;
                centres.extend_from_slice(n.centre.as_slice());
                norms.push(norm(n.centre.as_slice()));
                sigmas.push(n.sigma);
                degenerated.push(n.degenerated);
            }
            nodes.push(first..sigmas.len());
        }
        Ok(Self {
            cognizers,
            config: *config,
            p_min: config.p_min,
            skip: skip_factor(config.p_min),
            dim,
            centres,
            norms,
            sigmas,
            degenerated,
            nodes,
        })
    }

    /// Eq. 19 for cognizer `i`, given `|f|`. A node is passed over without reading its centre when
    /// `(|f| - |c|)^2`, a lower bound of `|f - c|^2` (triangle inequality), already shows it below
    /// p_min; the bound is loosened by [`NORM_SLACK`] so that rounding cannot pass over a node
    /// the full distance would keep.
    fn possibility_of(&self, i: usize, f: &[f64], f_norm: f64) -> Possibility {
        let dim = self.dim;
        let nodes = self.nodes[i]
            .clone()
            .filter(|&r| {
                let (norm, sigma) = (self.norms[r], self.sigmas[r]);
                let gap = (f_norm - norm).abs() - NORM_SLACK * (f_norm + norm);
                gap <= 0.0 || gap * gap <= self.skip * sigma * sigma
            })
            .map(|r| (&self.centres[r * dim..(r + 1) * dim], self.sigmas[r]));
        floored(best_log_possibility(nodes, f, self.skip), self.p_min)
    }

    /// Every cognizer's P (Eq. 19).
    fn possibilities<'s>(&'s self, f: &'s FeatureVector) -> impl Iterator<Item = Possibility> + 's {
        let f_norm = norm(f.as_slice());
        (0..self.cognizers.len()).map(move |i| self.possibility_of(i, f.as_slice(), f_norm))
    }

    /// Errors unless `f` has the nodes' length (any length while there are no nodes).
    fn check(&self, f: &FeatureVector) -> Result<()> {
        if self.sigmas.is_empty() {
            return Ok(());
        }
        f.check_len(self.dim)
    }

    /// The most possible cognizer (its index) and its P, when P exceeds p_min; the decision of
    /// [`recognize`] without the table of every P.
    pub fn best(&self, f: &FeatureVector) -> Result<Option<(usize, Possibility)>> {
        self.check(f)?;
        Ok(winner(self.possibilities(f), self.p_min))
    }

    /// The cognizer whose nearest node gives `f` the highest exponent of Eq. 18, and that exponent,
    /// however low (no node is skipped): it ranks windows even below p_min, as a scan's
    /// refinement needs. `None` without nodes.
    pub fn best_exponent(&self, f: &FeatureVector) -> Result<Option<(usize, f64)>> {
        self.check(f)?;
        let dim = self.dim;
        let mut best: Option<(usize, f64)> = None;
        for (i, range) in self.nodes.iter().enumerate() {
            for r in range.clone() {
                let d2 = squared_distance(&self.centres[r * dim..(r + 1) * dim], f.as_slice());
                let e = log_possibility(d2, self.sigmas[r]);
                if best.is_none_or(|(_, b)| e > b) {
                    best = Some((i, e));
                }
            }
        }
        Ok(best)
    }

    /// The cognizers, in the order their indices refer to.
    pub fn cognizers(&self) -> &'a [Cognizer] {
        self.cognizers
    }

    /// The logarithm of the mean of Eq. 18 over every node of cognizer `i`: how well `f` matches
    /// all of that entity's taught samples, not only the nearest (a kernel density of the
    /// samples, each node's field its kernel). Where the nearest node's possibility is flat (a
    /// window shifted onto a made sample matches that sample as well as the original matches
    /// itself), this still peaks where the samples agree. `None` for a cognizer without nodes or
    /// an index past the last.
    pub fn log_mean_possibility(&self, i: usize, f: &FeatureVector) -> Result<Option<f64>> {
        self.check(f)?;
        let Some(range) = self.nodes.get(i).filter(|r| !r.is_empty()) else {
            return Ok(None);
        };
        let dim = self.dim;
        let exponents: Vec<f64> = range
            .clone()
            .map(|r| {
                log_possibility(
                    squared_distance(&self.centres[r * dim..(r + 1) * dim], f.as_slice()),
                    self.sigmas[r],
                )
            })
            .collect();
        // Log-sum-exp about the largest: far nodes underflow without losing the near ones.
        let top = exponents.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = exponents.iter().map(|e| (e - top).exp()).sum();
        Ok(Some(top + (sum / exponents.len() as f64).ln()))
    }

    /// [`recognize`] with the prepared nodes.
    pub fn recognize(&self, f: &FeatureVector) -> Result<Recognition> {
        self.check(f)?;
        let scores: Vec<Possibility> = self.possibilities(f).collect();
        let dim = self.dim;
        let nodes = self.nodes.iter().enumerate().flat_map(|(i, range)| {
            range.clone().map(move |r| {
                let d2 = squared_distance(&self.centres[r * dim..(r + 1) * dim], f.as_slice());
                (i, d2, self.sigmas[r], self.degenerated[r])
            })
        });
        let place = locate_among(nodes, self.p_min);
        Ok(recognition_of(self.cognizers, &scores, place, &self.config))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cognition::{CognitionConfig, P_HALF_SIGMAS};
    use crate::features::FeatureConfig;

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
    fn the_log_mean_possibility_averages_eq18_over_the_nodes_and_survives_underflow() {
        // Nodes: centre 1, sigma 1 and centre 12, sigma 2. F = 13: exp(-72) and exp(-1/8).
        let c = cognizer("a", &[&[&[0.0, 0.0], &[2.0, 0.0]], &[&[10.0, 0.0], &[14.0, 0.0]]]);
        let cs = [c];
        let r = Recognizer::new(&cs, &RecognitionConfig::default()).unwrap();
        let v = r.log_mean_possibility(0, &fv(&[13.0, 0.0])).unwrap().unwrap();
        let want = (((-72.0f64).exp() + (-0.125f64).exp()) / 2.0).ln();
        assert!((v - want).abs() < 1e-12, "{v} {want}");
        // Far from both, where every exp underflows: still finite, and ranked by distance.
        let (far, farther) = (
            r.log_mean_possibility(0, &fv(&[1e4, 0.0])).unwrap().unwrap(),
            r.log_mean_possibility(0, &fv(&[2e4, 0.0])).unwrap().unwrap(),
        );
        assert!(far.is_finite() && farther < far, "{far} {farther}");
        assert_eq!(r.log_mean_possibility(1, &fv(&[13.0, 0.0])).unwrap(), None);
        assert!(r.log_mean_possibility(0, &fv(&[13.0])).is_err());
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

    /// One node per label: (label, centre, sigma, degenerated).
    fn single_nodes(nodes: &[(&str, [f64; 2], f64, bool)]) -> Vec<Cognizer> {
        nodes
            .iter()
            .map(|(label, centre, sigma, degenerated)| {
                let mut c = Cognizer::new(*label, FeatureConfig::default());
                c.nodes.push(Node {
                    centre: fv(centre),
                    sigma: *sigma,
                    samples: 1,
                    cosine_spread: 0.0,
                    degenerated: *degenerated,
                });
                c
            })
            .collect()
    }

    #[test]
    fn three_answers_identified_uncertain_unknown() {
        let eq19 = RecognitionConfig::default();
        let nearest = RecognitionConfig {
            decision: Decision::Nearest,
            ..eq19
        };
        let both = |cs: &[Cognizer], f: &[f64]| {
            let f = fv(f);
            let (a, b) = (recognize(cs, &f, &eq19), recognize(cs, &f, &nearest));
            for cfg in [eq19, nearest] {
                let prepared = Recognizer::new(cs, &cfg).unwrap().recognize(&f).unwrap();
                assert_eq!(prepared, recognize(cs, &f, &cfg));
            }
            (a, b)
        };
        // Apart: inside a's field only.
        let apart = single_nodes(&[("a", [0.0, 0.0], 1.0, false), ("b", [10.0, 0.0], 1.0, false)]);
        let (r, n) = both(&apart, &[0.5, 0.0]);
        assert_eq!(
            (r.status, r.label.as_deref(), r.nearest.as_deref()),
            (Status::Identified, Some("a"), Some("a"))
        );
        assert_eq!(n, r);
        let (r, n) = both(&apart, &[50.0, 50.0]);
        assert_eq!(
            (r.status, r.label.as_deref(), r.nearest.as_deref()),
            (Status::Unknown, None, Some("b"))
        );
        assert_eq!(n.label, None);
        // b's wide field covers a's: P_b = exp(-9.5^2 / 800) = 0.893 > P_a = exp(-1/8) = 0.882.
        let wide = single_nodes(&[("a", [0.0, 0.0], 1.0, false), ("b", [10.0, 0.0], 20.0, false)]);
        let (r, n) = both(&wide, &[0.5, 0.0]);
        assert_eq!(r.status, Status::Uncertain);
        assert_eq!(r.label.as_deref(), Some("b"), "Eq. 19: the highest P");
        assert_eq!(n.label.as_deref(), Some("a"), "the nearest node");
        assert!((n.possibility.0 - (-0.125f64).exp()).abs() < 1e-12);
        // Inside a degenerated field only: uncertain, the nearest label.
        let thin = single_nodes(&[("a", [0.0, 0.0], 1.0, true), ("b", [10.0, 0.0], 1.0, false)]);
        let (r, n) = both(&thin, &[0.5, 0.0]);
        assert_eq!((r.status, n.label.as_deref()), (Status::Uncertain, Some("a")));
        let json = serde_json::to_value(&n).unwrap();
        assert_eq!(json["status"], "uncertain");
        assert_eq!(json["label"], "a");
    }

    #[test]
    fn the_prepared_recognizer_gives_the_same_p_as_recognize() {
        use proptest::prelude::*;
        let centre = || proptest::collection::vec(-5.0f64..5.0, 20);
        let entity = proptest::collection::vec((centre(), 0.05f64..3.0, proptest::bool::ANY), 1..6);
        let mut runner = proptest::test_runner::TestRunner::default();
        runner
            .run(
                &(
                    proptest::collection::vec(entity, 1..8),
                    centre(),
                    0.0f64..0.9,
                    proptest::bool::ANY,
                ),
                |(entities, f, p_min, by_nearest)| {
                    let cognizers: Vec<Cognizer> = entities
                        .iter()
                        .enumerate()
                        .map(|(i, nodes)| {
                            let mut c = Cognizer::new(format!("e{i}"), FeatureConfig::default());
                            c.nodes = nodes
                                .iter()
                                .map(|(centre, sigma, degenerated)| Node {
                                    centre: fv(centre),
                                    sigma: *sigma,
                                    samples: 1,
                                    cosine_spread: 0.0,
                                    degenerated: *degenerated,
                                })
                                .collect();
                            c
                        })
                        .collect();
                    let f = fv(&f);
                    let config = RecognitionConfig {
                        p_min,
                        decision: if by_nearest {
                            Decision::Nearest
                        } else {
                            Decision::HighestPossibility
                        },
                        ..RecognitionConfig::default()
                    };
                    // Eq. 18-19 node by node, with no skipping.
                    let plain: Vec<f64> = cognizers
                        .iter()
                        .map(|c| c.nodes.iter().map(|n| node_possibility(n, &f).0).fold(p_min, f64::max))
                        .collect();
                    let r = recognize(&cognizers, &f, &config);
                    let prepared = Recognizer::new(&cognizers, &config).unwrap();
                    prop_assert_eq!(&prepared.recognize(&f).unwrap(), &r);
                    for (c, p) in cognizers.iter().zip(&plain) {
                        prop_assert_eq!(r.scores[&c.label].0, *p);
                    }
                    let best = prepared.best(&f).unwrap();
                    let best_label = best.map(|(i, _)| cognizers[i].label.clone());
                    // Unknown exactly when Eq. 19 finds no label.
                    prop_assert_eq!(r.status == Status::Unknown, best.is_none());
                    if !by_nearest || r.status == Status::Identified {
                        prop_assert_eq!(best_label, r.label.clone());
                        if let Some((_, p)) = best {
                            prop_assert_eq!(p, r.possibility);
                        }
                    } else if r.status == Status::Uncertain {
                        prop_assert_eq!(&r.label, &r.nearest);
                    }
                    Ok(())
                },
            )
            .unwrap();
    }

    #[test]
    fn the_norm_bound_keeps_a_node_at_the_edge_of_its_field() {
        // f on the ray of the centre: |f - c| = |f| - |c|, the bound is tight.
        let node = Node {
            centre: fv(&[3.0, 4.0]),
            sigma: 1.0,
            samples: 1,
            cosine_spread: 0.0,
            degenerated: false,
        };
        let mut c = Cognizer::new("a", FeatureConfig::default());
        c.nodes.push(node.clone());
        let cs = [c];
        let config = RecognitionConfig::default();
        let r = Recognizer::new(&cs, &config).unwrap();
        for t in [P_HALF_SIGMAS - 1e-9, P_HALF_SIGMAS + 1e-9, 0.5, 3.0] {
            let f = fv(&[3.0 * (1.0 + t / 5.0), 4.0 * (1.0 + t / 5.0)]);
            let plain = node_possibility(&node, &f).0.max(config.p_min);
            assert_eq!(r.recognize(&f).unwrap().scores["a"].0, plain, "t = {t}");
            assert_eq!(r.best(&f).unwrap().is_some(), plain > config.p_min, "t = {t}");
        }
    }

    #[test]
    fn a_recognizer_refuses_nodes_or_vectors_of_another_length() {
        let a = cognizer("a", &[&[&[0.0, 0.0], &[2.0, 0.0]]]);
        let b = cognizer("b", &[&[&[1.0, 0.0, 3.0]]]);
        let config = RecognitionConfig::default();
        assert!(Recognizer::new(&[a.clone(), b], &config).is_err());
        let cs = [a];
        let r = Recognizer::new(&cs, &config).unwrap();
        assert!(r.best(&fv(&[1.0, 0.0, 0.0])).is_err());
        assert_eq!(r.best(&fv(&[1.0, 0.0])).unwrap().map(|(i, _)| i), Some(0));
        // Entities without nodes (every session forgotten) recognise nothing, of any length.
        let empty = [Cognizer::new("gone", FeatureConfig::default())];
        let r = Recognizer::new(&empty, &config).unwrap();
        assert_eq!(r.best(&fv(&[1.0, 0.0, 0.0])).unwrap(), None);
        assert_eq!(r.recognize(&fv(&[1.0])).unwrap().possibility, Possibility(config.p_min));
    }
}
