//! Detection by scanning: a taught entity is found anywhere in the image, at 0.5x to 2x the sizes
//! it was taught at, and turned by quarters when [`ScanConfig::quarter_turns`] asks. Every box of
//! a label above its decision threshold is reported, after suppression per label.
//!
//! The top-down samples of section 5 see an entity only when it fills a cell of some grid. A scan
//! looks at every window instead, in stages, each a function with its own type:
//! 1. **Channels.** Under [`SamplingMode::Pyramid`] one [`ChannelPyramid`] per frame, shared by
//!    every entity; under [`SamplingMode::Scan`] the summed-area tables of [`coarse`].
//! 2. **[`Candidates`].** A first, cheap score of every window: its cells' normalised colour
//!    and gradient means against a few prototypes of each entity ([`cells`] on the pyramid,
//!    stepping by a cell; [`coarse`] at each taught size, stepping by a share of the window).
//!    The best windows of each entity, near-duplicates suppressed, go on.
//! 3. **[`ScoredBoxes`].** Each candidate is cut out, turned back upright, and recognised with
//!    the full descriptor and Eq. 18-19: the decision is the RCE cognition's.
//! 4. **[`RefinedBoxes`].** The best of them per label climb on the possibility: position, size
//!    and aspect move in steps that halve when nothing improves.
//! 5. **Detections.** Every box above p_min; of overlapping boxes of one label the most possible
//!    is kept ([`Suppression`], note 8): a scan sees parts of an entity as the entity.
//!
//! Entities without a taught size (whole images taught) are looked for in the top-down samples,
//! as under the paper preset.

pub mod cells;
mod coarse;
pub mod refine;

use super::{containment, Detection, Possibility, RecognitionConfig, Recognizer, Suppression, DEFAULT_CONTAINMENT};
use crate::cognition::Cognizer;
use crate::features::{extract, Descriptor, FeatureConfig, FeatureVector};
use crate::image::{ColorImage, QuarterTurn};
use crate::recognition::pyramid::{ChannelPyramid, PyramidConfig, CELL, DEFAULT_SCALES_PER_OCTAVE};
use crate::sampling::{resize, SamplingConfig, SamplingMode};
use crate::{Rect, Result};
use coarse::{cheap_candidates, CoarseTables, Prototypes, CANDIDATE_IOU, KEEP_PER_CANDIDATE, MAX_GRID};
use rayon::prelude::*;
use refine::refine;
pub use refine::{place, PlaceConfig, Placed, DEFAULT_PLACE_ROUNDS};
use serde::{Deserialize, Serialize};

/// The smallest window side a scan looks at, in pixels (as the smallest crop `learn` takes).
pub const MIN_WINDOW: usize = 8;
/// A candidate is refined only from this possibility up: below it the window is not the entity.
const REFINE_FROM_P: f64 = 0.2;
/// Of two windows one inside the other, the larger wins unless it is this much less possible
/// (see [`is_whole_of`]): a part of a self-similar entity (a board shifted by a square) is
/// about as possible as the whole.
const PART_TOLERANCE: f64 = 0.05;
/// A pyramid scan hands this many times [`ScanConfig::candidates`] windows per entity to the
/// full descriptor: every instance in a frame needs its own.
const PYRAMID_CANDIDATES: usize = 3;

/// How a scan looks for an entity ([`SamplingMode::Scan`] and [`SamplingMode::Pyramid`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScanConfig {
    /// The smallest window, in percent of a taught size.
    pub min_scale_pct: u32,
    /// The largest window, in percent of a taught size.
    pub max_scale_pct: u32,
    /// Window sizes per doubling of a window scan (geometric steps of 2^(1/n)).
    pub scales_per_octave: u32,
    /// A window scan's windows step by 1/`stride_div` of their shorter side.
    pub stride_div: u32,
    /// Windows per entity that the cheap stage hands to the full descriptor.
    pub candidates: usize,
    /// Of those, how many are refined locally (position, size, aspect) per label, in a window
    /// scan.
    pub refined: usize,
    /// Rounds of the local refinement.
    pub refine_rounds: usize,
    /// Also look for the entity turned by a quarter or a half (a board held sideways).
    pub quarter_turns: bool,
    /// Scales per octave of the pyramid ([`SamplingMode::Pyramid`]).
    #[serde(default = "default_pyramid_scales")]
    pub pyramid_scales: u32,
    /// Boxes per label refined and reported at most, in a pyramid scan: every instance in a
    /// frame up to this many.
    #[serde(default = "default_instances")]
    pub instances: usize,
}

