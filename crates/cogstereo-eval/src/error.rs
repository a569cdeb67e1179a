//! The one error type of the evaluation crate.

use std::path::PathBuf;

/// Everything that can go wrong while evaluating. Each variant names the file and the problem.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("missing {what}: {path} does not exist")]
    MissingFile { path: PathBuf, what: &'static str },

    #[error("cannot read {path}: {reason}")]
    Io { path: PathBuf, reason: String },

    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },

    #[error("malformed PFM file {path}: {reason}")]
    Pfm { path: PathBuf, reason: String },

    #[error("ground truth {path} is {found_width}x{found_height}, but the images are {width}x{height}")]
    GroundTruthSize {
        path: PathBuf,
        width: usize,
        height: usize,
        found_width: usize,
        found_height: usize,
    },

    #[error("malformed ground truth {path}: {reason}")]
    GroundTruth { path: PathBuf, reason: String },

    #[error("malformed window list {path}: {reason}")]
    Windows { path: PathBuf, reason: String },

    #[error("no query windows left: {0}")]
    NoWindows(String),

    #[error("folder {path} holds no images (expected .png, .jpg or .jpeg files)")]
    EmptyLabel { path: PathBuf },

    #[error("dataset {path} has no label folders (expected one sub-folder of images per label)")]
    NoLabels { path: PathBuf },

    #[error("unknown label '{label}': the dataset has {known}")]
    UnknownLabel { label: String, known: String },

    #[error("unknown method '{name}': expected one of {known}")]
    UnknownMethod { name: String, known: String },

    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter { name: &'static str, reason: String },

    #[error(transparent)]
    Core(#[from] cogstereo::Error),

    #[error(transparent)]
    Stream(#[from] cogstereo_stream::StreamError),
}

/// Result with the evaluation crate's [`EvalError`].
pub type Result<T, E = EvalError> = std::result::Result<T, E>;
