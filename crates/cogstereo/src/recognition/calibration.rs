//! A confidence that means what it says: the probability that the nearest label is right.
//!
//! Eq. 18's possibility says how deep a vector lies in a node's field, not how often the label
//! is right (docs/EVALUATION.md, "is the possibility calibrated?"). What tells a right label from a wrong one is how much nearer the nearest node is
//! than the nearest node of any other label. So each vector gets the margin
//! `z = ln(d_other^2 / d_nearest^2)`, and a logistic curve `1 / (1 + exp(-(a + b z)))` turns it
//! into a confidence (Platt 1999, with the targets and the Newton steps of Lin, Lin & Weng 2007).
//!
//! The curve is fitted on the knowledge itself, never on the test data: each node's centre is
//! recognised by the other nodes (leave-one-out), and whether its nearest other node has its
//! label is the outcome. It needs two labels, with one there is nothing to be wrong about, and
//! labels of more than one node: a node per session (the paper preset) has nothing left out.

use crate::cognition::Cognizer;
use crate::features::{squared_distance, FeatureVector};
use serde::{Deserialize, Serialize};

/// Nodes that take part in the fit, at most (an even, deterministic subset beyond): the
/// leave-one-out costs a distance from each to every node.
pub const MAX_CALIBRATION_NODES: usize = 500;
/// Fewest nodes to fit on.
pub const MIN_CALIBRATION_NODES: usize = 4;
/// Added to squared distances before their ratio: a vector on a node gives a finite margin.
const DISTANCE_EPS: f64 = 1e-12;
/// Newton steps at most, and the step size at which they stop.
const MAX_ITERATIONS: usize = 100;
const MIN_STEP: f64 = 1e-10;
/// Added to the Hessian's diagonal (Lin, Lin & Weng's sigma): keeps it invertible when the
/// margins are all alike.
const HESSIAN_RIDGE: f64 = 1e-12;

/// The logistic curve from the margin to the confidence, and what it was fitted on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub a: f64,
    pub b: f64,
    /// Nodes recognised by the others, and how many of them got another label.
    pub vectors: usize,
    pub errors: usize,
}

/// Where a vector lies: the nearest node's cognizer, and the margin over the nearest node of
/// another label (`None` when every node has one label).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margin {
    pub nearest: usize,
    pub z: Option<f64>,
}

/// The [`Margin`] of `f` among `cognizers`' nodes, leaving out the node `skip` (cognizer, node).
fn margin_of(cognizers: &[Cognizer], f: &[f64], skip: Option<(usize, usize)>) -> Option<Margin> {
    // The nearest node per label (cognizers of one label count as one).
    let mut best: Vec<(usize, f64)> = Vec::new();
    for (i, c) in cognizers.iter().enumerate() {
        for (j, n) in c.nodes.iter().enumerate() {
            if skip == Some((i, j)) || n.centre.len() != f.len() {
                continue;
            }
            let d2 = squared_distance(n.centre.as_slice(), f);
            match best.iter_mut().find(|(k, _)| cognizers[*k].label == c.label) {
                Some(entry) if d2 < entry.1 => *entry = (i, d2),
                Some(_) => {}
                None => best.push((i, d2)),
            }
        }
    }
    best.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (nearest, d_near) = *best.first()?;
    let z = best
        .get(1)
        .map(|&(_, d_other)| ((d_other + DISTANCE_EPS) / (d_near + DISTANCE_EPS)).ln());
    Some(Margin { nearest, z })
}

/// The margin of `f` among every node of `cognizers`.
pub fn margin(cognizers: &[Cognizer], f: &FeatureVector) -> Option<Margin> {
    margin_of(cognizers, f.as_slice(), None)
}