fn default_pyramid_scales() -> u32 {
    DEFAULT_SCALES_PER_OCTAVE as u32
}

fn default_instances() -> usize {
    DEFAULT_SCAN.instances
}

/// 0.5x to 2x a taught size.
pub const DEFAULT_SCAN: ScanConfig = ScanConfig {
    min_scale_pct: 50,
    max_scale_pct: 200,
    scales_per_octave: 3,
    stride_div: 5,
    candidates: 16,
    refined: 4,
    refine_rounds: 4,
    quarter_turns: true,
    pyramid_scales: DEFAULT_SCALES_PER_OCTAVE as u32,
    instances: 16,
};

impl Default for ScanConfig {
    fn default() -> Self {
        DEFAULT_SCAN
    }
}

/// The smallest scale of a tracked entity's scan, in percent of its last size: between two
/// frames an entity does not shrink by more.
pub const DEFAULT_NEAR_MIN_PCT: u32 = 80;
/// The largest, in percent of its last size.
pub const DEFAULT_NEAR_MAX_PCT: u32 = 125;
/// Scales on each side of the last size (geometric steps to each end).
pub const DEFAULT_NEAR_STEPS: u32 = 2;
/// The smallest step of a tracked entity's windows, in pixels: a window of a few pixels would
/// step by one, and the refinement moves the best candidate by less anyway.
pub const DEFAULT_NEAR_MIN_STEP: usize = 2;
/// Windows the cheap stage hands to the full descriptor in a tracked entity's region: one
/// entity is looked for there, and its last box is scored beside them.
pub const DEFAULT_NEAR_CANDIDATES: usize = 6;
/// Of those, how many are refined.
pub const DEFAULT_NEAR_REFINED: usize = 1;

/// How a tracked entity's region is scanned: at scales around its last size rather than the
/// 0.5x-2x of the taught sizes that a scan for an unknown entity needs, and with fewer windows
/// handed on, since one entity is looked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NearScan {
    /// The smallest scale, in percent of the last size.
    pub min_pct: u32,
    /// The largest scale, in percent of the last size.
    pub max_pct: u32,
    /// Scales on each side of the last size, the ends included.
    pub steps: u32,
    /// The windows step by at least this many pixels.
    pub min_step: usize,
    /// Windows per entity that the cheap stage hands to the full descriptor
    /// ([`ScanConfig::candidates`] of a tracked region).
    pub candidates: usize,
    /// Of those, how many are refined ([`ScanConfig::refined`] of a tracked region).
    pub refined: usize,
}

impl Default for NearScan {
    fn default() -> Self {
        Self {
            min_pct: DEFAULT_NEAR_MIN_PCT,
            max_pct: DEFAULT_NEAR_MAX_PCT,
            steps: DEFAULT_NEAR_STEPS,
            min_step: DEFAULT_NEAR_MIN_STEP,
            candidates: DEFAULT_NEAR_CANDIDATES,
            refined: DEFAULT_NEAR_REFINED,
        }
    }
}

impl NearScan {
    /// The scales, smallest first: 1, and `steps` geometric steps to each end.
    pub fn scales(&self) -> Vec<f64> {
        let n = self.steps.max(1);
        let side = |pct: u32| (0..=n).map(move |k| (f64::from(pct) / 100.0).powf(f64::from(k) / f64::from(n)));
        let mut out: Vec<f64> = side(self.min_pct).skip(1).collect();
        out.reverse();
        out.extend(side(self.max_pct));
        out
    }
}

/// Where a tracked entity is looked for: near its last box's size, as [`NearScan`] says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Near {
    pub size: crate::Extent,
    pub scan: NearScan,
}

impl Near {
    /// `scan` with the candidates and refined boxes of a tracked region.
    fn narrowed(&self, scan: &ScanConfig) -> ScanConfig {
        ScanConfig {
            candidates: self.scan.candidates,
            refined: self.scan.refined,
            ..*scan
        }
    }
}

impl ScanConfig {
    /// The window scales of a window scan, smallest first.
    pub fn scales(&self) -> Vec<f64> {
        let (lo, hi) = (
            f64::from(self.min_scale_pct) / 100.0,
            f64::from(self.max_scale_pct) / 100.0,
        );
        let step = 2f64.powf(1.0 / f64::from(self.scales_per_octave.max(1)));
        let mut out = Vec::new();
        let mut s = lo;
        while s <= hi * (1.0 + 1e-9) && lo > 0.0 {
            out.push(s);
            s *= step;
        }
        out
    }
}

