//! Average precision at IoU 0.5 on a COCO-annotated folder: every box of frames `A..=B` teaches
//! its label (the made samples of each box, one session a box, no mined counter-examples unless
//! `--mine`), every frame of `C..=D` is searched, boxes under `--ignore-under` px on a side are
//! neither found nor missed.
//!
//! `cargo run --release -p cogstereo-eval --example robotx_ap -- DIR [--teach 1-10] [--test 20-96]
//! [--mode scan|pyramid] [--labels N] [--label-fields SCALE] [--mine N]` (`--labels N` copies the
//! taught labels to N in all, or keeps the first N, to time many entities; `--label-fields` and
//! `--mine` are described where they act).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::{one_box, resolve_conflicts, Cognizer};
use cogstereo::pipeline::Preset;
use cogstereo::recognition::detect;
use cogstereo::{ColorImage, Rect};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Deserialize)]
struct Coco {
    images: Vec<CocoImage>,
    annotations: Vec<CocoBox>,
    categories: Vec<CocoCategory>,
}
#[derive(Deserialize)]
struct CocoImage {
    id: u64,
    file_name: String,
}
#[derive(Deserialize)]
struct CocoBox {
    image_id: u64,
    category_id: u64,
    bbox: [f64; 4],
}
#[derive(Deserialize)]
struct CocoCategory {
    id: u64,
    name: String,
}

fn range(s: &str) -> (u64, u64) {
    let (a, b) = s.split_once('-').expect("range A-B");
    (a.parse().expect("A"), b.parse().expect("B"))
}

fn rect(b: &[f64; 4]) -> Rect {
    Rect::new(
        b[0].round() as usize,
        b[1].round() as usize,
        b[2].round() as usize,
        b[3].round() as usize,
    )
}

/// COCO's 101-point interpolated AP from (score, true positive) pairs and the number of truths.
fn average_precision(mut hits: Vec<(f64, bool)>, truths: usize) -> f64 {
    if truths == 0 {
        return f64::NAN;
    }
    hits.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve = Vec::new();
    for (_, hit) in hits {
        if hit {
            tp += 1;
        } else {
            fp += 1;
        }
        curve.push((tp as f64 / truths as f64, tp as f64 / (tp + fp) as f64));
    }
    // Precision made monotone from the right.
    for i in (0..curve.len().saturating_sub(1)).rev() {
        curve[i].1 = curve[i].1.max(curve[i + 1].1);
    }
    (0..=100)
        .map(|k| {
            let r = k as f64 / 100.0;
            curve.iter().find(|(rec, _)| *rec >= r).map_or(0.0, |(_, p)| *p)
        })
        .sum::<f64>()
        / 101.0
}

