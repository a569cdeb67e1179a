//! Exploration aid for recognition descriptors (not an assertion):
//! `LAB="..." cargo test --release -p cogstereo --test lab_recognition -- --ignored --nocapture`.

mod common;

use cogstereo::features::{extract, Descriptor, Domain, FeatureConfig, FeatureVector};
use cogstereo::sampling::SampleSize;
use cogstereo::ColorImage;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::path::Path;

fn load(dir: &Path) -> Vec<Vec<ColorImage>> {
    let mut labels: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    labels.sort();
    labels
        .iter()
        .map(|l| {
            let mut f: Vec<_> = std::fs::read_dir(l).unwrap().map(|e| e.unwrap().path()).collect();
            f.sort();
            f.iter().map(|p| ColorImage::open(p).unwrap()).collect()
        })
        .collect()
}

fn config(spec: &str) -> FeatureConfig {
    let mut c = FeatureConfig::default();
    for kv in spec.split(',') {
        let (k, v) = kv.split_once('=').unwrap();
        match k {
            "g" => c.descriptor = Descriptor::Layout { grid: v.parse().unwrap() },
            "s" => c.size = Some(SampleSize::square(v.parse().unwrap())),
            "d" => c.domain = v.parse().unwrap(),
            _ => panic!("{k}"),
        }
    }
    c
}

fn d2(a: &FeatureVector, b: &FeatureVector) -> f64 {
    a.distance_sq(b)
}

#[test]
#[ignore = "lab"]
fn lab() {
    let Some(data) = common::data_dir() else { return };
    let digits = load(&data.join("uci-digits-8x8"));
    let lfw = load(&data.join("lfw-subset"));
    for spec in std::env::var("LAB").unwrap_or("g=4,d=time".into()).split(';') {
        let cfg = config(spec);
        let enc = |set: &Vec<Vec<ColorImage>>| -> Vec<Vec<FeatureVector>> {
            set.iter().map(|l| l.iter().map(|i| extract(i, &cfg).unwrap()).collect()).collect()
        };
        // Digits: 1-NN over 20 draws of 10 shots.
        let dv = enc(&digits);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut accs = Vec::new();
        for _ in 0..20 {
            let mut train = Vec::new();
            let mut test = Vec::new();
            for (l, vs) in dv.iter().enumerate() {
                let mut idx: Vec<usize> = (0..vs.len()).collect();
                idx.shuffle(&mut rng);
                train.extend(idx[..10].iter().map(|&i| (l, &vs[i])));
                test.extend(idx[10..].iter().map(|&i| (l, &vs[i])));
            }
            let ok = test
                .iter()
                .filter(|(l, v)| {
                    train.iter().min_by(|a, b| d2(a.1, v).total_cmp(&d2(b.1, v))).map(|t| t.0) == Some(*l)
                })
                .count();
            accs.push(ok as f64 / test.len() as f64);
        }
        let digits_acc = 100.0 * accs.iter().sum::<f64>() / accs.len() as f64;
        // LFW one-class: AUC of -min distance to 10 faces, faces vs nonfaces, over 20 draws.
        let lv = enc(&lfw);
        let (faces, non) = (&lv[0], &lv[1]);
        let mut aucs = Vec::new();
        for _ in 0..20 {
            let mut idx: Vec<usize> = (0..faces.len()).collect();
            idx.shuffle(&mut rng);
            let train: Vec<_> = idx[..10].iter().map(|&i| &faces[i]).collect();
            let score = |v: &FeatureVector| -train.iter().map(|t| d2(t, v)).fold(f64::INFINITY, f64::min);
            let pos: Vec<f64> = idx[10..].iter().map(|&i| score(&faces[i])).collect();
            let neg: Vec<f64> = non.iter().map(score).collect();
            let wins: f64 = pos
                .iter()
                .map(|p| neg.iter().map(|n| if p > n { 1.0 } else if p == n { 0.5 } else { 0.0 }).sum::<f64>())
                .sum();
            aucs.push(wins / (pos.len() * neg.len()) as f64);
        }
        let auc = aucs.iter().sum::<f64>() / aucs.len() as f64;
        eprintln!("{spec} (len {}): digits 1-NN {digits_acc:.1}%  LFW AUC {auc:.4}", cfg.len());
    }
}
