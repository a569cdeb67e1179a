//! # cogstereo
//!
//! Object-level stereovision that learns, after Xie, Lai & Fang, *A New Principle Toward Robust
//! Matching in Human-like Stereovision* (2023). The modules follow the paper's pipeline in order:
//!
//! 1. [`sampling`]: top-down image sampling (section 5, Eq. 1);
//! 2. [`features`]: hybrid features, [`features::spatial`] (time domain, Eq. 2-11) and
//!    [`features::frequency`] (Eq. 12-14);
//! 3. [`cognition`]: one RCE network per entity (section 8, Eq. 15-17);
//! 4. [`recognition`]: the possibility function with a floor p_min (section 9, Eq. 18-19);
//! 5. [`matching`]: forward and inverse template matching along the epipolar line (section 10,
//!    Eq. 20-21);
//! 6. [`geometry`]: disparity, depth and 3D position from the calibration;
//! 7. [`pipeline`]: the stages put together, with named presets;
//! 8. [`tracking`]: entities followed from frame to frame of a stream;
//! 9. [`teaching`]: sessions made from boxes drawn on images (one box, or a labelling tool's
//!    annotation file) and counter-examples mined from the same frames.
//!
//! [`report`] holds what every front end prints of the results.
//!
//! Where the paper contradicts itself the code follows `READING-NOTES.md` (cited as "note N").

#[macro_use]
mod named;

pub mod error;
pub mod image;
pub mod types;

pub mod cognition;
pub mod features;
pub mod geometry;
pub mod matching;
pub mod pipeline;
pub mod recognition;
pub mod report;
pub mod sampling;
pub mod teaching;
pub mod tracking;

pub mod synthetic;

pub use crate::error::{Error, Result};
pub use crate::image::ColorImage;
pub use crate::types::{Extent, Point3, Rect};
