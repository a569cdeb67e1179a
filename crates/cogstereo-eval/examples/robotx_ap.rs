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
use cogstereo::features::FeatureVector;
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

/// Every window of every taught size of each label, stepped by 1/`div` of its side, recognised
/// with the full descriptor (the decision without the scan's first stage), suppressed per label.
fn dense_scan(
    img: &ColorImage,
    cognizers: &[Cognizer],
    recognizer: &cogstereo::recognition::Recognizer,
    config: &cogstereo::pipeline::PipelineConfig,
    div: usize,
) -> Vec<cogstereo::recognition::Detection> {
    use rayon::prelude::*;
    // Per label: its median aspect, widths from its smallest to its largest taught one in steps
    // of 2^(1/3).
    let mut sizes: Vec<cogstereo::Extent> = Vec::new();
    for c in cognizers
        .iter()
        .filter(|c| c.label != BACKGROUND && !c.extents.is_empty())
    {
        let mut aspects: Vec<f64> = c.extents.iter().map(|e| e.h as f64 / e.w as f64).collect();
        aspects.sort_by(f64::total_cmp);
        let aspect = aspects[aspects.len() / 2];
        let lo = c.extents.iter().map(|e| e.w).min().unwrap().max(8) as f64;
        let hi = c.extents.iter().map(|e| e.w).max().unwrap() as f64;
        let mut w = lo;
        while w <= hi * 1.01 {
            let e = cogstereo::Extent {
                w: w.round() as usize,
                h: (w * aspect).round().max(8.0) as usize,
            };
            if !sizes.contains(&e) {
                sizes.push(e);
            }
            w *= 2f64.powf(1.0 / 3.0);
        }
    }
    eprintln!("dense sizes {sizes:?}");
    let mut windows = Vec::new();
    for e in &sizes {
        let (sx, sy) = ((e.w / div).max(2), (e.h / div).max(2));
        let mut y = 0;
        while y + e.h <= img.height() {
            let mut x = 0;
            while x + e.w <= img.width() {
                windows.push(Rect::new(x, y, e.w, e.h));
                x += sx;
            }
            y += sy;
        }
    }
    let found: Vec<cogstereo::recognition::Detection> = windows
        .par_iter()
        .filter_map(|&r| {
            let f = cogstereo::features::extract_sample(img, r, &config.features).ok()?;
            let (c, e) = recognizer.best_exponent(&f).ok()??;
            let p = e.exp();
            (p > config.recognition.p_min && cognizers[c].label != BACKGROUND).then(|| {
                cogstereo::recognition::Detection {
                    label: cognizers[c].label.clone(),
                    possibility: cogstereo::recognition::Possibility(p),
                    rect: r,
                    sample: None,
                    turn: Default::default(),
                }
            })
        })
        .collect();
    cogstereo::recognition::Suppression::scan(&config.recognition).apply(found)
}

/// The competing label of `--background`.
const BACKGROUND: &str = cogstereo::cognition::BACKGROUND_LABEL;