/// One window of a scan: where, and which turn brings it upright.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub rect: Rect,
    pub turn: QuarterTurn,
}

/// Stage 2's output: the windows the full descriptor looks at, for one feature configuration.
#[derive(Debug, Clone, Default)]
pub struct Candidates {
    pub windows: Vec<Window>,
}

/// Stage 3's output: the candidates above [`REFINE_FROM_P`], most possible first, with the
/// cognizer (of the group) that recognised each.
#[derive(Debug, Clone, Default)]
pub struct ScoredBoxes {
    pub boxes: Vec<Scored>,
}

/// Stage 4's output: the refined boxes.
#[derive(Debug, Clone, Default)]
pub struct RefinedBoxes {
    pub boxes: Vec<Scored>,
}

/// A window recognised with the full descriptor: the best cognizer and its exponent of Eq. 18.
#[derive(Debug, Clone, Copy)]
pub struct Scored {
    pub window: Window,
    pub cognizer: usize,
    pub exponent: f64,
}

impl Scored {
    /// How the window ranks against the others: its possibility, a turned one's less
    /// [`super::TURN_MARGIN`].
    fn ranking(&self) -> f64 {
        super::ranking_possibility(self.exponent.exp(), self.window.turn)
    }
}

/// The full descriptor of a window, turned upright.
fn window_features(img: &ColorImage, window: Window, fc: &FeatureConfig) -> Result<FeatureVector> {
    // Resized first, then turned: the same pixels as turning the crop when U = V, and cheaper.
    match fc.size {
        Some(size) => extract(&resize(img, window.rect, size)?.turned(window.turn), fc),
        None => extract(&img.crop(window.rect)?.turned(window.turn), fc),
    }
}

/// The full descriptor of a window, turned upright, recognised by every cognizer of the group.
fn score(img: &ColorImage, window: Window, fc: &FeatureConfig, recognizer: &Recognizer) -> Result<Option<Scored>> {
    let f = window_features(img, window, fc)?;
    Ok(recognizer.best_exponent(&f)?.map(|(cognizer, exponent)| Scored {
        window,
        cognizer,
        exponent,
    }))
}

/// Whether `whole` (possibility `p_whole`) is the whole of which `part` is a part: larger, holding
/// more than [`DEFAULT_CONTAINMENT`] of it, and less possible by at most [`PART_TOLERANCE`]. A
/// part of an entity, or a periodic one shifted by a period, resembles the whole about as much
/// as the whole does, and the whole explains more of the image.
fn is_whole_of(whole: Rect, p_whole: f64, part: Rect, p_part: f64) -> bool {
    whole.area() > part.area() && containment(&whole, &part) > DEFAULT_CONTAINMENT && p_whole >= p_part - PART_TOLERANCE
}

/// The windows of `candidates` nearest first, of which a window is dropped when a nearer one of
/// its entity overlaps it by more than [`CANDIDATE_IOU`]: `per_entity` at most per entity.
fn distinct<T: Copy>(
    mut ranked: Vec<(usize, Window, T)>,
    per_entity: usize,
    nearer: impl Fn(&T, &T) -> std::cmp::Ordering,
) -> Vec<Window> {
    ranked.sort_by(|a, b| nearer(&a.2, &b.2));
    let mut out: Vec<(usize, Window)> = Vec::new();
    for (c, w, _) in ranked {
        if out.iter().filter(|(k, _)| *k == c).count() >= per_entity {
            continue;
        }
        if !out.iter().any(|(k, x)| *k == c && x.rect.iou(&w.rect) > CANDIDATE_IOU) {
            out.push((c, w));
        }
    }
    out.into_iter().map(|(_, w)| w).collect()
}

impl Candidates {
    /// Stage 2 on the shared pyramid: each entity's best windows ([`cells::cell_candidates`]).
    pub fn from_pyramid(pyramid: &ChannelPyramid, group: &[&Cognizer], grid: usize, scan: &ScanConfig) -> Self {
        let per_entity = scan.candidates * PYRAMID_CANDIDATES;
        let found = cells::cell_candidates(pyramid, group, grid, scan, per_entity * KEEP_PER_CANDIDATE);
        let ranked = found.into_iter().map(|c| (c.cognizer, c.window, c.distance)).collect();
        Self {
            windows: distinct(ranked, per_entity, |a: &f32, b: &f32| a.total_cmp(b)),
        }
    }

