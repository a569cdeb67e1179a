//! Learning while running (the paper's entities "learnt by a cognition process
//! incrementally in real-time"): which of a stream's detections are learnt as new appearances
//! of their entity. The caller commits each as a training session of its knowledge base (one
//! transaction, undone with `kb forget --session`) and hands the runner the new cognizers
//! ([`crate::Runner::taking_updates`]).
//!
//! What is new is the *size*: an entity the robot approaches or leaves grows or shrinks past the
//! sizes it was taught at (a scan looks for it from 0.5x to 2x of each), and a session taught
//! at the new size keeps it in reach. Guards against drift, each because a wrong sample teaches
//! the entity the background:
//! - A track is *confirmed* after [`DEFAULT_CONFIRM_FRAMES`] frames in a row in which it was seen
//!   at a possibility of at least [`DEFAULT_CONFIDENT`] with its match accepted. A frame whose match was
//!   rejected (or that has no 3D) breaks the streak and is never learnt from.
//! - Only a size the entity does not know is learnt (none of its taught sizes within
//!   [`cogstereo::cognition::EXTENT_TOLERANCE`] on both sides). A lower possibility is not taken
//!   for novelty: on EuRoC the detections recognised below 0.9 were mostly the board's box set
//!   off by 5-10 px, and learning them (6 sessions) brought 7 false detections and 2 misses in 95
//!   frames, where the stream had none.
//! - At most [`DEFAULT_MAX_SESSIONS`] sessions per stream, and after one is learnt the track must
//!   be confirmed again.
//! - The new size must be the one the track's depth predicts. A pinhole camera sees an entity's
//!   width times its depth (w·Z, h·Z) stay the same as it comes and goes; a lesson's must be within
//!   [`DEFAULT_SIZE_AT_DEPTH_TOLERANCE`] of the mean of the track's detections at sizes its
//!   entity knows. A box that outgrew its entity (the buoy's water around it) is not; a track never
//!   seen at a known size has nothing to compare with and is not learnt from.
//! - The new box must keep the track's aspect: its w / h within [`DEFAULT_ASPECT_TOLERANCE`] of
//!   the track's at known sizes. The depth does not change an entity's aspect, and each side's
//!   size-at-depth tolerance alone lets it change by up to 1.4² (the synthetic buoy was learnt
//!   from boxes 14 x 19 and 18 x 25, taking in its reflection, and then found as tall boxes that
//!   miss it).
//! - Only an upright detection is learnt: a lesson is the box as it is, and a board found turned a
//!   quarter (a chessboard's cells look alike turned) would teach its entity lying on its side.

use crate::runner::TrackedDetection;
use crate::stream::FrameLine;
use cogstereo::image::QuarterTurn;
use cogstereo::recognition::Possibility;
use cogstereo::tracking::TrackId;
use cogstereo::{Extent, Rect};
use serde::Serialize;
use std::collections::BTreeMap;

/// Frames in a row a track must be seen, recognised and matched (accepted) before its
/// appearance is learnt.
pub const DEFAULT_CONFIRM_FRAMES: usize = 10;
/// A detection counts towards a track's confirmation from this possibility up: clear of p_min
/// (0.5). Not higher: the synthetic buoy that approaches from 24 to 9 m is recognised at 0.65-0.9
/// as it outgrows its taught size, so at 0.9 it was never confirmed and nothing was learnt.
pub const DEFAULT_CONFIDENT: f64 = 0.6;
/// Sessions learnt over one stream, at most.
pub const DEFAULT_MAX_SESSIONS: usize = 8;
/// How far a lesson's size times depth may be from its track's, as a factor (each side). A
/// scan's box is refined to about a tenth of its size, Z is good to a few percent, and an
/// approaching entity's box takes in more of what is around it: the synthetic buoy's boxes at
/// 10-14 m are 1.2-1.35 times as tall as its taught one at depth, and learning them keeps it found
/// (1.25 lost 5 of its last 40 frames).
pub const DEFAULT_SIZE_AT_DEPTH_TOLERANCE: f64 = 1.4;
/// How far a lesson's aspect (w / h) may be from its track's, as a factor (each side): what is
/// left when the depth's share of the size, common to both sides, is taken out. A scan refines
/// each side to about a tenth; on the synthetic buoy 1.2 and 1.3 learn the same sessions.
pub const DEFAULT_ASPECT_TOLERANCE: f64 = 1.25;
/// A track's size at depth is forgotten after this many frames without a detection of it.
const FORGET_AFTER_FRAMES: usize = 300;

