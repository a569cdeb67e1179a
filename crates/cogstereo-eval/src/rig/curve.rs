//! A window's cost curve along its rectified row: what the ZNCC of a wrong-and-accepted window
//! looks like, to tell a periodic ambiguity (equal peaks a pattern period apart) from a plain
//! mismatch, and whether a larger support breaks the period.

use cogstereo::geometry::StereoRig;
use cogstereo::matching::zncc::{zncc_along_rows, GreyIntegral};
use cogstereo::{ColorImage, Rect};
use serde::Serialize;

/// Peaks within this much ZNCC of the best are "equal": the curve alone cannot choose.
pub const EQUAL_PEAK: f64 = 0.05;
/// The pattern's period is the first peak of the window's self-correlation along the row that
/// reaches this ZNCC.
pub const PERIOD_MIN_SELF: f64 = 0.3;
/// The curve's peaks listed, best first.
pub const LISTED_PEAKS: usize = 6;
/// The larger supports measured, as multiples of the window's side, centred on it.
pub const WIDER_SUPPORTS: [usize; 2] = [2, 4];

/// A local maximum of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    pub disparity: usize,
    pub zncc: f64,
}

/// The curve of a larger support centred on the window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WiderSupport {
    pub side: usize,
    pub best: Peak,
    /// Peaks within [`EQUAL_PEAK`] of the best, the best included.
    pub equal_peaks: usize,
}

/// The ZNCC along the rows ([`zncc_along_rows`]) of a window against the right image at every
/// disparity scanned, read at the answer and at the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostCurve {
    /// The truth's disparity in the rectified pair.
    pub truth_disparity: f64,
    /// The curve's highest peak.
    pub best: Peak,
    /// The curve at the answer's and at the truth's disparity (best within 1 px).
    pub at_answer: f64,
    pub at_truth: f64,
    /// The pattern's period along the row in pixels (the window's self-correlation), if any.
    pub period: Option<f64>,
    /// (answer - truth) / period.
    pub periods_off: Option<f64>,
    /// Peaks within [`EQUAL_PEAK`] of the best, the best included: 2 or more is a periodic curve.
    pub equal_peaks: usize,
    /// The highest peaks, best first.
    pub peaks: Vec<Peak>,
    pub wider: Vec<WiderSupport>,
}

/// The grey levels of a rectified pair with their summed-area tables.
pub struct GreyPair {
    pub left: GreyIntegral,
    pub right: GreyIntegral,
    pub width: usize,
    pub height: usize,
}

impl GreyPair {
    pub fn new(left: &ColorImage, right: &ColorImage) -> Self {
        let grey = |img: &ColorImage| GreyIntegral::new(img.grey(), img.width(), img.height());
        Self {
            left: grey(left),
            right: grey(right),
            width: left.width(),
            height: left.height(),
        }
    }
}

/// The disparity of depth `z` on a rectified rig: f B / Z - (cx1 - cx0).
pub fn disparity_of(rig: &StereoRig, z: f64) -> f64 {
    rig.left.fx() * rig.baseline() / z - (rig.right.cx() - rig.left.cx())
}

/// `curve[d]`: `tpl` of `a` against `b`'s window `d` px to its left, for `d` up to `max_d` while
/// that window is inside.
fn curve(a: &GreyIntegral, tpl: Rect, b: &GreyIntegral, max_d: usize) -> Vec<f64> {
    (0..=max_d.min(tpl.x))
        .map(|d| zncc_along_rows(a, tpl, b, Rect { x: tpl.x - d, ..tpl }))
        .collect()
}

/// The local maxima of `c`, best first.
fn peaks(c: &[f64]) -> Vec<Peak> {
    let mut out: Vec<Peak> = (0..c.len())
        .filter(|&d| (d == 0 || c[d] > c[d - 1]) && (d + 1 == c.len() || c[d] >= c[d + 1]))
        .map(|d| Peak {
            disparity: d,
            zncc: c[d],
        })
        .collect();
    out.sort_by(|p, q| q.zncc.total_cmp(&p.zncc));
    out
}

fn equal_to_best(peaks: &[Peak]) -> usize {
    peaks.first().map_or(0, |best| {
        peaks.iter().filter(|p| p.zncc >= best.zncc - EQUAL_PEAK).count()
    })
}

