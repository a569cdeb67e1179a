//! Forward and inverse template matching along the epipolar line (section 10, Eq. 20-21).
//!
//! For a rectified pair the epipolar line of a left window is the same rows of the right image
//! (note 9); a window at disparity d sits at `x - d`. Candidate features are taken on the fly with
//! the summed-area tables of [`crate::features::integral`] (time domain, native resolution) and, for
//! the frequency domain, by resizing each candidate to a standard size before the DFT.

mod ablation;
mod ambiguity;
pub mod epipolar;
pub mod explain;
mod inverse;
pub mod range;
pub mod rig;
mod scan_image;
mod texture;
mod voting;
pub mod zncc;

pub use ablation::{Ablation, Ablations};

use scan_image::PairTables;
pub use scan_image::{MemoryBudget, ScanImage, ScanTables, TableConfig, DEFAULT_SHARE_AFTER, DEFAULT_TABLE_BUDGET};

use crate::features::Domain;
use crate::geometry::StereoRig;
use crate::image::{ColorImage, CHANNELS};
use crate::recognition::Possibility;
use crate::sampling::SampleSize;
use crate::{Error, Point3, Rect, Result};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::OnceLock;
use voting::VotingConfig;
use zncc::Correlation;

/// The paper's sigma0 of Eq. 21. On a cosine distance in [0, 2] it makes every P >= 0.98 (note 1).
pub const PAPER_SIGMA0: f64 = 10.0;
/// A match is accepted when its possibility reaches this (section 10, step 9).
pub const DEFAULT_ACCEPT: f64 = 0.5;
/// Disparity range when neither the calibration nor the caller gives one.
pub const DEFAULT_MAX_DISPARITY: usize = 64;
/// Inverse matching splits each candidate into this many sub-samples per side (2 x 2).
pub const DEFAULT_INVERSE_GRID: usize = 2;
/// Frequency-domain features of scanned windows are taken at this size, the paper's standard
/// sample size.
const FREQUENCY_SIZE: SampleSize = SampleSize { u: 32, v: 32 };
/// Self-determined sigma0 from a scan: the median candidate sits this many sigma0 away, so that it
/// gets P = exp(-AUTO_SIGMAS^2 / 2) ~ 0.01 while a clear winner gets P near 1.
pub const AUTO_SIGMAS: f64 = 3.0;
/// Scores this close count as tied.
const TIE_EPS: f64 = 1e-9;
/// Forward and inverse "agree" when their disparities differ by at most this (px).
pub const AGREE_PX: f64 = 1.0;

/// `true`, for serde defaults.
pub(crate) const fn yes() -> bool {
    true
}

/// Which matching process to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MatchMethod {
    /// Section 10, steps 1-9: scan, cosine distance, best candidate, Eq. 21.
    Forward,
    /// Section 10, inverse steps 1-9: sub-samples of each candidate matched inside the left sample.
    Inverse,
    /// Forward and inverse side by side; the better-supported decision wins.
    Combined,
    /// Baseline: grey-level ZNCC (OpenCV `TM_CCOEFF_NORMED`).
    Zncc,
    /// Every pixel's sub-sample votes for its own disparity (six-channel ZNCC, left-right
    /// checked, sub-pixel); the window takes the median, or its own ZNCC peak where the votes
    /// are a minority or see only sensor noise.
    Voting,
}

impl MatchMethod {
    pub const ALL: [MatchMethod; 5] = [
        MatchMethod::Forward,
        MatchMethod::Inverse,
        MatchMethod::Combined,
        MatchMethod::Zncc,
        MatchMethod::Voting,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            MatchMethod::Forward => "forward",
            MatchMethod::Inverse => "inverse",
            MatchMethod::Combined => "combined",
            MatchMethod::Zncc => "zncc",
            MatchMethod::Voting => "voting",
        }
    }
}

display_and_parse_by_name!(MatchMethod, name, MatchMethod::ALL, |s| format!(
    "unknown matching method '{s}': expected forward, inverse, combined, zncc or voting"
));