// `u64::is_multiple_of` is newer than the workspace's rust-version.
#[allow(clippy::manual_is_multiple_of)]
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().expect("DIR"));
    let opt = |name: &str| args.iter().position(|a| a == name).map(|i| args[i + 1].clone());
    let teach = range(&opt("--teach").unwrap_or("1-10".into()));
    let test = range(&opt("--test").unwrap_or("20-96".into()));
    let ignore: f64 = opt("--ignore-under").map_or(12.0, |s| s.parse().unwrap());
    let copies: usize = opt("--labels").map_or(0, |s| s.parse().unwrap());
    let every: u64 = opt("--every").map_or(1, |s| s.parse().unwrap());
    let mut config = Preset::Default.config();
    if let Some(m) = opt("--mode") {
        config.sampling.mode = m.parse().expect("mode");
    }
    let coco: Coco = serde_json::from_slice(&std::fs::read(dir.join("annotations.json")).unwrap()).unwrap();
    let names: BTreeMap<u64, String> = coco.categories.iter().map(|c| (c.id, c.name.clone())).collect();
    let mut cognizers: BTreeMap<String, Cognizer> = BTreeMap::new();
    // Each label's sessions, as ranges of its nodes.
    let mut sessions: BTreeMap<String, Vec<std::ops::Range<usize>>> = BTreeMap::new();
    let label_fields = opt("--label-fields").map(|s| s.parse::<f64>().expect("--label-fields SCALE"));
    let t0 = Instant::now();
    for im in coco.images.iter().filter(|i| (teach.0..=teach.1).contains(&i.id)) {
        let img = ColorImage::open(dir.join(&im.file_name)).unwrap();
        for b in coco.annotations.iter().filter(|a| a.image_id == im.id) {
            let r = rect(&b.bbox);
            if r.w < one_box::MIN_BOX_SIDE || r.h < one_box::MIN_BOX_SIDE || !r.fits(img.width(), img.height()) {
                continue;
            }
            let label = &names[&b.category_id];
            let made = one_box::samples_from_box(&img, r, &config.features).unwrap();
            let c = cognizers
                .entry(label.clone())
                .or_insert_with(|| Cognizer::new(label, config.features));
            let v: Vec<_> = made.iter().map(|m| m.features.clone()).collect();
            let first = c.nodes.len();
            c.learn_session(&v, &config.cognition).unwrap();
            sessions.entry(label.clone()).or_default().push(first..c.nodes.len());
            for m in &made {
                c.add_extent(m.rect.extent());
            }
        }
    }
    if let Some(scale) = label_fields {
        // A node's field from the label's spread across its examples: `scale` times the RMS
        // distance from each session's samples to the nearest sample of another session of the
        // label (a session's made copies are one example; another example shows how far the label
        // varies), where another session exists.
        for (label, c) in cognizers.iter_mut() {
            let ranges = &sessions[label];
            if ranges.len() < 2 {
                continue;
            }
            let mut sum = 0.0;
            let mut n = 0usize;
            for (k, r) in ranges.iter().enumerate() {
                for i in r.clone() {
                    let nn = ranges
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != k)
                        .flat_map(|(_, o)| o.clone())
                        .map(|j| c.nodes[i].centre.distance_sq(&c.nodes[j].centre))
                        .min_by(f64::total_cmp);
                    if let Some(d) = nn {
                        sum += d;
                        n += 1;
                    }
                }
            }
            let sigma = scale * (sum / n.max(1) as f64).sqrt();
            eprintln!("{label}: label-wide sigma {sigma:.4} over {n} nodes");
            for node in &mut c.nodes {
                node.sigma = node.sigma.max(sigma);
                node.degenerated = false;
            }
        }
    }
    let mut cognizers: Vec<Cognizer> = cognizers.into_values().collect();
    resolve_conflicts(&mut cognizers, &[], &config.cognition);
    if copies > 0 && copies < cognizers.len() {
        cognizers.truncate(copies);
    }
    // `--mine N`: N rounds of hard negatives: every box a scan of a teaching frame finds that
    // shares less than a quarter of its area with each truth box of its label becomes a
    // counter-example of that label, and the fields shrink away from them.
    let rounds: usize = opt("--mine").map_or(0, |s| s.parse().expect("--mine N"));
    let mut counters: BTreeMap<String, Vec<cogstereo::features::FeatureVector>> = BTreeMap::new();
    for round in 0..rounds {
        let mut mined = 0usize;
        for im in coco.images.iter().filter(|i| (teach.0..=teach.1).contains(&i.id)) {
            let img = ColorImage::open(dir.join(&im.file_name)).unwrap();
            for d in detect(&img, &cognizers, &config.sampling, &config.recognition).unwrap() {
                let on_truth = coco.annotations.iter().any(|a| {
                    a.image_id == im.id
                        && names[&a.category_id] == d.label
                        && cogstereo::recognition::containment(&d.rect, &rect(&a.bbox)) >= 0.25
                });
                if !on_truth {
                    let f = cogstereo::features::extract_sample(&img, d.rect, &config.features).unwrap();
                    counters.entry(d.label.clone()).or_default().push(f);
                    mined += 1;
                }
            }
        }
        let negatives: Vec<Cognizer> = counters
            .iter()
            .map(|(label, v)| {
                let mut n = Cognizer::new(label, config.features);
                n.learn_session(v, &config.cognition).unwrap();
                n
            })
            .collect();
        resolve_conflicts(&mut cognizers, &negatives, &config.cognition);
        eprintln!("mining round {round}: {mined} counter-examples");
    }
    let base = cognizers.clone();
    for k in 0..copies.saturating_sub(base.len()) {
        let mut c = base[k % base.len()].clone();
        c.label = format!("{}-copy{k}", c.label);
        cognizers.push(c);
    }
    eprintln!(
        "taught {} labels ({} nodes) in {:.1}s, mode {}",
        cognizers.len(),
        cognizers.iter().map(|c| c.nodes.len()).sum::<usize>(),
        t0.elapsed().as_secs_f64(),
        config.sampling.mode.name()
    );
    let oracle = args.iter().any(|a| a == "--oracle");
    let recognizer = cogstereo::recognition::Recognizer::new(&cognizers, &config.recognition).unwrap();
    let (mut inside, mut right, mut all) = (0usize, 0usize, 0usize);
    let mut hits: BTreeMap<String, Vec<(f64, bool)>> = BTreeMap::new();
    let mut truths: BTreeMap<String, usize> = BTreeMap::new();
    let mut ms = Vec::new();
    for im in coco
        .images
        .iter()
        .filter(|i| (test.0..=test.1).contains(&i.id) && (i.id - test.0) % every == 0)
    {
        let img = ColorImage::open(dir.join(&im.file_name)).unwrap();
        if oracle {
            // The full descriptor on the truth boxes themselves: how many the decision accepts.
            for b in coco
                .annotations
                .iter()
                .filter(|a| a.image_id == im.id && a.bbox[2] >= ignore && a.bbox[3] >= ignore)
            {
                let r = rect(&b.bbox);
                if !r.fits(img.width(), img.height()) {
                    continue;
                }
                let f = cogstereo::features::extract_sample(&img, r, &config.features).unwrap();
                all += 1;
                if let Some((c, e)) = recognizer.best_exponent(&f).unwrap() {
                    if e.exp() > config.recognition.p_min {
                        inside += 1;
                        right += usize::from(cognizers[c].label == names[&b.category_id]);
                    }
                }
            }
        }
        let t = Instant::now();
        let dets = detect(&img, &cognizers, &config.sampling, &config.recognition).unwrap();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        for (id, label) in &names {
            let gts: Vec<&CocoBox> = coco
                .annotations
                .iter()
                .filter(|a| a.image_id == im.id && a.category_id == *id)
                .collect();
            let big = |b: &CocoBox| b.bbox[2] >= ignore && b.bbox[3] >= ignore;
            *truths.entry(label.clone()).or_default() += gts.iter().filter(|b| big(b)).count();
            let mut taken = vec![false; gts.len()];
            for d in dets.iter().filter(|d| &d.label == label) {
                let best = gts
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !taken[*i])
                    .map(|(i, g)| (i, rect(&g.bbox).iou(&d.rect)))
                    .filter(|(_, iou)| *iou >= 0.5)
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                match best {
                    Some((i, _)) => {
                        taken[i] = true;
                        if big(gts[i]) {
                            hits.entry(label.clone()).or_default().push((d.possibility.0, true));
                        }
                    }
                    None => hits.entry(label.clone()).or_default().push((d.possibility.0, false)),
                }
            }
        }
    }
    if oracle {
        println!("truth boxes: {all}, above p_min {inside}, of the right label {right}");
    }
    ms.sort_by(f64::total_cmp);
    for (label, n) in &truths {
        let h = hits.remove(label).unwrap_or_default();
        let tp = h.iter().filter(|x| x.1).count();
        println!(
            "{label}: AP50 {:.1}%  truths {n}  boxes {}  true {tp}",
            100.0 * average_precision(h.clone(), *n),
            h.len()
        );
    }
    println!(
        "frames {}  ms/frame median {:.0}  labels {}",
        ms.len(),
        ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN),
        cognizers.len()
    );
}
