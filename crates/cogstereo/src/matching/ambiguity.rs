//! Votes and the window's own evidence together, and how ambiguous they leave a match (issue 19).
//!
//! The 7 x 7 votes of [`voting`](super::voting) see too little to tell one period of a repetitive
//! pattern (a chessboard, tiles, a fence) from the next, and on uniform patches (a chessboard's
//! squares) few of them survive the left-right check: the row fill then biases the rest towards
//! the background. The whole window's grey ZNCC curve along the row c(d) (OpenCV's
//! `TM_CCOEFF_NORMED`), which the paper's forward process scans, sees the whole pattern.
//!
//! - **Which evidence decides.** Where the votes of at least [`DEFAULT_MINORITY`] of the window's
//!   pixels survive, they are the finer measure and their median stands: on a slanted or partly
//!   occluded window the window's ZNCC peak is off (Motorcycle: taking it on every window raised
//!   bad-2 from 10.6 % to 13.4 %; with this gate it stays 10.6 %). Where fewer survive, the votes are a minority view and the window's peak
//!   overrules their median when it reaches [`DEFAULT_SURE_ZNCC`] and beats the ZNCC at the
//!   median by [`DEFAULT_SWITCH_GAIN`]; the votes near that peak then give its sub-pixel value.
//! - **Ambiguity.** On such a window the margin is the ZNCC of the answer's peak over the best
//!   other peak of the curve at least a pattern period away: outside the answer's lobe, which
//!   reaches from the answer down to the curve's first minimum on either side (a periodic
//!   pattern's next peak lies one period away; a random texture's curve has a narrow lobe and a
//!   low rest). An answer on the slope of the window's peak rather than its top has that peak as
//!   a rival: votes and window disagree, and the margin is small. A margin
//!   below [`DEFAULT_FULL_MARGIN`] scales the possibility down in proportion: a small margin
//!   gives a low possibility and the match is not accepted. On dense-vote windows the margin is
//!   not applied: Motorcycle's multi-depth windows have other ZNCC peaks as high as the right
//!   one, and the margin on every window cut the possibility AUC from 0.882 to about 0.81.

use serde::{Deserialize, Serialize};

/// Votes survive the left-right check in fewer than this share of the window's pixels: they are
/// a minority view of the window (uniform patches, repeated edges). On Motorcycle 1052 of the
/// 1175 evaluated windows have at least this share voting; on the chessboard none (at most 70 %).
pub const DEFAULT_MINORITY: f64 = 0.75;
/// The window's ZNCC peak overrules a minority of votes only from this correlation up.
pub const DEFAULT_SURE_ZNCC: f64 = 0.9;
/// ... and only when it beats the ZNCC at the votes' median by this much.
pub const DEFAULT_SWITCH_GAIN: f64 = 0.05;
/// A ZNCC margin of at least this leaves the votes' possibility as it is.
pub const DEFAULT_FULL_MARGIN: f64 = 0.3;
/// Rises of the ZNCC curve smaller than this (noise) do not end a peak's lobe.
pub const DEFAULT_LOBE_NOISE: f64 = 0.05;

/// Parameters of [`decide`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AmbiguityConfig {
    pub minority: f64,
    pub sure_zncc: f64,
    pub switch_gain: f64,
    pub full_margin: f64,
    pub lobe_noise: f64,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        Self {
            minority: DEFAULT_MINORITY,
            sure_zncc: DEFAULT_SURE_ZNCC,
            switch_gain: DEFAULT_SWITCH_GAIN,
            full_margin: DEFAULT_FULL_MARGIN,
            lobe_noise: DEFAULT_LOBE_NOISE,
        }
    }
}

/// What votes and window say together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    pub disparity: f64,
    /// Share of the window's pixels voting within `support_px` of `disparity`.
    pub support: f64,
    /// The ZNCC margin over the best peak a period away (see the module docs); `None` where the
    /// votes are dense and decide alone.
    pub margin: Option<f64>,
}

impl Evidence {
    /// The possibility: the support, scaled down by a margin below `full_margin`.
    pub fn possibility(&self, cfg: &AmbiguityConfig) -> f64 {
        let scale = self.margin.map_or(1.0, |m| (m / cfg.full_margin).clamp(0.0, 1.0));
        self.support * scale
    }
}

/// The votes of a window as [`decide`] reads them.
#[derive(Debug, Clone, Copy)]
pub struct Votes<'a> {
    /// Every vote, sorted.
    pub sorted: &'a [f64],
    pub median: f64,
    /// The window's pixel count.
    pub total: usize,
    /// Share of the window's pixels whose vote survived the left-right check.
    pub survived: f64,
    /// Votes this close to a disparity support it.
    pub support_px: f64,
}

impl Votes<'_> {
    /// The votes within `support_px` of `d`, as a range of `sorted`.
    fn near(&self, d: f64) -> std::ops::Range<usize> {
        let lo = self.sorted.partition_point(|v| *v < d - self.support_px);
        let hi = self.sorted.partition_point(|v| *v <= d + self.support_px);
        lo..hi
    }

    /// Share of the window's pixels voting within `support_px` of `d`.
    fn share(&self, d: f64) -> f64 {
        self.near(d).len() as f64 / self.total.max(1) as f64
    }
}

