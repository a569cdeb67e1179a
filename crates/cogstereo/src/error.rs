//! The one error type of the core library.

use std::path::PathBuf;

/// Everything that can go wrong in the core library. Each variant names the input and the problem.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot read image {path}: {reason}")]
    ImageRead { path: PathBuf, reason: String },

    #[error(
        "image {path} is {width}x{height} pixels, over the limit of {max_pixels} pixels \
         (ImageLimits::max_pixels, --max-pixels): it was not decoded"
    )]
    ImageTooLarge {
        path: PathBuf,
        width: u64,
        height: u64,
        max_pixels: u64,
    },

    #[error("cannot write image {path}: {reason}")]
    ImageWrite { path: PathBuf, reason: String },

    #[error("images differ in size: left is {left_width}x{left_height}, right is {right_width}x{right_height}")]
    SizeMismatch {
        left_width: usize,
        left_height: usize,
        right_width: usize,
        right_height: usize,
    },

    #[error("window {rect} lies outside the {width}x{height} image")]
    WindowOutside {
        rect: crate::types::Rect,
        width: usize,
        height: usize,
    },

    #[error("empty window {0}: width and height must be at least 1")]
    EmptyWindow(crate::types::Rect),

    #[error("empty training session for label '{0}': give at least one sample")]
    EmptySession(String),

    #[error("feature vector has a non-finite value (NaN or infinite) at index {index}")]
    NonFiniteFeature { index: usize },

    #[error("feature vector has length {found}, expected {expected}")]
    FeatureLength { expected: usize, found: usize },

    #[error("incompatible feature configuration: {found} given, but the knowledge was learnt with {expected}")]
    IncompatibleConfig { expected: String, found: String },

    #[error("unknown label '{0}'")]
    UnknownLabel(String),

    #[error("cannot parse calibration {path}: {reason}")]
    Calibration { path: PathBuf, reason: String },

    #[error("cannot read {path}: {reason}")]
    Io { path: PathBuf, reason: String },

    /// A camera trajectory (TUM format) that cannot be used; `line` is 0 for the whole file.
    #[error("poses {path}{}: {reason}", line_of(*.line))]
    Poses { path: PathBuf, line: usize, reason: String },

    /// An annotation file (COCO, YOLO, Pascal VOC) that cannot be taught from; `entry` names the
    /// image, box or line within it, empty for the whole file.
    #[error("annotations {path}{}: {reason}", entry_of(.entry))]
    Annotations {
        path: PathBuf,
        entry: String,
        reason: String,
    },

    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter { name: &'static str, reason: String },

    #[error("degenerate geometry: {0}")]
    Degenerate(String),

    #[error(
        "{what} would take {} MiB, over the memory budget of {} MiB per image: raise it \
         (MatchConfig::tables.budget, --table-budget MIB) or scan smaller windows",
        mib(*.needed),
        mib(*.budget)
    )]
    MemoryBudget {
        /// What was asked for.
        what: String,
        /// Bytes it would take.
        needed: usize,
        /// Bytes allowed.
        budget: usize,
    },
}

/// " line N" of a file's line, nothing for the whole file (0).
fn line_of(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(" line {line}")
    }
}

/// ", ENTRY" of an annotation file's entry, nothing for the whole file.
fn entry_of(entry: &str) -> String {
    if entry.is_empty() {
        String::new()
    } else {
        format!(", {entry}")
    }
}

/// Bytes as mebibytes with one decimal, for messages.
fn mib(bytes: usize) -> String {
    format!("{:.1}", bytes as f64 / (1u64 << 20) as f64)
}

/// Result with the core library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
