//! Votes and the window's own evidence together, and how ambiguous they leave a match (issue 19).
//!
//! The 7 x 7 votes of [`voting`](super::voting) see too little to tell one period of a repetitive
//! pattern (a chessboard, tiles, a fence) from the next, and on large uniform patches they are
//! few. The whole window's ZNCC curve along the row, which the paper's forward process scans,
//! sees the whole pattern. The joint evidence of a disparity d is
//!
//!   J(d) = share(d) + w * max(0, c(d)),
//!
//! share(d) the share of the window's pixels voting within `support_px` of d, c(d) the window's
//! grey-level ZNCC (OpenCV's `TM_CCOEFF_NORMED`) at d and w [`DEFAULT_WINDOW_WEIGHT`]. The match
//! is the peak of J (the votes' median when it is as good: the votes are the finer measure),
//! refined by the median of the votes that support it.
//!
//! The ambiguity is the **margin** of J's best peak over the best value at least a pattern
//! period away: outside the best peak's lobe of the ZNCC curve, which reaches down to the curve's
//! first minimum on either side (a periodic pattern's next peak lies one period away; a random
//! texture's curve has a narrow lobe and a low rest). A margin below [`DEFAULT_FULL_MARGIN`]
//! scales the possibility down in proportion: a small margin gives a low possibility, and the
//! match is not accepted.

use serde::{Deserialize, Serialize};

/// Weight of the window's ZNCC against the vote share in J.
pub const DEFAULT_WINDOW_WEIGHT: f64 = 0.5;
/// A margin of J at least this leaves the votes' possibility as it is.
pub const DEFAULT_FULL_MARGIN: f64 = 0.2;
/// Rises of the ZNCC curve smaller than this (noise) do not end a peak's lobe.
pub const DEFAULT_LOBE_NOISE: f64 = 0.05;
/// Votes survive the left-right check in fewer than this share of the window's pixels: they are
/// a minority view of the window (uniform patches, repeated edges), and the window's own ZNCC may
/// overrule them. On Motorcycle at least 79 % of every window's pixels vote; on the chessboard
/// at most 70 %.
pub const DEFAULT_MINORITY: f64 = 0.75;
/// The window's ZNCC peak overrules the votes' median only from this correlation up.
pub const DEFAULT_SURE_ZNCC: f64 = 0.9;
/// ... and only when it beats the ZNCC at the median by this much.
pub const DEFAULT_SWITCH_GAIN: f64 = 0.05;

/// Parameters of [`decide`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AmbiguityConfig {
    pub window_weight: f64,
    pub full_margin: f64,
    pub lobe_noise: f64,
    pub sure_zncc: f64,
    pub switch_gain: f64,
    pub minority: f64,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        Self {
            window_weight: DEFAULT_WINDOW_WEIGHT,
            full_margin: DEFAULT_FULL_MARGIN,
            lobe_noise: DEFAULT_LOBE_NOISE,
            sure_zncc: DEFAULT_SURE_ZNCC,
            switch_gain: DEFAULT_SWITCH_GAIN,
            minority: DEFAULT_MINORITY,
        }
    }
}

/// What votes and window say together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    pub disparity: f64,
    /// Share of the window's pixels voting within `support_px` of `disparity`.
    pub support: f64,
    /// J's best peak over the best value a period away (see the module docs); 1 + w when
    /// nothing lies a period away.
    pub margin: f64,
}

impl Evidence {
    /// The possibility: the support, scaled down by a margin below `full_margin`.
    pub fn possibility(&self, cfg: &AmbiguityConfig) -> f64 {
        self.support * (self.margin / cfg.full_margin).clamp(0.0, 1.0)
    }
}

