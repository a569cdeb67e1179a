//! The first, cheap score of a pyramid scan ([`super::ScanMethod::Pyramid`]): every window of the
//! shared [`ChannelPyramid`], stepped by a cell, against a few prototypes of every entity.
//!
//! A window is `G a` x `G b` cells of one scale, `G` the entities' layout grid: each of its
//! `G` x `G` layout cells is a block of `a` x `b` pyramid cells, so the window's cells are the
//! entity's fixed grid without resampling, at any size. `(a, b)` is the taught aspect's nearest
//! among [`MAX_SIDE`]. The score is the squared distance, over every layout cell, of each colour
//! channel's mean and the gradient mean, normalised by the window's own mean and std (as the
//! layout descriptor normalises them: [`coarse_cells`]), to the entity's nearest prototype. The
//! distances of one row of windows are computed side by side (the windows of a row are
//! consecutive in each channel's plane), which is what makes every window of every scale cheap;
//! the values depend on the window, not the entity, so ten entities share them.

use super::coarse::{farthest_points, in_window_order, COARSE_WEIGHTS};
use super::{ScanConfig, Window};
use crate::cognition::{Cognizer, BACKGROUND_LABEL};
use crate::features::layout::{coarse_cells, STD_EPS};
use crate::image::{QuarterTurn, CHANNELS};
use crate::recognition::pyramid::{ChannelPyramid, Level, CELL, COLOUR, GRADIENT, GRADIENT_SQUARES, SQUARES};
use crate::{Extent, Rect};

/// Values of one layout cell in the first score: each colour channel's normalised mean, then
/// the normalised gradient mean.
pub const PER_CELL: usize = CHANNELS + 1;
/// Prototypes per entity (farthest-point order over its nodes) in the first score.
pub const CELL_PROTOTYPES: usize = 4;
/// Prototypes of the background label ([`BACKGROUND_LABEL`]): it stands for everything else in
/// the frames, so it needs more.
pub const BACKGROUND_PROTOTYPES: usize = 16;
/// The largest block side, in pyramid cells, of a layout cell: window aspects 1:3 to 3:1.
pub const MAX_SIDE: usize = 3;
/// A shape is scanned for an entity when at least 1 / this of the entity's taught sizes as
/// many as its most usual shape's have it.
const SHAPE_SHARE: usize = 3;
/// Channels the first score reads: the colour sums and squares, the gradient and its square.
const READ: [usize; 2 * CHANNELS + 2] = [
    COLOUR,
    COLOUR + 1,
    COLOUR + 2,
    SQUARES,
    SQUARES + 1,
    SQUARES + 2,
    GRADIENT,
    GRADIENT_SQUARES,
];

/// A layout cell's block: `a` pyramid cells across, `b` down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    pub a: usize,
    pub b: usize,
}

impl Shape {
    /// The block whose aspect `b / a` is nearest `e`'s (in ratio), the smaller of equals.
    pub fn of(e: Extent) -> Self {
        let target = (e.h.max(1) as f64 / e.w.max(1) as f64).ln();
        let mut best = (Shape { a: 1, b: 1 }, f64::INFINITY);
        for a in 1..=MAX_SIDE {
            for b in 1..=MAX_SIDE {
                let d = ((b as f64 / a as f64).ln() - target).abs();
                if d < best.1 - 1e-9 {
                    best = (Shape { a, b }, d);
                }
            }
        }
        best.0
    }

    fn transposed(self) -> Self {
        Shape { a: self.b, b: self.a }
    }
}

/// One entity's prototypes at one turn, in the cell order of a window of `shape` that the turn
/// brings upright, with the levels where its windows are looked at.
struct Entry {
    cognizer: usize,
    turn: QuarterTurn,
    shape: Shape,
    levels: Vec<bool>,
    protos: Vec<Vec<f32>>,
}

/// A window the first score hands on: the entity and its distance.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    pub cognizer: usize,
    pub window: Window,
    pub distance: f32,
}

