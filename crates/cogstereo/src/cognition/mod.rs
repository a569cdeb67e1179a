//! Cognition with an RCE network (section 8, Eq. 15-17).
//!
//! One [`Cognizer`] per entity (label). Each training session of k_i >= 1 samples commits one
//! middle-layer [`Node`]: a hypersphere with centre F_{i,a} (Eq. 16) and spread sigma_i (Eq. 17),
//! radius 3 sigma_i. Learning is incremental: a new session adds a node and leaves the others
//! untouched.
//!
//! The default preset commits a node per sample with the classic RCE influence field (Reilly,
//! Cooper & Elbaum 1982): a node's field (where its possibility exceeds p_min = 0.5, radius
//! `P_HALF_SIGMAS * sigma`) starts at the maximum field and is bounded by the nearest node of
//! another label ([`resolve_conflicts`]), never below the minimum field; a node held at the
//! minimum is *degenerated* (NeuroMem's MINIF, MAXIF and degenerated flag). The maximum field is
//! relative to the session ([`DEFAULT_FIELD_SCALE`] times its sample spacing), not one constant
//! as in NeuroMem: with one learnt label and no counter-example nothing else bounds a field,
//! and the vectors' scale differs between descriptors.

/// Teaching from one box lives in [`crate::teaching::one_box`]; kept here for existing callers.
pub use crate::teaching::one_box;

use crate::features::{FeatureConfig, FeatureVector};
use crate::{Error, Extent, Result};
use serde::{Deserialize, Serialize};

/// The paper has no floor (note 5): this one only keeps Eq. 18 from dividing by zero when a session
/// has one sample or identical samples.
pub const PAPER_SIGMA_FLOOR: f64 = 1e-9;

/// Eq. 18 gives p = 0.5 at this many sigma: a vector is recognised inside `P_HALF_SIGMAS * sigma`.
pub const P_HALF_SIGMAS: f64 = 1.177_410_022_515_474_6; // sqrt(2 ln 2)
/// Per-sample nodes: sigma is this many times the session's RMS leave-one-out nearest-neighbour
/// distance, so that a new sample as far from its nearest node as the session's samples are from
/// their siblings gets p = exp(-1 / (2 * 1.05^2)) = 0.64, and one 1.24 times as far p = 0.5.
/// Measured on LFW faces (one class, 20 draws): 1.05 accepts 91.8% of held-out faces at 2.9% false
/// positives; 1.0 (10 draws) 89% at 1.9%, 1.2 98% at 12.9%.
pub const DEFAULT_FIELD_SCALE: f64 = 1.05;

/// Per-sample nodes: a sample counts as already recognised, and commits no node, when a node gives
/// it at least this possibility (a near duplicate). NeuroMem commits only samples below its
/// acceptance threshold; at p_min = 0.5 that kept 2-3 nodes of a ten-sample session and cost
/// 7 points of few-shot digit accuracy (81% against 88.6%, 6 draws), since a node's field is
/// sized for the session as a whole.
pub const DUPLICATE_P: f64 = 0.99;

/// The label of what labelled frames say is no entity: a cognizer of this label competes in the
/// decision as any other (a window it recognises best is not another label's), and its windows
/// are never reported. Counter-examples held as nodes of their own claim the windows around them
/// with their own fields; as bounds on the labels' fields ([`resolve_conflicts`]) they only
/// shrink the fields they lie in.
pub const BACKGROUND_LABEL: &str = "background";

/// Two taught sizes within this ratio on both sides count as one ([`Cognizer::add_extent`]).
pub const EXTENT_TOLERANCE: f64 = 1.25;

/// How a training session becomes nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NodeMode {
    /// The paper: one node per session, centre Eq. 16, sigma Eq. 17.
    #[default]
    PerSession,
    /// As in the RCE hardware that made it practical (NeuroMem, CuriePME): one node per sample,
    /// committed only when the cognizer does not already recognise the sample; sigma from the
    /// session's own spacing (see [`DEFAULT_FIELD_SCALE`]), shrunk where it overlaps another label
    /// ([`resolve_conflicts`]).
    PerSample,
}