impl Calibration {
    /// Fits the curve by leave-one-out over the nodes; `None` with fewer than two labels or
    /// [`MIN_CALIBRATION_NODES`] nodes.
    pub fn fit(cognizers: &[Cognizer]) -> Option<Calibration> {
        let all: Vec<(usize, usize)> = cognizers
            .iter()
            .enumerate()
            .flat_map(|(i, c)| (0..c.nodes.len()).map(move |j| (i, j)))
            .collect();
        if all.len() < MIN_CALIBRATION_NODES {
            return None;
        }
        let stride = all.len().div_ceil(MAX_CALIBRATION_NODES);
        let mut outcomes = Vec::new();
        // Nodes per label: a node that is its label's only one leaves nothing of it to find.
        let count = |label: &str| -> usize {
            cognizers
                .iter()
                .filter(|c| c.label == label)
                .map(|c| c.nodes.len())
                .sum()
        };
        for &(i, j) in all.iter().step_by(stride) {
            if count(&cognizers[i].label) < 2 {
                continue;
            }
            let f = cognizers[i].nodes[j].centre.as_slice();
            let Some(Margin { nearest, z: Some(z) }) = margin_of(cognizers, f, Some((i, j))) else {
                continue;
            };
            outcomes.push((z, cognizers[nearest].label == cognizers[i].label));
        }
        if outcomes.len() < MIN_CALIBRATION_NODES {
            return None;
        }
        let (a, b) = platt(&outcomes);
        Some(Calibration {
            a,
            b,
            vectors: outcomes.len(),
            errors: outcomes.iter().filter(|(_, right)| !right).count(),
        })
    }

    /// The probability that the nearest label is right at margin `z`.
    pub fn confidence(&self, z: f64) -> f64 {
        sigmoid(self.a + self.b * z)
    }

    /// The confidence of `f`'s nearest label among `cognizers`; `None` when every node has one
    /// label.
    pub fn confidence_of(&self, cognizers: &[Cognizer], f: &FeatureVector) -> Option<f64> {
        margin(cognizers, f)?.z.map(|z| self.confidence(z))
    }
}

fn sigmoid(t: f64) -> f64 {
    if t >= 0.0 {
        1.0 / (1.0 + (-t).exp())
    } else {
        let e = t.exp();
        e / (1.0 + e)
    }
}

