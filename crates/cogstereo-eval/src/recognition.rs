//! Recognition evaluation on a folder of labelled images, with baselines on the same draws.
//!
//! **Draws.** A ChaCha8 generator seeded with `seed` shuffles each label's images once per draw;
//! the first `shots` of each label are its training session, the rest its test samples. Every
//! method sees the same draws.
//!
//! **Methods.** Each row of [`RECOGNITION_METHODS`] (the presets, and the ablation steps between
//! them) learns one cognizer per label from one session (one RCE node per session in the paper's
//! mode, section 8; one per sample in the default's), optionally shrinks fields that overlap
//! another label, and decides with the core's [`recognize`] at its p_min (Eq. 19's highest P,
//! or the RCE network's three answers, [`Status`]). The baselines:
//! - `1nn-features`: the label of the nearest training vector (Euclidean), same features;
//! - `1nn-pixels`: the same on raw pixels at the standard sample size;
//! - `nearest-mean`: the label of the nearest class mean (Eq. 16's centre), same features;
//! - `hog+logreg`: multinomial logistic regression ([`crate::logreg`]) on HOG ([`crate::hog`]),
//!   taught on the same shots; in one-class mode, with one label and no other class to tell it
//!   from, it scores by minus the distance to the nearest training HOG vector.
//!
//! **Closed set** (every label learnt): accuracy (mean and sample std over draws) of the decided
//! label (for the three answers: identified, and the nearest label when uncertain; unknown counts
//! as wrong), the share rejected as unknown, the share identified and the accuracy on those, and
//! the forced accuracy: the label taken even outside every field (Eq. 19's highest unfloored P, or
//! the nearest node's label for the three answers; a sample whose every P underflows to 0 counts
//! as wrong).
//!
//! **One class** (only `--one-class LABEL` learnt): TPR on that label's held-out samples and FPR
//! on every sample of the other labels, at the preset's p_min; ROC AUC of the unfloored P against
//! the other labels, and against random square crops of a negatives folder. The baselines score
//! by minus their distance; having no threshold of their own, they report AUCs only.

use crate::dataset::{read_images, LabelledSet};
use crate::logreg::LogisticRegression;
use crate::metrics::{percent, roc_auc, MeanStd};
use crate::{EvalError, Named, Progress, Result};
use cogstereo::cognition::{resolve_conflicts, Cognizer, Node};
use cogstereo::features::{extract, Descriptor, FeatureConfig, FeatureVector, DEFAULT_SAMPLE_SIZE};
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::recognition::calibration::Calibration;
use cogstereo::recognition::{best_label, cognizer_possibility, recognize, Decision, RecognitionConfig, Status};
use cogstereo::sampling::resize;
use cogstereo::{ColorImage, Rect};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Training samples per label and draw (the paper trains with 10).
pub const DEFAULT_SHOTS: usize = 10;
/// Number of draws.
pub const DEFAULT_DRAWS: usize = 20;
/// Random crops taken from the negatives folder.
pub const NEGATIVE_CROPS: usize = 500;
/// Smallest side of a negative crop (px).
pub const NEGATIVE_SIDE_MIN: usize = 24;
/// Largest side of a negative crop (px).
pub const NEGATIVE_SIDE_MAX: usize = 128;
/// Mixed into the seed for the negative crops, so that they differ from the draws' stream.
const NEGATIVE_SEED_OFFSET: u64 = 0x6e65_6761_7469_7665;
/// The recognition method of `cogstereo recognize` without `--preset`.
pub const DEFAULT_RECOGNITION_METHOD: &str = "default";
/// Baseline names.
pub const NN_FEATURES: &str = "1nn-features";
pub const NN_PIXELS: &str = "1nn-pixels";
pub const NEAREST_MEAN: &str = "nearest-mean";
pub const HOG_LOGREG: &str = "hog+logreg";
/// The number of baselines, which run beside every selection of methods.
pub const BASELINES: usize = 4;
/// Bins of the reliability diagram, equal widths over the decided label's possibility in [0, 1].
pub const RELIABILITY_BINS: usize = 10;

/// A named recognition method: a row of [`RECOGNITION_METHODS`].
#[derive(Debug, Clone, Copy)]
pub struct RecognitionMethod {
    pub name: &'static str,
    /// One line for reports and `cogstereo eval methods`.
    pub summary: &'static str,
    /// Features, cognition and recognition stages (a function, so that preset rows follow the
    /// presets as they change).
    pub config: fn() -> PipelineConfig,
    /// Whether the learnt nodes' fields shrink where they overlap another label
    /// ([`resolve_conflicts`], which changes only per-sample nodes).
    pub resolve_conflicts: bool,
}

/// The paper preset with the default preset's descriptor: the first ablation step.
fn paper_with_layout() -> PipelineConfig {
    PipelineConfig {
        features: Preset::Default.features(),
        ..Preset::Paper.config()
    }
}

/// The default preset with each cell's structure tensor instead of its orientation histogram
/// (the default until the histograms passed the stream tests).
pub fn default_with_tensor() -> PipelineConfig {
    let mut cfg = Preset::Default.config();
    if let Descriptor::Layout { orientations, .. } = &mut cfg.features.descriptor {
        *orientations = 0;
    }
    cfg
}

/// The default preset deciding by Eq. 19 (the highest P) instead of the three answers.
fn default_by_eq19() -> PipelineConfig {
    let mut cfg = Preset::Default.config();
    cfg.recognition.decision = Decision::HighestPossibility;
    cfg
}

