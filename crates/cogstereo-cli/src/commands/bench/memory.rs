//! The memory series of `cogstereo bench --scaling`: the peak memory of matching one
//! window with each paper method and of the paper preset's `locate`, against the image size.
//!
//! Each point runs in a fresh child process (this binary, `bench --memory-point OP@SCALE`): it
//! loads and scales the pair, resets the kernel's high-water mark of its resident set (writing 5
//! to `/proc/self/clear_refs`, Linux), runs the operation once, and prints the peak (`VmHWM` of
//! `/proc/self/status`) above the resident set before the operation: the operation's own memory,
//! without the pair it is given (the series "the pair's images" shows that). The child's glibc
//! maps every block of 128 kB or more on its own (`MALLOC_MMAP_THRESHOLD_`), so that blocks
//! freed while the pair was scaled are returned, not reused unseen by the operation.
//! `bench/memory.sh` measures whole commands instead, inputs included, with `/usr/bin/time -v`.

use super::scaling::{series, Figure};
use super::workload::{self, Workload};
use anyhow::Context;
use cogstereo::features::integral::TableRegion;
use cogstereo::matching::{MatchConfig, MatchMethod, StereoMatcher};
use cogstereo::pipeline::{locate, Preset};
use cogstereo::Rect;
use indicatif::ProgressBar;
use plotters::prelude::SeriesLabelPosition;
use std::path::Path;
use std::process::Command;

/// Image sizes against Motorcycle's: 0.5x to 4x (2964 x 2000, 5.9 MP) and 5.7x (4224 x 2850,
/// 12.0 MP).
pub const SCALES: [f64; 7] = [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.7];
/// The operations measured, by the names `--memory-point` takes, and their series.
const OPS: [(&str, &str); 4] = [
    ("forward", "match forward"),
    ("inverse", "match inverse"),
    ("combined", "match combined"),
    ("locate", "locate (paper)"),
];
/// Motorcycle's window, scaled with the image: (300, 200, 64, 64), 900,600,192,192 at 3x.
const WINDOW: (f64, f64, f64) = (300.0, 200.0, 64.0);
/// Disparities scanned at Motorcycle's size, scaled with the image (192 at 3x).
const DISPARITIES: f64 = 64.0;
/// Entities taught for `locate` at each size.
const LOCATE_ENTITIES: usize = 5;
/// The computed series: what forward and inverse matching would keep with both whole tables.
const WHOLE_TABLES: &str = "both whole tables (computed)";
/// Bytes per MB, counted as `/usr/bin/time` counts them (kB = 1024 bytes).
const MB: f64 = 1024.0 * 1024.0;
/// The child's glibc maps blocks from this size on their own (glibc's initial threshold, fixed).
const MMAP_THRESHOLD: &str = "131072";

/// A value of `/proc/self/status` in kB (`VmRSS`, `VmHWM`).
fn status_kb(key: &str) -> anyhow::Result<f64> {
    let status = std::fs::read_to_string("/proc/self/status").context("the memory series needs Linux's /proc")?;
    status
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .with_context(|| format!("no {key} in /proc/self/status"))
}

/// The peak resident memory of one call of `op` above the resident memory before it, in MB.
fn peak_mb(op: &dyn Fn() -> cogstereo::Result<()>) -> anyhow::Result<f64> {
    std::fs::write("/proc/self/clear_refs", "5").context("cannot reset the peak (/proc/self/clear_refs)")?;
    let before = status_kb("VmRSS")?;
    op()?;
    let peak = status_kb("VmHWM")?;
    Ok((peak - before).max(0.0) / 1024.0)
}

/// The window and disparity range at scale `s`.
fn window(work: &Workload, s: f64) -> (Rect, usize) {
    let n = |v: f64| (v * s).round() as usize;
    let side = n(WINDOW.2).min(work.left.width()).min(work.left.height());
    let x = n(WINDOW.0).min(work.left.width() - side);
    let y = n(WINDOW.1).min(work.left.height() - side);
    (Rect::new(x, y, side, side), n(DISPARITIES))
}

