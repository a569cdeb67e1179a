//! `cogstereo recognize`: recognise learnt entities in images (section 9).

use crate::{inputs, output};
use cogstereo::features::extract;
use cogstereo::recognition::{detect, recognize, Detection, Possibility};
use cogstereo::sampling::{Cell, Grid};
use cogstereo::Rect;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file).
    #[arg(long)]
    kb: PathBuf,
    /// Take each image as one sample instead of sampling it top-down.
    #[arg(long)]
    whole: bool,
    #[command(flatten)]
    sampling: inputs::SamplingArgs,
    /// Preset whose recognition parameters (p_min) are used.
    #[arg(long, default_value = "default")]
    preset: String,
    /// Print JSON lines instead of text.
    #[arg(long)]
    json: bool,
    #[arg(required = true)]
    images: Vec<PathBuf>,
}

/// A detection as the CLI prints it: `k`, `grid` and `cell` only for a top-down sample.
#[derive(Serialize)]
pub struct DetectionOut {
    pub label: String,
    pub possibility: Possibility,
    pub rect: Rect,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid: Option<Grid>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cell: Option<Cell>,
    /// Degrees (anticlockwise) the entity is turned from how it was taught, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turned: Option<i32>,
}

impl From<&Detection> for DetectionOut {
    fn from(d: &Detection) -> Self {
        Self {
            label: d.label.clone(),
            possibility: d.possibility,
            rect: d.rect,
            k: d.sample.map(|s| s.k),
            grid: d.sample.map(|s| s.grid),
            cell: d.sample.map(|s| s.cell),
            turned: Some(d.turn.degrees()).filter(|&t| t != 0),
        }
    }
}

impl DetectionOut {
    pub fn text(&self) -> String {
        let mut line = format!("{} P={:.3} {}", self.label, self.possibility.0, self.rect);
        if let Some(t) = self.turned {
            line.push_str(&format!(" turned {t:+} deg"));
        }
        if let (Some(k), Some(g), Some(c)) = (self.k, self.grid, self.cell) {
            line.push_str(&format!(" (k={k} grid {}x{} cell ({}, {}))", g.dv, g.dh, c.row, c.col));
        }
        line
    }
}

#[derive(Serialize)]
struct WholeLine<'a> {
    image: &'a str,
    label: Option<String>,
    possibility: Possibility,
    scores: BTreeMap<String, Possibility>,
}

#[derive(Serialize)]
struct SceneLine<'a> {
    image: &'a str,
    detections: Vec<DetectionOut>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cognizers = inputs::cognizers(&args.kb)?;
    let (_, mut config) = inputs::preset(&args.preset)?;
    args.sampling.apply(&mut config);
    for path in &args.images {
        let img = inputs::image(path)?;
        let name = path.display().to_string();
        if args.whole {
            // Every cognizer must share one feature configuration to compare P across labels.
            let fc = cognizers[0].features;
            for c in &cognizers {
                c.check_config(&fc)?;
            }
            let f = extract(&img, &fc)?;
            let r = recognize(&cognizers, &f, &config.recognition);
            if args.json {
                output::json_line(&WholeLine {
                    image: &name,
                    label: r.label,
                    possibility: r.possibility,
                    scores: r.scores,
                })?;
            } else {
                println!(
                    "{name}: {} (P={:.3})",
                    r.label.as_deref().unwrap_or("unknown"),
                    r.possibility.0
                );
            }
        } else {
            let dets: Vec<DetectionOut> = detect(&img, &cognizers, &config.sampling, &config.recognition)?
                .iter()
                .map(DetectionOut::from)
                .collect();
            if args.json {
                output::json_line(&SceneLine {
                    image: &name,
                    detections: dets,
                })?;
            } else {
                println!("{name}: {} detection(s)", dets.len());
                for d in &dets {
                    println!("  {}", d.text());
                }
            }
        }
    }
    Ok(())
}
