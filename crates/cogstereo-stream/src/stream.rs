//! Running a [`Runner`] over a [`Source`]: every frame read, processed and timed, a bad frame
//! skipped with its reason, and a summary at the end, also when the caller stops early.

use crate::error::{Result, StreamError};
use crate::runner::{ms, Runner, StageTimes, TrackedDetection};
use crate::source::{FrameEntry, Live, SkipReason, Source, MONOCULAR_NO_3D};
use cogstereo::ColorImage;
use serde::Serialize;
use std::borrow::Cow;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::sync_channel;
use std::time::Instant;

/// Frames decoded ahead of the one being processed: the reader thread decodes the next frame
/// while this one is processed, and waits when it is this far ahead (a bounded pipeline: at most
/// this many decoded pairs in memory besides the current one).
pub const READ_AHEAD_FRAMES: usize = 1;

/// Threads of the reader's own rayon pool: it runs beside the frame being processed, so one.
const READER_THREADS: usize = 1;

/// The percentile of `ms_per_frame` the summary gives besides the median.
const TAIL_PERCENTILE: f64 = 95.0;

/// One processed frame, as `cogstereo run --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameLine {
    pub frame: usize,
    /// Seconds since the first frame, where the source has timestamps.
    pub time: Option<f64>,
    pub detections: Vec<TrackedDetection>,
    /// A monocular stream's pair: the earlier frame matched against (absent for a stereo stream).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partner: Option<Partner>,
    /// A monocular frame without 3D, and why (a source without poses, no partner far enough
    /// yet, forward motion).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_3d: Option<String>,
}

impl FrameLine {
    /// The line of a stereo frame.
    pub fn new(entry: &FrameEntry, detections: Vec<TrackedDetection>) -> Self {
        Self {
            frame: entry.index,
            time: entry.time,
            detections,
            partner: None,
            no_3d: None,
        }
    }
}

/// The earlier frame a monocular frame was paired with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Partner {
    pub frame: usize,
    /// The distance between the two camera centres, in the poses' units.
    pub baseline: f64,
}

/// A frame that was not processed, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub frame: usize,
    pub reason: String,
}

/// What happened to one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Frame(FrameLine),
    Skipped(Skipped),
}

/// The median and the 95th percentile of the processed frames' times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Timing {
    pub median: f64,
    pub p95: f64,
}

/// The stream's totals, the last line of `cogstereo run --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Frames the source lists (a live source: the frames that came).
    pub frames: usize,
    pub processed: usize,
    pub skipped: Vec<Skipped>,
    /// A processed frame's time, in ms: waiting for its decoded pair (decoded beside the previous
    /// frame), rectification, detection, matching, tracking and the caller's output.
    pub ms_per_frame: Timing,
    /// Tracks started over the stream.
    pub tracks: u64,
    /// Whether the caller stopped the stream before its end.
    pub stopped: bool,
    /// Each processed frame's stage times, in stream order (not printed).
    #[serde(skip)]
    pub stages: Vec<StageTimes>,
}

impl Summary {
    /// The stream's own check once it ended: one that ran to its end without processing a single
    /// frame is an error naming `source` and the first frame's reason.
    pub fn check_read(&self, source: &Path) -> Result<()> {
        if self.processed > 0 || self.stopped {
            return Ok(());
        }
        Err(StreamError::NothingRead {
            path: source.into(),
            reason: self.skipped.first().map_or("none", |s| s.reason.as_str()).into(),
        })
    }
}

/// The `p`th percentile (nearest rank) of `values`; 0 when empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// A frame as the reader thread hands it over: its entry (a live frame's made as it came), its
/// views or why not, and the decode time.
type Read<'s, F> = (Cow<'s, FrameEntry>, std::result::Result<F, SkipReason>, f64);

/// The frames a stream loop reads: listed up front, or a live source's (a camera) as they come.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Frames<'s> {
    Listed(&'s [FrameEntry]),
    /// Entries made as the frames come, named `root`, until the source ends or `max_frames`.
    Live {
        root: &'s Path,
        live: Live,
    },
}

impl<'s> Frames<'s> {
    /// The frames of `source`.
    pub(crate) fn of(source: &'s Source) -> Self {
        match source.live {
            Some(live) => Frames::Live {
                root: &source.root,
                live,
            },
            None => Frames::Listed(&source.frames),
        }
    }

