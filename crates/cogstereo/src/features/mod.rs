//! Hybrid feature extraction: time-domain ([`spatial`], Eq. 2-11) and frequency-domain
//! ([`frequency`], Eq. 12-14) statistics of an image sample.
//!
//! A feature vector is, in this order (the core pipeline issue fixes it):
//! - F1..F24: `[R0, G0, B0, R1, G1, B1] x [mean, std, sigma_u, sigma_v]`;
//! - F25..F48: `[|A_R|, |A_G|, |A_B|, |B_R|, |B_G|, |B_B|] x [mean, std, sigma_wu, sigma_wv]`.

pub mod frequency;
pub mod integral;
pub mod layout;
pub mod spatial;
pub mod stats;

use crate::image::ColorImage;
use crate::sampling::{resize, resize_each, SampleSize};
use crate::{Error, Rect, Result};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Statistics per matrix: `[mean, std, sigma_u, sigma_v]` (Eq. 11).
pub const STATS_PER_MATRIX: usize = 4;
/// Matrices per domain: three channels, two kinds each.
pub const MATRICES_PER_DOMAIN: usize = 6;
/// Values per domain (24).
pub const DOMAIN_LEN: usize = STATS_PER_MATRIX * MATRICES_PER_DOMAIN;

/// Which feature space a vector lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Domain {
    /// F1..F24 (section 6).
    Time,
    /// F25..F48 (section 7).
    Frequency,
    /// Time then frequency, 48 values.
    #[default]
    Hybrid,
}

impl Domain {
    pub const ALL: [Domain; 3] = [Domain::Time, Domain::Frequency, Domain::Hybrid];

    /// Length of a vector of this domain.
    pub const fn len(self) -> usize {
        match self {
            Domain::Time | Domain::Frequency => DOMAIN_LEN,
            Domain::Hybrid => 2 * DOMAIN_LEN,
        }
    }

    /// Never: every domain has values.
    pub const fn is_empty(self) -> bool {
        false
    }

    pub const fn has_time(self) -> bool {
        matches!(self, Domain::Time | Domain::Hybrid)
    }

    pub const fn has_frequency(self) -> bool {
        matches!(self, Domain::Frequency | Domain::Hybrid)
    }

    pub const fn name(self) -> &'static str {
        match self {
            Domain::Time => "time",
            Domain::Frequency => "frequency",
            Domain::Hybrid => "hybrid",
        }
    }
}

display_and_parse_by_name!(Domain, name, Domain::ALL, |s| format!(
    "unknown domain '{s}': expected time, frequency or hybrid"
));

/// The standard sample size the paper leaves open (note 6). 32 x 32 measured as good as 16 and
/// better than 64 in the prototype.
pub const DEFAULT_SAMPLE_SIZE: SampleSize = SampleSize { u: 32, v: 32 };

/// What is computed from the (resized) sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum Descriptor {
    /// The paper's statistics of the whole sample (Eq. 7-14): 24 or 48 values by domain.
    #[default]
    Statistics,
    /// The paper's time-domain statistics on a `grid` x `grid` sub-grid of the sample, normalised
    /// per sample ([`layout`]), with each cell's gradient structure tensor, or with
    /// `orientations` > 0 its histogram of gradient orientations
    /// ([`layout::orientation_histograms`]) and the sample's texture statistics (one per
    /// channel: gradient over contrast); with a frequency domain, followed
    /// by the whole sample's frequency statistics, log-compressed.
    Layout {
        grid: usize,
        /// Orientation bins per cell (0: none; absent in knowledge bases written before them).
        #[serde(default, skip_serializing_if = "is_zero")]
        orientations: usize,
    },
}

/// Whether `n` is 0 (a field left out of the JSON then).
fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// How a feature vector is computed from a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FeatureConfig {
    pub domain: Domain,
    /// The standard U x V every sample is resized to before features are taken (section 5);
    /// `None` takes the features at the sample's own size.
    pub size: Option<SampleSize>,
    /// Absent in knowledge bases written before descriptors existed: those are `Statistics`.
    #[serde(default)]
    pub descriptor: Descriptor,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            domain: Domain::Hybrid,
            size: Some(DEFAULT_SAMPLE_SIZE),
            descriptor: Descriptor::Statistics,
        }
    }
}