/// Parameters of [`OnlineLearner`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineConfig {
    pub confirm_frames: usize,
    pub confident: f64,
    pub max_sessions: usize,
    pub size_at_depth_tolerance: f64,
    pub aspect_tolerance: f64,
}

impl Default for OnlineConfig {
    fn default() -> Self {
        Self {
            confirm_frames: DEFAULT_CONFIRM_FRAMES,
            confident: DEFAULT_CONFIDENT,
            max_sessions: DEFAULT_MAX_SESSIONS,
            size_at_depth_tolerance: DEFAULT_SIZE_AT_DEPTH_TOLERANCE,
            aspect_tolerance: DEFAULT_ASPECT_TOLERANCE,
        }
    }
}

/// One appearance to learn: a confirmed track's box in one frame's left image.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Appearance {
    pub frame: usize,
    pub track: TrackId,
    pub label: String,
    pub rect: Rect,
    /// How well the entity recognised it.
    pub possibility: Possibility,
}

/// Watches the tracks of a stream and says which appearances to learn (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct OnlineLearner {
    config: OnlineConfig,
    /// Each track's frames in a row seen with an accepted match (since its last lesson).
    streak: BTreeMap<TrackId, usize>,
    /// Each track's size at depth, from its detections at known sizes.
    sizes: BTreeMap<TrackId, SizeAtDepth>,
    chosen: usize,
}

/// The mean of ln(w·Z) and ln(h·Z) over a track's detections at known sizes.
#[derive(Debug, Clone, Copy, Default)]
struct SizeAtDepth {
    ln_w: f64,
    ln_h: f64,
    n: usize,
    last_frame: usize,
}

/// ln(w·Z), ln(h·Z) of a detection with a positive depth.
fn ln_size_at_depth(d: &TrackedDetection) -> Option<(f64, f64)> {
    let z = d.point?.z;
    (z > 0.0 && z.is_finite()).then(|| ((d.rect.w as f64 * z).ln(), (d.rect.h as f64 * z).ln()))
}

impl SizeAtDepth {
    fn add(&mut self, (w, h): (f64, f64), frame: usize) {
        let n = self.n as f64;
        self.ln_w = (self.ln_w * n + w) / (n + 1.0);
        self.ln_h = (self.ln_h * n + h) / (n + 1.0);
        self.n += 1;
        self.last_frame = frame;
    }

    /// Whether a box's size at depth is within `tolerance` of the mean on each side, and its
    /// aspect within `aspect`.
    fn agrees(&self, (w, h): (f64, f64), tolerance: f64, aspect: f64) -> bool {
        let t = tolerance.ln();
        self.n > 0
            && (w - self.ln_w).abs() <= t
            && (h - self.ln_h).abs() <= t
            && ((w - h) - (self.ln_w - self.ln_h)).abs() <= aspect.ln()
    }
}

