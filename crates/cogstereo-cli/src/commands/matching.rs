//! `cogstereo match`: match left windows along the epipolar line in the right image.

use crate::{inputs, output};
use anyhow::Context;
use cogstereo::matching::epipolar::{EpipolarMatchConfig, EpipolarMatcher};
use cogstereo::matching::{Match, MatchMethod, StereoMatcher};
use cogstereo::{Point3, Rect};
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    left: PathBuf,
    #[arg(long)]
    right: PathBuf,
    #[command(flatten)]
    calib: inputs::CalibArgs,
    /// Largest disparity scanned (default: the calibration's ndisp, else 64).
    #[arg(long)]
    max_disparity: Option<usize>,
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

/// One line of output: the match and its 3D point.
#[derive(Serialize)]
pub struct MatchLine {
    #[serde(flatten)]
    pub matched: Match,
    pub point: Option<Point3>,
}

impl MatchLine {
    /// Human-readable form.
    pub fn text(&self) -> String {
        let m = &self.matched;
        let point = self.point.map_or("no 3D point".into(), |p| {
            format!("X={:.1} Y={:.1} Z={:.1}", p.x, p.y, p.z)
        });
        format!(
            "{} -> {} disparity {:.2} possibility {:.3} {} ({}), {point}",
            m.rect,
            m.match_rect,
            m.disparity,
            m.possibility.0,
            if m.accepted { "accepted" } else { "rejected" },
            m.method
        )
    }
}

fn read_rects(path: &PathBuf) -> anyhow::Result<Vec<Rect>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: expected a JSON array of [x, y, w, h]", path.display()))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (left, right) = inputs::pair(&args.left, &args.right)?;
    let rig = inputs::calibration(&args.calib)?;
    let (_, mut config) = inputs::preset(&args.preset)?;
    if let Some(m) = args.method {
        config.matching.method = m;
    }
    if args.max_disparity.is_some() {
        config.matching.max_disparity = args.max_disparity;
    }
    let rects = match (&args.rect, &args.rects) {
        (Some(r), _) => vec![*r],
        (None, Some(path)) => read_rects(path)?,
        (None, None) => anyhow::bail!("give --rect x,y,w,h or --rects FILE.json"),
    };
    if let Some(r) = rig.as_ref().filter(|r| !r.is_rectified()) {
        // A raw pair: each window is scanned along its epipolar line l' = F x.
        let epipolar = EpipolarMatchConfig {
            keep_scan: args.json,
            ..EpipolarMatchConfig::default()
        };
        let matcher = EpipolarMatcher::new(&left, &right, r, config.matching, epipolar)?;
        for rect in rects {
            let m = matcher
                .match_window(rect, None)
                .with_context(|| format!("left window {rect}"))?;
            if args.json {
                output::json_line(&m)?;
            } else {
                let point = m.point.map_or("no 3D point".into(), |t| {
                    format!(
                        "X={:.3} Y={:.3} Z={:.3} (+-{:.3})",
                        t.point.x, t.point.y, t.point.z, t.depth_sigma
                    )
                });
                println!(
                    "{rect} -> right ({:.1}, {:.1}) on the epipolar line, possibility {:.3} {}, {point}",
                    m.best.right.x,
                    m.best.right.y,
                    m.possibility.0,
                    if m.accepted { "accepted" } else { "rejected" }
                );
            }
        }
        return Ok(());
    }
    let matcher = StereoMatcher::new(&left, &right, rig.as_ref(), config.matching)?;
    for rect in rects {
        let matched = matcher
            .match_window(rect, None)
            .with_context(|| format!("left window {rect}"))?;
        let point = rig.as_ref().and_then(|r| StereoMatcher::point(r, &matched).ok());
        let line = MatchLine { matched, point };
        if args.json {
            output::json_line(&line)?;
        } else {
            println!("{}", line.text());
        }
    }
    Ok(())
}
