//! `cogstereo demo --monocular DIR`: writes a monocular synthetic sequence for `cogstereo run
//! --monocular`: a camera moving sideways past the buoys
//! ([`MonocularSequence`]), its frames named by their timestamps, its exact poses as a TUM
//! trajectory, its camera as an EuRoC `sensor.yaml`, and the red buoy's box on the first frame.

use crate::output;
use anyhow::Context;
use cogstereo::geometry::{format_euroc_camera, format_tum};
use cogstereo::synthetic::{MonocularConfig, MonocularSequence, ObjectKind, SceneConfig};
use cogstereo::Rect;
use serde::Serialize;
use std::path::Path;

/// What was written.
#[derive(Serialize)]
struct Written {
    frames: String,
    poses: String,
    camera: String,
    /// The red buoy's box on the first frame, to teach it from.
    red_buoy: Rect,
    /// The commands that teach it and run the sequence.
    commands: [String; 2],
}

/// Writes the sequence of scene `seed` under `dir` and says what it wrote.
pub fn run(dir: &Path, seed: u64, json: bool) -> anyhow::Result<()> {
    let seq = MonocularSequence::new(MonocularConfig {
        scene: SceneConfig {
            seed,
            ..SceneConfig::default()
        },
        ..MonocularConfig::default()
    })?;
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).with_context(|| format!("cannot create {}", frames.display()))?;
    let mut poses = Vec::with_capacity(seq.len());
    let mut first_box = None;
    for i in 0..seq.len() {
        let f = seq.frame(i)?;
        f.image.save(frames.join(format!("{:.6}.png", f.pose.time)))?;
        first_box = first_box.or(f.object(ObjectKind::RedBuoy).map(|o| o.rect));
        poses.push(f.pose);
    }
    let red_buoy = first_box.context("the scene has no red buoy")?;
    let (poses_path, camera_path) = (dir.join("poses.txt"), dir.join("camera.yaml"));
    let write = |path: &Path, text: String| {
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write(&poses_path, format_tum(&poses))?;
    let (w, h) = (seq.frame(0)?.image.width(), seq.frame(0)?.image.height());
    write(&camera_path, format_euroc_camera(&seq.camera(), w, h))?;
    let shown = |p: &Path| p.display().to_string();
    let r = red_buoy;
    let written = Written {
        commands: [
            format!(
                "cogstereo learn --kb k.db --label red-buoy --crop {},{},{},{} {}",
                r.x,
                r.y,
                r.w,
                r.h,
                frames.join(format!("{:.6}.png", 0.0)).display()
            ),
            format!(
                "cogstereo run --monocular --poses {} --kb k.db --calib {} {}",
                shown(&poses_path),
                shown(&camera_path),
                shown(&frames)
            ),
        ],
        frames: shown(&frames),
        poses: shown(&poses_path),
        camera: shown(&camera_path),
        red_buoy,
    };
    if json {
        return output::json_line(&written);
    }
    println!(
        "{} frames in {}, poses {}, camera {}\nthen:\n  {}\n  {}",
        seq.len(),
        written.frames,
        written.poses,
        written.camera,
        written.commands[0],
        written.commands[1]
    );
    Ok(())
}
