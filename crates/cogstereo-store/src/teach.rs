//! Teaching: one lesson (a label, images, boxes) learnt into a knowledge base as one training
//! session (section 8, Eq. 15-17). Shared by every front end (CLI, web UI, Python, robot node),
//! so a session is the same whoever taught it.
//!
//! Under the default preset one box on one image makes its own session (`teaching::one_box`):
//! samples made from the box, and a counter-example session of what looked like it elsewhere in
//! the same image. `--preset paper` keeps one sample per given image. Labelled frames (an
//! annotation file) make a session per box and counter-example sessions mined from the frames
//! ([`learn_frames`]), all in one transaction.

use crate::error::StoreError;
use crate::model::{content_hash, validate_label, NewSession, SampleProvenance, SessionId};
use crate::KnowledgeBase;
use cogstereo::cognition::Node;
use cogstereo::features::{extract_sample, FeatureConfig, FeatureVector};
use cogstereo::pipeline::Preset;
use cogstereo::teaching::{
    self,
    annotations::LabelledBox,
    frames::{LabelledFrame, MiningConfig, Round},
    one_box,
};
use cogstereo::{ColorImage, Rect};
use rayon::prelude::*;
use serde::Serialize;

/// One image of a lesson, decoded, with where it came from.
#[derive(Debug, Clone)]
pub struct LessonImage {
    pub image: ColorImage,
    /// The image's path, or any description of where it came from.
    pub source: String,
    /// SHA-256 of the encoded bytes ([`content_hash`]), or of the pixels for an in-memory image.
    pub content_hash: String,
    /// The sample's box; `None` takes the whole image.
    pub crop: Option<Rect>,
}

impl LessonImage {
    /// Decodes an image file's bytes; the content hash is that of the bytes.
    pub fn decode(bytes: &[u8], source: &str, crop: Option<Rect>) -> Result<Self, StoreError> {
        let image = ColorImage::decode(bytes, source).map_err(|error| StoreError::Lesson {
            input: source.to_string(),
            error: Box::new(error),
        })?;
        Ok(Self {
            image,
            source: source.to_string(),
            content_hash: content_hash(bytes),
            crop,
        })
    }

    /// Reads and decodes an image file.
    pub fn open(path: &std::path::Path, crop: Option<Rect>) -> Result<Self, StoreError> {
        let bytes = std::fs::read(path).map_err(|error| StoreError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::decode(&bytes, &path.display().to_string(), crop)
    }

    /// An image already in memory (a video frame, an array); the hash is that of its 8-bit pixels.
    pub fn from_image(image: ColorImage, source: &str, crop: Option<Rect>) -> Self {
        let content_hash = content_hash(image.to_rgb8().as_raw());
        Self {
            image,
            source: source.to_string(),
            content_hash,
            crop,
        }
    }

    fn error(&self, error: cogstereo::Error) -> StoreError {
        StoreError::Lesson {
            input: self.source.clone(),
            error: Box::new(error),
        }
    }
}

/// What to learn: every image is one sample of one session.
#[derive(Debug, Clone)]
pub struct Lesson {
    pub label: String,
    pub preset: Preset,
    /// A counter-example session: "not this label".
    pub negative: bool,
    pub images: Vec<LessonImage>,
}

/// The counter-example session a one-box lesson made from the same image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CounterSession {
    pub session: SessionId,
    pub samples: usize,
}

/// What a lesson did, as `learn --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Learnt {
    pub label: String,
    pub session: SessionId,
    pub negative: bool,
    pub preset: String,
    pub samples: usize,
    /// Eq. 17: the node's radius.
    pub sigma: f64,
    pub cosine_spread: f64,
    pub dimension: usize,
    /// Sessions of this kind (positive or counter-example) the label now has.
    pub sessions: usize,
    /// One box taught: the counter-examples found elsewhere in its image, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub counter_examples: Option<CounterSession>,
}

impl Learnt {
    /// The text `learn` prints: one line, and a second for the counter-examples.
    pub fn text(&self, kb: &std::path::Path) -> String {
        let kind = if self.negative {
            "counter-example session"
        } else {
            "session"
        };
        let mut text = format!(
            "learnt {kind} {} of '{}' into {}: {} sample(s), sigma {}, preset {}; '{}' now has {} {kind}(s)",
            self.session,
            self.label,
            kb.display(),
            self.samples,
            crate::report::short(self.sigma),
            self.preset,
            self.label,
            self.sessions
        );
        if let Some(c) = &self.counter_examples {
            text.push_str(&format!(
                "\nlearnt counter-example session {} of '{}': {} box(es) elsewhere in the image that looked like it",
                c.session, self.label, c.samples
            ));
        }
        text
    }
}

