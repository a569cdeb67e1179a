//! Spatial layout in the descriptor: the paper's statistics (Eq. 7-10) on a g x g sub-grid of the
//! sample, that is, the top-down sampling of section 5 applied inside the sample.
//!
//! The whole-sample statistics of Eq. 11 barely change when a window slides or when an entity's
//! parts move; a grid of cells keeps where the energy is. Each
//! cell's statistics are normalised by the sample's own, so that the descriptor does not depend on
//! contrast or sample size, and its mean and std not on brightness either (the spreads are
//! intensity-weighted, Eq. 9-10, so an offset flattens them; reading note 7: raw features differ
//! in scale by three orders of magnitude):
//! - mean: `(cell mean - sample mean) / sample std`;
//! - std: `cell std / sample std`;
//! - sigma_u, sigma_v: divided by the cell's width and height (a uniform cell gives 0.29).
//!
//! Each cell also keeps the orientation of its gradient. With `orientations` = 0 that is the mean
//! structure tensor `[Ch^2, Cv^2, Ch Cv]` of the paper's two Sobel responses (Eq. 4-5, before their
//! norm), divided by the sample's mean gradient energy. The norm of Eq. 6 discards that direction,
//! and few-shot digits need it (docs/EVALUATION.md, the ablation from `paper` to `default`).
//!
//! With `orientations` > 0 (the default preset's [`DEFAULT_ORIENTATIONS`]) each cell keeps a
//! histogram of its gradient orientations instead of the tensor (as HOG, Dalal & Triggs 2005, on
//! the paper's sub-grid): every pixel votes the magnitude of its
//! strongest channel's Sobel response (Eq. 4-6) into the two nearest of `orientations` unsigned
//! bins over 0-180°; each cell's histogram is divided by its own L2 norm plus
//! [`HISTOGRAM_FLOOR`] times the sample's mean magnitude per pixel (times the cell's area), so
//! that it depends on the sample alone, and a flat cell gives almost nothing rather than
//! amplified noise. The tensor's three numbers cannot tell a cell of two crossing strokes from a
//! blob; the histogram can (docs/EVALUATION.md gives what each step buys on digits and LFW).
//!
//! With the histograms come three texture statistics, one per channel: the whole sample's mean
//! gradient magnitude over its standard deviation ([`TEXTURE_LEN`], log-compressed). The cells'
//! statistics are each divided by the sample's own, so they cannot tell a busy texture (foliage,
//! fur) from a face whose cells vary as much; this ratio can.

