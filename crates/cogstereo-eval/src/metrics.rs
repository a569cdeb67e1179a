//! Metric definitions. Rates are percentages.
//!
//! For a set of query windows with ground-truth disparities `gt_i` and predictions `d_i`, the
//! absolute error is `e_i = |d_i - gt_i|` and
//! - bad-t = 100 * #{ e_i > t } / n for t = 1, 2, 4 px;
//! - MAE = mean e_i, median AE = median e_i;
//! - explained = 100 * mean over windows of the share of the window's valid ground-truth pixels
//!   within [`CORRECT_PX`] of `d_i` (a partial view is explained only in part);
//! - the possibility AUC is the ROC AUC of the reported possibility at separating correct
//!   (`e_i <= CORRECT_PX`) from wrong matches, see [`roc_auc`].

use serde::Serialize;

/// A match, or a pixel, is correct when its error is at most this (px).
pub const CORRECT_PX: f64 = 2.0;
/// The bad-t thresholds reported (px).
pub const BAD_THRESHOLDS: [f64; 3] = [1.0, 2.0, 4.0];
/// Fractions are reported as percentages.
const PERCENT: f64 = 100.0;

/// The q-quantile (q in [0, 1]) of sorted values, interpolating linearly between neighbours
/// (NumPy's default); `None` when empty.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let pos = q.clamp(0.0, 1.0) * last as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64))
}

/// Sorts a copy (NaN last) and takes [`quantile_sorted`].
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile_sorted(&v, q)
}

/// The median (the mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> Option<f64> {
    quantile(values, 0.5)
}

/// Arithmetic mean; `None` when empty.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Mean and sample standard deviation (n - 1; 0 for a single value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

impl MeanStd {
    /// `None` when `values` is empty.
    pub fn of(values: &[f64]) -> Option<Self> {
        let m = mean(values)?;
        let n = values.len();
        let std = if n > 1 {
            (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Self { mean: m, std })
    }
}

/// Share (percent) of a window's valid ground-truth pixels within `tolerance` of `predicted`.
pub fn explained_share(gt_pixels: &[f64], predicted: f64, tolerance: f64) -> Option<f64> {
    if gt_pixels.is_empty() {
        return None;
    }
    let within = gt_pixels.iter().filter(|g| (*g - predicted).abs() <= tolerance).count();
    Some(PERCENT * within as f64 / gt_pixels.len() as f64)
}

/// One window's prediction beside its ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowScore {
    /// |predicted - gt| in px.
    pub error: f64,
    /// The window's [`explained_share`], percent.
    pub explained: f64,
}

/// Error metrics of a set of windows, as in the module doc. Rates are percentages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorMetrics {
    pub bad1: f64,
    pub bad2: f64,
    pub bad4: f64,
    pub mae: f64,
    pub median_ae: f64,
    pub explained: f64,
}

impl ErrorMetrics {
    /// `None` for an empty set.
    pub fn of(scores: &[WindowScore]) -> Option<Self> {
        let errors: Vec<f64> = scores.iter().map(|s| s.error).collect();
        let explained: Vec<f64> = scores.iter().map(|s| s.explained).collect();
        let bad = |t: f64| PERCENT * errors.iter().filter(|e| **e > t).count() as f64 / errors.len() as f64;
        let [t1, t2, t4] = BAD_THRESHOLDS;
        Some(Self {
            bad1: bad(t1),
            bad2: bad(t2),
            bad4: bad(t4),
            mae: mean(&errors)?,
            median_ae: median(&errors)?,
            explained: mean(&explained)?,
        })
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.bad1,
            self.bad2,
            self.bad4,
            self.mae,
            self.median_ae,
            self.explained,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Ranks (1-based) of `values`, tied values sharing the mean of their ranks (midrank).
fn midranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        // Positions i..=j (0-based) hold ranks i+1..=j+1; their mean:
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = rank;
        }
        i = j + 1;
    }
    ranks
}

/// ROC AUC of `scores` at ranking the positives above the negatives: the probability that a
/// random positive scores higher than a random negative, ties counting one half (the
/// Mann-Whitney U with midranks). `None` unless both classes are present.
pub fn roc_auc(positives: &[f64], negatives: &[f64]) -> Option<f64> {
    let (np, nn) = (positives.len(), negatives.len());
    if np == 0 || nn == 0 {
        return None;
    }
    let all: Vec<f64> = positives.iter().chain(negatives).copied().collect();
    let ranks = midranks(&all);
    let rank_sum: f64 = ranks[..np].iter().sum();
    let u = rank_sum - (np * (np + 1)) as f64 / 2.0;
    Some(u / (np as f64 * nn as f64))
}

