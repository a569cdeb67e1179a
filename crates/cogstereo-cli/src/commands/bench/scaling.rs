//! `cogstereo bench --scaling DIR`: how the cost grows, measured and plotted with
//! plotters: time against max_k, image size, the number of entities and the number of threads,
//! and peak memory against image size ([`super::memory`]). Each figure is a markdown
//! table (printed, and written to `DIR/scaling.md`, or `DIR/scaling-NAMES.md` for `--series`
//! NAMES) and a PNG.

use super::workload::{self, Workload};
use super::{consume, pipeline_config, time_op};
use anyhow::Context;
use cogstereo::features::{extract_sample, FeatureConfig};
use cogstereo::matching::StereoMatcher;
use cogstereo::pipeline::locate;
use cogstereo::recognition::{detect, RecognitionConfig, Recognizer};
use cogstereo::sampling::{top_down, SamplingConfig};
use cogstereo::Rect;
use indicatif::ProgressBar;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The max_k series, 1 to 40.
const MAX_K: [usize; 14] = [1, 2, 4, 6, 8, 10, 13, 16, 20, 24, 28, 32, 36, 40];
/// Image sizes against Motorcycle's, 0.25x to 2x.
const SCALES: [f64; 8] = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0];
/// Learnt entities, 1 to 1,000.
const ENTITIES: [usize; 10] = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];
/// Rayon threads.
const THREADS: [usize; 2] = [1, 2];
/// The PNGs' size in pixels.
const PLOT_SIZE: (u32, u32) = (800, 500);
/// Colours of the series of one plot, in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(127, 127, 127),
];

/// The figures, by the names `--series` takes.
pub const FIGURES: [&str; 5] = ["max_k", "image_size", "entities", "threads", "memory"];

/// One measured series: a name and its (x, median value) points.
pub struct Series {
    name: &'static str,
    points: Vec<(f64, f64)>,
}

pub fn series(name: &'static str, points: Vec<(f64, f64)>) -> Series {
    Series { name, points }
}

/// A plot and its table: what x and y are, the unit of the values (ms, MB), the series, whether x
/// is on a log scale, and where the legend goes.
pub struct Figure {
    pub file: &'static str,
    pub title: &'static str,
    pub x_label: &'static str,
    pub y_label: &'static str,
    pub unit: &'static str,
    pub log_x: bool,
    pub legend: SeriesLabelPosition,
    pub series: Vec<Series>,
}

/// The y axis of the timing figures.
const MEDIAN_MS: &str = "median ms (log)";

/// The median of `runs` timed calls of `op`, in ms.
fn median(op: &dyn Fn() -> cogstereo::Result<()>, runs: usize) -> anyhow::Result<f64> {
    let (mut ms, _) = time_op(op, runs, &ProgressBar::hidden())?;
    Ok(workload::summary(&mut ms).0)
}

/// Detect and locate against max_k, with the 10 entities of the default workload.
fn max_k_figure(work: &Workload, runs: usize, bar: &ProgressBar) -> anyhow::Result<Figure> {
    let base = pipeline_config(cogstereo::sampling::DEFAULT_MAX_K);
    let entities = workload::learn_entities(&work.left, workload::LOCATE_ENTITIES, &base.features)?;
    let (mut det, mut loc, mut count) = (Vec::new(), Vec::new(), Vec::new());
    for k in MAX_K {
        bar.set_message(format!("max_k {k}"));
        let config = pipeline_config(k);
        let x = k as f64;
        let n = top_down(work.left.width(), work.left.height(), &config.sampling).len();
        count.push((x, n as f64));
        det.push((
            x,
            median(
                &|| detect(&work.left, &entities, &config.sampling, &config.recognition).map(drop),
                runs,
            )?,
        ));
        loc.push((
            x,
            median(
                &|| locate(&work.left, &work.right, work.rig.as_ref(), &entities, &config).map(drop),
                runs,
            )?,
        ));
        bar.inc(1);
    }
    Ok(Figure {
        file: "max_k.png",
        title: "Time against max_k (10 entities)",
        x_label: "max_k",
        y_label: MEDIAN_MS,
        unit: "ms",
        log_x: false,
        legend: SeriesLabelPosition::UpperLeft,
        series: vec![
            series("detect", det),
            series("locate", loc),
            series("samples (count, not ms)", count),
        ],
    })
}