/// One point, in this process: `op` (of [`OPS`]) on the pair scaled by `scale`, its peak in MB.
/// A match prepares the matcher and matches the window, as `cogstereo match --preset paper`
/// does; `locate` runs the paper preset with [`LOCATE_ENTITIES`] entities learnt first.
pub fn point(work: &Workload, op: &str, scale: f64) -> anyhow::Result<f64> {
    let paper = Preset::Paper.config();
    let w = work.scaled(scale)?;
    if op == "locate" {
        let entities = workload::learn_entities(&w.left, LOCATE_ENTITIES, &paper.features)?;
        return peak_mb(&|| locate(&w.left, &w.right, w.rig.as_ref(), &entities, &paper).map(drop));
    }
    let method: MatchMethod = op
        .parse()
        .map_err(|e: String| anyhow::anyhow!(e))
        .context("--memory-point")?;
    let (rect, max_disparity) = window(&w, scale);
    let config = MatchConfig {
        method,
        max_disparity: Some(max_disparity),
        ..paper.matching
    };
    peak_mb(&|| {
        let m = StereoMatcher::new(&w.left, &w.right, None, config)?;
        m.match_window(rect, None).map(drop)
    })
}

/// `--memory-point OP@SCALE`, parsed.
pub fn parse_point(s: &str) -> anyhow::Result<(String, f64)> {
    let (op, scale) = s.split_once('@').context("--memory-point takes OP@SCALE")?;
    anyhow::ensure!(OPS.iter().any(|o| o.0 == op), "unknown operation '{op}'");
    let scale: f64 = scale.parse().with_context(|| format!("scale '{scale}'"))?;
    anyhow::ensure!(scale > 0.0, "scale {scale} must be positive");
    Ok((op.to_string(), scale))
}

/// One point in a child process of this binary on `dataset`.
fn child_point(dataset: Option<&Path>, threads: usize, op: &str, scale: f64) -> anyhow::Result<f64> {
    let exe = std::env::current_exe().context("cannot find this binary to run the memory points")?;
    let mut cmd = Command::new(exe);
    cmd.arg("bench")
        .args(["--threads", &threads.to_string()])
        .args(["--memory-point", &format!("{op}@{scale}")])
        .env("MALLOC_MMAP_THRESHOLD_", MMAP_THRESHOLD);
    if let Some(d) = dataset {
        cmd.arg("--dataset").arg(d);
    }
    let out = cmd.output().context("cannot run a memory point")?;
    anyhow::ensure!(
        out.status.success(),
        "memory point {op}@{scale}: {}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
    let text = String::from_utf8_lossy(&out.stdout);
    text.trim()
        .parse()
        .with_context(|| format!("memory point {op}@{scale} printed '{text}'"))
}

/// Peak memory of each operation against the image size, each point in a child process.
pub fn figure(work: &Workload, dataset: Option<&Path>, threads: usize, bar: &ProgressBar) -> anyhow::Result<Figure> {
    let mut points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); OPS.len() + 2];
    for s in SCALES {
        bar.set_message(format!("memory x{s}"));
        for (i, (op, _)) in OPS.iter().enumerate() {
            points[i].push((s, child_point(dataset, threads, op, s)?));
        }
        let size = |n: usize| (n as f64 * s).round();
        let pixels = size(work.left.width()) * size(work.left.height());
        points[OPS.len()].push((s, 2.0 * pixels * (3 * std::mem::size_of::<f32>()) as f64 / MB));
        let (w, h) = (size(work.left.width()) as usize, size(work.left.height()) as usize);
        points[OPS.len() + 1].push((s, 2.0 * TableRegion::whole(w, h).bytes() as f64 / MB));
        bar.inc(1);
    }
    let names = OPS.iter().map(|o| o.1).chain(["the pair's images", WHOLE_TABLES]);
    Ok(Figure {
        file: "memory.png",
        title: "Peak memory against image size (paper preset, one window)",
        x_label: "side, times Motorcycle's 741x500",
        y_label: "peak MB (log)",
        unit: "MB",
        log_x: false,
        legend: SeriesLabelPosition::LowerRight,
        series: names.zip(points).map(|(n, p)| series(n, p)).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::parse_point;

    #[test]
    fn memory_points_name_an_operation_and_a_scale() {
        assert_eq!(parse_point("inverse@5.7").unwrap(), ("inverse".to_string(), 5.7));
        assert!(parse_point("voting@1").is_err());
        assert!(parse_point("forward").is_err());
        assert!(parse_point("forward@0").is_err());
    }
}
