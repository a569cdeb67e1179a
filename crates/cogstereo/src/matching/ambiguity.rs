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
//! - **Split votes: the centre's depth.** Otherwise the votes may be split over depths: a window
//!   on a board's corner holds votes for the board and for the wall behind, and their median
//!   lies between the two, on neither surface. The split shows as candidate peaks of the curve
//!   (its local maxima within [`DEFAULT_CANDIDATE_DROP`] of its top) with more votes near them
//!   than the median and a ZNCC above the median's by [`DEFAULT_SWITCH_GAIN`]: both kinds of
//!   evidence say the median is in a valley. The 3D point is reported on the ray of the
//!   window's centre, so the depth a robot needs is the centre's surface: the answer is the
//!   candidate that at least [`DEFAULT_CENTRE_AGREEMENT`] of the votes of the window's centre
//!   ([`centre`]) support. Where the centre does not agree on one candidate (it straddles the
//!   edge itself, or its votes are off every peak), the median stands: no surface is clearly
//!   the centre's. The possibility is the usual one (support and margin), so a pick that the
//!   window's curve does not prefer over the other cluster stays low. With
//!   [`AmbiguityConfig::voted_peak`] (an ablation, off by default) the answer is instead the
//!   candidate with the most votes, wherever the centre lies: on Motorcycle's windows across
//!   depth edges, whose truth is the median of the window's disparities, that is often the
//!   wrong cluster, and where the centre does not lie on the largest cluster it is also the
//!   wrong depth for the centre's ray.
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
//! - **The margin's curve.** The margin is measured on the window's ZNCC *along its rows*
//!   ([`super::zncc::zncc_along_rows`], each row's mean removed), the plain curve still picking
//!   the answer and the candidates: a horizon or a sky's vertical gradient is constant along the
//!   rows and correlates at every disparity, so on the plain curve a window across sky and sea
//!   or a pole has a high peak for each surface it crosses, rivals that are no repeating pattern
//!   (synthetic maritime scenes: possibility AUC 0.814 -> 0.854 on seed 2, the chessboard
//!   unchanged). A window whose plain curve stays below [`DEFAULT_SURE_ZNCC`] at its top has no
//!   margin of its own: it straddles depths or deforms, and its peaks are not a pattern's
//!   periods; only a larger support that correlates surely gives it one.
//! - **More context.** Where the plain curve's margin is small (its candidates compete) or its
//!   top is weak (below [`DEFAULT_SURE_ZNCC`]), the candidate peaks are scored again over a
//!   support twice, then four times the window's side around the same centre
//!   ([`grown_support`] in [`context`]: clipped to the
//!   image, and to columns every candidate can still be scored at), each within
//!   [`DEFAULT_CONTEXT_REFINE_PX`] of its peak: the adaptive-window remedy. A pattern that
//!   repeats inside the window need not repeat over the larger support, which may see where it
//!   ends. The larger support picks among the window's candidates (the depth stays the
//!   centre's: the sub-pixel value still comes from the votes near the pick) and its margin,
//!   the pick's ZNCC along the rows over the best other candidate's (each at its best plain
//!   position), replaces the window's. It is trusted only while it still correlates at [`DEFAULT_SURE_ZNCC`] at its best: a support that straddles
//!   depths (the board and the wall behind) says nothing, and growing stops there, or at a
//!   margin of [`DEFAULT_FULL_MARGIN`]. A pattern that repeats over the larger support too
//!   keeps its small margin, a low possibility and `accepted: false`.

pub mod context;

pub use context::{grown_support, Context};

use crate::Rect;
use context::look_wider;
use serde::{Deserialize, Serialize};