/// The ZNCC at a sub-pixel disparity, interpolated linearly; 0 without a score.
fn curve_at(curve: &[f64], d: f64) -> f64 {
    let value = |i: usize| curve.get(i).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
    let i = d.floor().max(0.0) as usize;
    let t = d - i as f64;
    value(i) * (1.0 - t) + value(i + 1) * t
}

/// The lobe of the curve's peak at `p`: from `p` down to the first minimum on either side,
/// ignoring rises below `noise`.
pub fn lobe(curve: &[f64], p: usize, noise: f64) -> (usize, usize) {
    let walk = |step: &dyn Fn(usize) -> Option<usize>| {
        let (mut at, mut low, mut low_at) = (p, curve[p], p);
        while let Some(next) = step(at) {
            let v = curve[next];
            if !v.is_finite() || v > low + noise {
                break;
            }
            if v < low {
                (low, low_at) = (v, next);
            }
            at = next;
        }
        low_at
    };
    let n = curve.len();
    (walk(&|i| i.checked_sub(1)), walk(&|i| (i + 1 < n).then_some(i + 1)))
}

/// The answer's ZNCC margin: the best of the curve in the lobe around `d` over the best local
/// maximum outside it; `None` when nothing lies outside.
fn window_margin(curve: &[f64], d: f64, noise: f64) -> Option<f64> {
    let last = curve.len().checked_sub(1)?;
    // The lobe walked from the answer itself: when the answer lies on the slope of a peak of
    // the window's curve rather than on its top, that peak is a rival (votes and window
    // disagree) and the margin is small.
    let (a, b) = lobe(curve, (d.round().max(0.0) as usize).min(last), noise);
    let finite_max = |it: &mut dyn Iterator<Item = f64>| it.filter(|v| v.is_finite()).reduce(f64::max);
    let top = finite_max(&mut curve[a..=b].iter().copied())?;
    let rival = finite_max(
        &mut (1..last)
            .filter(|&i| (i < a || i > b) && curve[i] >= curve[i - 1] && curve[i] >= curve[i + 1])
            .map(|i| curve[i]),
    )?;
    Some(top - rival)
}

/// The decision of one window from its votes and its ZNCC curve `curve[d]` (non-finite where
/// there is no candidate); see the module docs.
pub fn decide(votes: &Votes, curve: &[f64], cfg: &AmbiguityConfig) -> Evidence {
    let median = votes.median;
    if votes.survived >= cfg.minority {
        return Evidence {
            disparity: median,
            support: votes.share(median),
            margin: None,
        };
    }
    let (peak, top) = curve
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .fold((0, f64::NEG_INFINITY), |b, (i, v)| if v > b.1 { (i, v) } else { b });
    let disparity = if top >= cfg.sure_zncc && top - curve_at(curve, median) >= cfg.switch_gain {
        // The votes that support the window's peak, else the peak itself.
        let near = votes.near(peak as f64);
        if near.is_empty() {
            peak as f64
        } else {
            votes.sorted[(near.start + near.end) / 2]
        }
    } else {
        median
    };
    Evidence {
        disparity,
        support: votes.share(disparity),
        margin: Some(window_margin(curve, disparity, cfg.lobe_noise).unwrap_or(cfg.full_margin)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic ZNCC curve: peaks of height `h` every `period` px from `first`.
    fn periodic(n: usize, first: f64, period: f64, h: f64) -> Vec<f64> {
        (0..n)
            .map(|d| h * (2.0 * std::f64::consts::PI * (d as f64 - first) / period).cos())
            .collect()
    }

    fn votes(sorted: &[f64], median: f64, survived: f64) -> Votes<'_> {
        Votes {
            sorted,
            median,
            total: 400,
            survived,
            support_px: 3.0,
        }
    }

    #[test]
    fn the_lobe_reaches_the_first_minima() {
        let c = periodic(200, 100.0, 40.0, 0.9);
        assert_eq!(lobe(&c, 100, 0.01), (80, 120));
    }

    #[test]
    fn a_pattern_repeating_within_the_range_leaves_no_margin() {
        // A few votes at 60, the window's curve as high one period further.
        let v: Vec<f64> = vec![60.0; 50];
        let c = periodic(200, 60.0, 40.0, 0.95);
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes(&v, 60.0, 0.3), &c, &cfg);
        assert_eq!(e.disparity, 60.0);
        assert!(e.margin.unwrap().abs() < 1e-9, "{e:?}");
        assert_eq!(e.possibility(&cfg), 0.0);
    }

    #[test]
    fn the_window_overrules_a_minority_of_votes() {
        // Sparse votes, most at 100 (a wrong period), some at 60; the window clearly at 60.
        let v: Vec<f64> = (0..20).map(|_| 60.0).chain((0..60).map(|_| 100.0)).collect();
        let mut c = periodic(200, 60.0, 40.0, 0.3);
        c[60] = 0.95;
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes(&v, 100.0, 0.3), &c, &cfg);
        assert_eq!(e.disparity, 60.0);
        assert!((e.margin.unwrap() - 0.65).abs() < 1e-9, "{e:?}");
        assert!((e.possibility(&cfg) - 0.05).abs() < 1e-9, "{e:?}");
        // Dense votes decide alone.
        let dense = decide(&votes(&v, 100.0, 0.9), &c, &cfg);
        assert_eq!((dense.disparity, dense.margin), (100.0, None));
        assert!((dense.possibility(&cfg) - 0.15).abs() < 1e-9);
    }
}