/// Parameters of the cognition stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CognitionConfig {
    /// Lower bound on sigma_i (note 5); a node shrunk to it is "degenerated".
    pub sigma_floor: f64,
    #[serde(default)]
    pub mode: NodeMode,
    /// Per-sample nodes: sigma in units of the session's leave-one-out nearest-neighbour distance.
    #[serde(default = "default_field_scale")]
    pub field_scale: f64,
}

fn default_field_scale() -> f64 {
    DEFAULT_FIELD_SCALE
}

impl Default for CognitionConfig {
    fn default() -> Self {
        Self {
            sigma_floor: PAPER_SIGMA_FLOOR,
            mode: NodeMode::PerSession,
            field_scale: DEFAULT_FIELD_SCALE,
        }
    }
}

/// One middle-layer node: the outcome of one training session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Eq. 16: mean feature vector of the session.
    pub centre: FeatureVector,
    /// Eq. 17 (floored): RMS distance of the session's vectors to the centre.
    pub sigma: f64,
    /// k_i, the number of samples of the session.
    pub samples: usize,
    /// RMS cosine distance of the session's vectors to the centre: the session's own scale for
    /// Eq. 21's sigma0 ("self-determined during a training session", note 1).
    pub cosine_spread: f64,
    /// The node's field is the minimum field (NeuroMem's "degenerated" neuron): another label's
    /// node, or a counter-example, would have bounded it below. A vector inside degenerated
    /// fields only is `uncertain`, never `identified` ([`crate::recognition::Status`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub degenerated: bool,
}

impl Node {
    /// Eq. 16-17 on one session's feature vectors.
    pub fn from_session(label: &str, vectors: &[FeatureVector], config: &CognitionConfig) -> Result<Self> {
        let first = vectors.first().ok_or_else(|| Error::EmptySession(label.to_string()))?;
        let dim = first.len();
        for v in vectors {
            v.check_len(dim)?;
            if let Some(index) = v.0.iter().position(|x| !x.is_finite()) {
                return Err(Error::NonFiniteFeature { index });
            }
        }
        let k = vectors.len() as f64;
        let mut centre = vec![0.0; dim];
        for v in vectors {
            for (c, x) in centre.iter_mut().zip(&v.0) {
                *c += x / k;
            }
        }
        let centre = FeatureVector::new(centre)?;
        let var: f64 = vectors.iter().map(|v| v.distance_sq(&centre)).sum::<f64>() / k;
        let cos_var: f64 = vectors.iter().map(|v| (1.0 - v.cosine(&centre)).powi(2)).sum::<f64>() / k;
        let sigma = var.sqrt().max(config.sigma_floor);
        Ok(Self {
            centre,
            sigma,
            samples: vectors.len(),
            cosine_spread: cos_var.sqrt(),
            degenerated: sigma <= config.sigma_floor,
        })
    }

    /// One node per sample of a session (see [`NodeMode::PerSample`]); `existing` are the nodes the
    /// cognizer already has, which decide whether a sample is already recognised.
    pub fn per_sample(
        label: &str,
        vectors: &[FeatureVector],
        existing: &[Node],
        config: &CognitionConfig,
    ) -> Result<Vec<Self>> {
        // Validates the session (empty, lengths, NaN) exactly as the paper's path does.
        let session = Self::from_session(label, vectors, config)?;
        let nn: Vec<f64> = (0..vectors.len())
            .filter_map(|i| {
                (0..vectors.len())
                    .filter(|&j| j != i)
                    .map(|j| vectors[i].distance_sq(&vectors[j]))
                    .min_by(f64::total_cmp)
            })
            .collect();
        // A one-sample session has no sibling: the paper's spread (floored) is all there is.
        let sigma = if nn.is_empty() {
            session.sigma
        } else {
            (config.field_scale * (nn.iter().sum::<f64>() / nn.len() as f64).sqrt()).max(config.sigma_floor)
        };
        let mut nodes: Vec<Node> = Vec::new();
        for v in vectors {
            let recognised = existing
                .iter()
                .chain(&nodes)
                .any(|n| crate::recognition::node_possibility(n, v).0 >= DUPLICATE_P);
            if !recognised {
                nodes.push(Node {
                    centre: v.clone(),
                    sigma,
                    samples: 1,
                    cosine_spread: session.cosine_spread,
                    degenerated: sigma <= config.sigma_floor,
                });
            }
        }
        Ok(nodes)
    }

