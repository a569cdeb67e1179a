//! Teaching from labelled frames, and learning against the background.
//!
//! Every box of every frame teaches its label: one session of the samples made from it
//! ([`one_box::samples_from_box`]), so a box is what one box drawn in the UI is. A labelled frame
//! also says what is *not* any label: everything outside its boxes. So the frames are then scanned
//! with the new knowledge ([`crate::recognition::detect`]) and every box found that covers no box
//! of its label (it shares less than [`one_box::ELSEWHERE_OVERLAP`] of either's area with each)
//! becomes a counter-example of that label; the fields shrink against them (Eq. 17 bounded by the
//! nearest "not this label", as RCE's cognition does), and the scan is repeated, a few rounds,
//! until at most [`MiningConfig::few`] such boxes remain: Dalal and Triggs' bootstrapping of hard
//! negatives, with the RCE counter-example sessions of NeuroMem's knowledge builders.
//!
//! A mined box is one window, but the scan's refinement reaches the windows around it, and those
//! the mined vector does not cover. So, as a taught box gives its made samples, a mined box gives
//! the same variations ([`MiningConfig::variations`]: shifted, scaled, stretched, brighter,
//! darker, turned, tilted), each a counter-example. And before any scan, the windows next to each
//! taught box, overlapping it by less than [`NEAR_MISS_IOU`] ([`MiningConfig::near_misses`]),
//! are counter-examples: what a detector must not place a box on (Dalal and Triggs' near misses).
//!
//! The mined counter-examples of one round and label are one counter-example session (the near
//! misses are round 0), so a knowledge base holding these sessions recognises exactly as
//! [`FramesTaught::cognizers`] does.

use super::annotations::LabelledBox;
use super::one_box::{self, CounterExample, MadeSample};
use crate::cognition::{resolve_conflicts, CognitionConfig, Cognizer};
use crate::features::FeatureConfig;
use crate::image::ColorImage;
use crate::pipeline::PipelineConfig;
use crate::recognition::{detect, Detection};
use crate::{Error, Rect, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// Rounds of mining by default: Dalal and Triggs stop after one; a second catches what the first
/// round's shrunk fields let through.
pub const DEFAULT_ROUNDS: usize = 2;
/// At most this many counter-examples are taken per label from one frame in one round (the most
/// possible first).
pub const MAX_MINED_PER_FRAME: usize = 16;
/// A near miss overlaps every box of its label by less than this IoU (and its own box by some:
/// [`NEAR_MISS_SHIFT`]).
pub const NEAR_MISS_IOU: f64 = 0.3;
/// Near misses are a taught box shifted by this share of its side in the eight directions (IoU
/// 0.25 for a side shift, 0.09 for a diagonal one), and the box grown twice about its centre (IoU
/// 0.25).
pub const NEAR_MISS_SHIFT: f64 = 0.6;

/// How counter-examples are mined from the teaching frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MiningConfig {
    /// Rounds of scan-and-retrain; 0 teaches the boxes only.
    pub rounds: usize,
    /// Mining stops once a scan finds at most this many false boxes in all frames.
    pub few: usize,
    /// A found box counts as confident, and may be mined, from this possibility up (the decision
    /// threshold p_min when lower).
    pub min_possibility: f64,
    /// At most this many mined boxes per label, frame and round.
    pub max_per_frame: usize,
    /// Each mined box also gives its made variations as counter-examples (module documentation).
    pub variations: bool,
    /// The windows next to each taught box are counter-examples of its label (round 0).
    pub near_misses: bool,
}

impl Default for MiningConfig {
    fn default() -> Self {
        Self {
            rounds: DEFAULT_ROUNDS,
            few: 0,
            min_possibility: 0.0,
            max_per_frame: MAX_MINED_PER_FRAME,
            variations: false,
            near_misses: false,
        }
    }
}

/// One frame and every box drawn on it (none: background only).
#[derive(Debug, Clone)]
pub struct LabelledFrame {
    /// Where it came from (a path), for provenance.
    pub name: String,
    pub image: ColorImage,
    pub boxes: Vec<LabelledBox>,
}

/// The session one drawn box teaches.
#[derive(Debug, Clone)]
pub struct BoxSession {
    /// Index of its frame in the frames taught.
    pub frame: usize,
    pub label: String,
    pub rect: Rect,
    pub made: Vec<MadeSample>,
}

