//! The one error type of the robot crate. Each variant names the input and the problem.

use std::path::PathBuf;

/// What can go wrong reading or writing robot data.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A CDR payload that does not decode as the message it should be (a sequence longer than
    /// [`crate::cdr::MAX_SEQUENCE_LEN`] among them, refused before allocating).
    #[error("malformed CDR {message}: {reason}")]
    Cdr { message: &'static str, reason: String },

    /// An image encoding the pipeline cannot read.
    #[error("unknown image encoding '{encoding}' (supported: {supported})")]
    UnknownEncoding { encoding: String, supported: &'static str },

    /// An image whose fields do not agree (size, step, data length).
    #[error("bad image: {0}")]
    BadImage(String),

    #[error("cannot read {path}: {reason}")]
    Io { path: PathBuf, reason: String },

    /// A file that is not a readable MCAP.
    #[error("{path}: not a readable MCAP file: {reason}")]
    Mcap { path: PathBuf, reason: String },

    /// The bag lacks a topic the user named.
    #[error("{path} has no topic {missing}; its topics: {present}")]
    MissingTopic {
        path: PathBuf,
        missing: String,
        present: String,
    },

    /// A named topic whose messages are not images.
    #[error("{path}: topic {topic} is of type '{type_name}', not sensor_msgs/msg/Image or CompressedImage")]
    NotAnImageTopic {
        path: PathBuf,
        topic: String,
        type_name: String,
    },

    /// A bag's camera_info that does not make a stereo rig.
    #[error("{path}: camera_info on {topic}: {reason}")]
    CameraInfo {
        path: PathBuf,
        topic: String,
        reason: String,
    },

    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },

    #[error(transparent)]
    Core(#[from] cogstereo::Error),

    /// The live node's network: what it tried, and Zenoh's reason.
    #[cfg(feature = "zenoh")]
    #[error("zenoh: cannot {what}: {reason}")]
    Zenoh { what: String, reason: String },

    /// A fleet name or message that cannot be used.
    #[cfg(feature = "zenoh")]
    #[error("fleet: {0}")]
    Fleet(String),

    /// The node's knowledge base.
    #[cfg(feature = "zenoh")]
    #[error(transparent)]
    Kb(#[from] cogstereo_store::StoreError),
}

/// Result with the robot crate's [`RosError`].
pub type Result<T, E = RosError> = std::result::Result<T, E>;
