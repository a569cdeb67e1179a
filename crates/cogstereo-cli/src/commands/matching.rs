//! `cogstereo match`: match left windows along the epipolar line in the right image.

use crate::{inputs, output};
use anyhow::Context;
use cogstereo::matching::rig::RigMatcher;
use cogstereo::matching::MatchMethod;
use cogstereo::Rect;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pair: inputs::PairArgs,
    #[command(flatten)]
    tables: inputs::TableArgs,
    /// Largest disparity scanned (default: from --min-depth, else the calibration's ndisp, else
    /// the disparity of a point 0.2 m away as far as the image width allows; 64 without a
    /// calibration).
    #[arg(long)]
    max_disparity: Option<usize>,
    /// Nearest depth scanned, in metres (sets the range from the calibration).
    #[arg(long)]
    min_depth: Option<f64>,
    /// forward, inverse, combined or zncc (default: the preset's).
    #[arg(long)]
    method: Option<MatchMethod>,
    /// Preset whose matching configuration is used.
    #[arg(long, default_value = "default")]
    preset: String,
    /// One left window, x,y,w,h.
    #[arg(long, required_unless_present = "rects", conflicts_with = "rects")]
    rect: Option<Rect>,
    /// A JSON file holding an array of [x, y, w, h].
    #[arg(long)]
    rects: Option<PathBuf>,
    /// Print JSON lines instead of text.
    #[arg(long)]
    json: bool,
}

fn read_rects(path: &PathBuf) -> anyhow::Result<Vec<Rect>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: expected a JSON array of [x, y, w, h]", path.display()))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (left, right, rig) = args.pair.read()?;
    let mut overrides = inputs::overrides(&args.preset)?;
    overrides.max_disparity = args.max_disparity;
    args.tables.apply(&mut overrides);
    let mut config = overrides.config();
    if let Some(m) = args.method {
        config.matching.method = m;
    }
    if let Some(z) = args.min_depth {
        anyhow::ensure!(
            z.is_finite() && z > 0.0,
            "--min-depth {z} must be a positive number of metres"
        );
        config.matching.min_depth = Some(z);
    }
    let rects = match (&args.rect, &args.rects) {
        (Some(r), _) => vec![*r],
        (None, Some(path)) => read_rects(path)?,
        (None, None) => anyhow::bail!("give --rect x,y,w,h or --rects FILE.json"),
    };
    // A raw pair is rectified first and matched as a rectified one; points come back in the
    // raw left camera's frame.
    let matcher = RigMatcher::new(&left, &right, rig.as_ref(), config.matching)?;
    matcher.prepare_windows(&rects)?;
    for rect in rects {
        let line = matcher
            .match_window(rect, None)
            .with_context(|| format!("left window {rect}"))?;
        if args.json {
            output::json_line(&line)?;
        } else {
            println!("{}", line.text());
        }
    }
    Ok(())
}
