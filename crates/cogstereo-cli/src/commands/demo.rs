//! `cogstereo demo`: the whole job on a synthetic maritime scene, with no data and no arguments.
//!
//! 1. One box is drawn around an entity (default: the red buoy) in the left image of a teaching
//!    scene of its own (another position, depth, waves and noise), as a user would; the session
//!    makes its samples from that box, and a scan of the same image its counter-examples
//!    (`cognition::one_box`), in memory.
//! 2. A test scene is generated with exact ground truth; the pipeline scans its left image for
//!    the entity, matches the box found in the right and locates it in 3D.
//! 3. The answer is printed next to the ground truth and an annotated PNG is written.
//!
//! With `--sequence`, the same on a synthetic stereo sequence, frame after frame, as an
//! animated GIF ([`sequence`]). With `--monocular DIR`, a monocular sequence with its poses is
//! written for `run --monocular` ([`monocular`]).

mod monocular;
mod sequence;

use crate::{output, overlay};
use anyhow::Context;
use cogstereo::cognition::one_box;
use cogstereo::matching::StereoMatcher;
use cogstereo::pipeline::{locate, Located, Preset};
use cogstereo::synthetic::{generate, ObjectKind, Scene, SceneConfig, SceneObject};
use cogstereo::{Point3, Rect};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// The demo's verdict: the match is right when within this many pixels of the true disparity.
pub const DISPARITY_TOLERANCE_PX: f64 = 2.0;

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the annotated side-by-side picture [default: cogstereo-demo.png; with
    /// --sequence, the animation: cogstereo-demo.gif].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Play a synthetic stereo sequence instead of one scene: the entity taught from one box on
    /// its first frame, then found, matched, located and tracked on every shown frame, written
    /// as an animated GIF.
    #[arg(long, value_enum)]
    sequence: Option<sequence::SequenceName>,
    /// With --sequence: show at most this many frames [default: the whole sequence].
    #[arg(long, requires = "sequence")]
    frames: Option<usize>,
    /// With --sequence: show every this many frames of the sequence.
    #[arg(long, default_value_t = sequence::DEFAULT_EVERY, requires = "sequence")]
    every: usize,
    /// Write a monocular synthetic sequence to DIR instead, for `run --monocular`: a camera
    /// moving sideways past the buoys, its frames (`frames/<time>.png`), exact poses
    /// (`poses.txt`, TUM) and camera (`camera.yaml`, EuRoC sensor.yaml), of scene --seed.
    #[arg(long, value_name = "DIR", conflicts_with = "sequence")]
    monocular: Option<PathBuf>,
    /// Seed of the test scene (the training scenes draw their own).
    #[arg(long, default_value_t = SceneConfig::default().seed)]
    seed: u64,
    /// The entity to learn and find: red-buoy, green-buoy (partly hidden in the right view),
    /// triangle, cross, circle or dock.
    #[arg(long, default_value = "red-buoy")]
    entity: ObjectKind,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The teaching scene's seed is the test scene's plus this: another layout.
pub const TEACH_SEED_OFFSET: u64 = 1;

/// Where the entity was taught: one box in the left image of another scene.
#[derive(Serialize)]
struct Taught {
    seed: u64,
    rect: Rect,
    counter_examples: usize,
}

/// The ground truth of the entity in the test scene.
#[derive(Serialize)]
struct Truth {
    rect: Rect,
    disparity: f64,
    depth: f64,
    /// The 3D point of the box centre at the true disparity.
    point: Option<Point3>,
    hidden_right: f64,
}

/// How the pipeline's best detection compares with the truth.
#[derive(Serialize)]
struct Verdict {
    /// The best detection's sample contains the centre of the entity's box.
    recognised: bool,
    disparity_error: Option<f64>,
    depth_error: Option<f64>,
    /// Recognised and matched within [`DISPARITY_TOLERANCE_PX`].
    success: bool,
    tolerance_px: f64,
}

#[derive(Serialize)]
struct Output {
    entity: ObjectKind,
    seed: u64,
    size: [usize; 2],
    /// Samples the session made from the one box.
    training_samples: usize,
    taught: Taught,
    truth: Truth,
    /// Sorted by decreasing possibility.
    detections: Vec<cogstereo::report::LocatedReport>,
    /// Index in `detections` of the answer (see [`answer`]).
    answer: Option<usize>,
    verdict: Verdict,
    overlay: String,
    seconds: f64,
}

/// Where the picture goes by default.
const DEFAULT_OUT: &str = "cogstereo-demo.png";

/// Where the animation goes by default.
const DEFAULT_ANIMATION_OUT: &str = "cogstereo-demo.gif";

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(dir) = &args.monocular {
        return monocular::run(dir, args.seed, args.json);
    }
    if let Some(name) = args.sequence {
        let out = args.out.unwrap_or_else(|| DEFAULT_ANIMATION_OUT.into());
        return sequence::run(name, args.frames, args.every, &out, args.json);
    }
    let out_path = args.out.clone().unwrap_or_else(|| DEFAULT_OUT.into());
    let start = Instant::now();
    let config = Preset::Default.config();
    let teach_seed = args.seed.wrapping_add(TEACH_SEED_OFFSET);
    let teaching = generate(&SceneConfig {
        seed: teach_seed,
        ..SceneConfig::default()
    })
    .context("generating the teaching scene")?;
    let taught_box = teaching
        .object(args.entity)
        .with_context(|| format!("the teaching scene has no {}", args.entity))?
        .rect_left;
    let taught = one_box::teach(&teaching.left, taught_box, args.entity.label(), &config)
        .with_context(|| format!("teaching from box {taught_box}"))?;
    let cognizers = taught.resolved(&config.features, &config.cognition)?;

    let scene = generate(&SceneConfig {
        seed: args.seed,
        ..SceneConfig::default()
    })
    .context("generating the test scene")?;
    let object = scene
        .object(args.entity)
        .with_context(|| format!("the test scene has no {}", args.entity))?;
    let found = locate(&scene.left, &scene.right, Some(&scene.rig), &cognizers, &config)?;

    let max_disparity =
        StereoMatcher::new(&scene.left, &scene.right, Some(&scene.rig), config.matching)?.max_disparity();
    let best = answer(&found);
    overlay::draw_overlay(
        &scene.left,
        &scene.right,
        &best.into_iter().cloned().collect::<Vec<_>>(),
        max_disparity,
    )
    .save(&out_path)
    .with_context(|| format!("cannot write {}", out_path.display()))?;

    let truth = truth(&scene, object);
    let verdict = verdict(best, &truth);
    let out = Output {
        entity: args.entity,
        seed: args.seed,
        size: [scene.left.width(), scene.left.height()],
        training_samples: taught.made.len(),
        taught: Taught {
            seed: teach_seed,
            rect: taught_box,
            counter_examples: taught.counter.len(),
        },
        truth,
        detections: found.iter().map(cogstereo::report::LocatedReport::from).collect(),
        answer: best.and_then(|b| found.iter().position(|l| std::ptr::eq(l, b))),
        verdict,
        overlay: out_path.display().to_string(),
        seconds: start.elapsed().as_secs_f64(),
    };
    if args.json {
        output::json_line(&out)
    } else {
        print_text(&out, best, found.len());
        Ok(())
    }
}

