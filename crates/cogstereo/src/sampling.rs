//! Top-down image sampling (section 5, Eq. 1).
//!
//! For k = 1..K, every ordered factorisation `dv x dh = k` divides the image into a grid of dv rows
//! and dh columns of cells with integer bounds `floor(i * W / dh)`: the cells of one grid partition
//! the image exactly, with no gap and no overlap. Each cell is one image sample; before features
//! are taken it is resized to a standard U x V (see [`resize`]).

use crate::image::{ColorImage, CHANNELS};
use crate::{Rect, Result};
use serde::{Deserialize, Serialize};

/// The paper's example finds its buoy at k = 28 (4 x 7); 28 is the default depth.
pub const DEFAULT_MAX_K: usize = 28;

/// A standard sample size U x V (columns x rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SampleSize {
    pub u: usize,
    pub v: usize,
}

impl SampleSize {
    pub const fn square(n: usize) -> Self {
        Self { u: n, v: n }
    }
}

/// A grid of `dv` rows by `dh` columns, `dv * dh = k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "[usize; 2]", into = "[usize; 2]")]
pub struct Grid {
    pub dv: usize,
    pub dh: usize,
}

impl Grid {
    pub const fn k(&self) -> usize {
        self.dv * self.dh
    }

    /// The cell at `(row, col)` of this grid over a `width` x `height` area starting at (x0, y0).
    pub fn cell_rect(&self, area: Rect, cell: Cell) -> Rect {
        let x0 = area.x + cell.col * area.w / self.dh;
        let x1 = area.x + (cell.col + 1) * area.w / self.dh;
        let y0 = area.y + cell.row * area.h / self.dv;
        let y1 = area.y + (cell.row + 1) * area.h / self.dv;
        Rect::new(x0, y0, x1 - x0, y1 - y0)
    }

    /// Every cell of the grid over `area`, row by row.
    pub fn cells(&self, area: Rect) -> impl Iterator<Item = (Cell, Rect)> + '_ {
        (0..self.dv).flat_map(move |row| {
            (0..self.dh).map(move |col| {
                let cell = Cell { row, col };
                (cell, self.cell_rect(area, cell))
            })
        })
    }
}

impl From<[usize; 2]> for Grid {
    fn from(a: [usize; 2]) -> Self {
        Grid { dv: a[0], dh: a[1] }
    }
}

impl From<Grid> for [usize; 2] {
    fn from(g: Grid) -> Self {
        [g.dv, g.dh]
    }
}

/// The position of a cell in its grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "[usize; 2]", into = "[usize; 2]")]
pub struct Cell {
    pub row: usize,
    pub col: usize,
}

impl From<[usize; 2]> for Cell {
    fn from(a: [usize; 2]) -> Self {
        Cell { row: a[0], col: a[1] }
    }
}

impl From<Cell> for [usize; 2] {
    fn from(c: Cell) -> Self {
        [c.row, c.col]
    }
}

/// One image sample of S_k (Eq. 1): where it came from and its rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Sample {
    pub k: usize,
    pub grid: Grid,
    pub cell: Cell,
    pub rect: Rect,
}

/// Where recognition looks for entities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SamplingMode {
    /// The paper's top-down samples S_1 .. S_max_k (section 5): an entity is found when it fills
    /// a cell of some grid.
    #[default]
    TopDown,
    /// A scan of the whole image at the sizes each entity was taught at, each entity on its
    /// own at each size ([`crate::recognition::scan`]).
    Scan,
    /// A scan of one feature pyramid per frame shared by every entity, windows stepped by a
    /// cell ([`crate::recognition::pyramid`], [`crate::recognition::scan`]).
    Pyramid,
}

impl SamplingMode {
    pub const ALL: [SamplingMode; 3] = [SamplingMode::TopDown, SamplingMode::Scan, SamplingMode::Pyramid];

    pub const fn name(self) -> &'static str {
        match self {
            SamplingMode::TopDown => "top-down",
            SamplingMode::Scan => "scan",
            SamplingMode::Pyramid => "pyramid",
        }
    }
}

display_and_parse_by_name!(SamplingMode, name, SamplingMode::ALL, |s| format!(
    "unknown sampling '{s}': expected top-down, scan or pyramid"
));

pub use crate::recognition::scan::{ScanConfig, DEFAULT_SCAN};

/// Parameters of the sampling stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SamplingConfig {
    /// The largest k; every k in 1..=max_k is sampled.
    pub max_k: usize,
    /// Top-down samples only (the paper) or a scan at the taught sizes.
    #[serde(default)]
    pub mode: SamplingMode,
    #[serde(default)]
    pub scan: ScanConfig,
}

