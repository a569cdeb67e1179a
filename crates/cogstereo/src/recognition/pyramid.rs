//! One feature pyramid per frame, shared by every entity: aggregated channels on cells of
//! [`CELL`] x [`CELL`] pixels (Dollar et al., "Fast feature pyramids", 2014), at
//! [`PyramidConfig::scales_per_octave`] scales per octave.
//!
//! Each cell holds sums over its pixels of the paper's time-domain matrices: the three smoothed
//! colour channels (Eq. 2) and their squares, the Sobel gradient magnitude of the grey level
//! (Eq. 4-6) and its square, and the magnitude voted into [`ORIENTATION_BINS`] unsigned
//! orientation bins. From sums, the statistics of any block of cells (a window's cell of a
//! layout) are a few additions: the mean and std of Eq. 7-8 without going back to the pixels.
//!
//! The channels are computed from the pixels once per octave (the image halved each time); the
//! scales between are the octave's cell maps resampled by area. Each window's statistics are
//! normalised by the window's own (mean and std), so the factor by which a channel changes
//! between a real and a resampled scale (the power law of fast feature pyramids) cancels; with
//! [`PyramidConfig::approximate`] off every scale is computed from its resized image.

use crate::features::spatial::{smooth, sobel_responses};
use crate::image::{ColorImage, CHANNELS};
use crate::sampling::{resize, SampleSize};
use crate::{Rect, Result};

/// A cell's side in pixels.
pub const CELL: usize = 4;
/// Unsigned orientation bins over 0-180 degrees (fast feature pyramids use six).
pub const ORIENTATION_BINS: usize = 6;
/// Channel index of the first colour sum; colour `c`'s sum of squares is at `SQUARES + c`.
pub const COLOUR: usize = 0;
/// Channel index of the first colour sum of squares.
pub const SQUARES: usize = CHANNELS;
/// Channel index of the gradient magnitude sum.
pub const GRADIENT: usize = 2 * CHANNELS;
/// Channel index of the gradient magnitude's sum of squares.
pub const GRADIENT_SQUARES: usize = GRADIENT + 1;
/// Channel index of the first orientation bin.
pub const ORIENTATION: usize = GRADIENT + 2;
/// Channels per cell.
pub const CELL_CHANNELS: usize = ORIENTATION + ORIENTATION_BINS;
/// Scales per octave of the default pyramid.
pub const DEFAULT_SCALES_PER_OCTAVE: usize = 8;
/// A scale is kept while its image has at least this many cells on its shorter side.
const MIN_CELLS: usize = 4;

/// How the pyramid is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PyramidConfig {
    /// Scales per octave: scale `l` is `2^(-l / n)` of the image.
    pub scales_per_octave: usize,
    /// Resample the scales between octaves from the octave's cells (fast); off, compute each
    /// from its resized image.
    pub approximate: bool,
    /// The largest scale kept (1: the image itself); smaller scales find larger windows.
    pub max_scale: f64,
    /// The smallest scale kept.
    pub min_scale: f64,
}

impl Default for PyramidConfig {
    fn default() -> Self {
        Self {
            scales_per_octave: DEFAULT_SCALES_PER_OCTAVE,
            approximate: true,
            max_scale: 1.0,
            min_scale: 0.0,
        }
    }
}

/// The cells of one scale: `cols` x `rows` cells, [`CELL_CHANNELS`] sums each, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// This level's size over the image's (both axes).
    pub scale: f64,
    pub cols: usize,
    pub rows: usize,
    pub cells: Vec<f32>,
}

impl Level {
    /// The channels of cell (`col`, `row`).
    #[inline(always)]
    pub fn cell(&self, col: usize, row: usize) -> &[f32] {
        &self.cells[(row * self.cols + col) * CELL_CHANNELS..][..CELL_CHANNELS]
    }

    /// The box of the image's pixels that `w` x `h` cells at (`col`, `row`) cover.
    pub fn image_rect(&self, col: usize, row: usize, w: usize, h: usize) -> Rect {
        let px = |c: usize| (c as f64 * CELL as f64 / self.scale).round() as usize;
        let (x0, y0) = (px(col), px(row));
        Rect::new(x0, y0, px(col + w) - x0, px(row + h) - y0)
    }

    /// The level's pixels per image pixel, for `n` cells: how many image pixels `n` cells span.
    pub fn pixels(&self, n: usize) -> f64 {
        n as f64 * CELL as f64 / self.scale
    }
}

/// The shared channels of one frame at every scale, finest first.
#[derive(Debug, Clone)]
pub struct ChannelPyramid {
    pub width: usize,
    pub height: usize,
    pub levels: Vec<Level>,
}