    /// Whether the node was shrunk to the floor (NeuroMem's "degenerated" neurons): it then
    /// recognises almost nothing but its own centre.
    pub fn is_degenerated(&self, config: &CognitionConfig) -> bool {
        self.degenerated || self.sigma <= config.sigma_floor
    }

    /// The hypersphere's radius, 3 sigma_i.
    pub fn radius(&self) -> f64 {
        3.0 * self.sigma
    }
}

/// The RCE network of one entity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cognizer {
    /// The entity's conceptual meaning L_n.
    pub label: String,
    /// How every node's vectors were computed; recognition must use the same.
    pub features: FeatureConfig,
    /// One node per training session, in the order learnt.
    pub nodes: Vec<Node>,
    /// The box sizes the entity was taught at (one per distinct sample crop): a scan looks for
    /// it around these sizes. Empty when unknown (whole images taught), then only the top-down
    /// samples see it.
    #[serde(default)]
    pub extents: Vec<Extent>,
}

impl Cognizer {
    pub fn new(label: impl Into<String>, features: FeatureConfig) -> Self {
        Self {
            label: label.into(),
            features,
            nodes: Vec::new(),
            extents: Vec::new(),
        }
    }

    /// Commits one node for a training session (Eq. 15-17). An empty session is an error and
    /// leaves the cognizer unchanged.
    pub fn learn_session(&mut self, vectors: &[FeatureVector], config: &CognitionConfig) -> Result<&Node> {
        if let Some(n) = self.nodes.first() {
            if let Some(v) = vectors.first() {
                v.check_len(n.centre.len())?;
            }
        }
        match config.mode {
            NodeMode::PerSession => {
                let node = Node::from_session(&self.label, vectors, config)?;
                self.nodes.push(node);
            }
            NodeMode::PerSample => {
                let nodes = Node::per_sample(&self.label, vectors, &self.nodes, config)?;
                self.nodes.extend(nodes);
            }
        }
        self.nodes.last().ok_or_else(|| Error::EmptySession(self.label.clone()))
    }

    /// Records that the entity was taught at `extent`, unless a size within [`EXTENT_TOLERANCE`]
    /// of it (both sides) is already known: a scan covers 0.5x to 2x each size, so near sizes
    /// would only repeat its windows.
    pub fn add_extent(&mut self, extent: Extent) {
        if extent.w > 0 && extent.h > 0 && !self.knows_extent(extent) {
            self.extents.push(extent);
        }
    }

    /// Whether the entity was taught at a size within [`EXTENT_TOLERANCE`] of `extent` on both
    /// sides.
    pub fn knows_extent(&self, extent: Extent) -> bool {
        let near = |a: usize, b: usize| {
            let (a, b) = (a as f64, b as f64);
            a.max(b) <= EXTENT_TOLERANCE * a.min(b)
        };
        self.extents.iter().any(|e| near(e.w, extent.w) && near(e.h, extent.h))
    }

    /// Errors unless `config` is the configuration this cognizer was learnt with.
    pub fn check_config(&self, config: &FeatureConfig) -> Result<()> {
        if &self.features != config {
            return Err(Error::IncompatibleConfig {
                expected: self.features.to_string(),
                found: config.to_string(),
            });
        }
        Ok(())
    }
}