/// The presets and the ablation steps from `paper` to `default`, each changing one thing.
pub const RECOGNITION_METHODS: &[RecognitionMethod] = &[
    RecognitionMethod {
        name: "paper",
        summary: "paper preset: 48 raw hybrid statistics at 32x32, one node per session, sigma0 = 10, p_min 0.5",
        config: || Preset::Paper.config(),
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "paper+layout",
        summary: "ablation: paper preset on the default descriptor (4x4 layout with orientation + log frequency \
                  statistics), still one node per session",
        config: paper_with_layout,
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "layout+per-sample",
        summary: "ablation: the default's features and per-sample nodes (field 1.05 x leave-one-out spacing, \
                  floor 0.1), fields not shrunk on conflict, Eq. 19's highest P decides",
        config: default_by_eq19,
        resolve_conflicts: false,
    },
    RecognitionMethod {
        name: "rce-eq19",
        summary: "ablation: + classic RCE fields, bounded by the nearest node of another label (minimum field \
                  0.1, degenerated there); Eq. 19's highest P still decides",
        config: default_by_eq19,
        resolve_conflicts: true,
    },
    RecognitionMethod {
        name: DEFAULT_RECOGNITION_METHOD,
        summary: "the default preset: + the three answers (identified, uncertain: the nearest label, unknown)",
        config: || Preset::Default.config(),
        resolve_conflicts: true,
    },
    RecognitionMethod {
        name: "default-tensor",
        summary: "ablation: the default with each cell's structure tensor (Ch^2, Cv^2, Ch Cv per channel) instead of \
                  its histogram of 9 gradient orientations (the former default)",
        config: default_with_tensor,
        resolve_conflicts: true,
    },
];

/// The names of the table, comma-separated, for messages.
pub fn recognition_method_names() -> String {
    RECOGNITION_METHODS
        .iter()
        .map(|m| m.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Looks a method up by name.
pub fn recognition_method(name: &str) -> Result<&'static RecognitionMethod> {
    RECOGNITION_METHODS
        .iter()
        .find(|m| m.name == name)
        .ok_or_else(|| EvalError::UnknownMethod {
            name: name.to_string(),
            known: recognition_method_names(),
        })
}

/// The row that evaluates `preset` as `cogstereo recognize --preset` runs it.
pub fn preset_method(preset: Preset) -> Result<&'static RecognitionMethod> {
    recognition_method(preset.name())
}

/// The rows of every preset, in [`Preset::ALL`]'s order: what runs without `--methods`.
pub fn preset_methods() -> Vec<&'static RecognitionMethod> {
    Preset::ALL.iter().filter_map(|p| preset_method(*p).ok()).collect()
}

/// Parses a comma-separated list of method names; `all` is the whole table, an empty list the
/// presets ([`preset_methods`]).
pub fn parse_recognition_methods(list: &str) -> Result<Vec<&'static RecognitionMethod>> {
    let names: Vec<&str> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if names.is_empty() {
        return Ok(preset_methods());
    }
    if names == ["all"] {
        return Ok(RECOGNITION_METHODS.iter().collect());
    }
    names.into_iter().map(recognition_method).collect()
}

/// How the recognition evaluation runs.
#[derive(Debug, Clone)]
pub struct RecognitionEvalConfig {
    pub shots: usize,
    pub draws: usize,
    pub seed: u64,
    /// The methods evaluated (rows of [`RECOGNITION_METHODS`]).
    pub methods: Vec<&'static RecognitionMethod>,
    /// The features of the feature baselines.
    pub baseline_features: FeatureConfig,
    /// `Some(label)`: one-class mode.
    pub one_class: Option<String>,
    /// Crops taken from the negatives folder (one-class mode).
    pub negative_crops: usize,
}

impl Default for RecognitionEvalConfig {
    fn default() -> Self {
        Self {
            shots: DEFAULT_SHOTS,
            draws: DEFAULT_DRAWS,
            seed: 0,
            methods: preset_methods(),
            baseline_features: Preset::Default.features(),
            one_class: None,
            negative_crops: NEGATIVE_CROPS,
        }
    }
}

/// What a method is.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Cognition(&'static RecognitionMethod),
    NearestFeatures,
    NearestPixels,
    NearestMean,
    HogLogistic,
}

/// How a feature space's vectors are made from an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    /// The configuration's descriptor.
    Features,
    /// Raw pixels at the configuration's size.
    Pixels,
    /// HOG ([`crate::hog`]).
    Hog,
}

/// Feature vectors of every image, per label.
type Encoded = Vec<Vec<FeatureVector>>;

/// Raw pixels of `img` resized to `size`: all three planes, row-major.
fn pixel_vector(img: &ColorImage, config: &FeatureConfig) -> Result<FeatureVector> {
    let small = resize(img, img.rect(), config.size.unwrap_or(DEFAULT_SAMPLE_SIZE))?;
    Ok(FeatureVector::new(
        small.planes().iter().flatten().map(|&v| f64::from(v)).collect(),
    )?)
}

/// One feature space: how its vectors are made, and those of every image.
struct Space {
    config: FeatureConfig,
    encoding: Encoding,
    labels: Encoded,
    negatives: Vec<FeatureVector>,
}

