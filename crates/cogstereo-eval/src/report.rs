//! Markdown reports: the same numbers as the JSON, as tables.

use crate::metrics::ErrorMetrics;
use crate::recognition::{RecognitionMetrics, RecognitionReport};
use crate::stereo::{stereo_method, StereoReport};
use std::fmt::Write;

/// Shown for a value that is not defined (an empty split, an AUC without both classes).
const MISSING: &str = "-";

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| MISSING.to_string(), |v| format!("{v:.decimals$}"))
}

/// One split's table: a row per method.
fn split_table(
    out: &mut String,
    report: &StereoReport,
    title: &str,
    count: usize,
    pick: fn(&crate::stereo::MethodReport) -> Option<ErrorMetrics>,
) {
    let _ = writeln!(out, "\n### {title} ({count} windows)\n");
    out.push_str("| method | bad-1 % | bad-2 % | bad-4 % | MAE px | median AE px | explained % |\n");
    out.push_str("|---|---:|---:|---:|---:|---:|---:|\n");
    for (name, m) in &report.methods.0 {
        let e = pick(m);
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} | {} | {} |",
            num(e.map(|e| e.bad1), 1),
            num(e.map(|e| e.bad2), 1),
            num(e.map(|e| e.bad4), 1),
            num(e.map(|e| e.mae), 2),
            num(e.map(|e| e.median_ae), 2),
            num(e.map(|e| e.explained), 1),
        );
    }
}

/// The stereo report: a summary (bad-2 per split, AUC, acceptance, time) and one table per split.
pub fn stereo_markdown(report: &StereoReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "## Stereo: {} ({} windows, {} edge, disparities 0..={})\n",
        report.dataset, report.windows, report.edge_windows, report.max_disparity
    );
    out.push_str("| method | bad-2 all % | bad-2 edge % | bad-2 non-edge % | possibility AUC | accepted % | accepted correct % | ms/window |\n");
    out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (name, m) in &report.methods.0 {
        let marker = if *name == report.default_method {
            " (default)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "| {name}{marker} | {} | {} | {} | {} | {} | {} | {:.2} |",
            num(m.all.map(|e| e.bad2), 1),
            num(m.edge.map(|e| e.bad2), 1),
            num(m.no_edge.map(|e| e.bad2), 1),
            num(m.possibility_auc, 3),
            num(m.accepted, 1),
            num(m.accepted_correct, 1),
            m.ms_per_window
        );
    }
    let non_edge = report.windows - report.edge_windows;
    split_table(&mut out, report, "All windows", report.windows, |m| m.all);
    split_table(&mut out, report, "Edge windows", report.edge_windows, |m| m.edge);
    split_table(&mut out, report, "Non-edge windows", non_edge, |m| m.no_edge);
    out.push_str("\nMethods:\n\n");
    for (name, _) in &report.methods.0 {
        if let Ok(m) = stereo_method(name) {
            let _ = writeln!(out, "- `{name}`: {}", m.summary);
        }
    }
    out
}