use super::spatial::{magnitude, smooth, sobel_responses};
use super::stats::{region_moments, MatrixStats, Moments};
use super::{MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::{ColorImage, CHANNELS};
use crate::sampling::Grid;
use crate::{Rect, Result};

/// Cells per side of the default layout (4 x 4 = 16 cells).
pub const DEFAULT_LAYOUT_GRID: usize = 4;
/// Added to a sample's std before dividing by it: a flat sample (std 0) gives zeros, not NaN.
/// In grey levels, well below the noise of an 8-bit camera.
pub(crate) const STD_EPS: f64 = 1.0;

/// Weights of the four statistics after normalisation. Measured on digits and LFW faces (1-NN over
/// 20 draws): the cell means carry most of the information, the std half as much; the spreads,
/// whose position information the grid already holds, neither help nor hurt at weight 1.
const STAT_WEIGHTS: [f64; STATS_PER_MATRIX] = [1.0, 0.5, 1.0, 1.0];
/// Weights of the six matrices: gradient magnitudes (Sobel of 8-bit data, up to ~1400) would drown
/// the smoothed colours at equal weight; the orientation block carries the gradient information.
const MATRIX_WEIGHTS: [f64; MATRICES_PER_DOMAIN] = [1.0, 1.0, 1.0, 0.25, 0.25, 0.25];
/// Weight of the orientation block (structure tensor) against the statistics.
const ORIENTATION_WEIGHT: f64 = 1.5;
/// Structure tensor entries per channel and cell: Ch^2, Cv^2, Ch Cv.
const TENSOR_LEN: usize = 3;
/// Orientation bins of the default preset's histograms (Dalal & Triggs: 9 unsigned bins).
pub const DEFAULT_ORIENTATIONS: usize = 9;
/// A cell's histogram is divided by its L2 norm plus this share of the sample's mean gradient
/// magnitude per pixel times the cell's area: a cell much flatter than the sample stays near 0.
pub const HISTOGRAM_FLOOR: f64 = 0.2;
/// Weight of the histograms against the statistics. Measured with 1-NN (5 draws): digits 93.2 /
/// 93.7 / 94.4 / 94.4% at 1 / 2 / 4 / 10, LFW two labels best at 4 (92.4%; 89.8% at 10). But a
/// scan then ranks the EuRoC board's windows by the histograms more than by where its light and
/// dark cells lie, and on that self-similar board picks boxes shifted by a square (found 88, 91,
/// 94 of 94 at 4, 3, 2.5): 2.5 keeps `eval detection` and nearly all of recognition (digits
/// forced 94.1%, LFW AUC 0.997 / 0.980; 5 draws).
const HISTOGRAM_WEIGHT: f64 = 2.5;
/// Texture statistics after the histograms: one per channel ([`texture`]).
pub const TEXTURE_LEN: usize = CHANNELS;
/// Weight of the texture statistics: a value near 1 against some 500 others needs a large one to
/// count. Measured (5 draws of 10 shots, `eval recognition`): LFW faces against background crops
/// AUC 0.980 / 0.988 / 0.990 / 0.992 at 0 / 8 / 12 / 16, digits 1-NN 94.1 / 94.4 / 94.4 / 94.2%.
const TEXTURE_WEIGHT: f64 = 12.0;

/// Length of the orientation histograms of a `grid` x `grid` layout.
pub const fn histograms_len(grid: usize, orientations: usize) -> usize {
    grid * grid * orientations
}

/// Length of the statistics of a `grid` x `grid` layout (what [`coarse_cells`] reads).
const fn statistics_len(grid: usize) -> usize {
    grid * grid * MATRICES_PER_DOMAIN * STATS_PER_MATRIX
}

/// Length of the layout descriptor of a `grid` x `grid` layout with the structure tensor.
pub const fn layout_len(grid: usize) -> usize {
    statistics_len(grid) + grid * grid * CHANNELS * TENSOR_LEN
}

/// Length of the layout descriptor: the statistics, then the tensor (`orientations` = 0) or the
/// orientation histograms and the texture statistics.
pub const fn descriptor_len(grid: usize, orientations: usize) -> usize {
    if orientations == 0 {
        layout_len(grid)
    } else {
        statistics_len(grid) + histograms_len(grid, orientations) + TEXTURE_LEN
    }
}

/// A channel's texture statistic: ln(1 + the mean of its gradient magnitude (Eq. 6) over its
/// standard deviation (Eq. 8)), both of the whole sample. It says how much of the sample's
/// contrast lies in fine detail rather than in its layout, which the per-cell statistics,
/// normalised by the sample's own, cannot: foliage or fur, whose cells vary like a face's, has
/// several times a face's gradient for the same contrast. Independent of contrast and brightness.
fn texture(colour: MatrixStats, gradient: MatrixStats) -> f64 {
    (gradient.mean / (colour.std + STD_EPS)).ln_1p()
}

fn normalised(cell: MatrixStats, sample: MatrixStats, w: usize, h: usize) -> [f64; STATS_PER_MATRIX] {
    let scale = sample.std + STD_EPS;
    [
        (cell.mean - sample.mean) / scale * STAT_WEIGHTS[0],
        cell.std / scale * STAT_WEIGHTS[1],
        cell.sigma_u / w as f64 * STAT_WEIGHTS[2],
        cell.sigma_v / h as f64 * STAT_WEIGHTS[3],
    ]
}

/// The layout descriptor of an image taken as one sample: for each cell of a `grid` x `grid`
/// grid (row by row) and each of the six time-domain matrices, the normalised
/// `[mean, std, sigma_u, sigma_v]`; then each channel's per-cell structure tensor, or with
/// `orientations` > 0 each cell's orientation histogram ([`orientation_histograms`]).
///
/// Each filter runs once: the Sobel responses give both the magnitudes of Eq. 6 and the tensor,
/// and the whole sample's moments are the sum of its cells' (the grid partitions it).
pub fn layout_features(img: &ColorImage, grid: usize, orientations: usize) -> Result<Vec<f64>> {
    let (w, h) = (img.width(), img.height());
    let g = Grid {
        dv: grid.min(h).max(1),
        dh: grid.min(w).max(1),
    };
    let cells: Vec<Rect> = g.cells(img.rect()).map(|(_, r)| r).collect();
    let smoothed: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| smooth(img.plane(c), w, h));
    // C_h and C_v of Eq. 4-5 per channel.
    let responses: [(Vec<f32>, Vec<f32>); CHANNELS] = std::array::from_fn(|c| sobel_responses(&smoothed[c], w, h));
    let magnitudes: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| magnitude(&responses[c].0, &responses[c].1));
    let [r0, g0, b0] = &smoothed;
    let [r1, g1, b1] = &magnitudes;
    let matrices: [&[f32]; MATRICES_PER_DOMAIN] = [r0, g0, b0, r1, g1, b1];

    let coord = |i: usize| i as f64;
    let per_cell: Vec<[Moments; MATRICES_PER_DOMAIN]> = cells
        .iter()
        .map(|&cell| std::array::from_fn(|m| region_moments(matrices[m], w, cell, coord, coord)))
        .collect();
    let whole: [MatrixStats; MATRICES_PER_DOMAIN] = std::array::from_fn(|m| {
        let mut total = Moments::default();
        for (cell, moments) in cells.iter().zip(&per_cell) {
            total.merge(&moments[m].offset(cell.x as f64, cell.y as f64));
        }
        total.stats()
    });
    let mut out = Vec::with_capacity(layout_len(grid));
    for (cell, moments) in cells.iter().zip(&per_cell) {
        for (m, mo) in moments.iter().enumerate() {
            out.extend(
                normalised(mo.stats(), whole[m], cell.w, cell.h)
                    .iter()
                    .map(|v| v * MATRIX_WEIGHTS[m]),
            );
        }
    }
    // A grid clipped by a tiny image still yields a vector of the configured length.
    out.resize(statistics_len(grid), 0.0);
    if orientations == 0 {
        for (gh, gv) in &responses {
            orientation(gh, gv, w, &cells, &mut out);
        }
    } else {
        out.extend(orientation_histograms(&responses, &magnitudes, w, &cells, orientations));
        out.extend((0..CHANNELS).map(|c| TEXTURE_WEIGHT * texture(whole[c], whole[CHANNELS + c])));
    }
    out.resize(descriptor_len(grid, orientations), 0.0);
    Ok(out)
}

