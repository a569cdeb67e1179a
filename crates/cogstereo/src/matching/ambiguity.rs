//! The window's answer: the votes and the window's own ZNCC curve together, and how ambiguous
//! they leave a match.
//!
//! The 7 x 7 votes of [`super::voting`] see too little to tell one period of a repetitive pattern
//! (a chessboard, tiles, a fence) from the next, and on uniform patches (a chessboard's squares)
//! few of them survive the left-right check: the row fill then biases the rest towards the
//! background. The whole window's grey ZNCC curve along the row c(d) (OpenCV's
//! `TM_CCOEFF_NORMED`), which the paper's forward process scans, sees the whole pattern.
//!
//! - **Which evidence decides.** Where the votes are not a minority ([`Ballot::is_minority`])
//!   they are the finer measure and their median stands: on a slanted or partly occluded window
//!   the window's ZNCC peak is off. Where they are a minority, the window's peak overrules their
//!   median when it reaches [`SURE_ZNCC`] and beats the ZNCC at the median by [`SWITCH_GAIN`];
//!   the votes near that peak then give its sub-pixel value.
//! - **Split votes: the centre's depth.** Otherwise the votes may be split over depths: a window
//!   on a board's corner holds votes for the board and for the wall behind, and their median
//!   lies between the two, on neither surface. The split shows as candidate peaks of the curve
//!   (its local maxima within [`CANDIDATE_DROP`] of its top) with more votes near them than the
//!   median and a ZNCC above the median's by [`SWITCH_GAIN`]: both kinds of evidence say the
//!   median is in a valley. The 3D point is reported on the ray of the window's centre, so the
//!   answer is the candidate that at least [`CENTRE_AGREEMENT`] of the centre's votes support;
//!   where the centre does not agree on one candidate (it straddles the edge itself), the median
//!   stands. The ablation `voted_peak` answers the candidate with the most votes instead.
//! - **Ambiguity.** On such a window the margin is the ZNCC of the answer's peak over the best
//!   other peak of the curve at least a pattern period away: outside the answer's lobe, which
//!   reaches from the answer down to the curve's first minimum on either side (a periodic
//!   pattern's next peak lies one period away; a random texture's curve has a narrow lobe and a
//!   low rest). An answer on the slope of the window's peak rather than its top has that peak as
//!   a rival: votes and window disagree, and the margin is small. A margin below [`FULL_MARGIN`]
//!   scales the possibility down in proportion ([`Answer::margin_scale`]). Dense votes get no
//!   margin: a multi-depth window has other ZNCC peaks as high as the right one.
//! - **The margin's curve.** The margin is measured on the window's ZNCC *along its rows*
//!   ([`super::zncc::zncc_along_rows`], each row's mean removed), the plain curve still picking
//!   the answer and the candidates: a horizon or a sky's vertical gradient is constant along the
//!   rows and correlates at every disparity, so on the plain curve a window across sky and sea
//!   or a pole has a high peak for each surface it crosses, rivals that are no repeating
//!   pattern. A window whose plain curve stays below [`SURE_ZNCC`] at its top has no margin of
//!   its own: it straddles depths or deforms, and its peaks are not a pattern's periods; only a
//!   larger support that correlates surely gives it one.
//! - **More context.** Where the plain curve's margin is small (its candidates compete) or its
//!   top is weak, the candidate peaks are scored again over a support twice, then four times the
//!   window's side around the same centre ([`context`]): the adaptive-window remedy. A pattern
//!   that repeats inside the window need not repeat over the larger support, which may see where
//!   it ends. The larger support picks among the window's candidates (the sub-pixel value still
//!   comes from the votes near the pick) and its margin replaces the window's. It is trusted
//!   only while it still correlates at [`SURE_ZNCC`] at its best: a support that straddles
//!   depths says nothing, and growing stops there, or at a margin of [`FULL_MARGIN`].
//! - **The noise floor.** A window whose texture along the rows is at the camera's noise floor
//!   ([`super::texture`]) gives its sub-samples nothing to match; its own ZNCC peak answers
//!   there ([`window_answer`]).

pub(crate) mod context;
pub(crate) mod period;

use super::voting::ballot::Ballot;
use super::voting::votes::parabola3;
use context::{look_wider, Context};
use period::{Period, PeriodMargin};
use std::cell::OnceCell;

