//! The fast path for windows at native resolution: summed-area tables of I, I^2, I*x, I*x^2,
//! I*y and I*y^2 for each of the six time-domain matrices of a whole image.
//!
//! The filters run once on the whole image (reflect-101 at the image border only); the time-domain
//! features of any axis-aligned window then cost O(1). The moments about the window's origin follow
//! from the global ones: with u = x - x0, `sum I u = sum I x - x0 sum I` and
//! `sum I u^2 = sum I x^2 - 2 x0 sum I x + x0^2 sum I`. Scanning along an epipolar line uses this path.
//!
//! A window reads only the four table cells at its corners. The tables of a whole image hold 36
//! `f64` per pixel (107 MB for Motorcycle's 741 x 500, 3.5 GB at 12 MP), so a scan keeps only the
//! cells where its windows' edges lie ([`TableRegion`]): the table rows and columns of those
//! edges. Each kept cell is the whole image's cell, summed in the same order from the image's
//! origin (the rows above and the columns left of the region are passed through, not kept), so a
//! window's features do not depend on which cells were kept: bit for bit.

use super::spatial::{time_matrices, TimeMatrices};
use super::stats::Moments;
use super::{DOMAIN_LEN, MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::ColorImage;
use crate::{Error, Rect, Result};
use std::ops::Range;

/// Sums kept per matrix and cell: I, I^2, I*x, I*x^2, I*y, I*y^2.
const SUMS: usize = 6;
/// Values per table cell: every sum of every matrix (`[sum][matrix]`, so that one sum of the six
/// matrices is one short vector when the tables are built), interleaved so that a window reads four
/// contiguous runs.
const CELL: usize = SUMS * MATRICES_PER_DOMAIN;
/// Bytes of one table cell.
pub const CELL_BYTES: usize = CELL * std::mem::size_of::<f64>();
/// Marks a table row or column that is not kept.
const NOT_KEPT: usize = usize::MAX;

/// Which cells of a `width` x `height` image's summed-area tables to keep: the table rows and
/// columns where the edges of the windows to be read lie. A window `x..x+w`, `y..y+h` reads
/// table rows `y` and `y+h` and table columns `x` and `x+w` (tables are one larger than the
/// image each way).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableRegion {
    /// Table rows `0..=height`.
    rows: Vec<bool>,
    /// Table columns `0..=width`.
    cols: Vec<bool>,
}

impl TableRegion {
    /// No cell of the tables of a `width` x `height` image.
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            rows: vec![false; height + 1],
            cols: vec![false; width + 1],
        }
    }

    /// Every cell: the tables of the whole image.
    pub fn whole(width: usize, height: usize) -> Self {
        Self {
            rows: vec![true; height + 1],
            cols: vec![true; width + 1],
        }
    }

    /// The cells that windows `rects` read.
    pub fn of_rects(width: usize, height: usize, rects: impl IntoIterator<Item = Rect>) -> Self {
        let mut region = Self::empty(width, height);
        for r in rects {
            region.add_rect(r);
        }
        region
    }

    /// Keeps the cells that window `r` reads (edges outside the image are ignored: such a window
    /// is refused when it is read).
    pub fn add_rect(&mut self, r: Rect) {
        self.add_row(r.y);
        self.add_row(r.bottom());
        self.add_col(r.x);
        self.add_col(r.right());
    }

    /// Keeps table row `y`.
    pub fn add_row(&mut self, y: usize) {
        if let Some(k) = self.rows.get_mut(y) {
            *k = true;
        }
    }

    /// Keeps table column `x`.
    pub fn add_col(&mut self, x: usize) {
        if let Some(k) = self.cols.get_mut(x) {
            *k = true;
        }
    }

    /// Keeps the cells of `other` too (a region of an image of the same size).
    pub fn merge(&mut self, other: &TableRegion) {
        for (a, b) in self.rows.iter_mut().zip(&other.rows) {
            *a |= b;
        }
        for (a, b) in self.cols.iter_mut().zip(&other.cols) {
            *a |= b;
        }
    }

    /// The image's size: `(width, height)`.
    pub fn image_size(&self) -> (usize, usize) {
        (self.cols.len() - 1, self.rows.len() - 1)
    }

    /// Table cells kept: rows kept x columns kept.
    pub fn cells(&self) -> usize {
        kept(&self.rows).len() * kept(&self.cols).len()
    }

    /// Bytes the kept cells take.
    pub fn bytes(&self) -> usize {
        self.cells().saturating_mul(CELL_BYTES)
    }

    pub fn is_empty(&self) -> bool {
        self.cells() == 0
    }
}