    /// Stage 2 on summed-area tables: each entity on its own, at each of its sizes.
    fn from_tables(
        tables: &CoarseTables,
        group: &[&Cognizer],
        grid: usize,
        turns: &[QuarterTurn],
        scan: &ScanConfig,
        near: Option<&Near>,
    ) -> Self {
        Self {
            windows: group
                .iter()
                .filter_map(|c| Prototypes::new(c, grid, tables.is_colour(), turns).map(|p| (c, p)))
                .flat_map(|(c, p)| cheap_candidates(tables, &p, &c.extents, near, turns, scan))
                .collect(),
        }
    }

    /// Adds each of `seeds` that fits the image, upright and half turned.
    fn with_seeds(mut self, seeds: &[Rect], img: &ColorImage, turns: &[QuarterTurn]) -> Self {
        let fits = |r: &Rect| r.fits(img.width(), img.height()) && r.w.min(r.h) >= MIN_WINDOW;
        for &rect in seeds.iter().filter(|r| fits(r)) {
            for &turn in turns.iter().filter(|t| !t.transposes()) {
                self.windows.push(Window { rect, turn });
            }
        }
        self
    }

    /// Stage 3: every candidate recognised with the full descriptor; those above
    /// [`REFINE_FROM_P`], most possible first.
    pub fn score(&self, img: &ColorImage, fc: &FeatureConfig, recognizer: &Recognizer) -> Result<ScoredBoxes> {
        let mut boxes: Vec<Scored> = self
            .windows
            .par_iter()
            .map(|&w| score(img, w, fc, recognizer))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .filter(|s| s.exponent.exp() > REFINE_FROM_P)
            .collect();
        boxes.sort_by(|a, b| b.ranking().total_cmp(&a.ranking()));
        Ok(ScoredBoxes { boxes })
    }
}

impl ScoredBoxes {
    /// The boxes to refine: per cognizer at most `per_label`, none holding much of a better one,
    /// and a larger box holding one, nearly as possible, in its place ([`is_whole_of`]).
    pub fn starts(self, per_label: usize) -> Self {
        let mut starts: Vec<Scored> = Vec::new();
        for s in self.boxes {
            if let Some(i) = starts.iter().position(|x| {
                x.cognizer == s.cognizer
                    && is_whole_of(s.window.rect, s.exponent.exp(), x.window.rect, x.exponent.exp())
            }) {
                starts[i] = s;
                continue;
            }
            let count = starts.iter().filter(|x| x.cognizer == s.cognizer).count();
            let dup = starts
                .iter()
                .any(|x| x.cognizer == s.cognizer && containment(&x.window.rect, &s.window.rect) > DEFAULT_CONTAINMENT);
            if count < per_label && !dup {
                starts.push(s);
            }
        }
        Self { boxes: starts }
    }

    /// Stage 4: each box climbs on its cognizer's possibility for `rounds` rounds.
    pub fn refine(
        &self,
        img: &ColorImage,
        fc: &FeatureConfig,
        recognizer: &Recognizer,
        rounds: usize,
    ) -> Result<RefinedBoxes> {
        Ok(RefinedBoxes {
            boxes: self
                .boxes
                .par_iter()
                .map(|&s| refine(img, s, fc, recognizer, rounds))
                .collect::<Result<Vec<_>>>()?,
        })
    }
}

impl RefinedBoxes {
    /// Stage 5's input: the boxes above `p_min` as detections of `group`'s labels.
    pub fn detections(&self, group: &[&Cognizer], p_min: f64) -> Vec<Detection> {
        self.boxes
            .iter()
            .filter_map(|s| {
                let p = s.exponent.exp();
                (p > p_min && group[s.cognizer].label != crate::cognition::BACKGROUND_LABEL).then(|| Detection {
                    label: group[s.cognizer].label.clone(),
                    possibility: Possibility(p),
                    rect: s.window.rect,
                    sample: None,
                    turn: s.window.turn,
                })
            })
            .collect()
    }
}

/// The pyramid's scale range for `cognizers`' taught sizes under `scan`: a window of at least
/// `grid` cells of [`CELL`] pixels on a side spans a taught side times the scan's range.
fn pyramid_config(cognizers: &[&Cognizer], grid: usize, scan: &ScanConfig) -> PyramidConfig {
    let sides = cognizers.iter().flat_map(|c| &c.extents).flat_map(|e| [e.w, e.h]);
    let (small, large) = sides.fold((usize::MAX, 0), |(s, l), x| (s.min(x), l.max(x)));
    let window = (grid * CELL) as f64;
    let (lo, hi) = (
        f64::from(scan.min_scale_pct) / 100.0,
        f64::from(scan.max_scale_pct) / 100.0,
    );
    PyramidConfig {
        scales_per_octave: scan.pyramid_scales.max(1) as usize,
        approximate: true,
        max_scale: (window * cells::MAX_SIDE as f64 / (small.max(1) as f64 * lo)).min(1.0),
        min_scale: window / (large.max(1) as f64 * hi) * (1.0 - 1e-6),
    }
}

