//! `cogstereo learn`: learn one training session of an entity (section 8, Eq. 15-17) into a
//! knowledge base: every sample given makes one session, which commits one node.

use crate::output;
use anyhow::{Context, Result};
use cogstereo::cognition::{one_box, Node};
use cogstereo::features::{extract_sample, FeatureConfig, FeatureVector};
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::{ColorImage, Rect};
use cogstereo_store::{content_hash, validate_label, KnowledgeBase, NewSession, SampleProvenance};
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
    #[arg(long)]
    label: String,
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

/// The counter-example session a one-box learn made from the same image.
#[derive(Serialize)]
struct CounterSession {
    session: cogstereo_store::SessionId,
    samples: usize,
}

/// What `learn` prints.
#[derive(Serialize)]
struct Learnt<'a> {
    kb: &'a Path,
    label: &'a str,
    session: cogstereo_store::SessionId,
    negative: bool,
    preset: &'a str,
    samples: usize,
    sigma: f64,
    cosine_spread: f64,
    dimension: usize,
    /// Sessions of this kind (positive or counter-example) the label now has.
    sessions: usize,
    /// One box taught: the counter-examples found elsewhere in its image, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    counter_examples: Option<CounterSession>,
}

pub fn run(args: Args) -> Result<()> {
    validate_label(&args.label)?;
    let images = image_list(&args.images, args.dir.as_deref())?;
    let crops = pair_crops(&args.crops, images.len())?;
    let preset = Preset::from_name(&args.preset)?;
    let features = preset.features();
    let mut kb = KnowledgeBase::open(&args.kb)?;
    // Refuse before the costly part.
    kb.check_features(&features)?;

    let config = preset.config();
    if let ([path], [Some(rect)], Preset::Default, false) = (&images[..], &crops[..], preset, args.negative) {
        // One box on one image: the default session makes its samples from it (issue 11).
        return learn_one_box(&args, &mut kb, path, *rect, &config);
    }

    let bar = progress(images.len() as u64, args.json);
    let samples = images
        .par_iter()
        .zip(&crops)
        .map(|(path, crop)| {
            let s = sample(path, *crop, &features);
            bar.inc(1);
            s
        })
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();

    let vectors: Vec<FeatureVector> = samples.iter().map(|s| s.features.clone()).collect();
    let node = Node::from_session(&args.label, &vectors, &preset.cognition())?;
    let session = NewSession {
        label: args.label.clone(),
        preset: preset.name().to_string(),
        features,
        node,
        negative: args.negative,
        samples,
    };
    let id = kb.learn_session_observed(&session, &mut test_pause()?)?;
    if let Some(notes) = &args.notes {
        kb.set_notes(&args.label, notes)?;
    }
    report(&args, &kb, &session, id, None)
}

/// Prints what one learn did: the session, and the counter-example session made with it.
fn report(
    args: &Args,
    kb: &KnowledgeBase,
    session: &NewSession,
    id: cogstereo_store::SessionId,
    counter: Option<(cogstereo_store::SessionId, usize)>,
) -> Result<()> {
    let entity = kb.entity(&args.label)?;
    let out = Learnt {
        kb: &args.kb,
        label: &args.label,
        session: id,
        negative: args.negative,
        preset: &session.preset,
        samples: session.samples.len(),
        sigma: session.node.sigma,
        cosine_spread: session.node.cosine_spread,
        dimension: session.node.centre.len(),
        sessions: entity.sessions.iter().filter(|s| s.negative == args.negative).count(),
        counter_examples: counter.map(|(id, n)| CounterSession {
            session: id,
            samples: n,
        }),
    };
    if args.json {
        output::json_line(&out)
    } else {
        let kind = if args.negative {
            "counter-example session"
        } else {
            "session"
        };
        println!(
            "learnt {kind} {} of '{}' into {}: {} sample(s), sigma {}, preset {}; '{}' now has {} {kind}(s)",
            out.session,
            out.label,
            out.kb.display(),
            out.samples,
            crate::commands::kb::short(out.sigma),
            out.preset,
            out.label,
            out.sessions
        );
        if let Some(c) = &out.counter_examples {
            println!(
                "learnt counter-example session {} of '{}': {} box(es) elsewhere in the image that looked like it",
                c.session, out.label, c.samples
            );
        }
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

/// One box on one image: the samples made from it as one session, and what a scan of the same
/// image finds elsewhere as a counter-example session. Each is one transaction.
fn learn_one_box(args: &Args, kb: &mut KnowledgeBase, path: &Path, rect: Rect, config: &PipelineConfig) -> Result<()> {
    let (img, hash) = read_image(path)?;
    let taught = one_box::teach(&img, rect, &args.label, config)
        .with_context(|| format!("crop {rect} of {}", path.display()))?;
    let provenance = |rect: Rect, what: String, features: FeatureVector| SampleProvenance {
        source: format!("{} ({what})", path.display()),
        crop: Some(rect),
        content_hash: hash.clone(),
        features,
    };
    let samples: Vec<SampleProvenance> = taught
        .made
        .iter()
        .map(|m| provenance(m.rect, format!("made: {}", m.variation), m.features.clone()))
        .collect();
    let vectors = taught.vectors();
    let counter = &taught.counter;
    let session = NewSession {
        label: args.label.clone(),
        preset: Preset::Default.name().to_string(),
        features: config.features,
        node: Node::from_session(&args.label, &vectors, &config.cognition)?,
        negative: false,
        samples,
    };
    let id = kb.learn_session_observed(&session, &mut test_pause()?)?;
    let counter_id = if counter.is_empty() {
        None
    } else {
        let negative = NewSession {
            node: Node::from_session(&args.label, &taught.counter_vectors(), &config.cognition)?,
            negative: true,
            samples: counter
                .iter()
                .map(|c| {
                    let turn = match c.turn.degrees() {
                        0 => String::new(),
                        d => format!(", turned {d:+} deg"),
                    };
                    provenance(
                        c.rect,
                        format!("counter-example: found elsewhere{turn}"),
                        c.features.clone(),
                    )
                })
                .collect(),
            ..session.clone()
        };
        Some((kb.learn_session(&negative)?, counter.len()))
    };
    if let Some(notes) = &args.notes {
        kb.set_notes(&args.label, notes)?;
    }
    report(args, kb, &session, id, counter_id)
}

/// Reads and decodes one image; also the SHA-256 of its bytes.
fn read_image(path: &Path) -> Result<(ColorImage, String)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read image {}", path.display()))?;
    let decoded =
        ::image::load_from_memory(&bytes).with_context(|| format!("cannot decode image {}", path.display()))?;
    let img = ColorImage::from_dynamic(&decoded).with_context(|| format!("image {}", path.display()))?;
    Ok((img, content_hash(&bytes)))
}

/// Reads one image, hashes its bytes and takes the features of its sample.
fn sample(path: &Path, crop: Option<Rect>, features: &FeatureConfig) -> Result<SampleProvenance> {
    let (img, hash) = read_image(path)?;
    if let Some(rect) = crop {
        one_box::check_box(&img, rect).with_context(|| format!("crop of {}", path.display()))?;
    }
    let rect = crop.unwrap_or_else(|| img.rect());
    let vector =
        extract_sample(&img, rect, features).with_context(|| format!("sample {rect} of {}", path.display()))?;
    Ok(SampleProvenance {
        source: path.display().to_string(),
        crop,
        content_hash: hash,
        features: vector,
    })
}

/// A bar on stderr, hidden when stderr is not a terminal or the output is JSON.
fn progress(len: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} samples") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("features");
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