/// The indices whose flag is set, in order.
fn kept(flags: &[bool]) -> Vec<usize> {
    flags.iter().enumerate().filter(|(_, k)| **k).map(|(i, _)| i).collect()
}

/// For each index of `flags`, its place among the kept ones, or [`NOT_KEPT`].
fn slots(flags: &[bool]) -> Vec<usize> {
    let mut next = 0;
    flags
        .iter()
        .map(|&k| {
            if k {
                next += 1;
                next - 1
            } else {
                NOT_KEPT
            }
        })
        .collect()
}

/// Summed-area tables of the six time-domain matrices of one image, at the cells of a
/// [`TableRegion`] (all of them for [`TimeIntegrals::new`]).
#[derive(Debug, Clone)]
pub struct TimeIntegrals {
    width: usize,
    height: usize,
    /// Per table row / column, its place among the kept ones, or [`NOT_KEPT`].
    row_slot: Vec<usize>,
    col_slot: Vec<usize>,
    /// Values per kept row: kept columns x [`CELL`].
    stride: usize,
    /// `[kept row][kept column][CELL]`.
    data: Vec<f64>,
}

impl TimeIntegrals {
    /// Tables over the whole image.
    pub fn new(img: &ColorImage) -> Self {
        let (w, h) = (img.width(), img.height());
        Self::from_parts(TimeMatrices::of(img).all(), w, h, &TableRegion::whole(w, h))
    }

    /// Tables over table rows `band.start..=band.end` (windows inside rows `band`), every
    /// column. The filters still see the whole image, so results equal those of
    /// [`TimeIntegrals::new`].
    pub fn with_band(img: &ColorImage, band: Range<usize>) -> Self {
        let (w, h) = (img.width(), img.height());
        let mut region = TableRegion::empty(w, h);
        for y in band.start..=band.end {
            region.add_row(y);
        }
        for x in 0..=w {
            region.add_col(x);
        }
        Self::from_parts(TimeMatrices::of(img).all(), w, h, &region)
    }

    /// The cells `region` keeps of the tables of six already computed `w` x `h` matrices (see
    /// [`time_matrices`]): equal, cell for cell and bit for bit, to those of the whole tables.
    pub fn build(mats: [&[f32]; MATRICES_PER_DOMAIN], w: usize, h: usize, region: &TableRegion) -> Result<Self> {
        if region.image_size() != (w, h) || mats.iter().any(|m| m.len() != w * h) {
            return Err(Error::InvalidParameter {
                name: "summed-area tables",
                reason: format!(
                    "a region of a {}x{} image asked of {w}x{h} matrices",
                    region.image_size().0,
                    region.image_size().1
                ),
            });
        }
        Ok(Self::from_parts(mats, w, h, region))
    }

    /// Tables of a `w` x `h` image that keep no cell: every window is refused.
    pub fn none(w: usize, h: usize) -> Self {
        Self {
            width: w,
            height: h,
            row_slot: vec![NOT_KEPT; h + 1],
            col_slot: vec![NOT_KEPT; w + 1],
            stride: 0,
            data: Vec::new(),
        }
    }