/// The entity's location: the most possible detection whose match is accepted (section 10, step
/// 9: a match below the threshold does not confirm the sample), else the most possible detection.
/// Top-down samples overlap; one that holds the entity with much background at other depths can be
/// recognised best yet matched at the background's disparity, and its match says so.
fn answer(found: &[Located]) -> Option<&Located> {
    found.iter().find(|l| l.matched.accepted).or(found.first())
}

fn truth(scene: &Scene, object: &SceneObject) -> Truth {
    let (cx, cy) = object.rect_left.centre();
    Truth {
        rect: object.rect_left,
        disparity: object.disparity,
        depth: object.depth,
        point: scene.rig.point(cx, cy, object.disparity).ok(),
        hidden_right: object.hidden_right,
    }
}

fn verdict(best: Option<&Located>, truth: &Truth) -> Verdict {
    let (cx, cy) = truth.rect.centre();
    let recognised = best.is_some_and(|l| {
        let r = l.detection.rect;
        (r.x as f64..r.right() as f64).contains(&cx) && (r.y as f64..r.bottom() as f64).contains(&cy)
    });
    let disparity_error = best.map(|l| l.matched.disparity - truth.disparity);
    let depth_error = best.and_then(|l| l.point).map(|p| p.z - truth.depth);
    Verdict {
        recognised,
        disparity_error,
        depth_error,
        success: recognised && disparity_error.is_some_and(|e| e.abs() <= DISPARITY_TOLERANCE_PX),
        tolerance_px: DISPARITY_TOLERANCE_PX,
    }
}