/// Detect, prepare and locate against the image size (10 entities learnt at each size).
fn size_figure(work: &Workload, runs: usize, bar: &ProgressBar) -> anyhow::Result<Figure> {
    let config = pipeline_config(cogstereo::sampling::DEFAULT_MAX_K);
    let (mut det, mut prep, mut loc) = (Vec::new(), Vec::new(), Vec::new());
    for s in SCALES {
        bar.set_message(format!("size x{s}"));
        let w = work.scaled(s)?;
        let entities = workload::learn_entities(&w.left, workload::LOCATE_ENTITIES, &config.features)?;
        let x = s;
        det.push((
            x,
            median(
                &|| detect(&w.left, &entities, &config.sampling, &config.recognition).map(drop),
                runs,
            )?,
        ));
        let prepare = || StereoMatcher::new(&w.left, &w.right, w.rig.as_ref(), config.matching).map(drop);
        prep.push((x, median(&prepare, runs)?));
        loc.push((
            x,
            median(
                &|| locate(&w.left, &w.right, w.rig.as_ref(), &entities, &config).map(drop),
                runs,
            )?,
        ));
        bar.inc(1);
    }
    Ok(Figure {
        file: "image_size.png",
        title: "Time against image size (10 entities learnt at each size)",
        x_label: "side, times Motorcycle's 741x500",
        y_label: MEDIAN_MS,
        unit: "ms",
        log_x: false,
        legend: SeriesLabelPosition::UpperLeft,
        series: vec![series("detect", det), series("prepare", prep), series("locate", loc)],
    })
}

/// Recognition of one vector and the whole detect against the number of entities (one node each).
fn entities_figure(work: &Workload, runs: usize, bar: &ProgressBar) -> anyhow::Result<Figure> {
    let config = pipeline_config(cogstereo::sampling::DEFAULT_MAX_K);
    let fc: FeatureConfig = config.features;
    let all = workload::learn_entities(&work.left, *ENTITIES.iter().max().unwrap_or(&1), &fc)?;
    let centre = Rect::new(
        work.left.width() / 4,
        work.left.height() / 4,
        work.left.width() / 2,
        work.left.height() / 2,
    );
    let vector = extract_sample(&work.left, centre, &fc)?;
    let rc = RecognitionConfig::default();
    let (mut one, mut det) = (Vec::new(), Vec::new());
    for n in ENTITIES {
        bar.set_message(format!("{n} entities"));
        let cognizers = &all[..n.min(all.len())];
        let x = n as f64;
        // Prepared once, as `detect` prepares its cognizers for a scene's samples.
        let recognizer = Recognizer::new(cognizers, &rc)?;
        let recognise_one = || {
            consume(recognizer.best(&vector)?);
            Ok(())
        };
        one.push((x, median(&recognise_one, runs)?));
        det.push((
            x,
            median(&|| detect(&work.left, cognizers, &config.sampling, &rc).map(drop), runs)?,
        ));
        bar.inc(1);
    }
    Ok(Figure {
        file: "entities.png",
        title: "Time against learnt entities (one node each, max_k 28)",
        x_label: "entities",
        y_label: MEDIAN_MS,
        unit: "ms",
        log_x: true,
        legend: SeriesLabelPosition::UpperLeft,
        series: vec![series("detect", det), series("recognize one vector", one)],
    })
}