crate::avx2_dispatch! {
    /// Each cell's histogram of gradient orientations (see the module's documentation), row by row,
    /// `orientations` values a cell. `magnitudes` are the responses' norms (Eq. 6). Compiled for
    /// AVX2 where the CPU has it: the floors of the bin positions are then one instruction.
    pub fn orientation_histograms(
        responses: &[(Vec<f32>, Vec<f32>); CHANNELS],
        magnitudes: &[Vec<f32>; CHANNELS],
        w: usize,
        cells: &[Rect],
        orientations: usize,
    ) -> Vec<f64> {
        let n = responses[0].0.len();
        // Each pixel's strongest channel (the first of equals): its magnitude and unsigned angle. One
        // arctangent a pixel, of that channel only.
        let mut magnitude = vec![0.0f64; n];
        let mut angle = vec![0.0f64; n];
        for i in 0..n {
            let mut best = 0;
            for c in 1..CHANNELS {
                if magnitudes[c][i] > magnitudes[best][i] {
                    best = c;
                }
            }
            let m = f64::from(magnitudes[best][i]);
            if m > 0.0 {
                // C_h differentiates across rows (d/dy), C_v across columns (d/dx).
                let (gh, gv) = &responses[best];
                magnitude[i] = m;
                angle[i] = half_turn(f64::from(gh[i]).atan2(f64::from(gv[i])));
            }
        }
        let mean = magnitude.iter().sum::<f64>() / n.max(1) as f64;
        let bin_width = std::f64::consts::PI / orientations as f64;
        let bins = orientations as i64;
        let mut out = Vec::with_capacity(cells.len() * orientations);
        let mut hist = vec![0.0f64; orientations];
        for cell in cells {
            hist.iter_mut().for_each(|h| *h = 0.0);
            for y in cell.y..cell.bottom() {
                for i in y * w + cell.x..y * w + cell.right() {
                    if magnitude[i] == 0.0 {
                        continue;
                    }
                    // Split between the two nearest bin centres.
                    let pos = angle[i] / bin_width - 0.5;
                    let lo = pos.floor();
                    let frac = pos - lo;
                    // The bin below, wrapped: a bin from -1 (an angle under half a bin) to
                    // `orientations` - 1 without a division.
                    let li = lo as i64;
                    let b0 = if (0..bins).contains(&li) {
                        li as usize
                    } else if li == -1 {
                        orientations - 1
                    } else {
                        li.rem_euclid(bins) as usize
                    };
                    let b1 = if b0 + 1 == orientations { 0 } else { b0 + 1 };
                    hist[b0] += magnitude[i] * (1.0 - frac);
                    hist[b1] += magnitude[i] * frac;
                }
            }
            let norm = hist.iter().map(|h| h * h).sum::<f64>().sqrt();
            let scale = HISTOGRAM_WEIGHT / (norm + HISTOGRAM_FLOOR * mean * cell.area() as f64 + STD_EPS);
            out.extend(hist.iter().map(|h| h * scale));
        }
        out
    }
}

