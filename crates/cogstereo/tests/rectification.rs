//! Rectification recovers horizontal epipolar lines: a rectified synthetic rig whose right camera
//! is turned by a known small rotation (and shifted a little off the baseline), with lens
//! distortion, is rectified back; matching points then share rows to within 0.5 px (the issue's
//! bound), checked on projected 3D points and on rendered, remapped images.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::geometry::sample_window;
use cogstereo::geometry::{
    stereo_rectify, Camera, Distortion, Point2, RectifyConfig, Side, StereoRig, UndistortConfig,
};
use cogstereo::{ColorImage, Rect};
use nalgebra::{Rotation3, Vector3};

const WIDTH: usize = 321;
const HEIGHT: usize = 241;
/// The bound on |dy| after rectification.
const MAX_DY_PX: f64 = 0.5;

/// A rectified rig turned: right camera rotated by (0.02, -0.03, 0.015) rad, offset 2 mm up and
/// 3 mm forward on a 120 mm baseline, both lenses with barrel distortion.
fn turned_rig() -> StereoRig {
    let mut rig = StereoRig::rectified(300.0, 160.0, 160.0, 120.0, 120.0, WIDTH, HEIGHT, None).unwrap();
    let turn = Rotation3::from_euler_angles(0.02, -0.03, 0.015);
    rig.rotation = *turn.matrix();
    rig.translation = turn * Vector3::new(-120.0, 2.0, 3.0);
    let lens = |k1| Distortion {
        k1,
        k2: 0.02,
        p1: 0.0005,
        ..Default::default()
    };
    rig.left = Camera {
        distortion: lens(-0.12),
        ..rig.left
    };
    rig.right = Camera {
        distortion: lens(-0.1),
        ..rig.right
    };
    rig
}

#[test]
fn projected_points_share_rows_after_rectification() {
    let rig = turned_rig();
    assert!(!rig.is_rectified());
    let rect = stereo_rectify(&rig, &RectifyConfig::default()).unwrap();
    let cfg = UndistortConfig::default();
    let mut worst = 0.0f64;
    for i in 0..50 {
        let t = i as f64;
        let x = Vector3::new((t * 0.37).sin() * 300.0, (t * 0.61).cos() * 200.0, 600.0 + 40.0 * t);
        let (Some(l), Some(r)) = (
            rig.left.project(&x),
            rig.right.project(&(rig.rotation * x + rig.translation)),
        ) else {
            continue;
        };
        let l = rect.rectify_point(Side::Left, l, &cfg).unwrap();
        let r = rect.rectify_point(Side::Right, r, &cfg).unwrap();
        worst = worst.max((l.y - r.y).abs());
    }
    eprintln!("synthetic rig, projected points: max |dy| after rectification {worst:.2e} px");
    assert!(worst < 1e-6, "{worst}");
    // Before rectification the rows disagree by pixels.
    let x = Vector3::new(250.0, -150.0, 800.0);
    let dy_raw = rig.left.project(&x).unwrap().y - rig.right.project(&(rig.rotation * x + rig.translation)).unwrap().y;
    assert!(dy_raw.abs() > 3.0, "{dy_raw}");
}

/// A smooth texture on the plane Z = `PLANE_Z` in the left camera's frame.
const PLANE_Z: f64 = 900.0;

fn texture(x: f64, y: f64) -> f32 {
    let v = 128.0
        + 45.0 * (x * 0.09).sin() * (y * 0.07).cos()
        + 35.0 * (x * 0.031 + y * 0.053).sin()
        + 25.0 * (x * 0.17 - y * 0.11).cos();
    v as f32
}

/// Renders camera `camera` at pose X_c = R X_l + T looking at the textured plane.
fn render(camera: &Camera, r: &nalgebra::Matrix3<f64>, t: &Vector3<f64>) -> ColorImage {
    let (rt, centre) = (r.transpose(), -(r.transpose() * t));
    let cfg = UndistortConfig::default();
    let grey = (0..WIDTH * HEIGHT)
        .map(|i| {
            let px = Point2::new((i % WIDTH) as f64, (i / WIDTH) as f64);
            let d = rt * camera.undistort_pixel(px, &cfg).homogeneous();
            let s = (PLANE_Z - centre.z) / d.z;
            texture(centre.x + s * d.x, centre.y + s * d.y)
        })
        .collect();
    ColorImage::from_grey(WIDTH, HEIGHT, grey).unwrap()
}

/// Sum of squared differences of a `HALF`-radius patch of `a` at (ax, ay) and `b` at (bx, by).
const HALF: usize = 7;