/// One mined counter-example.
#[derive(Debug, Clone)]
pub struct MinedSample {
    /// Index of its frame in the frames taught.
    pub frame: usize,
    /// How possible the scan found it.
    pub possibility: f64,
    pub counter: CounterExample,
}

/// The counter-example session of one label mined in one round.
#[derive(Debug, Clone)]
pub struct MinedSession {
    pub label: String,
    /// From 1; 0 for the near misses of the taught boxes, taken before any scan.
    pub round: usize,
    pub samples: Vec<MinedSample>,
}

/// What one round's scan found: the false boxes (covering no box of their label) per label,
/// before that round's counter-examples were learnt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    pub round: usize,
    pub false_boxes: BTreeMap<String, usize>,
}

impl Round {
    pub fn total(&self) -> usize {
        self.false_boxes.values().sum()
    }
}

/// Everything labelled frames taught.
#[derive(Debug, Clone)]
pub struct FramesTaught {
    pub boxes: Vec<BoxSession>,
    pub mined: Vec<MinedSession>,
    pub rounds: Vec<Round>,
}

impl FramesTaught {
    /// The labels taught, in order.
    pub fn labels(&self) -> Vec<&str> {
        let mut labels: Vec<&str> = self.boxes.iter().map(|b| b.label.as_str()).collect();
        labels.sort_unstable();
        labels.dedup();
        labels
    }

    /// One cognizer per label, its fields shrunk against the mined counter-examples: what a
    /// knowledge base holding these sessions gives to recognise.
    pub fn cognizers(&self, features: &FeatureConfig, cognition: &CognitionConfig) -> Result<Vec<Cognizer>> {
        let mut positives = Vec::new();
        let mut negatives = Vec::new();
        for label in self.labels() {
            let mut c = Cognizer::new(label, *features);
            for b in self.boxes.iter().filter(|b| b.label == label) {
                let vectors: Vec<_> = b.made.iter().map(|m| m.features.clone()).collect();
                c.learn_session(&vectors, cognition)?;
                for m in &b.made {
                    c.add_extent(m.rect.extent());
                }
            }
            positives.push(c);
            let mut n = Cognizer::new(label, *features);
            for s in self.mined.iter().filter(|s| s.label == label) {
                let vectors: Vec<_> = s.samples.iter().map(|m| m.counter.features.clone()).collect();
                n.learn_session(&vectors, cognition)?;
            }
            if !n.nodes.is_empty() {
                negatives.push(n);
            }
        }
        resolve_conflicts(&mut positives, &negatives, cognition);
        Ok(positives)
    }
}

/// Whether `found` covers no box of its own label in `boxes`.
fn is_false(found: &Detection, boxes: &[LabelledBox]) -> bool {
    boxes
        .iter()
        .filter(|b| b.label == found.label)
        .all(|b| one_box::elsewhere(found.rect, b.rect))
}

/// The near misses of `taught` in `frame` (module documentation): windows next to it inside the
/// image that overlap every box of its label by less than [`NEAR_MISS_IOU`].
pub fn near_misses(frame: &LabelledFrame, taught: &LabelledBox) -> Vec<Rect> {
    let r = taught.rect;
    let (w, h) = (r.w as i64, r.h as i64);
    let (sx, sy) = (
        (NEAR_MISS_SHIFT * w as f64).round() as i64,
        (NEAR_MISS_SHIFT * h as f64).round() as i64,
    );
    let (x, y) = (r.x as i64, r.y as i64);
    let mut windows: Vec<[i64; 4]> = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)]
        .iter()
        .map(|&(dx, dy)| [x + dx * sx, y + dy * sy, w, h])
        .collect();
    windows.push([x - w / 2, y - h / 2, 2 * w, 2 * h]);
    windows
        .into_iter()
        .filter(|q| q[0] >= 0 && q[1] >= 0)
        .map(|q| Rect::new(q[0] as usize, q[1] as usize, q[2] as usize, q[3] as usize))
        .filter(|q| q.fits(frame.image.width(), frame.image.height()))
        .filter(|q| {
            frame
                .boxes
                .iter()
                .filter(|b| b.label == taught.label)
                .all(|b| q.iou(&b.rect) < NEAR_MISS_IOU)
        })
        .collect()
}