/// Votes survive the left-right check in fewer than this share of the window's pixels: they are
/// a minority view of the window (uniform patches, repeated edges). On Motorcycle 1052 of the
/// 1175 evaluated windows have at least this share voting; on the chessboard none (at most 70 %).
pub const DEFAULT_MINORITY: f64 = 0.75;
/// On split votes, the candidate peak that at least this share of the centre's votes support
/// (within `support_px`) is the centre's depth. Above one half, so that at most one candidate
/// qualifies; 0.9, so that a centre that straddles the depth edge itself keeps the median.
pub const DEFAULT_CENTRE_AGREEMENT: f64 = 0.9;
/// The window's centre, whose votes decide between split clusters: the middle 1 / this of the
/// window's width and of its height, around the pixel whose ray carries the 3D point.
pub const CENTRE_DIVISOR: usize = 4;
/// The window's ZNCC peak overrules a minority of votes only from this correlation up.
pub const DEFAULT_SURE_ZNCC: f64 = 0.9;
/// ... and only when it beats the ZNCC at the votes' median by this much.
pub const DEFAULT_SWITCH_GAIN: f64 = 0.05;
/// A ZNCC margin of at least this leaves the votes' possibility as it is.
pub const DEFAULT_FULL_MARGIN: f64 = 0.3;
/// Rises of the ZNCC curve smaller than this (noise) do not end a peak's lobe.
pub const DEFAULT_LOBE_NOISE: f64 = 0.05;
/// The candidate peaks of a window's curve: its local maxima at most this far below its top (a
/// peak lower than that leaves a margin of at least [`DEFAULT_FULL_MARGIN`] and is no rival).
pub const DEFAULT_CANDIDATE_DROP: f64 = DEFAULT_FULL_MARGIN;
/// Ambiguous or weak evidence is looked at again over supports of twice the window's side, then
/// four times (doubled this many times, around the same centre, clipped to the image).
pub const DEFAULT_CONTEXT_DOUBLINGS: u32 = 2;
/// A larger support re-finds each candidate within this many pixels of its peak on the window's
/// curve: a slanted surface moves the larger support's peak a little.
pub const DEFAULT_CONTEXT_REFINE_PX: usize = 3;

/// Parameters of [`decide`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AmbiguityConfig {
    pub minority: f64,
    /// Also the correlation a larger support must keep at its best to be trusted: below it the
    /// support straddles depths (the board's edge and the wall behind).
    pub sure_zncc: f64,
    pub switch_gain: f64,
    pub full_margin: f64,
    pub lobe_noise: f64,
    pub candidate_drop: f64,
    /// On split votes, the share of the centre's votes that must support a candidate for it to
    /// be the answer (see the module docs); `None`: the median stands (the ablation).
    pub centre_agreement: Option<f64>,
    /// On split votes, answer with the candidate peak the most votes support rather than the
    /// centre's (see the module docs). Off by default, an ablation: it answers the depth of the
    /// window's largest cluster wherever its centre lies, and Motorcycle's truth is the median
    /// over the window (bad-2 10.6 -> 11.3 %, AUC 0.882 -> 0.862).
    pub voted_peak: bool,
    /// How many times the support of an ambiguous or weak window is doubled; 0: the window alone.
    pub context_doublings: u32,
    pub context_refine_px: usize,
    /// The margin is measured on the window's ZNCC along its rows
    /// ([`super::zncc::zncc_along_rows`]) rather than on its plain curve (see the module docs);
    /// `false`: the ablation `voting-plain-margin`.
    pub margin_along_rows: bool,
    /// A window whose curve stays below `sure_zncc` at its top has no margin of its own (only a
    /// larger support's, where one correlates surely); `false`: the ablation `voting-weak-margin`.
    pub sure_margin: bool,
    /// At the noise floor the window's answer is supported by the better of the votes' support
    /// and the curve's [`localisation`]; `false`: by the votes' alone (the ablation
    /// `voting-noise-support`).
    pub curve_support: bool,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        Self {
            minority: DEFAULT_MINORITY,
            sure_zncc: DEFAULT_SURE_ZNCC,
            switch_gain: DEFAULT_SWITCH_GAIN,
            full_margin: DEFAULT_FULL_MARGIN,
            lobe_noise: DEFAULT_LOBE_NOISE,
            candidate_drop: DEFAULT_CANDIDATE_DROP,
            centre_agreement: Some(DEFAULT_CENTRE_AGREEMENT),
            voted_peak: false,
            context_doublings: DEFAULT_CONTEXT_DOUBLINGS,
            context_refine_px: DEFAULT_CONTEXT_REFINE_PX,
            margin_along_rows: true,
            sure_margin: true,
            curve_support: true,
        }
    }
}

