//! Geometry: the calibrated stereo rig, disparity, depth and 3D position (paper section 2,
//! question 4; note 9).
//!
//! [`StereoRig`] is the one place that knows how a disparity becomes a point. Calibration readers
//! live in sub-modules, one per file format, and all produce a [`StereoRig`].

pub mod middlebury;
mod rig;

pub use middlebury::{parse_middlebury, read_middlebury};
pub use rig::{Camera, Distortion, StereoRig};