/// Where the answer ranks among the detections, in words.
fn rank(answer: Option<usize>, detections: usize) -> String {
    match answer {
        Some(0) => format!("the most possible of {detections} detection(s)"),
        Some(i) => format!("detection {} of {detections}: the first whose match is accepted", i + 1),
        None => String::new(),
    }
}

fn point_text(p: Option<Point3>) -> String {
    p.map_or("none".into(), |p| {
        format!("X = {:+.2} m, Y = {:+.2} m, Z = {:.2} m", p.x, p.y, p.z)
    })
}

fn print_text(out: &Output, best: Option<&Located>, detections: usize) {
    let t = &out.truth;
    println!(
        "synthetic maritime scene {}x{}, seed {}: learnt '{}' from one box {} on scene seed {} ({} samples made from it, {} counter-examples)",
        out.size[0],
        out.size[1],
        out.seed,
        out.entity,
        out.taught.rect,
        out.taught.seed,
        out.training_samples,
        out.taught.counter_examples
    );
    println!(
        "truth:      {} at {}, disparity {:.0} px, {}",
        out.entity,
        t.rect,
        t.disparity,
        point_text(t.point)
    );
    let Some(best) = best else {
        println!("recognised: nothing above p_min; no match");
        println!("verdict:    FAILED (not recognised); picture: {}", out.overlay);
        return;
    };
    let d = &best.detection;
    let place = match d.sample {
        Some(s) => format!(
            "sample {} (k = {}, grid {}x{}, cell row {} col {})",
            d.rect, s.k, s.grid.dv, s.grid.dh, s.cell.row, s.cell.col
        ),
        None => format!("box {}", d.rect),
    };
    println!(
        "recognised: {} with possibility {:.3} in {place}, {}",
        d.label,
        d.possibility.0,
        rank(out.answer, detections)
    );
    let m = &best.matched;
    println!(
        "matched:    {} in the right image, disparity {:.2} px (truth {:.0}), possibility {:.3}, {} ({})",
        m.match_rect,
        m.disparity,
        t.disparity,
        m.possibility.0,
        if m.accepted {
            "accepted"
        } else {
            "below the acceptance threshold"
        },
        m.winner.unwrap_or(m.method)
    );
    println!("3D point:   {}", point_text(best.point));
    let v = &out.verdict;
    let error = v.disparity_error.map_or("-".into(), |e| format!("{e:+.2} px"));
    let status = if v.success {
        "OK"
    } else if v.recognised {
        "FAILED (disparity off)"
    } else {
        "FAILED (best detection is not the entity)"
    };
    println!(
        "verdict:    {status}: disparity error {error} (tolerance {:.0} px); picture: {}; {:.1} s",
        v.tolerance_px, out.overlay, out.seconds
    );
}