    /// [`TimeIntegrals::build`] on sizes known to agree.
    fn from_parts(planes: [&[f32]; MATRICES_PER_DOMAIN], w: usize, h: usize, region: &TableRegion) -> Self {
        let cols = kept(&region.cols);
        Self {
            width: w,
            height: h,
            row_slot: slots(&region.rows),
            col_slot: slots(&region.cols),
            stride: cols.len() * CELL,
            data: stream_tables(&planes, w, &kept(&region.rows), &cols),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes the tables take.
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<f64>()
    }

    /// Whether every cell of `region` is kept here.
    pub fn covers(&self, region: &TableRegion) -> bool {
        let within = |want: &[bool], slot: &[usize]| {
            want.len() == slot.len() && want.iter().zip(slot).all(|(w, s)| !w || *s != NOT_KEPT)
        };
        within(&region.rows, &self.row_slot) && within(&region.cols, &self.col_slot)
    }

    /// Raw window sums of the six matrices, in window coordinates (u = x - rect.x, v = y - rect.y).
    pub fn window_moments(&self, rect: Rect) -> Result<[Moments; MATRICES_PER_DOMAIN]> {
        rect.check_inside(self.width, self.height)?;
        let slot = |s: &[usize], i: usize| s.get(i).copied().filter(|&k| k != NOT_KEPT);
        let corners = (
            slot(&self.row_slot, rect.y),
            slot(&self.row_slot, rect.bottom()),
            slot(&self.col_slot, rect.x),
            slot(&self.col_slot, rect.right()),
        );
        let (Some(r0), Some(r1), Some(c0), Some(c1)) = corners else {
            return Err(Error::InvalidParameter {
                name: "window",
                reason: format!("the summed-area tables were not kept at the edges of {rect}"),
            });
        };
        let (r0, r1, c0, c1) = (r0 * self.stride, r1 * self.stride, c0 * CELL, c1 * CELL);
        let d = &self.data;
        // The four corners' cells are contiguous runs: all 36 box sums in one loop that
        // vectorises, each still ((a - b) - c) + e.
        let corner = |at: usize| d.get(at..at + CELL).unwrap_or_default();
        let (a, b, c, e) = (corner(r1 + c1), corner(r0 + c1), corner(r1 + c0), corner(r0 + c0));
        let mut sums = [0.0f64; CELL];
        for ((((out, a), b), c), e) in sums.iter_mut().zip(a).zip(b).zip(c).zip(e) {
            *out = a - b - c + e;
        }
        let n = rect.area() as f64;
        let (x0, y0) = (rect.x as f64, rect.y as f64);
        Ok(std::array::from_fn(|m| {
            let sum = |k: usize| sums[k * MATRICES_PER_DOMAIN + m];
            let (s, s2, sx, sxx, sy, syy) = (sum(0), sum(1), sum(2), sum(3), sum(4), sum(5));
            Moments {
                n,
                s,
                s2,
                su: sx - x0 * s,
                suu: sxx - 2.0 * x0 * sx + x0 * x0 * s,
                sv: sy - y0 * s,
                svv: syy - 2.0 * y0 * sy + y0 * y0 * s,
            }
        }))
    }

    /// F1..F24 of a window at native resolution, filters taken on the whole image.
    pub fn window_features(&self, rect: Rect) -> Result<[f64; DOMAIN_LEN]> {
        let moments = self.window_moments(rect)?;
        let mut out = [0.0; DOMAIN_LEN];
        for (m, mo) in moments.iter().enumerate() {
            out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&mo.stats().to_array());
        }
        Ok(out)
    }
}