/// sigma0 of Eq. 21.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sigma0 {
    /// A fixed value; the paper's is [`PAPER_SIGMA0`].
    Fixed(f64),
    /// Self-determined (note 1): from the entity's training session when the caller passes one
    /// (the node's cosine spread), else from the scan itself (see [`AUTO_SIGMAS`]).
    Auto,
}

/// Parameters of the matching stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MatchConfig {
    /// Which matching process runs: the paper's (forward, inverse, combined), the ZNCC baseline
    /// or voting (the default preset's).
    pub method: MatchMethod,
    /// Feature space of the cosine distance (Eq. 20) of forward and inverse matching.
    pub domain: Domain,
    /// Largest disparity scanned; `None`: from `min_depth`, the calibration's ndisp or the
    /// rig's geometry ([`range::max_disparity`]).
    pub max_disparity: Option<usize>,
    /// Nearest depth scanned, in metres; `None`: the calibration's ndisp, else
    /// [`range::DEFAULT_MIN_DEPTH_M`].
    #[serde(default)]
    pub min_depth: Option<f64>,
    /// Flag a best disparity at the far end of the range and refuse to accept it
    /// ([`range::at_far_edge`]); off in the paper preset, which accepts on the possibility alone.
    #[serde(default = "yes")]
    pub reject_range_edge: bool,
    /// sigma0 of Eq. 21 for forward and inverse matching: fixed (the paper's 10) or from the data.
    pub sigma0: Sigma0,
    /// A match is accepted when its possibility reaches this (section 10, step 9).
    pub accept: f64,
    /// Inverse matching: each candidate is split into this many sub-samples per side.
    pub inverse_grid: usize,
    /// Inverse matching: step in pixels when sliding a sub-sample over the left sample (larger
    /// is faster and coarser).
    pub inverse_stride: usize,
    /// Forward and inverse matching: what each image's summed-area tables may keep in memory.
    #[serde(default)]
    pub tables: TableConfig,
    /// Voting: steps of the default switched back for measurement (`eval stereo`'s `voting-*`
    /// methods); empty in both presets and never read from a file.
    #[serde(skip)]
    pub ablations: Ablations,
}

impl Default for MatchConfig {
    fn default() -> Self {
        Self {
            method: MatchMethod::Voting,
            domain: Domain::Time,
            max_disparity: None,
            min_depth: None,
            reject_range_edge: true,
            sigma0: Sigma0::Auto,
            accept: DEFAULT_ACCEPT,
            inverse_grid: DEFAULT_INVERSE_GRID,
            inverse_stride: 1,
            tables: TableConfig::default(),
            ablations: Ablations::NONE,
        }
    }
}

/// The result of matching one left window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Match {
    /// The left window.
    pub rect: Rect,
    /// The matched window in the right image.
    pub match_rect: Rect,
    /// x_left - x_right, in pixels.
    pub disparity: f64,
    pub possibility: Possibility,
    pub accepted: bool,
    /// The method that was asked for.
    pub method: MatchMethod,
    /// Combined matching: the process whose decision won.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub winner: Option<MatchMethod>,
    /// Combined matching: whether forward and inverse agree within [`AGREE_PX`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agree: Option<bool>,
    /// The best disparity lies at the far end of the range scanned ([`range::at_far_edge`]):
    /// the true match may lie beyond it, so the match is not accepted.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub at_range_edge: bool,
    /// Voting: the margin of the window's ZNCC peak over the best other peak at least a pattern
    /// period away, over a larger support where the window alone was ambiguous and that support
    /// decided; small on repetitive patterns. `None` where the votes decide alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    /// Voting: the window's colour contrast along the rows over the camera's noise floor, in
    /// noise sigmas; near 0 on a window that holds only sensor noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contrast: Option<f64>,
}

impl Match {
    /// Flags a match whose disparity lies at the far end of the `scanned` range: not accepted.
    fn flag_range_edge(mut self, scanned: usize) -> Self {
        if range::at_far_edge(self.disparity, scanned) {
            self.at_range_edge = true;
            self.accepted = false;
        }
        self
    }
}