/// Scene recognition by scanning (see the module documentation) as `sampling.mode` says (a
/// pyramid scan, or a window scan otherwise); the detections sorted by decreasing P. An image
/// smaller than every taught size gives no detection. Each of `seeds` (a box where the entity
/// is expected: a track's last one) is scored and refined beside the cheap stage's windows,
/// upright and half turned (the turns that keep its aspect). With `near` (a tracked entity), a
/// window scan looks at the windows near its last size only (a pyramid scan ignores it).
pub fn detect_scan(
    img: &ColorImage,
    cognizers: &[Cognizer],
    sampling: &SamplingConfig,
    config: &RecognitionConfig,
    seeds: &[Rect],
    near: Option<&Near>,
) -> Result<Vec<Detection>> {
    let pyramid_scan = sampling.mode == SamplingMode::Pyramid;
    let narrowed = near.filter(|_| !pyramid_scan).map(|n| n.narrowed(&sampling.scan));
    let scan = narrowed.as_ref().unwrap_or(&sampling.scan);
    let suppression = Suppression::scan(config);
    let (scanned, rest): (Vec<&Cognizer>, Vec<&Cognizer>) = cognizers
        .iter()
        .partition(|c| !c.extents.is_empty() && matches!(c.features.descriptor, Descriptor::Layout { .. }));
    let mut found = Vec::new();
    if !rest.is_empty() {
        let rest: Vec<Cognizer> = rest.into_iter().cloned().collect();
        found.extend(super::detect_top_down(img, &rest, sampling, config)?);
    }
    if scanned.is_empty() {
        // The top-down samples' boxes, parts of one another suppressed as a scan's are.
        let parts = Suppression {
            containment: DEFAULT_CONTAINMENT,
            ..suppression
        };
        return Ok(parts.apply(found));
    }
    let turns: Vec<QuarterTurn> = if scan.quarter_turns {
        QuarterTurn::ALL.to_vec()
    } else {
        vec![QuarterTurn::None]
    };
    let mut configs: Vec<FeatureConfig> = Vec::new();
    for c in &scanned {
        if !configs.contains(&c.features) {
            configs.push(c.features);
        }
    }
    // Stage 1, once for every entity: the pyramid (made for the first group that needs it, for
    // every taught size), or the tables.
    let mut pyramid: Option<ChannelPyramid> = None;
    let mut tables: Option<CoarseTables> = None;
    for fc in configs {
        let Descriptor::Layout { grid, .. } = fc.descriptor else {
            continue;
        };
        let group: Vec<&Cognizer> = scanned.iter().filter(|c| c.features == fc).copied().collect();
        if grid > MAX_GRID {
            let owned: Vec<Cognizer> = group.iter().map(|c| (*c).clone()).collect();
            found.extend(super::detect_top_down(img, &owned, sampling, config)?);
            continue;
        }
        let owned: Vec<Cognizer> = group.iter().map(|c| (*c).clone()).collect();
        let recognizer = Recognizer::new(&owned, config)?;
        let candidates = if pyramid_scan {
            if pyramid.is_none() {
                pyramid = Some(ChannelPyramid::new(img, &pyramid_config(&scanned, grid, scan))?);
            }
            let Some(p) = pyramid.as_ref() else { continue };
            Candidates::from_pyramid(p, &group, grid, scan)
        } else {
            let t = tables.get_or_insert_with(|| CoarseTables::new(img));
            Candidates::from_tables(t, &group, grid, &turns, scan, near)
        };
        let per_label = if pyramid_scan { scan.instances } else { scan.refined };
        let refined = candidates
            .with_seeds(seeds, img, &turns)
            .score(img, &fc, &recognizer)?
            .starts(per_label)
            .refine(img, &fc, &recognizer, scan.refine_rounds)?;
        found.extend(refined.detections(&group, config.p_min));
    }
    let all = found.clone();
    found.retain(|d| {
        !all.iter()
            .any(|e| e.label == d.label && is_whole_of(e.rect, e.possibility.0, d.rect, d.possibility.0))
    });
    Ok(suppression.apply(found))
}