impl Space {
    fn encode(set: &LabelledSet, negatives: &[ColorImage], config: FeatureConfig, encoding: Encoding) -> Result<Self> {
        let enc = |img: &ColorImage| -> Result<FeatureVector> {
            match encoding {
                Encoding::Pixels => pixel_vector(img, &config),
                Encoding::Features => Ok(extract(img, &config)?),
                Encoding::Hog => Ok(FeatureVector::new(crate::hog::hog(img)?)?),
            }
        };
        let labels = set
            .labels
            .iter()
            .map(|l| l.images.par_iter().map(enc).collect())
            .collect::<Result<_>>()?;
        let negatives = negatives.par_iter().map(enc).collect::<Result<_>>()?;
        Ok(Self {
            config,
            encoding,
            labels,
            negatives,
        })
    }
}

/// One draw: per label, the indices of its training and test images.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    pub train: Vec<Vec<usize>>,
    pub test: Vec<Vec<usize>>,
}

/// The draws: each label's images shuffled, the first `shots` for training.
pub fn make_draws(sizes: &[usize], shots: usize, draws: usize, seed: u64) -> Vec<Draw> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..draws)
        .map(|_| {
            let (mut train, mut test) = (Vec::new(), Vec::new());
            for &n in sizes {
                let mut idx: Vec<usize> = (0..n).collect();
                idx.shuffle(&mut rng);
                let rest = idx.split_off(shots.min(n));
                train.push(idx);
                test.push(rest);
            }
            Draw { train, test }
        })
        .collect()
}

/// Random square crops of `images`, from a fixed seed.
pub fn negative_crops(images: &[ColorImage], count: usize, seed: u64) -> Result<Vec<ColorImage>> {
    if images.is_empty() {
        return Ok(Vec::new());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ NEGATIVE_SEED_OFFSET);
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let img = &images[rng.random_range(0..images.len())];
        let limit = img.width().min(img.height());
        let hi = NEGATIVE_SIDE_MAX.min(limit);
        let side = if hi > NEGATIVE_SIDE_MIN {
            rng.random_range(NEGATIVE_SIDE_MIN..=hi)
        } else {
            hi
        };
        let x = rng.random_range(0..=img.width() - side);
        let y = rng.random_range(0..=img.height() - side);
        out.push(img.crop(Rect::new(x, y, side, side))?);
    }
    Ok(out)
}

/// A trained method of one draw.
enum Model {
    Cognizers {
        cognizers: Vec<Cognizer>,
        recognition: RecognitionConfig,
        /// Fitted on the learnt nodes alone (leave-one-out), never on the test vectors; only for
        /// the three answers.
        calibration: Option<Calibration>,
    },
    /// Training vectors with their label index.
    Nearest(Vec<(usize, FeatureVector)>),
    Means(Vec<(usize, FeatureVector)>),
    /// A classifier of the learnt labels (their indices, in class order), and the training
    /// vectors for one-class scores.
    Logistic {
        model: Option<LogisticRegression>,
        classes: Vec<usize>,
        refs: Vec<(usize, FeatureVector)>,
    },
}

/// One session per learnt label, with the configuration's cognition stage.
fn learn(cfg: &PipelineConfig, label: &str, vectors: &[FeatureVector]) -> Result<Cognizer> {
    let mut c = Cognizer::new(label, cfg.features);
    c.learn_session(vectors, &cfg.cognition)?;
    Ok(c)
}

/// A test decision: the label, or unknown; and the label taken even below p_min; and, for the
/// cognizers, the three answers' status.
struct Decided {
    label: Option<usize>,
    forced: Option<usize>,
    status: Option<Status>,
    /// The decided label's possibility (cognizers only).
    possibility: Option<f64>,
    /// The forced label's calibrated confidence (cognizers with a calibration only).
    confidence: Option<f64>,
}

impl Model {
    /// Trains on `learnt` labels of `draw`.
    fn train(kind: Kind, space: &Space, set: &LabelledSet, draw: &Draw, learnt: &[usize]) -> Result<Self> {
        let session =
            |l: usize| -> Vec<FeatureVector> { draw.train[l].iter().map(|&i| space.labels[l][i].clone()).collect() };
        Ok(match kind {
            Kind::Cognition(m) => {
                let cfg = (m.config)();
                let mut cognizers: Vec<Cognizer> = learnt
                    .iter()
                    .map(|&l| learn(&cfg, &set.labels[l].label, &session(l)))
                    .collect::<Result<_>>()?;
                if m.resolve_conflicts {
                    resolve_conflicts(&mut cognizers, &[], &cfg.cognition);
                }
                // The confidence is of the nearest label, which only the three answers force.
                let calibration = (cfg.recognition.decision == Decision::Nearest)
                    .then(|| Calibration::fit(&cognizers))
                    .flatten();
                Model::Cognizers {
                    cognizers,
                    recognition: cfg.recognition,
                    calibration,
                }
            }
            Kind::NearestFeatures | Kind::NearestPixels => Model::Nearest(
                learnt
                    .iter()
                    .flat_map(|&l| session(l).into_iter().map(move |v| (l, v)))
                    .collect(),
            ),
            Kind::HogLogistic => {
                let refs: Vec<(usize, FeatureVector)> = learnt
                    .iter()
                    .flat_map(|&l| session(l).into_iter().map(move |v| (l, v)))
                    .collect();
                // One learnt label (one-class mode) leaves nothing to tell it from.
                let model = if learnt.len() >= 2 {
                    let samples: Vec<(usize, &[f64])> = refs
                        .iter()
                        .map(|(l, v)| (learnt.iter().position(|x| x == l).unwrap_or(0), v.as_slice()))
                        .collect();
                    Some(LogisticRegression::fit(&samples, learnt.len())?)
                } else {
                    None
                };
                Model::Logistic {
                    model,
                    classes: learnt.to_vec(),
                    refs,
                }
            }
            Kind::NearestMean => Model::Means(
                learnt
                    .iter()
                    .map(|&l| {
                        Ok((
                            l,
                            Node::from_session(&set.labels[l].label, &session(l), &Default::default())?.centre,
                        ))
                    })
                    .collect::<Result<_>>()?,
            ),
        })
    }

