//! `cogstereo features`: the feature vector of each image, one JSON line per image.

use crate::{inputs, output};
use cogstereo::features::{extract, Domain, FeatureConfig, DEFAULT_SAMPLE_SIZE};
use cogstereo::sampling::SampleSize;
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Feature domain: time (F1-F24), frequency (F25-F48) or hybrid (both).
    #[arg(long, default_value = "hybrid")]
    domain: Domain,
    /// Standard sample size N x N that each image is resized to first.
    #[arg(long, conflicts_with = "native")]
    size: Option<usize>,
    /// Take the features at the image's own size, with no resize.
    #[arg(long)]
    native: bool,
    /// Accepted for symmetry with the other commands: the output is always JSON lines.
    #[arg(long)]
    json: bool,
    #[arg(required = true)]
    images: Vec<PathBuf>,
}

#[derive(Serialize)]
struct Line<'a> {
    image: &'a str,
    domain: Domain,
    size: [usize; 2],
    features: &'a [f64],
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let size = if args.native {
        None
    } else {
        Some(args.size.map_or(DEFAULT_SAMPLE_SIZE, SampleSize::square))
    };
    let config = FeatureConfig {
        domain: args.domain,
        size,
        ..FeatureConfig::default()
    };
    for path in &args.images {
        let img = inputs::image(path)?;
        let f = extract(&img, &config)?;
        let s = size.unwrap_or(SampleSize {
            u: img.width(),
            v: img.height(),
        });
        output::json_line(&Line {
            image: &path.display().to_string(),
            domain: args.domain,
            size: [s.u, s.v],
            features: f.as_slice(),
        })?;
    }
    Ok(())
}