/// The recognition report: one table, closed-set or one-class columns.
pub fn recognition_markdown(report: &RecognitionReport) -> String {
    let mut out = String::new();
    match &report.one_class {
        None => {
            let _ = writeln!(
                out,
                "## Recognition: {} (closed set, {} shots per label, {} draws)\n",
                report.dataset, report.shots, report.draws
            );
            out.push_str(
                "| method | accuracy % (mean ± std) | rejected % | accuracy forced % | identified % | accuracy identified % |\n\
                 |---|---:|---:|---:|---:|---:|\n",
            );
        }
        Some(label) => {
            let _ = writeln!(
                out,
                "## Recognition: {} (one class '{label}', {} shots, {} draws, {} negative crops)\n",
                report.dataset, report.shots, report.draws, report.negatives
            );
            out.push_str(
                "| method | TPR % | FPR % | AUC vs other labels | AUC vs negatives |\n|---|---:|---:|---:|---:|\n",
            );
        }
    }
    for (name, m) in &report.methods.0 {
        let marker = if *name == report.default_method {
            " (default)"
        } else {
            ""
        };
        let _ = match m {
            RecognitionMetrics::ClosedSet(c) => writeln!(
                out,
                "| {name}{marker} | {:.1} ± {:.1} | {:.1} | {:.1} | {} | {} |",
                c.accuracy.mean,
                c.accuracy.std,
                c.rejected,
                c.accuracy_forced,
                num(c.identified, 1),
                num(c.accuracy_identified, 1)
            ),
            RecognitionMetrics::OneClass(o) => writeln!(
                out,
                "| {name}{marker} | {} | {} | {} | {} |",
                num(o.tpr, 1),
                num(o.fpr, 1),
                num(o.auc, 3),
                num(o.auc_negatives, 3)
            ),
        };
    }
    let _ = writeln!(
        out,
        "\nBaselines use {}; `1nn-pixels` uses raw pixels at the same size.",
        report.baseline_features
    );
    if let Some(bins) = report.reliability.get(&report.default_method) {
        let error = match report.methods.get(&report.default_method) {
            Some(RecognitionMetrics::ClosedSet(c)) => num(c.calibration_error, 1),
            _ => MISSING.to_string(),
        };
        let _ = writeln!(
            out,
            "\nReliability of `{}` (the nearest label's confidence; calibration error {error} points):\n\n\
             | confidence | vectors | mean confidence | accuracy % |\n|---|---:|---:|---:|",
            report.default_method
        );
        for b in bins.iter().filter(|b| b.count > 0) {
            let _ = writeln!(
                out,
                "| {:.1}-{:.1} | {} | {} | {} |",
                b.from,
                b.to,
                b.count,
                num(b.mean_confidence, 3),
                num(b.accuracy, 1)
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::MeanStd;
    use crate::recognition::ClosedSetMetrics;
    use crate::stereo::MethodReport;
    use crate::Named;

    #[test]
    fn stereo_tables_hold_every_method_and_split() {
        let e = ErrorMetrics {
            bad1: 10.0,
            bad2: 5.0,
            bad4: 2.5,
            mae: 1.25,
            median_ae: 0.5,
            explained: 90.0,
        };
        let m = MethodReport {
            all: Some(e),
            edge: None,
            no_edge: Some(e),
            ms_per_window: 1.5,
            possibility_auc: Some(0.75),
            accepted: Some(50.0),
            accepted_correct: None,
        };
        let r = StereoReport {
            dataset: "d".into(),
            windows: 4,
            default_method: "zncc".into(),
            methods: Named(vec![("zncc".into(), m)]),
            edge_windows: 0,
            max_disparity: 64,
        };
        let md = stereo_markdown(&r);
        assert!(
            md.contains("| zncc (default) | 5.0 | - | 5.0 | 0.750 | 50.0 | - | 1.50 |"),
            "{md}"
        );
        assert!(md.contains("### Edge windows (0 windows)"));
        assert!(md.contains("| zncc | 10.0 | 5.0 | 2.5 | 1.25 | 0.50 | 90.0 |"));
    }

    #[test]
    fn recognition_table() {
        let c = ClosedSetMetrics {
            accuracy: MeanStd { mean: 91.26, std: 1.5 },
            rejected: 2.0,
            accuracy_forced: 93.0,
            identified: Some(90.0),
            accuracy_identified: None,
            calibration_error: Some(4.0),
            possibility_calibration_error: Some(20.0),
        };
        let r = RecognitionReport {
            dataset: "digits".into(),
            shots: 10,
            draws: 20,
            default_method: "default".into(),
            one_class: None,
            methods: Named(vec![("default".into(), RecognitionMetrics::ClosedSet(c))]),
            reliability: Named(vec![(
                "default".into(),
                vec![crate::recognition::ReliabilityBin {
                    from: 0.9,
                    to: 1.0,
                    count: 7,
                    mean_confidence: Some(0.95),
                    accuracy: Some(100.0),
                }],
            )]),
            baseline_features: "x".into(),
            negatives: 0,
        };
        let md = recognition_markdown(&r);
        assert!(
            md.contains("| default (default) | 91.3 ± 1.5 | 2.0 | 93.0 | 90.0 | - |"),
            "{md}"
        );
        assert!(md.contains("| 0.9-1.0 | 7 | 0.950 | 100.0 |"), "{md}");
        assert!(md.contains("calibration error 4.0 points"), "{md}");
    }
}
