//! Cognition with an RCE network (section 8, Eq. 15-17).
//!
//! One [`Cognizer`] per entity (label). Each training session of k_i >= 1 samples commits one
//! middle-layer [`Node`]: a hypersphere with centre F_{i,a} (Eq. 16) and spread sigma_i (Eq. 17),
//! radius 3 sigma_i. Learning is incremental: a new session adds a node and leaves the others
//! untouched.

use crate::features::{FeatureConfig, FeatureVector};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The paper has no floor (note 5): this one only keeps Eq. 18 from dividing by zero when a session
/// has one sample or identical samples.
pub const PAPER_SIGMA_FLOOR: f64 = 1e-9;

/// Parameters of the cognition stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CognitionConfig {
    /// Lower bound on sigma_i (note 5).
    pub sigma_floor: f64,
}

impl Default for CognitionConfig {
    fn default() -> Self {
        Self {
            sigma_floor: PAPER_SIGMA_FLOOR,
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
}

impl Node {
    /// Eq. 16-17 on one session's feature vectors.
    pub fn from_session(
        label: &str,
        vectors: &[FeatureVector],
        config: &CognitionConfig,
    ) -> Result<Self> {
        let first = vectors
            .first()
            .ok_or_else(|| Error::EmptySession(label.to_string()))?;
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
        let cos_var: f64 = vectors
            .iter()
            .map(|v| (1.0 - v.cosine(&centre)).powi(2))
            .sum::<f64>()
            / k;
        Ok(Self {
            centre,
            sigma: var.sqrt().max(config.sigma_floor),
            samples: vectors.len(),
            cosine_spread: cos_var.sqrt(),
        })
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
}

impl Cognizer {
    pub fn new(label: impl Into<String>, features: FeatureConfig) -> Self {
        Self {
            label: label.into(),
            features,
            nodes: Vec::new(),
        }
    }

    /// Commits one node for a training session (Eq. 15-17). An empty session is an error and
    /// leaves the cognizer unchanged.
    pub fn learn_session(
        &mut self,
        vectors: &[FeatureVector],
        config: &CognitionConfig,
    ) -> Result<&Node> {
        if let Some(n) = self.nodes.first() {
            if let Some(v) = vectors.first() {
                v.check_len(n.centre.len())?;
            }
        }
        let node = Node::from_session(&self.label, vectors, config)?;
        self.nodes.push(node);
        Ok(self.nodes.last().expect("just pushed"))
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
            .learn_session(
                &[fv(&[0.0, 0.0]), fv(&[2.0, 0.0])],
                &CognitionConfig::default(),
            )
            .unwrap();
        assert_eq!(node.centre.0, vec![1.0, 0.0]);
        assert!((node.sigma - 1.0).abs() < 1e-12);
        assert_eq!(node.samples, 2);
    }

    #[test]
    fn empty_session_is_an_error_and_changes_nothing() {
        let mut c = Cognizer::new("buoy", FeatureConfig::default());
        let err = c
            .learn_session(&[], &CognitionConfig::default())
            .unwrap_err();
        assert!(err.to_string().contains("buoy"));
        assert!(c.nodes.is_empty());
    }

    #[test]
    fn learning_is_incremental() {
        let mut c = Cognizer::new("a", FeatureConfig::default());
        let cfg = CognitionConfig::default();
        c.learn_session(&[fv(&[1.0, 1.0])], &cfg).unwrap();
        let first = c.nodes[0].clone();
        c.learn_session(&[fv(&[5.0, 5.0]), fv(&[7.0, 5.0])], &cfg)
            .unwrap();
        assert_eq!(c.nodes.len(), 2);
        assert_eq!(c.nodes[0], first);
        // A one-sample session has sigma 0, floored.
        assert_eq!(first.sigma, PAPER_SIGMA_FLOOR);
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