/// On split votes, the candidate peak that at least this share of the centre's votes support
/// (within `support_px`) is the centre's depth. Above one half, so that at most one candidate
/// qualifies; 0.9, so that a centre that straddles the depth edge itself keeps the median.
const CENTRE_AGREEMENT: f64 = 0.9;
/// The window's ZNCC peak overrules a minority of votes only from this correlation up; a larger
/// support must keep it at its best to be trusted, and a curve below it has no margin of its own.
const SURE_ZNCC: f64 = 0.9;
/// ... and only when it beats the ZNCC at the votes' median by this much.
const SWITCH_GAIN: f64 = 0.05;
/// A ZNCC margin of at least this leaves the possibility as it is.
const FULL_MARGIN: f64 = 0.3;
/// Rises of the ZNCC curve smaller than this (noise) do not end a peak's lobe.
const LOBE_NOISE: f64 = 0.05;
/// The candidate peaks of a window's curve: its local maxima at most this far below its top (a
/// peak lower than that leaves a margin of at least [`FULL_MARGIN`] and is no rival).
const CANDIDATE_DROP: f64 = FULL_MARGIN;
/// Ambiguous or weak evidence is looked at again over supports of twice the window's side, then
/// four times (doubled this many times, around the same centre, clipped to the image).
pub(crate) const CONTEXT_DOUBLINGS: u32 = 2;
/// A larger support re-finds each candidate within this many pixels of its peak on the window's
/// curve: a slanted surface moves the larger support's peak a little.
const CONTEXT_REFINE_PX: usize = 3;

/// Which of the window's evidence the answer uses: all of it by default; each `false` (or 0) is
/// an ablation of `eval stereo` ([`super::Ablation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AmbiguityConfig {
    /// How many times the support of an ambiguous or weak window is doubled; 0: the window alone.
    pub context_doublings: u32,
    /// On split votes, the centre's candidate answers; `false`: the median stands.
    pub centre_agreement: bool,
    /// On split votes, the candidate the most votes support answers, wherever the centre lies.
    pub voted_peak: bool,
    /// The margin is measured along the rows; `false`: on the plain curve.
    pub margin_along_rows: bool,
    /// A weak curve has no margin of its own; `false`: every curve has one.
    pub sure_margin: bool,
    /// At the noise floor the curve's [`localisation`] also supports its answer.
    pub curve_support: bool,
    /// A window whose own pattern repeats within the range is resolved by [`period`].
    pub period: bool,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        Self {
            context_doublings: CONTEXT_DOUBLINGS,
            centre_agreement: true,
            voted_peak: false,
            margin_along_rows: true,
            sure_margin: true,
            curve_support: true,
            period: true,
        }
    }
}

/// The window's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Answer {
    pub disparity: f64,
    /// The ZNCC margin over the best peak a period away (see the module docs); `None` where the
    /// votes are dense and decide alone, or the curve is weak.
    pub margin: Option<f64>,
    /// The growth factor of the larger support that decided, where one did.
    pub context: Option<usize>,
    /// Where the window's curve answered alone ([`window_answer`]): how well the curve pins its
    /// answer down ([`localisation`]).
    pub localisation: Option<f64>,
    /// Where the window's own pattern repeats within the range ([`period`]): the answer's margin
    /// over the best peak a period away.
    pub period: Option<PeriodMargin>,
}

impl Answer {
    /// The votes' answer, without the window's evidence.
    pub fn votes_alone(ballot: &Ballot) -> Self {
        Self {
            disparity: ballot.median,
            margin: None,
            context: None,
            localisation: None,
            period: None,
        }
    }

    /// The margin's term of the possibility: 1 from [`FULL_MARGIN`] (or without a margin), in
    /// proportion below; 1 on a periodic window, whose margin is the period's term, unless the
    /// walk along the row confirmed the usual decision.
    pub fn margin_scale(&self) -> f64 {
        if self.period.is_some_and(|p| !p.confirmed) {
            return 1.0;
        }
        self.margin.map_or(1.0, |m| (m / FULL_MARGIN).clamp(0.0, 1.0))
    }

    /// The period's term of the possibility ([`PeriodMargin::scale`]); 1 on a window whose
    /// pattern does not repeat within the range.
    pub fn period_scale(&self) -> f64 {
        self.period.map_or(1.0, |p| p.scale())
    }
}

/// A window's ZNCC curves over the disparities (non-finite where there is no candidate).
pub(crate) struct WindowCurves<'a> {
    /// The plain ZNCC: it picks the answer.
    answer: &'a [f64],
    /// The curve the margin is measured on, taken on first use.
    margin: MarginCurve<'a>,
}