/// Platt's fit of `P(right | z) = sigmoid(a + b z)`: Newton's method with a backtracking line
/// search on the cross-entropy against the smoothed targets `(N+ + 1) / (N+ + 2)` and
/// `1 / (N- + 2)`, which keep the fit finite when every outcome is right.
fn platt(outcomes: &[(f64, bool)]) -> (f64, f64) {
    let pos = outcomes.iter().filter(|(_, r)| *r).count() as f64;
    let neg = outcomes.len() as f64 - pos;
    let (t_pos, t_neg) = ((pos + 1.0) / (pos + 2.0), 1.0 / (neg + 2.0));
    let target = |r: bool| if r { t_pos } else { t_neg };
    let loss = |a: f64, b: f64| -> f64 {
        outcomes
            .iter()
            .map(|&(z, r)| {
                let t = a + b * z;
                let t_i = target(r);
                // -[t_i ln p + (1 - t_i) ln(1 - p)] with p = sigmoid(t), written stably.
                (1.0 - t_i) * t + (-t.abs()).exp().ln_1p() + t.max(0.0) - t
            })
            .sum()
    };
    let (mut a, mut b) = ((t_pos / (1.0 - t_pos)).ln(), 0.0);
    let mut current = loss(a, b);
    for _ in 0..MAX_ITERATIONS {
        let (mut ga, mut gb, mut haa, mut hab, mut hbb) = (0.0, 0.0, HESSIAN_RIDGE, 0.0, HESSIAN_RIDGE);
        for &(z, r) in outcomes {
            let p = sigmoid(a + b * z);
            let d = p - target(r);
            ga += d;
            gb += d * z;
            let w = p * (1.0 - p);
            haa += w;
            hab += w * z;
            hbb += w * z * z;
        }
        let det = haa * hbb - hab * hab;
        if det <= 0.0 {
            break;
        }
        let da = -(hbb * ga - hab * gb) / det;
        let db = -(haa * gb - hab * ga) / det;
        let mut step = 1.0;
        let improved = loop {
            let (na, nb) = (a + step * da, b + step * db);
            let l = loss(na, nb);
            if l < current {
                break Some((na, nb, l));
            }
            step /= 2.0;
            if step < MIN_STEP {
                break None;
            }
        };
        let Some((na, nb, l)) = improved else { break };
        let moved = (na - a).abs() + (nb - b).abs();
        (a, b, current) = (na, nb, l);
        if moved < MIN_STEP {
            break;
        }
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cognition::Node;
    use crate::features::FeatureConfig;

    fn cognizer(label: &str, points: &[[f64; 2]]) -> Cognizer {
        let mut c = Cognizer::new(label, FeatureConfig::default());
        c.nodes = points
            .iter()
            .map(|p| Node {
                centre: FeatureVector(p.to_vec()),
                sigma: 1.0,
                samples: 1,
                cosine_spread: 0.0,
                degenerated: false,
            })
            .collect();
        c
    }

    #[test]
    fn margin_is_the_log_ratio_to_the_nearest_other_label() {
        let cs = [cognizer("a", &[[0.0, 0.0]]), cognizer("b", &[[3.0, 0.0]])];
        let m = margin(&cs, &FeatureVector(vec![1.0, 0.0])).unwrap();
        assert_eq!(m.nearest, 0);
        assert!((m.z.unwrap() - 4.0f64.ln()).abs() < 1e-9);
        // One label: no margin.
        let one = [cognizer("a", &[[0.0, 0.0], [1.0, 1.0]])];
        assert_eq!(margin(&one, &FeatureVector(vec![0.5, 0.5])).unwrap().z, None);
        assert!(Calibration::fit(&one).is_none());
    }

    #[test]
    fn platt_recovers_a_known_curve() {
        // Outcomes drawn (deterministically) from sigmoid(-1 + 2 z).
        let mut state = 7u64;
        let mut outcomes = Vec::new();
        for k in 0..4000 {
            let z = (k % 400) as f64 / 100.0;
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            outcomes.push((z, u < sigmoid(-1.0 + 2.0 * z)));
        }
        let (a, b) = platt(&outcomes);
        assert!((a + 1.0).abs() < 0.25 && (b - 2.0).abs() < 0.25, "{a} {b}");
    }

    #[test]
    fn all_right_stays_finite_and_confident() {
        let outcomes: Vec<(f64, bool)> = (0..50).map(|k| (1.0 + k as f64 / 10.0, true)).collect();
        let (a, b) = platt(&outcomes);
        assert!(a.is_finite() && b.is_finite());
        let c = Calibration {
            a,
            b,
            vectors: 50,
            errors: 0,
        };
        assert!(c.confidence(2.0) > 0.9 && c.confidence(2.0) < 1.0);
    }

    #[test]
    fn fitted_on_overlapping_labels_it_is_less_sure_near_the_border() {
        // Two interleaved clusters along x: wrong neighbours happen near x = 0.
        let a: Vec<[f64; 2]> = (0..20)
            .map(|k| [-2.0 + 0.21 * k as f64, (k % 3) as f64 * 0.1])
            .collect();
        let b: Vec<[f64; 2]> = (0..20)
            .map(|k| [-1.9 + 0.23 * k as f64 + 1.0, (k % 5) as f64 * 0.1])
            .collect();
        let cs = [cognizer("a", &a), cognizer("b", &b)];
        let cal = Calibration::fit(&cs).unwrap();
        assert_eq!(cal.vectors, 40);
        assert!(cal.errors > 0, "{cal:?}");
        assert!(cal.b > 0.0, "a larger margin is more confident: {cal:?}");
        assert!(cal.confidence(0.0) < cal.confidence(2.0));
    }
}
