//! The Rust side of `bench/python_overhead.py`: the hybrid features (Eq. 1-14, 32 x 32) of every
//! top-down sample of one image, timed run by run in this process, with the library call the
//! Python binding makes (`extract_each`). Prints one JSON object: the samples' rects (so that
//! Python computes the very same windows) and the milliseconds of each run.
//!
//! With RUNS 0 it runs once per line read from stdin and prints that run's milliseconds on a
//! line of its own, so that the benchmark can alternate Rust and Python run by run.
//!
//! With `bytes` last, each run starts from the image's 8-bit RGB bytes, as the binding's call
//! does (`ColorImage::from_rgb8`, then `extract_each`): a Rust caller holding a frame's bytes
//! does the same.
//!
//! `cargo run --release -p cogstereo --example features_all -- IMAGE [MAX_K] [RUNS] [bytes]`

use cogstereo::features::{extract_each, FeatureConfig};
use cogstereo::sampling::{top_down, SamplingConfig, DEFAULT_MAX_K};
use cogstereo::{ColorImage, Rect};
use std::hint::black_box;
use std::io::{BufRead, Write};
use std::time::Instant;

/// Runs unless given; max_k is `cogstereo bench`'s (28: 1651 samples on Motorcycle).
const DEFAULT_RUNS: usize = 11;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: features_all IMAGE [MAX_K] [RUNS]")?;
    let max_k = args.next().map(|a| a.parse()).transpose()?.unwrap_or(DEFAULT_MAX_K);
    let runs: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(DEFAULT_RUNS);
    let from_bytes = match args.next().as_deref() {
        None => false,
        Some("bytes") => true,
        Some(other) => return Err(format!("unknown mode {other:?}: expected `bytes`").into()),
    };
    let img = ColorImage::open(&path)?;
    let bytes = img.to_rgb8().into_raw();
    let sampling = SamplingConfig {
        max_k,
        ..SamplingConfig::default()
    };
    let rects: Vec<Rect> = top_down(img.width(), img.height(), &sampling)
        .iter()
        .map(|s| s.rect)
        .collect();
    let config = FeatureConfig::default();
    let run = || -> cogstereo::Result<f64> {
        let start = Instant::now();
        let fresh = match from_bytes {
            true => Some(ColorImage::from_rgb8(img.width(), img.height(), &bytes)?),
            false => None,
        };
        let rows = extract_each(fresh.as_ref().unwrap_or(&img), &rects, &config, |_, f| Ok(f));
        black_box(rows.map(|r| r.len()))?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    };
    if runs == 0 {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", serde_json::json!({ "rects": rects }))?;
        out.flush()?;
        for line in std::io::stdin().lock().lines() {
            line?;
            writeln!(out, "{}", run()?)?;
            out.flush()?;
        }
        return Ok(());
    }
    let ms: Vec<f64> = (0..runs).map(|_| run()).collect::<cogstereo::Result<_>>()?;
    println!("{}", serde_json::json!({ "rects": rects, "ms": ms }));
    Ok(())
}