/// Eq. 21 with the cosine *distance* d = 1 - cos (note 1).
pub fn match_possibility(distance: f64, sigma0: f64) -> Possibility {
    Possibility((-distance * distance / (2.0 * sigma0 * sigma0)).exp())
}

/// sigma0 from a scan's distances: the median sits [`AUTO_SIGMAS`] sigma0 away.
fn scan_sigma0(distances: &[f64]) -> f64 {
    let mut d: Vec<f64> = distances.to_vec();
    d.sort_by(f64::total_cmp);
    let median = d.get(d.len() / 2).copied().unwrap_or(0.0);
    (median / AUTO_SIGMAS).max(f64::MIN_POSITIVE)
}

/// sigma0 of Eq. 21 for one scan: the fixed value, else the session's scale when known, else
/// the scan's own ([`scan_sigma0`]).
fn resolve_sigma0(sigma0: Sigma0, session: Option<f64>, scan: &[f64]) -> f64 {
    match (sigma0, session) {
        (Sigma0::Fixed(s), _) => s,
        (Sigma0::Auto, Some(s)) if s > 0.0 => s,
        (Sigma0::Auto, _) => scan_sigma0(scan),
    }
}

/// A matcher for one rectified stereo pair: both images prepared once, any number of windows.
pub struct StereoMatcher<'a> {
    left: ScanImage<'a>,
    right: ScanImage<'a>,
    config: MatchConfig,
    /// Voting's settings, from the config's ablations.
    voting: VotingConfig,
    max_disparity: usize,
    /// The left camera's noise sigma per colour channel ([`texture::noise_sigma`]), estimated
    /// on the first voting window; `None` where the image is too small to estimate it.
    noise: OnceLock<Option<[f64; CHANNELS]>>,
}

impl<'a> StereoMatcher<'a> {
    /// Prepares a pair. The range is [`range::max_disparity`]'s (the config's, else from the rig);
    /// an unrectified rig is refused (rectify the pair first: `cogstereo rectify`, or match with
    /// [`rig::RigMatcher`], which does).
    pub fn new(
        left: &'a ColorImage,
        right: &'a ColorImage,
        rig: Option<&StereoRig>,
        config: MatchConfig,
    ) -> Result<Self> {
        let scan = |img: &'a ColorImage| ScanImage::with_config(Cow::Borrowed(img), config.tables);
        Self::from_scans(scan(left), scan(right), rig, config)
    }

