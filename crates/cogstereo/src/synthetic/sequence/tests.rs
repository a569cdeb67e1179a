//! Tests of the sequences: determinism, truth against the rendered pixels, motion, occlusion.

use super::truth::Bounds;
use super::*;
use crate::synthetic::camera::render;

/// Small frames, one ray per pixel: quick at the dev profile's opt-level.
fn small(config: SequenceConfig) -> SequenceConfig {
    SequenceConfig {
        width: 160,
        height: 120,
        supersampling: 1,
        ..config
    }
}

fn is_red(scene: &Scene, x: usize, y: usize) -> bool {
    let [r, g, b] = [0, 1, 2].map(|c| scene.left.get(c, x, y));
    r > g + 30.0 && r > b + 30.0
}

/// The id of the first object of `kind`.
fn id_of(truth: &[TrackTruth], kind: ObjectKind) -> usize {
    truth.iter().position(|t| t.kind == kind).unwrap()
}

#[test]
fn same_config_same_bytes_in_any_order_and_seeds_differ() {
    let config = small(SequenceConfig::harbour());
    let a = Sequence::new(config.clone()).unwrap();
    let b = Sequence::new(config.clone()).unwrap();
    let late = a.frame(9).unwrap();
    let (x, y) = (a.frame(7).unwrap(), b.frame(7).unwrap());
    assert_eq!(x.scene.left, y.scene.left);
    assert_eq!(x.scene.right, y.scene.right);
    assert_eq!(x.scene.disparity, y.scene.disparity);
    assert_eq!(x.truth, y.truth);
    assert_eq!(a.frame(9).unwrap().scene.left, late.scene.left);
    // Noise and waves differ between frames.
    assert_ne!(x.scene.left, late.scene.left);
    let other = Sequence::new(SequenceConfig { seed: 2, ..config }).unwrap();
    assert_ne!(other.truth(7).unwrap(), x.truth);
}

#[test]
fn truth_boxes_hold_the_rendered_buoy_and_nothing_red_around_it() {
    let seq = Sequence::new(small(SequenceConfig::drifting_buoys())).unwrap();
    for index in [0, seq.len() / 2, seq.len() - 1] {
        let frame = seq.frame(index).unwrap();
        let s = &frame.scene;
        let truth = &frame.truth[id_of(&frame.truth, ObjectKind::RedBuoy)];
        assert_eq!(truth.visibility, Visibility::Full, "frame {index}");
        let r = truth.rect_left.unwrap();
        let inside = (r.y..r.bottom())
            .flat_map(|y| (r.x..r.right()).map(move |x| (x, y)))
            .filter(|&(x, y)| is_red(s, x, y))
            .count();
        assert!(inside * 2 > r.area(), "frame {index}: {inside} red of {r}");
        // A ring 2 to 5 px around the box.
        let (w, h) = (s.left.width(), s.left.height());
        let (mut ring, mut red) = (0, 0);
        for y in r.y.saturating_sub(5)..(r.bottom() + 5).min(h) {
            for x in r.x.saturating_sub(5)..(r.right() + 5).min(w) {
                let gap_x = (r.x.saturating_sub(x)).max((x + 1).saturating_sub(r.right()));
                let gap_y = (r.y.saturating_sub(y)).max((y + 1).saturating_sub(r.bottom()));
                if gap_x.max(gap_y) >= 2 {
                    ring += 1;
                    red += usize::from(is_red(s, x, y));
                }
            }
        }
        assert!(
            ring > 0 && red * 20 < ring,
            "frame {index}: {red} red of {ring} around {r}"
        );
        let o = &s.objects[truth.id.0];
        assert_eq!((o.kind, o.depth), (truth.kind, truth.depth));
    }
}

#[test]
fn truth_is_what_the_renderer_shows() {
    let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
    let o = seq.config().occluder.unwrap();
    for index in [0, o.frame - 4, o.frame] {
        let staged = seq.stage(index).unwrap();
        let view = render(&staged.world, &staged.geom, 0.0, 1);
        let w = staged.geom.width;
        for t in truth_of(&staged) {
            let mut b = Bounds::EMPTY;
            for (j, _) in view.object.iter().enumerate().filter(|(_, o)| **o == Some(t.id.0)) {
                b.add(j % w, j / w);
            }
            assert_eq!(b.rect(), t.rect_left, "frame {index}: {} {:?}", t.label, t.id);
        }
    }
}