impl AmbiguityConfig {
    /// Whether a window whose plain curve peaks at `top` has a margin of its own: always without
    /// [`Self::sure_margin`], else only from `sure_zncc` up (a weak curve has none).
    pub fn own_margin(&self, top: f64) -> bool {
        !self.sure_margin || top >= self.sure_zncc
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
    /// The growth factor of the larger support that decided, where one did.
    pub context: Option<usize>,
    /// Where the window's curve answered alone ([`window_answer`]): how well the curve pins its
    /// answer down ([`localisation`]).
    pub localisation: Option<f64>,
}

impl Evidence {
    /// The possibility: the support, scaled down by a margin below `full_margin`.
    pub fn possibility(&self, cfg: &AmbiguityConfig) -> f64 {
        self.support * self.scale(cfg)
    }

    /// The margin's scale of the possibility: 1 from `full_margin` (or without a margin), in
    /// proportion below.
    pub fn scale(&self, cfg: &AmbiguityConfig) -> f64 {
        self.margin.map_or(1.0, |m| (m / cfg.full_margin).clamp(0.0, 1.0))
    }
}

/// A window's ZNCC curves over the disparities (non-finite where there is no candidate).
#[derive(Debug, Clone, Copy)]
pub struct WindowCurves<'a> {
    /// The plain ZNCC: it picks the answer.
    pub answer: &'a [f64],
    /// The curve the margin is measured on: the ZNCC along the rows
    /// ([`AmbiguityConfig::margin_along_rows`]), else the plain one.
    pub margin: &'a [f64],
}

impl<'a> WindowCurves<'a> {
    /// One curve for both.
    pub fn one(curve: &'a [f64]) -> Self {
        Self {
            answer: curve,
            margin: curve,
        }
    }
}

/// The votes of a window as [`decide`] reads them.
#[derive(Debug, Clone, Copy)]
pub struct Votes<'a> {
    /// Every vote, sorted.
    pub sorted: &'a [f64],
    /// The votes of the window's [`centre`], sorted.
    pub centre: &'a [f64],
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

    /// Share of the centre's votes within `support_px` of `d`; 0 without any.
    fn centre_share(&self, d: f64) -> f64 {
        let lo = self.centre.partition_point(|v| *v < d - self.support_px);
        let hi = self.centre.partition_point(|v| *v <= d + self.support_px);
        (hi - lo) as f64 / self.centre.len().max(1) as f64
    }
}