crate::avx2_dispatch! {
    /// The cells at table rows `rows` and columns `cols` (both ascending) of the summed-area
    /// tables of six `w`-wide matrices (`planes[m]`: `[row][x]`), `[row][column][CELL]`.
    ///
    /// Table cell (y, x) is the sum of the running row sums at column x of image rows `0..y`:
    /// row by row, each kept column adds the row's running sum to its own. Rows above the last
    /// kept one and columns right of the last kept one are never read; the others pass through
    /// and only the kept cells are stored, so each kept cell gets the whole table's additions in
    /// the whole table's order.
    fn stream_tables(planes: &[&[f32]; MATRICES_PER_DOMAIN], w: usize, rows: &[usize], cols: &[usize]) -> Vec<f64> {
        let kept = cols.len() * CELL;
        let mut data = Vec::with_capacity(rows.len() * kept);
        let (Some(&last_row), Some(&last_col)) = (rows.last(), cols.last()) else {
            return data;
        };
        // The kept columns' cells at the current table row; table row 0 is all zeros.
        let mut cells = vec![0.0f64; kept];
        let mut next_row = rows.iter().peekable();
        while next_row.next_if_eq(&&0).is_some() {
            data.extend_from_slice(&cells);
        }
        // Column 0 of the tables is all zeros: nothing is ever added to it.
        let first_col = usize::from(cols.first() == Some(&0));
        // The six matrices' values of one row, pixel by pixel; one pixel's 36 terms; the row's
        // running sums. Slices, not arrays: the loops over 36 values then vectorise.
        let mut values = vec![0.0f64; last_col * MATRICES_PER_DOMAIN];
        let mut terms = vec![0.0f64; CELL];
        let mut acc = vec![0.0f64; CELL];
        for y in 0..last_row {
            for (m, mat_row) in planes.iter().map(|p| &p[y * w..y * w + last_col]).enumerate() {
                for (x, v) in mat_row.iter().enumerate() {
                    values[x * MATRICES_PER_DOMAIN + m] = f64::from(*v);
                }
            }
            acc.fill(0.0);
            let yf = y as f64;
            let mut next_col = first_col;
            for (x, i) in values.chunks_exact(MATRICES_PER_DOMAIN).enumerate() {
                let xf = x as f64;
                let t = &mut terms[..];
                let m6 = MATRICES_PER_DOMAIN;
                for m in 0..m6 {
                    t[m] = i[m];
                    t[m6 + m] = i[m] * i[m];
                    t[2 * m6 + m] = i[m] * xf;
                    t[3 * m6 + m] = i[m] * xf * xf;
                    t[4 * m6 + m] = i[m] * yf;
                    t[5 * m6 + m] = i[m] * yf * yf;
                }
                for (a, t) in acc.iter_mut().zip(t.iter()) {
                    *a += t;
                }
                if cols.get(next_col) == Some(&(x + 1)) {
                    let at = next_col * CELL;
                    for (c, a) in cells[at..at + CELL].iter_mut().zip(&acc) {
                        *c += a;
                    }
                    next_col += 1;
                }
            }
            while next_row.next_if_eq(&&(y + 1)).is_some() {
                data.extend_from_slice(&cells);
            }
        }
        data
    }
}

