//! The pipeline on every frame of a stream: detection (narrowed to where the tracks were, wider
//! where that finds nothing, and a periodic full scan), matching on the pair rectified with maps computed once
//! per stream, 3D, and the tracker.

use cogstereo::cognition::Cognizer;
use cogstereo::geometry::{RectifyConfig, StereoRig};
use cogstereo::image::{QuarterTurn, CHANNELS};
use cogstereo::matching::rig::{Rectifier, RigMatch, RigMatcher};
use cogstereo::matching::zncc::GreyIntegral;
use cogstereo::matching::{MatchConfig, MatchMethod};
use cogstereo::pipeline::PipelineConfig;
use cogstereo::recognition::scan::NearScan;
use cogstereo::recognition::{detect, detect_tracked, detect_within, Detection, Possibility, Suppression};
use cogstereo::tracking::{
    grown, Appearance, AppearanceConfig, DisparityWindow, Observation, SearchRegion, TrackId, Tracker, TrackerConfig,
};
use cogstereo::{ColorImage, Error, Point3, Rect, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod appearance;

pub use appearance::REANCHOR_TOLERANCE;

/// A full scan runs at least every this many frames, to find entities that no track follows
/// yet (a second buoy of a tracked label coming into view).
pub const DEFAULT_FULL_SCAN_EVERY: usize = 10;

/// A track not found in its search region is looked for in that region grown by this share of
/// its size on every side (three times as wide and high), before the periodic full scan.
pub const LOST_MARGIN: f64 = 1.0;

/// A detection overlapping a box a track's appearance found (IoU at least this, same label) is
/// that track's entity seen again: the followed box stands for it.
pub const FOLLOWED_OVERLAP: f64 = 0.3;

/// The stream's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamConfig {
    pub pipeline: PipelineConfig,
    pub tracker: TrackerConfig,
    /// See [`DEFAULT_FULL_SCAN_EVERY`]; 0 or 1: a full scan on every frame.
    pub full_scan_every: FullScanEvery,
    /// Tracks follow their own appearance where no detection continues them
    /// ([`cogstereo::tracking::appearance`]); `None`: a track is seen only where it is detected.
    pub appearance: Option<AppearanceConfig>,
    /// A track's region (and the wider one where it was not found) is scanned at these scales
    /// of its last box (a window scan; top-down sampling, the paper preset's, has no scales):
    /// between two frames an entity moves farther than it grows. `None`: at every taught size,
    /// 0.5x-2x. Entities no track follows are found by the full scans, at every taught size.
    pub near_scan: Option<NearScan>,
}

impl Default for StreamConfig {
    fn default() -> Self {
        Self {
            pipeline: PipelineConfig::default(),
            tracker: TrackerConfig::default(),
            full_scan_every: FullScanEvery::default(),
            appearance: None,
            near_scan: Some(NearScan::default()),
        }
    }
}

impl StreamConfig {
    /// The configuration for a monocular source (no 3D to confirm a detection with): tracks
    /// follow their appearance, with its defaults unless set.
    pub fn monocular(mut self) -> Self {
        self.appearance.get_or_insert_with(AppearanceConfig::default);
        self
    }
}

/// How often a full scan runs although the tracks were found where they were.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FullScanEvery(pub usize);

impl Default for FullScanEvery {
    fn default() -> Self {
        Self(DEFAULT_FULL_SCAN_EVERY)
    }
}

/// One detection of a frame, tracked, matched and located.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackedDetection {
    pub track: TrackId,
    pub label: String,
    /// In the left image as the source delivers it (raw pixels for a raw source).
    pub rect: Rect,
    pub possibility: Possibility,
    /// The rectified disparity; `None` when the window could not be matched (outside the
    /// rectified view).
    pub disparity: Option<f64>,
    pub match_possibility: Option<Possibility>,
    /// The matched window in the right image as the source delivers it (raw pixels for a raw
    /// source); `None` when the window could not be matched.
    pub match_rect: Option<Rect>,
    pub accepted: bool,
    /// `[X, Y, Z]` in the raw left camera's optical frame, in the calibration's units.
    pub point: Option<Point3>,
    /// How the entity is turned in the box, relative to how it was taught; in JSON `turned`, in
    /// degrees anticlockwise, only when turned (as `detect` writes it).
    #[serde(
        rename = "turned",
        serialize_with = "turn_degrees",
        skip_serializing_if = "is_upright"
    )]
    pub turn: QuarterTurn,
    /// Found by its track's appearance, not by detection (`possibility` is then the window's
    /// correlation with the track's template); in JSON only when true.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub followed: bool,
}

