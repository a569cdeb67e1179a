//! Histograms of oriented gradients (Dalal & Triggs, CVPR 2005), the descriptor of the few-shot
//! baseline `hog+logreg` ([`crate::logreg`]).
//!
//! A small implementation (no crate in the project's stack has one: imageproc's `hog` would bring
//! imageproc and its dependencies for one function): the sample is resized to
//! [`HOG_SAMPLE`] x [`HOG_SAMPLE`] grey, the gradient taken with the centred `[-1, 0, 1]`
//! differences, each pixel's magnitude voted into [`HOG_BINS`] unsigned orientation bins (0-180°,
//! split linearly between the two nearest bin centres), one histogram per
//! [`HOG_CELL`] x [`HOG_CELL`] cell; blocks of 2 x 2 cells, stride one cell, each normalised by
//! L2-Hys (L2, clipped at [`HOG_CLIP`], L2 again), as in the paper and scikit-image's default.

use cogstereo::sampling::{resize, SampleSize};
use cogstereo::ColorImage;

use crate::Result;

/// The side a sample is resized to (the project's standard sample size).
pub const HOG_SAMPLE: usize = 32;
/// Pixels per cell side: 4 x 4 cells at 32 x 32.
pub const HOG_CELL: usize = 8;
/// Orientation bins over 0-180° (Dalal & Triggs: 9).
pub const HOG_BINS: usize = 9;
/// Cells per block side.
pub const HOG_BLOCK: usize = 2;
/// L2-Hys clipping of a normalised block (Dalal & Triggs: 0.2).
pub const HOG_CLIP: f64 = 0.2;
/// Added to a block's squared norm: a flat block gives zeros, not NaN.
const NORM_EPS: f64 = 1e-6;

/// Cells per side.
const CELLS: usize = HOG_SAMPLE / HOG_CELL;
/// Blocks per side (stride one cell).
const BLOCKS: usize = CELLS - HOG_BLOCK + 1;

/// Length of a HOG vector: 3 x 3 blocks of 2 x 2 cells of 9 bins, 324 values.
pub const HOG_LEN: usize = BLOCKS * BLOCKS * HOG_BLOCK * HOG_BLOCK * HOG_BINS;

/// The HOG vector of a whole image taken as one sample.
pub fn hog(img: &ColorImage) -> Result<Vec<f64>> {
    let size = SampleSize {
        u: HOG_SAMPLE,
        v: HOG_SAMPLE,
    };
    let small = resize(img, img.rect(), size)?;
    Ok(hog_of_grey(&small.grey(), HOG_SAMPLE))
}

/// HOG of a `side` x `side` grey plane (`side` = [`HOG_SAMPLE`]).
fn hog_of_grey(grey: &[f32], side: usize) -> Vec<f64> {
    let at = |x: usize, y: usize| f64::from(grey[y * side + x]);
    let mut cells = vec![[0.0f64; HOG_BINS]; CELLS * CELLS];
    let bin_width = std::f64::consts::PI / HOG_BINS as f64;
    for y in 0..side {
        for x in 0..side {
            // Centred differences, one-sided at the border.
            let gx = at((x + 1).min(side - 1), y) - at(x.saturating_sub(1), y);
            let gy = at(x, (y + 1).min(side - 1)) - at(x, y.saturating_sub(1));
            let mag = gx.hypot(gy);
            if mag == 0.0 {
                continue;
            }
            // Unsigned orientation in [0, pi), voted between the two nearest bin centres.
            let theta = gy.atan2(gx).rem_euclid(std::f64::consts::PI);
            let pos = theta / bin_width - 0.5;
            let lo = pos.floor();
            let frac = pos - lo;
            let b0 = (lo as i64).rem_euclid(HOG_BINS as i64) as usize;
            let b1 = (b0 + 1) % HOG_BINS;
            let cell = &mut cells[(y / HOG_CELL).min(CELLS - 1) * CELLS + (x / HOG_CELL).min(CELLS - 1)];
            cell[b0] += mag * (1.0 - frac);
            cell[b1] += mag * frac;
        }
    }
    let mut out = Vec::with_capacity(HOG_LEN);
    for by in 0..BLOCKS {
        for bx in 0..BLOCKS {
            let mut block: Vec<f64> = (0..HOG_BLOCK)
                .flat_map(|dy| (0..HOG_BLOCK).map(move |dx| (by + dy) * CELLS + bx + dx))
                .flat_map(|c| cells[c])
                .collect();
            l2_normalise(&mut block);
            block.iter_mut().for_each(|v| *v = v.min(HOG_CLIP));
            l2_normalise(&mut block);
            out.extend(block);
        }
    }
    out
}

fn l2_normalise(v: &mut [f64]) {
    let n = (v.iter().map(|x| x * x).sum::<f64>() + NORM_EPS).sqrt();
    v.iter_mut().for_each(|x| *x /= n);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stripes(vertical: bool) -> ColorImage {
        let grey: Vec<f32> = (0..HOG_SAMPLE * HOG_SAMPLE)
            .map(|i| {
                let t = if vertical { i % HOG_SAMPLE } else { i / HOG_SAMPLE };
                if (t / 4) % 2 == 0 {
                    40.0
                } else {
                    200.0
                }
            })
            .collect();
        ColorImage::from_grey(HOG_SAMPLE, HOG_SAMPLE, grey).unwrap()
    }

    /// The share of the votes in bin `b`, summed over the vector.
    fn bin_share(v: &[f64], b: usize) -> f64 {
        let total: f64 = v.iter().sum();
        v.iter().skip(b).step_by(HOG_BINS).sum::<f64>() / total
    }

    #[test]
    fn stripes_vote_into_their_gradient_direction() {
        // Vertical stripes: horizontal gradient, theta = 0, split between bins 0 and 8 (centres
        // at 10 and 170 degrees); horizontal stripes: theta = 90 degrees, bin 4 (centre 90).
        let v = hog(&stripes(true)).unwrap();
        let h = hog(&stripes(false)).unwrap();
        assert_eq!(v.len(), HOG_LEN);
        assert!(bin_share(&v, 0) + bin_share(&v, HOG_BINS - 1) > 0.99, "{v:?}");
        assert!(bin_share(&h, 4) > 0.99);
    }

    #[test]
    fn blocks_are_unit_length_and_contrast_does_not_matter() {
        let a = hog(&stripes(true)).unwrap();
        let b = hog(&stripes(true).with_gain(0.5)).unwrap();
        for block in a.chunks(HOG_BLOCK * HOG_BLOCK * HOG_BINS) {
            let n: f64 = block.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((n - 1.0).abs() < 1e-5, "{n}");
        }
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-6);
        }
    }

    #[test]
    fn a_flat_image_gives_zeros() {
        let v = hog(&ColorImage::filled(10, 10, [90.0; 3])).unwrap();
        assert_eq!(v.len(), HOG_LEN);
        assert!(v.iter().all(|x| *x == 0.0));
    }
}
