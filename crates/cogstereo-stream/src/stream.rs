//! Running a [`Runner`] over a [`Source`]: every frame read, processed and timed, a bad frame
//! skipped with its reason, and a summary at the end, also when the caller stops early.

use crate::runner::{ms, Runner, StageTimes, TrackedDetection};
use crate::source::{FrameEntry, SkipReason, Source};
use cogstereo::ColorImage;
use serde::Serialize;
use std::borrow::Cow;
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
/// pair or why not, and the decode time.
type Read<'s> = (
    Cow<'s, FrameEntry>,
    std::result::Result<(ColorImage, ColorImage), SkipReason>,
    f64,
);

/// Reads a live source's frames as they come and hands each to `send` (false: nobody takes
/// them any more), until the source ends or gives `max_frames`, or `stop` is set. A frame's time
/// is the seconds since the first frame came. The end's reason is returned when no frame came.
fn read_live<'s>(
    source: &'s Source,
    max_frames: Option<usize>,
    stop: &AtomicBool,
    mut send: impl FnMut(Read<'s>) -> bool,
) -> Option<Skipped> {
    let mut first: Option<Instant> = None;
    for index in 0..max_frames.unwrap_or(usize::MAX) {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let mut entry = FrameEntry {
            index,
            time: None,
            left: source.root.clone(),
            right: source.root.clone(),
            problem: None,
        };
        let start = Instant::now();
        let pair = source.load(&entry);
        if let Err(SkipReason::VideoEnded(why)) = &pair {
            // The device (or the live input) ended: the end of the stream, not a bad frame.
            return (index == 0).then(|| Skipped {
                frame: 0,
                reason: format!("the camera gave no frame: {why}"),
            });
        }
        let now = Instant::now();
        entry.time = Some(now.duration_since(*first.get_or_insert(now)).as_secs_f64());
        if !send((Cow::Owned(entry), pair, ms(start.elapsed()))) {
            break;
        }
    }
    None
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
pub fn run<'s>(
    source: &'s Source,
    runner: &mut Runner<'_>,
    stop: &AtomicBool,
    mut on_event: impl FnMut(&Event, Option<&ColorImage>),
) -> Summary {
    let (mut times, mut skipped, mut stages) = (Vec::new(), Vec::new(), Vec::new());
    let mut stopped = false;
    let mut seen = 0;
    let no_frame = std::thread::scope(|scope| {
        let (tx, rx) = sync_channel::<Read<'s>>(READ_AHEAD_FRAMES);
        let reader = scope.spawn(move || {
            // The receiver is gone once the stream stopped: nothing more to read.
            let send = |read: Read<'s>| tx.send(read).is_ok();
            let read_all = || match source.live {
                Some(live) => read_live(source, live.max_frames, stop, send),
                None => {
                    for entry in &source.frames {
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        let start = Instant::now();
                        let pair = source.load(entry);
                        if !send((Cow::Borrowed(entry), pair, ms(start.elapsed()))) {
                            break;
                        }
                    }
                    None
                }
            };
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
            let Some((entry, pair, decode_ms)) = read else {
                stopped = match source.live {
                    Some(_) => stop.load(Ordering::Relaxed),
                    None => seen < source.frames.len(),
                };
                break;
            };
            seen += 1;
            let result = pair.and_then(|(l, r)| {
                let report = runner.process(&l, &r).map_err(|e| SkipReason::Failed(e.to_string()))?;
                Ok((report, l))
            });
            match result {
                Ok((report, left)) => {
                    let line = FrameLine {
                        frame: entry.index,
                        time: entry.time,
                        detections: report.detections,
                    };
                    let before_output = Instant::now();
                    on_event(&Event::Frame(line), Some(&left));
                    let total_ms = ms(start.elapsed());
                    times.push(total_ms);
                    stages.push(StageTimes {
                        decode_ms,
                        output_ms: ms(before_output.elapsed()),
                        total_ms,
                        ..report.times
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
        frames: match source.live {
            Some(_) => seen,
            None => source.frames.len(),
        },
        processed: times.len(),
        skipped,
        ms_per_frame: Timing {
            median: percentile(&times, 50.0),
            p95: percentile(&times, TAIL_PERCENTILE),
        },
        tracks: runner.tracker().started(),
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
}