/// Learns `lesson` into `kb`: one session in one transaction (and, for one box under the default
/// preset, its counter-example session in a second). `observer(j)` is called inside the
/// transaction after sample j is written (progress, and the crash tests' pause).
pub fn learn(kb: &mut KnowledgeBase, lesson: &Lesson, observer: &mut dyn FnMut(usize)) -> Result<Learnt, StoreError> {
    validate_label(&lesson.label)?;
    if lesson.images.is_empty() {
        return Err(StoreError::InvalidSession {
            label: lesson.label.clone(),
            reason: "no sample images were given".into(),
        });
    }
    let features = lesson.preset.features();
    // Refuse before the costly part.
    kb.check_features(&features)?;
    if let ([one], Preset::Default, false) = (&lesson.images[..], lesson.preset, lesson.negative) {
        if let Some(rect) = one.crop {
            return learn_one_box(kb, lesson, one, rect, observer);
        }
    }
    let samples = lesson
        .images
        .par_iter()
        .map(|img| sample(img, &features))
        .collect::<Result<Vec<_>, _>>()?;
    let vectors: Vec<FeatureVector> = samples.iter().map(|s| s.features.clone()).collect();
    let node = node(&lesson.label, &vectors, lesson.preset)?;
    let session = NewSession {
        label: lesson.label.clone(),
        preset: lesson.preset.name().to_string(),
        features,
        node,
        negative: lesson.negative,
        samples,
    };
    let id = kb.learn_session_observed(&session, observer)?;
    summary(kb, &session, id, None)
}

/// Eq. 16-17: the session's node under the preset's cognition.
fn node(label: &str, vectors: &[FeatureVector], preset: Preset) -> Result<Node, StoreError> {
    Node::from_session(label, vectors, &preset.cognition()).map_err(|error| StoreError::Lesson {
        input: format!("the session of '{label}'"),
        error: Box::new(error),
    })
}

/// One box on one image: the samples made from it as one session, and what a scan of the same
/// image finds elsewhere as a counter-example session. Each is one transaction.
fn learn_one_box(
    kb: &mut KnowledgeBase,
    lesson: &Lesson,
    img: &LessonImage,
    rect: Rect,
    observer: &mut dyn FnMut(usize),
) -> Result<Learnt, StoreError> {
    let config = lesson.preset.config();
    let taught = one_box::teach(&img.image, rect, &lesson.label, &config).map_err(|e| img.error(e))?;
    let provenance = |rect: Rect, what: String, features: FeatureVector| SampleProvenance {
        source: format!("{} ({what})", img.source),
        crop: Some(rect),
        content_hash: img.content_hash.clone(),
        features,
    };
    let session = NewSession {
        label: lesson.label.clone(),
        preset: lesson.preset.name().to_string(),
        features: config.features,
        node: node(&lesson.label, &taught.vectors(), lesson.preset)?,
        negative: false,
        samples: taught
            .made
            .iter()
            .map(|m| provenance(m.rect, format!("made: {}", m.variation), m.features.clone()))
            .collect(),
    };
    let id = kb.learn_session_observed(&session, observer)?;
    let counter = if taught.counter.is_empty() {
        None
    } else {
        let negative = NewSession {
            node: node(&lesson.label, &taught.counter_vectors(), lesson.preset)?,
            negative: true,
            samples: taught
                .counter
                .iter()
                .map(|c| {
                    let turn = match c.turn.degrees() {
                        0 => String::new(),
                        d => format!(", turned {d:+} deg"),
                    };
                    provenance(
                        c.rect,
                        format!("counter-example: found elsewhere{turn}"),
                        c.features.clone(),
                    )
                })
                .collect(),
            ..session.clone()
        };
        Some(CounterSession {
            session: kb.learn_session(&negative)?,
            samples: taught.counter.len(),
        })
    };
    summary(kb, &session, id, counter)
}

fn summary(
    kb: &KnowledgeBase,
    session: &NewSession,
    id: SessionId,
    counter_examples: Option<CounterSession>,
) -> Result<Learnt, StoreError> {
    let entity = kb.entity(&session.label)?;
    Ok(Learnt {
        label: session.label.clone(),
        session: id,
        negative: session.negative,
        preset: session.preset.clone(),
        samples: session.samples.len(),
        sigma: session.node.sigma,
        cosine_spread: session.node.cosine_spread,
        dimension: session.node.centre.len(),
        sessions: entity
            .sessions
            .iter()
            .filter(|s| s.negative == session.negative)
            .count(),
        counter_examples,
    })
}

/// One image's sample: its box checked, its features taken (Eq. 2-14).
fn sample(img: &LessonImage, features: &FeatureConfig) -> Result<SampleProvenance, StoreError> {
    if let Some(rect) = img.crop {
        one_box::check_box(&img.image, rect).map_err(|e| img.error(e))?;
    }
    let rect = img.crop.unwrap_or_else(|| img.image.rect());
    let vector = extract_sample(&img.image, rect, features).map_err(|e| img.error(e))?;
    Ok(SampleProvenance {
        source: img.source.clone(),
        crop: img.crop,
        content_hash: img.content_hash.clone(),
        features: vector,
    })
}

/// Labelled frames to learn from: every box teaches its label, and counter-examples are mined
/// from the same frames ([`cogstereo::teaching::frames`]).
#[derive(Debug, Clone)]
pub struct FramesLesson {
    pub preset: Preset,
    pub frames: Vec<(LessonImage, Vec<LabelledBox>)>,
    pub mining: MiningConfig,
}