/// The first-score values of the coarse part `coarse` of a layout node ([`coarse_cells`], colour),
/// weighted as the window's are.
fn prototype(coarse: &[f64]) -> Vec<f64> {
    coarse
        .chunks_exact(CHANNELS + 2)
        .flat_map(|c| {
            let mut v: Vec<f64> = c[..CHANNELS].iter().map(|m| m * COARSE_WEIGHTS[0]).collect();
            v.push(c[CHANNELS + 1] * COARSE_WEIGHTS[2]);
            v
        })
        .collect()
}

/// Every entity's entries: per taught aspect's shape and turn, the levels whose windows are
/// `config`'s scale range of a taught size.
fn entries(cognizers: &[&Cognizer], grid: usize, pyramid: &ChannelPyramid, config: &ScanConfig) -> Vec<Entry> {
    let turns: &[QuarterTurn] = if config.quarter_turns {
        &QuarterTurn::ALL
    } else {
        &[QuarterTurn::None]
    };
    let (lo, hi) = (
        f64::from(config.min_scale_pct) / 100.0,
        f64::from(config.max_scale_pct) / 100.0,
    );
    let mut out: Vec<Entry> = Vec::new();
    for (ci, c) in cognizers.iter().enumerate() {
        let coarse: Vec<Vec<f64>> = c
            .nodes
            .iter()
            .filter_map(|n| coarse_cells(n.centre.as_slice(), grid, true))
            .map(|v| prototype(&v))
            .collect();
        let background = c.label == BACKGROUND_LABEL;
        let chosen = farthest_points(
            &coarse,
            if background {
                BACKGROUND_PROTOTYPES
            } else {
                CELL_PROTOTYPES
            },
        );
        if chosen.is_empty() {
            continue;
        }
        // The entity's usual shapes: its taught sizes vary (made samples are stretched and
        // tilted), and each shape is a scan of its own; the refinement adjusts the aspect.
        let mut counts: Vec<(Shape, usize)> = Vec::new();
        for e in &c.extents {
            let s = Shape::of(*e);
            match counts.iter_mut().find(|(x, _)| *x == s) {
                Some((_, n)) => *n += 1,
                None => counts.push((s, 1)),
            }
        }
        let most = counts.iter().map(|(_, n)| *n).max().unwrap_or(0);
        for e in &c.extents {
            let mut upright = Shape::of(*e);
            if counts.iter().any(|(s, n)| *s == upright && *n * SHAPE_SHARE < most) {
                // A rare shape: the nearest usual one looks for it.
                let aspect = |s: Shape| (s.b as f64 / s.a as f64).ln();
                let Some((usual, _)) = counts.iter().filter(|(_, n)| *n * SHAPE_SHARE >= most).min_by(|a, b| {
                    (aspect(a.0) - aspect(upright))
                        .abs()
                        .total_cmp(&(aspect(b.0) - aspect(upright)).abs())
                }) else {
                    continue;
                };
                upright = *usual;
            }
            // The background is looked at upright only: it is ranked against, never reported.
            for &turn in turns.iter().filter(|t| !background || **t == QuarterTurn::None) {
                let shape = if turn.transposes() {
                    upright.transposed()
                } else {
                    upright
                };
                // The window's width in the image at a level of scale s is G a CELL / s; the
                // taught width (turned) times lo..hi.
                let width = (if turn.transposes() { e.h } else { e.w }) as f64;
                let cells_w = (grid * shape.a * CELL) as f64;
                let levels: Vec<bool> = pyramid
                    .levels
                    .iter()
                    .map(|l| {
                        let w = cells_w / l.scale;
                        w >= width * lo * (1.0 - 1e-9) && w <= width * hi * (1.0 + 1e-9)
                    })
                    .collect();
                match out
                    .iter_mut()
                    .find(|x| x.cognizer == ci && x.turn == turn && x.shape == shape)
                {
                    Some(x) => x.levels.iter_mut().zip(&levels).for_each(|(a, b)| *a |= b),
                    None => out.push(Entry {
                        cognizer: ci,
                        turn,
                        shape,
                        levels,
                        protos: chosen
                            .iter()
                            .map(|&i| {
                                in_window_order(&coarse[i], grid, PER_CELL, turn)
                                    .iter()
                                    .map(|&v| v as f32)
                                    .collect()
                            })
                            .collect(),
                    }),
                }
            }
        }
    }
    out
}

