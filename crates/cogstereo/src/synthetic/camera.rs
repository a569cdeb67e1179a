//! What the two cameras make of the world: ray-cast views and the sensor's response.

use super::render::{Rgb, World};
use super::{Geometry, SceneConfig};
use crate::image::{ColorImage, CHANNELS};
use crate::Result;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// One rendered view: colours (before the camera response), centre-ray depth and object.
pub(super) struct View {
    pub(super) planes: [Vec<f32>; CHANNELS],
    pub(super) depth: Vec<f64>,
    pub(super) object: Vec<Option<usize>>,
}

/// One rendered row: the colours and, per pixel, the centre ray's depth and object.
type Row = (Vec<Rgb>, Vec<(f64, Option<usize>)>);

/// Renders the view of the camera `offset_x` to the right of the left camera (0 for the left
/// camera, the baseline for the right), both at the geometry's eye: each pixel averages `ss` x `ss`
/// rays; the depth and object are those of the ray through the pixel centre.
pub(super) fn render(world: &World, geom: &Geometry, offset_x: f64, ss: usize) -> View {
    let (w, h) = (geom.width, geom.height);
    let origin = geom.camera(offset_x);
    let rows: Vec<Row> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut colours = Vec::with_capacity(w);
            let mut centres = Vec::with_capacity(w);
            for x in 0..w {
                let mut acc = [0.0f32; CHANNELS];
                for sy in 0..ss {
                    for sx in 0..ss {
                        let u = x as f64 + (sx as f64 + 0.5) / ss as f64;
                        let v = y as f64 + (sy as f64 + 0.5) / ss as f64;
                        let hit = world.trace(origin, geom.slope_x(u), geom.slope_y(v));
                        for (a, c) in acc.iter_mut().zip(hit.colour) {
                            *a += c;
                        }
                    }
                }
                let n = (ss * ss) as f32;
                colours.push(acc.map(|a| a / n));
                let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
                let centre = world.trace(origin, geom.slope_x(u), geom.slope_y(v));
                centres.push((centre.depth, centre.object));
            }
            (colours, centres)
        })
        .collect();
    let mut view = View {
        planes: std::array::from_fn(|_| Vec::with_capacity(w * h)),
        depth: Vec::with_capacity(w * h),
        object: Vec::with_capacity(w * h),
    };
    for (colours, centres) in rows {
        for c in colours {
            for (p, v) in view.planes.iter_mut().zip(c) {
                p.push(v);
            }
        }
        for (d, o) in centres {
            view.depth.push(d);
            view.object.push(o);
        }
    }
    view
}

/// One standard normal number (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// The camera's response: `gain * illumination * radiance + bias`, sensor noise, clipping to
/// 0..255 and (optionally) rounding.
pub(super) fn expose(
    planes: [Vec<f32>; CHANNELS],
    gain: f32,
    bias: f32,
    config: &SceneConfig,
    rng: &mut ChaCha8Rng,
    geom: &Geometry,
) -> Result<ColorImage> {
    let planes = planes.map(|p| {
        p.into_iter()
            .map(|v| {
                let noise = if config.noise_sigma > 0.0 {
                    config.noise_sigma * gaussian(rng)
                } else {
                    0.0
                };
                let v = (gain * config.illumination * v + bias + noise).clamp(0.0, 255.0);
                if config.quantize {
                    v.round()
                } else {
                    v
                }
            })
            .collect()
    });
    ColorImage::from_planes(geom.width, geom.height, planes)
}
