//! Voting matching: the inverse process made robust to partial views, as stages in the order the
//! data flows.
//!
//! 1. **Tables** ([`super::ScanImage`]): each image's six time-domain matrices and grey
//!    summed-area tables, built once per image.
//! 2. **Votes** ([`votes::vote`]): every pixel of the left window votes for its own disparity (a
//!    six-channel ZNCC of its 7 x 7 sub-sample, left-right checked, sub-pixel); the votes of the
//!    window and of its centre make a [`Ballot`].
//! 3. **The window's answer** ([`super::ambiguity`]): the votes' median, or the window's own ZNCC
//!    curve where the votes are a minority or see only sensor noise, and the answer's margin over
//!    its rivals.
//! 4. **Its evidence** ([`Evidence`]): the named terms of the possibility, each measured once.
//! 5. **The possibility** ([`Evidence::possibility`]): the terms combined, in one place.

pub(crate) mod ballot;
mod possibility;
#[cfg(test)]
mod reference;
pub(crate) mod votes;

use super::ambiguity::{
    self, context::Context, period, AmbiguityConfig, Answer, Votes, WindowCurves, CONTEXT_DOUBLINGS,
};
use super::texture::{TextureConfig, RIVAL_WEIGHT};
use super::zncc::{self, GreyIntegral};
use super::{Ablation, Ablations, Match, MatchMethod, StereoMatcher};
use crate::recognition::Possibility;
use crate::Rect;
use ballot::Ballot;
pub(crate) use possibility::{Evidence, TextureTerms};
use votes::VoteParams;

/// Votes within this many pixels of the window's disparity support it: slanted surfaces spread
/// their votes, and 3 px ranks correct windows best (docs/EVALUATION.md, `voting-support-1px`).
pub(crate) const SUPPORT_PX: f64 = 3.0;
/// The support of the ablation [`Ablation::NarrowSupport`].
const NARROW_SUPPORT_PX: f64 = 1.0;
/// Sub-sample radii of the ablations [`Ablation::SmallSubSamples`] and [`Ablation::LargeSubSamples`].
const SMALL_SUPPORT_RADIUS: usize = 2;
const LARGE_SUPPORT_RADIUS: usize = 5;
/// A median disparity within this of a range cut short by the left border is not trusted
/// (unless it is within this of 0, the range's own near end).
const BORDER_CUT_PX: f64 = 1.0;

/// The voting matcher's settings: the default's, with the ablations of [`Ablations`] switched
/// back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VotingConfig {
    /// How each pixel votes.
    pub votes: VoteParams,
    /// Votes this close to a disparity support it.
    pub support_px: f64,
    /// The window's ZNCC evidence and its margin; `None`: the votes alone.
    pub window: Option<AmbiguityConfig>,
    /// Where the votes are a minority, the support is at most the centre's.
    pub centre_support: bool,
    /// The texture terms; `None`: none.
    pub texture: Option<TextureConfig>,
}