/// Share of `total` pixels whose vote (in the sorted `votes`) lies within `px` of `d`.
fn share(votes: &[f64], d: f64, px: f64, total: usize) -> f64 {
    let lo = votes.partition_point(|v| *v < d - px);
    let hi = votes.partition_point(|v| *v <= d + px);
    (hi - lo) as f64 / total.max(1) as f64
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

/// The decision of one window from its sorted votes (their median `median`, over `total`
/// pixels) and its ZNCC curve `curve[d]` (non-finite where there is no candidate).
///
/// The votes are the finer measure and their median stands (on a slanted or partly occluded
/// window the window's own ZNCC peak is off, and the densest cluster of votes is not the
/// window's disparity either), unless the whole window matches clearly better elsewhere: its
/// ZNCC peak reaches [`DEFAULT_SURE_ZNCC`] and beats the ZNCC at the median by
/// [`DEFAULT_SWITCH_GAIN`]. Then the votes near that peak decide.
pub fn decide(
    votes: &[f64],
    median: f64,
    total: usize,
    survived: f64,
    curve: &[f64],
    support_px: f64,
    cfg: &AmbiguityConfig,
) -> Evidence {
    let joint_at = |d: f64| share(votes, d, support_px, total) + cfg.window_weight * curve_at(curve, d).max(0.0);
    let full = 1.0 + cfg.window_weight;
    let (peak, top) = curve
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .fold((0, f64::NEG_INFINITY), |b, (i, v)| if v > b.1 { (i, v) } else { b });
    let minority = survived < cfg.minority;
    let disparity = if minority && top >= cfg.sure_zncc && top - curve_at(curve, median) >= cfg.switch_gain {
        // The votes that support the window's peak, else the peak itself.
        let lo = votes.partition_point(|x| *x < peak as f64 - support_px);
        let hi = votes.partition_point(|x| *x <= peak as f64 + support_px);
        if hi > lo {
            votes[(lo + hi) / 2]
        } else {
            peak as f64
        }
    } else {
        median
    };
    // The rivals at least a period away: outside the lobe of the curve around the answer. J's
    // margin says how much better votes and window together like the answer; the window's own
    // margin, over the other peaks of its curve, says whether the pattern repeats.
    let margin = match curve.len().checked_sub(1) {
        Some(last) => {
            let (a, b) = lobe(curve, (disparity.round().max(0.0) as usize).min(last), cfg.lobe_noise);
            let outside = || (0..curve.len()).filter(move |i| *i < a || *i > b);
            let joint_rival = outside().map(|i| joint_at(i as f64)).fold(f64::NEG_INFINITY, f64::max);
            let peak_rival = outside()
                .filter(|&i| i > 0 && i < last && curve[i] >= curve[i - 1] && curve[i] >= curve[i + 1])
                .map(|i| curve[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let lobe_top = curve[a..=b].iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
            let joint = if joint_rival.is_finite() { joint_at(disparity) - joint_rival } else { full };
            let gate = match std::env::var("XG").as_deref() {
                Ok("rival") => peak_rival >= cfg.sure_zncc,
                Ok("minority") => minority,
                Ok("both") => minority && peak_rival >= cfg.sure_zncc,
                _ => true,
            };
            let window = if gate && peak_rival.is_finite() && lobe_top.is_finite() {
                cfg.window_weight * (lobe_top - peak_rival)
            } else {
                full
            };
            match std::env::var("XM").as_deref() {
                Ok("joint") => joint,
                Ok("window") => window,
                Ok("none") => full,
                _ => joint.min(window),
            }
        }
        None => full,
    };
    Evidence {
        disparity,
        support: share(votes, disparity, support_px, total),
        margin,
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

    #[test]
    fn the_lobe_reaches_the_first_minima() {
        let c = periodic(200, 100.0, 40.0, 0.9);
        assert_eq!(lobe(&c, 100, 0.01), (80, 120));
    }

    #[test]
    fn votes_split_between_periods_leave_a_small_margin() {
        // Half the votes at 60, half at 100, the window's curve as high at both.
        let votes: Vec<f64> = (0..50).map(|_| 60.0).chain((0..50).map(|_| 100.0)).collect();
        let c = periodic(200, 60.0, 40.0, 0.9);
        let e = decide(&votes, 100.0, 400, 0.3, &c, 3.0, &AmbiguityConfig::default());
        assert!(e.margin.abs() < 1e-9, "{e:?}");
        assert_eq!(e.possibility(&AmbiguityConfig::default()), 0.0);
    }

    #[test]
    fn the_window_decides_between_periods_the_votes_cannot_tell() {
        // Votes split 40/60 between two periods, the window's curve clearly favours the first.
        let votes: Vec<f64> = (0..40).map(|_| 60.0).chain((0..60).map(|_| 100.0)).collect();
        let mut c = periodic(200, 60.0, 40.0, 0.3);
        c[60] = 0.95;
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes, 100.0, 400, 0.3, &c, 3.0, &cfg);
        assert_eq!(e.disparity, 60.0);
        assert!(e.margin > 0.2, "{e:?}");
    }

    #[test]
    fn a_clear_match_keeps_the_votes_answer() {
        let votes: Vec<f64> = (0..300).map(|i| 20.0 + (i % 5) as f64 * 0.1).collect();
        let mut c = vec![0.1; 64];
        c[20] = 0.9;
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes, 20.2, 400, 0.3, &c, 3.0, &cfg);
        assert_eq!(e.disparity, 20.2);
        assert!((e.possibility(&cfg) - 0.75).abs() < 1e-9, "{e:?}");
    }
}
