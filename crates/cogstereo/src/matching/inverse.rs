//! The search at the heart of the inverse process (section 10, inverse steps 1-9): every
//! sub-sample of every candidate against every sub-window of the left sample, by the cosine
//! distance of Eq. 20.
//!
//! Done one pair at a time this is the bulk of inverse matching (65 candidates x 4 sub-samples x
//! 1089 left positions for a 64 x 64 window). Here the work is shared and laid out for the CPU:
//! - a right sub-sample rect recurs across candidates (the right half of candidate d is the left
//!   half of candidate d - w/2), so each distinct rect's features are taken once;
//! - the left vectors of one sub-sample size are packed side by side in blocks of [`BLOCK`]
//!   (`[block][feature][lane]`), so one right vector meets a whole block in independent sums that
//!   vectorise, and a block stays in the L1 cache while every right vector passes over it;
//! - each vector's norm is taken once, and a block whose cosines, by a cheap product with the
//!   norms' reciprocals, all fall short of the best so far is passed over without Eq. 20's
//!   divisions.
//!
//! Each lane still sums its products in feature order and divides by the same product of roots
//! as [`crate::features::cosine`], and the nearest position is the first strict minimum in the
//! same order: the distances and positions are bit-identical to the pairwise scan.

use super::{PairTables, StereoMatcher};
use crate::features::integral::TableRegion;
use crate::sampling::Grid;
use crate::{Error, Rect, Result};
use std::collections::HashMap;

/// Left vectors per block: eight AVX2 registers of four `f64`, enough independent sums to hide
/// the latency of each addition.
const BLOCK: usize = 32;

/// For every candidate of a scan (in [`StereoMatcher::candidates`] order) and each of its
/// sub-samples (row by row): the smallest cosine distance inside the left sample, and the
/// summed L1 distance (px) of the positions where each sub-sample was found from its own place.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct InverseScan {
    pub best: Vec<Vec<f64>>,
    pub displacement: Vec<f64>,
}

/// The Euclidean norm of Eq. 20's denominator, summed in order as [`crate::features::cosine`]
/// does; `INFINITY` for the zero vector, so that its cosine comes out 0 (distance 1) as there.
fn norm(v: &[f64]) -> f64 {
    let aa = v.iter().fold(0.0, |s, x| s + x * x);
    if aa <= 0.0 {
        f64::INFINITY
    } else {
        aa.sqrt()
    }
}

/// Feature vectors of one length, packed `[block][feature][lane]` with their norms and the
/// reciprocals of those.
struct PackedSet {
    dims: usize,
    count: usize,
    packed: Vec<f64>,
    norms: Vec<f64>,
    inverse_norms: Vec<f64>,
}

impl PackedSet {
    fn new(dims: usize, capacity: usize) -> Self {
        let lanes = capacity.div_ceil(BLOCK) * BLOCK;
        Self {
            dims,
            count: 0,
            packed: Vec::with_capacity(lanes * dims),
            norms: Vec::with_capacity(lanes),
            inverse_norms: Vec::with_capacity(lanes),
        }
    }

    fn push(&mut self, v: &[f64]) {
        let lane = self.count % BLOCK;
        if lane == 0 {
            self.packed.resize(self.packed.len() + BLOCK * self.dims, 0.0);
            self.norms.resize(self.norms.len() + BLOCK, 0.0);
            self.inverse_norms.resize(self.inverse_norms.len() + BLOCK, 0.0);
        }
        self.write(self.count, v);
        self.count += 1;
    }

    /// Writes vector `v` and its norms at lane `at` (inside the allocated blocks).
    fn write(&mut self, at: usize, v: &[f64]) {
        let (block, lane) = (at / BLOCK * BLOCK * self.dims, at % BLOCK);
        for (k, x) in v.iter().enumerate() {
            self.packed[block + k * BLOCK + lane] = *x;
        }
        let n = norm(v);
        self.norms[at] = n;
        self.inverse_norms[at] = 1.0 / n;
    }

    /// Fills the rest of the last block with copies of the last vector: a copy ties with it and
    /// comes later, so it never becomes the first minimum, and every block is searched whole.
    fn seal(&mut self) {
        let Some(last) = self.count.checked_sub(1) else { return };
        let (block, lane) = (last / BLOCK * BLOCK * self.dims, last % BLOCK);
        let v: Vec<f64> = (0..self.dims).map(|k| self.packed[block + k * BLOCK + lane]).collect();
        for at in self.count..self.norms.len() {
            self.write(at, &v);
        }
    }
}

