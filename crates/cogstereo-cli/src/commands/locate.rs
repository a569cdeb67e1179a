//! `cogstereo locate`: the full pipeline on a stereo pair.

use crate::{inputs, output, overlay};
use anyhow::Context;
use cogstereo::matching::range;
use cogstereo::pipeline::locate;
use cogstereo::report::LocatedReport;
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file).
    #[arg(long)]
    kb: PathBuf,
    #[command(flatten)]
    pair: inputs::PairArgs,
    #[command(flatten)]
    pipeline: inputs::PipelineArgs,
    /// Write an annotated side-by-side PNG.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Output<'a> {
    left: &'a str,
    right: &'a str,
    detections: Vec<LocatedReport>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (left, right, rig) = args.pair.read()?;
    let cognizers = inputs::cognizers(&args.kb)?;
    let config = args.pipeline.config()?;
    let found = locate(&left, &right, rig.as_ref(), &cognizers, &config)?;
    let out: Vec<LocatedReport> = found.iter().map(LocatedReport::from).collect();
    if args.json {
        output::json_line(&Output {
            left: &args.pair.left.display().to_string(),
            right: &args.pair.right.display().to_string(),
            detections: out,
        })?;
    } else {
        println!("{} detection(s)", out.len());
        for l in &out {
            println!("  {}", l.text());
        }
    }
    if let Some(path) = &args.overlay {
        let (max_d, _) = range::max_disparity(&config.matching, rig.as_ref(), left.width());
        overlay::draw_overlay(&left, &right, &found, max_d)
            .save(path)
            .with_context(|| format!("cannot write overlay {}", path.display()))?;
    }
    Ok(())
}