/// The counter-examples one mined box `found` gives: its made variations when `variations` asks
/// and it is upright and large enough to teach, else its own window.
fn mined_samples(
    frame: usize,
    image: &ColorImage,
    found: &Detection,
    variations: bool,
    features: &FeatureConfig,
) -> Result<Vec<MinedSample>> {
    let upright = found.turn == crate::image::QuarterTurn::None;
    if variations && upright && one_box::check_box(image, found.rect).is_ok() {
        return Ok(one_box::samples_from_box(image, found.rect, features)?
            .into_iter()
            .map(|m| MinedSample {
                frame,
                possibility: found.possibility.0,
                counter: CounterExample {
                    rect: m.rect,
                    turn: found.turn,
                    features: m.features,
                },
            })
            .collect());
    }
    Ok(vec![MinedSample {
        frame,
        possibility: found.possibility.0,
        counter: one_box::counter_example(image, found, features)?,
    }])
}

/// Teaches every box of `frames`, then mines counter-examples from them (module documentation).
pub fn teach_frames(frames: &[LabelledFrame], config: &PipelineConfig, mining: &MiningConfig) -> Result<FramesTaught> {
    if frames.iter().all(|f| f.boxes.is_empty()) {
        return Err(Error::InvalidParameter {
            name: "frames",
            reason: format!("none of the {} frame(s) to teach from holds a box", frames.len()),
        });
    }
    let jobs: Vec<(usize, &LabelledBox)> = frames
        .iter()
        .enumerate()
        .flat_map(|(i, f)| f.boxes.iter().map(move |b| (i, b)))
        .collect();
    let boxes = jobs
        .par_iter()
        .map(|&(frame, b)| {
            let made = one_box::samples_from_box(&frames[frame].image, b.rect, &config.features).map_err(|e| {
                Error::InvalidParameter {
                    name: "box",
                    reason: format!("{} of '{}' in {}: {e}", b.rect, b.label, frames[frame].name),
                }
            })?;
            Ok(BoxSession {
                frame,
                label: b.label.clone(),
                rect: b.rect,
                made,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut taught = FramesTaught {
        boxes,
        mined: Vec::new(),
        rounds: Vec::new(),
    };
    if mining.near_misses {
        let mut near: BTreeMap<String, Vec<MinedSample>> = BTreeMap::new();
        for (i, frame) in frames.iter().enumerate() {
            for b in &frame.boxes {
                for rect in near_misses(frame, b) {
                    near.entry(b.label.clone()).or_default().push(MinedSample {
                        frame: i,
                        possibility: 0.0,
                        counter: CounterExample {
                            rect,
                            turn: crate::image::QuarterTurn::None,
                            features: crate::features::extract_sample(&frame.image, rect, &config.features)?,
                        },
                    });
                }
            }
        }
        taught
            .mined
            .extend(near.into_iter().map(|(label, samples)| MinedSession {
                label,
                round: 0,
                samples,
            }));
    }
    let floor = mining.min_possibility.max(config.recognition.p_min);
    for round in 1..=mining.rounds {
        let cognizers = taught.cognizers(&config.features, &config.cognition)?;
        let mut found: BTreeMap<String, Vec<MinedSample>> = BTreeMap::new();
        let mut false_boxes: BTreeMap<String, usize> = BTreeMap::new();
        for (i, frame) in frames.iter().enumerate() {
            let dets = detect(&frame.image, &cognizers, &config.sampling, &config.recognition)?;
            let mut per_label: BTreeMap<&str, usize> = BTreeMap::new();
            for d in dets
                .iter()
                .filter(|d| d.possibility.0 >= floor && is_false(d, &frame.boxes))
            {
                let n = per_label.entry(d.label.as_str()).or_default();
                if *n >= mining.max_per_frame {
                    continue;
                }
                *n += 1;
                *false_boxes.entry(d.label.clone()).or_default() += 1;
                found.entry(d.label.clone()).or_default().extend(mined_samples(
                    i,
                    &frame.image,
                    d,
                    mining.variations,
                    &config.features,
                )?);
            }
        }
        let record = Round {
            round,
            false_boxes: taught
                .labels()
                .into_iter()
                .map(|l| (l.to_string(), false_boxes.get(l).copied().unwrap_or(0)))
                .collect(),
        };
        let done = record.total() <= mining.few;
        taught.rounds.push(record);
        if done {
            break;
        }
        taught.mined.extend(
            found
                .into_iter()
                .filter(|(_, s)| !s.is_empty())
                .map(|(label, samples)| MinedSession { label, round, samples }),
        );
    }
    Ok(taught)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::Preset;
    use crate::synthetic::{ObjectKind, Sequence, SequenceConfig};

    /// A harbour frame with the nearest red buoy boxed and `unlabelled` red buoys left out (the
    /// frame says they are not the label); the green buoy, the dock and the water are unlabelled.
    fn harbour_frame_with(unlabelled: usize) -> LabelledFrame {
        let mut c = SequenceConfig::harbour();
        (c.width, c.height, c.supersampling, c.frames) = (480, 360, 1, 2);
        c.occluder = None;
        let seq = Sequence::new(c).unwrap();
        let f = seq.frame(0).unwrap();
        let mut red: Vec<Rect> = f
            .truth
            .iter()
            .filter(|t| t.kind == ObjectKind::RedBuoy)
            .filter_map(|t| t.rect_left)
            .filter(|r| r.w >= 8 && r.h >= 8)
            .collect();
        red.sort_by_key(|r| std::cmp::Reverse(r.area()));
        red.truncate(red.len().saturating_sub(unlabelled).max(1));
        LabelledFrame {
            name: "harbour frame 0".into(),
            image: f.scene.left,
            boxes: red
                .into_iter()
                .map(|rect| LabelledBox {
                    label: "red-buoy".into(),
                    rect,
                })
                .collect(),
        }
    }

    fn harbour_frame() -> LabelledFrame {
        harbour_frame_with(0)
    }

    fn false_boxes(frame: &LabelledFrame, cognizers: &[Cognizer], config: &PipelineConfig) -> Vec<Detection> {
        detect(&frame.image, cognizers, &config.sampling, &config.recognition)
            .unwrap()
            .into_iter()
            .filter(|d| is_false(d, &frame.boxes))
            .collect()
    }

    const BOXES_ONLY: MiningConfig = MiningConfig {
        rounds: 0,
        few: 0,
        min_possibility: 0.0,
        max_per_frame: MAX_MINED_PER_FRAME,
        variations: true,
        near_misses: false,
    };

    /// The far red buoy, left unlabelled, is what the frame says is not the label: the first
    /// round finds it and turns it into counter-examples of the label, its window and its made
    /// variations.
    #[test]
    fn mining_turns_an_unlabelled_look_alike_into_a_counter_example() {
        let config = Preset::Default.config();
        let frames = [harbour_frame_with(1)];
        assert_eq!(frames[0].boxes.len(), 1);
        let plain = teach_frames(&frames, &config, &BOXES_ONLY).unwrap();
        assert!(plain.mined.is_empty() && plain.rounds.is_empty());
        let plain_cognizers = plain.cognizers(&config.features, &config.cognition).unwrap();
        let before = false_boxes(&frames[0], &plain_cognizers, &config);
        assert!(
            !before.is_empty(),
            "the far red buoy, unlabelled, is found before mining"
        );

        let mining = MiningConfig {
            rounds: DEFAULT_ROUNDS,
            ..BOXES_ONLY
        };
        let mined = teach_frames(&frames, &config, &mining).unwrap();
        assert_eq!(mined.rounds[0].round, 1);
        assert_eq!(mined.rounds[0].total(), before.len());
        let first: Vec<_> = mined.mined.iter().filter(|m| m.round == 1).collect();
        assert_eq!(first.len(), 1, "one counter-example session of the one label");
        assert_eq!(first[0].label, "red-buoy");
        // Each false box gives its own window and its made variations.
        for d in &before {
            let from_it: Vec<_> = first[0]
                .samples
                .iter()
                .filter(|s| s.counter.rect.iou(&d.rect) > 0.5)
                .collect();
            assert!(from_it.iter().any(|s| s.counter.rect == d.rect), "{d:?}");
            assert!(from_it.len() > 1, "{} samples near {d:?}", from_it.len());
        }
        // The taught buoy is still found.
        let cognizers = mined.cognizers(&config.features, &config.cognition).unwrap();
        let dets = detect(&frames[0].image, &cognizers, &config.sampling, &config.recognition).unwrap();
        assert!(
            dets.iter().any(|d| d.rect.iou(&frames[0].boxes[0].rect) >= 0.5),
            "{dets:?}"
        );
    }

    /// A background label holding the look-alike's made samples competes in the decision: the
    /// look-alike's window is decided background, the taught buoy is still found (window scan
    /// and pyramid), and the background itself is never reported. (A window a little larger than
    /// the look-alike is still nearer a scaled copy of the taught buoy, the same red buoy: the
    /// scan still reports it; docs/EVALUATION.md.)
    #[test]
    fn a_background_label_claims_the_look_alike() {
        let frames = [harbour_frame_with(1)];
        for mode in [
            crate::sampling::SamplingMode::Scan,
            crate::sampling::SamplingMode::Pyramid,
        ] {
            let mut config = Preset::Default.config();
            config.sampling.mode = mode;
            let taught = teach_frames(&frames, &config, &BOXES_ONLY).unwrap();
            let mut cognizers = taught.cognizers(&config.features, &config.cognition).unwrap();
            let before = false_boxes(&frames[0], &cognizers, &config);
            assert!(!before.is_empty(), "{mode:?}: the look-alike is found before");
            let mut ground = Cognizer::new(crate::cognition::BACKGROUND_LABEL, config.features);
            for d in &before {
                let made = one_box::samples_from_box(&frames[0].image, d.rect, &config.features).unwrap();
                let v: Vec<_> = made.iter().map(|m| m.features.clone()).collect();
                ground.learn_session(&v, &config.cognition).unwrap();
            }
            for e in cognizers[0].extents.clone() {
                ground.add_extent(e);
            }
            cognizers.push(ground);
            resolve_conflicts(&mut cognizers, &[], &config.cognition);
            let dets = detect(&frames[0].image, &cognizers, &config.sampling, &config.recognition).unwrap();
            assert!(
                dets.iter().all(|d| d.label != crate::cognition::BACKGROUND_LABEL),
                "{mode:?}: {dets:?}"
            );
            // The mined window itself is decided background.
            let recognizer = crate::recognition::Recognizer::new(&cognizers, &config.recognition).unwrap();
            for b in &before {
                let f = crate::features::extract_sample(&frames[0].image, b.rect, &config.features).unwrap();
                let (best, _) = recognizer.best_exponent(&f).unwrap().unwrap();
                assert_eq!(cognizers[best].label, crate::cognition::BACKGROUND_LABEL, "{mode:?}");
            }
            assert!(
                dets.iter().any(|d| d.rect.iou(&frames[0].boxes[0].rect) >= 0.5),
                "{mode:?}: the taught buoy is still found: {dets:?}"
            );
        }
    }

    /// Near misses lie next to their box, inside the frame, overlapping it by less than
    /// [`NEAR_MISS_IOU`] but overlapping it; they are round 0's counter-examples.
    #[test]
    fn near_misses_are_counter_examples_next_to_each_box() {
        let config = Preset::Default.config();
        let frame = harbour_frame();
        let taught = &frame.boxes[0];
        let near = near_misses(&frame, taught);
        assert!(near.len() >= 5, "{near:?}");
        for r in &near {
            assert!(r.fits(frame.image.width(), frame.image.height()));
            let iou = r.iou(&taught.rect);
            assert!(iou > 0.0 && iou < NEAR_MISS_IOU, "{r} IoU {iou}");
        }
        let mining = MiningConfig {
            near_misses: true,
            ..BOXES_ONLY
        };
        let t = teach_frames(std::slice::from_ref(&frame), &config, &mining).unwrap();
        let zero: Vec<_> = t.mined.iter().filter(|m| m.round == 0).collect();
        assert_eq!(zero.len(), 1);
        let per_box: usize = frame.boxes.iter().map(|b| near_misses(&frame, b).len()).sum();
        assert_eq!(zero[0].samples.len(), per_box);
        // The taught buoy is still found.
        let cognizers = t.cognizers(&config.features, &config.cognition).unwrap();
        let dets = detect(&frame.image, &cognizers, &config.sampling, &config.recognition).unwrap();
        assert!(dets.iter().any(|d| d.rect.iou(&taught.rect) >= 0.5), "{dets:?}");
    }

    #[test]
    fn frames_without_a_box_are_refused() {
        let mut frame = harbour_frame();
        frame.boxes.clear();
        let err = teach_frames(&[frame], &Preset::Default.config(), &MiningConfig::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("holds a box"), "{err}");
    }
}