    /// Reads the frames with `load` and hands each to `send` (false: nobody takes them any
    /// more), until the end or until `stop` is set. A live frame's time is the seconds since the
    /// first came. For a live source that gave no frame at all, why.
    fn read<F>(
        self,
        load: &impl Fn(&FrameEntry) -> std::result::Result<F, SkipReason>,
        stop: &AtomicBool,
        mut send: impl FnMut(Read<'s, F>) -> bool,
    ) -> Option<Skipped> {
        let (root, live) = match self {
            Frames::Listed(frames) => {
                for entry in frames {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let start = Instant::now();
                    let views = load(entry);
                    if !send((Cow::Borrowed(entry), views, ms(start.elapsed()))) {
                        break;
                    }
                }
                return None;
            }
            Frames::Live { root, live } => (root, live),
        };
        let mut first: Option<Instant> = None;
        for index in 0..live.max_frames.unwrap_or(usize::MAX) {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let mut entry = FrameEntry {
                index,
                time: None,
                left: root.to_path_buf(),
                right: root.to_path_buf(),
                problem: None,
            };
            let start = Instant::now();
            let views = load(&entry);
            if let Err(SkipReason::VideoEnded(why)) = &views {
                // The device (or the live input) ended: the end of the stream, not a bad frame.
                return (index == 0).then(|| Skipped {
                    frame: 0,
                    reason: format!("the camera gave no frame: {why}"),
                });
            }
            let now = Instant::now();
            entry.time = Some(now.duration_since(*first.get_or_insert(now)).as_secs_f64());
            if !send((Cow::Owned(entry), views, ms(start.elapsed()))) {
                break;
            }
        }
        None
    }

    /// Whether a stream that read `seen` frames and ended was stopped before its end.
    fn stopped(self, seen: usize, stop: &AtomicBool) -> bool {
        match self {
            Frames::Listed(frames) => seen < frames.len(),
            Frames::Live { .. } => stop.load(Ordering::Relaxed),
        }
    }
}

/// [`run`] on a rayon worker: on the caller's thread when it is one already, else on a worker
/// of a pool of its own (rayon's default size, which `RAYON_NUM_THREADS` sets). Called from a
/// thread outside every pool, each stage's `join` is injected into the global pool and waits
/// on it, and EuRoC's median frame took 36 ms instead of 19 ms on two threads. Falls back to
/// [`run`] as it is when no pool can start.
pub fn run_in_pool(
    source: &Source,
    runner: &mut Runner<'_>,
    stop: &AtomicBool,
    on_event: impl FnMut(&Event, Option<&ColorImage>) + Send,
) -> Summary {
    if rayon::current_thread_index().is_some() {
        return run(source, runner, stop, on_event);
    }
    match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| run(source, runner, stop, on_event)),
        Err(_) => run(source, runner, stop, on_event),
    }
}

/// Runs every frame of `source` through `runner`, telling `on_event` of each (with the left
/// image of a processed frame, which a video source cannot read again), until the end or until
/// `stop` is set (checked between frames). The frames are read and decoded on a thread of their
/// own, [`READ_AHEAD_FRAMES`] ahead.
pub fn run(
    source: &Source,
    runner: &mut Runner<'_>,
    stop: &AtomicBool,
    on_event: impl FnMut(&Event, Option<&ColorImage>),
) -> Summary {
    let mut summary = drive(
        Frames::of(source),
        |entry| source.load(entry),
        |entry, (l, r)| {
            let report = match source.monocular {
                true => runner.process_monocular(&l),
                false => runner.process(&l, &r),
            }
            .map_err(|e| SkipReason::Failed(e.to_string()))?;
            let line = FrameLine {
                no_3d: source.monocular.then(|| MONOCULAR_NO_3D.to_string()),
                ..FrameLine::new(entry, report.detections)
            };
            Ok((line, report.times, l))
        },
        stop,
        on_event,
    );
    summary.tracks = runner.tracker().started();
    summary
}

/// One processed frame: its line, its stage times (decode and output left to [`drive`]) and its
/// left image.
pub(crate) type Processed = (FrameLine, StageTimes, ColorImage);

