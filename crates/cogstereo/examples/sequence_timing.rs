//! Render time per frame of the synthetic sequence presets, next to a single scene's
//! (`generate`) at the same size and settings as the baseline.
//!
//! `cargo run --release -p cogstereo --example sequence_timing -- [frames]`

use cogstereo::synthetic::{generate, SceneConfig, Sequence, SequenceConfig};
use std::time::Instant;

/// Frames rendered per preset and size unless given.
const DEFAULT_FRAMES: usize = 30;
/// The sizes measured: the default scene and a WVGA machine-vision camera.
const SIZES: [[usize; 2]; 2] = [[320, 240], [752, 480]];

fn main() -> cogstereo::Result<()> {
    let frames = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(DEFAULT_FRAMES);
    for [width, height] in SIZES {
        let start = Instant::now();
        for seed in 0..frames as u64 {
            generate(&SceneConfig {
                width,
                height,
                seed,
                ..SceneConfig::default()
            })?;
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
        println!("{:15} {width}x{height}: {ms:7.1} ms per scene", "generate");
    }
    let presets = [
        ("drifting_buoys", SequenceConfig::drifting_buoys()),
        ("harbour", SequenceConfig::harbour()),
    ];
    for (name, preset) in presets {
        for [width, height] in SIZES {
            let seq = Sequence::new(SequenceConfig {
                width,
                height,
                ..preset.clone()
            })?;
            let start = Instant::now();
            let mut objects = 0;
            for frame in seq.iter().take(frames) {
                objects += frame?.truth.len();
            }
            let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
            let start = Instant::now();
            for i in 0..frames {
                objects += seq.truth(i)?.len();
            }
            let truth_ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
            println!(
                "{name:15} {width}x{height}: {ms:7.1} ms per frame, truth alone {truth_ms:6.2} ms ({objects} objects)"
            );
        }
    }
    Ok(())
}
