//! The one error type of the evaluation crate.

use std::path::{Path, PathBuf};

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

/// `path` back, or [`EvalError::MissingFile`] naming it as `what` when it does not exist.
pub(crate) fn require<P: AsRef<Path>>(path: P, what: &'static str) -> Result<P> {
    if path.as_ref().exists() {
        Ok(path)
    } else {
        Err(EvalError::MissingFile {
            path: path.as_ref().to_path_buf(),
            what,
        })
    }
}

/// The row of a method table named `name`, or [`EvalError::UnknownMethod`] listing the table's
/// names.
pub(crate) fn find_method<T>(table: &'static [T], name: &str, name_of: fn(&T) -> &'static str) -> Result<&'static T> {
    table
        .iter()
        .find(|m| name_of(m) == name)
        .ok_or_else(|| EvalError::UnknownMethod {
            name: name.to_string(),
            known: names_of(table, name_of),
        })
}

/// Whether no two rows of a method table share a name.
#[cfg(test)]
pub(crate) fn names_are_distinct<T>(table: &[T], name_of: fn(&T) -> &'static str) -> bool {
    let mut names: Vec<&str> = table.iter().map(name_of).collect();
    names.sort();
    names.dedup();
    names.len() == table.len()
}

/// The names of a method table, comma-separated, for messages.
pub(crate) fn names_of<T>(table: &[T], name_of: fn(&T) -> &'static str) -> String {
    table.iter().map(name_of).collect::<Vec<_>>().join(", ")
}

/// What `read` reads from `path` (`std::fs::read`, `read_to_string`): a missing file is
/// [`EvalError::MissingFile`] naming it as `what`, a failed read [`EvalError::Io`].
pub(crate) fn read_existing<'p, T>(
    path: &'p Path,
    what: &'static str,
    read: impl FnOnce(&'p Path) -> std::io::Result<T>,
) -> Result<T> {
    read(require(path, what)?).map_err(|e| EvalError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}