    /// The nearest stored vector's label and its distance.
    fn nearest(refs: &[(usize, FeatureVector)], f: &FeatureVector) -> Option<(usize, f64)> {
        refs.iter()
            .map(|(l, v)| (*l, v.distance_sq(f)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn label_of(set: &LabelledSet, name: Option<String>) -> Option<usize> {
        let name = name?;
        set.labels.iter().position(|l| l.label == name)
    }

    fn decide(&self, set: &LabelledSet, f: &FeatureVector) -> Result<Decided> {
        Ok(match self {
            Model::Cognizers {
                cognizers,
                recognition,
                calibration,
            } => {
                let r = recognize(cognizers, f, recognition);
                let forced = match recognition.decision {
                    Decision::HighestPossibility => best_label(cognizers, f).map(str::to_string),
                    Decision::Nearest => r.nearest.clone(),
                };
                Decided {
                    possibility: r.label.is_some().then_some(r.possibility.value()),
                    label: Self::label_of(set, r.label),
                    forced: Self::label_of(set, forced),
                    status: Some(r.status),
                    confidence: calibration.and_then(|c| c.confidence_of(cognizers, f)),
                }
            }
            Model::Nearest(refs) | Model::Means(refs) => {
                let l = Self::nearest(refs, f).map(|(l, _)| l);
                Decided {
                    label: l,
                    forced: l,
                    status: None,
                    possibility: None,
                    confidence: None,
                }
            }
            Model::Logistic { model, classes, refs } => {
                let l = match model {
                    Some(m) => classes.get(m.predict(f.as_slice())?).copied(),
                    None => Self::nearest(refs, f).map(|(l, _)| l),
                };
                Decided {
                    label: l,
                    forced: l,
                    status: None,
                    possibility: None,
                    confidence: None,
                }
            }
        })
    }

    /// One-class score: the unfloored possibility, or minus the distance.
    fn score(&self, f: &FeatureVector) -> f64 {
        match self {
            Model::Cognizers { cognizers, .. } => cognizers
                .iter()
                .map(|c| cognizer_possibility(c, f, 0.0).value())
                .fold(0.0, f64::max),
            Model::Nearest(refs) | Model::Means(refs) | Model::Logistic { refs, .. } => {
                Self::nearest(refs, f).map_or(f64::NEG_INFINITY, |(_, d)| -d.sqrt())
            }
        }
    }

    /// One-class acceptance at p_min; `None` for the baselines.
    fn accepts(&self, f: &FeatureVector) -> Option<bool> {
        match self {
            Model::Cognizers {
                cognizers, recognition, ..
            } => Some(recognize(cognizers, f, recognition).label.is_some()),
            _ => None,
        }
    }
}

/// Closed-set metrics of a method (percentages).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClosedSetMetrics {
    /// The decided label (the three answers: identified, or the nearest label when uncertain).
    pub accuracy: MeanStd,
    /// Answered unknown.
    pub rejected: f64,
    pub accuracy_forced: f64,
    /// The cognizers' three answers: the share identified and the accuracy on those; `None` for
    /// the baselines.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identified: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy_identified: Option<f64>,
    /// Expected calibration error of the forced label's confidence (points): the mean over
    /// [`RELIABILITY_BINS`] bins of |accuracy - mean confidence|, weighted by the bins' counts;
    /// `None` without a calibration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration_error: Option<f64>,
    /// The same of the decided label's possibility (Eq. 19), binned the same way.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub possibility_calibration_error: Option<f64>,
}

/// One bin of a reliability diagram: the vectors whose confidence (or possibility) lies in
/// `[from, to)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReliabilityBin {
    pub from: f64,
    pub to: f64,
    pub count: usize,
    /// Mean confidence and accuracy (percent) of the bin's vectors; `None` when empty.
    pub mean_confidence: Option<f64>,
    pub accuracy: Option<f64>,
}

/// Counts of one bin: vectors, their summed possibility, the correct ones.
#[derive(Debug, Clone, Copy, Default)]
struct BinCounts {
    count: usize,
    possibility: f64,
    correct: usize,
}

/// The bin of possibility `p` (1 falls in the last).
fn bin_of(p: f64) -> usize {
    ((p * RELIABILITY_BINS as f64) as usize).min(RELIABILITY_BINS - 1)
}

/// The diagram and the expected calibration error (points) of summed bin counts; `None`
/// without decided vectors.
fn reliability(bins: &[BinCounts; RELIABILITY_BINS]) -> (Vec<ReliabilityBin>, Option<f64>) {
    let total: usize = bins.iter().map(|b| b.count).sum();
    let width = 1.0 / RELIABILITY_BINS as f64;
    let mut error = 0.0;
    let diagram = bins
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let mean = (b.count > 0).then(|| b.possibility / b.count as f64);
            let accuracy = percent(b.correct, b.count);
            if let (Some(m), Some(a)) = (mean, accuracy) {
                error += b.count as f64 / total as f64 * (a - 100.0 * m).abs();
            }
            ReliabilityBin {
                from: i as f64 * width,
                to: (i + 1) as f64 * width,
                count: b.count,
                mean_confidence: mean,
                accuracy,
            }
        })
        .collect();
    (diagram, (total > 0).then_some(error))
}