/// What one label of a frames lesson learnt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelLearnt {
    pub label: String,
    /// Boxes taught, one session each.
    pub boxes: usize,
    /// Mined counter-examples, in `counter_sessions` sessions (one per round).
    pub counter_examples: usize,
    pub counter_sessions: usize,
}

/// What a frames lesson did, as `learn --annotations --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FramesLearnt {
    pub preset: String,
    pub frames: usize,
    pub labels: Vec<LabelLearnt>,
    /// The false boxes each mining round's scan found, before its counter-examples were learnt.
    pub rounds: Vec<Round>,
    /// The sessions stored, in order: every box's, then the counter-examples'.
    pub sessions: Vec<SessionId>,
}

impl FramesLearnt {
    /// The text `learn --annotations` prints: a line per label, then the mining rounds.
    pub fn text(&self, kb: &std::path::Path) -> String {
        let mut lines = vec![format!(
            "learnt {} session(s) from {} frame(s) into {} (one transaction), preset {}",
            self.sessions.len(),
            self.frames,
            kb.display(),
            self.preset
        )];
        for l in &self.labels {
            lines.push(format!(
                "  '{}': {} box(es), {} counter-example(s) in {} counter-example session(s)",
                l.label, l.boxes, l.counter_examples, l.counter_sessions
            ));
        }
        for r in &self.rounds {
            let per: Vec<String> = r.false_boxes.iter().map(|(l, n)| format!("'{l}' {n}")).collect();
            lines.push(format!(
                "  mining round {}: {} false box(es) in the teaching frames ({})",
                r.round,
                r.total(),
                per.join(", ")
            ));
        }
        lines.join("\n")
    }
}

/// Learns labelled frames into `kb`: every box's session and every mined counter-example
/// session, all in one transaction (nothing is stored on any error).
pub fn learn_frames(
    kb: &mut KnowledgeBase,
    lesson: &FramesLesson,
    observer: &mut dyn FnMut(usize),
) -> Result<FramesLearnt, StoreError> {
    for (_, boxes) in &lesson.frames {
        for b in boxes {
            validate_label(&b.label)?;
        }
    }
    let config = lesson.preset.config();
    kb.check_features(&config.features)?;
    let frames: Vec<LabelledFrame> = lesson
        .frames
        .iter()
        .map(|(img, boxes)| LabelledFrame {
            name: img.source.clone(),
            image: img.image.clone(),
            boxes: boxes.clone(),
        })
        .collect();
    let taught =
        teaching::frames::teach_frames(&frames, &config, &lesson.mining).map_err(|error| StoreError::Lesson {
            input: format!("{} labelled frame(s)", frames.len()),
            error: Box::new(error),
        })?;
    let source = |frame: usize| &lesson.frames[frame].0;
    let provenance = |frame: usize, rect: Rect, what: String, features: FeatureVector| SampleProvenance {
        source: format!("{} ({what})", source(frame).source),
        crop: Some(rect),
        content_hash: source(frame).content_hash.clone(),
        features,
    };
    // One session of a label's samples: its node is learnt from the samples' own vectors.
    let session = |label: &str, negative: bool, samples: Vec<SampleProvenance>| -> Result<NewSession, StoreError> {
        let vectors: Vec<FeatureVector> = samples.iter().map(|p| p.features.clone()).collect();
        Ok(NewSession {
            label: label.to_string(),
            preset: lesson.preset.name().to_string(),
            features: config.features,
            node: node(label, &vectors, lesson.preset)?,
            negative,
            samples,
        })
    };
    let mut sessions = Vec::new();
    for b in &taught.boxes {
        let samples = b
            .made
            .iter()
            .map(|m| provenance(b.frame, m.rect, format!("made: {}", m.variation), m.features.clone()))
            .collect();
        sessions.push(session(&b.label, false, samples)?);
    }
    for s in &taught.mined {
        sessions.push(session(
            &s.label,
            true,
            s.samples
                .iter()
                .map(|m| {
                    let turn = match m.counter.turn.degrees() {
                        0 => String::new(),
                        d => format!(", turned {d:+} deg"),
                    };
                    provenance(
                        m.frame,
                        m.counter.rect,
                        if s.round == 0 {
                            "counter-example: next to a taught box".to_string()
                        } else {
                            format!(
                                "counter-example: mined in round {}, P {:.2}{turn}",
                                s.round, m.possibility
                            )
                        },
                        m.counter.features.clone(),
                    )
                })
                .collect(),
        )?);
    }
    let ids = kb.learn_sessions_observed(&sessions, observer)?;
    let labels = taught
        .labels()
        .into_iter()
        .map(|label| {
            let mined: Vec<_> = taught.mined.iter().filter(|s| s.label == label).collect();
            LabelLearnt {
                label: label.to_string(),
                boxes: taught.boxes.iter().filter(|b| b.label == label).count(),
                counter_examples: mined.iter().map(|s| s.samples.len()).sum(),
                counter_sessions: mined.len(),
            }
        })
        .collect();
    Ok(FramesLearnt {
        preset: lesson.preset.name().to_string(),
        frames: frames.len(),
        labels,
        rounds: taught.rounds,
        sessions: ids,
    })
}
