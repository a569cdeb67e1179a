//! Monocular streams: one moving camera with known poses.
//!
//! Each frame takes the pose at its timestamp from a TUM trajectory
//! ([`cogstereo::geometry::Trajectory::pose_at`]: the pose of that stamp, or the interpolation of
//! the poses around it within the tolerance); a frame without one is skipped with its reason.
//! Frame t is paired with the *latest earlier frame whose camera centre is at least
//! [`MonoConfig::min_baseline`] away*, among the last [`MonoConfig::history`] processed frames.
//! The two views form a stereo rig ([`cogstereo::geometry::motion_rig`]: frame t left, the partner
//! right, R and T from the poses), which is rectified and matched exactly as a raw stereo pair is
//! ([`RigMatcher`]); the detections are frame t's, found and tracked as in a stereo stream, and
//! each `point` is in the *world* frame of the poses.
//!
//! Frames without 3D still give their detections and tracks, with `point: null` and the reason
//! in the line's `no_3d`: the frames before any partner is far enough, and pairs whose motion
//! runs along the optical axis (the epipole in the image, where rectification degenerates).

pub mod source;

pub use source::MonoSource;

use crate::runner::{FrameReport, Runner, StreamConfig, WindowMatcher};
use crate::source::SkipReason;
use crate::stream::{drive, Event, FrameLine, Frames, Partner, Summary};
use cogstereo::cognition::Cognizer;
use cogstereo::geometry::{
    motion_rig, CameraCalibration, CameraPose, MotionRig, RectifyConfig, Trajectory, DEFAULT_POSE_TOLERANCE_S,
};
use cogstereo::matching::rig::{Rectifier, RigMatch, RigMatcher};
use cogstereo::tracking::Tracker;
use cogstereo::{ColorImage, Rect, Result};
use std::collections::VecDeque;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// The default `--min-baseline` (m): 0.1 m, about a stereo head's baseline (EuRoC's is 0.11 m),
/// so that a pair gives the depth resolution the matcher's defaults are tuned for (a 64-pixel
/// disparity range reaches down to f B / 64: 0.7 m for EuRoC's f = 458 px, and an object at 5 m
/// has about 9 px of disparity), while consecutive frames of a slowly moving camera still find a
/// partner within a second or so.
pub const DEFAULT_MIN_BASELINE_M: f64 = 0.1;

/// Earlier frames kept as possible partners. They are kept as 8-bit RGB: 30 frames of EuRoC's
/// 752 x 480 take 32 MiB. A camera too slow to move the baseline in this many frames gives no 3D
/// (and says so).
pub const DEFAULT_HISTORY_FRAMES: usize = 30;

/// A baseline this much (m) short of the minimum still counts: poses printed to a few digits make
/// a baseline of exactly the minimum come out a rounding error short.
const BASELINE_ROUNDING_M: f64 = 1e-9;

/// How a monocular stream pairs its frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonoConfig {
    /// The shortest baseline (in the poses' units) a pair may have.
    pub min_baseline: f64,
    /// How far (s) the poses around a frame may be from it ([`DEFAULT_POSE_TOLERANCE_S`]).
    pub pose_tolerance: f64,
    /// Earlier frames kept as possible partners.
    pub history: usize,
}

impl Default for MonoConfig {
    fn default() -> Self {
        Self {
            min_baseline: DEFAULT_MIN_BASELINE_M,
            pose_tolerance: DEFAULT_POSE_TOLERANCE_S,
            history: DEFAULT_HISTORY_FRAMES,
        }
    }
}

/// An earlier frame, kept as a possible partner.
struct Kept {
    index: usize,
    pose: CameraPose,
    width: usize,
    height: usize,
    /// 8-bit RGB: a decoded frame is 8-bit, so nothing is lost, at a quarter of the memory.
    rgb: Vec<u8>,
}

/// What one monocular frame gave.
#[derive(Debug, Clone, PartialEq)]
pub struct MonoReport {
    pub report: FrameReport,
    pub partner: Option<Partner>,
    /// Why the detections have no 3D, when they have none.
    pub no_3d: Option<String>,
}

/// The matcher of one monocular pair: the rig's matcher on the (turned) views, its results put
/// back into frame t's image and the world frame.
struct PairMatcher {
    inner: RigMatcher<'static>,
    motion: MotionRig,
    pose: CameraPose,
}

impl PairMatcher {
    /// The rig's match of `rect` as frame t sees it: the window as given, the partner's window
    /// turned back, the point in the world frame.
    fn back(&self, mut m: RigMatch, rect: Rect) -> RigMatch {
        m.matched.rect = rect;
        m.matched.match_rect = self.motion.turn_rect(m.matched.match_rect);
        m.point = m.point.map(|p| self.pose.to_world(self.motion.unturn_point(p)));
        m
    }
}

impl WindowMatcher for PairMatcher {
    fn match_window(&self, rect: Rect) -> Result<RigMatch> {
        let m = self.inner.match_window(self.motion.turn_rect(rect), None)?;
        Ok(self.back(m, rect))
    }

    fn match_window_up_to(&self, rect: Rect, max_d: usize) -> Result<RigMatch> {
        let m = self
            .inner
            .match_window_up_to(self.motion.turn_rect(rect), None, max_d)?;
        Ok(self.back(m, rect))
    }
}

/// The per-frame pipeline of a monocular stream: a [`Runner`] without a rig for detection and
/// tracking, the poses, and the earlier frames.
pub struct MonoRunner<'c> {
    runner: Runner<'c>,
    camera: CameraCalibration,
    trajectory: Trajectory,
    config: MonoConfig,
    history: VecDeque<Kept>,
}