impl OnlineLearner {
    pub fn new(config: OnlineConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// The appearances of `line` to learn now; `knows(label, size)` says whether an entity was
    /// taught at about that size. A track that `line` does not show confidently with an accepted
    /// match starts its streak again.
    pub fn observe(&mut self, line: &FrameLine, knows: &dyn Fn(&str, Extent) -> bool) -> Vec<Appearance> {
        let mut streak = BTreeMap::new();
        let mut learn = Vec::new();
        let confident =
            |d: &&TrackedDetection| d.accepted && d.point.is_some() && d.possibility.0 >= self.config.confident;
        for d in line.detections.iter().filter(confident) {
            let seen = self.streak.get(&d.track).copied().unwrap_or(0) + 1;
            let novel = !knows(&d.label, Extent::new(d.rect.w, d.rect.h));
            let upright = d.turn == QuarterTurn::None;
            let size = ln_size_at_depth(d);
            match size {
                Some(size) if !novel && upright => self.sizes.entry(d.track).or_default().add(size, line.frame),
                _ => {
                    if let Some(s) = self.sizes.get_mut(&d.track) {
                        s.last_frame = line.frame;
                    }
                }
            }
            let predicted = size.is_some_and(|size| {
                self.sizes
                    .get(&d.track)
                    .is_some_and(|s| s.agrees(size, self.config.size_at_depth_tolerance, self.config.aspect_tolerance))
            });
            if seen >= self.config.confirm_frames
                && novel
                && upright
                && predicted
                && self.chosen < self.config.max_sessions
            {
                self.chosen += 1;
                learn.push(Appearance {
                    frame: line.frame,
                    track: d.track,
                    label: d.label.clone(),
                    rect: d.rect,
                    possibility: d.possibility,
                });
                streak.insert(d.track, 0);
            } else {
                streak.insert(d.track, seen.min(self.config.confirm_frames));
            }
        }
        self.streak = streak;
        self.sizes
            .retain(|_, s| line.frame.saturating_sub(s.last_frame) <= FORGET_AFTER_FRAMES);
        learn
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cogstereo::Point3;

    /// Taught at 20 x 20 only.
    fn knows(_: &str, e: Extent) -> bool {
        e.w.max(20) * 4 <= e.w.min(20) * 5 && e.h.max(20) * 4 <= e.h.min(20) * 5
    }

    /// Track `track` seen at 30 x 30 and 10 m, a size the entity was not taught at (at 15 m it
    /// would be 20 x 20, the taught size).
    fn seen(track: u64, p: f64, accepted: bool) -> TrackedDetection {
        TrackedDetection {
            track: TrackId(track),
            label: "buoy".into(),
            rect: Rect::new(10, 10, 30, 30),
            possibility: Possibility(p),
            disparity: Some(5.0),
            match_possibility: Some(Possibility(0.8)),
            match_rect: None,
            accepted,
            point: Some(Point3 {
                x: 0.0,
                y: 0.0,
                z: 10.0,
            }),
            turn: QuarterTurn::None,
            followed: false,
        }
    }

    /// Track `track` at its taught size, 20 x 20 at 15 m: what its lessons' sizes are held to.
    fn at_taught_size(track: u64) -> TrackedDetection {
        let d = seen(track, 0.95, true);
        TrackedDetection {
            rect: Rect::new(10, 10, 20, 20),
            point: d.point.map(|p| Point3 { z: 15.0, ..p }),
            ..d
        }
    }

    /// A learner that saw tracks 1 and 2 at their taught size once, three frames before frame 0
    /// (their streaks broken since).
    fn primed(config: OnlineConfig) -> OnlineLearner {
        let mut l = OnlineLearner::new(config);
        assert!(l
            .observe(&line(0, vec![at_taught_size(1), at_taught_size(2)]), &knows)
            .is_empty());
        assert!(l.observe(&line(0, vec![]), &knows).is_empty());
        l
    }

    fn line(frame: usize, detections: Vec<TrackedDetection>) -> FrameLine {
        FrameLine {
            frame,
            time: None,
            detections,
            partner: None,
            no_3d: None,
        }
    }

    fn config() -> OnlineConfig {
        OnlineConfig {
            confirm_frames: 3,
            confident: 0.9,
            max_sessions: 2,
            size_at_depth_tolerance: DEFAULT_SIZE_AT_DEPTH_TOLERANCE,
            aspect_tolerance: DEFAULT_ASPECT_TOLERANCE,
        }
    }

    #[test]
    fn a_track_is_learnt_once_confirmed_and_then_confirmed_again() {
        let mut l = primed(config());
        let learnt: Vec<usize> = (0..7)
            .filter(|&f| !l.observe(&line(f, vec![seen(1, 0.95, true)]), &knows).is_empty())
            .collect();
        assert_eq!(learnt, [2, 5]);
    }

    #[test]
    fn a_rejected_match_breaks_the_streak_and_is_never_learnt() {
        let mut l = primed(config());
        let accepted = [true, true, false, true, true, false, true, true, true];
        let learnt: Vec<usize> = accepted
            .iter()
            .enumerate()
            .filter(|&(f, &a)| !l.observe(&line(f, vec![seen(1, 0.95, a)]), &knows).is_empty())
            .map(|(f, _)| f)
            .collect();
        assert_eq!(learnt, [8]);
    }

    #[test]
    fn a_missed_frame_breaks_the_streak() {
        let mut l = primed(config());
        assert!(l.observe(&line(0, vec![seen(1, 0.95, true)]), &knows).is_empty());
        assert!(l.observe(&line(1, vec![seen(1, 0.95, true)]), &knows).is_empty());
        assert!(l.observe(&line(2, vec![]), &knows).is_empty());
        assert!(l.observe(&line(3, vec![seen(1, 0.95, true)]), &knows).is_empty());
        assert!(l.observe(&line(4, vec![seen(1, 0.95, true)]), &knows).is_empty());
        assert_eq!(l.observe(&line(5, vec![seen(1, 0.95, true)]), &knows).len(), 1);
    }

    #[test]
    fn known_sizes_doubtful_detections_and_the_session_limit_stop_learning() {
        let mut l = primed(config());
        let taught_size = TrackedDetection {
            rect: Rect::new(10, 10, 22, 19),
            ..seen(1, 0.95, true)
        };
        let known = (0..10).flat_map(|f| l.observe(&line(f, vec![taught_size.clone()]), &knows));
        assert_eq!(known.count(), 0);
        let mut l = primed(config());
        let doubtful = (0..10).flat_map(|f| l.observe(&line(f, vec![seen(1, 0.8, true)]), &knows));
        assert_eq!(doubtful.count(), 0);
        let mut l = primed(config());
        let two = |f| line(f, vec![seen(1, 0.95, true), seen(2, 0.92, true)]);
        assert_eq!((0..30).flat_map(|f| l.observe(&two(f), &knows)).count(), 2);
    }

    #[test]
    fn a_size_or_aspect_the_depth_does_not_predict_a_turned_box_and_an_unknown_track_are_not_learnt() {
        // Lessons from ten frames of `d`, on a learner that saw tracks 1 and 2 at their taught size.
        let lessons = |d: TrackedDetection| {
            let mut l = primed(config());
            (0..10)
                .flat_map(|f| l.observe(&line(f, vec![d.clone()]), &knows))
                .count()
        };
        let sized = |w: usize| TrackedDetection {
            rect: Rect::new(10, 10, w, w),
            ..seen(1, 0.95, true)
        };
        // 44 x 44 at 10 m is 440 px·m, half as much again as the taught 300: the box outgrew
        // the entity.
        assert_eq!(lessons(sized(44)), 0);
        // 34 x 34 is 340, within the tolerance: learnt at frames 2 and 5 (confirmed again).
        assert_eq!(lessons(sized(34)), 2);
        // 28 x 40 (280 and 400 px·m) is within it on each side, but its aspect is 0.7 where the
        // track's is 1: a box taller than its entity.
        let tall = TrackedDetection {
            rect: Rect::new(10, 10, 28, 40),
            ..seen(1, 0.95, true)
        };
        assert_eq!(lessons(tall), 0);
        // 32 x 36 keeps the aspect within 1.25.
        let near = TrackedDetection {
            rect: Rect::new(10, 10, 32, 36),
            ..seen(1, 0.95, true)
        };
        assert_eq!(lessons(near), 2);
        let turned = TrackedDetection {
            turn: QuarterTurn::Clockwise,
            ..seen(1, 0.95, true)
        };
        assert_eq!(lessons(turned), 0);
        // Track 3 was never seen at a known size.
        assert_eq!(lessons(seen(3, 0.95, true)), 0);
    }
}
