//! `cogstereo recognize`: recognise learnt entities in images (section 9).

use crate::{inputs, output};
use cogstereo::recognition::calibration::Calibration;
use cogstereo::recognition::{detect, recognize_whole, Recognition};
use cogstereo::report::DetectionReport;
use serde::Serialize;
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

#[derive(Serialize)]
struct WholeLine<'a> {
    image: &'a str,
    #[serde(flatten)]
    recognition: Recognition,
}

#[derive(Serialize)]
struct SceneLine<'a> {
    image: &'a str,
    detections: Vec<DetectionReport>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cognizers = inputs::cognizers(&args.kb)?;
    let mut overrides = inputs::overrides(&args.preset)?;
    args.sampling.apply(&mut overrides);
    let config = overrides.config();
    // Fitted once on the knowledge (leave-one-out), for every image.
    let calibration = args.whole.then(|| Calibration::fit(&cognizers)).flatten();
    for path in &args.images {
        let img = inputs::image(path)?;
        let name = path.display().to_string();
        if args.whole {
            let r = recognize_whole(&img, &cognizers, &config.recognition, calibration.as_ref())?;
            if args.json {
                output::json_line(&WholeLine {
                    image: &name,
                    recognition: r,
                })?;
            } else {
                println!(
                    "{name}: {} (P={:.3}, {})",
                    r.label.as_deref().unwrap_or("unknown"),
                    r.possibility.0,
                    r.status.name()
                );
            }
        } else {
            let dets: Vec<DetectionReport> = detect(&img, &cognizers, &config.sampling, &config.recognition)?
                .iter()
                .map(DetectionReport::from)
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