/// Raises every node's sigma to `scale` times the RMS distance from each session's samples to the
/// nearest sample of another session of the label (a session's made copies are one example;
/// another example shows how far the label varies), where another session exists.
fn label_wide(c: &mut Cognizer, ranges: &[std::ops::Range<usize>], scale: f64) {
    if ranges.len() < 2 {
        return;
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
    eprintln!("{}: label-wide sigma {sigma:.4} over {n} nodes", c.label);
    for node in &mut c.nodes {
        node.sigma = node.sigma.max(sigma);
        node.degenerated = false;
    }
}

/// The windows next to a taught box `r` (shifted by 0.6 of its side in 8 directions, and twice
/// its size about its centre: IoU < 0.3) that share less than 0.3 IoU with every box of `label` in the frame.
fn near_misses(
    img: &ColorImage,
    r: Rect,
    id: u64,
    coco: &Coco,
    names: &BTreeMap<u64, String>,
    label: &str,
    config: &cogstereo::pipeline::PipelineConfig,
) -> Vec<FeatureVector> {
    let (w, h) = (r.w as i64, r.h as i64);
    let (sx, sy) = ((0.6 * w as f64).round() as i64, (0.6 * h as f64).round() as i64);
    let mut rects: Vec<(i64, i64, i64, i64)> = Vec::new();
    for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)] {
        rects.push((r.x as i64 + dx * sx, r.y as i64 + dy * sy, w, h));
    }
    rects.push((r.x as i64 - w / 2, r.y as i64 - h / 2, 2 * w, 2 * h));
    rects
        .into_iter()
        .filter(|&(x, y, _, _)| x >= 0 && y >= 0)
        .map(|(x, y, w, h)| Rect::new(x as usize, y as usize, w as usize, h as usize))
        .filter(|q| q.fits(img.width(), img.height()))
        .filter(|q| {
            coco.annotations
                .iter()
                .filter(|a| a.image_id == id && names[&a.category_id] == label)
                .all(|a| q.iou(&rect(&a.bbox)) < 0.3)
        })
        .map(|q| cogstereo::features::extract_sample(img, q, &config.features).unwrap())
        .collect()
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
    if let Some(n) = opt("--candidates") {
        config.sampling.scan.candidates = n.parse().expect("--candidates N");
    }
    if let Some(n) = opt("--instances") {
        config.sampling.scan.instances = n.parse().expect("--instances N");
    }
    if let Some(m) = opt("--mode") {
        config.sampling.mode = m.parse().expect("mode");
    }
    let coco: Coco = serde_json::from_slice(&std::fs::read(dir.join("annotations.json")).unwrap()).unwrap();
    let names: BTreeMap<u64, String> = coco.categories.iter().map(|c| (c.id, c.name.clone())).collect();
    // Each label's sessions (one a box: its made samples) and taught sizes.
    let mut sessions: BTreeMap<String, Vec<Vec<FeatureVector>>> = BTreeMap::new();
    let mut extents: BTreeMap<String, Vec<cogstereo::Extent>> = BTreeMap::new();
    let label_fields = opt("--label-fields").map(|s| s.parse::<f64>().expect("--label-fields SCALE"));
    let flag = |name: &str| args.iter().any(|a| a == name);
    // `--mine-made`: a mined box gives its made samples (the taught box's variations) as
    // counter-examples, not only its own vector. `--near-miss`: windows next to each taught box
    // (IoU < 0.3) are counter-examples before any mining. `--background`: the counter-examples
    // are a competing label's sessions (the decision picks the nearest), not only bounds on the
    // fields.
    let (mine_made, near_miss, background) = (flag("--mine-made"), flag("--near-miss"), flag("--background"));
    let t0 = Instant::now();
    let teach_frames: Vec<(u64, ColorImage)> = coco
        .images
        .iter()
        .filter(|i| (teach.0..=teach.1).contains(&i.id))
        .map(|im| (im.id, ColorImage::open(dir.join(&im.file_name)).unwrap()))
        .collect();
    let mut counters: Vec<(String, Vec<FeatureVector>)> = Vec::new();
    for (id, img) in &teach_frames {
        for b in coco.annotations.iter().filter(|a| a.image_id == *id) {
            let r = rect(&b.bbox);
            if r.w < one_box::MIN_BOX_SIDE || r.h < one_box::MIN_BOX_SIDE || !r.fits(img.width(), img.height()) {
                continue;
            }
            let label = &names[&b.category_id];
            let made = one_box::samples_from_box(img, r, &config.features).unwrap();
            sessions
                .entry(label.clone())
                .or_default()
                .push(made.iter().map(|m| m.features.clone()).collect());
            let e = extents.entry(label.clone()).or_default();
            e.extend(made.iter().map(|m| m.rect.extent()));
            if near_miss {
                let v = near_misses(img, r, *id, &coco, &names, label, &config);
                if !v.is_empty() {
                    counters.push((label.clone(), v));
                }
            }
        }
    }
    let build = |counters: &[(String, Vec<FeatureVector>)]| -> Vec<Cognizer> {
        let mut cognizers: Vec<Cognizer> = Vec::new();
        let mut groups: Vec<(String, Vec<&Vec<FeatureVector>>)> =
            sessions.iter().map(|(l, s)| (l.clone(), s.iter().collect())).collect();
        if background && !counters.is_empty() {
            groups.push((BACKGROUND.into(), counters.iter().map(|(_, v)| v).collect()));
        }
        for (label, group) in &groups {
            let mut c = Cognizer::new(label, config.features);
            let mut ranges = Vec::new();
            for v in group {
                let first = c.nodes.len();
                c.learn_session(v, &config.cognition).unwrap();
                ranges.push(first..c.nodes.len());
            }
            for e in extents
                .get(label)
                .into_iter()
                .flatten()
                .chain(extents.values().flatten().take(1))
            {
                c.add_extent(*e);
            }
            if let Some(scale) = label_fields {
                label_wide(&mut c, &ranges, scale);
            }
            cognizers.push(c);
        }
        let negatives: Vec<Cognizer> = if background {
            Vec::new()
        } else {
            sessions
                .keys()
                .filter_map(|label| {
                    let mut n = Cognizer::new(label, config.features);
                    for (_, v) in counters.iter().filter(|(l, _)| l == label) {
                        n.learn_session(v, &config.cognition).unwrap();
                    }
                    (!n.nodes.is_empty()).then_some(n)
                })
                .collect()
        };
        resolve_conflicts(&mut cognizers, &negatives, &config.cognition);
        cognizers
    };
    let mut cognizers = build(&counters);
    if copies > 0 && copies < cognizers.len() {
        cognizers.truncate(copies);
    }
    // `--mine N`: N rounds of hard negatives: every box a scan of a teaching frame finds that
    // shares less than a quarter of its area with each truth box of its label becomes a
    // counter-example of that label.
    let rounds: usize = opt("--mine").map_or(0, |s| s.parse().expect("--mine N"));
    for round in 0..rounds {
        let mut mined = 0usize;
        for (id, img) in &teach_frames {
            for d in detect(img, &cognizers, &config.sampling, &config.recognition).unwrap() {
                if d.label == BACKGROUND {
                    continue;
                }
                let on_truth = coco.annotations.iter().any(|a| {
                    a.image_id == *id
                        && names[&a.category_id] == d.label
                        && cogstereo::recognition::containment(&d.rect, &rect(&a.bbox)) >= 0.25
                });
                if !on_truth {
                    let v = if mine_made && d.rect.w >= one_box::MIN_BOX_SIDE && d.rect.h >= one_box::MIN_BOX_SIDE {
                        one_box::samples_from_box(img, d.rect, &config.features)
                            .unwrap()
                            .into_iter()
                            .map(|m| m.features)
                            .collect()
                    } else {
                        vec![one_box::counter_example(img, &d, &config.features).unwrap().features]
                    };
                    counters.push((d.label.clone(), v));
                    mined += 1;
                }
            }
        }
        cognizers = build(&counters);
        eprintln!(
            "mining round {round}: {mined} false boxes, {} counter-examples in all",
            counters.iter().map(|c| c.1.len()).sum::<usize>()
        );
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
    // `--dense DIV`: instead of the scan's stages, every window at every taught size, stepped by
    // 1/DIV of its side, recognised with the full descriptor: the decision without a first stage.
    let dense: Option<usize> = opt("--dense").map(|s| s.parse().expect("--dense DIV"));
    let recognizer = cogstereo::recognition::Recognizer::new(&cognizers, &config.recognition).unwrap();
    let (mut inside, mut right, mut all, mut seeded) = (0usize, 0usize, 0usize, 0usize);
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
                // A scan of the box's neighbourhood (three times its size), the box itself a seed.
                let (gx, gy) = (r.x.saturating_sub(r.w), r.y.saturating_sub(r.h));
                let region = Rect::new(
                    gx,
                    gy,
                    (3 * r.w).min(img.width() - gx),
                    (3 * r.h).min(img.height() - gy),
                );
                let near = cogstereo::recognition::detect_within(
                    &img,
                    region,
                    Some(r),
                    &cognizers,
                    &config.sampling,
                    &config.recognition,
                )
                .unwrap();
                seeded += usize::from(
                    near.iter()
                        .any(|d| d.label == names[&b.category_id] && d.rect.iou(&r) >= 0.5),
                );
                if let Some((c, e)) = recognizer.best_exponent(&f).unwrap() {
                    if e.exp() > config.recognition.p_min && cognizers[c].label != BACKGROUND {
                        inside += 1;
                        right += usize::from(cognizers[c].label == names[&b.category_id]);
                    }
                }
            }
        }
        let t = Instant::now();
        let dets = match dense {
            Some(div) => dense_scan(&img, &cognizers, &recognizer, &config, div),
            None => detect(&img, &cognizers, &config.sampling, &config.recognition).unwrap(),
        };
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
        println!("truth boxes: {all}, above p_min {inside}, of the right label {right}; found near, seeded: {seeded}");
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