/// `a.rem_euclid(PI)` for an angle `a` of `atan2` (in [-PI, PI]): the same value without the
/// library remainder, which is exact and the identity below PI in magnitude.
#[inline(always)]
fn half_turn(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let r = if a.abs() < pi { a } else { a % pi };
    if r < 0.0 {
        r + pi
    } else {
        r
    }
}

/// The coarse part of a layout descriptor, per cell (row by row): the normalised mean of each
/// smoothed channel (`colour`) or their average (grey), then the normalised std of the channels
/// and the normalised mean of their gradient magnitude, each averaged over the channels, with their
/// weights divided out: `CHANNELS + 2` or 3 values a cell. This is what a scan's cheap stage can
/// compute from summed-area tables ([`crate::recognition::scan`]); `None` when `v` is not a
/// layout descriptor of `grid`.
pub fn coarse_cells(v: &[f64], grid: usize, colour: bool) -> Option<Vec<f64>> {
    let per_cell = MATRICES_PER_DOMAIN * STATS_PER_MATRIX;
    if grid == 0 || v.len() < statistics_len(grid) {
        return None;
    }
    let at = |cell: usize, m: usize, stat: usize| {
        v[cell * per_cell + m * STATS_PER_MATRIX + stat] / (STAT_WEIGHTS[stat] * MATRIX_WEIGHTS[m])
    };
    let mean3 = |cell: usize, first: usize, stat: usize| {
        (0..CHANNELS).map(|c| at(cell, first + c, stat)).sum::<f64>() / CHANNELS as f64
    };
    let mut out = Vec::new();
    for cell in 0..grid * grid {
        if colour {
            out.extend((0..CHANNELS).map(|c| at(cell, c, 0)));
        } else {
            out.push(mean3(cell, 0, 0));
        }
        out.push(mean3(cell, 0, 1));
        out.push(mean3(cell, CHANNELS, 0));
    }
    Some(out)
}

