//! # cogstereo-eval
//!
//! Measures cogstereo's matching and recognition on real data with ground truth, beside honest
//! baselines, with a fixed and documented protocol (`docs/EVALUATION.md`):
//!
//! - [`pfm`]: the PFM reader and writer (Middlebury ground truth);
//! - [`dataset`]: a Middlebury 2014 folder, a ground-truth PNG, a folder of labelled images;
//! - [`windows`]: the query-window protocol and its JSON form;
//! - [`metrics`]: bad-t rates, errors, "explained" share, ROC AUC with midranks;
//! - [`stereo`]: the method table and the stereo evaluation;
//! - [`detection`]: an entity taught from one box, found again in the frames of a sequence;
//! - [`tracking`]: an entity taught from one box, followed through a video with a box per frame;
//! - [`recognition`]: closed-set and one-class recognition with baselines on the same draws;
//! - [`hog`], [`logreg`]: HOG and multinomial logistic regression, the few-shot baseline;
//! - [`report`]: markdown tables;
//! - [`rig`]: 3D on real raw rigs (chessboard and EuRoC folders).

pub mod dataset;
pub mod detection;
pub mod error;
pub mod hog;
pub mod logreg;
pub mod metrics;
pub mod pfm;
pub mod recognition;
pub mod report;
pub mod rig;
pub mod stereo;
pub mod tracking;
pub mod windows;

pub use crate::error::{EvalError, Result};

use serde::ser::{Serialize, SerializeMap, Serializer};

/// Results by name, in the order they were produced; serialised as a JSON object.
#[derive(Debug, Clone, PartialEq)]
pub struct Named<T>(pub Vec<(String, T)>);

impl<T> Named<T> {
    /// The entry called `name`.
    pub fn get(&self, name: &str) -> Option<&T> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

impl<T: Serialize> Serialize for Named<T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// Progress of a long evaluation; the CLI shows it as a bar.
pub trait Progress: Sync {
    /// `steps` more units of work are done.
    fn advance(&self, steps: u64);
}

/// No progress display.
pub struct NoProgress;

impl Progress for NoProgress {
    fn advance(&self, _steps: u64) {}
}

#[cfg(test)]
pub(crate) mod testdata {
    use crate::dataset::{GROUND_TRUTH, LEFT_IMAGE, RIGHT_IMAGE};
    use crate::pfm::{write_pfm, PfmImage};
    use std::path::Path;

    /// A tiny Middlebury folder: a textured grey left image, its right view shifted by `d` px,
    /// and a ground truth of `d` everywhere except the unknown first column.
    pub fn write_tiny_middlebury(dir: &Path, w: usize, h: usize, d: usize) {
        // Hash noise: no period along the rows.
        let tex = |x: usize, y: usize| -> u8 {
            let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            v ^= v >> 29;
            v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
            (v >> 56) as u8
        };
        let view = |shift: usize| {
            image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
                let v = tex(x as usize + shift, y as usize);
                image::Rgb([v, v, v])
            })
        };
        view(0).save(dir.join(LEFT_IMAGE)).unwrap();
        view(d).save(dir.join(RIGHT_IMAGE)).unwrap();
        let gt: Vec<f32> = (0..w * h)
            .map(|i| if i % w == 0 { f32::INFINITY } else { d as f32 })
            .collect();
        write_pfm(dir.join(GROUND_TRUTH), &PfmImage::grey(w, h, gt).unwrap()).unwrap();
    }
}