/// The block sums of `shape` over `level`, channel by channel ([`READ`]): plane `k` holds at
/// (x, y) the sum of channel `READ[k]` over the `a` x `b` cells from cell (x, y).
struct Blocks {
    cols: usize,
    rows: usize,
    planes: Vec<Vec<f32>>,
}

impl Blocks {
    fn new(level: &Level, shape: Shape) -> Self {
        let (cols, rows) = (
            level.cols + 1 - shape.a.min(level.cols),
            level.rows + 1 - shape.b.min(level.rows),
        );
        let planes = READ
            .iter()
            .map(|&ch| {
                let mut p = vec![0.0f32; cols * rows];
                for y in 0..rows {
                    for x in 0..cols {
                        let mut s = 0.0;
                        for dy in 0..shape.b {
                            for dx in 0..shape.a {
                                s += level.cell(x + dx, y + dy)[ch];
                            }
                        }
                        p[y * cols + x] = s;
                    }
                }
                p
            })
            .collect();
        Self { cols, rows, planes }
    }
}

/// The first-score values of the window of `grid * shape` cells at cell (`x`, `y`) of `level`,
/// computed plainly from its cells: what [`row_distances`] computes side by side.
pub fn window_values(level: &Level, x: usize, y: usize, shape: Shape, grid: usize) -> Vec<f32> {
    let sum = |ch: usize, x0: usize, y0: usize, w: usize, h: usize| -> f64 {
        let mut s = 0.0;
        for yy in y0..y0 + h {
            for xx in x0..x0 + w {
                s += f64::from(level.cell(xx, yy)[ch]);
            }
        }
        s
    };
    let (ww, wh) = (grid * shape.a, grid * shape.b);
    let px = (CELL * CELL) as f64;
    let n = px * (ww * wh) as f64;
    let stats = |sum_ch: usize, sq_ch: usize| {
        let mean = sum(sum_ch, x, y, ww, wh) / n;
        let var = (sum(sq_ch, x, y, ww, wh) / n - mean * mean).max(0.0);
        (mean, 1.0 / (var.sqrt() + STD_EPS))
    };
    let colour: Vec<(f64, f64)> = (0..CHANNELS).map(|c| stats(COLOUR + c, SQUARES + c)).collect();
    let grad = stats(GRADIENT, GRADIENT_SQUARES);
    let cell_n = px * (shape.a * shape.b) as f64;
    let mut out = Vec::new();
    for j in 0..grid {
        for i in 0..grid {
            let (cx, cy) = (x + i * shape.a, y + j * shape.b);
            for (c, (mean, scale)) in colour.iter().enumerate() {
                let m = sum(COLOUR + c, cx, cy, shape.a, shape.b) / cell_n;
                out.push(((m - mean) * scale * COARSE_WEIGHTS[0]) as f32);
            }
            let g = sum(GRADIENT, cx, cy, shape.a, shape.b) / cell_n;
            out.push(((g - grad.0) * grad.1 * COARSE_WEIGHTS[2]) as f32);
        }
    }
    out
}

/// Scratch of [`row_distances`]: one value per window of a row.
struct Row {
    whole: Vec<Vec<f32>>,
    mean: Vec<Vec<f32>>,
    scale: Vec<Vec<f32>>,
    value: Vec<f32>,
    /// Per (entry, prototype) pair, the distance so far.
    acc: Vec<Vec<f32>>,
}