/// Each stage with 1 and 2 rayon threads.
fn threads_figure(work: &Workload, runs: usize, bar: &ProgressBar) -> anyhow::Result<Figure> {
    let config = pipeline_config(cogstereo::sampling::DEFAULT_MAX_K);
    let entities = workload::learn_entities(&work.left, workload::LOCATE_ENTITIES, &config.features)?;
    let sampling = SamplingConfig {
        max_k: config.sampling.max_k,
        ..SamplingConfig::default()
    };
    let (mut det, mut prep, mut loc) = (Vec::new(), Vec::new(), Vec::new());
    for t in THREADS {
        bar.set_message(format!("{t} threads"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
        let x = t as f64;
        pool.install(|| -> anyhow::Result<()> {
            det.push((
                x,
                median(
                    &|| detect(&work.left, &entities, &sampling, &config.recognition).map(drop),
                    runs,
                )?,
            ));
            let prepare = || StereoMatcher::new(&work.left, &work.right, work.rig.as_ref(), config.matching).map(drop);
            prep.push((x, median(&prepare, runs)?));
            let full = || locate(&work.left, &work.right, work.rig.as_ref(), &entities, &config).map(drop);
            loc.push((x, median(&full, runs)?));
            Ok(())
        })?;
        bar.inc(1);
    }
    Ok(Figure {
        file: "threads.png",
        title: "Time against rayon threads (10 entities, max_k 28)",
        x_label: "threads",
        y_label: MEDIAN_MS,
        unit: "ms",
        log_x: false,
        legend: SeriesLabelPosition::UpperLeft,
        series: vec![series("detect", det), series("prepare", prep), series("locate", loc)],
    })
}

/// The figure as a markdown table: one row per x, one column per series.
fn table(f: &Figure) -> String {
    let mut out = format!("### {}\n\n| {} |", f.title, f.x_label);
    let mut rule = String::from("|---:|");
    for s in &f.series {
        let _ = write!(
            out,
            " {} |",
            if s.name.contains("count") {
                s.name.to_string()
            } else {
                format!("{} {}", s.name, f.unit)
            }
        );
        rule.push_str("---:|");
    }
    out.push('\n');
    out.push_str(&rule);
    out.push('\n');
    let xs: Vec<f64> = f
        .series
        .first()
        .map(|s| s.points.iter().map(|p| p.0).collect())
        .unwrap_or_default();
    for (i, x) in xs.iter().enumerate() {
        let _ = write!(out, "| {} |", trim(*x));
        for s in &f.series {
            let _ = write!(out, " {} |", s.points.get(i).map_or("-".to_string(), |p| trim(p.1)));
        }
        out.push('\n');
    }
    out.push('\n');
    out
}

/// A number with as many decimals as it needs: at most three, or four significant digits below 1
/// (microsecond timings in ms).
fn trim(v: f64) -> String {
    let s = if v != 0.0 && v.abs() < 1.0 {
        let decimals = (3.0 - v.abs().log10().floor()) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3}")
    };
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Draws the figure's timing series (not counts) as lines, ms on a log axis.
fn plot(f: &Figure, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join(f.file);
    crate::plot::write_png(&path, PLOT_SIZE, |root| {
        root.fill(&WHITE)?;
        let timed: Vec<&Series> = f.series.iter().filter(|s| !s.name.contains("count")).collect();
        let pts = || timed.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (y0, y1) = (y0.max(1e-4) / 1.5, y1 * 1.5);
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(f.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(f.x_label)
                    .y_desc(f.y_label)
                    .draw()?;
                for (s, colour) in timed.iter().zip(COLOURS.iter().cycle()) {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))?
                        .label(s.name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
                    chart.draw_series(s.points.iter().map(|p| Circle::new(*p, 3, colour.filled())))?;
                }
                chart
                    .configure_series_labels()
                    .position(f.legend.clone())
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()?;
            }};
        }
        if f.log_x {
            draw!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?);
        } else {
            let pad = (x1 - x0).max(1.0) * 0.03;
            draw!(builder.build_cartesian_2d((x0 - pad)..(x1 + pad), (y0..y1).log_scale())?);
        }
        Ok(())
    })
}

/// Runs the figures `names` (of [`FIGURES`]; all without), writes their PNGs and tables under
/// `dir` (`scaling.md` for all of them), prints the tables.
pub fn run(
    work: &Workload,
    dataset: Option<&Path>,
    runs: usize,
    threads: usize,
    dir: &Path,
    names: Option<&[String]>,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    if let Some(bad) = names.into_iter().flatten().find(|n| !FIGURES.contains(&n.as_str())) {
        anyhow::bail!("unknown series '{bad}': expected some of {}", FIGURES.join(", "));
    }
    let wanted = |name: &str| names.is_none_or(|n| n.iter().any(|m| m == name));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let points = [
        ("max_k", MAX_K.len()),
        ("image_size", SCALES.len()),
        ("entities", ENTITIES.len()),
        ("threads", THREADS.len()),
        ("memory", super::memory::SCALES.len()),
    ];
    bar.set_length(points.iter().filter(|p| wanted(p.0)).map(|p| p.1 as u64).sum());
    let mut figures = Vec::new();
    for name in FIGURES.into_iter().filter(|n| wanted(n)) {
        figures.push(match name {
            "max_k" => max_k_figure(work, runs, bar)?,
            "image_size" => size_figure(work, runs, bar)?,
            "entities" => entities_figure(work, runs, bar)?,
            "threads" => threads_figure(work, runs, bar)?,
            _ => super::memory::figure(work, dataset, threads, bar)?,
        });
    }
    bar.finish_and_clear();
    let mut md = format!(
        "{} {}x{}, median of {runs} runs per point (one run per memory point), {threads} thread(s) except in \
         the threads series\n\n",
        work.name,
        work.left.width(),
        work.left.height()
    );
    for f in &figures {
        plot(f, dir)?;
        md.push_str(&table(f));
        let _ = writeln!(md, "![{}]({})\n", f.title, f.file);
    }
    let file = match names {
        None => "scaling.md".to_string(),
        Some(n) => format!("scaling-{}.md", n.join("-")),
    };
    let path = dir.join(file);
    std::fs::write(&path, &md).with_context(|| format!("cannot write {}", path.display()))?;
    print!("{md}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::trim;

    #[test]
    fn table_numbers_keep_microseconds() {
        assert_eq!(trim(0.0271), "0.0271");
        assert_eq!(trim(0.5), "0.5");
        assert_eq!(trim(12.3456), "12.346");
        assert_eq!(trim(1000.0), "1000");
        assert_eq!(trim(0.0), "0");
    }
}
