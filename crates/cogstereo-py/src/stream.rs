//! `cogstereo.run`: the frames of a stereo stream as an iterator of dicts, `cogstereo run --json`.
//!
//! The stream crate's own loop (`cogstereo_stream::run`, the engine of `cogstereo run`) runs in
//! a worker thread that never touches Python; each processed frame crosses a short queue as its
//! JSON, and `__next__` waits for it with the GIL released. Dropping or closing the iterator
//! stops the stream after the current frame.

use crate::calib::{self, Calibration};
use crate::error::{BindError, Result};
use crate::json;
use crate::kb::KnowledgeBase;
use crate::options::PipelineOptions;
use cogstereo::tracking::DEFAULT_PATIENCE;
use cogstereo_stream::runner::DEFAULT_FULL_SCAN_EVERY;
use cogstereo_stream::{Event, Layout, Runner, SourceSpec, Summary, TrackingOptions};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Frames the worker may run ahead of the Python loop.
const QUEUE_FRAMES: usize = 2;

/// What the worker sends.
enum Message {
    Frame(serde_json::Value),
    Done(Box<Summary>),
    Failed(String),
}

/// The frames of `cogstereo run --json`, one dict per processed frame (frame, time, detections
/// with track id, label, box, possibility, disparity and 3D point). `summary` (processed,
/// skipped frames with their reasons, ms per frame, tracks) is set once the stream has ended.
#[pyclass(module = "cogstereo", name = "Run")]
pub struct RunIter {
    messages: Mutex<Receiver<Message>>,
    stop: Arc<AtomicBool>,
    worker: Option<JoinHandle<()>>,
    summary: Option<serde_json::Value>,
    source: PathBuf,
}

#[pymethods]
impl RunIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        if self.summary.is_some() || self.worker.is_none() {
            return Ok(None);
        }
        let messages = &self.messages;
        let next = py.detach(|| messages.lock().ok().and_then(|rx| rx.recv().ok()));
        match next {
            Some(Message::Frame(line)) => Ok(Some(json::to_py(py, &line)?)),
            Some(Message::Done(summary)) => {
                self.finish();
                self.summary = Some(serde_json::to_value(&*summary).map_err(BindError::from)?);
                summary.check_read(&self.source).map_err(BindError::from)?;
                Ok(None)
            }
            Some(Message::Failed(e)) => {
                self.finish();
                Err(crate::error::Error::new_err(e))
            }
            None => {
                self.finish();
                Ok(None)
            }
        }
    }

    /// The summary of `cogstereo run --json`, once the stream has ended (else `None`).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.summary.as_ref().map(|s| json::to_py(py, s)).transpose()
    }

    /// Stops the stream after the current frame (and waits for it).
    fn close(&mut self, py: Python<'_>) {
        py.detach(|| self.shutdown());
    }
}

impl RunIter {
    fn finish(&mut self) {
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }

    /// Sets the stop flag, then takes what the worker still sends until it has ended (a worker
    /// blocked on the full queue gets through), and joins it.
    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if self.worker.is_some() {
            if let Ok(rx) = self.messages.lock() {
                while rx.recv().is_ok() {}
            }
            self.finish();
        }
    }
}

impl Drop for RunIter {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Runs every frame of a stereo stream, as `cogstereo run --json`: `source` is an EuRoC/ASL
/// folder, a KITTI raw drive, a folder with left/ and right/, or a stereo video file with
/// `layout` ("side-by-side" or "top-bottom"; or the left camera's video with `right_video`).
/// One camera (a folder of images, a video without `layout` or with "mono") is detected and
/// tracked with no 3D, as `cogstereo run` does it.
/// Detection (Eq. 18-19), matching (Eq. 20-21) and 3D on every frame, with tracks.
#[pyfunction]
#[pyo3(signature = (source, kb, calib = None, *, layout = None, right_video = None, preset = "default",
    max_k = None, sampling = None, max_disparity = None, table_budget = None,
    patience = DEFAULT_PATIENCE, full_scan_every = DEFAULT_FULL_SCAN_EVERY, max_frames = None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    source: PathBuf,
    kb: PyRef<'_, KnowledgeBase>,
    calib: Option<PyRef<'_, Calibration>>,
    layout: Option<&str>,
    right_video: Option<PathBuf>,
    preset: &str,
    max_k: Option<usize>,
    sampling: Option<&str>,
    max_disparity: Option<usize>,
    table_budget: Option<usize>,
    patience: usize,
    full_scan_every: usize,
    max_frames: Option<usize>,
) -> PyResult<RunIter> {
    let options = PipelineOptions {
        preset,
        max_k,
        sampling,
        max_disparity,
        table_budget,
    };
    let mut config = TrackingOptions {
        patience,
        full_scan_every,
    }
    .config(options.config()?);
    let spec = SourceSpec {
        path: Some(source.clone()),
        right_video,
        layout: layout
            .map(|l| {
                l.parse::<Layout>()
                    .map_err(|e| BindError::argument("layout", e.to_string()))
            })
            .transpose()?,
        calibration: calib::rig(calib.as_deref()),
        max_frames,
        ..SourceSpec::default()
    };
    let kb_path = kb.path.clone();
    let (opened, cognizers) =
        py.detach(|| -> Result<_> { Ok((spec.open()?, KnowledgeBase::cognizers_of(&kb_path)?)) })?;
    if opened.monocular {
        config = config.monocular();
    }
    let (tx, rx) = sync_channel(QUEUE_FRAMES);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let worker = std::thread::spawn(move || {
        let mut runner = Runner::new(&cognizers, opened.rig.clone(), config);
        let summary = cogstereo_stream::run_in_pool(&opened, &mut runner, &flag, |event, _| {
            if let Event::Frame(line) = event {
                let sent = match serde_json::to_value(line) {
                    Ok(v) => tx.send(Message::Frame(v)),
                    Err(e) => tx.send(Message::Failed(e.to_string())),
                };
                // The iterator is gone: stop after this frame.
                if sent.is_err() {
                    flag.store(true, Ordering::Relaxed);
                }
            }
        });
        let _ = tx.send(Message::Done(Box::new(summary)));
    });
    Ok(RunIter {
        messages: Mutex::new(rx),
        stop,
        worker: Some(worker),
        summary: None,
        source,
    })
}
