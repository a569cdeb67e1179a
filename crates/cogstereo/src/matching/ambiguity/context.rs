//! The larger supports an ambiguous or weak window is looked at again over (see the parent
//! module's "More context"): the adaptive-window remedy.

use super::{AmbiguityConfig, CONTEXT_REFINE_PX, FULL_MARGIN, SURE_ZNCC};
use crate::Rect;

/// The window of `rect` grown `factor` times around its centre, clipped to a `width` x `height`
/// image and to columns from `min_x` (so that every candidate disparity up to `min_x` keeps the
/// right support inside the right image). It always holds `rect` when `min_x <= rect.x`.
pub(crate) fn grown_support(rect: Rect, factor: usize, min_x: usize, width: usize, height: usize) -> Rect {
    let (gx, gy) = (
        factor.saturating_sub(1) * rect.w / 2,
        factor.saturating_sub(1) * rect.h / 2,
    );
    let x0 = rect.x.saturating_sub(gx).max(min_x.min(rect.x));
    let y0 = rect.y.saturating_sub(gy);
    let x1 = (rect.right() + gx).min(width).max(rect.right());
    let y1 = (rect.bottom() + gy).min(height).max(rect.bottom());
    Rect::new(x0, y0, x1 - x0, y1 - y0)
}

/// Where a window lies, and its ZNCC over any support: what [`super::decide`] needs to look at an
/// ambiguous window again over a larger support.
pub(crate) struct Context<'a> {
    /// The window, in the left image.
    pub rect: Rect,
    /// The left image's size.
    pub width: usize,
    pub height: usize,
    /// The ZNCC of a left support against the right support `d` pixels to its left (that support
    /// inside the right image).
    pub zncc: &'a dyn Fn(Rect, usize) -> f64,
    /// The same along the rows ([`crate::matching::zncc::zncc_along_rows`]), for the margin.
    pub zncc_along_rows: &'a dyn Fn(Rect, usize) -> f64,
}

/// What a larger support says of the candidates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Verdict {
    /// Index of the candidate it picks.
    pub pick: usize,
    /// Its ZNCC along the rows over the best other candidate's (the plain ZNCC's without
    /// [`AmbiguityConfig::margin_along_rows`]).
    pub margin: f64,
    /// The growth factor.
    pub factor: usize,
}

/// The candidates over supports twice, then four times the window's side (see the config):
/// the last verdict of a support that still correlates at [`SURE_ZNCC`] at its best; growing
/// stops at a support that does not (it straddles depths) or at a margin of [`FULL_MARGIN`].
pub(super) fn look_wider(ctx: &Context, cands: &[usize], cfg: &AmbiguityConfig) -> Option<Verdict> {
    let reach = cands.iter().max()? + CONTEXT_REFINE_PX;
    let mut verdict = None;
    for k in 1..=cfg.context_doublings {
        let factor = 1usize << k;
        let support = grown_support(ctx.rect, factor, reach, ctx.width, ctx.height);
        let best_of = |c: usize| {
            let lo = c.saturating_sub(CONTEXT_REFINE_PX);
            (lo..=(c + CONTEXT_REFINE_PX).min(support.x))
                .map(|d| (d, (ctx.zncc)(support, d)))
                .fold((c, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b })
        };
        let found: Vec<(usize, f64)> = cands.iter().map(|&c| best_of(c)).collect();
        let scores: Vec<f64> = found.iter().map(|x| x.1).collect();
        // The margin along the rows, at each candidate's best position, as on the window.
        let rows: Vec<f64> = if cfg.margin_along_rows {
            found
                .iter()
                .map(|&(d, v)| {
                    if v.is_finite() {
                        (ctx.zncc_along_rows)(support, d)
                    } else {
                        v
                    }
                })
                .collect()
        } else {
            scores.clone()
        };
        let (pick, best) = scores
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |b, (i, v)| if v > b.1 { (i, v) } else { b });
        if best.is_nan() || best < SURE_ZNCC {
            break;
        }
        let rival = super::super::best_other(&rows, pick);
        let margin = rows[pick] - rival;
        verdict = Some(Verdict { pick, margin, factor });
        if margin >= FULL_MARGIN {
            break;
        }
    }
    verdict
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grown_support_stays_in_the_image_and_keeps_the_candidates() {
        let r = Rect::new(100, 10, 20, 20);
        assert_eq!(grown_support(r, 2, 0, 300, 200), Rect::new(90, 0, 40, 40));
        assert_eq!(grown_support(r, 4, 95, 300, 200), Rect::new(95, 0, 55, 60));
        assert_eq!(grown_support(r, 4, 0, 125, 35), Rect::new(70, 0, 55, 35));
        // A candidate beyond the window's own column cannot shrink it.
        assert_eq!(grown_support(r, 2, 150, 300, 200).x, 100);
    }
}