/// The direct computation the fast path must equal: Eq. 7-10 over `rect` of the whole-image
/// matrices. Slow; used by tests and as the reference in benchmarks.
pub fn window_features_direct(img: &ColorImage, rect: Rect) -> Result<[f64; DOMAIN_LEN]> {
    rect.check_inside(img.width(), img.height())?;
    let mats = time_matrices(img);
    let w = img.width();
    let mut out = [0.0; DOMAIN_LEN];
    for (m, mat) in mats.iter().enumerate() {
        let window: Vec<f32> = (rect.y..rect.bottom())
            .flat_map(|y| mat[y * w + rect.x..y * w + rect.right()].iter().copied())
            .collect();
        let s = super::spatial::time_stats(&window, rect.w, rect.h).to_array();
        out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn noise_image(w: usize, h: usize, seed: u64) -> ColorImage {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 256) as f32
        };
        let planes = std::array::from_fn(|_| (0..w * h).map(|_| next()).collect());
        ColorImage::from_planes(w, h, planes).unwrap()
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1.0)
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// The window's raw sums as one list, to compare bit for bit.
    fn moment_values(t: &TimeIntegrals, r: Rect) -> Result<Vec<f64>> {
        Ok(t.window_moments(r)?
            .iter()
            .flat_map(|m| [m.n, m.s, m.s2, m.su, m.suu, m.sv, m.svv])
            .collect())
    }

    /// Relative error of every feature of a window. A spread (std, sigma_u, sigma_v) is the root of
    /// a difference of sums, so it is compared squared, relative to the second moment it came
    /// from: a 1 x 1 window's std is sqrt(rounding) ~ 1e-5 by the tables and 0 directly, while its
    /// variance error, 1e-11 against a mean of ~100 squared, is far below 1e-6.
    fn feature_errors(fast: &[f64], direct: &[f64], r: Rect) -> Vec<f64> {
        let size2 = (r.w * r.w + r.h * r.h) as f64;
        (0..fast.len())
            .map(|i| {
                let (a, b) = (fast[i], direct[i]);
                match i % STATS_PER_MATRIX {
                    0 => rel_err(a, b),
                    k => {
                        let scale = if k == 1 { direct[i - 1] * direct[i - 1] } else { size2 };
                        (a * a - b * b).abs() / (a * a).max(b * b).max(scale).max(1.0)
                    }
                }
            })
            .collect()
    }

    /// The whole tables as they were built before regions (commit 60796b9), kept as the
    /// reference: each table row is the row above plus the row's running sums.
    fn previous_whole_tables(mats: &[Vec<f32>; MATRICES_PER_DOMAIN], w: usize, h: usize) -> Vec<f64> {
        let stride = (w + 1) * CELL;
        let mut data = vec![0.0; stride];
        let mut cur = vec![0.0f64; stride];
        for y in 0..h {
            let mut acc = [0.0f64; CELL];
            let yf = y as f64;
            for x in 0..w {
                let xf = x as f64;
                let m6 = MATRICES_PER_DOMAIN;
                for (m, mat) in mats.iter().enumerate() {
                    let i = f64::from(mat[y * w + x]);
                    let t = [i, i * i, i * xf, i * xf * xf, i * yf, i * yf * yf];
                    for (k, t) in t.iter().enumerate() {
                        acc[k * m6 + m] += t;
                    }
                }
                let base = (x + 1) * CELL;
                for (k, a) in acc.iter().enumerate() {
                    cur[base + k] = data[y * stride + base + k] + a;
                }
            }
            data.extend_from_slice(&cur);
        }
        data
    }

    #[test]
    fn whole_tables_equal_the_previous_build_bit_for_bit() {
        let img = noise_image(67, 29, 5);
        let mats = time_matrices(&img);
        let whole = TimeIntegrals::new(&img);
        assert!(same_bits(&whole.data, &previous_whole_tables(&mats, 67, 29)));
        assert_eq!(whole.bytes(), 68 * 30 * CELL_BYTES);
        assert_eq!(TableRegion::whole(67, 29).bytes(), whole.bytes());
    }

    #[test]
    fn fast_path_equals_direct_on_a_fixed_window() {
        let img = noise_image(53, 37, 7);
        let sat = TimeIntegrals::new(&img);
        let r = Rect::new(11, 5, 23, 19);
        let fast = sat.window_features(r).unwrap();
        let direct = window_features_direct(&img, r).unwrap();
        for (i, e) in feature_errors(&fast, &direct, r).iter().enumerate() {
            assert!(*e < 1e-6, "F{}: {} vs {}", i + 1, fast[i], direct[i]);
        }
    }

    #[test]
    fn band_equals_the_whole_tables_and_rejects_windows_outside_it() {
        let img = noise_image(40, 30, 3);
        let full = TimeIntegrals::new(&img);
        let band = TimeIntegrals::with_band(&img, 8..20);
        let r = Rect::new(4, 9, 17, 10);
        assert!(same_bits(
            &moment_values(&full, r).unwrap(),
            &moment_values(&band, r).unwrap()
        ));
        assert!(band.window_features(Rect::new(0, 0, 5, 5)).is_err());
        assert!(full.window_features(Rect::new(30, 0, 11, 5)).is_err());
        assert!(band.covers(&TableRegion::of_rects(40, 30, [r])));
        assert!(!band.covers(&TableRegion::of_rects(40, 30, [Rect::new(0, 0, 5, 5)])));
    }

    #[test]
    fn regions_count_their_cells_and_merge() {
        let mut a = TableRegion::of_rects(50, 40, [Rect::new(3, 4, 10, 6)]);
        assert_eq!(a.cells(), 4);
        assert_eq!(a.bytes(), 4 * CELL_BYTES);
        // Shares row 10 and column 13 with the first window.
        a.merge(&TableRegion::of_rects(50, 40, [Rect::new(13, 10, 5, 5)]));
        assert_eq!(a.cells(), 3 * 3);
        assert!(TableRegion::empty(50, 40).is_empty());
        let img = noise_image(50, 40, 1);
        let t = TimeIntegrals::build(TimeMatrices::of(&img).all(), 50, 40, &a).unwrap();
        assert_eq!(t.bytes(), a.bytes());
        assert!(TimeIntegrals::build(TimeMatrices::of(&img).all(), 50, 40, &TableRegion::empty(49, 40)).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn fast_path_equals_direct(seed in 0u64..1000, x in 0usize..30, y in 0usize..20, w in 1usize..30, h in 1usize..20) {
            let img = noise_image(61, 41, seed);
            let r = Rect::new(x, y, w, h);
            let fast = TimeIntegrals::new(&img).window_features(r).unwrap();
            let direct = window_features_direct(&img, r).unwrap();
            for (i, e) in feature_errors(&fast, &direct, r).iter().enumerate() {
                prop_assert!(*e < 1e-6, "F{}: {} vs {}", i + 1, fast[i], direct[i]);
            }
        }

        /// The invariant regions rest on: a window read from the cells its region kept gets the
        /// whole tables' sums bit for bit, whichever other windows share the region; a window
        /// whose edges were not kept is refused.
        #[test]
        fn region_tables_equal_the_whole_ones_bit_for_bit(
            seed in 0u64..1000,
            (w, h) in (1usize..45, 1usize..35),
            windows in proptest::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..6),
        ) {
            let img = noise_image(w, h, seed);
            let rects: Vec<Rect> = windows
                .iter()
                .map(|&(fx, fy, fw, fh)| {
                    let (x, y) = ((fx * w as f64) as usize % w, (fy * h as f64) as usize % h);
                    let (rw, rh) = (1 + (fw * (w - x) as f64) as usize % (w - x), 1 + (fh * (h - y) as f64) as usize % (h - y));
                    Rect::new(x, y, rw, rh)
                })
                .collect();
            let region = TableRegion::of_rects(w, h, rects.iter().copied());
            let mats = TimeMatrices::of(&img);
            let part = TimeIntegrals::build(mats.all(), w, h, &region).unwrap();
            let whole = TimeIntegrals::new(&img);
            prop_assert_eq!(part.bytes(), region.bytes());
            prop_assert!(whole.covers(&region) && part.covers(&region));
            for r in &rects {
                prop_assert!(same_bits(&moment_values(&part, *r).unwrap(), &moment_values(&whole, *r).unwrap()), "{}", r);
            }
            // The whole image's window is read only where its four corners were kept.
            let probe = Rect::new(0, 0, w, h);
            prop_assert_eq!(part.window_moments(probe).is_ok(), part.covers(&TableRegion::of_rects(w, h, [probe])));
        }
    }
}