impl FeatureConfig {
    /// Length of the vectors this configuration makes.
    pub const fn len(&self) -> usize {
        match self.descriptor {
            Descriptor::Statistics => self.domain.len(),
            Descriptor::Layout { grid, orientations } => {
                layout::descriptor_len(grid, orientations) + if self.domain.has_frequency() { DOMAIN_LEN } else { 0 }
            }
        }
    }
}

impl FeatureConfig {
    /// Whether the vectors would have no values (a layout of grid 0 without frequencies).
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl fmt::Display for FeatureConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.descriptor {
            Descriptor::Statistics => write!(f, "{} statistics", self.domain)?,
            Descriptor::Layout { grid, orientations: 0 } => write!(f, "{} layout {grid}x{grid}", self.domain)?,
            Descriptor::Layout { grid, orientations } => write!(
                f,
                "{} layout {grid}x{grid} with {orientations} orientations",
                self.domain
            )?,
        }
        match self.size {
            Some(s) => write!(f, " at {}x{}", s.u, s.v),
            None => write!(f, " at native size"),
        }
    }
}

/// A feature vector F_j. Every value is finite (checked on construction from outside data).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(transparent)]
pub struct FeatureVector(pub Vec<f64>);

impl FeatureVector {
    /// Wraps values, rejecting NaN and infinities.
    pub fn new(values: Vec<f64>) -> Result<Self> {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteFeature { index });
        }
        Ok(Self(values))
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.0
    }

    /// Squared Euclidean distance, the quadratic form of Eq. 17 and 18 (see [`squared_distance`]).
    pub fn distance_sq(&self, other: &FeatureVector) -> f64 {
        squared_distance(&self.0, &other.0)
    }

    /// Cosine similarity, Eq. 20. Zero vectors give 0.
    pub fn cosine(&self, other: &FeatureVector) -> f64 {
        cosine(&self.0, &other.0)
    }

    /// Errors unless the length is `expected`.
    pub fn check_len(&self, expected: usize) -> Result<()> {
        if self.len() != expected {
            return Err(Error::FeatureLength {
                expected,
                found: self.len(),
            });
        }
        Ok(())
    }
}

/// Partial sums of [`squared_distance_within`]: four f64 lanes, one AVX2 register.
const DISTANCE_LANES: usize = 4;
/// Values summed between two checks of the limit in [`squared_distance_within`].
const DISTANCE_CHECK_EVERY: usize = 16;

/// Squared Euclidean distance of two slices (over the shorter length), the quadratic form of
/// Eq. 17 and 18. Every caller (learning, conflicts, recognition) sums in this one order.
pub fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    squared_distance_within(a, b, f64::INFINITY).unwrap_or(f64::INFINITY)
}

/// [`squared_distance`], or `None` as soon as a partial sum exceeds `limit`. The terms are
/// non-negative, so the partial sums only grow: `None` means the whole sum exceeds `limit` too,
/// and a returned value is the very sum [`squared_distance`] gives. Recognition uses it to stop
/// on a node whose possibility is already below p_min after a few values.
#[inline]
pub fn squared_distance_within(a: &[f64], b: &[f64], limit: f64) -> Option<f64> {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; DISTANCE_LANES];
    let total = |acc: &[f64; DISTANCE_LANES]| (acc[0] + acc[1]) + (acc[2] + acc[3]);
    let mut ac = a.chunks_exact(DISTANCE_CHECK_EVERY);
    let mut bc = b.chunks_exact(DISTANCE_CHECK_EVERY);
    for (ablock, bblock) in ac.by_ref().zip(bc.by_ref()) {
        accumulate_lanes(&mut acc, ablock, bblock);
        if total(&acc) > limit {
            return None;
        }
    }
    let (ar, br) = (ac.remainder(), bc.remainder());
    let whole = ar.len() / DISTANCE_LANES * DISTANCE_LANES;
    accumulate_lanes(&mut acc, &ar[..whole], &br[..whole]);
    let tail: f64 = ar[whole..]
        .iter()
        .zip(&br[whole..])
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    let d2 = total(&acc) + tail;
    (d2 <= limit).then_some(d2)
}