#[test]
fn the_approaching_buoy_grows_more_than_twice_while_it_bobs_and_drifts() {
    let seq = Sequence::new(SequenceConfig::drifting_buoys()).unwrap();
    let red: Vec<TrackTruth> = (0..seq.len()).map(|i| seq.truth(i).unwrap().remove(0)).collect();
    let (first, last) = (red[0].rect_left.unwrap(), red[red.len() - 1].rect_left.unwrap());
    assert!(last.w >= 2 * first.w && last.h >= 2 * first.h, "{first} to {last}");
    assert!(red.iter().all(|t| t.visibility == Visibility::Full));
    let ys: Vec<f64> = red.iter().map(|t| t.position.y).collect();
    let swing = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - ys.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(swing > BOB_AMPLITUDE_M, "bobbing {swing} m");
    let drift = (red[red.len() - 1].position.x - red[0].position.x).abs();
    assert!(drift > 0.0 && drift <= MAX_DRIFT_M_S * 8.0 + 1e-9, "drift {drift} m");
    assert!((seq.rig.eye(3.0).x, seq.rig.eye(3.0).y) == (0.0, 0.0));
    // Disparity follows the depth.
    for t in &red {
        assert!((t.disparity - seq.geom.focal * BASELINE_M / t.depth).abs() < 1e-9);
    }
}

#[test]
fn the_occluder_hides_the_green_buoy_for_a_few_frames_then_uncovers_it() {
    let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
    let o = seq.config().occluder.unwrap();
    let truths: Vec<Vec<TrackTruth>> = (0..seq.len()).map(|i| seq.truth(i).unwrap()).collect();
    let green = id_of(&truths[0], ObjectKind::GreenBuoy);
    let post = truths[0].len() - 1;
    assert_eq!(truths[0][post].kind, ObjectKind::Post);
    let covered: Vec<usize> = (0..seq.len()).filter(|&i| truths[i][green].visible < 1.0).collect();
    assert!(
        covered.len() >= o.frames / 2 && covered.len() <= 2 * o.frames,
        "covered in frames {covered:?}"
    );
    assert!(covered.iter().all(|i| i.abs_diff(o.frame) <= o.frames), "{covered:?}");
    assert_eq!(truths[o.frame][green].visibility, Visibility::Hidden);
    assert_eq!(truths[o.frame][green].rect_left, None);
    for &i in &covered {
        let (g, p) = (
            truths[i][green].rect_whole.unwrap(),
            truths[i][post].rect_whole.unwrap(),
        );
        assert!(g.iou(&p) > 0.0, "frame {i}: post {p} does not cover the buoy {g}");
        assert!(truths[i][post].depth < truths[i][green].depth);
    }
    for i in [o.frame - o.frames * 2, o.frame + o.frames * 2] {
        assert_eq!(truths[i][green].visibility, Visibility::Full, "frame {i}");
    }
}

#[test]
fn ids_are_stable_and_two_red_buoys_stay_apart() {
    let seq = Sequence::new(small(SequenceConfig::harbour())).unwrap();
    let truths: Vec<Vec<TrackTruth>> = (0..seq.len()).map(|i| seq.truth(i).unwrap()).collect();
    let kinds: Vec<ObjectKind> = truths[0].iter().map(|t| t.kind).collect();
    let reds: Vec<usize> = (0..kinds.len()).filter(|&i| kinds[i] == ObjectKind::RedBuoy).collect();
    assert_eq!(reds.len(), 2);
    for (f, pair) in truths.windows(2).enumerate() {
        for (i, (a, b)) in pair[0].iter().zip(&pair[1]).enumerate() {
            assert_eq!((a.id, b.id, a.kind), (TrackId(i), TrackId(i), b.kind));
            let step = ((a.position.x - b.position.x).powi(2) + (a.position.y - b.position.y).powi(2)).sqrt();
            assert!(step < 0.1, "frame {f}: {} {i} jumps {step} m", a.label);
        }
        // The nearest red buoy of the next frame is the same one.
        for &r in &reds {
            let p = pair[0][r].position;
            let nearest = reds
                .iter()
                .min_by(|&&u, &&v| {
                    let d = |k: usize| {
                        let q = pair[1][k].position;
                        (q.x - p.x).powi(2) + (q.z - p.z).powi(2)
                    };
                    d(u).total_cmp(&d(v))
                })
                .copied();
            assert_eq!(nearest, Some(r));
        }
    }
}