fn turn_degrees<S: serde::Serializer>(turn: &QuarterTurn, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_i32(turn.degrees())
}

fn is_upright(turn: &QuarterTurn) -> bool {
    *turn == QuarterTurn::None
}

/// What one frame gave.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameReport {
    pub detections: Vec<TrackedDetection>,
    /// Whether the whole image was scanned (else only the tracks' regions).
    pub full_scan: bool,
    /// How long each stage of [`Runner::process`] took (the stream adds decode and output).
    pub times: StageTimes,
}

/// Milliseconds of a [`Duration`].
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The time one frame spent in each stage, in ms, measured inside the stream loop
/// (`cogstereo bench --stream` reports them). Detection runs beside the rectification and the
/// matcher's tables (`rayon::join`): with one thread they run one after the other and the stages
/// add up to the total; with more they overlap.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageTimes {
    /// Reading and decoding both images (on the reader thread, beside the previous frame).
    pub decode_ms: f64,
    /// Undistorting and rectifying a raw pair with the stream's maps (0 for a rectified one).
    pub rectify_ms: f64,
    /// Detection: the tracks' regions, and the full scan when it runs.
    pub detect_ms: f64,
    /// Matching: the matcher's tables of both images, then every detection's window.
    pub match_ms: f64,
    /// The part of `match_ms` that builds the matcher's tables (the rest matches the windows).
    pub match_tables_ms: f64,
    /// The tracker's update.
    pub track_ms: f64,
    /// What the caller does with the frame (printing, overlays, MCAP).
    pub output_ms: f64,
    /// From asking for the frame (waiting for the reader included) to the end of its output.
    pub total_ms: f64,
}

/// The per-frame pipeline of one stream, with its tracks.
pub struct Runner<'c> {
    /// Borrowed by `run`; owned by a server whose knowledge base changes while it runs.
    cognizers: Cow<'c, [Cognizer]>,
    /// The cognizers of each label, for the searches of one track: a track's region is scanned
    /// for its own label only.
    by_label: BTreeMap<String, Vec<Cognizer>>,
    rig: Option<StereoRig>,
    config: StreamConfig,
    /// The frame size of the stream, from its first frame.
    size: Option<(usize, usize)>,
    /// A raw rig's rectification, built for the first frame's size and kept.
    rectifier: Option<Arc<Rectifier>>,
    tracker: Tracker,
    since_full: usize,
    /// New cognizers handed in while the stream runs, taken before the next frame.
    updates: CognizerUpdates,
    /// Each live track's appearance, where [`StreamConfig::appearance`] is set.
    appearances: BTreeMap<TrackId, Appearance>,
    /// The camera's noise sigma per channel, estimated on the last full-scan frame and handed
    /// to the matchers of the frames between (voting weighs each window's contrast against it).
    noise: Option<[f64; CHANNELS]>,
    /// The last frame's rectified images, which the next frame is rectified into.
    spare: Option<(ColorImage, ColorImage)>,
}

/// Where a caller that learns while the stream runs (`--learn-online`) puts the knowledge base's
/// new cognizers for the [`Runner`] to take before its next frame; the tracks go on.
pub type CognizerUpdates = Arc<Mutex<Option<Vec<Cognizer>>>>;

/// The cognizers of each label.
fn by_label(cognizers: &[Cognizer]) -> BTreeMap<String, Vec<Cognizer>> {
    let mut by_label: BTreeMap<String, Vec<Cognizer>> = BTreeMap::new();
    for c in cognizers {
        by_label.entry(c.label.clone()).or_default().push(c.clone());
    }
    by_label
}