/// Adds `(x - y)^2` of each group of [`DISTANCE_LANES`] values into the lanes.
#[inline(always)]
fn accumulate_lanes(acc: &mut [f64; DISTANCE_LANES], a: &[f64], b: &[f64]) {
    for (x, y) in a.chunks_exact(DISTANCE_LANES).zip(b.chunks_exact(DISTANCE_LANES)) {
        for l in 0..DISTANCE_LANES {
            let d = x[l] - y[l];
            acc[l] += d * d;
        }
    }
}

/// Cosine similarity of two slices (Eq. 20); 0 when either is the zero vector.
pub fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa <= 0.0 || bb <= 0.0 {
        0.0
    } else {
        ab / (aa.sqrt() * bb.sqrt())
    }
}

/// Features of a whole image (taken as one sample), resized first when the config asks.
pub fn extract(img: &ColorImage, config: &FeatureConfig) -> Result<FeatureVector> {
    match config.size {
        Some(size) if size.u != img.width() || size.v != img.height() => {
            describe(&resize(img, img.rect(), size)?, config)
        }
        _ => describe(img, config),
    }
}

/// Features of the sample `rect` of `img`: cropped, resized to the standard size, then extracted.
pub fn extract_sample(img: &ColorImage, rect: Rect, config: &FeatureConfig) -> Result<FeatureVector> {
    rect.check_inside(img.width(), img.height())?;
    match config.size {
        Some(size) => describe(&resize(img, rect, size)?, config),
        None => describe(&img.crop(rect)?, config),
    }
}

/// [`extract_sample`] of every rectangle of `rects`, each vector handed to `f` with its index; the
/// results in the order of `rects`. The resizes share their row passes ([`resize_each`]): what
/// scene recognition does for every top-down sample. Runs in parallel (rayon).
pub fn extract_each<R: Send>(
    img: &ColorImage,
    rects: &[Rect],
    config: &FeatureConfig,
    f: impl Fn(usize, FeatureVector) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    match config.size {
        Some(size) => resize_each(img, rects, size, |i, sample| f(i, describe(&sample, config)?)),
        None => {
            use rayon::prelude::*;
            (0..rects.len())
                .into_par_iter()
                .map(|i| f(i, extract_sample(img, rects[i], config)?))
                .collect()
        }
    }
}

/// The configured descriptor of an already resized sample.
fn describe(sample: &ColorImage, config: &FeatureConfig) -> Result<FeatureVector> {
    match config.descriptor {
        Descriptor::Statistics => extract_native(sample, config.domain),
        Descriptor::Layout { grid, orientations } => {
            let mut v = layout::layout_features(sample, grid, orientations)?;
            if config.domain.has_frequency() {
                // DFT magnitudes span 1 to 1e5: a log keeps one of them from dominating.
                v.extend(frequency::frequency_features(sample).iter().map(|x| x.max(0.0).ln_1p()));
            }
            FeatureVector::new(v)
        }
    }
}

/// Features of `img` at its own size: filters and DFT on the sample itself.
pub fn extract_native(img: &ColorImage, domain: Domain) -> Result<FeatureVector> {
    let mut out = Vec::with_capacity(domain.len());
    if domain.has_time() {
        out.extend_from_slice(&spatial::time_features(img));
    }
    if domain.has_frequency() {
        out.extend_from_slice(&frequency::frequency_features(img));
    }
    FeatureVector::new(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn a_distance_within_a_limit_is_the_distance_or_exceeds_it(
            pairs in proptest::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 0..80),
            limit in 0.0f64..50_000.0,
        ) {
            let (a, b): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
            let full = squared_distance(&a, &b);
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
            prop_assert!((full - plain).abs() <= 1e-12 * plain.max(1.0));
            match squared_distance_within(&a, &b, limit) {
                Some(d2) => prop_assert_eq!(d2, full),
                None => prop_assert!(full > limit),
            }
        }
    }
}