/// One-class metrics of a method, means over draws; rates in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OneClassMetrics {
    pub tpr: Option<f64>,
    pub fpr: Option<f64>,
    pub auc: Option<f64>,
    pub auc_negatives: Option<f64>,
}

/// A method's metrics in either mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RecognitionMetrics {
    ClosedSet(ClosedSetMetrics),
    OneClass(OneClassMetrics),
}

impl RecognitionMetrics {
    /// Whether every reported number is finite (`null` allowed).
    pub fn is_finite(&self) -> bool {
        match self {
            RecognitionMetrics::ClosedSet(m) => [m.accuracy.mean, m.accuracy.std, m.rejected, m.accuracy_forced]
                .iter()
                .chain(m.identified.iter())
                .chain(m.accuracy_identified.iter())
                .chain(m.calibration_error.iter())
                .all(|v| v.is_finite()),
            RecognitionMetrics::OneClass(m) => [m.tpr, m.fpr, m.auc, m.auc_negatives]
                .iter()
                .flatten()
                .all(|v| v.is_finite()),
        }
    }
}

/// The recognition evaluation, in the JSON form of the issue.
#[derive(Debug, Clone, Serialize)]
pub struct RecognitionReport {
    pub dataset: String,
    pub shots: usize,
    pub draws: usize,
    pub default_method: String,
    /// The learnt label in one-class mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_class: Option<String>,
    pub methods: Named<RecognitionMetrics>,
    /// Closed set: each cognition method's reliability diagram of the decided label's
    /// possibility over every draw.
    pub reliability: Named<Vec<ReliabilityBin>>,
    /// For the report (not in the JSON): the feature baselines' features.
    #[serde(skip)]
    pub baseline_features: String,
    /// Negative crops used (not in the JSON).
    #[serde(skip)]
    pub negatives: usize,
}

/// Per-draw counts of a closed-set method.
#[derive(Default)]
struct ClosedCounts {
    total: usize,
    correct: usize,
    rejected: usize,
    forced: usize,
    /// Vectors with a status, identified ones, and the correct among those.
    with_status: usize,
    identified: usize,
    identified_correct: usize,
    /// The decided vectors by possibility.
    bins: [BinCounts; RELIABILITY_BINS],
    /// Every vector by its forced label's confidence.
    confidence_bins: [BinCounts; RELIABILITY_BINS],
}

fn closed_set_draw(model: &Model, space: &Space, set: &LabelledSet, draw: &Draw) -> Result<ClosedCounts> {
    let mut c = ClosedCounts::default();
    for (l, idx) in draw.test.iter().enumerate() {
        for &i in idx {
            let d = model.decide(set, &space.labels[l][i])?;
            c.total += 1;
            c.correct += usize::from(d.label == Some(l));
            c.rejected += usize::from(d.label.is_none());
            c.forced += usize::from(d.forced == Some(l));
            if let Some(p) = d.possibility {
                let b = &mut c.bins[bin_of(p)];
                b.count += 1;
                b.possibility += p;
                b.correct += usize::from(d.label == Some(l));
            }
            if let Some(p) = d.confidence {
                let b = &mut c.confidence_bins[bin_of(p)];
                b.count += 1;
                b.possibility += p;
                b.correct += usize::from(d.forced == Some(l));
            }
            if let Some(status) = d.status {
                c.with_status += 1;
                if status == Status::Identified {
                    c.identified += 1;
                    c.identified_correct += usize::from(d.label == Some(l));
                }
            }
        }
    }
    Ok(c)
}

fn one_class_draw(model: &Model, space: &Space, target: usize, draw: &Draw) -> OneClassMetrics {
    let positives: Vec<&FeatureVector> = draw.test[target].iter().map(|&i| &space.labels[target][i]).collect();
    let others: Vec<&FeatureVector> = space
        .labels
        .iter()
        .enumerate()
        .filter(|(l, _)| *l != target)
        .flat_map(|(_, v)| v.iter())
        .collect();
    let scores = |v: &[&FeatureVector]| -> Vec<f64> { v.iter().map(|f| model.score(f)).collect() };
    let rate = |v: &[&FeatureVector]| -> Option<f64> {
        let acc: Option<Vec<bool>> = v.iter().map(|f| model.accepts(f)).collect();
        acc.and_then(|a| percent(a.iter().filter(|x| **x).count(), a.len()))
    };
    let pos = scores(&positives);
    let negatives: Vec<&FeatureVector> = space.negatives.iter().collect();
    OneClassMetrics {
        tpr: rate(&positives),
        fpr: rate(&others),
        auc: roc_auc(&pos, &scores(&others)),
        auc_negatives: roc_auc(&pos, &scores(&negatives)),
    }
}

fn mean_of(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Option<Vec<f64>> = values.collect();
    v.and_then(|v| crate::metrics::mean(&v))
}

