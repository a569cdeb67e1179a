//! `cogstereo learn`: learn one training session of an entity (section 8, Eq. 15-17) into a
//! knowledge base: every sample given makes one session, which commits one node. With
//! `--annotations`, every box of a labelling tool's file teaches its label and counter-examples
//! are mined from the same frames, all in one transaction.

use crate::output;
use anyhow::{Context, Result};
use cogstereo::pipeline::Preset;
use cogstereo::teaching::annotations::{Annotations, FrameRange};
use cogstereo::teaching::frames::{MiningConfig, DEFAULT_ROUNDS};
use cogstereo::Rect;
use cogstereo_store::teach::{self, FramesLearnt, FramesLesson, Learnt, Lesson, LessonImage};
use cogstereo_store::{validate_label, KnowledgeBase};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Test hook, not for users: milliseconds to sleep after writing each sample, inside the learn
/// transaction. `tests/kb_durability.rs` uses it to SIGKILL a learn in the middle of its
/// transaction; before the first pause it prints [`PAUSE_MARKER`] on stderr.
pub const PAUSE_ENV: &str = "COGSTEREO_TEST_LEARN_PAUSE_MS";
/// What the test hook prints when the transaction has begun.
pub const PAUSE_MARKER: &str = "cogstereo-test: inside the learn transaction";

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file); created if missing.
    #[arg(long)]
    kb: PathBuf,
    /// The entity's label.
    #[arg(long, required_unless_present = "annotations")]
    label: Option<String>,
    /// A labelling tool's annotation file (COCO `.json`, Pascal VOC `.xml` or a folder of them, a
    /// YOLO folder with `classes.txt`, `obj.names` or `data.yaml`): every box teaches its label,
    /// then counter-examples are mined from the frames; nothing is learnt on any error.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["label", "crops", "negative", "dir", "images", "notes"])]
    annotations: Option<PathBuf>,
    /// With --annotations: teach from frames A-B only (numbered from 1 in the file's order).
    #[arg(long, value_name = "A-B", requires = "annotations")]
    frames: Option<FrameRange>,
    /// With --annotations: rounds of scanning the frames for false boxes and learning them as
    /// counter-examples (0: none).
    #[arg(long, default_value_t = DEFAULT_ROUNDS)]
    rounds: usize,
    /// A sample rectangle x,y,w,h: one per image in order, or one for all images; without it each
    /// image is one whole sample.
    #[arg(long = "crop", value_name = "X,Y,W,H")]
    crops: Vec<Rect>,
    /// Preset whose feature and cognition settings are used (paper, default).
    #[arg(long, default_value = "default")]
    preset: String,
    /// Store the session as a counter-example: "not this label".
    #[arg(long)]
    negative: bool,
    /// Also learn every PNG/JPEG image of this folder, in name order, as part of the session.
    #[arg(long, value_name = "FOLDER")]
    dir: Option<PathBuf>,
    /// Notes to keep with the entity (replaces its notes).
    #[arg(long)]
    notes: Option<String>,
    /// Print one JSON line instead of text.
    #[arg(long)]
    json: bool,
    /// The sample images.
    images: Vec<PathBuf>,
}

/// What `learn --json` prints: the knowledge base, then what the lesson did.
#[derive(Serialize)]
struct Printed<'a> {
    kb: &'a Path,
    #[serde(flatten)]
    learnt: &'a Learnt,
}

pub fn run(args: Args) -> Result<()> {
    if let Some(file) = &args.annotations {
        return run_annotations(&args, file);
    }
    let label = args.label.clone().unwrap_or_default();
    validate_label(&label)?;
    let paths = image_list(&args.images, args.dir.as_deref())?;
    let crops = pair_crops(&args.crops, paths.len())?;
    let preset = Preset::from_name(&args.preset)?;
    let mut kb = KnowledgeBase::open(&args.kb)?;
    // Refuse before the costly part.
    kb.check_features(&preset.features())?;

    let bar = progress(paths.len() as u64, args.json);
    let images = paths
        .par_iter()
        .zip(&crops)
        .map(|(path, crop)| {
            let img = LessonImage::open(path, *crop);
            bar.inc(1);
            img
        })
        .collect::<Result<Vec<_>, _>>()?;
    bar.finish_and_clear();
    let lesson = Lesson {
        label: label.clone(),
        preset,
        negative: args.negative,
        images,
    };
    let learnt = teach::learn(&mut kb, &lesson, &mut test_pause()?)?;
    if let Some(notes) = &args.notes {
        kb.set_notes(&label, notes)?;
    }
    if args.json {
        output::json_line(&Printed {
            kb: &args.kb,
            learnt: &learnt,
        })
    } else {
        println!("{}", learnt.text(&args.kb));
        Ok(())
    }
}

