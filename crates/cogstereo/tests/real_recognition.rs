//! Recognition on real data: a face cognizer learnt from 10 LFW faces (paper preset).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo_testdata as common;

use cogstereo::cognition::Cognizer;
use cogstereo::features::{extract, FeatureVector};
use cogstereo::pipeline::Preset;
use cogstereo::recognition::cognizer_possibility;
use cogstereo::ColorImage;
use std::path::Path;

const TRAIN: usize = 10;

fn vectors(dir: &Path, preset: Preset) -> Vec<FeatureVector> {
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
        .iter()
        .map(|p| extract(&ColorImage::open(p).unwrap(), &preset.features()).unwrap())
        .collect()
}

/// Share of `p` above the floor.
fn accepted(p: &[f64], p_min: f64) -> f64 {
    p.iter().filter(|&&v| v > p_min).count() as f64 / p.len() as f64
}

/// TPR on the held-out faces and FPR on the non-faces of a face cognizer learnt from the first
/// `TRAIN` faces with `preset`, at the preset's p_min; `None` without the data.
fn face_rates(preset: Preset) -> Option<(f64, f64)> {
    let lfw = common::dataset("lfw-subset")?;
    let faces = vectors(&lfw.join("faces"), preset);
    let nonfaces = vectors(&lfw.join("nonfaces"), preset);
    let mut c = Cognizer::new("face", preset.features());
    c.learn_session(&faces[..TRAIN], &preset.cognition()).unwrap();
    let p_min = preset.config().recognition.p_min;
    let pf: Vec<f64> = faces[TRAIN..]
        .iter()
        .map(|f| cognizer_possibility(&c, f, p_min).0)
        .collect();
    let pn: Vec<f64> = nonfaces.iter().map(|f| cognizer_possibility(&c, f, p_min).0).collect();
    let (tpr, fpr) = (accepted(&pf, p_min), accepted(&pn, p_min));
    eprintln!("{preset} preset, one session of {TRAIN} faces: TPR {tpr:.3} FPR {fpr:.3}");
    Some((tpr, fpr))
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn paper_face_cognizer_accepts_faces_and_rejects_most_nonfaces() {
    let Some((tpr, fpr)) = face_rates(Preset::Paper) else {
        return;
    };
    // Measured: TPR 0.478, FPR 0.050 (raw hybrid features, 32 x 32, the first 10 faces).
    assert!(tpr > fpr + 0.2, "held-out faces must be recognised well above chance");
    assert!(fpr < 0.3, "most non-faces must be rejected");
}

#[test]
#[ignore = "needs ../shared; run by .ci/run"]
fn default_face_cognizer_accepts_most_faces_and_few_nonfaces() {
    let Some((tpr, fpr)) = face_rates(Preset::Default) else {
        return;
    };
    // Measured: TPR 0.956, FPR 0.040 (the first 10 faces; 20 random draws give 0.918 / 0.029).
    assert!(tpr >= 0.8 && fpr <= 0.08, "TPR {tpr:.3} FPR {fpr:.3}");
}
