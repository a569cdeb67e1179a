//! What the recognition evaluation reports: closed-set and one-class metrics, and the
//! reliability diagram of the decided label's possibility.

use super::RELIABILITY_BINS;
use crate::metrics::{percent, MeanStd};
use crate::Named;
use serde::Serialize;

/// Closed-set metrics of a method (percentages).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClosedSetMetrics {
    /// The decided label (the three answers: identified, or the nearest label when uncertain).
    pub accuracy: MeanStd,
    /// Answered unknown.
    pub rejected: f64,
    pub accuracy_forced: f64,
    /// The cognizers' three answers: the share identified and the accuracy on those; `None` for
    /// the baselines.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identified: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy_identified: Option<f64>,
    /// Expected calibration error of the forced label's confidence (points): the mean over
    /// [`RELIABILITY_BINS`] bins of |accuracy - mean confidence|, weighted by the bins' counts;
    /// `None` without a calibration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration_error: Option<f64>,
    /// The same of the decided label's possibility (Eq. 19), binned the same way.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub possibility_calibration_error: Option<f64>,
}

/// One bin of a reliability diagram: the vectors whose confidence (or possibility) lies in
/// `[from, to)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReliabilityBin {
    pub from: f64,
    pub to: f64,
    pub count: usize,
    /// Mean confidence and accuracy (percent) of the bin's vectors; `None` when empty.
    pub mean_confidence: Option<f64>,
    pub accuracy: Option<f64>,
}

/// Counts of one bin: vectors, their summed possibility, the correct ones.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BinCounts {
    pub(super) count: usize,
    pub(super) possibility: f64,
    pub(super) correct: usize,
}

/// The bin of possibility `p` (1 falls in the last).
pub(super) fn bin_of(p: f64) -> usize {
    ((p * RELIABILITY_BINS as f64) as usize).min(RELIABILITY_BINS - 1)
}

/// The diagram and the expected calibration error (points) of summed bin counts; `None`
/// without decided vectors.
pub(super) fn reliability(bins: &[BinCounts; RELIABILITY_BINS]) -> (Vec<ReliabilityBin>, Option<f64>) {
    let total: usize = bins.iter().map(|b| b.count).sum();
    let width = 1.0 / RELIABILITY_BINS as f64;
    let mut error = 0.0;
    let diagram = bins
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let mean = (b.count > 0).then(|| b.possibility / b.count as f64);
            let accuracy = percent(b.correct, b.count);
            if let (Some(m), Some(a)) = (mean, accuracy) {
                error += b.count as f64 / total as f64 * (a - 100.0 * m).abs();
            }
            ReliabilityBin {
                from: i as f64 * width,
                to: (i + 1) as f64 * width,
                count: b.count,
                mean_confidence: mean,
                accuracy,
            }
        })
        .collect();
    (diagram, (total > 0).then_some(error))
}

/// One-class metrics of a method, means over draws; rates in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OneClassMetrics {
    pub tpr: Option<f64>,
    pub fpr: Option<f64>,
    pub auc: Option<f64>,
    pub auc_negatives: Option<f64>,
}

/// A method's metrics in either mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RecognitionMetrics {
    ClosedSet(ClosedSetMetrics),
    OneClass(OneClassMetrics),
}

impl RecognitionMetrics {
    /// Whether every reported number is finite (`null` allowed).
    pub fn is_finite(&self) -> bool {
        match self {
            RecognitionMetrics::ClosedSet(m) => [m.accuracy.mean, m.accuracy.std, m.rejected, m.accuracy_forced]
                .iter()
                .chain(m.identified.iter())
                .chain(m.accuracy_identified.iter())
                .chain(m.calibration_error.iter())
                .all(|v| v.is_finite()),
            RecognitionMetrics::OneClass(m) => [m.tpr, m.fpr, m.auc, m.auc_negatives]
                .iter()
                .flatten()
                .all(|v| v.is_finite()),
        }
    }
}

/// The recognition evaluation, in the JSON form of the issue.
#[derive(Debug, Clone, Serialize)]
pub struct RecognitionReport {
    pub dataset: String,
    pub shots: usize,
    pub draws: usize,
    pub default_method: String,
    /// The learnt label in one-class mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_class: Option<String>,
    pub methods: Named<RecognitionMetrics>,
    /// Closed set: each cognition method's reliability diagram of the decided label's
    /// possibility over every draw.
    pub reliability: Named<Vec<ReliabilityBin>>,
    /// For the report (not in the JSON): the feature baselines' features.
    #[serde(skip)]
    pub baseline_features: String,
    /// Negative crops used (not in the JSON).
    #[serde(skip)]
    pub negatives: usize,
}