/// The curve of a window's margin.
enum MarginCurve<'a> {
    /// The plain curve.
    Plain,
    /// A curve of its own.
    #[cfg(test)]
    Given(&'a [f64]),
    /// The ZNCC along the rows, computed where a margin is measured.
    AlongRows(OnceCell<Vec<f64>>, &'a dyn Fn() -> Vec<f64>),
}

impl<'a> WindowCurves<'a> {
    /// One curve for both.
    pub fn one(curve: &'a [f64]) -> Self {
        Self {
            answer: curve,
            margin: MarginCurve::Plain,
        }
    }

    /// The plain `answer` curve and the margin's curve `margin`.
    #[cfg(test)]
    pub fn with_margin(answer: &'a [f64], margin: &'a [f64]) -> Self {
        Self {
            answer,
            margin: MarginCurve::Given(margin),
        }
    }

    /// The plain `answer` curve and the ZNCC along the rows, `along_rows()` computed on first use.
    pub fn along_rows(answer: &'a [f64], along_rows: &'a dyn Fn() -> Vec<f64>) -> Self {
        Self {
            answer,
            margin: MarginCurve::AlongRows(OnceCell::new(), along_rows),
        }
    }

    /// The curve the margin is measured on.
    fn margin(&self) -> &[f64] {
        match &self.margin {
            MarginCurve::Plain => self.answer,
            #[cfg(test)]
            MarginCurve::Given(c) => c,
            MarginCurve::AlongRows(cell, curve) => cell.get_or_init(curve),
        }
    }
}

/// The votes of a window as the answer reads them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Votes<'a> {
    pub ballot: &'a Ballot,
    /// Votes this close to a disparity support it.
    pub support_px: f64,
}

