//! `run --learn-online`: a confirmed track seen at a size its entity was not taught at, learnt
//! into the knowledge base as it comes (`cogstereo_stream::learn` chooses them), each as the session `learn --crop` makes
//! of one box on one frame, in its own transaction. The runner gets the knowledge base's new
//! cognizers before the next frame.

use cogstereo::cognition::Cognizer;
use cogstereo::pipeline::Preset;
use cogstereo::tracking::TrackId;
use cogstereo::{ColorImage, Rect};
use cogstereo_store::teach::{learn, Lesson, LessonImage};
use cogstereo_store::{KnowledgeBase, SessionId};
use cogstereo_stream::{CognizerUpdates, FrameLine, OnlineConfig, OnlineLearner};
use serde::Serialize;
use std::path::Path;

/// One appearance learnt while running, as the summary lists it.
#[derive(Debug, Clone, Serialize)]
pub struct Lessoned {
    pub frame: usize,
    pub track: TrackId,
    pub label: String,
    pub rect: Rect,
    /// The session learnt (undo it with `kb forget --session`); `None` when it failed.
    pub session: Option<SessionId>,
    /// The counter-example session made from the same frame, if any.
    pub counter_session: Option<SessionId>,
    /// Why it was not learnt.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The knowledge base a stream learns into, and what it learnt.
pub struct Online {
    kb: KnowledgeBase,
    preset: Preset,
    source: String,
    learner: OnlineLearner,
    /// The knowledge base's cognizers as the runner has them: which sizes each entity knows.
    cognizers: Vec<Cognizer>,
    updates: CognizerUpdates,
    pub learnt: Vec<Lessoned>,
}

impl Online {
    /// Opens `kb` for writing; refused before the stream starts when its sessions were learnt
    /// with another preset's features.
    pub fn open(
        kb: &Path,
        preset: Preset,
        source: &Path,
        config: OnlineConfig,
        updates: CognizerUpdates,
    ) -> anyhow::Result<Self> {
        let kb = KnowledgeBase::open(kb)?;
        kb.check_features(&preset.features())?;
        Ok(Self {
            cognizers: kb.cognizers()?,
            kb,
            preset,
            source: source.display().to_string(),
            learner: OnlineLearner::new(config),
            updates,
            learnt: Vec::new(),
        })
    }

    /// Learns what `line` shows at a new size (on its left image `left`); true when something was.
    /// A lesson that fails (a box too small to teach, a busy database) is listed with its error;
    /// the stream goes on.
    pub fn observe(&mut self, line: &FrameLine, left: &ColorImage) -> bool {
        let mut changed = false;
        let cognizers = &self.cognizers;
        let knows = |label: &str, size| cognizers.iter().any(|c| c.label == label && c.knows_extent(size));
        for a in self.learner.observe(line, &knows) {
            let image = LessonImage::from_image(
                left.clone(),
                &format!("{} frame {} (learnt online, track {})", self.source, a.frame, a.track.0),
                Some(a.rect),
            );
            let lesson = Lesson {
                label: a.label.clone(),
                preset: self.preset,
                negative: false,
                images: vec![image],
            };
            let result = learn(&mut self.kb, &lesson, &mut |_| {});
            changed |= result.is_ok();
            let (session, counter_session, error) = match result {
                Ok(l) => (Some(l.session), l.counter_examples.map(|c| c.session), None),
                Err(e) => (None, None, Some(e.to_string())),
            };
            self.learnt.push(Lessoned {
                frame: a.frame,
                track: a.track,
                label: a.label,
                rect: a.rect,
                session,
                counter_session,
                error,
            });
        }
        if changed {
            match self.kb.cognizers() {
                Ok(c) => {
                    if let Ok(mut slot) = self.updates.lock() {
                        *slot = Some(c.clone());
                    }
                    self.cognizers = c;
                }
                Err(e) => {
                    if let Some(last) = self.learnt.last_mut() {
                        last.error = Some(format!("learnt, but the knowledge base did not reload: {e}"));
                    }
                }
            }
        }
        changed
    }
}
