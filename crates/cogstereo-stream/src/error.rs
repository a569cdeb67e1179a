//! The one error type of the stream crate.

use std::path::PathBuf;

/// What stops a stream before its first frame, or makes one that read none a failure. A bad
/// *frame* is not an error: it is skipped with its [`crate::SkipReason`] and the stream goes on.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    #[error("{path}: not a stereo source: {reason}")]
    NotASource { path: PathBuf, reason: String },

    #[error("cannot read {path}: {reason}")]
    Io { path: PathBuf, reason: String },

    #[error("{path} is a raw stereo source but has no calibration: {hint}")]
    NoCalibration { path: PathBuf, hint: String },

    #[error("the `{program}` program is not installed: {hint}")]
    MissingProgram { program: &'static str, hint: &'static str },

    #[error("{path} lists {frames} frames, over the limit of {limit} (MAX_VIDEO_FRAMES): cut it into shorter files")]
    TooManyFrames { path: PathBuf, frames: usize, limit: usize },

    #[error("{path}: no frames")]
    Empty { path: PathBuf },

    #[error("unknown layout '{name}': expected {accepted}")]
    UnknownLayout { name: String, accepted: String },

    #[error("no source given: {hint}")]
    NoSource { hint: &'static str },

    /// The stream ran to its end and not one frame could be processed.
    #[error("no frame of {path} could be read (first reason: {reason})")]
    NothingRead { path: PathBuf, reason: String },

    #[error(transparent)]
    Core(#[from] cogstereo::Error),
}

/// Result with the stream crate's [`StreamError`].
pub type Result<T, E = StreamError> = std::result::Result<T, E>;