crate::avx2_dispatch! {
    /// The squared distance of every window of row `y` (`n` windows) to every prototype of
    /// `pairs`, into `row.acc` (one vector per pair, in order): the values of
    /// [`window_values`], computed side by side.
    fn row_distances(blocks: &Blocks, shape: Shape, grid: usize, y: usize, n: usize, pairs: &[&[f32]], row: &mut Row) -> () {
        let (sa, sb) = (shape.a, shape.b);
        let px = (CELL * CELL) as f32;
        let inv_n = 1.0 / (px * (grid * grid * sa * sb) as f32);
        let inv_cell = 1.0 / (px * (sa * sb) as f32);
        for (k, whole) in row.whole.iter_mut().enumerate() {
            let whole = &mut whole[..n];
            whole.iter_mut().for_each(|v| *v = 0.0);
            let plane = &blocks.planes[k];
            for j in 0..grid {
                for i in 0..grid {
                    let start = (y + j * sb) * blocks.cols + i * sa;
                    for (w, v) in whole.iter_mut().zip(&plane[start..start + n]) {
                        *w += v;
                    }
                }
            }
        }
        // Mean and 1 / (std + eps) of the colours (0..CHANNELS) and the gradient (CHANNELS).
        for s in 0..=CHANNELS {
            let (sum_k, sq_k) = if s < CHANNELS { (s, CHANNELS + s) } else { (2 * CHANNELS, 2 * CHANNELS + 1) };
            let (mean, scale) = (&mut row.mean[s][..n], &mut row.scale[s][..n]);
            for x in 0..n {
                let m = row.whole[sum_k][x] * inv_n;
                let var = (row.whole[sq_k][x] * inv_n - m * m).max(0.0);
                mean[x] = m;
                scale[x] = 1.0 / (var.sqrt() + STD_EPS as f32);
            }
        }
        for acc in row.acc.iter_mut().take(pairs.len()) {
            acc[..n].iter_mut().for_each(|v| *v = 0.0);
        }
        for j in 0..grid {
            for i in 0..grid {
                let start = (y + j * sb) * blocks.cols + i * sa;
                let cell = j * grid + i;
                for s in 0..=CHANNELS {
                    let (plane, weight) = if s < CHANNELS {
                        (&blocks.planes[s], COARSE_WEIGHTS[0] as f32)
                    } else {
                        (&blocks.planes[2 * CHANNELS], COARSE_WEIGHTS[2] as f32)
                    };
                    let (mean, scale) = (&row.mean[s][..n], &row.scale[s][..n]);
                    let value = &mut row.value[..n];
                    for x in 0..n {
                        value[x] = (plane[start + x] * inv_cell - mean[x]) * scale[x] * weight;
                    }
                    let at = cell * PER_CELL + s;
                    for (acc, p) in row.acc.iter_mut().zip(pairs) {
                        let pv = p[at];
                        for (a, v) in acc[..n].iter_mut().zip(value.iter()) {
                            let d = v - pv;
                            *a += d * d;
                        }
                    }
                }
            }
        }
    }
}

/// Keeps the `k` smallest distances (in no order).
fn keep_best(v: &mut Vec<Candidate>, k: usize) {
    if v.len() > k {
        v.select_nth_unstable_by(k, |a, b| a.distance.total_cmp(&b.distance));
        v.truncate(k);
    }
}

