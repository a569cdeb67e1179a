//! # cogstereo-stream
//!
//! cogstereo on stereo *streams*: [`source`] lists the frames of an EuRoC/ASL folder,
//! a KITTI raw drive, a folder of left/right pairs or a stereo video ([`video`]), or reads a live camera ([`camera`]), and finds the calibration; [`runner`] runs
//! detection, matching and 3D on every frame, with the tracks of [`cogstereo::tracking`]
//! narrowing the search; [`stream`] drives a runner over a source, skipping bad frames with
//! their reason, and sums up; [`monocular`] does the same for one moving camera with known
//! poses, pairing each frame with an earlier one; [`encode`] writes the overlays as a video.
//! [`spec`] is the source as a user names it and opens it; [`options`] makes what a user sets over
//! a preset into the runner's configuration. `cogstereo run`, Python's `cogstereo.run`, the web UI
//! and the robot node are front ends over it.

pub mod camera;
pub mod encode;
pub mod error;
pub mod learn;
pub mod monocular;
pub mod options;
pub mod runner;
pub mod source;
pub mod spec;
pub mod stream;
pub mod video;

pub use camera::{CameraInput, FrameSize};
pub use encode::VideoWriter;
pub use error::{Result, StreamError};
pub use learn::{Appearance, OnlineConfig, OnlineLearner};
pub use monocular::{run_monocular, MonoConfig, MonoReport, MonoRunner, MonoSource};
pub use options::{PipelineOverrides, TrackingOptions};
pub use runner::{CognizerUpdates, FrameReport, Runner, StageTimes, StreamConfig, TrackedDetection, WindowMatcher};
pub use source::{FrameEntry, FrameReader, Live, SkipReason, Source, SourceKind};
pub use spec::{SourceInput, SourceSpec};
pub use stream::{percentile, run, run_in_pool, Event, FrameLine, Partner, Skipped, Summary};
pub use video::{Layout, VideoInput};