impl Default for SamplingConfig {
    fn default() -> Self {
        Self {
            max_k: DEFAULT_MAX_K,
            mode: SamplingMode::TopDown,
            scan: DEFAULT_SCAN,
        }
    }
}

/// Every ordered factorisation `dv x dh = k`, in increasing dv: k = 4 gives 1x4, 2x2, 4x1.
pub fn grids(k: usize) -> Vec<Grid> {
    (1..=k)
        .filter(|dv| k.is_multiple_of(*dv))
        .map(|dv| Grid { dv, dh: k / dv })
        .collect()
}

/// The samples of S_1 .. S_max_k over a `width` x `height` image. Grids with more columns than
/// pixels (or rows than lines) would have empty cells and are skipped.
pub fn top_down(width: usize, height: usize, config: &SamplingConfig) -> Vec<Sample> {
    let area = Rect::new(0, 0, width, height);
    let mut out = Vec::new();
    for k in 1..=config.max_k {
        for grid in grids(k) {
            if grid.dh > width || grid.dv > height {
                continue;
            }
            out.extend(grid.cells(area).map(|(cell, rect)| Sample { k, grid, cell, rect }));
        }
    }
    out
}

/// The weights of every output index along one axis, flat: output `i` reads source indices
/// `first[i]..first[i] + len` with `weights[offset[i]..offset[i + 1]]`. One allocation per axis
/// instead of one per output.
struct Taps {
    first: Vec<usize>,
    offset: Vec<usize>,
    weights: Vec<f32>,
}

impl Taps {
    /// Area averaging (OpenCV's INTER_AREA) when shrinking, bilinear (INTER_LINEAR) otherwise.
    fn new(src: usize, dst: usize) -> Self {
        let mut taps = Taps {
            first: Vec::with_capacity(dst),
            offset: Vec::with_capacity(dst + 1),
            weights: Vec::new(),
        };
        taps.offset.push(0);
        if dst < src {
            taps.area(src, dst);
        } else {
            taps.linear(src, dst);
        }
        taps
    }

    /// Area averaging for shrinking: each output pixel averages the source interval it covers,
    /// with fractional weights at the ends.
    fn area(&mut self, src: usize, dst: usize) {
        let scale = src as f64 / dst as f64;
        self.weights.reserve(src + dst);
        for i in 0..dst {
            let (a, b) = (i as f64 * scale, (i + 1) as f64 * scale);
            let first = a.floor() as usize;
            let last = (b.ceil() as usize).min(src);
            self.weights
                .extend((first..last).map(|j| ((b.min(j as f64 + 1.0) - a.max(j as f64)) / scale) as f32));
            self.push(first);
        }
    }

    /// Bilinear interpolation (pixel centres at +0.5) for enlarging.
    fn linear(&mut self, src: usize, dst: usize) {
        let scale = src as f64 / dst as f64;
        for i in 0..dst {
            if src == 1 {
                self.weights.push(1.0);
                self.push(0);
                continue;
            }
            let pos = ((i as f64 + 0.5) * scale - 0.5).clamp(0.0, (src - 1) as f64);
            let first = (pos.floor() as usize).min(src - 2);
            let t = (pos - first as f64) as f32;
            self.weights.extend([1.0 - t, t]);
            self.push(first);
        }
    }

    fn push(&mut self, first: usize) {
        self.first.push(first);
        self.offset.push(self.weights.len());
    }

    /// Output `i`: its first source index and its weights.
    #[inline]
    fn get(&self, i: usize) -> (usize, &[f32]) {
        (self.first[i], &self.weights[self.offset[i]..self.offset[i + 1]])
    }
}