/// Stage 2 of a pyramid scan: per entity of `cognizers` (their layout grid `grid`), the `keep`
/// windows of the pyramid nearest its prototypes, over every level and turn (in no order).
pub fn cell_candidates(
    pyramid: &ChannelPyramid,
    cognizers: &[&Cognizer],
    grid: usize,
    config: &ScanConfig,
    keep: usize,
) -> Vec<Candidate> {
    let entries = entries(cognizers, grid, pyramid, config);
    let mut best: Vec<Vec<Candidate>> = vec![Vec::new(); cognizers.len()];
    let mut limits = vec![f32::INFINITY; cognizers.len()];
    let mut shapes: Vec<Shape> = Vec::new();
    for e in &entries {
        if !shapes.contains(&e.shape) {
            shapes.push(e.shape);
        }
    }
    for (li, level) in pyramid.levels.iter().enumerate() {
        for &shape in &shapes {
            let here: Vec<&Entry> = entries.iter().filter(|e| e.shape == shape && e.levels[li]).collect();
            let (ww, wh) = (grid * shape.a, grid * shape.b);
            if here.is_empty() || level.cols < ww || level.rows < wh {
                continue;
            }
            let blocks = Blocks::new(level, shape);
            let n = level.cols - ww + 1;
            let pairs: Vec<(&Entry, &[f32])> = here
                .iter()
                .flat_map(|e| e.protos.iter().map(move |p| (*e, p.as_slice())))
                .collect();
            let protos: Vec<&[f32]> = pairs.iter().map(|(_, p)| *p).collect();
            let mut row = Row {
                whole: vec![vec![0.0; n]; READ.len()],
                mean: vec![vec![0.0; n]; CHANNELS + 1],
                scale: vec![vec![0.0; n]; CHANNELS + 1],
                value: vec![0.0; n],
                acc: vec![vec![0.0; n]; pairs.len()],
            };
            // The pairs of one entity are consecutive: its range of them.
            let mut ranges: Vec<(usize, std::ops::Range<usize>)> = Vec::new();
            for (i, (e, _)) in pairs.iter().enumerate() {
                match ranges.last_mut() {
                    Some((c, r)) if *c == e.cognizer => r.end = i + 1,
                    _ => ranges.push((e.cognizer, i..i + 1)),
                }
            }
            let mut nearest = vec![0.0f32; n];
            let mut which = vec![0usize; n];
            // The background's range here, if it has one: it competes for every window.
            let background = ranges
                .iter()
                .find(|(c, _)| cognizers[*c].label == BACKGROUND_LABEL)
                .map(|(_, r)| r.clone());
            let mut ground = vec![0.0f32; n];
            for y in 0..=level.rows - wh {
                debug_assert!(y + (grid - 1) * shape.b < blocks.rows);
                row_distances(&blocks, shape, grid, y, n, &protos, &mut row);
                if let Some(range) = &background {
                    ground.copy_from_slice(&row.acc[range.start][..n]);
                    for p in range.start + 1..range.end {
                        for (g, d) in ground.iter_mut().zip(&row.acc[p][..n]) {
                            *g = g.min(*d);
                        }
                    }
                }
                for (c, range) in &ranges {
                    if cognizers[*c].label == BACKGROUND_LABEL {
                        continue;
                    }
                    // Per window, the entity's nearest (turn, prototype) pair.
                    nearest.copy_from_slice(&row.acc[range.start][..n]);
                    which.iter_mut().for_each(|w| *w = range.start);
                    for p in range.start + 1..range.end {
                        for (x, d) in row.acc[p][..n].iter().enumerate() {
                            if *d < nearest[x] {
                                nearest[x] = *d;
                                which[x] = p;
                            }
                        }
                    }
                    if background.is_some() {
                        // A window nearer the background's prototypes than the entity's is not
                        // the entity: the first score decides as the cognition does.
                        nearest
                            .iter_mut()
                            .zip(&ground)
                            .filter(|(d, g)| *g < *d)
                            .for_each(|(d, _)| *d = f32::INFINITY);
                    }
                    for x in 0..n {
                        // A dropped window is infinitely far, and no candidate even while the
                        // limit is still infinite.
                        if nearest[x] <= limits[*c] && nearest[x].is_finite() {
                            let turn = pairs[which[x]].0.turn;
                            push(
                                &mut best,
                                &mut limits,
                                Some((*c, turn, nearest[x])),
                                level,
                                x,
                                y,
                                ww,
                                wh,
                                keep,
                            );
                        }
                    }
                }
            }
        }
    }
    best.into_iter()
        .flat_map(|mut b| {
            keep_best(&mut b, keep);
            b
        })
        .collect()
}

