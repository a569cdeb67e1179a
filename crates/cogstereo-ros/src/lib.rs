//! # cogstereo-ros
//!
//! cogstereo among robots: the ROS 2 messages it reads and writes ([`msg`]), in CDR
//! ([`cdr`]); ROS 2 bags in MCAP as a frame source of `cogstereo-stream` ([`bag`]) and the
//! detections written back to MCAP ([`output`]); the RIHS01 type hashes of REP 2011 ([`hash`]);
//! with the `zenoh` feature, the live node on Zenoh and the fleet's shared knowledge ([`node`]).

pub mod bag;
pub mod cdr;
pub mod convert;
pub mod error;
pub mod hash;
pub mod image;
pub mod msg;
#[cfg(feature = "zenoh")]
pub mod node;
pub mod output;
pub mod queue;
pub mod rmw;

pub use error::{Result, RosError};
