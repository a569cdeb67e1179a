//! A window whose own pattern repeats within the range: ambiguous by construction.
//!
//! A chessboard, tiles or a fence seen by a window repeat along its row: moved by one period the
//! window matches its own image again, so its cost curve has a peak at the truth and another one
//! period away, and which one is higher depends on the view's small distortions, not on the
//! depth. The period is read from the window itself: its **self-correlation along the rows**
//! (the window against its own image moved along the row, [`super::super::zncc::zncc_along_rows`])
//! peaks again at the period. Where that peak reaches [`PERIODIC_SELF`] at a lag the range
//! reaches, and the self-correlation swings to anti-correlation ([`PERIODIC_TROUGH`]) between,
//! the window is periodic, and:
//!
//! - **The votes do not choose the period.** Each vote's 7 x 7 sub-sample sees less than a
//!   period; where they are a minority, the window's own curve, which sees the whole window,
//!   picks among its candidate peaks.
//! - **Whatever in the row breaks the period picks the answer.** Each candidate is followed along
//!   the row, a window-sized tile half a window at a time, to the right and to the left, its
//!   disparity free to drift by [`FOLLOW_SLANT`] per pixel (a slanted board's disparity changes
//!   along the row, and one disparity over a wide support would blur it) and kept within the
//!   range: a candidate is the surface the window sees, continued. Where the pattern ends (a
//!   board's edge, its frame, other texture), the true surface goes on matching and one a period
//!   off does not: a candidate that has broken ([`FOLLOW_BROKEN`]) at a tile where another still
//!   matches ([`FOLLOW_MATCH`]) is refuted. A side stops where every candidate has broken (the
//!   row has left the surface) or where fewer than two can still be seen. The one candidate
//!   neither side refutes answers; where several stand (nothing breaks the period) or none, a
//!   support widened by one or two periods along the row whose candidates part more than on the
//!   window picks, as a fallback.
//! - **The window's own margin must be clear.** The answer's margin is the window's ZNCC along
//!   the rows at the answer over the best peak at least half a period away; the possibility is
//!   scaled by its share of [`PERIOD_MARGIN`] ([`PeriodMargin::scale`]), 0 for an answer that is
//!   not the window's best peak, whatever the votes say. A break that only a wider support sees
//!   moves the answer, not its possibility: the break may lie at another depth (the wall behind a
//!   board), and one period of the pattern may match it as well as the truth does.
//! - **Evidence that agrees is kept.** Where the walk refutes every other candidate within
//!   [`CONFIRM_REACH`] windows and keeps the usual decision's own (its votes and the larger
//!   supports of [`super::context`]), two lines of evidence that see beyond the window agree:
//!   the answer keeps the usual margin, and the walk's margin (by how much its surface still
//!   matched where the others broke) is the period's term ([`PeriodMargin::confirmed`]). Dense
//!   votes on the window's own best peak are the votes and the whole window agreeing: a walk or a
//!   widened support that picks another candidate does not overrule them.
//! - **A pattern beside the answer's surface** does not make the answer ambiguous: a window
//!   holding a row of placards and the sea below has candidates a period apart, and the votes'
//!   answer, the sea's, between them ([`beside`]); the usual answer stands.

use super::{candidates, lobe, Votes, CANDIDATE_DROP, CONTEXT_REFINE_PX, LOBE_NOISE, SWITCH_GAIN};
use crate::Rect;