/// What matches the windows of one frame: a stereo pair's [`RigMatcher`], or the pair of two
/// views of a moving camera (`crate::monocular`).
pub trait WindowMatcher: Sync {
    /// Matches one window of the frame over the full disparity range.
    fn match_window(&self, rect: Rect) -> Result<RigMatch>;
    /// Matches it over disparities `0..=max_d` only (a tracked entity's narrowed search).
    fn match_window_up_to(&self, rect: Rect, max_d: usize) -> Result<RigMatch>;
    /// The left camera's noise sigma per channel that the matcher weighs contrast against,
    /// estimated on this frame if not handed in; `None`: none (too small, or not measured).
    fn noise_sigma(&self) -> Option<[f64; CHANNELS]> {
        None
    }
    /// Takes the noise estimated on an earlier frame of the stream instead of estimating it.
    fn reuse_noise_sigma(&self, _sigma: [f64; CHANNELS]) {}
    /// The images the matcher made (a raw pair rectified), for the next frame to be written
    /// into; `None`: none.
    fn into_images(self) -> Option<(ColorImage, ColorImage)>
    where
        Self: Sized,
    {
        None
    }
}

impl WindowMatcher for RigMatcher<'_> {
    fn noise_sigma(&self) -> Option<[f64; CHANNELS]> {
        self.matcher().noise_sigma()
    }

    fn reuse_noise_sigma(&self, sigma: [f64; CHANNELS]) {
        self.matcher().reuse_noise_sigma(sigma);
    }

    fn into_images(self) -> Option<(ColorImage, ColorImage)> {
        RigMatcher::into_images(self)
    }

    fn match_window(&self, rect: Rect) -> Result<RigMatch> {
        RigMatcher::match_window(self, rect, None)
    }

    fn match_window_up_to(&self, rect: Rect, max_d: usize) -> Result<RigMatch> {
        RigMatcher::match_window_up_to(self, rect, None, max_d)
    }
}

/// The matcher of a stereo pair (a raw pair rectified first with the stream's `rectifier`, into
/// the `spare` images of the frame before), and the time the rectification took.
fn stereo_matcher<'a>(
    left: &'a ColorImage,
    right: &'a ColorImage,
    rectifier: Option<Arc<Rectifier>>,
    rig: Option<&StereoRig>,
    config: MatchConfig,
    spare: Option<(ColorImage, ColorImage)>,
) -> Result<(RigMatcher<'a>, Duration)> {
    match rectifier {
        Some(r) => {
            let start = Instant::now();
            let (l, rr) = r.rectify_pair_reusing(left, right, spare)?;
            let rectify = start.elapsed();
            Ok((RigMatcher::rectified(l, rr, r, config)?, rectify))
        }
        None => Ok((RigMatcher::new(left, right, rig, config)?, Duration::ZERO)),
    }
}

/// A detection and the disparities its track expects.
struct Found {
    detection: Detection,
    expected: Option<DisparityWindow>,
    /// Placed on the taught samples where a track's template also found the entity: it stands
    /// for the entity in the template's place ([`AppearanceConfig::reanchor`]).
    anchors: bool,
}

impl<'c> Runner<'c> {
    pub fn new(cognizers: &'c [Cognizer], rig: Option<StereoRig>, config: StreamConfig) -> Self {
        Self::with(Cow::Borrowed(cognizers), rig, config)
    }