fn ssd(a: &ColorImage, ax: usize, ay: usize, b: &ColorImage, bx: usize, by: usize) -> f64 {
    let mut s = 0.0;
    for dy in 0..=2 * HALF {
        for dx in 0..=2 * HALF {
            let d = a.get(0, ax + dx - HALF, ay + dy - HALF) - b.get(0, bx + dx - HALF, by + dy - HALF);
            s += f64::from(d * d);
        }
    }
    s
}

/// Lucas-Kanade refinement of the right position of the left patch at (ax, ay), from `start`:
/// Gauss-Newton on the SSD with bilinear windows ([`sample_window`]).
fn refine(left: &ColorImage, ax: usize, ay: usize, right: &ColorImage, start: Point2) -> Point2 {
    const ITERATIONS: usize = 20;
    let n = 2 * HALF + 1;
    let tpl = left.crop(Rect::new(ax - HALF, ay - HALF, n, n)).unwrap();
    let mut p = start;
    for _ in 0..ITERATIONS {
        // One pixel more on each side for the gradients.
        let win = sample_window(right, p, n + 2, n + 2).unwrap();
        let (mut gxx, mut gxy, mut gyy, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for y in 0..n {
            for x in 0..n {
                let gx = f64::from(win.get(0, x + 2, y + 1) - win.get(0, x, y + 1)) / 2.0;
                let gy = f64::from(win.get(0, x + 1, y + 2) - win.get(0, x + 1, y)) / 2.0;
                let e = f64::from(tpl.get(0, x, y) - win.get(0, x + 1, y + 1));
                (gxx, gxy, gyy) = (gxx + gx * gx, gxy + gx * gy, gyy + gy * gy);
                (bx, by) = (bx + gx * e, by + gy * e);
            }
        }
        let det = gxx * gyy - gxy * gxy;
        let step = Point2::new((gyy * bx - gxy * by) / det, (gxx * by - gxy * bx) / det);
        p = Point2::new(p.x + step.x, p.y + step.y);
        if step.x.hypot(step.y) < 1e-4 {
            break;
        }
    }
    p
}

#[test]
fn remapped_images_share_rows_after_rectification() {
    let rig = turned_rig();
    let left = render(&rig.left, &nalgebra::Matrix3::identity(), &Vector3::zeros());
    let right = render(&rig.right, &rig.rotation, &rig.translation);
    let rect = stereo_rectify(&rig, &RectifyConfig::default()).unwrap();
    let pair = rect.rectify_pair(&left, &right).unwrap();
    assert_eq!((pair.left.width(), pair.left.height()), (WIDTH, HEIGHT));
    // Disparity of the plane in the rectified pair, roughly f B / Z.
    let f = rect.rectified_rig.left.fx();
    let d0 = (f * rect.rectified_rig.baseline() / PLANE_Z).round() as i64;
    const SEARCH_X: i64 = 6;
    const SEARCH_Y: i64 = 4;
    let margin = (HALF as i64 + SEARCH_X + d0 + 2) as usize;
    let mut dys = Vec::new();
    for ay in (margin..HEIGHT - margin).step_by(30) {
        for ax in (margin..WIDTH - margin).step_by(30) {
            // Best integer offset, then a parabola through the SSD over dy.
            let mut best = (f64::INFINITY, 0i64, 0i64);
            for dy in -SEARCH_Y..=SEARCH_Y {
                for dx in -SEARCH_X..=SEARCH_X {
                    let bx = (ax as i64 - d0 + dx) as usize;
                    let by = (ay as i64 + dy) as usize;
                    let s = ssd(&pair.left, ax, ay, &pair.right, bx, by);
                    if s < best.0 {
                        best = (s, dx, dy);
                    }
                }
            }
            let (_, dx, dy) = best;
            if dy.abs() == SEARCH_Y {
                dys.push(SEARCH_Y as f64);
                continue;
            }
            let start = Point2::new((ax as i64 - d0 + dx) as f64, (ay as i64 + dy) as f64);
            let found = refine(&pair.left, ax, ay, &pair.right, start);
            dys.push((found.y - ay as f64).abs());
        }
    }
    dys.sort_by(f64::total_cmp);
    let median = dys[dys.len() / 2];
    let worst = dys[dys.len() - 1];
    eprintln!(
        "synthetic images: {} patches, median |dy| {median:.3} px, max {worst:.3} px",
        dys.len()
    );
    assert!(dys.len() >= 20);
    assert!(worst < MAX_DY_PX, "max |dy| {worst} px");
}