/// A window is periodic when its self-correlation along the rows peaks again, beyond its central
/// lobe and within the range, at least this high: moved by that lag, half of what varies along
/// its rows or more lines up with itself. A random texture's self-correlation beyond the central
/// lobe stays well below.
pub(crate) const PERIODIC_SELF: f64 = 0.5;
/// ... and when between the two its self-correlation falls to at most this: a pattern that
/// repeats with period p is anti-correlated with itself at about p / 2 (a sinusoid's or a
/// checker's -1), where smooth shading or a random texture stays near 0 or above.
pub(crate) const PERIODIC_TROUGH: f64 = -0.3;
/// On a periodic window, a margin of at least this over the best peak a period away leaves the
/// possibility as it is; less scales it down in proportion, and none leaves 0.
pub(crate) const PERIOD_MARGIN: f64 = 0.3;
/// The supports that may break the period widen the window along its row by up to this many
/// periods.
const PERIOD_REACH: usize = 2;
/// A surface followed along its row changes its disparity by at most this much per pixel (a
/// board slanted by 60 degrees or so; a disparity gradient of 1 is the limit both views still
/// see). The right view's period may differ from the left's by as much.
pub(crate) const FOLLOW_SLANT: f64 = 0.25;
/// A followed candidate still matches where its tile correlates along the rows at least this...
const FOLLOW_MATCH: f64 = 0.8;
/// ... and has broken below this: what it took for the surface has ended there.
const FOLLOW_BROKEN: f64 = 0.5;
/// A walk confirms the usual answer only where it refuted the others within this many window
/// widths, the side of the widest support the usual decision looks at
/// ([`super::CONTEXT_DOUBLINGS`]): a break farther along the row lies beyond what that decision
/// saw, and each step of half a window lets the followed disparity drift, so a surface followed
/// farther may no longer be the window's own.
const CONFIRM_REACH: usize = 1 << super::CONTEXT_DOUBLINGS;
/// A window whose rows hold a second surface beside a pattern correlates at that surface's
/// disparity about as far as the surface's share of what varies along its rows: at least this
/// where it holds a fair part of the window; an answer below it matches no part of the window.
const OTHER_SURFACE: f64 = 0.3;

/// The period of a window's pattern along its row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Period {
    /// The lag in pixels.
    pub lag: usize,
    /// The self-correlation along the rows at that lag.
    pub self_zncc: f64,
}