#[test]
fn objects_out_of_view_are_marked() {
    let mut seq = Sequence::new(small(SequenceConfig::drifting_buoys())).unwrap();
    for part in &mut seq.actors[0].parts {
        part.shape = part.shape.moved(100.0, 0.0);
    }
    let t = seq.truth(0).unwrap().remove(0);
    assert_eq!(t.visibility, Visibility::OutOfView);
    assert_eq!(
        (t.rect_left, t.rect_whole, t.in_image, t.visible),
        (None, None, 0.0, 0.0)
    );
    assert_eq!(seq.frame(0).unwrap().truth[0], t);
}

#[test]
fn frames_come_lazily_in_order() {
    let seq = Sequence::new(SequenceConfig {
        frames: 3,
        occluder: None,
        ..small(SequenceConfig::harbour())
    })
    .unwrap();
    let frames: Vec<SequenceFrame> = seq.iter().collect::<Result<_>>().unwrap();
    assert_eq!(frames.iter().map(|f| f.index).collect::<Vec<_>>(), [0, 1, 2]);
    assert_eq!(frames[2].time_s, 2.0 / DEFAULT_FRAME_RATE_HZ);
    assert_ne!(frames[0].camera, frames[2].camera);
    assert_eq!(frames[1].truth.len(), frames[1].scene.objects.len());
    assert_eq!((&seq).into_iter().len(), 3);
    assert!(seq.frame(3).is_err());
    // A long stream is laid out as quickly and keeps its objects in view.
    let long = Sequence::new(SequenceConfig {
        frames: 10_000,
        ..small(SequenceConfig::harbour())
    })
    .unwrap();
    for index in [0, 5_000, 9_999] {
        let truth = long.truth(index).unwrap();
        assert!(
            truth[..truth.len() - 1].iter().all(|t| t.in_image == 1.0),
            "frame {index}"
        );
    }
    assert_eq!(long.frame(9_999).unwrap().index, 9_999);
}

#[test]
fn still_sequences_keep_their_truth() {
    let seq = Sequence::new(SequenceConfig {
        camera_motion: false,
        object_motion: false,
        ..small(SequenceConfig::harbour())
    })
    .unwrap();
    let (first, last) = (seq.truth(0).unwrap(), seq.truth(seq.len() - 1).unwrap());
    let still = |t: &[TrackTruth]| t[..t.len() - 1].to_vec();
    assert_eq!(still(&first), still(&last));
}

#[test]
fn bad_configs_are_errors_not_panics() {
    let base = SequenceConfig::harbour();
    let entity = |kind, first_m| Entity {
        kind,
        depth: DepthPath::fixed(first_m),
    };
    let bad = [
        SequenceConfig {
            frames: 0,
            ..base.clone()
        },
        SequenceConfig {
            width: 40,
            height: 30,
            ..base.clone()
        },
        SequenceConfig {
            fps: f64::NAN,
            ..base.clone()
        },
        SequenceConfig {
            noise_sigma: f32::NAN,
            ..base.clone()
        },
        SequenceConfig {
            illumination: f32::NAN,
            ..base.clone()
        },
        SequenceConfig {
            cast: vec![],
            ..base.clone()
        },
        SequenceConfig {
            cast: vec![entity(ObjectKind::RedBuoy, f64::NAN)],
            occluder: None,
            ..base.clone()
        },
        SequenceConfig {
            cast: vec![entity(ObjectKind::Cross, 8.0)],
            occluder: None,
            ..base.clone()
        },
        SequenceConfig {
            occluder: Some(Occluder {
                target: 9,
                frame: 1,
                frames: 4,
            }),
            ..base.clone()
        },
        SequenceConfig {
            occluder: Some(Occluder {
                target: 0,
                frame: 1000,
                frames: 4,
            }),
            ..base.clone()
        },
    ];
    for config in bad {
        let result = Sequence::new(config.clone());
        assert!(
            matches!(result, Err(Error::InvalidParameter { .. })),
            "{config:?}: {result:?}"
        );
    }
    let seq = Sequence::new(small(base)).unwrap();
    assert!(matches!(seq.truth(seq.len()), Err(Error::InvalidParameter { .. })));
}