/// The centre of a window: its middle 1 / [`CENTRE_DIVISOR`] in each direction (at least one
/// pixel), around its centre pixel.
pub fn centre(rect: Rect) -> Rect {
    let (w, h) = ((rect.w / CENTRE_DIVISOR).max(1), (rect.h / CENTRE_DIVISOR).max(1));
    Rect::new(
        rect.x + rect.w.saturating_sub(w) / 2,
        rect.y + rect.h.saturating_sub(h) / 2,
        w.min(rect.w),
        h.min(rect.h),
    )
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

/// The candidate peaks of `curve`: its local maxima at most `drop` below its top, best first, none
/// inside the lobe of a better one (a rise below `noise` makes no peak of its own).
pub fn candidates(curve: &[f64], drop: f64, noise: f64) -> Vec<usize> {
    let at = |i: usize| curve[i];
    let top = curve
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let n = curve.len();
    let lower = |i: usize, j: Option<usize>| j.is_none_or(|j| !curve[j].is_finite() || curve[j] <= at(i));
    let mut maxima: Vec<usize> = (0..n)
        .filter(|&i| at(i).is_finite() && at(i) >= top - drop)
        .filter(|&i| lower(i, i.checked_sub(1)) && lower(i, (i + 1 < n).then_some(i + 1)))
        .collect();
    maxima.sort_by(|&a, &b| at(b).total_cmp(&at(a)).then(a.cmp(&b)));
    let mut kept: Vec<(usize, (usize, usize))> = Vec::new();
    for p in maxima {
        if kept.iter().all(|&(_, (a, b))| p < a || p > b) {
            kept.push((p, lobe(curve, p, noise)));
        }
    }
    kept.into_iter().map(|(p, _)| p).collect()
}

/// The window's own answer where its votes see only sensor noise: a window whose contrast along
/// the rows is at the camera's noise floor ([`super::texture`]) gives its sub-samples nothing to
/// match, so their votes are random, yet the whole window may hold structure at its own scale
/// (soft clouds on a clear sky, which a 7 x 7 sub-sample cannot see). The window's ZNCC peak
/// answers there, at the curve's sub-pixel vertex, when it reaches `sure_zncc`, with the votes'
/// support of it, the curve's own [`localisation`] of it and the usual margin; `None` below
/// `sure_zncc` (the usual decision stands). On the synthetic maritime scenes this answers the
/// sky right in 93 % of its windows, where the votes' median was right in 27-62 %
/// (docs/EVALUATION.md, "Texture").
pub fn window_answer(votes: &Votes, curves: WindowCurves, cfg: &AmbiguityConfig) -> Option<Evidence> {
    let curve = curves.answer;
    let (peak, top) = super::argmax(curve);
    if top < cfg.sure_zncc {
        return None;
    }
    // `parabola3` gives 0 where a neighbour has no score.
    let at = |i: Option<usize>| i.and_then(|i| curve.get(i)).copied().unwrap_or(f64::NAN);
    let offset = super::voting::parabola3(at(peak.checked_sub(1)), top, at(Some(peak + 1)));
    let disparity = peak as f64 + offset;
    Some(Evidence {
        disparity,
        support: votes.share(disparity),
        margin: Some(window_margin(curves.margin, disparity, cfg.lobe_noise).unwrap_or(cfg.full_margin)),
        context: None,
        localisation: cfg
            .curve_support
            .then(|| localisation(curve, top - cfg.lobe_noise, votes.support_px)),
    })
}

/// How well a curve pins down its peak: the width of a support (`2 support_px + 1` disparities,
/// those the votes' support counts) over the number of its disparities scoring at least
/// `near_top`, at most 1: the curve's counterpart of the votes' support. A soft cloud's curve has
/// a narrow plateau at its top (near 1), a featureless sky's a plateau over much of the range
/// (near 0: every disparity on it is as good as the answer). Counting the plateau's width, not
/// its disparities near the answer, treats a peak at the range's end (the sky's 0) as one inside.
pub fn localisation(curve: &[f64], near_top: f64, support_px: f64) -> f64 {
    let plateau = curve.iter().filter(|&&c| c >= near_top).count();
    ((2.0 * support_px + 1.0) / plateau.max(1) as f64).min(1.0)
}

/// The decision of one window from its votes and its ZNCC curve `curve[d]` (non-finite where
/// there is no candidate); see the module docs. `context`, where given, lets an ambiguous or
/// weak window be looked at again over a larger support.
pub fn decide(votes: &Votes, curves: WindowCurves, cfg: &AmbiguityConfig, context: Option<&Context>) -> Evidence {
    let curve = curves.answer;
    let median = votes.median;
    if votes.survived >= cfg.minority {
        return Evidence {
            disparity: median,
            support: votes.share(median),
            margin: None,
            context: None,
            localisation: None,
        };
    }
    // The votes that support a peak of the curve give its sub-pixel value, else the peak itself.
    let refined = |peak: usize| {
        let near = votes.near(peak as f64);
        if near.is_empty() {
            peak as f64
        } else {
            votes.sorted[(near.start + near.end) / 2]
        }
    };
    let cands = candidates(curve, cfg.candidate_drop, cfg.lobe_noise);
    let (peak, top) = cands.first().map_or((0, f64::NEG_INFINITY), |&p| (p, curve[p]));
    let mut disparity = if top >= cfg.sure_zncc && top - curve_at(curve, median) >= cfg.switch_gain {
        refined(peak)
    } else {
        // Split votes: the candidates with more votes near them than the median and a ZNCC
        // above the median's by `switch_gain` (a median between two clusters lies on neither).
        let count = |d: f64| votes.near(d).len();
        let at_median = curve_at(curve, median);
        let mut split = cands
            .iter()
            .copied()
            .filter(|&c| count(c as f64) > count(median))
            .filter(|&c| curve[c] - at_median >= cfg.switch_gain);
        let pick = if cfg.voted_peak {
            split.max_by_key(|&c| (count(c as f64), std::cmp::Reverse(c)))
        } else {
            // The one the window's centre votes for: the depth on the centre's ray.
            let agree = cfg.centre_agreement.unwrap_or(f64::INFINITY);
            split.find(|&c| votes.centre_share(c as f64) >= agree)
        };
        pick.map_or(median, refined)
    };
    let weak = top.is_nan() || top < cfg.sure_zncc;
    // A weak curve (the window straddles depths, or deforms) says nothing of a repeating
    // pattern: its peaks are not the pattern's periods. Only a larger support that correlates
    // surely gives such a window a margin.
    let mut margin = cfg
        .own_margin(top)
        .then(|| window_margin(curves.margin, disparity, cfg.lobe_noise).unwrap_or(cfg.full_margin));
    let mut context_factor = None;
    // The plain curve's candidates compete (or it is weak): a larger support picks among them.
    let competing = window_margin(curve, disparity, cfg.lobe_noise).is_some_and(|m| m < cfg.full_margin);
    if let (Some(ctx), true) = (context, competing || weak) {
        // The answer's own candidate: the one whose lobe holds it, else the answer itself.
        let at = disparity.round().max(0.0) as usize;
        let own = cands.iter().position(|&c| {
            let (a, b) = lobe(curve, c, cfg.lobe_noise);
            (a..=b).contains(&at)
        });
        let mut all = cands.clone();
        let own = own.unwrap_or_else(|| {
            all.push(at);
            all.len() - 1
        });
        if all.len() >= 2 {
            if let Some(v) = look_wider(ctx, &all, cfg) {
                if v.pick != own {
                    disparity = refined(all[v.pick]);
                }
                margin = Some(v.margin);
                context_factor = Some(v.factor);
            }
        }
    }
    Evidence {
        disparity,
        support: votes.share(disparity),
        margin,
        context: context_factor,
        localisation: None,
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
            centre: &[],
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
    fn at_the_noise_floor_the_window_peak_answers_at_its_vertex() {
        // Random votes; the window's curve a broad peak (soft clouds) between 3 and 4.
        let v: Vec<f64> = (0..40).map(|i| f64::from(i % 9)).collect();
        let c: Vec<f64> = (0..60).map(|d| 0.98 - 0.01 * (d as f64 - 3.4).powi(2)).collect();
        let cfg = AmbiguityConfig::default();
        let e = window_answer(&votes(&v, 4.0, 0.1), WindowCurves::one(&c), &cfg).unwrap();
        assert!((e.disparity - 3.4).abs() < 0.05, "{e:?}");
        assert_eq!(e.support, votes(&v, 4.0, 0.1).share(e.disparity));
        assert_eq!(e.margin, Some(cfg.full_margin), "nothing outside the lobe: {e:?}");
        // The curve pins its peak down: 4 disparities within 0.05 of its top, fewer than a support.
        assert_eq!(e.localisation, Some(1.0), "{e:?}");
        // A featureless sky correlates as well everywhere: its curve pins nothing down.
        let flat: Vec<f64> = (0..60).map(|d| 0.99 - 1e-4 * d as f64).collect();
        let e = window_answer(&votes(&v, 4.0, 0.1), WindowCurves::one(&flat), &cfg).unwrap();
        assert_eq!(e.localisation, Some(7.0 / 60.0), "{e:?}");
        let off = AmbiguityConfig {
            curve_support: false,
            ..cfg
        };
        assert_eq!(
            window_answer(&votes(&v, 4.0, 0.1), WindowCurves::one(&flat), &off)
                .unwrap()
                .localisation,
            None
        );
        // A weak peak is no answer: the usual decision stands.
        let weak: Vec<f64> = c.iter().map(|x| x - 0.2).collect();
        assert!(window_answer(&votes(&v, 4.0, 0.1), WindowCurves::one(&weak), &cfg).is_none());
        assert!(window_answer(&votes(&v, 4.0, 0.1), WindowCurves::one(&[f64::NAN; 4]), &cfg).is_none());
    }

    #[test]
    fn a_pattern_repeating_within_the_range_leaves_no_margin() {
        // A few votes at 60, the window's curve as high one period further.
        let v: Vec<f64> = vec![60.0; 50];
        let c = periodic(200, 60.0, 40.0, 0.95);
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes(&v, 60.0, 0.3), WindowCurves::one(&c), &cfg, None);
        assert_eq!(e.disparity, 60.0);
        assert!(e.margin.unwrap().abs() < 1e-9, "{e:?}");
        assert_eq!(e.possibility(&cfg), 0.0);
    }

    #[test]
    fn the_margin_is_measured_on_its_own_curve() {
        // The plain curve peaks at every 40 px (a horizon correlates at each surface's
        // disparity); along the rows only the answer's peak stands.
        let v: Vec<f64> = vec![60.0; 50];
        let plain = periodic(200, 60.0, 40.0, 0.95);
        let rows: Vec<f64> = (0..200).map(|d| if d == 60 { 0.9 } else { 0.2 }).collect();
        let cfg = AmbiguityConfig::default();
        let curves = WindowCurves {
            answer: &plain,
            margin: &rows,
        };
        let e = decide(&votes(&v, 60.0, 0.3), curves, &cfg, None);
        assert_eq!(e.disparity, 60.0);
        assert!((e.margin.unwrap() - 0.7).abs() < 1e-9, "{e:?}");
        assert_eq!(e.possibility(&cfg), e.support);
    }

    #[test]
    fn the_window_overrules_a_minority_of_votes() {
        // Sparse votes, most at 100 (a wrong period), some at 60; the window clearly at 60.
        let v: Vec<f64> = (0..20).map(|_| 60.0).chain((0..60).map(|_| 100.0)).collect();
        let mut c = periodic(200, 60.0, 40.0, 0.3);
        c[60] = 0.95;
        let cfg = AmbiguityConfig::default();
        let e = decide(&votes(&v, 100.0, 0.3), WindowCurves::one(&c), &cfg, None);
        assert_eq!(e.disparity, 60.0);
        assert!((e.margin.unwrap() - 0.65).abs() < 1e-9, "{e:?}");
        assert!((e.possibility(&cfg) - 0.05).abs() < 1e-9, "{e:?}");
        // Dense votes decide alone.
        let dense = decide(&votes(&v, 100.0, 0.9), WindowCurves::one(&c), &cfg, None);
        assert_eq!((dense.disparity, dense.margin), (100.0, None));
        assert!((dense.possibility(&cfg) - 0.15).abs() < 1e-9);
    }

    /// Grey levels of a row seen in the left image: a sinusoid of period [`PERIOD`] on
    /// `periodic`, a hashed texture elsewhere (the pattern's surroundings).
    const PERIOD: f64 = 20.0;

    fn texture(x: usize, seed: u64) -> f64 {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seed;
        v ^= v >> 29;
        v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v ^= v >> 32;
        (v % 100) as f64
    }

    fn row(n: usize, periodic: std::ops::Range<usize>, seed: u64) -> Vec<f64> {
        (0..n)
            .map(|x| {
                if periodic.contains(&x) {
                    50.0 + 50.0 * (2.0 * std::f64::consts::PI * x as f64 / PERIOD).sin()
                } else {
                    texture(x, seed)
                }
            })
            .collect()
    }

    /// The ZNCC of columns `a.x..a.right()` of `left` against `right` `d` pixels to the left (a
    /// rig of vertical stripes: every row the same).
    fn zncc_1d(left: &[f64], right: &[f64], a: Rect, d: usize) -> f64 {
        let l = &left[a.x..a.right()];
        let r = &right[a.x - d..a.right() - d];
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (ml, mr) = (mean(l), mean(r));
        let cov: f64 = l.iter().zip(r).map(|(a, b)| (a - ml) * (b - mr)).sum();
        let var = |v: &[f64], m: f64| v.iter().map(|a| (a - m) * (a - m)).sum::<f64>();
        cov / (var(l, ml) * var(r, mr)).sqrt()
    }

    /// A rig at disparity [`TRUE_D`] (the right row is the left one moved left) and its window.
    const TRUE_D: usize = 50;
    const WINDOW: Rect = Rect::new(140, 40, 20, 20);
    const WIDTH: usize = 300;

    /// Votes mostly one period too near (70 px), a few at the truth: the 7 x 7 votes cannot tell.
    fn wrong_period_votes() -> Vec<f64> {
        let mut v: Vec<f64> = (0..30).map(|_| 50.0).chain((0..90).map(|_| 70.0)).collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// The window's curve over 0..=90 px, the wrong-period votes and the context of `zncc`.
    fn scene(zncc: &dyn Fn(Rect, usize) -> f64) -> (Vec<f64>, Vec<f64>, Context<'_>) {
        let curve = (0..=90).map(|d| zncc(WINDOW, d)).collect();
        let ctx = Context {
            rect: WINDOW,
            width: WIDTH,
            height: 100,
            zncc,
            // Every row of these rigs is the same: along the rows is the plain ZNCC.
            zncc_along_rows: zncc,
        };
        (curve, wrong_period_votes(), ctx)
    }

    /// What [`decide`] says of [`WINDOW`] on a left row whose pattern covers `periodic`.
    fn decide_on(periodic: std::ops::Range<usize>) -> Evidence {
        let left = row(WIDTH + TRUE_D, periodic, 1);
        let right: Vec<f64> = (0..WIDTH).map(|x| left[x + TRUE_D]).collect();
        let zncc = |a: Rect, d: usize| zncc_1d(&left, &right, a, d);
        let (curve, v, ctx) = scene(&zncc);
        let small = decide(
            &votes(&v, 70.0, 0.3),
            WindowCurves::one(&curve),
            &AmbiguityConfig::default(),
            None,
        );
        // On the window alone the pattern repeats: the votes' period stands, with no margin.
        assert_eq!(small.disparity, 70.0, "{small:?}");
        assert!(small.margin.unwrap() < 0.01, "{small:?}");
        decide(
            &votes(&v, 70.0, 0.3),
            WindowCurves::one(&curve),
            &AmbiguityConfig::default(),
            Some(&ctx),
        )
    }

    #[test]
    fn a_larger_support_resolves_a_pattern_that_repeats_only_in_the_window() {
        // The stripes reach 25 px beyond the window on either side: shifted by a period the
        // window still sees them, a support twice or four times as wide does not.
        let e = decide_on(WINDOW.x - 25..WINDOW.right() + 25);
        let cfg = AmbiguityConfig::default();
        assert_eq!(e.disparity, TRUE_D as f64, "{e:?}");
        // The margin of the larger support replaces the window's (under 0.01).
        assert!(e.margin.unwrap() > 0.2, "{e:?}");
        assert!(e.context.is_some(), "{e:?}");
        assert!(e.possibility(&cfg) > 0.5 * e.support, "{e:?}");
    }

    #[test]
    fn a_pattern_that_repeats_everywhere_stays_ambiguous() {
        let e = decide_on(0..WIDTH + TRUE_D);
        let cfg = AmbiguityConfig::default();
        assert!(e.margin.unwrap() < 0.01, "{e:?}");
        assert!(e.possibility(&cfg) < 0.01, "{e:?}");
        assert!(e.possibility(&cfg) < crate::matching::DEFAULT_ACCEPT);
    }

    #[test]
    fn a_larger_support_that_does_not_correlate_is_not_trusted() {
        // The window's stripes repeat, and every larger support correlates at 0.8 at best (it
        // straddles depths): it decides nothing, the window stays ambiguous.
        let left = row(WIDTH + TRUE_D, 0..WIDTH + TRUE_D, 1);
        let right: Vec<f64> = (0..WIDTH).map(|x| left[x + TRUE_D]).collect();
        let zncc = |a: Rect, d: usize| {
            let z = zncc_1d(&left, &right, a, d);
            if a == WINDOW {
                z
            } else {
                0.8 * z
            }
        };
        let (curve, v, ctx) = scene(&zncc);
        let e = decide(
            &votes(&v, 70.0, 0.3),
            WindowCurves::one(&curve),
            &AmbiguityConfig::default(),
            Some(&ctx),
        );
        assert_eq!(e.context, None, "{e:?}");
        assert_eq!(e.disparity, 70.0, "{e:?}");
        assert!(e.margin.unwrap() < 0.01, "{e:?}");
    }

    #[test]
    fn candidates_are_the_peaks_near_the_top_one_per_lobe() {
        let mut c = periodic(200, 60.0, 40.0, 0.9);
        // One peak pulled far below the top, a flat top that counts once.
        c[90..=110].iter_mut().for_each(|v| *v *= 0.5);
        c[141] = c[140];
        let mut got = candidates(&c, 0.3, 0.05);
        got.sort_unstable();
        assert_eq!(got, vec![20, 60, 140, 180]);
    }

    /// Votes for the board at 120 and for the wall at 20, the median (60) on neither, and a
    /// window curve with a peak at each, as high.
    fn split_scene() -> (Vec<f64>, Vec<f64>) {
        let v: Vec<f64> = (0..50).map(|_| 20.0).chain((0..51).map(|_| 120.0)).collect();
        let mut c = periodic(200, 20.0, 100.0, 0.55);
        c[120] = 0.56;
        (v, c)
    }

    #[test]
    fn the_voted_peak_takes_the_cluster_both_support_over_a_median_between_clusters() {
        let (v, c) = split_scene();
        let on = AmbiguityConfig {
            voted_peak: true,
            ..AmbiguityConfig::default()
        };
        let e = decide(&votes(&v, 60.0, 0.3), WindowCurves::one(&c), &on, None);
        assert_eq!(e.disparity, 120.0, "{e:?}");
        // The curve is weak (0.56 at its top): it has no margin, the votes' support stands.
        assert_eq!(e.margin, None, "{e:?}");
        let off = decide(
            &votes(&v, 60.0, 0.3),
            WindowCurves::one(&c),
            &AmbiguityConfig::default(),
            None,
        );
        assert_eq!(off.disparity, 60.0, "{off:?}");
    }

    #[test]
    fn split_votes_take_the_cluster_of_the_centre() {
        let (v, c) = split_scene();
        let cfg = AmbiguityConfig::default();
        let answer = |centre: &[f64], cfg: &AmbiguityConfig| {
            let all = votes(&v, 60.0, 0.3);
            decide(&Votes { centre, ..all }, WindowCurves::one(&c), cfg, None)
        };
        // The window's centre lies on the board.
        let e = answer(&[119.0; 10], &cfg);
        assert_eq!(e.disparity, 120.0, "{e:?}");
        // The two clusters' peaks are as high, but the curve is weak: it says nothing of a
        // repeating pattern, and only the ablation `sure_margin: false` keeps its margin.
        assert_eq!(e.margin, None, "{e:?}");
        let weak_margin = AmbiguityConfig {
            sure_margin: false,
            ..cfg
        };
        let e = answer(&[119.0; 10], &weak_margin);
        assert!(e.possibility(&weak_margin) < 0.05, "{e:?}");
        // A centre on the wall takes the wall, though it holds fewer votes.
        assert_eq!(answer(&[21.0; 10], &cfg).disparity, 20.0);
        // A centre on the edge itself (its votes split too) leaves the median; so does the
        // ablation.
        let straddling: Vec<f64> = (0..5).map(|_| 20.0).chain((0..5).map(|_| 120.0)).collect();
        assert_eq!(answer(&straddling, &cfg).disparity, 60.0);
        let off = AmbiguityConfig {
            centre_agreement: None,
            ..cfg
        };
        assert_eq!(answer(&[119.0; 10], &off).disparity, 60.0);
    }

    #[test]
    fn the_centre_is_the_middle_quarter_around_the_centre_pixel() {
        assert_eq!(centre(Rect::new(10, 20, 48, 48)), Rect::new(28, 38, 12, 12));
        assert_eq!(centre(Rect::new(0, 0, 29, 500)), Rect::new(11, 187, 7, 125));
        assert_eq!(centre(Rect::new(5, 5, 3, 1)), Rect::new(6, 5, 1, 1));
    }
}