/// The orientation bin of the Sobel responses `(gh, gv)` (C_h across rows, C_v across columns):
/// `floor(angle / 30 degrees)` of the unsigned angle `atan2(gh, gv)` in [0, 180), by
/// comparisons with the bin edges' tangents rather than an arctangent.
#[inline(always)]
pub fn orientation_bin(gh: f32, gv: f32) -> usize {
    const T30: f32 = 0.577_350_3;
    const T60: f32 = 1.732_050_8;
    // Fold the angle into [0, 180]: (gh, gv) and (-gh, -gv) are one orientation.
    let (y, x) = if gh < 0.0 || (gh == 0.0 && gv < 0.0) {
        (-gh, -gv)
    } else {
        (gh, gv)
    };
    let ax = x.abs();
    if x > 0.0 {
        if y < T30 * ax {
            0
        } else if y < T60 * ax {
            1
        } else {
            2
        }
    } else if x == 0.0 {
        // 90 degrees exactly, or no gradient (a flat pixel votes nothing anyway).
        if y > 0.0 {
            3
        } else {
            0
        }
    } else if y > T60 * ax {
        3
    } else if y > T30 * ax {
        4
    } else {
        5
    }
}

/// The cell channels of a whole image (see the module documentation): `w / CELL` x `h / CELL`
/// cells, the pixels past the last whole cell left out.
pub fn cell_channels(img: &ColorImage) -> Level {
    let (w, h) = (img.width(), img.height());
    let (cols, rows) = (w / CELL, h / CELL);
    let mut cells = vec![0.0f32; cols * rows * CELL_CHANNELS];
    if cols == 0 || rows == 0 {
        return Level {
            scale: 1.0,
            cols,
            rows,
            cells,
        };
    }
    let planes: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| smooth(img.plane(c), w, h));
    let grey: Vec<f32> = (0..w * h)
        .map(|i| planes.iter().map(|p| p[i]).sum::<f32>() / CHANNELS as f32)
        .collect();
    let (gh, gv) = sobel_responses(&grey, w, h);
    for y in 0..rows * CELL {
        let row = (y / CELL) * cols;
        for x in 0..cols * CELL {
            let i = y * w + x;
            let cell = &mut cells[(row + x / CELL) * CELL_CHANNELS..][..CELL_CHANNELS];
            for (c, p) in planes.iter().enumerate() {
                let v = p[i];
                cell[COLOUR + c] += v;
                cell[SQUARES + c] += v * v;
            }
            let (a, b) = (gh[i], gv[i]);
            let m = (a * a + b * b).sqrt();
            cell[GRADIENT] += m;
            cell[GRADIENT_SQUARES] += m * m;
            if m > 0.0 {
                cell[ORIENTATION + orientation_bin(a, b)] += m;
            }
        }
    }
    Level {
        scale: 1.0,
        cols,
        rows,
        cells,
    }
}

/// Area weights of `dst` outputs over `src` inputs (`dst <= src`): output `i` covers the inputs
/// `[i src / dst, (i + 1) src / dst)`, each input by the length it shares, over the length.
fn area_weights(src: usize, dst: usize) -> Vec<Vec<(usize, f32)>> {
    let f = src as f64 / dst.max(1) as f64;
    (0..dst)
        .map(|i| {
            let (a, b) = (i as f64 * f, (i as f64 + 1.0) * f);
            let mut taps = Vec::new();
            let mut j = a.floor() as usize;
            while (j as f64) < b && j < src {
                let overlap = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0);
                if overlap > 0.0 {
                    taps.push((j, (overlap / f) as f32));
                }
                j += 1;
            }
            taps
        })
        .collect()
}

/// `level`'s cells resampled by area to `cols` x `rows` (no more than it has): each new cell's
/// sums are the area-weighted mean of the cells it covers, sums over a cell's worth of area.
fn resample(level: &Level, cols: usize, rows: usize, scale: f64) -> Level {
    let (wx, wy) = (area_weights(level.cols, cols), area_weights(level.rows, rows));
    // Along the rows first, then down the columns.
    let mut across = vec![0.0f32; level.rows * cols * CELL_CHANNELS];
    for r in 0..level.rows {
        for (c, taps) in wx.iter().enumerate() {
            let out = &mut across[(r * cols + c) * CELL_CHANNELS..][..CELL_CHANNELS];
            for &(j, wgt) in taps {
                for (o, v) in out.iter_mut().zip(level.cell(j, r)) {
                    *o += wgt * v;
                }
            }
        }
    }
    let mut cells = vec![0.0f32; rows * cols * CELL_CHANNELS];
    for (r, taps) in wy.iter().enumerate() {
        for &(j, wgt) in taps {
            let src = &across[j * cols * CELL_CHANNELS..][..cols * CELL_CHANNELS];
            let out = &mut cells[r * cols * CELL_CHANNELS..][..cols * CELL_CHANNELS];
            for (o, v) in out.iter_mut().zip(src) {
                *o += wgt * v;
            }
        }
    }
    Level {
        scale,
        cols,
        rows,
        cells,
    }
}