/// The period of a window from its self-correlation `own[lag]` (lags `0..`, non-finite where the
/// moved window leaves the image): the highest peak beyond the central lobe, when it reaches
/// [`PERIODIC_SELF`] and the lobe falls to [`PERIODIC_TROUGH`]; `None` otherwise (the window does
/// not repeat within the lags given).
pub(crate) fn period(own: &[f64]) -> Option<Period> {
    if own.first().is_none_or(|v| !v.is_finite()) {
        return None;
    }
    let (_, lobe_end) = lobe(own, 0, LOBE_NOISE);
    if own[lobe_end] > PERIODIC_TROUGH {
        return None;
    }
    let (lag, self_zncc) = own
        .iter()
        .enumerate()
        .skip(lobe_end + 1)
        .filter(|(_, v)| v.is_finite())
        .fold((0, f64::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    (lag > 0 && self_zncc >= PERIODIC_SELF).then_some(Period { lag, self_zncc })
}

/// The answer's margin on a periodic window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PeriodMargin {
    pub period: Period,
    /// The window's ZNCC along the rows at the answer over its best peak at least half a period
    /// away; minus the wider support's margin where that support disagrees with dense votes.
    pub margin: f64,
    /// The width of the wider support that picked another candidate over the window's, in
    /// windows, where one did.
    pub widened: Option<usize>,
    /// The walk along the row picked the usual decision's answer: two lines of evidence that see
    /// beyond the window (its votes and larger supports, and where the pattern ends) agree. The
    /// margin is then the walk's (by how much the answer's surface still matched where the
    /// others broke), and the usual margin applies as on any window.
    pub confirmed: bool,
}

impl PeriodMargin {
    /// The period's term of the possibility: the margin's share of [`PERIOD_MARGIN`], in 0..=1.
    pub fn scale(&self) -> f64 {
        (self.margin / PERIOD_MARGIN).clamp(0.0, 1.0)
    }
}

/// The best of `curve` within 1 px of `d`; `-inf` without a score.
pub(super) fn near(curve: &[f64], d: f64) -> f64 {
    let at = d.round().max(0.0) as usize;
    (at.saturating_sub(1)..=at + 1)
        .filter_map(|i| curve.get(i).copied())
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The margin of `d` on `curve`: its ZNCC over the best local maximum at least half a period
/// away; the curve's full margin without one.
fn margin_at(curve: &[f64], d: f64, lag: usize) -> f64 {
    let half = lag as f64 / 2.0;
    let n = curve.len();
    let rival = (0..n)
        .filter(|&i| (i as f64 - d).abs() >= half && curve[i].is_finite())
        .filter(|&i| (i == 0 || curve[i] >= curve[i - 1]) && (i + 1 == n || curve[i] >= curve[i + 1]))
        .map(|i| curve[i])
        .fold(f64::NEG_INFINITY, f64::max);
    if rival.is_finite() {
        near(curve, d) - rival
    } else {
        PERIOD_MARGIN
    }
}

/// The ZNCC along the rows of any left support against the right one `d` pixels to its left.
pub(crate) type SupportScore<'a> = &'a dyn Fn(Rect, usize) -> f64;

/// Whether `period` explains the candidates `cands`: two of them lie a whole number of periods
/// apart, within [`FOLLOW_SLANT`] of it (the right view's period differs from the left's on a
/// slanted surface). A window whose own pattern repeats at another lag than its curve's peaks
/// is not ambiguous by its period.
pub(crate) fn explains(period: &Period, cands: &[usize]) -> bool {
    cands.iter().enumerate().any(|(i, &a)| {
        cands[i + 1..]
            .iter()
            .any(|&b| whole_periods(period, a.abs_diff(b) as f64, 1.0))
    })
}

/// Whether `spacing` is a whole number of periods, at least `least` of them, within
/// [`FOLLOW_SLANT`] of a period per period (at least one period's worth either way).
fn whole_periods(period: &Period, spacing: f64, least: f64) -> bool {
    let lag = period.lag as f64;
    let k = (spacing / lag).round().max(least);
    (spacing - k * lag).abs() <= FOLLOW_SLANT * k.max(1.0) * lag
}

/// Whether the usual `answer` lies on another surface beside the pattern of the candidates
/// `cands`: the window's own ZNCC `curve` there reaches [`OTHER_SURFACE`], yet it lies neither on a
/// candidate nor a whole number of periods from one (within [`FOLLOW_SLANT`] of a period either
/// way). A window that holds a row of placards and the sea below has candidates a period apart,
/// and the sea's answer between them: the pattern gives that answer no rival a period away. An
/// answer the window does not match at all is no surface it sees.
pub(crate) fn beside(period: &Period, answer: f64, curve: &[f64], cands: &[usize]) -> bool {
    let on_pattern = cands
        .iter()
        .any(|&c| whole_periods(period, (answer - c as f64).abs(), 0.0));
    !on_pattern && near(curve, answer) >= OTHER_SURFACE
}

/// The verdict of following the candidates along the row.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Followed {
    /// Index of the one candidate nothing refuted.
    pick: usize,
    /// The least by which a candidate that still matched beat a refuted one where it broke.
    margin: f64,
    /// How far the walks reached where they refuted the last candidate, in windows.
    reach: usize,
}

/// What following the candidates along one side of the row says of each.
struct Walk {
    /// Per candidate: by how much one that still matched beat it where it broke; `None` where it
    /// was not refuted.
    refuted: Vec<Option<f64>>,
    /// How far the walk reached where it refuted one, in windows.
    reach: usize,
}

/// Follows each candidate disparity `cands` of a window `rect` along its row, in an image `width`
/// wide, to the right or to the left, its disparity kept within the range `0..=range` (a surface
/// nearer than the range allows is none the rig can see): see the module docs.
fn follow_side(rect: Rect, width: usize, range: usize, cands: &[usize], score: SupportScore, right: bool) -> Walk {
    let step = (rect.w / 2).max(1);
    let drift = ((FOLLOW_SLANT * step as f64).round() as usize).max(1);
    let mut chain = cands.to_vec();
    let mut walk = Walk {
        refuted: vec![None; cands.len()],
        reach: 0,
    };
    for j in 1.. {
        let shift = j * step;
        let x = if right {
            rect.x + shift
        } else if let Some(x) = rect.x.checked_sub(shift) {
            x
        } else {
            break;
        };
        if x + rect.w > width {
            break;
        }
        let tile = Rect { x, ..rect };
        // Each candidate still standing, at its best disparity near where it was (its tile inside
        // the right image); `-inf` where it is refuted or cannot be seen.
        let mut scores = vec![f64::NEG_INFINITY; cands.len()];
        for (i, c) in chain.iter_mut().enumerate() {
            if walk.refuted[i].is_some() {
                continue;
            }
            let best = (c.saturating_sub(drift)..=(*c + drift).min(x).min(range))
                .map(|d| (d, score(tile, d)))
                .filter(|(_, v)| v.is_finite())
                .reduce(|b, s| if s.1 > b.1 { s } else { b });
            if let Some((d, v)) = best {
                (*c, scores[i]) = (d, v);
            }
        }
        if scores.iter().filter(|v| v.is_finite()).count() < 2 {
            break;
        }
        let (_, top) = super::super::argmax(&scores);
        // Every candidate has left the surface: the row says no more.
        if top < FOLLOW_BROKEN {
            break;
        }
        if top >= FOLLOW_MATCH {
            for (i, &v) in scores.iter().enumerate() {
                if v.is_finite() && v < FOLLOW_BROKEN {
                    walk.refuted[i] = Some(top - v);
                    walk.reach = (shift + rect.w).div_ceil(rect.w);
                }
            }
        }
        if walk.refuted.iter().filter(|r| r.is_none()).count() < 2 {
            break;
        }
    }
    walk
}

/// The candidates followed both ways along the row: the one candidate neither side refutes;
/// `None` where more than one stands, or none.
fn follow(rect: Rect, width: usize, range: usize, cands: &[usize], score: SupportScore) -> Option<Followed> {
    let a = follow_side(rect, width, range, cands, score, true);
    let b = follow_side(rect, width, range, cands, score, false);
    let refuted: Vec<Option<f64>> = a
        .refuted
        .iter()
        .zip(&b.refuted)
        .map(|(x, y)| match (x, y) {
            (Some(x), Some(y)) => Some(x.min(*y)),
            (x, y) => x.or(*y),
        })
        .collect();
    let standing: Vec<usize> = (0..cands.len()).filter(|&i| refuted[i].is_none()).collect();
    let [pick] = standing[..] else {
        return None;
    };
    Some(Followed {
        pick,
        margin: refuted.iter().flatten().copied().fold(f64::INFINITY, f64::min),
        reach: a.reach.max(b.reach),
    })
}

/// What the supports along the row say of the candidates `cands` of a window `rect` in an image
/// `width` wide: `(index of the pick, its margin over the best other, widening factor)` of the
/// support whose candidates part most; `None` where no support fits.
fn widest_verdict(
    rect: Rect,
    width: usize,
    lag: usize,
    cands: &[usize],
    score: SupportScore,
) -> Option<(usize, f64, usize)> {
    let reach = cands.iter().max()? + CONTEXT_REFINE_PX;
    let mut best: Option<(usize, f64, usize)> = None;
    for k in 1..=PERIOD_REACH {
        let grow = k * lag;
        for (left, right) in [(grow, 0), (0, grow), (grow, grow)] {
            // The support keeps every candidate inside the right image.
            let x0 = rect.x.saturating_sub(left).max(reach.min(rect.x));
            let x1 = (rect.right() + right).min(width);
            if x1 - x0 <= rect.w {
                continue;
            }
            let support = Rect::new(x0, rect.y, x1 - x0, rect.h);
            let scores: Vec<f64> = cands
                .iter()
                .map(|&c| {
                    (c.saturating_sub(CONTEXT_REFINE_PX)..=(c + CONTEXT_REFINE_PX).min(support.x))
                        .map(|d| score(support, d))
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect();
            let (pick, top) = super::super::argmax(&scores);
            let rival = super::super::best_other(&scores, pick);
            let margin = top - rival;
            if margin.is_finite() && best.is_none_or(|b| margin > b.1) {
                best = Some((pick, margin, (support.w / rect.w).max(1)));
            }
        }
    }
    best
}

/// A periodic window's answer (see the module docs), from `disparity`, the usual decision:
/// the answer and its [`PeriodMargin`]. `answer_curve` is the plain ZNCC curve, `margin_curve`
/// the one along the rows, `score` the ZNCC along the rows of any support.
pub(crate) fn resolve(
    disparity: f64,
    votes: &Votes,
    answer_curve: &[f64],
    margin_curve: &[f64],
    period: Period,
    along_row: Option<(Rect, usize, SupportScore)>,
) -> (f64, PeriodMargin) {
    let ballot = votes.ballot;
    let refined = |peak: usize| {
        let near = votes.near(peak as f64);
        if near.is_empty() {
            peak as f64
        } else {
            ballot.votes[(near.start + near.end) / 2]
        }
    };
    let cands = candidates(answer_curve, CANDIDATE_DROP, LOBE_NOISE);
    let usual = disparity;
    let mut disparity = disparity;
    // A minority of votes cannot tell the periods apart: the window's best peak answers where it
    // beats the curve at the votes' answer.
    if let Some(&peak) = cands.first() {
        if ballot.is_minority() && answer_curve[peak] - near(answer_curve, disparity) >= SWITCH_GAIN {
            disparity = refined(peak);
        }
    }
    let mut result = PeriodMargin {
        period,
        margin: margin_at(margin_curve, disparity, period.lag),
        widened: None,
        confirmed: false,
    };
    let Some((rect, width, score)) = along_row else {
        return (disparity, result);
    };
    // A disparity's candidate: the one whose lobe holds it.
    let holding = |d: f64| {
        let at = d.round().max(0.0) as usize;
        cands.iter().position(|&c| {
            let (a, b) = lobe(answer_curve, c, LOBE_NOISE);
            (a..=b).contains(&at)
        })
    };
    // The answer's own candidate, else the answer itself.
    let mut all = cands.clone();
    let own = holding(disparity).unwrap_or_else(|| {
        all.push(disparity.round().max(0.0) as usize);
        all.len() - 1
    });
    if all.len() < 2 {
        return (disparity, result);
    }
    // Dense votes on the window's own best peak: the votes and the whole window agree, and a
    // walk or a wider support that picks another candidate is outvoted.
    let usual_cand = holding(usual);
    let agreed = !ballot.is_minority() && usual_cand == Some(0);
    // The candidates followed along the row decide where the pattern ends for all but one.
    if let Some(f) = follow(rect, width, answer_curve.len().saturating_sub(1), &all, score) {
        // The usual decision and a walk that breaks the period near the window agree.
        if usual_cand == Some(f.pick) && f.reach <= CONFIRM_REACH {
            let confirmed = PeriodMargin {
                margin: f.margin,
                confirmed: true,
                ..result
            };
            // A minority handed to another peak goes back to the one the walk kept.
            let at = if f.pick == own { disparity } else { refined(all[f.pick]) };
            return (at, confirmed);
        }
        if f.pick != own && !agreed {
            result.widened = Some(f.reach);
            if ballot.is_minority() {
                disparity = refined(all[f.pick]);
                result.margin = margin_at(margin_curve, disparity, period.lag);
            } else {
                result.margin = -f.margin;
            }
        }
        return (disparity, result);
    }
    if let Some((pick, margin, factor)) = widest_verdict(rect, width, period.lag, &all, score) {
        if margin > result.margin && pick != own && !agreed {
            result.widened = Some(factor);
            if ballot.is_minority() {
                disparity = refined(all[pick]);
                result.margin = margin_at(margin_curve, disparity, period.lag);
            } else {
                // Dense votes keep their answer; the support says it is not the best.
                result.margin = -margin;
            }
        }
    }
    (disparity, result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_period_is_the_self_correlation_peak_beyond_the_central_lobe() {
        // A window of stripes of period 40 correlates with itself again at 40 and 80.
        let own: Vec<f64> = (0..120)
            .map(|l| (2.0 * std::f64::consts::PI * l as f64 / 40.0).cos() * (1.0 - l as f64 / 400.0))
            .collect();
        let p = period(&own).unwrap();
        assert_eq!(p.lag, 40);
        // A random texture's self-correlation drops and stays low.
        let random: Vec<f64> = (0..120)
            .map(|l| {
                if l == 0 {
                    1.0
                } else {
                    0.2 * ((l * 7919 % 13) as f64 / 13.0)
                }
            })
            .collect();
        assert_eq!(period(&random), None);
        // Smooth shading correlates again far away but never swings to anti-correlation.
        let smooth: Vec<f64> = (0..120)
            .map(|l| 0.6 + 0.4 * (2.0 * std::f64::consts::PI * l as f64 / 40.0).cos())
            .collect();
        assert_eq!(period(&smooth), None);
        assert_eq!(period(&[]), None);
    }

    /// A row of stripes of period 20 over scene columns `0..end`, smooth texture beyond, seen by
    /// a left view and by a right one whose disparity drifts along the row (a slanted surface):
    /// `40 + slant (x - 100)` at left column `x`.
    fn slanted_rig(end: f64, slant: f64) -> impl Fn(Rect, usize) -> f64 {
        let scene = move |x: f64| {
            if x < end {
                (2.0 * std::f64::consts::PI * x / 20.0).sin()
            } else {
                (0.37 * x).sin() + (0.91 * x).sin() + (1.73 * x).cos()
            }
        };
        // Right column u sees the scene column x with u = x - 40 - slant (x - 100).
        let right = move |u: f64| scene((u + 40.0 - 100.0 * slant) / (1.0 - slant));
        move |a: Rect, d: usize| {
            let l: Vec<f64> = (a.x..a.right()).map(|x| scene(x as f64)).collect();
            let r: Vec<f64> = (a.x..a.right()).map(|x| right(x as f64 - d as f64)).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let (ml, mr) = (mean(&l), mean(&r));
            let cov: f64 = l.iter().zip(&r).map(|(a, b)| (a - ml) * (b - mr)).sum();
            let var = |v: &[f64], m: f64| v.iter().map(|a| (a - m) * (a - m)).sum::<f64>();
            cov / (var(&l, ml) * var(&r, mr)).sqrt()
        }
    }

    #[test]
    fn following_the_candidates_along_the_row_finds_where_the_pattern_ends() {
        let rect = Rect::new(100, 0, 20, 20);
        // The true surface (40 px) and one a period off (60 px; the right view's period is
        // 20 / 0.9 on this slant).
        let cands = [62, 40];
        let score = slanted_rig(190.0, 0.1);
        // At one disparity over the row the slant blurs both: the stripes end 70 px to the right,
        // 3.5 periods, beyond the widened supports.
        let f = follow(rect, 400, 80, &cands, &score).unwrap();
        assert_eq!(f.pick, 1, "{f:?}");
        assert!(f.margin >= FOLLOW_MATCH - FOLLOW_BROKEN, "{f:?}");
        assert!(f.reach >= 4, "{f:?}");
        // Stripes everywhere (as far as both surfaces stay within the range): no side decides.
        assert_eq!(follow(rect, 250, 80, &cands, &slanted_rig(f64::INFINITY, 0.1)), None);
        // The image ends before the stripes do: nothing to tell them apart.
        assert_eq!(follow(rect, 180, 80, &cands, &score), None);
        // Stripes everywhere, but the candidate a period beyond the truth sits at the range's end:
        // where the surface comes nearer along the row it cannot follow, and is refuted.
        let f = follow(rect, 400, 62, &[40, 62], &slanted_rig(f64::INFINITY, 0.1)).unwrap();
        assert_eq!(f.pick, 0, "{f:?}");
    }

    #[test]
    fn a_period_explains_candidates_a_whole_number_of_periods_apart() {
        let p = Period {
            lag: 40,
            self_zncc: 0.9,
        };
        assert!(explains(&p, &[60, 100]));
        assert!(explains(&p, &[20, 100]));
        // A slanted surface's right view repeats at up to a quarter more or less.
        assert!(explains(&p, &[60, 108]));
        assert!(!explains(&p, &[60, 75]));
        assert!(!explains(&p, &[60]));
    }

    #[test]
    fn an_answer_between_the_candidates_that_the_window_matches_is_another_surface() {
        let p = Period {
            lag: 40,
            self_zncc: 0.9,
        };
        // The window matches 0.5 everywhere: only the answers off the pattern are beside it.
        let curve = vec![0.5; 200];
        // On a candidate, or a few pixels beside it (a minority's answer off the peak).
        assert!(!beside(&p, 60.0, &curve, &[60, 100]));
        assert!(!beside(&p, 66.0, &curve, &[60, 100]));
        // Two periods from one.
        assert!(!beside(&p, 140.0, &curve, &[60]));
        // Between two candidates a period apart.
        assert!(beside(&p, 80.0, &curve, &[60, 100]));
        assert!(beside(&p, 80.0, &curve, &[]));
        // Where the window does not match its answer at all, that answer is no surface.
        assert!(!beside(&p, 80.0, &vec![0.1; 200], &[60, 100]));
    }

    #[test]
    fn a_margin_is_measured_half_a_period_away() {
        let c: Vec<f64> = (0..200)
            .map(|d| 0.9 * (2.0 * std::f64::consts::PI * (d as f64 - 50.0) / 40.0).cos())
            .collect();
        assert!(margin_at(&c, 50.0, 40).abs() < 1e-9);
        // Every peak but the answer's at half the height: a margin of half the top.
        let lower: Vec<f64> = c
            .iter()
            .enumerate()
            .map(|(d, v)| if (30..=70).contains(&d) { *v } else { 0.5 * v })
            .collect();
        assert!((margin_at(&lower, 50.0, 40) - 0.45).abs() < 1e-9);
        let m = PeriodMargin {
            period: Period {
                lag: 40,
                self_zncc: 0.9,
            },
            margin: -0.1,
            widened: None,
            confirmed: false,
        };
        assert_eq!(m.scale(), 0.0);
    }
}