/// The largest of a block's values, in a tree that vectorises (`a > b ? a : b` is one MAXPD).
#[inline(always)]
fn block_max(mut v: [f64; BLOCK]) -> f64 {
    let mut half = BLOCK / 2;
    while half > 0 {
        for i in 0..half {
            v[i] = if v[i] > v[i + half] { v[i] } else { v[i + half] };
        }
        half /= 2;
    }
    v[0]
}

/// A block is passed over when its largest cosine, by the product of reciprocals, falls this far
/// below the one that would beat the best. That product differs from Eq. 20's quotient by a few
/// units in the last place (~1e-15), far less, so a block passed over holds no smaller distance.
const SKIP_SLACK: f64 = 1e-12;

crate::avx2_dispatch! {
    /// For each right vector (`right`, `dims` values each, with `right_norms`): the smallest
    /// cosine distance 1 - cos (Eq. 20) to the vectors of `set` and the index of the first
    /// vector that reaches it, into `best` (left as it is where no distance is smaller).
    fn nearest(set: &PackedSet, right: &[f64], right_norms: &[f64], best: &mut [(f64, usize)]) -> () {
        let dims = set.dims;
        let blocks = set
            .packed
            .chunks_exact(BLOCK * dims)
            .zip(set.norms.chunks_exact(BLOCK))
            .zip(set.inverse_norms.chunks_exact(BLOCK));
        for (b, ((block, norms), inverse_norms)) in blocks.enumerate() {
            for ((rv, &rn), best) in right.chunks_exact(dims).zip(right_norms).zip(best.iter_mut()) {
                let mut ab = [0.0f64; BLOCK];
                for (row, &y) in block.chunks_exact(BLOCK).zip(rv) {
                    for (a, &x) in ab.iter_mut().zip(row) {
                        *a += x * y;
                    }
                }
                // Cheap test first: no cosine of the block comes near the one the best needs.
                let mut c = [0.0f64; BLOCK];
                for ((c, a), inv) in c.iter_mut().zip(&ab).zip(inverse_norms) {
                    *c = a * inv;
                }
                if block_max(c) / rn < 1.0 - best.0 - SKIP_SLACK {
                    continue;
                }
                let mut d = [0.0f64; BLOCK];
                for ((d, ab), ln) in d.iter_mut().zip(&ab).zip(norms) {
                    *d = 1.0 - ab / (ln * rn);
                }
                let m = -block_max(d.map(|x| -x));
                // The first lane at the block's minimum, where it beats the best so far.
                if m < best.0 {
                    if let Some(l) = d.iter().position(|&x| x == m) {
                        *best = (m, b * BLOCK + l);
                    }
                }
            }
        }
    }
}

/// The left sub-windows of one sub-sample size: their offsets in the left sample and features.
struct LeftSet {
    size: (usize, usize),
    offsets: Vec<(usize, usize)>,
    vectors: PackedSet,
    /// The distinct right rects of this size, their features (`dims` each) and norms.
    right: Vec<f64>,
    right_norms: Vec<f64>,
    right_index: HashMap<Rect, usize>,
}

/// The sub-sample grid of a scan of `rect`: g x g cells (fewer for a window narrower than g).
fn grid_of(m: &StereoMatcher<'_>, rect: Rect) -> Grid {
    let g = m.config.inverse_grid.min(rect.w).min(rect.h);
    Grid { dv: g, dh: g }
}

/// The sub-windows of one sub-sample size `(w, h)` that slide over the left sample `rect`, at
/// the matcher's stride: their offsets `(ox, oy)` in the sample, row by row.
fn left_offsets(m: &StereoMatcher<'_>, rect: Rect, (w, h): (usize, usize)) -> Vec<(usize, usize)> {
    let stride = m.config.inverse_stride;
    let ys = (0..=rect.h - h).step_by(stride);
    ys.flat_map(|oy| (0..=rect.w - w).step_by(stride).map(move |ox| (ox, oy)))
        .collect()
}

/// Every candidate's sub-samples at disparities `0..=max_d`, candidate by candidate (in
/// [`StereoMatcher::candidates_up_to`] order), each as its cell in the sample and its rect in the
/// right image.
fn right_subsamples<'m>(m: &'m StereoMatcher<'_>, rect: Rect, max_d: usize) -> impl Iterator<Item = (Rect, Rect)> + 'm {
    let local = Rect::new(0, 0, rect.w, rect.h);
    let cells: Vec<Rect> = grid_of(m, rect).cells(local).map(|(_, sub)| sub).collect();
    m.candidates_up_to(rect, max_d).flat_map(move |(_, cand)| {
        cells
            .clone()
            .into_iter()
            .map(move |sub| (sub, Rect::new(cand.x + sub.x, cand.y + sub.y, sub.w, sub.h)))
    })
}