    /// [`StereoMatcher::new`] on images the matcher owns (a raw pair rectified on the fly).
    pub fn owned(
        left: ColorImage,
        right: ColorImage,
        rig: Option<&StereoRig>,
        config: MatchConfig,
    ) -> Result<StereoMatcher<'static>> {
        let scan = |img: ColorImage| ScanImage::with_config(Cow::Owned(img), config.tables);
        StereoMatcher::from_scans(scan(left), scan(right), rig, config)
    }

    fn from_scans(
        left: ScanImage<'a>,
        right: ScanImage<'a>,
        rig: Option<&StereoRig>,
        config: MatchConfig,
    ) -> Result<Self> {
        left.image().check_same_size(right.image())?;
        if let Some(r) = rig {
            if !r.is_rectified() {
                return Err(Error::InvalidParameter {
                    name: "calibration",
                    reason: "the rig is not rectified: run `cogstereo rectify` first".into(),
                });
            }
        }
        if config.inverse_grid == 0 || config.inverse_stride == 0 {
            return Err(Error::InvalidParameter {
                name: "inverse matching",
                reason: "grid and stride must be at least 1".into(),
            });
        }
        let (max_disparity, _) = range::max_disparity(&config, rig, left.image().width());
        Ok(Self {
            left,
            right,
            config,
            voting: VotingConfig::ablated(config.ablations),
            max_disparity,
            noise: OnceLock::new(),
        })
    }

    pub fn config(&self) -> &MatchConfig {
        &self.config
    }

    /// Both images, back from the matcher (copied where it borrowed them).
    pub fn into_images(self) -> (ColorImage, ColorImage) {
        (self.left.img.into_owned(), self.right.img.into_owned())
    }

    pub fn max_disparity(&self) -> usize {
        self.max_disparity
    }

    /// The candidate windows of `rect` along its epipolar line: disparities 0..=max that keep the
    /// window inside the right image.
    pub fn candidates(&self, rect: Rect) -> impl Iterator<Item = (usize, Rect)> {
        self.candidates_up_to(rect, self.max_disparity)
    }

    /// [`StereoMatcher::candidates`] with disparities `0..=max_d` only.
    pub fn candidates_up_to(&self, rect: Rect, max_d: usize) -> impl Iterator<Item = (usize, Rect)> {
        (0..=max_d.min(rect.x)).map(move |d| (d, Rect { x: rect.x - d, ..rect }))
    }

    /// Matches one left window with the configured method. `session_sigma0` is the entity's own
    /// scale (a node's cosine spread) when known.
    pub fn match_window(&self, rect: Rect, session_sigma0: Option<f64>) -> Result<Match> {
        self.match_with(self.config.method, rect, session_sigma0)
    }

    /// Matches one left window with `method`.
    /// A best disparity at the far end of the range is flagged and not accepted.
    pub fn match_with(&self, method: MatchMethod, rect: Rect, session_sigma0: Option<f64>) -> Result<Match> {
        self.match_in(method, rect, session_sigma0, self.max_disparity)
    }

    /// Matches one left window with the configured method over disparities `0..=max_d` only (at
    /// most the matcher's range): a tracked entity's narrowed search. A best disparity at the end
    /// of the narrowed range is flagged [`Match::at_range_edge`] as at the full range's end, so
    /// that the caller can search the full range instead. A range that stops short of the true
    /// disparity may also give a wrong match well inside it, even an accepted one: the caller
    /// must check the disparity against what it expects.
    pub fn match_window_up_to(&self, rect: Rect, session_sigma0: Option<f64>, max_d: usize) -> Result<Match> {
        self.match_in(self.config.method, rect, session_sigma0, max_d.min(self.max_disparity))
    }

    fn match_in(&self, method: MatchMethod, rect: Rect, session_sigma0: Option<f64>, max_d: usize) -> Result<Match> {
        rect.check_inside(self.left.img.width(), self.left.img.height())?;
        let m = match method {
            MatchMethod::Forward => self.forward(rect, session_sigma0, max_d, &self.tables(method, rect, max_d)?)?,
            MatchMethod::Inverse => self.inverse(rect, session_sigma0, max_d, &self.tables(method, rect, max_d)?)?,
            MatchMethod::Combined => self.combined(rect, session_sigma0, max_d, &self.tables(method, rect, max_d)?)?,
            MatchMethod::Zncc => self.zncc(rect, max_d),
            MatchMethod::Voting => self.voting(rect, max_d),
        };
        let narrowed = max_d < self.max_disparity;
        Ok(if self.config.reject_range_edge || narrowed {
            m.flag_range_edge(max_d.min(rect.x))
        } else {
            m
        })
    }

    fn sigma0(&self, session: Option<f64>, scan: &[f64]) -> f64 {
        resolve_sigma0(self.config.sigma0, session, scan)
    }

    fn finish(&self, rect: Rect, d: usize, p: Possibility, method: MatchMethod) -> Match {
        Match {
            rect,
            match_rect: Rect { x: rect.x - d, ..rect },
            disparity: d as f64,
            possibility: p,
            accepted: p.0 >= self.config.accept,
            method,
            winner: None,
            agree: None,
            at_range_edge: false,
            margin: None,
            contrast: None,
        }
    }

    /// Forward process (section 10, steps 1-9).
    fn forward(&self, rect: Rect, session_sigma0: Option<f64>, max_d: usize, tables: &PairTables) -> Result<Match> {
        let dists = self.forward_distances(rect, max_d, tables)?;
        let (best_d, best) = argmin(&dists);
        let p = match_possibility(best, self.sigma0(session_sigma0, &dists));
        Ok(self.finish(rect, best_d, p, MatchMethod::Forward))
    }

    /// The forward process's cosine distance 1 - cos(F_j, F_e) of the left window to each
    /// candidate e = 0..=max_d along the epipolar line (Eq. 20-21 take it).
    fn forward_distances(&self, rect: Rect, max_d: usize, tables: &PairTables) -> Result<Vec<f64>> {
        let c = &self.config;
        let fj = self.left.features_from(&tables.left, rect, c.domain, FREQUENCY_SIZE)?;
        let mut dists = Vec::with_capacity(max_d + 1);
        for (_, cand) in self.candidates_up_to(rect, max_d) {
            let fe = self
                .right
                .features_from(&tables.right, cand, c.domain, FREQUENCY_SIZE)?;
            dists.push(1.0 - fj.cosine(&fe));
        }
        Ok(dists)
    }

    /// Inverse process (section 10, inverse steps 1-9): each candidate is split into a g x g grid
    /// of sub-samples; each sub-sample slides over the left sample and keeps its best possibility;
    /// the candidate scores the mean. The best candidate *maximises* the score (note 2).
    fn inverse(&self, rect: Rect, session_sigma0: Option<f64>, max_d: usize, tables: &PairTables) -> Result<Match> {
        Ok(self.inverse_decision(rect, &inverse::scan(self, rect, max_d, tables)?, session_sigma0))
    }

    /// Inverse steps 7-9 on a finished search: Eq. 21 per sub-sample, the candidate's mean, the
    /// best candidate.
    fn inverse_decision(&self, rect: Rect, scan: &inverse::InverseScan, session_sigma0: Option<f64>) -> Match {
        let (best_dists, displacement) = (&scan.best, &scan.displacement);
        let all: Vec<f64> = best_dists.iter().flatten().copied().collect();
        let sigma0 = self.sigma0(session_sigma0, &all);
        let scores: Vec<f64> = best_dists
            .iter()
            .map(|subs| subs.iter().map(|d| match_possibility(*d, sigma0).0).sum::<f64>() / subs.len() as f64)
            .collect();
        // The paper leaves ties open; sub-samples that match in place are the better support.
        let (_, top) = argmax(&scores);
        let best_d = (0..scores.len())
            .filter(|&i| scores[i] >= top - TIE_EPS)
            .min_by(|&a, &b| displacement[a].total_cmp(&displacement[b]))
            .unwrap_or(0);
        let best = scores.get(best_d).copied().unwrap_or(0.0);
        self.finish(rect, best_d, Possibility(best), MatchMethod::Inverse)
    }

    /// Forward and inverse side by side (rayon). Decision rule: the process with the higher
    /// possibility wins (ties go to forward, the cheaper and sharper one); the output says which
    /// won and whether the two agree within [`AGREE_PX`].
    fn combined(&self, rect: Rect, session_sigma0: Option<f64>, max_d: usize, tables: &PairTables) -> Result<Match> {
        let (f, i) = rayon::join(
            || self.forward(rect, session_sigma0, max_d, tables),
            || self.inverse(rect, session_sigma0, max_d, tables),
        );
        let (f, i) = (f?, i?);
        let agree = (f.disparity - i.disparity).abs() <= AGREE_PX;
        let (mut m, winner) = if i.possibility.0 > f.possibility.0 {
            (i, MatchMethod::Inverse)
        } else {
            (f, MatchMethod::Forward)
        };
        m.method = MatchMethod::Combined;
        m.winner = Some(winner);
        m.agree = Some(agree);
        Ok(m)
    }

    /// ZNCC baseline; the possibility is the correlation clamped to [0, 1].
    fn zncc(&self, rect: Rect, max_d: usize) -> Match {
        let mut scores = vec![0.0; max_d.min(rect.x) + 1];
        zncc::scores_leftward(
            Correlation::Plain,
            self.left.grey(),
            rect,
            self.right.grey(),
            rect.y,
            rect.x,
            &mut scores,
        );
        let (best_d, best) = argmax(&scores);
        self.finish(rect, best_d, Possibility(best.max(0.0)), MatchMethod::Zncc)
    }

    /// The window's grey ZNCC at disparities `0..=max_d`; `-inf` where the candidate would leave
    /// the right image.
    fn zncc_curve(&self, rect: Rect, max_d: usize) -> Vec<f64> {
        self.curve_of(rect, max_d, Correlation::Plain)
    }

    /// The curve of a grey correlation `kind` at disparities `0..=max_d`; `-inf` where the
    /// candidate would leave the right image (or lies beyond the matcher's range).
    fn curve_of(&self, rect: Rect, max_d: usize, kind: Correlation) -> Vec<f64> {
        let mut curve = vec![f64::NEG_INFINITY; max_d + 1];
        let scored = self.max_disparity.min(rect.x).min(max_d) + 1;
        zncc::scores_leftward(
            kind,
            self.left.grey(),
            rect,
            self.right.grey(),
            rect.y,
            rect.x,
            &mut curve[..scored],
        );
        curve
    }

    /// The left camera's noise sigma per colour channel, estimated once ([`texture::noise_sigma`];
    /// once for all three of a grey image) unless handed in ([`StereoMatcher::reuse_noise_sigma`]);
    /// `None` where the image is too small to estimate it.
    pub fn noise_sigma(&self) -> Option<[f64; CHANNELS]> {
        *self.noise.get_or_init(|| {
            let img = self.left.image();
            let sigma = |c: usize| texture::noise_sigma(img.plane(c), img.width(), img.height());
            if img.is_grey() {
                return Some([sigma(0).ok()?; CHANNELS]);
            }
            Some([sigma(0).ok()?, sigma(1).ok()?, sigma(2).ok()?])
        })
    }

    /// Takes `sigma` as the left camera's noise instead of estimating it on this pair: a stream
    /// estimates its camera's noise once. `false` (and nothing changes) once the matcher has its
    /// estimate.
    pub fn reuse_noise_sigma(&self, sigma: [f64; CHANNELS]) -> bool {
        self.noise.set(Some(sigma)).is_ok()
    }

    /// The colour contrast along the rows of a left window over the noise floor
    /// ([`texture::row_contrast`]).
    fn contrast(&self, rect: Rect) -> Option<f64> {
        let img = self.left.image();
        self.noise_sigma()
            .map(|sigma| texture::row_contrast(&img.planes(), img.width(), rect, &sigma))
    }

    /// The 3D point of a match's window centre (OpenCV's pixel-centre convention, that of the
    /// calibration's principal point), when the rig is known.
    pub fn point(rig: &StereoRig, m: &Match) -> Result<Point3> {
        let c = crate::geometry::Point2::centre_of(m.rect);
        rig.point(c.x, c.y, m.disparity)
    }

    /// The left image scanned.
    pub fn left(&self) -> &ColorImage {
        self.left.image()
    }
}

/// Index and value of the smallest element (first on ties); `(0, inf)` when empty.
fn argmin(v: &[f64]) -> (usize, f64) {
    v.iter().enumerate().fold(
        (0, f64::INFINITY),
        |(bi, bv), (i, &x)| if x < bv { (i, x) } else { (bi, bv) },
    )
}

/// Index and value of the largest element (first on ties); `(0, -inf)` when empty.
fn argmax(v: &[f64]) -> (usize, f64) {
    v.iter().enumerate().fold(
        (0, f64::NEG_INFINITY),
        |(bi, bv), (i, &x)| if x > bv { (i, x) } else { (bi, bv) },
    )
}

/// The largest element other than `v[pick]` (the pick's rival); -inf when there is none.
fn best_other(v: &[f64], pick: usize) -> f64 {
    v.iter()
        .enumerate()
        .filter(|&(i, _)| i != pick)
        .map(|(_, x)| *x)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests;