/// Runs the evaluation. `negatives` is the folder of background images for one-class mode.
pub fn evaluate_recognition(
    set: &LabelledSet,
    negatives: Option<&Path>,
    config: &RecognitionEvalConfig,
    progress: &dyn Progress,
) -> Result<RecognitionReport> {
    if config.shots == 0 || config.draws == 0 {
        return Err(EvalError::InvalidParameter {
            name: "--shots/--draws",
            reason: "both must be at least 1".into(),
        });
    }
    let target = config.one_class.as_deref().map(|l| set.label_index(l)).transpose()?;
    for (i, l) in set.labels.iter().enumerate() {
        let needs_tests = target.is_none_or(|t| t == i);
        if needs_tests && l.images.len() <= config.shots {
            return Err(EvalError::InvalidParameter {
                name: "--shots",
                reason: format!(
                    "label '{}' has {} images: {} shots leave none to test (use fewer shots)",
                    l.label,
                    l.images.len(),
                    config.shots
                ),
            });
        }
    }
    let crops = match (target, negatives) {
        (Some(_), Some(dir)) => negative_crops(&read_images(dir)?, config.negative_crops, config.seed)?,
        _ => Vec::new(),
    };
    // The methods and the feature spaces they need, each space encoded once.
    let mut methods: Vec<(String, Kind)> = config
        .methods
        .iter()
        .map(|m| (m.name.to_string(), Kind::Cognition(m)))
        .collect();
    methods.push((NN_FEATURES.into(), Kind::NearestFeatures));
    methods.push((NN_PIXELS.into(), Kind::NearestPixels));
    methods.push((NEAREST_MEAN.into(), Kind::NearestMean));
    methods.push((HOG_LOGREG.into(), Kind::HogLogistic));
    let baseline = config.baseline_features;
    let space_of = |k: Kind| -> (FeatureConfig, Encoding) {
        match k {
            Kind::Cognition(m) => ((m.config)().features, Encoding::Features),
            Kind::NearestPixels => (baseline, Encoding::Pixels),
            Kind::NearestFeatures | Kind::NearestMean => (baseline, Encoding::Features),
            Kind::HogLogistic => (baseline, Encoding::Hog),
        }
    };
    let mut spaces: Vec<Space> = Vec::new();
    for (_, k) in &methods {
        let (fc, enc) = space_of(*k);
        if !spaces.iter().any(|s| s.config == fc && s.encoding == enc) {
            spaces.push(Space::encode(set, &crops, fc, enc)?);
        }
    }
    let sizes: Vec<usize> = set.labels.iter().map(|l| l.images.len()).collect();
    let draws = make_draws(&sizes, config.shots, config.draws, config.seed);
    let learnt: Vec<usize> = match target {
        Some(t) => vec![t],
        None => (0..set.labels.len()).collect(),
    };
    let mut results = Vec::with_capacity(methods.len());
    let mut diagrams = Vec::new();
    for (name, kind) in &methods {
        let (fc, enc) = space_of(*kind);
        let space = spaces
            .iter()
            .find(|s| s.config == fc && s.encoding == enc)
            .ok_or_else(|| EvalError::InvalidParameter {
                name: "feature space",
                reason: format!("{fc} was not encoded"),
            })?;
        let per_draw: Vec<Model> = draws
            .par_iter()
            .map(|d| {
                let m = Model::train(*kind, space, set, d, &learnt);
                progress.advance(1);
                m
            })
            .collect::<Result<_>>()?;
        let metrics = match target {
            None => {
                let counts: Vec<ClosedCounts> = per_draw
                    .par_iter()
                    .zip(&draws)
                    .map(|(m, d)| closed_set_draw(m, space, set, d))
                    .collect::<Result<_>>()?;
                let acc: Vec<f64> = counts.iter().filter_map(|c| percent(c.correct, c.total)).collect();
                let total: usize = counts.iter().map(|c| c.total).sum();
                let sum = |f: fn(&ClosedCounts) -> usize| counts.iter().map(f).sum::<usize>();
                let identified = sum(|c| c.identified);
                let summed = |of: fn(&ClosedCounts) -> &[BinCounts; RELIABILITY_BINS]| {
                    let mut bins = [BinCounts::default(); RELIABILITY_BINS];
                    for c in &counts {
                        for (total, b) in bins.iter_mut().zip(of(c)) {
                            total.count += b.count;
                            total.possibility += b.possibility;
                            total.correct += b.correct;
                        }
                    }
                    bins
                };
                let (_, possibility_calibration_error) = reliability(&summed(|c| &c.bins));
                let (diagram, calibration_error) = reliability(&summed(|c| &c.confidence_bins));
                if calibration_error.is_some() {
                    diagrams.push((name.clone(), diagram));
                }
                RecognitionMetrics::ClosedSet(ClosedSetMetrics {
                    accuracy: MeanStd::of(&acc).unwrap_or(MeanStd { mean: 0.0, std: 0.0 }),
                    rejected: percent(sum(|c| c.rejected), total).unwrap_or(0.0),
                    accuracy_forced: percent(sum(|c| c.forced), total).unwrap_or(0.0),
                    identified: percent(identified, sum(|c| c.with_status)),
                    accuracy_identified: percent(sum(|c| c.identified_correct), identified),
                    calibration_error,
                    possibility_calibration_error,
                })
            }
            Some(t) => {
                let per: Vec<OneClassMetrics> = per_draw
                    .par_iter()
                    .zip(&draws)
                    .map(|(m, d)| one_class_draw(m, space, t, d))
                    .collect();
                RecognitionMetrics::OneClass(OneClassMetrics {
                    tpr: mean_of(per.iter().map(|m| m.tpr)),
                    fpr: mean_of(per.iter().map(|m| m.fpr)),
                    auc: mean_of(per.iter().map(|m| m.auc)),
                    auc_negatives: mean_of(per.iter().map(|m| m.auc_negatives)),
                })
            }
        };
        results.push((name.clone(), metrics));
    }
    Ok(RecognitionReport {
        dataset: set.name(),
        shots: config.shots,
        draws: config.draws,
        default_method: DEFAULT_RECOGNITION_METHOD.to_string(),
        one_class: config.one_class.clone(),
        methods: Named(results),
        reliability: Named(diagrams),
        baseline_features: baseline.to_string(),
        negatives: crops.len(),
    })
}

