//! Teaching: the training sessions of section 8 made from boxes a user draws on images, above
//! [`crate::cognition`] (the nodes) and [`crate::recognition`] (the scan that mines
//! counter-examples).
//!
//! - [`one_box`]: one box on one image makes a session of samples made from it;
//! - [`annotations`]: the boxes a labelling tool exports (COCO, YOLO, Pascal VOC);
//! - [`frames`]: every box of labelled frames taught at once, then the frames scanned with the
//!   new knowledge and every confident box that covers no labelled box taught as a
//!   counter-example, a few rounds over (learning against the background).

pub mod annotations;
pub mod frames;
pub mod one_box;