impl VotingConfig {
    /// The default voting with `ablations` switched back.
    pub fn ablated(ablations: Ablations) -> Self {
        let has = |a: Ablation| ablations.has(a);
        let defaults = VoteParams::default();
        let votes = VoteParams {
            support_radius: if has(Ablation::SmallSubSamples) {
                SMALL_SUPPORT_RADIUS
            } else if has(Ablation::LargeSubSamples) {
                LARGE_SUPPORT_RADIUS
            } else {
                defaults.support_radius
            },
            gradient_weight: if has(Ablation::Colour) {
                0.0
            } else {
                defaults.gradient_weight
            },
            // No left-right disagreement exceeds `usize::MAX`: the check is off.
            lr_tolerance: if has(Ablation::Bare) {
                usize::MAX
            } else {
                defaults.lr_tolerance
            },
            fill: !(has(Ablation::Bare) || has(Ablation::NoFill)),
            ..defaults
        };
        let window = (!has(Ablation::VotesOnly)).then(|| AmbiguityConfig {
            context_doublings: if has(Ablation::NoContext) { 0 } else { CONTEXT_DOUBLINGS },
            centre_agreement: !has(Ablation::NoCentre),
            voted_peak: has(Ablation::VotedPeak),
            margin_along_rows: !has(Ablation::PlainMargin),
            sure_margin: !has(Ablation::WeakMargin),
            curve_support: !has(Ablation::NoiseSupport),
            period: !has(Ablation::NoPeriod),
        });
        let texture = (!has(Ablation::NoTexture)).then(|| TextureConfig {
            rival_weight: if has(Ablation::Rival) { RIVAL_WEIGHT } else { 0.0 },
            window_at_noise_floor: !has(Ablation::NoiseVotes),
        });
        Self {
            votes,
            support_px: if has(Ablation::NarrowSupport) {
                NARROW_SUPPORT_PX
            } else {
                SUPPORT_PX
            },
            window,
            centre_support: !has(Ablation::WindowSupport),
            texture,
        }
    }
}

impl Default for VotingConfig {
    fn default() -> Self {
        Self::ablated(Ablations::NONE)
    }
}

/// A grey correlation of a left window and a right one.
type Score = fn(&GreyIntegral, Rect, &GreyIntegral, Rect) -> f64;

