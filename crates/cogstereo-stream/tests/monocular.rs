//! The monocular mode on synthetic sequences with exact poses: one camera moving
//! sideways past the buoys, the red buoy taught from its box on frame 0, each frame paired with
//! the latest earlier frame at least the minimum baseline away.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::{one_box, Cognizer};
use cogstereo::geometry::{format_tum, CameraCalibration, CameraPose, Trajectory};
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::synthetic::monocular::{QUICK_HEIGHT, QUICK_WIDTH};
use cogstereo::synthetic::{MonocularConfig, MonocularSequence, ObjectKind};
use cogstereo::Point3;
use cogstereo_stream::{run_monocular, Event, FrameLine, MonoConfig, MonoRunner, MonoSource, StreamConfig, Summary};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// Frames of the sequences: 0.5 m of travel at 5 cm a frame.
const FRAMES: usize = 11;
/// Pairs frame t with frame t - 4 (0.2 m); t - 3 is 0.15 m away, too near.
const MIN_BASELINE_M: f64 = 0.18;

/// A monocular sequence written to `dir/frames/<time>.png`, its camera and the red buoy taught
/// on frame 0.
struct Mono {
    seq: MonocularSequence,
    camera: CameraCalibration,
    cognizers: Vec<Cognizer>,
    config: PipelineConfig,
}

fn sequence(dir: &Path, step_m: f64) -> Mono {
    let seq = MonocularSequence::new(MonocularConfig {
        frames: FRAMES,
        step_m,
        ..MonocularConfig::quick()
    })
    .unwrap();
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    for i in 0..seq.len() {
        let f = seq.frame(i).unwrap();
        f.image
            .save(dir.join(format!("frames/{:.6}.png", f.pose.time)))
            .unwrap();
    }
    let first = seq.frame(0).unwrap();
    let config = Preset::Default.config();
    let rect = first.object(ObjectKind::RedBuoy).unwrap().rect;
    let taught = one_box::teach(&first.image, rect, "red-buoy", &config).unwrap();
    Mono {
        camera: CameraCalibration {
            camera: seq.camera(),
            width: QUICK_WIDTH,
            height: QUICK_HEIGHT,
        },
        cognizers: taught.resolved(&config.features, &config.cognition).unwrap(),
        seq,
        config,
    }
}

impl Mono {
    fn run(&self, dir: &Path, poses: Vec<CameraPose>) -> (Summary, Vec<FrameLine>) {
        let source = MonoSource::open(&dir.join("frames"), Some(self.camera)).unwrap();
        let trajectory = Trajectory::new("poses.txt", poses).unwrap();
        let stream = StreamConfig {
            pipeline: self.config,
            ..StreamConfig::default()
        };
        let mono = MonoConfig {
            min_baseline: MIN_BASELINE_M,
            ..MonoConfig::default()
        };
        let mut runner = MonoRunner::new(&self.cognizers, self.camera, trajectory, stream, mono);
        let mut lines = Vec::new();
        let summary = run_monocular(&source, &mut runner, &AtomicBool::new(false), |e, _| {
            if let Event::Frame(line) = e {
                lines.push(line.clone());
            }
        });
        (summary, lines)
    }

    fn poses(&self) -> Vec<CameraPose> {
        (0..self.seq.len()).map(|i| self.seq.pose(i)).collect()
    }
}

fn distance(a: Point3, b: Point3) -> f64 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
}

/// Moving `step_m` a frame: the buoy is found on every frame, and its world point lies within 5%
/// of its range of the truth on most frames with a partner; the frames before have no 3D.
fn finds_the_buoy_in_the_world(step_m: f64) {
    let dir = tempfile::tempdir().unwrap();
    let mono = sequence(dir.path(), step_m);
    let (summary, lines) = mono.run(dir.path(), mono.poses());
    assert_eq!((summary.processed, summary.skipped.len()), (FRAMES, 0), "{summary:?}");
    let (mut located, mut near) = (0, 0);
    for line in &lines {
        let truth = mono.seq.frame(line.frame).unwrap();
        let buoy = truth.object(ObjectKind::RedBuoy).unwrap();
        let hit = line
            .detections
            .iter()
            .find(|d| d.rect.iou(&buoy.rect) >= 0.5)
            .unwrap_or_else(|| panic!("frame {}: {:?} vs {}", line.frame, line.detections, buoy.rect));
        if line.frame < 4 {
            // No earlier frame is 0.18 m away yet: detections without 3D, and why.
            assert!(hit.point.is_none() && line.partner.is_none(), "{line:?}");
            assert!(
                line.no_3d.as_deref().is_some_and(|w| w.contains("m or more away")),
                "{line:?}"
            );
            continue;
        }
        let partner = line.partner.unwrap();
        assert_eq!(partner.frame, line.frame - 4);
        assert!((partner.baseline - 0.2).abs() < 1e-9);
        assert_eq!(line.no_3d, None);
        located += 1;
        if let Some(p) = hit.point {
            let range = distance(buoy.centre, truth.pose.to_world(Point3 { x: 0.0, y: 0.0, z: 0.0 }));
            let error = distance(p, buoy.centre) / range;
            println!(
                "step {step_m} frame {}: {p:?} vs {:?}: {:.1}%",
                line.frame,
                buoy.centre,
                100.0 * error
            );
            near += usize::from(error < 0.05);
        }
    }
    assert_eq!(located, FRAMES - 4);
    assert!(
        near * 10 >= located * 8,
        "step {step_m}: {near} of {located} frames within 5%"
    );
}

#[test]
fn moving_right_the_views_are_turned_and_the_buoy_is_located_in_the_world() {
    finds_the_buoy_in_the_world(0.05);
}

#[test]
fn moving_left_the_buoy_is_located_in_the_world() {
    finds_the_buoy_in_the_world(-0.05);
}

#[test]
fn forward_motion_gives_no_3d_and_a_frame_without_a_pose_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let mono = sequence(dir.path(), 0.05);
    // The same images, told that the camera moved straight ahead; frame 2 has no pose (its
    // neighbours are 0.1 s away, more than the 0.05 s tolerance).
    let poses: Vec<CameraPose> = mono
        .poses()
        .into_iter()
        .filter(|p| (p.time - 0.2).abs() > 1e-9)
        .map(|p| CameraPose {
            position: Vector3::new(0.0, 0.0, p.position.x),
            ..p
        })
        .collect();
    // The poses round-trip through a TUM file.
    let text = format_tum(&poses);
    let poses = cogstereo::geometry::parse_tum(&text, Path::new("poses.txt"))
        .unwrap()
        .poses()
        .to_vec();
    let (summary, lines) = mono.run(dir.path(), poses);
    assert_eq!(summary.skipped.len(), 1, "{summary:?}");
    assert_eq!(summary.skipped[0].frame, 2);
    assert!(
        summary.skipped[0].reason.starts_with("no pose: poses.txt"),
        "{:?}",
        summary.skipped
    );
    for line in lines.iter().filter(|l| l.frame >= 5) {
        assert!(line.detections.iter().all(|d| d.point.is_none()), "{line:?}");
        let why = line.no_3d.as_deref().unwrap_or_default();
        assert!(why.contains("epipole"), "frame {}: {why}", line.frame);
        assert!(line.partner.is_some());
    }
    assert!(lines.iter().any(|l| l.frame >= 5));
}