/// What `learn --annotations --json` prints.
#[derive(Serialize)]
struct PrintedFrames<'a> {
    kb: &'a Path,
    annotations: &'a Path,
    #[serde(flatten)]
    learnt: &'a FramesLearnt,
}

/// `learn --annotations FILE [--frames A-B]`.
fn run_annotations(args: &Args, file: &Path) -> Result<()> {
    let annotations = Annotations::open(file)?;
    let range = args.frames.unwrap_or(FrameRange {
        first: 1,
        last: annotations.images.len(),
    });
    let chosen = annotations.frames(range)?;
    let preset = Preset::from_name(&args.preset)?;
    let mut kb = KnowledgeBase::open(&args.kb)?;
    kb.check_features(&preset.features())?;
    let bar = progress(chosen.len() as u64, args.json);
    let frames = chosen
        .par_iter()
        .map(|(_, img)| {
            let decoded = LessonImage::open(&img.path, None).map(|l| (l, img.boxes.clone()));
            bar.inc(1);
            decoded
        })
        .collect::<Result<Vec<_>, _>>()?;
    bar.finish_and_clear();
    let lesson = FramesLesson {
        preset,
        frames,
        mining: MiningConfig {
            rounds: args.rounds,
            ..MiningConfig::default()
        },
    };
    let learnt = teach::learn_frames(&mut kb, &lesson, &mut test_pause()?)?;
    if args.json {
        output::json_line(&PrintedFrames {
            kb: &args.kb,
            annotations: file,
            learnt: &learnt,
        })
    } else {
        println!("{}", learnt.text(&args.kb));
        Ok(())
    }
}

/// The images given, then those of `dir` in name order.
fn image_list(images: &[PathBuf], dir: Option<&Path>) -> Result<Vec<PathBuf>> {
    let mut all = images.to_vec();
    if let Some(dir) = dir {
        let mut found = cogstereo_eval::dataset::image_files(dir)?;
        if found.is_empty() {
            anyhow::bail!("folder {} holds no PNG or JPEG image", dir.display());
        }
        found.sort();
        all.extend(found);
    }
    if all.is_empty() {
        anyhow::bail!("no sample images: give IMAGE... or --dir FOLDER");
    }
    Ok(all)
}

/// One crop per image: none (whole images), one for all, or one each in order.
fn pair_crops(crops: &[Rect], images: usize) -> Result<Vec<Option<Rect>>> {
    match crops {
        [] => Ok(vec![None; images]),
        [one] => Ok(vec![Some(*one); images]),
        many if many.len() == images => Ok(many.iter().copied().map(Some).collect()),
        many => anyhow::bail!(
            "{} --crop given for {images} images: give one per image, one for all, or none",
            many.len()
        ),
    }
}

/// A bar on stderr, hidden when stderr is not a terminal or the output is JSON.
fn progress(len: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("images");
    bar
}

/// The observer of the learn transaction: nothing, unless the test hook [`PAUSE_ENV`] is set.
fn test_pause() -> Result<impl FnMut(usize)> {
    let pause = match std::env::var(PAUSE_ENV) {
        Ok(ms) => {
            Some(Duration::from_millis(ms.parse().with_context(|| {
                format!("{PAUSE_ENV}={ms} is not a number of milliseconds")
            })?))
        }
        Err(_) => None,
    };
    Ok(move |j: usize| {
        if let Some(pause) = pause {
            if j == 0 {
                eprintln!("{PAUSE_MARKER}");
            }
            std::thread::sleep(pause);
        }
    })
}