crate::avx2_dispatch! {
    /// Appends one channel's per-cell structure tensor from its Sobel responses, normalised by the
    /// sample's gradient energy.
    fn orientation(gh: &[f32], gv: &[f32], w: usize, cells: &[Rect], out: &mut Vec<f64>) -> () {
        let energy = gh.iter().zip(gv).map(|(a, b)| f64::from(a * a + b * b)).sum::<f64>() / gh.len().max(1) as f64;
        // One grey level of gradient energy: a flat sample gives zeros.
        let scale = ORIENTATION_WEIGHT / (energy + STD_EPS);
        for cell in cells {
            let mut t = [0.0f64; TENSOR_LEN];
            for y in cell.y..cell.bottom() {
                let row = y * w + cell.x..y * w + cell.right();
                for (&a, &b) in gh[row.clone()].iter().zip(&gv[row]) {
                    let (a, b) = (f64::from(a), f64::from(b));
                    t[0] += a * a;
                    t[1] += b * b;
                    t[2] += a * b;
                }
            }
            out.extend(t.map(|v| v / cell.area() as f64 * scale));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_turn_is_the_euclidean_remainder_of_every_arctangent() {
        let pi = std::f64::consts::PI;
        let mut angles = vec![pi, -pi, 0.0, -0.0, 1e-300, -1e-300, -1e-17, pi - 1e-15, -pi + 1e-15];
        // Arctangents over a grid of responses, both signs of each.
        for gy in -20..=20 {
            for gx in -20..=20 {
                angles.push(f64::from(gy as f32 * 0.37).atan2(f64::from(gx as f32 * 1.3)));
            }
        }
        for a in angles {
            assert_eq!(half_turn(a).to_bits(), a.rem_euclid(pi).to_bits(), "{a}");
        }
    }

    #[test]
    fn fine_texture_has_the_larger_texture_statistic_at_equal_contrast() {
        // Two grey patterns of the same amplitude: stripes 32 px and 4 px apart.
        let (w, h) = (32, 32);
        let stripes = |period: f32| -> ColorImage {
            let grey = (0..w * h)
                .map(|i| 128.0 + 60.0 * (std::f32::consts::TAU * (i % w) as f32 / period).sin())
                .collect();
            ColorImage::from_grey(w, h, grey).unwrap()
        };
        // The ratio itself, the log and the weight undone.
        let tail = |img: &ColorImage| -> Vec<f64> {
            let f = layout_features(img, 4, 9).unwrap();
            f[f.len() - TEXTURE_LEN..]
                .iter()
                .map(|v| (v / TEXTURE_WEIGHT).exp_m1())
                .collect()
        };
        let (smooth, fine) = (tail(&stripes(32.0)), tail(&stripes(4.0)));
        for c in 0..TEXTURE_LEN {
            assert!(
                fine[c] > 3.0 * smooth[c],
                "channel {c}: fine {} vs smooth {}",
                fine[c],
                smooth[c]
            );
        }
        // A flat sample has no texture, and no NaN.
        let flat = ColorImage::from_grey(w, h, vec![90.0; w * h]).unwrap();
        assert!(tail(&flat).iter().all(|v| *v == 0.0));
    }

    #[test]
    fn contrast_does_not_change_the_layout() {
        let (w, h) = (16, 16);
        let grey: Vec<f32> = (0..w * h)
            .map(|i| 60.0 + 50.0 * ((i % w) as f32 / 2.5).sin() * ((i / w) as f32 / 3.5).cos())
            .collect();
        let a = ColorImage::from_grey(w, h, grey.clone()).unwrap();
        let b = ColorImage::from_grey(w, h, grey.iter().map(|v| 2.0 * v).collect()).unwrap();
        let (fa, fb) = (layout_features(&a, 4, 9).unwrap(), layout_features(&b, 4, 9).unwrap());
        assert_eq!(fa.len(), descriptor_len(4, 9));
        assert_eq!(layout_features(&a, 4, 0).unwrap().len(), layout_len(4));
        for (i, (x, y)) in fa.iter().zip(&fb).enumerate() {
            // Only STD_EPS breaks the invariance.
            assert!((x - y).abs() < 0.05 * x.abs().max(1.0), "{i}: {x} vs {y}");
        }
    }

    /// The first implementation: the cell statistics from summed-area tables of the sample.
    fn by_summed_area_tables(img: &ColorImage, grid: usize) -> Vec<f64> {
        use crate::features::integral::TimeIntegrals;
        let g = Grid { dv: grid, dh: grid };
        let sat = TimeIntegrals::new(img);
        let whole = sat.window_moments(img.rect()).unwrap().map(|m| m.stats());
        let mut out = Vec::new();
        for (_, cell) in g.cells(img.rect()) {
            for (m, mo) in sat.window_moments(cell).unwrap().iter().enumerate() {
                out.extend(
                    normalised(mo.stats(), whole[m], cell.w, cell.h)
                        .iter()
                        .map(|v| v * MATRIX_WEIGHTS[m]),
                );
            }
        }
        out
    }

    #[test]
    fn direct_cell_sums_equal_the_summed_area_tables() {
        let (w, h) = (32, 32);
        let plane = |k: f32| -> Vec<f32> {
            (0..w * h)
                .map(|i| 128.0 + 100.0 * ((i % w) as f32 / (2.0 + k)).sin() * ((i / w) as f32 / (3.0 + k)).cos())
                .collect()
        };
        let img = ColorImage::from_planes(w, h, [plane(0.0), plane(1.3), plane(2.1)]).unwrap();
        for grid in [1, 3, 4] {
            let direct = layout_features(&img, grid, 0).unwrap();
            let tables = by_summed_area_tables(&img, grid);
            for (i, (a, b)) in tables.iter().zip(&direct).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                    "grid {grid}, value {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn flat_sample_gives_zeros_for_intensity_stats() {
        let img = ColorImage::filled(8, 8, [50.0; 3]);
        let f = layout_features(&img, 2, 9).unwrap();
        assert!(f.iter().all(|v| v.is_finite()));
        assert_eq!(f[0], 0.0);
        assert_eq!(f[1], 0.0);
        assert!(
            f[statistics_len(2)..].iter().all(|v| *v == 0.0),
            "no gradient, no histogram"
        );
    }

    #[test]
    fn histograms_vote_into_the_gradient_direction_of_each_cell() {
        // Left half vertical stripes (horizontal gradient, 0 degrees: bins 0 and 8), right half
        // horizontal stripes (90 degrees: bin 4).
        let (w, h) = (32, 32);
        let grey: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let t = if x < w / 2 { x } else { y };
                if (t / 3) % 2 == 0 {
                    30.0
                } else {
                    220.0
                }
            })
            .collect();
        let img = ColorImage::from_grey(w, h, grey).unwrap();
        let f = layout_features(&img, 2, 9).unwrap();
        let hist = &f[statistics_len(2)..f.len() - TEXTURE_LEN];
        assert_eq!(hist.len(), histograms_len(2, 9));
        let share = |cell: usize, bins: &[usize]| {
            let c = &hist[cell * 9..(cell + 1) * 9];
            bins.iter().map(|&b| c[b]).sum::<f64>() / c.iter().sum::<f64>()
        };
        // Cells row by row: 0 and 2 on the left, 1 and 3 on the right (the centre column mixes).
        assert!(share(0, &[0, 8]) > 0.8, "{hist:?}");
        assert!(share(3, &[4]) > 0.8, "{hist:?}");
        // Unit-ish length: a textured cell's histogram is divided by about its own norm.
        let n: f64 = hist[27..36].iter().map(|v| v * v).sum::<f64>().sqrt() / HISTOGRAM_WEIGHT;
        assert!(n > 0.3 && n < 1.0, "{n}");
    }
}