/// Defines `fn $name` whose body runs compiled for AVX2 when the CPU has it, else for the
/// baseline target: the loops over a row get 8 `f32` lanes instead of 4. Both builds compute the
/// same values (Rust never fuses a multiply and an add), so no result depends on the CPU. The
/// pixel loops of sampling, the filters and voting use it.
#[doc(hidden)]
#[macro_export]
macro_rules! avx2_dispatch {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[inline(always)]
            fn body($($arg: $ty),*) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) -> $ret {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

/// Pixels combined side by side in [`resize`]'s row pass: two AVX2 registers.
const RESIZE_LANES: usize = 16;
/// Lanes of the dot products of [`resize`]'s column pass.
const DOT_LANES: usize = 8;

/// `sum w[k] s[k]`: [`DOT_LANES`] partial sums (added in a fixed tree), then the tail in order.
#[inline(always)]
fn dot(w: &[f32], s: &[f32]) -> f32 {
    let mut acc = [0.0f32; DOT_LANES];
    let mut wc = w.chunks_exact(DOT_LANES);
    let mut sc = s.chunks_exact(DOT_LANES);
    for (wc, sc) in wc.by_ref().zip(sc.by_ref()) {
        for ((a, w), s) in acc.iter_mut().zip(wc).zip(sc) {
            *a += w * s;
        }
    }
    let tail: f32 = wc.remainder().iter().zip(sc.remainder()).map(|(w, s)| w * s).sum();
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

crate::avx2_dispatch! {
    /// The row pass of [`resize`] on one plane: the source rows of `rect` combined into `rows`
    /// (`ty`'s outputs, `rect.w` wide each). Each column's value is its own weighted sum in tap
    /// order, whatever the rectangle's width: a band of rows combined once over the whole width
    /// gives every cell of the band the values it would get alone.
    fn resize_rows(src: &[f32], width: usize, rect: Rect, ty: &Taps, rows: &mut [f32]) -> () {
        for (o, dst) in rows.chunks_exact_mut(rect.w).enumerate() {
            let (first, w) = ty.get(o);
            let row = |j: usize| (rect.y + first + j) * width + rect.x;
            // Each output is the weighted sum of its rows in tap order, RESIZE_LANES columns at a
            // time in registers. The last block ends at the row's end and may overlap the one
            // before: the overlapped columns get the same values again.
            let block = |x: usize| {
                let mut acc = [0.0f32; RESIZE_LANES];
                for (j, wj) in w.iter().enumerate() {
                    for (a, s) in acc.iter_mut().zip(&src[row(j) + x..row(j) + x + RESIZE_LANES]) {
                        *a += wj * s;
                    }
                }
                acc
            };
            if rect.w >= RESIZE_LANES {
                let starts = (0..rect.w - RESIZE_LANES).step_by(RESIZE_LANES).chain([rect.w - RESIZE_LANES]);
                for x in starts {
                    dst[x..x + RESIZE_LANES].copy_from_slice(&block(x));
                }
            } else {
                dst.fill(0.0);
                for (j, wj) in w.iter().enumerate() {
                    for (a, s) in dst.iter_mut().zip(&src[row(j)..row(j) + rect.w]) {
                        *a += wj * s;
                    }
                }
            }
        }
    }
}

crate::avx2_dispatch! {
    /// The column pass of [`resize`]: columns `x0..` of each combined row (`stride` wide) into `u`
    /// outputs of `out` (row-major), by short dot products.
    fn resize_columns(rows: &[f32], stride: usize, x0: usize, tx: &Taps, out: &mut [f32]) -> () {
        let u = tx.first.len();
        for (row, dst) in rows.chunks_exact(stride).zip(out.chunks_exact_mut(u)) {
            for (i, d) in dst.iter_mut().enumerate() {
                let (first, w) = tx.get(i);
                *d = dot(w, &row[x0 + first..x0 + first + w.len()]);
            }
        }
    }
}

/// Crops `rect` out of `img` and resizes it to `size`: area averaging along an axis that shrinks,
/// bilinear along one that grows (section 5's size normalisation).
///
/// The rows are combined first, whole source rows at a time (the pass that reads every source
/// pixel, vectorised), then each combined row's columns by short dot products. Each output is the
/// same weighted sum as combining the columns first, added in another order (within 2e-4 grey
/// levels on Motorcycle).
pub fn resize(img: &ColorImage, rect: Rect, size: SampleSize) -> Result<ColorImage> {
    let mut one = resize_each(img, &[rect], size, |_, sample| Ok(sample))?;
    one.pop().ok_or_else(|| crate::Error::InvalidParameter {
        name: "sample",
        reason: format!("{rect} gave no resized sample"),
    })
}

/// [`resize`] of every rectangle of `rects` to `size`, each handed to `f` with its index; the
/// results in the order of `rects`. Rectangles with the same rows (top-down sampling's cells of
/// one grid row, and of every grid with as many rows) share one row pass over their columns, so
/// that the image is read once per band of rows instead of once per grid: bit-identical to
/// [`resize`] one by one. Bands run in parallel (rayon).
pub fn resize_each<R: Send>(
    img: &ColorImage,
    rects: &[Rect],
    size: SampleSize,
    f: impl Fn(usize, ColorImage) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    use rayon::prelude::*;
    check_size(size)?;
    let mut bands: std::collections::BTreeMap<(usize, usize), Vec<usize>> = std::collections::BTreeMap::new();
    for (i, r) in rects.iter().enumerate() {
        r.check_inside(img.width(), img.height())?;
        bands.entry((r.y, r.h)).or_default().push(i);
    }
    let bands: Vec<((usize, usize), Vec<usize>)> = bands.into_iter().collect();
    let one_band =
        |&((y, h), ref members): &((usize, usize), Vec<usize>)| resize_band(img, rects, y, h, members, size, &f);
    // A single band (one resize) stays on the calling thread.
    let done: Vec<Vec<(usize, R)>> = if bands.len() == 1 {
        bands.iter().map(one_band).collect::<Result<_>>()?
    } else {
        bands.par_iter().map(one_band).collect::<Result<_>>()?
    };
    let mut slots: Vec<Option<R>> = std::iter::repeat_with(|| None).take(rects.len()).collect();
    for (i, r) in done.into_iter().flatten() {
        slots[i] = Some(r);
    }
    Ok(slots.into_iter().flatten().collect())
}

thread_local! {
    /// The combined rows of [`resize_band`], kept per thread: bands come one after another.
    static RESIZE_ROWS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// One band of rows (`y`, `h`) of [`resize_each`]: its rows combined once over the columns its
/// `members` (indices into `rects`) cover, then each member's columns; `f` gets each member.
fn resize_band<R>(
    img: &ColorImage,
    rects: &[Rect],
    y: usize,
    h: usize,
    members: &[usize],
    size: SampleSize,
    f: &impl Fn(usize, ColorImage) -> Result<R>,
) -> Result<Vec<(usize, R)>> {
    let x0 = members.iter().map(|&i| rects[i].x).min().unwrap_or(0);
    let x1 = members.iter().map(|&i| rects[i].right()).max().unwrap_or(x0);
    let band = Rect::new(x0, y, x1 - x0, h);
    let ty = Taps::new(h, size.v);
    let n = size.v * band.w;
    // Taken out of the thread's slot, so that an `f` that resizes too gets its own buffer.
    let mut rows = RESIZE_ROWS.with(|r| std::mem::take(&mut *r.borrow_mut()));
    if rows.len() < CHANNELS * n {
        rows.resize(CHANNELS * n, 0.0);
    }
    for (c, plane_rows) in rows.chunks_exact_mut(n).take(CHANNELS).enumerate() {
        resize_rows(img.plane(c), img.width(), band, &ty, plane_rows);
    }
    let done = members
        .iter()
        .map(|&i| {
            let r = rects[i];
            let tx = Taps::new(r.w, size.u);
            let planes: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| {
                let mut out = vec![0.0f32; size.u * size.v];
                resize_columns(&rows[c * n..(c + 1) * n], band.w, r.x - x0, &tx, &mut out);
                out
            });
            Ok((i, f(i, ColorImage::from_planes(size.u, size.v, planes)?)?))
        })
        .collect();
    RESIZE_ROWS.with(|r| *r.borrow_mut() = rows);
    done
}

/// Errors unless `size` has pixels.
fn check_size(size: SampleSize) -> Result<()> {
    if size.u == 0 || size.v == 0 {
        return Err(crate::Error::InvalidParameter {
            name: "sample size",
            reason: format!("{}x{} is empty", size.u, size.v),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn grids_are_every_ordered_factorisation() {
        let g: Vec<[usize; 2]> = grids(4).into_iter().map(Into::into).collect();
        assert_eq!(g, vec![[1, 4], [2, 2], [4, 1]]);
        assert_eq!(grids(28).len(), 6);
        assert_eq!(grids(1).len(), 1);
    }

    #[test]
    fn sample_count_up_to_28() {
        // sum over k of k * d(k): every grid of S_k has k cells.
        let expected: usize = (1..=28).map(|k| k * grids(k).len()).sum();
        assert_eq!(top_down(741, 500, &SamplingConfig::default()).len(), expected);
    }

    proptest! {
        #[test]
        fn every_grid_partitions_the_image(w in 1usize..200, h in 1usize..200, k in 1usize..30) {
            for grid in grids(k) {
                if grid.dh > w || grid.dv > h { continue; }
                let mut cover = vec![0u8; w * h];
                for (_, r) in grid.cells(Rect::new(0, 0, w, h)) {
                    prop_assert!(r.w > 0 && r.h > 0);
                    for y in r.y..r.bottom() { for x in r.x..r.right() { cover[y * w + x] += 1; } }
                }
                prop_assert!(cover.iter().all(|&c| c == 1));
            }
        }

        #[test]
        fn resize_keeps_a_constant_image_constant(w in 1usize..60, h in 1usize..60, u in 1usize..40, v in 1usize..40) {
            let img = ColorImage::filled(w, h, [7.0, 100.0, 255.0]);
            let out = resize(&img, img.rect(), SampleSize { u, v }).unwrap();
            for (c, val) in [7.0f32, 100.0, 255.0].iter().enumerate() {
                prop_assert!(out.plane(c).iter().all(|x| (x - val).abs() < 1e-3));
            }
        }
    }

    /// A test image with values over the whole 8-bit range, different per channel.
    fn texture(w: usize, h: usize) -> ColorImage {
        let plane = |k: usize| -> Vec<f32> {
            (0..w * h)
                .map(|i| ((i % w) * (7 + k) + (i / w) * (13 + 2 * k) + (i * i) % (31 + k)) as f32 % 256.0)
                .collect()
        };
        ColorImage::from_planes(w, h, [plane(0), plane(1), plane(2)]).unwrap()
    }

    #[test]
    fn resizing_each_sample_of_a_band_at_once_is_bit_identical() {
        let img = texture(97, 61);
        let (w, h) = (img.width(), img.height());
        let mut rects: Vec<Rect> = top_down(
            w,
            h,
            &SamplingConfig {
                max_k: 12,
                ..SamplingConfig::default()
            },
        )
        .iter()
        .map(|s| s.rect)
        .collect();
        rects.extend([
            Rect::new(5, 7, 9, 40),
            Rect::new(60, 7, 30, 40),
            Rect::new(96, 60, 1, 1),
        ]);
        for size in [SampleSize::square(32), SampleSize { u: 8, v: 20 }] {
            let batch = resize_each(&img, &rects, size, |i, out| Ok((i, out))).unwrap();
            assert_eq!(batch.len(), rects.len());
            for (k, (i, out)) in batch.iter().enumerate() {
                assert_eq!(*i, k, "results come in the order of the rectangles");
                assert_eq!(out, &resize(&img, rects[k], size).unwrap(), "{}", rects[k]);
            }
        }
        let outside = [Rect::new(90, 0, 10, 10)];
        assert!(resize_each(&img, &outside, SampleSize::square(4), |_, _| Ok(())).is_err());
    }

    /// Each output as the 2D weighted sum of its source pixels, in f64.
    fn resize_reference(img: &ColorImage, rect: Rect, size: SampleSize) -> [Vec<f64>; CHANNELS] {
        let (tx, ty) = (Taps::new(rect.w, size.u), Taps::new(rect.h, size.v));
        std::array::from_fn(|c| {
            let mut out = Vec::new();
            for i in 0..size.v {
                let (fy, wy) = ty.get(i);
                for j in 0..size.u {
                    let (fx, wx) = tx.get(j);
                    let mut sum = 0.0f64;
                    for (a, &wa) in wy.iter().enumerate() {
                        for (b, &wb) in wx.iter().enumerate() {
                            let p = (rect.y + fy + a) * img.width() + rect.x + fx + b;
                            sum += f64::from(wa) * f64::from(wb) * f64::from(img.plane(c)[p]);
                        }
                    }
                    out.push(sum);
                }
            }
            out
        })
    }

    #[test]
    fn resize_is_the_weighted_sum_of_its_pixels() {
        let img = texture(97, 61);
        for (rect, size) in [
            (img.rect(), SampleSize::square(32)),
            (Rect::new(3, 4, 50, 9), SampleSize::square(32)),
            (Rect::new(60, 0, 7, 61), SampleSize { u: 16, v: 8 }),
        ] {
            let (fast, exact) = (resize(&img, rect, size).unwrap(), resize_reference(&img, rect, size));
            for (c, exact) in exact.iter().enumerate() {
                for (a, b) in fast.plane(c).iter().zip(exact) {
                    assert!((f64::from(*a) - b).abs() < 2e-4, "{rect}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn area_shrink_averages_blocks() {
        let grey: Vec<f32> = vec![0.0, 2.0, 4.0, 6.0, 1.0, 3.0, 5.0, 7.0];
        let img = ColorImage::from_grey(4, 2, grey).unwrap();
        let out = resize(&img, img.rect(), SampleSize { u: 2, v: 1 }).unwrap();
        assert_eq!(out.plane(0), &[1.5, 5.5]);
    }

    #[test]
    fn bilinear_enlarge_interpolates() {
        let img = ColorImage::from_grey(2, 1, vec![0.0, 4.0]).unwrap();
        let out = resize(&img, img.rect(), SampleSize { u: 4, v: 1 }).unwrap();
        // OpenCV INTER_LINEAR: centres at -0.25, 0.25, 0.75, 1.25 -> clamped 0, 1, 3, 4.
        assert_eq!(out.plane(0), &[0.0, 1.0, 3.0, 4.0]);
    }
}