/// The best of `c` within 1 px of `d`.
fn near(c: &[f64], d: f64) -> f64 {
    let d = d.round();
    (-1..=1)
        .filter_map(|k| usize::try_from(d as i64 + k).ok())
        .filter_map(|i| c.get(i).copied())
        .fold(f64::NAN, f64::max)
}

/// The window of side `side` centred on `r`, moved inside a `width` x `height` image.
fn centred(r: Rect, side: usize, width: usize, height: usize) -> Option<Rect> {
    if side > width || side > height {
        return None;
    }
    let at = |c: usize, len: usize, limit: usize| (c + len / 2).saturating_sub(side / 2).min(limit - side);
    Some(Rect::new(at(r.x, r.w, width), at(r.y, r.h, height), side, side))
}

impl CostCurve {
    /// The curve of `rect` (in the rectified left image) over `0..=max_d`.
    pub fn measure(pair: &GreyPair, rect: Rect, max_d: usize, answer: f64, truth_disparity: f64) -> Self {
        let (left, right) = (&pair.left, &pair.right);
        let c = curve(left, rect, right, max_d);
        let all = peaks(&c);
        // The window against its own image: the first strong peak past the start is the period.
        let own = curve(left, rect, left, max_d);
        let period = peaks(&own)
            .into_iter()
            .filter(|p| p.disparity >= 2 && p.zncc >= PERIOD_MIN_SELF)
            .map(|p| p.disparity)
            .min()
            .map(|d| d as f64);
        let wider = WIDER_SUPPORTS
            .iter()
            .filter_map(|k| centred(rect, rect.w * k, pair.width, pair.height))
            .filter_map(|r| {
                let p = peaks(&curve(left, r, right, max_d));
                Some(WiderSupport {
                    side: r.w,
                    best: *p.first()?,
                    equal_peaks: equal_to_best(&p),
                })
            })
            .collect();
        Self {
            truth_disparity,
            best: all.first().copied().unwrap_or(Peak {
                disparity: 0,
                zncc: 0.0,
            }),
            at_answer: near(&c, answer),
            at_truth: near(&c, truth_disparity),
            period,
            periods_off: period.map(|p| (answer - truth_disparity) / p),
            equal_peaks: equal_to_best(&all),
            peaks: all.into_iter().take(LISTED_PEAKS).collect(),
            wider,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 200 x 140 vertical stripes of period 16 px; the right view shifted by 5 px.
    fn stripes() -> GreyPair {
        let (w, h) = (200, 140);
        let view = |shift: usize| {
            let g = (0..w * h)
                .map(|i| {
                    if ((i % w + shift) / 8).is_multiple_of(2) {
                        40.0
                    } else {
                        200.0
                    }
                })
                .collect();
            GreyIntegral::new(g, w, h)
        };
        GreyPair {
            left: view(0),
            right: view(5),
            width: w,
            height: h,
        }
    }

    #[test]
    fn a_periodic_window_has_equal_peaks_a_period_apart() {
        let rect = Rect::new(120, 50, 32, 32);
        let c = CostCurve::measure(&stripes(), rect, 60, 21.0, 5.0);
        assert_eq!(c.period, Some(16.0));
        assert!(c.equal_peaks >= 3, "{c:?}");
        assert_eq!(c.periods_off, Some(1.0));
        assert!((c.at_answer - c.at_truth).abs() < 1e-6 && c.at_truth > 0.99, "{c:?}");
        assert!(c.peaks.iter().any(|p| p.disparity == 5) && c.peaks.iter().any(|p| p.disparity == 21));
        // The stripes fill the image: no larger support breaks the period.
        assert_eq!(c.wider.len(), 2, "{:?}", c.wider);
        assert!(c.wider.iter().all(|w| w.equal_peaks >= 2), "{:?}", c.wider);
    }

    #[test]
    fn larger_supports_are_centred_and_kept_inside() {
        let r = Rect::new(120, 50, 32, 32);
        assert_eq!(centred(r, 64, 200, 140), Some(Rect::new(104, 34, 64, 64)));
        assert_eq!(centred(r, 128, 200, 140), Some(Rect::new(72, 2, 128, 128)));
        assert_eq!(centred(r, 256, 200, 140), None);
        assert_eq!(
            centred(Rect::new(0, 0, 10, 10), 20, 200, 140),
            Some(Rect::new(0, 0, 20, 20))
        );
    }
}