/// Adds one entity's window to its best, when it is nearer than the `keep` kept so far.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn push(
    best: &mut [Vec<Candidate>],
    limits: &mut [f32],
    nearest: Option<(usize, QuarterTurn, f32)>,
    level: &Level,
    x: usize,
    y: usize,
    ww: usize,
    wh: usize,
    keep: usize,
) {
    let Some((c, turn, distance)) = nearest else {
        return;
    };
    if distance > limits[c] {
        return;
    }
    let rect: Rect = level.image_rect(x, y, ww, wh);
    best[c].push(Candidate {
        cognizer: c,
        window: Window { rect, turn },
        distance,
    });
    if best[c].len() > 4 * keep {
        keep_best(&mut best[c], keep);
        limits[c] = best[c].iter().map(|r| r.distance).fold(f32::NEG_INFINITY, f32::max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::ColorImage;
    use crate::recognition::pyramid::{cell_channels, PyramidConfig};

    #[test]
    fn shapes_follow_the_taught_aspect() {
        assert_eq!(Shape::of(Extent::new(20, 21)), Shape { a: 1, b: 1 });
        assert_eq!(Shape::of(Extent::new(20, 60)), Shape { a: 1, b: 3 });
        assert_eq!(Shape::of(Extent::new(60, 31)), Shape { a: 2, b: 1 });
        assert_eq!(Shape::of(Extent::new(40, 60)), Shape { a: 2, b: 3 });
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// The distances computed side by side for a row of windows equal the plain distance of
        /// each window's values ([`window_values`]) to each prototype.
        #[test]
        fn side_by_side_row_distances_equal_plain_ones(
            seed in 0u64..1000, a in 1usize..=3, b in 1usize..=3, grid in 1usize..=4,
        ) {
            let (w, h) = (4 * (grid * a + 5), 4 * (grid * b + 3));
            let v = |i: usize, k: u64| ((i as u64 * 2654435761 + seed * 131 + k * 7919) % 241) as f32;
            let img = ColorImage::from_planes(w, h, [0, 1, 2].map(|k| (0..w * h).map(|i| v(i, k)).collect())).unwrap();
            let level = cell_channels(&img);
            let shape = Shape { a, b };
            let blocks = Blocks::new(&level, shape);
            let n = level.cols - grid * a + 1;
            let len = grid * grid * PER_CELL;
            let protos: Vec<Vec<f32>> = (0..3).map(|k| (0..len).map(|i| v(i, k + 5) / 100.0 - 1.2).collect()).collect();
            let refs: Vec<&[f32]> = protos.iter().map(|p| p.as_slice()).collect();
            let mut row = Row {
                whole: vec![vec![0.0; n]; READ.len()],
                mean: vec![vec![0.0; n]; CHANNELS + 1],
                scale: vec![vec![0.0; n]; CHANNELS + 1],
                value: vec![0.0; n],
                acc: vec![vec![0.0; n]; refs.len()],
            };
            for y in 0..=level.rows - grid * b {
                row_distances(&blocks, shape, grid, y, n, &refs, &mut row);
                for x in 0..n {
                    let plain = window_values(&level, x, y, shape, grid);
                    for (k, p) in protos.iter().enumerate() {
                        let d: f32 = plain.iter().zip(p).map(|(a, b)| (a - b) * (a - b)).sum();
                        let got = row.acc[k][x];
                        proptest::prop_assert!((got - d).abs() <= 1e-3 * d.max(1.0), "({x}, {y}) proto {k}: {got} vs {d}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_window_of_the_taught_entity_is_nearest_its_prototype() {
        // A dark disc on a bright ground, taught from its box: the window on it ranks first.
        let (w, h) = (160, 96);
        let disc = |cx: f32, cy: f32, x: f32, y: f32| if (x - cx).hypot(y - cy) < 9.0 { 30.0f32 } else { 200.0 };
        let grey: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                disc(100.0, 50.0, x, y).min(200.0 - 0.3 * x)
            })
            .collect();
        let img = ColorImage::from_grey(w, h, grey).unwrap();
        let fc = crate::features::FeatureConfig {
            descriptor: crate::features::Descriptor::Layout {
                grid: 4,
                orientations: 9,
            },
            ..crate::features::FeatureConfig::default()
        };
        let taught = Rect::new(90, 40, 20, 20);
        let mut c = Cognizer::new("disc", fc);
        c.learn_session(
            &[crate::features::extract_sample(&img, taught, &fc).unwrap()],
            &crate::cognition::CognitionConfig::default(),
        )
        .unwrap();
        c.add_extent(taught.extent());
        let pyramid = ChannelPyramid::new(&img, &PyramidConfig::default()).unwrap();
        let config = ScanConfig {
            quarter_turns: false,
            ..ScanConfig::default()
        };
        let mut found = cell_candidates(&pyramid, &[&c], 4, &config, 5);
        found.sort_by(|a, b| a.distance.total_cmp(&b.distance));
        assert!(found[0].window.rect.iou(&taught) > 0.5, "{:?}", found[0]);
    }
}