/// Shrinks every node so that no vector of another label, nor any counter-example, lies inside
/// its recognition radius (`P_HALF_SIGMAS * sigma`): the classic RCE rule, a field bounded by the
/// nearest node of another label, with the floor as the minimum field; a node that the bound
/// would take below the floor is flagged [`Node::degenerated`]. Applied to the whole set of nodes at once, the result does not depend
/// on the order in which sessions were learnt. The paper's one-node-per-session nodes are left as
/// they are unless `config.mode` is per-sample.
pub fn resolve_conflicts(cognizers: &mut [Cognizer], counter_examples: &[Cognizer], config: &CognitionConfig) {
    if config.mode != NodeMode::PerSample {
        return;
    }
    // Every other label's centres and every counter-example, per label index.
    let others: Vec<Vec<FeatureVector>> = (0..cognizers.len())
        .map(|i| {
            let label = &cognizers[i].label;
            cognizers
                .iter()
                .filter(|c| &c.label != label)
                .flat_map(|c| c.nodes.iter().map(|n| n.centre.clone()))
                .chain(
                    counter_examples
                        .iter()
                        .filter(|c| &c.label == label)
                        .flat_map(|c| c.nodes.iter().map(|n| n.centre.clone())),
                )
                .collect()
        })
        .collect();
    for (c, foreign) in cognizers.iter_mut().zip(&others) {
        for n in &mut c.nodes {
            if let Some(d2) = foreign.iter().map(|f| f.distance_sq(&n.centre)).min_by(f64::total_cmp) {
                // Keep the foreign vector just outside p = 0.5.
                let limit = d2.sqrt() / P_HALF_SIGMAS;
                n.sigma = n.sigma.min(limit).max(config.sigma_floor);
                n.degenerated = n.sigma <= config.sigma_floor;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fv(v: &[f64]) -> FeatureVector {
        FeatureVector::new(v.to_vec()).unwrap()
    }

    #[test]
    fn session_node_is_mean_and_rms_distance() {
        let mut c = Cognizer::new("buoy", FeatureConfig::default());
        let node = c
            .learn_session(&[fv(&[0.0, 0.0]), fv(&[2.0, 0.0])], &CognitionConfig::default())
            .unwrap();
        assert_eq!(node.centre.0, vec![1.0, 0.0]);
        assert!((node.sigma - 1.0).abs() < 1e-12);
        assert_eq!(node.samples, 2);
    }

    #[test]
    fn empty_session_is_an_error_and_changes_nothing() {
        let mut c = Cognizer::new("buoy", FeatureConfig::default());
        let err = c.learn_session(&[], &CognitionConfig::default()).unwrap_err();
        assert!(err.to_string().contains("buoy"));
        assert!(c.nodes.is_empty());
    }

    #[test]
    fn learning_is_incremental() {
        let mut c = Cognizer::new("a", FeatureConfig::default());
        let cfg = CognitionConfig::default();
        c.learn_session(&[fv(&[1.0, 1.0])], &cfg).unwrap();
        let first = c.nodes[0].clone();
        c.learn_session(&[fv(&[5.0, 5.0]), fv(&[7.0, 5.0])], &cfg).unwrap();
        assert_eq!(c.nodes.len(), 2);
        assert_eq!(c.nodes[0], first);
        // A one-sample session has sigma 0, floored.
        assert_eq!(first.sigma, PAPER_SIGMA_FLOOR);
    }

    #[test]
    fn per_sample_nodes_skip_recognised_samples_and_shrink_on_conflict() {
        let cfg = CognitionConfig {
            mode: NodeMode::PerSample,
            ..CognitionConfig::default()
        };
        let mut a = Cognizer::new("a", FeatureConfig::default());
        // Squared sibling distances 1, 0, 0: sigma = 1.05 sqrt(1/3) = 0.61. The second sample gets
        // p = 0.26 from the first node and commits its own; the third duplicates it (p = 1).
        a.learn_session(&[fv(&[0.0, 0.0]), fv(&[1.0, 0.0]), fv(&[1.0, 0.0])], &cfg)
            .unwrap();
        assert_eq!(a.nodes.len(), 2, "the duplicate sample commits no node");
        assert!((a.nodes[0].sigma - DEFAULT_FIELD_SCALE * (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let mut b = Cognizer::new("b", FeatureConfig::default());
        b.learn_session(&[fv(&[0.5, 0.0])], &cfg).unwrap();
        let mut set = vec![a, b];
        resolve_conflicts(&mut set, &[], &cfg);
        // b's centre is 0.5 from a's node: a shrinks to 0.5 / 1.177, above the floor.
        assert!((set[0].nodes[0].sigma - 0.5 / P_HALF_SIGMAS).abs() < 1e-12);
        assert!(!set[0].nodes[0].degenerated);
        let p = crate::recognition::node_possibility(&set[0].nodes[0], &fv(&[0.5, 0.0]));
        assert!((p.0 - 0.5).abs() < 1e-9);
    }

    #[test]
    fn counter_examples_shrink_their_label() {
        let cfg = CognitionConfig {
            mode: NodeMode::PerSample,
            ..CognitionConfig::default()
        };
        let mut a = Cognizer::new("a", FeatureConfig::default());
        // Two sessions of one sample each: sigma falls back to the (floored) paper spread, and the
        // far sample is not recognised by the first node.
        let wide = CognitionConfig {
            sigma_floor: 2.0,
            ..cfg
        };
        a.learn_session(&[fv(&[0.0, 0.0])], &wide).unwrap();
        a.learn_session(&[fv(&[4.0, 0.0])], &wide).unwrap();
        assert_eq!(a.nodes.len(), 2);
        let mut not_a = Cognizer::new("a", FeatureConfig::default());
        not_a.learn_session(&[fv(&[0.0, 1.0])], &cfg).unwrap();
        let mut set = vec![a];
        resolve_conflicts(&mut set, &[not_a], &cfg);
        // The near node shrinks to 1 / 1.177 = 0.85, above the floor of the default config.
        assert!((set[0].nodes[0].sigma - 1.0 / P_HALF_SIGMAS).abs() < 1e-12);
        assert!(!set[0].nodes[0].degenerated);
        // The far node is 4.12 from the counter-example, outside its radius 2.35: unchanged.
        assert_eq!(set[0].nodes[1].sigma, 2.0);
    }

    #[test]
    fn a_node_bounded_below_the_minimum_field_is_degenerated() {
        let cfg = CognitionConfig {
            mode: NodeMode::PerSample,
            sigma_floor: 0.5,
            ..CognitionConfig::default()
        };
        let mut a = Cognizer::new("a", FeatureConfig::default());
        a.learn_session(&[fv(&[0.0, 0.0]), fv(&[4.0, 0.0])], &cfg).unwrap();
        assert!(a.nodes.iter().all(|n| !n.degenerated && n.sigma > 4.0));
        let mut b = Cognizer::new("b", FeatureConfig::default());
        b.learn_session(&[fv(&[0.2, 0.0])], &cfg).unwrap();
        let mut set = vec![a, b];
        resolve_conflicts(&mut set, &[], &cfg);
        // b is 0.2 from a's first node: the bound 0.2 / 1.177 is below the floor 0.5.
        let near = &set[0].nodes[0];
        assert_eq!(near.sigma, 0.5);
        assert!(near.degenerated && near.is_degenerated(&cfg));
        // The far node is bounded (3.8 / 1.177 = 3.2) but not degenerated.
        assert!(!set[0].nodes[1].degenerated);
        assert!((set[0].nodes[1].sigma - 3.8 / P_HALF_SIGMAS).abs() < 1e-12);
        // A one-sample session's field is the floor: degenerated from the start, and the flag
        // is not written when false (knowledge bases stay as they were).
        assert!(set[1].nodes[0].degenerated);
        let json = serde_json::to_value(&set[0].nodes[1]).unwrap();
        assert!(json.get("degenerated").is_none());
    }

    #[test]
    fn nan_and_length_mismatch_are_rejected() {
        let mut c = Cognizer::new("a", FeatureConfig::default());
        let cfg = CognitionConfig::default();
        let bad = FeatureVector(vec![1.0, f64::NAN]);
        assert!(matches!(
            c.learn_session(&[bad], &cfg),
            Err(Error::NonFiniteFeature { index: 1 })
        ));
        c.learn_session(&[fv(&[1.0, 1.0])], &cfg).unwrap();
        assert!(matches!(
            c.learn_session(&[fv(&[1.0])], &cfg),
            Err(Error::FeatureLength { .. })
        ));
    }
}