/// Total progress steps of [`evaluate_recognition`]: one per method and draw.
pub fn progress_steps(config: &RecognitionEvalConfig) -> u64 {
    ((config.methods.len() + BASELINES) * config.draws) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::LabelImages;
    use crate::NoProgress;
    use cogstereo::cognition::NodeMode;
    use cogstereo::features::layout::DEFAULT_ORIENTATIONS;

    /// Two labels: dark images ramping left to right and bright ones ramping top to bottom, with
    /// a little variation (HOG sees only the direction, the paper's statistics the brightness).
    fn two_labels(n: usize) -> LabelledSet {
        let mk = |base: f32| -> Vec<ColorImage> {
            (0..n)
                .map(|i| {
                    let g: Vec<f32> = (0..64)
                        .map(|p| {
                            let ramp = if base < 128.0 { p % 8 } else { p / 8 };
                            base + 3.0 * ramp as f32 + ((p * 7 + i * 3) % 5) as f32
                        })
                        .collect();
                    ColorImage::from_grey(8, 8, g).unwrap()
                })
                .collect()
        };
        LabelledSet {
            root: "tiny".into(),
            labels: vec![
                LabelImages {
                    label: "dark".into(),
                    images: mk(20.0),
                },
                LabelImages {
                    label: "bright".into(),
                    images: mk(220.0),
                },
            ],
        }
    }

    #[test]
    fn the_method_table_has_the_presets_and_one_change_per_step() {
        let mut names: Vec<&str> = RECOGNITION_METHODS.iter().map(|m| m.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), RECOGNITION_METHODS.len());
        for p in Preset::ALL {
            assert_eq!((preset_method(p).unwrap().config)(), p.config(), "{p}");
        }
        assert!(preset_method(Preset::Default).unwrap().resolve_conflicts);
        let names_of = |v: Vec<&RecognitionMethod>| v.iter().map(|m| m.name).collect::<Vec<_>>();
        assert_eq!(names_of(preset_methods()), ["paper", "default"]);
        assert_eq!(names_of(RecognitionEvalConfig::default().methods), ["paper", "default"]);
        assert_eq!(names_of(parse_recognition_methods("").unwrap()), ["paper", "default"]);
        assert_eq!(
            parse_recognition_methods("all").unwrap().len(),
            RECOGNITION_METHODS.len()
        );
        assert_eq!(
            names_of(parse_recognition_methods(" paper+layout ,default").unwrap()),
            ["paper+layout", "default"]
        );
        let err = parse_recognition_methods("paper,hog").unwrap_err().to_string();
        assert!(err.contains("hog") && err.contains("layout+per-sample"), "{err}");
        // Each step changes one stage of the one before it.
        let cfg = |n: &str| (recognition_method(n).unwrap().config)();
        let (paper, layout, per_sample) = (cfg("paper"), cfg("paper+layout"), cfg("layout+per-sample"));
        assert!(matches!(layout.features.descriptor, Descriptor::Layout { .. }));
        assert_eq!(
            PipelineConfig {
                features: paper.features,
                ..layout
            },
            paper
        );
        assert_eq!(layout.cognition.mode, NodeMode::PerSession);
        assert_eq!(per_sample.cognition.mode, NodeMode::PerSample);
        assert_eq!(
            PipelineConfig {
                cognition: layout.cognition,
                ..per_sample
            }
            .features,
            layout.features
        );
        assert!(!recognition_method("layout+per-sample").unwrap().resolve_conflicts);
        // Conflicts resolved, then the decision: the default.
        assert_eq!(per_sample, cfg("rce-eq19"));
        assert!(recognition_method("rce-eq19").unwrap().resolve_conflicts);
        assert_eq!(per_sample.recognition.decision, Decision::HighestPossibility);
        let default = cfg("default");
        assert_eq!(default.recognition.decision, Decision::Nearest);
        assert_eq!(
            PipelineConfig {
                recognition: per_sample.recognition,
                ..default
            },
            per_sample
        );
        assert_eq!(cfg("paper").recognition.decision, Decision::HighestPossibility);
        // The default's histograms, and the ablation that changes the descriptor only.
        assert!(matches!(
            default.features.descriptor,
            Descriptor::Layout {
                orientations: DEFAULT_ORIENTATIONS,
                ..
            }
        ));
        let tensor = cfg("default-tensor");
        assert!(matches!(
            tensor.features.descriptor,
            Descriptor::Layout { orientations: 0, .. }
        ));
        assert_eq!(
            PipelineConfig {
                features: default.features,
                ..tensor
            },
            default
        );
    }

    #[test]
    fn every_row_runs_beside_the_baselines() {
        let set = two_labels(6);
        let cfg = RecognitionEvalConfig {
            shots: 3,
            draws: 2,
            methods: parse_recognition_methods("all").unwrap(),
            ..Default::default()
        };
        let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
        assert_eq!(r.methods.0.len(), RECOGNITION_METHODS.len() + BASELINES);
        assert_eq!(
            progress_steps(&cfg),
            ((RECOGNITION_METHODS.len() + BASELINES) * 2) as u64
        );
        assert!(r.methods.get("paper+layout").is_some_and(RecognitionMetrics::is_finite));
    }

    #[test]
    fn draws_are_deterministic_disjoint_and_sized() {
        let d = make_draws(&[5, 7], 2, 3, 42);
        assert_eq!(d, make_draws(&[5, 7], 2, 3, 42));
        assert_ne!(d[0], d[1]);
        for draw in &d {
            assert_eq!(draw.train[1].len(), 2);
            assert_eq!(draw.test[1].len(), 5);
            assert!(draw.train[0].iter().all(|i| !draw.test[0].contains(i)));
        }
    }

    #[test]
    fn separable_labels_are_recognised_by_every_method() {
        let set = two_labels(6);
        let cfg = RecognitionEvalConfig {
            shots: 3,
            draws: 2,
            ..Default::default()
        };
        let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
        assert_eq!(r.methods.0.len(), Preset::ALL.len() + BASELINES);
        for (name, m) in &r.methods.0 {
            let RecognitionMetrics::ClosedSet(m) = m else {
                panic!("closed set expected")
            };
            assert_eq!(m.accuracy_forced, 100.0, "{name}");
            assert!(m.accuracy.mean + m.rejected <= 100.0 + 1e-9);
        }
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["methods"]["1nn-pixels"]["accuracy"]["mean"].is_number());
        assert!(json["methods"][HOG_LOGREG]["accuracy"]["mean"].is_number());
        assert!(json["methods"]["1nn-pixels"].get("identified").is_none());
        let RecognitionMetrics::ClosedSet(d) = r.methods.get("default").unwrap() else {
            panic!()
        };
        assert!(d.identified.is_some_and(|v| v > 0.0 && v <= 100.0), "{d:?}");
        assert_eq!(d.accuracy_identified, Some(100.0));
        assert!(json.get("one_class").is_none());
    }

    #[test]
    fn one_class_reports_rates_and_aucs() {
        let set = two_labels(6);
        let cfg = RecognitionEvalConfig {
            shots: 3,
            draws: 2,
            one_class: Some("dark".into()),
            ..Default::default()
        };
        let r = evaluate_recognition(&set, None, &cfg, &NoProgress).unwrap();
        for (name, m) in &r.methods.0 {
            let RecognitionMetrics::OneClass(m) = m else {
                panic!("one class expected")
            };
            assert_eq!(m.auc, Some(1.0), "{name}");
            assert_eq!(m.auc_negatives, None);
        }
        let RecognitionMetrics::OneClass(paper) = r.methods.get("paper").unwrap() else {
            panic!()
        };
        assert_eq!(paper.fpr, Some(0.0));
        assert!(paper.tpr.is_some());
        let RecognitionMetrics::OneClass(nn) = r.methods.get(NN_PIXELS).unwrap() else {
            panic!()
        };
        assert_eq!(nn.tpr, None);
        let bad = RecognitionEvalConfig {
            one_class: Some("cats".into()),
            ..cfg.clone()
        };
        assert!(evaluate_recognition(&set, None, &bad, &NoProgress)
            .unwrap_err()
            .to_string()
            .contains("cats"));
        let many = RecognitionEvalConfig { shots: 6, ..cfg };
        assert!(evaluate_recognition(&set, None, &many, &NoProgress)
            .unwrap_err()
            .to_string()
            .contains("dark"));
    }

    #[test]
    fn reliability_bins_and_calibration_error() {
        let mut bins = [BinCounts::default(); RELIABILITY_BINS];
        // Ten vectors at P 0.95, nine correct; ten at P 0.55, three correct.
        bins[bin_of(0.95)] = BinCounts {
            count: 10,
            possibility: 9.5,
            correct: 9,
        };
        bins[bin_of(0.55)] = BinCounts {
            count: 10,
            possibility: 5.5,
            correct: 3,
        };
        assert_eq!(bin_of(1.0), RELIABILITY_BINS - 1);
        assert_eq!(bin_of(0.0), 0);
        let (diagram, error) = reliability(&bins);
        assert_eq!(diagram.len(), RELIABILITY_BINS);
        assert_eq!(diagram[9].accuracy, Some(90.0));
        assert_eq!(diagram[5].mean_confidence, Some(0.55));
        assert_eq!(diagram[0].accuracy, None);
        // (10 * |90 - 95| + 10 * |30 - 55|) / 20 = 15 points.
        assert!((error.unwrap() - 15.0).abs() < 1e-9);
        assert_eq!(reliability(&[BinCounts::default(); RELIABILITY_BINS]).1, None);
    }

    #[test]
    fn negative_crops_are_reproducible_squares() {
        let imgs = vec![
            ColorImage::filled(200, 100, [1.0; 3]),
            ColorImage::filled(30, 30, [2.0; 3]),
        ];
        let a = negative_crops(&imgs, 20, 7).unwrap();
        assert_eq!(a, negative_crops(&imgs, 20, 7).unwrap());
        assert!(a
            .iter()
            .all(|c| c.width() == c.height() && c.width() >= NEGATIVE_SIDE_MIN && c.width() <= 100));
    }
}