impl Votes<'_> {
    /// The votes within `support_px` of `d`, as a range of the sorted votes.
    fn near(&self, d: f64) -> std::ops::Range<usize> {
        self.ballot.near(d, self.support_px)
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
fn lobe(curve: &[f64], p: usize, noise: f64) -> (usize, usize) {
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
fn candidates(curve: &[f64], drop: f64, noise: f64) -> Vec<usize> {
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

/// The window's answer (see the module docs): at the `noise_floor` its own ZNCC peak where that
/// is sure ([`window_answer`]), else the votes and the curve together ([`decide`]).
///
/// A period of the window's own pattern within the range (`period()`, taken only where it is
/// needed) makes it ambiguous by construction: [`period::resolve`] then has the last
/// word on the answer and measures its margin. Where the curve has several candidate peaks, the
/// period must explain them ([`period::explains`]): peaks at other spacings come from other
/// depths, not from the pattern; and the usual answer must not lie on another surface beside
/// their pattern ([`period::beside`]). Where it has a single clear peak there is no rival a
/// period away: the period is looked for only where a minority of votes answers off that peak,
/// to which it then yields on a periodic window (their sub-samples see less than a period);
/// elsewhere the usual answer stands, and the self-correlation is not computed. Where the walk
/// along the row confirms the usual decision ([`period::PeriodMargin::confirmed`]), the usual
/// margin applies as on any window.
pub(crate) fn answer(
    votes: &Votes,
    curves: &WindowCurves,
    cfg: &AmbiguityConfig,
    noise_floor: bool,
    context: Option<&Context>,
    period: &dyn Fn() -> Option<Period>,
) -> Answer {
    let usual = noise_floor
        .then(|| window_answer(votes, curves, cfg))
        .flatten()
        .unwrap_or_else(|| decide(votes, curves, cfg, context));
    let cands = candidates(curves.answer, CANDIDATE_DROP, LOBE_NOISE);
    let single = cands.len() < 2;
    // With a single peak, the period can only hand a minority's answer off the peak to the peak.
    let off_peak = cands
        .first()
        .is_some_and(|&p| curves.answer[p] - period::near(curves.answer, usual.disparity) >= SWITCH_GAIN);
    if !cfg.period || single && !(votes.ballot.is_minority() && off_peak) {
        return usual;
    }
    let Some(period) = period().filter(|p| {
        single || period::explains(p, &cands) && !period::beside(p, usual.disparity, curves.answer, &cands)
    }) else {
        return usual;
    };
    let along_row = context.map(|c| (c.rect, c.width, c.zncc_along_rows));
    let (disparity, margin) = period::resolve(
        usual.disparity,
        votes,
        curves.answer,
        curves.margin(),
        period,
        along_row,
    );
    if margin.confirmed {
        return Answer {
            disparity,
            period: Some(margin),
            ..usual
        };
    }
    Answer {
        disparity,
        margin: Some(margin.margin),
        period: Some(margin),
        ..usual
    }
}

/// The window's own answer where its votes see only sensor noise: a window whose contrast along
/// the rows is at the camera's noise floor ([`super::texture`]) gives its sub-samples nothing to
/// match, so their votes are random, yet the whole window may hold structure at its own scale
/// (soft clouds on a clear sky, which a 7 x 7 sub-sample cannot see). The window's ZNCC peak
/// answers there, at the curve's sub-pixel vertex, when it reaches [`SURE_ZNCC`], with the
/// curve's own [`localisation`] of it and the usual margin; `None` below (the usual decision
/// stands).
fn window_answer(votes: &Votes, curves: &WindowCurves, cfg: &AmbiguityConfig) -> Option<Answer> {
    let curve = curves.answer;
    let (peak, top) = super::argmax(curve);
    if top < SURE_ZNCC {
        return None;
    }
    // `parabola3` gives 0 where a neighbour has no score.
    let at = |i: Option<usize>| i.and_then(|i| curve.get(i)).copied().unwrap_or(f64::NAN);
    let offset = parabola3(at(peak.checked_sub(1)), top, at(Some(peak + 1)));
    let disparity = peak as f64 + offset;
    Some(Answer {
        disparity,
        margin: Some(window_margin(curves.margin(), disparity, LOBE_NOISE).unwrap_or(FULL_MARGIN)),
        context: None,
        localisation: cfg
            .curve_support
            .then(|| localisation(curve, top - LOBE_NOISE, votes.support_px)),
        period: None,
    })
}

/// How well a curve pins down its peak: the width of a support (`2 support_px + 1` disparities,
/// those the votes' support counts) over the number of its disparities scoring at least
/// `near_top`, at most 1: the curve's counterpart of the votes' support. A soft cloud's curve has
/// a narrow plateau at its top (near 1), a featureless sky's a plateau over much of the range
/// (near 0: every disparity on it is as good as the answer). Counting the plateau's width, not
/// its disparities near the answer, treats a peak at the range's end (the sky's 0) as one inside.
fn localisation(curve: &[f64], near_top: f64, support_px: f64) -> f64 {
    let plateau = curve.iter().filter(|&&c| c >= near_top).count();
    ((2.0 * support_px + 1.0) / plateau.max(1) as f64).min(1.0)
}

/// The decision of one window from its votes and its ZNCC curves (non-finite where there is no
/// candidate); see the module docs. `context`, where given, lets an ambiguous or weak window be
/// looked at again over a larger support.
fn decide(votes: &Votes, curves: &WindowCurves, cfg: &AmbiguityConfig, context: Option<&Context>) -> Answer {
    let curve = curves.answer;
    let ballot = votes.ballot;
    let median = ballot.median;
    if !ballot.is_minority() {
        return Answer::votes_alone(ballot);
    }
    // The votes that support a peak of the curve give its sub-pixel value, else the peak itself.
    let refined = |peak: usize| {
        let near = votes.near(peak as f64);
        if near.is_empty() {
            peak as f64
        } else {
            ballot.votes[(near.start + near.end) / 2]
        }
    };
    let cands = candidates(curve, CANDIDATE_DROP, LOBE_NOISE);
    let (peak, top) = cands.first().map_or((0, f64::NEG_INFINITY), |&p| (p, curve[p]));
    let mut disparity = if top >= SURE_ZNCC && top - curve_at(curve, median) >= SWITCH_GAIN {
        refined(peak)
    } else {
        // Split votes: the candidates with more votes near them than the median and a ZNCC
        // above the median's by `SWITCH_GAIN` (a median between two clusters lies on neither).
        let count = |d: f64| votes.near(d).len();
        let at_median = curve_at(curve, median);
        let mut split = cands
            .iter()
            .copied()
            .filter(|&c| count(c as f64) > count(median))
            .filter(|&c| curve[c] - at_median >= SWITCH_GAIN);
        let pick = if cfg.voted_peak {
            split.max_by_key(|&c| (count(c as f64), std::cmp::Reverse(c)))
        } else if cfg.centre_agreement {
            // The one the window's centre votes for: the depth on the centre's ray.
            split.find(|&c| ballot.centre_agreement(c as f64, votes.support_px) >= CENTRE_AGREEMENT)
        } else {
            None
        };
        pick.map_or(median, refined)
    };
    let weak = top.is_nan() || top < SURE_ZNCC;
    // A weak curve (the window straddles depths, or deforms) says nothing of a repeating
    // pattern: its peaks are not the pattern's periods. Only a larger support that correlates
    // surely gives such a window a margin.
    let own_margin = !cfg.sure_margin || top >= SURE_ZNCC;
    let mut margin = own_margin.then(|| window_margin(curves.margin(), disparity, LOBE_NOISE).unwrap_or(FULL_MARGIN));
    let mut context_factor = None;
    // The plain curve's candidates compete (or it is weak): a larger support picks among them.
    let competing = window_margin(curve, disparity, LOBE_NOISE).is_some_and(|m| m < FULL_MARGIN);
    if let (Some(ctx), true) = (context, competing || weak) {
        // The answer's own candidate: the one whose lobe holds it, else the answer itself.
        let at = disparity.round().max(0.0) as usize;
        let own = cands.iter().position(|&c| {
            let (a, b) = lobe(curve, c, LOBE_NOISE);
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
    Answer {
        disparity,
        margin,
        context: context_factor,
        localisation: None,
        period: None,
    }
}

#[cfg(test)]
mod tests;