/// The stream loop of every source: `load` reads each of `frames` on a reader thread,
/// [`READ_AHEAD_FRAMES`] ahead, `process` runs the pipeline on it, `on_event` hears of each
/// frame, processed or skipped; until the end or until `stop` is set. The summary's `tracks` is
/// the caller's to fill.
pub(crate) fn drive<F: Send>(
    frames: Frames<'_>,
    load: impl Fn(&FrameEntry) -> std::result::Result<F, SkipReason> + Sync,
    mut process: impl FnMut(&FrameEntry, F) -> std::result::Result<Processed, SkipReason>,
    stop: &AtomicBool,
    mut on_event: impl FnMut(&Event, Option<&ColorImage>),
) -> Summary {
    let (mut times, mut skipped, mut stages) = (Vec::new(), Vec::new(), Vec::new());
    let mut stopped = false;
    let mut seen = 0;
    let no_frame = std::thread::scope(|scope| {
        let (tx, rx) = sync_channel::<Read<'_, F>>(READ_AHEAD_FRAMES);
        let load = &load;
        let reader = scope.spawn(move || {
            // The receiver is gone once the stream stopped: nothing more to read.
            let read_all = || frames.read(load, stop, |read| tx.send(read).is_ok());
            // The reader's own rayon calls (rectification) go to a pool of their own, so that
            // they never wait behind a frame's stages in the caller's pool, nor those behind them
            // (with RAYON_NUM_THREADS=1 and one shared pool, EuRoC's median frame took 42 ms
            // instead of 22 ms).
            match rayon::ThreadPoolBuilder::new().num_threads(READER_THREADS).build() {
                Ok(pool) => pool.install(read_all),
                Err(_) => read_all(),
            }
        });
        // Stopped: told to, with frames left (the reader stops early only when told to; a live
        // source has frames left until it ends).
        loop {
            let start = Instant::now();
            let read = (!stop.load(Ordering::Relaxed)).then(|| rx.recv().ok()).flatten();
            let Some((entry, views, decode_ms)) = read else {
                stopped = frames.stopped(seen, stop);
                break;
            };
            seen += 1;
            match views.and_then(|v| process(&entry, v)) {
                Ok((line, times_of, left)) => {
                    let before_output = Instant::now();
                    on_event(&Event::Frame(line), Some(&left));
                    let total_ms = ms(start.elapsed());
                    times.push(total_ms);
                    stages.push(StageTimes {
                        decode_ms,
                        output_ms: ms(before_output.elapsed()),
                        total_ms,
                        ..times_of
                    });
                }
                Err(reason) => {
                    let s = Skipped {
                        frame: entry.index,
                        reason: reason.to_string(),
                    };
                    skipped.push(s.clone());
                    on_event(&Event::Skipped(s), None);
                }
            }
        }
        // Dropping the receiver ends a reader that waits to hand over a frame.
        drop(rx);
        reader.join().ok().flatten()
    });
    skipped.extend(no_frame);
    Summary {
        frames: match frames {
            Frames::Listed(f) => f.len(),
            Frames::Live { .. } => seen,
        },
        processed: times.len(),
        skipped,
        ms_per_frame: Timing {
            median: percentile(&times, 50.0),
            p95: percentile(&times, TAIL_PERCENTILE),
        },
        tracks: 0,
        stopped,
        stages,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 10.0);
        assert_eq!(percentile(&v, 95.0), 19.0);
        assert_eq!(percentile(&[], 50.0), 0.0);
        assert_eq!(percentile(&[3.0], 95.0), 3.0);
    }

    #[test]
    fn a_stream_that_read_nothing_says_so_with_the_first_reason() {
        let mut summary = Summary {
            frames: 2,
            processed: 0,
            skipped: vec![Skipped {
                frame: 0,
                reason: "missing file a.png".into(),
            }],
            ms_per_frame: Default::default(),
            tracks: 0,
            stopped: false,
            stages: Vec::new(),
        };
        let e = summary.check_read(Path::new("frames")).unwrap_err().to_string();
        assert_eq!(e, "no frame of frames could be read (first reason: missing file a.png)");
        summary.stopped = true;
        assert!(summary.check_read(Path::new("frames")).is_ok());
        summary.stopped = false;
        summary.processed = 1;
        assert!(summary.check_read(Path::new("frames")).is_ok());
    }
}