    /// [`Runner::new`] owning its cognizers.
    pub fn owned(cognizers: Vec<Cognizer>, rig: Option<StereoRig>, config: StreamConfig) -> Runner<'static> {
        Runner::with(Cow::Owned(cognizers), rig, config)
    }

    fn with(cognizers: Cow<'c, [Cognizer]>, rig: Option<StereoRig>, config: StreamConfig) -> Self {
        Self {
            by_label: by_label(&cognizers),
            cognizers,
            rig,
            tracker: Tracker::new(config.tracker),
            config,
            size: None,
            rectifier: None,
            since_full: 0,
            updates: CognizerUpdates::default(),
            appearances: BTreeMap::new(),
            noise: None,
            spare: None,
        }
    }

    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The runner taking new cognizers from `updates` (a slot the caller made first and keeps a
    /// clone of; see [`CognizerUpdates`]).
    pub fn taking_updates(mut self, updates: CognizerUpdates) -> Self {
        self.updates = updates;
        self
    }

    /// Takes the cognizers handed in since the last frame, if any.
    fn take_updates(&mut self) {
        // A caller that panicked while holding the slot handed in nothing usable.
        let new = self.updates.lock().ok().and_then(|mut slot| slot.take());
        if let Some(cognizers) = new {
            self.update(cognizers);
        }
    }

    /// Swaps in the knowledge base's new cognizers, the one way a stream's knowledge changes
    /// (directly, or through [`Runner::taking_updates`]'s slot before the next frame). The tracks
    /// go on and their ids continue; a track of a label the new cognizers lack ends.
    pub fn update(&mut self, cognizers: Vec<Cognizer>) {
        self.by_label = by_label(&cognizers);
        let known = &self.by_label;
        self.tracker.retain_labels(|label| known.contains_key(label));
        let live: Vec<TrackId> = self.tracker.tracks().iter().map(|t| t.id).collect();
        self.appearances.retain(|id, _| live.contains(id));
        self.cognizers = Cow::Owned(cognizers);
    }

    /// The cognizers the runner detects with.
    pub fn cognizers(&self) -> &[Cognizer] {
        &self.cognizers
    }

    /// The matcher's configuration.
    pub fn matching_config(&self) -> MatchConfig {
        self.config.pipeline.matching
    }

    /// Checks a frame's size against the stream's: the first frame sets it; a later frame of
    /// another size is refused (the maps are for one size).
    pub fn check_size(&mut self, left: &ColorImage) -> Result<()> {
        self.prepare(left)
    }

    /// The stream's frame size and rectification: set by the first frame; a later frame of
    /// another size is refused (the maps are for one size).
    fn prepare(&mut self, left: &ColorImage) -> Result<()> {
        let size = (left.width(), left.height());
        match self.size {
            Some(s) if s != size => Err(Error::InvalidParameter {
                name: "frame size",
                reason: format!(
                    "the stream's frames are {}x{} but this one is {}x{}",
                    s.0, s.1, size.0, size.1
                ),
            }),
            Some(_) => Ok(()),
            None => {
                if let Some(raw) = self.rig.as_ref().filter(|r| !r.is_rectified()) {
                    let r = Rectifier::new(raw, size.0, size.1, &RectifyConfig::default())?;
                    self.rectifier = Some(Arc::new(r));
                }
                self.size = Some(size);
                Ok(())
            }
        }
    }

    /// The cognizers of `label` (none for a label the knowledge base lacks).
    fn own(&self, label: &str) -> &[Cognizer] {
        self.by_label.get(label).map_or(&[], Vec::as_slice)
    }

    /// Detection of the entity of track region `r` (its own label) inside `within` (its region,
    /// or a wider one): near its last size where [`StreamConfig::near_scan`] says so.
    fn find_track(&self, left: &ColorImage, r: &SearchRegion, within: Rect) -> Result<Vec<Detection>> {
        let (sampling, recognition) = (&self.config.pipeline.sampling, &self.config.pipeline.recognition);
        let own = self.own(&r.label);
        match self.config.near_scan {
            Some(scan) => detect_tracked(left, within, r.last, scan, own, sampling, recognition),
            None => detect_within(left, within, Some(r.last), own, sampling, recognition),
        }
    }

    /// Detection: each track's region, for its own label; a wider region for a track its
    /// region did not show; the whole image for every label when no track runs or a full scan
    /// is due (`regions` is then empty).
    fn find(&self, left: &ColorImage, regions: &[SearchRegion]) -> Result<(Vec<Found>, bool)> {
        let (sampling, recognition) = (&self.config.pipeline.sampling, &self.config.pipeline.recognition);
        let narrowed: Vec<(usize, Vec<Detection>)> = regions
            .par_iter()
            .enumerate()
            .map(|(i, r)| {
                let found = self.find_track(left, r, r.rect)?;
                Ok((i, found.into_iter().filter(|d| d.label == r.label).collect()))
            })
            .collect::<Result<_>>()?;
        // A track not found in its region is looked for at once in a region [`LOST_MARGIN`]
        // wider, with its own label only: the entity moved faster than the tracker predicted.
        // Labels no track follows wait for the periodic full scan. Before, either made every
        // frame a full scan of every entity: with 10 entities at 752 x 480, seconds per frame
        // while one was out of view.
        let full = regions.is_empty();
        let mut all: Vec<Detection> = narrowed.iter().flat_map(|(_, d)| d.iter().cloned()).collect();
        if full {
            all.extend(detect(left, &self.cognizers, sampling, recognition)?);
        }
        let widened: Vec<Vec<Detection>> = narrowed
            .par_iter()
            .filter(|(_, d)| d.is_empty())
            .filter_map(|(i, _)| {
                let r = &regions[*i];
                grown(r.rect, LOST_MARGIN, left.width(), left.height()).map(|wide| (r, wide))
            })
            .map(|(r, wide)| self.find_track(left, r, wide))
            .collect::<Result<_>>()?;
        all.extend(widened.into_iter().flatten());
        let kept = Suppression::scan(recognition).apply(all);
        let found = kept
            .into_iter()
            .map(|detection| {
                let expected = narrowed
                    .iter()
                    .find(|(_, ds)| {
                        ds.iter()
                            .any(|d| d.rect == detection.rect && d.label == detection.label)
                    })
                    .and_then(|(i, _)| regions[*i].disparity);
                Found {
                    detection,
                    expected,
                    anchors: false,
                }
            })
            .collect();
        Ok((found, full))
    }

    /// Matches a detection up to the far end of its track's disparity window, and over the full
    /// range when that match is not accepted or lies outside the window (the entity moved
    /// nearer than the window reaches, or the narrowed range gave a wrong peak); `None` when
    /// the window cannot be matched at all.
    fn locate(matcher: &dyn WindowMatcher, found: &Found) -> Option<RigMatch> {
        let rect = found.detection.rect;
        if let Some(w) = found.expected {
            if let Ok(m) = matcher.match_window_up_to(rect, w.max_px()) {
                if m.matched.accepted && w.holds(m.matched.disparity) {
                    return Some(m);
                }
            }
        }
        matcher.match_window(rect).ok()
    }

    /// The whole pipeline on one frame. An error leaves the tracks as they were: the caller
    /// skips the frame.
    pub fn process(&mut self, left: &ColorImage, right: &ColorImage) -> Result<FrameReport> {
        left.check_same_size(right)?;
        self.prepare(left)?;
        let (rectifier, rig, config) = (self.rectifier.clone(), self.rig.clone(), self.config.pipeline.matching);
        let spare = self.spare.take();
        self.process_with(left, move || {
            stereo_matcher(left, right, rectifier, rig.as_ref(), config, spare).map(|(m, d)| (Some(m), d))
        })
    }

    /// The pipeline on one frame of a monocular source: detection and tracking, no 3D.
    pub fn process_monocular(&mut self, image: &ColorImage) -> Result<FrameReport> {
        self.prepare(image)?;
        self.process_with(image, || Ok((None::<RigMatcher<'_>>, Duration::ZERO)))
    }

    /// The pipeline on one frame whose windows `matcher` matches, built beside the detection
    /// (with the time of its rectification); no matcher: the detections have no match and no
    /// 3D. The frame's size must have been checked ([`Runner::check_size`]).
    pub fn process_with<M: WindowMatcher + Send>(
        &mut self,
        left: &ColorImage,
        matcher: impl FnOnce() -> Result<(Option<M>, Duration)> + Send,
    ) -> Result<FrameReport> {
        self.take_updates();
        let due = self.since_full + 1 >= self.config.full_scan_every.0;
        let regions = if due {
            Vec::new()
        } else {
            self.tracker.search_regions(left.width(), left.height())
        };
        // The matcher's tables do not depend on the detections: built while detecting.
        let this = &*self;
        let (found, matcher) = rayon::join(
            || {
                let start = Instant::now();
                this.find(left, &regions).map(|v| (v, start.elapsed()))
            },
            || {
                let start = Instant::now();
                matcher().map(|v| (v, start.elapsed()))
            },
        );
        let (((found, full_scan), detect), ((matcher, rectify), prepared)) = (found?, matcher?);
        let start = Instant::now();
        if let Some(m) = matcher
            .as_ref()
            .filter(|_| self.config.pipeline.matching.method == MatchMethod::Voting)
        {
            // The sensor's noise does not change from frame to frame: estimated on the full-scan
            // frames only (an exposure change shows within a few frames).
            match self.noise.filter(|_| !full_scan) {
                Some(sigma) => m.reuse_noise_sigma(sigma),
                None => self.noise = m.noise_sigma(),
            }
        }
        let matches: Vec<Option<RigMatch>> = match &matcher {
            Some(m) => found.par_iter().map(|f| Self::locate(m, f)).collect(),
            None => vec![None; found.len()],
        };
        let matched = start.elapsed();
        let start = Instant::now();
        let size = (left.width(), left.height());
        let frame = self
            .config
            .appearance
            .map(|_| GreyIntegral::new(left.grey(), size.0, size.1));
        let mut followed = frame.as_ref().map(|g| self.follow(g, size)).unwrap_or_default();
        let (mut found, mut matches) = (found, matches);
        if let Some(g) = &frame {
            self.reanchor(left, g, &mut followed, &mut found, &mut matches, matcher.as_ref())?;
        }
        // A track its appearance found keeps that box (unless a detection re-anchored it,
        // above): a detection on it would only move it.
        let (mut found, mut matches): (Vec<Found>, Vec<Option<RigMatch>>) = found
            .into_iter()
            .zip(matches)
            .filter(|(f, _)| {
                !followed.iter().any(|(label, fw, _)| {
                    *label == f.detection.label && fw.rect.iou(&f.detection.rect) >= FOLLOWED_OVERLAP
                })
            })
            .unzip();
        let mut observations: Vec<Observation> = found
            .iter()
            .zip(&matches)
            .map(|(f, m)| Observation {
                label: f.detection.label.clone(),
                rect: f.detection.rect,
                disparity: m.as_ref().filter(|m| m.matched.accepted).map(|m| m.matched.disparity),
            })
            .collect();
        let followed_matches: Vec<Option<RigMatch>> = followed
            .iter()
            .map(|(_, f, _)| matcher.as_ref().and_then(|m| m.match_window(f.rect).ok()))
            .collect();
        observations.extend(
            followed
                .iter()
                .zip(&followed_matches)
                .map(|((label, f, _), m)| Observation {
                    label: label.clone(),
                    rect: f.rect,
                    disparity: m.as_ref().filter(|m| m.matched.accepted).map(|m| m.matched.disparity),
                }),
        );
        let ids = self.tracker.update(&observations);
        self.place_new(left, &mut found, &mut matches, &ids, matcher.as_ref())?;
        self.since_full = if full_scan { 0 } else { self.since_full + 1 };
        let times = StageTimes {
            rectify_ms: ms(rectify),
            detect_ms: ms(detect),
            match_ms: ms(prepared.saturating_sub(rectify) + matched),
            match_tables_ms: ms(prepared.saturating_sub(rectify)),
            track_ms: ms(start.elapsed()),
            ..StageTimes::default()
        };
        let detected = found.into_iter().map(|f| {
            let d = f.detection;
            (d.label, d.rect, d.possibility, d.turn, false)
        });
        let followed = followed.into_iter().map(|(label, f, _)| {
            (
                label,
                f.rect,
                Possibility(f.score.clamp(0.0, 1.0)),
                QuarterTurn::None,
                true,
            )
        });
        let detections: Vec<TrackedDetection> = detected
            .chain(followed)
            .zip(matches.into_iter().chain(followed_matches))
            .zip(ids)
            .map(
                |(((label, rect, possibility, turn, followed), m), track)| TrackedDetection {
                    track,
                    label,
                    rect,
                    possibility,
                    disparity: m.as_ref().map(|m| m.matched.disparity),
                    match_possibility: m.as_ref().map(|m| m.matched.possibility),
                    match_rect: m.as_ref().map(|m| m.matched.match_rect),
                    accepted: m.as_ref().is_some_and(|m| m.matched.accepted),
                    point: m.and_then(|m| m.point),
                    turn,
                    followed,
                },
            )
            .collect();
        if let Some(frame) = &frame {
            self.adapt(frame, size, &detections);
        }
        self.spare = matcher.and_then(WindowMatcher::into_images);
        Ok(FrameReport {
            detections,
            full_scan,
            times,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cogstereo::tracking::TrackId;

    #[test]
    fn a_detection_says_it_was_turned_as_detect_does_and_only_then() {
        let mut d = TrackedDetection {
            track: TrackId(1),
            label: "board".into(),
            rect: Rect::new(1, 2, 3, 4),
            possibility: Possibility(0.9),
            disparity: None,
            match_possibility: None,
            match_rect: None,
            accepted: false,
            point: None,
            turn: QuarterTurn::None,
            followed: false,
        };
        let json = |d: &TrackedDetection| serde_json::to_value(d).unwrap_or_default();
        assert!(json(&d).get("turned").is_none(), "{}", json(&d));
        d.turn = QuarterTurn::Anticlockwise;
        assert_eq!(json(&d)["turned"], 90);
    }
}