/// The summed-area table cells that [`scan`] reads over disparities `0..=max_d`: the edges of
/// every left sub-window and of every candidate's sub-samples.
pub(super) fn regions(m: &StereoMatcher<'_>, rect: Rect, max_d: usize) -> (TableRegion, TableRegion) {
    let domain = m.config.domain;
    let local = Rect::new(0, 0, rect.w, rect.h);
    let mut sizes: Vec<(usize, usize)> = grid_of(m, rect).cells(local).map(|(_, s)| (s.w, s.h)).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let left_windows = sizes.into_iter().flat_map(|(w, h)| {
        left_offsets(m, rect, (w, h))
            .into_iter()
            .map(move |(ox, oy)| Rect::new(rect.x + ox, rect.y + oy, w, h))
    });
    (
        m.left.region(domain, left_windows),
        m.right.region(domain, right_subsamples(m, rect, max_d).map(|(_, r)| r)),
    )
}

/// The inverse search of `rect` (a window inside the left image) with the matcher's grid,
/// stride and domain over disparities `0..=max_d`, reading `tables` (which hold [`regions`]).
pub(super) fn scan(m: &StereoMatcher<'_>, rect: Rect, max_d: usize, tables: &PairTables<'_>) -> Result<InverseScan> {
    let c = &m.config;
    let dims = c.domain.len();
    let grid = grid_of(m, rect);
    let local = Rect::new(0, 0, rect.w, rect.h);
    let mut buf = Vec::with_capacity(dims);
    // Left sub-windows depend only on the sub-sample size: each size's features once.
    let mut sets: Vec<LeftSet> = Vec::new();
    for (_, sub) in grid.cells(local) {
        let size = (sub.w, sub.h);
        if sets.iter().any(|s| s.size == size) {
            continue;
        }
        let offsets = left_offsets(m, rect, size);
        let mut set = LeftSet {
            size,
            offsets: Vec::with_capacity(offsets.len()),
            vectors: PackedSet::new(dims, offsets.len()),
            right: Vec::new(),
            right_norms: Vec::new(),
            right_index: HashMap::new(),
        };
        for (ox, oy) in offsets {
            buf.clear();
            m.left.features_into(
                &tables.left,
                Rect::new(rect.x + ox, rect.y + oy, sub.w, sub.h),
                c.domain,
                super::FREQUENCY_SIZE,
                &mut buf,
            )?;
            set.offsets.push((ox, oy));
            set.vectors.push(&buf);
        }
        set.vectors.seal();
        sets.push(set);
    }
    // Every candidate's sub-samples: which set and which distinct right rect of it.
    let mut slots: Vec<(usize, usize)> = Vec::new();
    for (sub, r) in right_subsamples(m, rect, max_d) {
        let s = sets
            .iter()
            .position(|s| s.size == (sub.w, sub.h))
            .ok_or_else(|| Error::InvalidParameter {
                name: "inverse matching",
                reason: "sub-sample size not prepared".into(),
            })?;
        let set = &mut sets[s];
        let i = match set.right_index.get(&r) {
            Some(&i) => i,
            None => {
                buf.clear();
                m.right
                    .features_into(&tables.right, r, c.domain, super::FREQUENCY_SIZE, &mut buf)?;
                set.right.extend_from_slice(&buf);
                set.right_norms.push(norm(&buf));
                let i = set.right_norms.len() - 1;
                set.right_index.insert(r, i);
                i
            }
        };
        slots.push((s, i));
    }
    let nearest_per_set: Vec<Vec<(f64, usize)>> = sets
        .iter()
        .map(|s| {
            let mut best = vec![(f64::INFINITY, usize::MAX); s.right_norms.len()];
            nearest(&s.vectors, &s.right, &s.right_norms, &mut best);
            best
        })
        .collect();
    let cells: Vec<Rect> = grid.cells(local).map(|(_, sub)| sub).collect();
    let candidates = m.candidates_up_to(rect, max_d).count();
    let mut out = InverseScan {
        best: Vec::with_capacity(candidates),
        displacement: Vec::with_capacity(candidates),
    };
    for ci in 0..candidates {
        let mut per_sub = Vec::with_capacity(cells.len());
        let mut moved = 0.0;
        let cand = slots.get(ci * cells.len()..(ci + 1) * cells.len()).unwrap_or_default();
        for (&(s, i), sub) in cand.iter().zip(&cells) {
            let (d, at) = nearest_per_set[s][i];
            // No distance below infinity: the sub-sample counts as found in place.
            let at = sets[s].offsets.get(at).copied().unwrap_or((sub.x, sub.y));
            per_sub.push(d);
            moved += (at.0 as f64 - sub.x as f64).abs() + (at.1 as f64 - sub.y as f64).abs();
        }
        out.best.push(per_sub);
        out.displacement.push(moved);
    }
    Ok(out)
}