/// ROC AUC of a score at telling `correct` items from the others.
pub fn auc_by_label(scores: &[f64], correct: &[bool]) -> Option<f64> {
    let pick = |want: bool| -> Vec<f64> {
        scores
            .iter()
            .zip(correct)
            .filter(|(_, c)| **c == want)
            .map(|(s, _)| *s)
            .collect()
    };
    roc_auc(&pick(true), &pick(false))
}

/// A rate in percent: `hits` of `total`; `None` when `total` is 0.
pub fn percent(hits: usize, total: usize) -> Option<f64> {
    (total > 0).then(|| PERCENT * hits as f64 / total as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ws(errors: &[f64]) -> Vec<WindowScore> {
        errors
            .iter()
            .map(|&error| WindowScore { error, explained: 50.0 })
            .collect()
    }

    #[test]
    fn bad_rates_and_errors_by_definition() {
        // Errors 0.5, 1.5, 3, 10: bad-1 = 3/4, bad-2 = 2/4, bad-4 = 1/4 (strictly greater).
        let m = ErrorMetrics::of(&ws(&[0.5, 1.5, 3.0, 10.0])).unwrap();
        assert_eq!((m.bad1, m.bad2, m.bad4), (75.0, 50.0, 25.0));
        assert_eq!(m.mae, 3.75);
        assert_eq!(m.median_ae, 2.25);
        assert_eq!(m.explained, 50.0);
        // An error of exactly 2 is not bad-2.
        assert_eq!(ErrorMetrics::of(&ws(&[2.0])).unwrap().bad2, 0.0);
        assert!(ErrorMetrics::of(&[]).is_none());
    }

    #[test]
    fn explained_counts_pixels_within_two() {
        // A partial view: half the window at 10, half at 30; predicting 11 explains half.
        let gt = [10.0, 10.0, 30.0, 30.0];
        assert_eq!(explained_share(&gt, 11.0, CORRECT_PX), Some(50.0));
        assert_eq!(explained_share(&gt, 20.0, CORRECT_PX), Some(0.0));
        assert_eq!(explained_share(&[], 1.0, CORRECT_PX), None);
    }

    #[test]
    fn quantiles_interpolate_like_numpy() {
        let v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(median(&v), Some(2.5));
        // np.percentile([1,2,3,4], 10) = 1.3, 90 -> 3.7
        assert!((quantile(&v, 0.1).unwrap() - 1.3).abs() < 1e-12);
        assert!((quantile(&v, 0.9).unwrap() - 3.7).abs() < 1e-12);
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn roc_auc_on_a_hand_computed_case() {
        // Positives 0.9, 0.6, 0.4; negatives 0.7, 0.4, 0.1. Pairs (p > n): 0.9 beats 3, 0.6
        // beats 2, 0.4 beats 1 and ties 1: (3 + 2 + 1 + 0.5) / 9.
        let auc = roc_auc(&[0.9, 0.6, 0.4], &[0.7, 0.4, 0.1]).unwrap();
        assert!((auc - 6.5 / 9.0).abs() < 1e-12, "{auc}");
        assert_eq!(roc_auc(&[1.0], &[0.0]), Some(1.0));
        assert_eq!(roc_auc(&[0.0], &[1.0]), Some(0.0));
        // All tied: 0.5.
        assert_eq!(roc_auc(&[0.98, 0.98], &[0.98]), Some(0.5));
        assert_eq!(roc_auc(&[1.0], &[]), None);
        let auc = auc_by_label(
            &[0.9, 0.7, 0.6, 0.4, 0.4, 0.1],
            &[true, false, true, true, false, false],
        )
        .unwrap();
        assert!((auc - 6.5 / 9.0).abs() < 1e-12);
    }

    #[test]
    fn mean_and_sample_std() {
        let m = MeanStd::of(&[1.0, 3.0]).unwrap();
        assert_eq!(m.mean, 2.0);
        assert!((m.std - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(MeanStd::of(&[5.0]).unwrap().std, 0.0);
        assert_eq!(percent(1, 4), Some(25.0));
        assert_eq!(percent(0, 0), None);
    }
}
