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

mod methods;
mod metrics;

pub use methods::{
    default_with_tensor, parse_recognition_methods, preset_method, preset_methods, recognition_method,
    recognition_method_names, RecognitionMethod, BASELINES, DEFAULT_RECOGNITION_METHOD, HOG_LOGREG, NEAREST_MEAN,
    NN_FEATURES, NN_PIXELS, RECOGNITION_METHODS,
};
use metrics::{bin_of, reliability, BinCounts};
pub use metrics::{ClosedSetMetrics, OneClassMetrics, RecognitionMetrics, RecognitionReport, ReliabilityBin};

use crate::dataset::{read_images, LabelledSet};
use crate::logreg::LogisticRegression;
use crate::metrics::{percent, roc_auc, MeanStd};
use crate::{EvalError, Named, Progress, Result};
use cogstereo::cognition::{resolve_conflicts, Cognizer, Node};
use cogstereo::features::{extract, FeatureConfig, FeatureVector, DEFAULT_SAMPLE_SIZE};
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::recognition::calibration::Calibration;
use cogstereo::recognition::{best_label, cognizer_possibility, recognize, Decision, RecognitionConfig, Status};
use cogstereo::sampling::resize;
use cogstereo::{ColorImage, Rect};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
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
/// Bins of the reliability diagram, equal widths over the decided label's possibility in [0, 1].
pub const RELIABILITY_BINS: usize = 10;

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
        small.planes().into_iter().flatten().map(|&v| f64::from(v)).collect(),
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

impl Decided {
    /// A baseline's answer: one label, decided and forced alike, with nothing else to say.
    fn baseline(label: Option<usize>) -> Self {
        Self {
            label,
            forced: label,
            status: None,
            possibility: None,
            confidence: None,
        }
    }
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
                Decided::baseline(l)
            }
            Model::Logistic { model, classes, refs } => {
                let l = match model {
                    Some(m) => classes.get(m.predict(f.as_slice())?).copied(),
                    None => Self::nearest(refs, f).map(|(l, _)| l),
                };
                Decided::baseline(l)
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
mod tests;