impl StereoMatcher<'_> {
    /// Voting matching of `rect` over disparities up to `range`, stage by stage (see the module
    /// docs). With no surviving vote the ZNCC baseline answers, with possibility 0.
    pub(super) fn voting(&self, rect: Rect, range: usize) -> Match {
        let max_d = range.min(rect.x + rect.w - 1);
        let Some(ballot) = self.ballot(rect, max_d) else {
            let mut m = self.zncc(rect, range);
            m.method = MatchMethod::Voting;
            m.possibility = Possibility(0.0);
            m.accepted = false;
            return m;
        };
        let contrast = self.contrast(rect);
        let answer = self.answer(rect, max_d, &ballot, contrast);
        let d = answer.disparity.clamp(0.0, rect.x as f64);
        let evidence = self.evidence(rect, range, &ballot, &answer, d, contrast);
        let p = evidence.possibility();
        Match {
            rect,
            match_rect: Rect {
                x: rect.x - d.round() as usize,
                ..rect
            },
            disparity: d,
            possibility: p,
            accepted: p.0 >= self.config.accept,
            method: MatchMethod::Voting,
            winner: None,
            agree: None,
            at_range_edge: false,
            margin: answer.margin,
            contrast,
        }
    }

    /// Stage 2: the votes of `rect`'s pixels over disparities `0..=max_d`; `None` without any.
    pub(super) fn ballot(&self, rect: Rect, max_d: usize) -> Option<Ballot> {
        let (w, h) = (self.left.img.width(), self.left.img.height());
        let matrices = votes::Matrices {
            left: self.left.matrices.all(),
            right: self.right.matrices.all(),
            width: w,
            height: h,
        };
        votes::vote(matrices, rect, max_d, &self.voting.votes)
    }

    /// Stage 3: the window's answer from its votes and, unless the votes answer alone, its ZNCC
    /// curves (the one along the rows taken only where a margin is measured on it) and larger
    /// supports; at the noise floor (the window's `contrast`) its own peak may answer.
    fn answer(&self, rect: Rect, max_d: usize, ballot: &Ballot, contrast: Option<f64>) -> Answer {
        let Some(window) = &self.voting.window else {
            return Answer::votes_alone(ballot);
        };
        let curve = self.zncc_curve(rect, max_d);
        let along_rows = || self.curve_of(rect, max_d, zncc::Correlation::AlongRows);
        let curves = if window.margin_along_rows {
            WindowCurves::along_rows(&curve, &along_rows)
        } else {
            WindowCurves::one(&curve)
        };
        // A left support against the right one `d` pixels to its left, by `score`.
        let at = |score: Score, support: Rect, d: usize| {
            let cand = Rect {
                x: support.x - d,
                ..support
            };
            score(self.left.grey(), support, self.right.grey(), cand)
        };
        let zncc = |support: Rect, d: usize| at(zncc::zncc, support, d);
        let zncc_along_rows = |support: Rect, d: usize| at(zncc::zncc_along_rows, support, d);
        let context = Context {
            rect,
            width: self.left.img.width(),
            height: self.left.img.height(),
            zncc: &zncc,
            zncc_along_rows: &zncc_along_rows,
        };
        let votes = Votes {
            ballot,
            support_px: self.voting.support_px,
        };
        let noise_floor = self.voting.texture.is_some_and(|t| t.window_answers(contrast));
        let period = || period::period(&self.self_curve(rect, max_d));
        ambiguity::answer(&votes, &curves, window, noise_floor, Some(&context), &period)
    }

    /// The window's self-correlation along the rows ([`zncc::zncc_along_rows`]) at lags
    /// `0..=max_d`: the window against its own image moved that far along the row, to the left
    /// or to the right, the better of the two where both fit; `-inf` where neither does.
    pub(super) fn self_curve(&self, rect: Rect, max_d: usize) -> Vec<f64> {
        let grey = self.left.grey();
        let width = self.left.img.width();
        let kind = zncc::Correlation::AlongRows;
        // Moved left by each lag up to the image's edge; moved right likewise, scored from the
        // farthest lag back (`right[i]`: lag `right_lags - i`).
        let mut left = vec![0.0; max_d.min(rect.x) + 1];
        zncc::scores_leftward(kind, grey, rect, grey, rect.y, rect.x, &mut left);
        let right_lags = (rect.right() <= width).then(|| max_d.min(width - rect.right()));
        let mut right = vec![0.0; right_lags.map_or(0, |l| l + 1)];
        if let Some(lags) = right_lags {
            zncc::scores_leftward(kind, grey, rect, grey, rect.y, rect.x + lags, &mut right);
        }
        (0..=max_d)
            .map(|lag| {
                let left = left.get(lag).copied();
                let right = right_lags.filter(|&l| lag <= l).map(|l| right[l - lag]);
                match (left, right) {
                    (Some(a), Some(b)) => a.max(b),
                    (a, b) => a.or(b).unwrap_or(f64::NEG_INFINITY),
                }
            })
            .collect()
    }

    /// Stage 4: the terms of the possibility of the answer, at `d` (the answer within the
    /// border); `range` is the range asked for, `contrast` the window's.
    fn evidence(
        &self,
        rect: Rect,
        range: usize,
        ballot: &Ballot,
        answer: &Answer,
        d: f64,
        contrast: Option<f64>,
    ) -> Evidence {
        let cfg = &self.voting;
        let sp = cfg.support_px;
        Evidence {
            support: ballot.support(answer.disparity, sp),
            // A minority's answer must also be the centre's.
            centre_support: (cfg.centre_support && ballot.is_minority()).then(|| ballot.centre_support(d, sp)),
            localisation: answer.localisation,
            texture: cfg.texture.map(|t| TextureTerms {
                rival_weight: t.rival_weight,
                rival_share: ballot.rival_share(d, sp),
                factor: t.factor(contrast),
            }),
            margin_scale: answer.margin_scale(),
            period_scale: answer.period_scale(),
            // A window near the left border cannot be scanned over the whole range: an answer
            // at the cut means the match may lie outside the right image. The border cuts how
            // far a disparity may reach, not how small it is: an answer at the range's own near
            // end (0, far away) is not cut short (a window at x = 0 has nothing else to answer).
            border_cut: rect.x < range && d >= rect.x as f64 - BORDER_CUT_PX && d > BORDER_CUT_PX,
        }
    }
}