/// The first `cols` x `rows` cells of `level` (or all it has), at `scale`: a resized image's
/// rounded size may hold a cell more than the scale's own.
fn cropped(level: &Level, cols: usize, rows: usize, scale: f64) -> Level {
    let (cols, rows) = (cols.min(level.cols), rows.min(level.rows));
    let mut cells = Vec::with_capacity(cols * rows * CELL_CHANNELS);
    for r in 0..rows {
        cells.extend_from_slice(&level.cells[r * level.cols * CELL_CHANNELS..][..cols * CELL_CHANNELS]);
    }
    Level {
        scale,
        cols,
        rows,
        cells,
    }
}

/// `img` resized by `scale` (each side rounded, at least one pixel).
fn scaled(img: &ColorImage, scale: f64) -> Result<ColorImage> {
    let size = SampleSize {
        u: ((img.width() as f64 * scale).round() as usize).max(1),
        v: ((img.height() as f64 * scale).round() as usize).max(1),
    };
    resize(img, img.rect(), size)
}

impl ChannelPyramid {
    /// The pyramid of `img` (see the module documentation): scales `2^(-l / n)` from
    /// `config.max_scale` (at most 1) down to `config.min_scale`, while a scale has
    /// [`MIN_CELLS`] cells on its shorter side.
    pub fn new(img: &ColorImage, config: &PyramidConfig) -> Result<Self> {
        let n = config.scales_per_octave.max(1);
        let (w, h) = (img.width(), img.height());
        let mut levels = Vec::new();
        // The current octave's real cells, and its image (halved from the last).
        let mut octave: Option<(usize, ColorImage, Level)> = None;
        for l in 0.. {
            let scale = 2f64.powf(-(l as f64) / n as f64);
            let (cols, rows) = (
                (w as f64 * scale / CELL as f64).floor() as usize,
                (h as f64 * scale / CELL as f64).floor() as usize,
            );
            if cols.min(rows) < MIN_CELLS || scale < config.min_scale {
                break;
            }
            if scale > config.max_scale.min(1.0) * (1.0 + 1e-9) {
                continue;
            }
            let o = l / n;
            let level = if !config.approximate {
                let lv = cell_channels(&if l == 0 { img.clone() } else { scaled(img, scale)? });
                cropped(&lv, cols, rows, scale)
            } else {
                if octave.as_ref().is_none_or(|(k, _, _)| *k != o) {
                    let base = match octave.take() {
                        Some((_, prev, _)) => scaled(&prev, 0.5)?,
                        None if o == 0 => img.clone(),
                        None => scaled(img, 2f64.powi(-(o as i32)))?,
                    };
                    let mut lv = cell_channels(&base);
                    lv.scale = 2f64.powi(-(o as i32));
                    octave = Some((o, base, lv));
                }
                let Some((_, _, real)) = octave.as_ref() else {
                    break;
                };
                if l % n == 0 {
                    cropped(real, cols, rows, scale)
                } else {
                    resample(real, cols.min(real.cols), rows.min(real.rows), scale)
                }
            };
            if level.cols.min(level.rows) >= MIN_CELLS {
                levels.push(level);
            }
        }
        Ok(Self {
            width: w,
            height: h,
            levels,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise_image(w: usize, h: usize, seed: u64) -> ColorImage {
        let v = |i: usize, k: u64| {
            let x = (i % w) as f32;
            let y = (i / w) as f32;
            let n = ((i as u64 * 2654435761 + seed * 97 + k * 7919) % 61) as f32;
            80.0 + 50.0 * (x / 7.0 + k as f32).sin() * (y / 5.0).cos() + n
        };
        ColorImage::from_planes(w, h, [0, 1, 2].map(|k| (0..w * h).map(|i| v(i, k)).collect())).unwrap()
    }

    #[test]
    fn orientation_bins_follow_the_arctangent() {
        for k in 0..2000 {
            let t = k as f32 * 0.0137 + 0.001;
            let (gh, gv) = (t.sin() * (1.0 + k as f32 % 7.0), t.cos() * (1.0 + k as f32 % 7.0));
            let angle = f64::from(gh).atan2(f64::from(gv)).rem_euclid(std::f64::consts::PI);
            let plain = ((angle / (std::f64::consts::PI / 6.0)).floor() as usize).min(5);
            // Away from the edges (rounding may put an edge either side).
            let edge = (angle / (std::f64::consts::PI / 6.0)).fract();
            if edge > 1e-4 && edge < 1.0 - 1e-4 {
                assert_eq!(orientation_bin(gh, gv), plain, "gh {gh} gv {gv} angle {angle}");
            }
        }
    }

    /// The channels of every cell equal the plain sums over its pixels of the smoothed planes,
    /// the grey level's Sobel magnitude and its orientation.
    #[test]
    fn cell_channels_equal_plain_sums_over_the_cells_pixels() {
        let (w, h) = (37, 22);
        let img = noise_image(w, h, 3);
        let level = cell_channels(&img);
        assert_eq!((level.cols, level.rows), (9, 5));
        let planes: Vec<Vec<f32>> = (0..CHANNELS).map(|c| smooth(img.plane(c), w, h)).collect();
        let grey: Vec<f32> = (0..w * h)
            .map(|i| (planes[0][i] + planes[1][i] + planes[2][i]) / 3.0)
            .collect();
        let (gh, gv) = sobel_responses(&grey, w, h);
        for row in 0..level.rows {
            for col in 0..level.cols {
                let mut plain = [0.0f64; CELL_CHANNELS];
                for y in row * CELL..(row + 1) * CELL {
                    for x in col * CELL..(col + 1) * CELL {
                        let i = y * w + x;
                        for c in 0..CHANNELS {
                            plain[COLOUR + c] += f64::from(planes[c][i]);
                            plain[SQUARES + c] += f64::from(planes[c][i]).powi(2);
                        }
                        let m = f64::from(gh[i]).hypot(f64::from(gv[i]));
                        plain[GRADIENT] += m;
                        plain[GRADIENT_SQUARES] += m * m;
                        let angle = f64::from(gh[i])
                            .atan2(f64::from(gv[i]))
                            .rem_euclid(std::f64::consts::PI);
                        if m > 0.0 {
                            plain[ORIENTATION + ((angle / (std::f64::consts::PI / 6.0)) as usize).min(5)] += m;
                        }
                    }
                }
                for (k, (a, b)) in level.cell(col, row).iter().zip(&plain).enumerate() {
                    let tol = 1e-4 * b.abs().max(1.0);
                    assert!(
                        (f64::from(*a) - b).abs() < tol,
                        "cell ({col}, {row}) channel {k}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn resampling_keeps_the_mean_of_each_channel() {
        let img = noise_image(64, 48, 5);
        let level = cell_channels(&img);
        let small = resample(&level, 11, 9, 0.7);
        for k in 0..CELL_CHANNELS {
            let mean = |lv: &Level| {
                (0..lv.rows * lv.cols)
                    .map(|i| f64::from(lv.cells[i * CELL_CHANNELS + k]))
                    .sum::<f64>()
                    / (lv.rows * lv.cols) as f64
            };
            let (a, b) = (mean(&level), mean(&small));
            assert!((a - b).abs() < 1e-3 * a.abs().max(1.0), "channel {k}: {a} vs {b}");
        }
    }

    #[test]
    fn scales_step_by_the_octave_fraction_and_approximate_ones_are_close_to_computed_ones() {
        let img = noise_image(160, 120, 7);
        let config = PyramidConfig {
            scales_per_octave: 4,
            ..PyramidConfig::default()
        };
        let fast = ChannelPyramid::new(&img, &config).unwrap();
        let exact = ChannelPyramid::new(
            &img,
            &PyramidConfig {
                approximate: false,
                ..config
            },
        )
        .unwrap();
        assert_eq!(fast.levels.len(), exact.levels.len());
        for (i, (a, b)) in fast.levels.iter().zip(&exact.levels).enumerate() {
            assert!((a.scale - 2f64.powf(-(i as f64) / 4.0)).abs() < 1e-12);
            assert_eq!((a.cols, a.rows), (b.cols, b.rows), "level {i}");
            // The mean colour agrees closely (area sums), whatever the way.
            let mean = |lv: &Level| {
                (0..lv.rows * lv.cols)
                    .map(|j| f64::from(lv.cells[j * CELL_CHANNELS]))
                    .sum::<f64>()
            };
            let (ma, mb) = (mean(a), mean(b));
            assert!((ma - mb).abs() < 0.02 * mb, "level {i}: {ma} vs {mb}");
        }
        // A box of cells maps back to the image's pixels.
        let lv = &fast.levels[4];
        assert_eq!(lv.image_rect(1, 2, 4, 4), Rect::new(8, 16, 32, 32));
    }
}
