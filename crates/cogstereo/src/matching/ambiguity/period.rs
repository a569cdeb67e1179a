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
//! - **Whatever in the support breaks the period picks the answer.** The window is widened along
//!   its row, by one period then two, to the left, to the right and both ways: a support that
//!   reaches the pattern's end (a board's edge, other texture) holds something that matches at one
//!   candidate only. The support whose candidates part most picks, when they part more than on
//!   the window.
//! - **The window's own margin must be clear.** The answer's margin is the window's ZNCC along
//!   the rows at the answer over the best peak at least half a period away; the possibility is
//!   scaled by its share of [`PERIOD_MARGIN`] ([`PeriodMargin::scale`]), 0 for an answer that is
//!   not the window's best peak, whatever the votes say. A break that only a wider support sees
//!   moves the answer, not its possibility: the break may lie at another depth (the wall behind a
//!   board), and one period of the pattern may match it as well as the truth does.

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
}

impl PeriodMargin {
    /// The period's term of the possibility: the margin's share of [`PERIOD_MARGIN`], in 0..=1.
    pub fn scale(&self) -> f64 {
        (self.margin / PERIOD_MARGIN).clamp(0.0, 1.0)
    }
}

/// The best of `curve` within 1 px of `d`; `-inf` without a score.
fn near(curve: &[f64], d: f64) -> f64 {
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
    };
    let Some((rect, width, score)) = along_row else {
        return (disparity, result);
    };
    // The answer's own candidate: the one whose lobe holds it, else the answer itself.
    let at = disparity.round().max(0.0) as usize;
    let mut all = cands.clone();
    let own = cands
        .iter()
        .position(|&c| {
            let (a, b) = lobe(answer_curve, c, LOBE_NOISE);
            (a..=b).contains(&at)
        })
        .unwrap_or_else(|| {
            all.push(at);
            all.len() - 1
        });
    if all.len() < 2 {
        return (disparity, result);
    }
    if let Some((pick, margin, factor)) = widest_verdict(rect, width, period.lag, &all, score) {
        if margin > result.margin && pick != own {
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
        };
        assert_eq!(m.scale(), 0.0);
    }
}
