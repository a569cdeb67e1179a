//! The knowledge base made ready to recognise: what every front end loads before `detect`,
//! `locate` or a stream.

use crate::error::StoreError;
use crate::KnowledgeBase;
use cogstereo::cognition::{resolve_conflicts, CognitionConfig, Cognizer};
use cogstereo::features::FeatureVector;
use cogstereo::pipeline::Preset;

impl KnowledgeBase {
    /// The cognizers, ready to recognise: each session's nodes are rebuilt from its stored sample
    /// vectors with the cognition stage of the preset it was learnt with (one node per session
    /// for `paper`, one per sample for `default`; Eq. 16-17), each label keeps the sizes it was
    /// taught at, then every field is shrunk against the other labels and the counter-examples.
    /// An empty knowledge base is [`StoreError::NoEntities`]. For the nodes as stored, see
    /// [`KnowledgeBase::stored_cognizers`].
    pub fn cognizers(&self) -> Result<Vec<Cognizer>, StoreError> {
        let data = self.export()?;
        let (mut positives, mut negatives) = (Vec::new(), Vec::new());
        let mut cognition = CognitionConfig::default();
        for entity in &data.entities {
            let (mut pos, mut neg): (Option<Cognizer>, Option<Cognizer>) = (None, None);
            for s in &entity.sessions {
                cognition = Preset::from_name(&s.preset).map(|p| p.cognition()).unwrap_or_default();
                let target = if s.negative { &mut neg } else { &mut pos };
                let c = target.get_or_insert_with(|| Cognizer::new(&entity.label, s.features));
                let vectors: Vec<FeatureVector> = s.samples.iter().map(|x| x.sample.features.clone()).collect();
                if !s.negative {
                    for crop in s.samples.iter().filter_map(|x| x.sample.crop) {
                        c.add_extent(crop.extent());
                    }
                }
                if vectors.is_empty() {
                    c.nodes.push(s.node.clone());
                } else {
                    c.learn_session(&vectors, &cognition)
                        .map_err(|error| StoreError::Rebuild {
                            path: self.path().to_path_buf(),
                            uid: s.uid.clone(),
                            label: entity.label.clone(),
                            error: Box::new(error),
                        })?;
                }
            }
            positives.extend(pos);
            negatives.extend(neg);
        }
        if positives.is_empty() {
            return Err(StoreError::NoEntities {
                path: self.path().to_path_buf(),
            });
        }
        resolve_conflicts(&mut positives, &negatives, &cognition);
        Ok(positives)
    }
}