impl<'c> MonoRunner<'c> {
    pub fn new(
        cognizers: &'c [Cognizer],
        camera: CameraCalibration,
        trajectory: Trajectory,
        stream: StreamConfig,
        config: MonoConfig,
    ) -> Self {
        Self {
            runner: Runner::new(cognizers, None, stream),
            camera,
            trajectory,
            config,
            history: VecDeque::new(),
        }
    }

    /// The runner taking new cognizers from `updates` (see [`crate::Runner::taking_updates`]).
    pub fn taking_updates(mut self, updates: crate::CognizerUpdates) -> Self {
        self.runner = self.runner.taking_updates(updates);
        self
    }

    pub fn tracker(&self) -> &Tracker {
        self.runner.tracker()
    }

    /// The whole pipeline on frame `index`, taken at `stamp` (s, the poses' clock). A frame
    /// without a pose, or that the pipeline refuses, is skipped with its reason.
    pub fn process(
        &mut self,
        image: &ColorImage,
        index: usize,
        stamp: Option<f64>,
    ) -> std::result::Result<MonoReport, SkipReason> {
        let t = stamp.ok_or_else(|| SkipReason::NoPose("the frame has no timestamp".into()))?;
        let pose = self
            .trajectory
            .pose_at(t, self.config.pose_tolerance)
            .map_err(|e| SkipReason::NoPose(format!("{}: {e}", self.trajectory.path.display())))?;
        let (w, h) = (image.width(), image.height());
        let cal = &self.camera;
        if cal.width > 0 && (cal.width, cal.height) != (w, h) {
            return Err(SkipReason::SizeMismatch(format!(
                "the calibration is for {}x{} images but this one is {w}x{h}",
                cal.width, cal.height
            )));
        }
        self.runner
            .check_size(image)
            .map_err(|e| SkipReason::Failed(e.to_string()))?;
        let (min, kept) = (self.config.min_baseline, self.history.len());
        let partner = self
            .history
            .iter()
            .rev()
            .find(|k| k.pose.baseline_to(&pose) >= min - BASELINE_ROUNDING_M);
        // A pair refused (by its geometry) still names its partner.
        let partner_line = partner.map(|k| Partner {
            frame: k.index,
            baseline: k.pose.baseline_to(&pose),
        });
        let mut no_3d = None;
        let plan = match partner {
            None => {
                no_3d = Some(format!(
                    "no earlier frame (of the last {kept}) is {min} m or more away from this one"
                ));
                None
            }
            Some(k) => match motion_rig(&cal.camera, &pose, &k.pose, w, h) {
                Ok(motion) => {
                    let earlier = ColorImage::from_rgb8(k.width, k.height, &k.rgb)
                        .map_err(|e| SkipReason::Failed(e.to_string()))?;
                    Some((motion, earlier))
                }
                Err(e) => {
                    no_3d = Some(e.to_string());
                    None
                }
            },
        };
        // A pair that does not rectify gives no 3D, with its reason; the frame is still processed.
        let refused = OnceLock::new();
        let config = self.runner.matching_config();
        let report = self
            .runner
            .process_with(image, || {
                let Some((motion, earlier)) = plan else {
                    return Ok((None, Duration::ZERO));
                };
                match pair_matcher(image, &earlier, motion, pose, config) {
                    Ok((m, d)) => Ok((Some(m), d)),
                    Err(e) => {
                        let _ = refused.set(e.to_string());
                        Ok((None, Duration::ZERO))
                    }
                }
            })
            .map_err(|e| SkipReason::Failed(e.to_string()))?;
        if let Some(why) = refused.into_inner() {
            no_3d = Some(why);
        }
        self.history.push_back(Kept {
            index,
            pose,
            width: w,
            height: h,
            rgb: image.to_rgb8().into_raw(),
        });
        while self.history.len() > self.config.history.max(1) {
            self.history.pop_front();
        }
        Ok(MonoReport {
            report,
            partner: partner_line,
            no_3d,
        })
    }
}

/// The matcher of frame t's `image` against the `earlier` view: both turned as the rig says,
/// rectified with the rig's Bouguet rectification, and the time that took.
fn pair_matcher(
    image: &ColorImage,
    earlier: &ColorImage,
    motion: MotionRig,
    pose: CameraPose,
    config: cogstereo::matching::MatchConfig,
) -> Result<(PairMatcher, Duration)> {
    let start = Instant::now();
    let (w, h) = (image.width(), image.height());
    let rectifier = Rectifier::new(&motion.rig, w, h, &RectifyConfig::default())?;
    let turn = motion.turn();
    let (l, r) = rectifier.rectify_pair(&image.turned(turn), &earlier.turned(turn))?;
    let rectify = start.elapsed();
    let inner = RigMatcher::rectified(l, r, Arc::new(rectifier), config)?;
    Ok((PairMatcher { inner, motion, pose }, rectify))
}

/// Runs every frame of `source` through `runner` as [`crate::run`] does a stereo source: the
/// frames read a frame ahead, a bad frame (or one without a pose) skipped with its reason, and
/// the summary at the end.
pub fn run_monocular(
    source: &MonoSource,
    runner: &mut MonoRunner<'_>,
    stop: &AtomicBool,
    on_event: impl FnMut(&Event, Option<&ColorImage>),
) -> Summary {
    let mut summary = drive(
        Frames::Listed(&source.frames),
        |entry| source.load(entry),
        |entry, image| {
            let r = runner.process(&image, entry.index, source.stamp(entry))?;
            let line = FrameLine {
                partner: r.partner,
                no_3d: r.no_3d,
                ..FrameLine::new(entry, r.report.detections)
            };
            Ok((line, r.report.times, image))
        },
        stop,
        on_event,
    );
    summary.tracks = runner.tracker().started();
    summary
}
