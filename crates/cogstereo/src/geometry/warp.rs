//! Bilinear resampling: windows centred on sub-pixel points (the epipolar scan of unrectified
//! pairs) and whole-image remaps through a lookup table (undistortion and rectification, like
//! OpenCV's `remap` with `INTER_LINEAR` and `BORDER_CONSTANT` 0).
//!
//! Coordinates follow OpenCV's pixel-centre convention ([`Point2`]).

use super::Point2;
use crate::image::CHANNELS;
use crate::{ColorImage, Error, Result};

/// Bilinear interpolation of one plane at `p`; `None` outside [0, w-1] x [0, h-1].
#[inline]
fn bilinear(plane: &[f32], width: usize, height: usize, p: Point2) -> Option<f32> {
    let (max_x, max_y) = ((width - 1) as f64, (height - 1) as f64);
    if !(p.x >= 0.0 && p.y >= 0.0 && p.x <= max_x && p.y <= max_y) {
        return None;
    }
    let (x0, y0) = (p.x.floor() as usize, p.y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (fx, fy) = ((p.x - x0 as f64) as f32, (p.y - y0 as f64) as f32);
    let at = |x: usize, y: usize| plane[y * width + x];
    let top = at(x0, y0) + fx * (at(x1, y0) - at(x0, y0));
    let bottom = at(x0, y1) + fx * (at(x1, y1) - at(x0, y1));
    Some(top + fy * (bottom - top))
}

/// The colour of `img` at `p`, bilinearly interpolated; `None` outside the image.
pub fn sample_point(img: &ColorImage, p: Point2) -> Option<[f32; CHANNELS]> {
    let mut out = [0.0; CHANNELS];
    for (c, v) in out.iter_mut().enumerate() {
        *v = bilinear(img.plane(c), img.width(), img.height(), p)?;
    }
    Some(out)
}

/// The top-left sample of a `w` x `h` window centred on `centre`.
fn window_origin(centre: Point2, w: usize, h: usize) -> Point2 {
    Point2::new(centre.x - (w as f64 - 1.0) / 2.0, centre.y - (h as f64 - 1.0) / 2.0)
}

/// Whether a `w` x `h` window centred on `centre` lies inside a `width` x `height` image (every
/// sample within [0, width-1] x [0, height-1]).
pub fn window_fits(width: usize, height: usize, centre: Point2, w: usize, h: usize) -> bool {
    let o = window_origin(centre, w, h);
    w > 0
        && h > 0
        && o.x >= 0.0
        && o.y >= 0.0
        && o.x + (w - 1) as f64 <= (width - 1) as f64
        && o.y + (h - 1) as f64 <= (height - 1) as f64
}

/// A `w` x `h` window of `img` centred on the sub-pixel point `centre`, bilinearly sampled:
/// output pixel (u, v) is `img` at (cx - (w-1)/2 + u, cy - (h-1)/2 + v). At an integer-aligned
/// centre ([`Point2::centre_of`] a [`Rect`](crate::Rect)) it equals [`ColorImage::crop`].
/// Errors when the window is empty or reaches outside the image.
pub fn sample_window(img: &ColorImage, centre: impl Into<Point2>, w: usize, h: usize) -> Result<ColorImage> {
    let centre = centre.into();
    if w == 0 || h == 0 {
        return Err(Error::InvalidParameter {
            name: "window size",
            reason: format!("{w}x{h} is empty"),
        });
    }
    if !window_fits(img.width(), img.height(), centre, w, h) {
        return Err(Error::InvalidParameter {
            name: "window centre",
            reason: format!(
                "a {w}x{h} window at ({:.2}, {:.2}) reaches outside the {}x{} image",
                centre.x,
                centre.y,
                img.width(),
                img.height()
            ),
        });
    }
    let o = window_origin(centre, w, h);
    let planes = std::array::from_fn(|c| {
        let plane = img.plane(c);
        let mut out = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let p = Point2::new(o.x + u as f64, o.y + v as f64);
                out.push(bilinear(plane, img.width(), img.height(), p).unwrap_or(0.0));
            }
        }
        out
    });
    ColorImage::from_planes(w, h, planes)
}

/// A lookup table: output pixel (u, v) takes the source image at `(map_x, map_y)[v * width + u]`
/// (OpenCV's `map1`/`map2` of `initUndistortRectifyMap` in `CV_32FC1`).
#[derive(Debug, Clone, PartialEq)]
pub struct RemapTable {
    pub width: usize,
    pub height: usize,
    pub map_x: Vec<f32>,
    pub map_y: Vec<f32>,
}

impl RemapTable {
    /// The table of `source(u, v)`, the source point of each output pixel.
    pub fn from_fn(width: usize, height: usize, mut source: impl FnMut(Point2) -> Point2) -> Self {
        let n = width * height;
        let (mut map_x, mut map_y) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for v in 0..height {
            for u in 0..width {
                let s = source(Point2::new(u as f64, v as f64));
                map_x.push(s.x as f32);
                map_y.push(s.y as f32);
            }
        }
        Self {
            width,
            height,
            map_x,
            map_y,
        }
    }
}

/// Resamples `img` through `table`, bilinearly; outside the source the output is 0 (OpenCV
/// `remap` with `INTER_LINEAR`, `BORDER_CONSTANT`).
pub fn remap(img: &ColorImage, table: &RemapTable) -> Result<ColorImage> {
    let n = table.width * table.height;
    if table.map_x.len() != n || table.map_y.len() != n {
        return Err(Error::InvalidParameter {
            name: "remap table",
            reason: format!("maps must hold {}x{} = {n} entries", table.width, table.height),
        });
    }
    let planes = std::array::from_fn(|c| {
        let plane = img.plane(c);
        table
            .map_x
            .iter()
            .zip(&table.map_y)
            .map(|(&x, &y)| {
                bilinear(
                    plane,
                    img.width(),
                    img.height(),
                    Point2::new(f64::from(x), f64::from(y)),
                )
                .unwrap_or(0.0)
            })
            .collect()
    });
    ColorImage::from_planes(table.width, table.height, planes)
}

/// A source pixel that no output pixel reads (the output is 0 there).
const OUTSIDE: u32 = u32::MAX;

/// One output pixel of a [`RemapPlan`]: the index of its top-left source pixel, the steps to the
/// right and lower neighbours (0 on the last column or row, as [`bilinear`] clamps them), and
/// the weights.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tap {
    at: u32,
    right: u32,
    down: u32,
    fx: f32,
    fy: f32,
}

/// A [`RemapTable`] resolved once for a source size: per output pixel where to read and with
/// which weights, so that remapping a frame only reads and blends. The blend is [`remap`]'s own
/// arithmetic, so the output is the same bit for bit; a stream builds its plans once and remaps
/// every frame with them.
#[derive(Debug, Clone, PartialEq)]
pub struct RemapPlan {
    width: usize,
    height: usize,
    src_width: usize,
    src_height: usize,
    taps: Vec<Tap>,
}

impl RemapPlan {
    /// The plan of `table` for `src_width` x `src_height` source images.
    pub fn new(table: &RemapTable, src_width: usize, src_height: usize) -> Result<Self> {
        let n = table.width * table.height;
        if table.map_x.len() != n || table.map_y.len() != n {
            return Err(Error::InvalidParameter {
                name: "remap table",
                reason: format!("maps must hold {}x{} = {n} entries", table.width, table.height),
            });
        }
        if src_width == 0 || src_height == 0 || src_width.saturating_mul(src_height) >= OUTSIDE as usize {
            return Err(Error::InvalidParameter {
                name: "remap source",
                reason: format!("a {src_width}x{src_height} source cannot be remapped"),
            });
        }
        let (max_x, max_y) = ((src_width - 1) as f64, (src_height - 1) as f64);
        let taps = table
            .map_x
            .iter()
            .zip(&table.map_y)
            .map(|(&x, &y)| {
                let p = Point2::new(f64::from(x), f64::from(y));
                // `bilinear`'s bounds, indices and weights, computed once.
                if !(p.x >= 0.0 && p.y >= 0.0 && p.x <= max_x && p.y <= max_y) {
                    return Tap {
                        at: OUTSIDE,
                        right: 0,
                        down: 0,
                        fx: 0.0,
                        fy: 0.0,
                    };
                }
                let (x0, y0) = (p.x.floor() as usize, p.y.floor() as usize);
                let (x1, y1) = ((x0 + 1).min(src_width - 1), (y0 + 1).min(src_height - 1));
                Tap {
                    at: (y0 * src_width + x0) as u32,
                    right: (x1 - x0) as u32,
                    down: ((y1 - y0) * src_width) as u32,
                    fx: (p.x - x0 as f64) as f32,
                    fy: (p.y - y0 as f64) as f32,
                }
            })
            .collect();
        Ok(Self {
            width: table.width,
            height: table.height,
            src_width,
            src_height,
            taps,
        })
    }

    /// Errors unless `img` has the plan's source size.
    fn check_source(&self, img: &ColorImage) -> Result<()> {
        if (img.width(), img.height()) != (self.src_width, self.src_height) {
            return Err(Error::InvalidParameter {
                name: "image size",
                reason: format!(
                    "the remap plan is for {}x{} images but this one is {}x{}",
                    self.src_width,
                    self.src_height,
                    img.width(),
                    img.height()
                ),
            });
        }
        Ok(())
    }

    /// One plane remapped into `out` (the output's size).
    fn plane_into(&self, plane: &[f32], out: &mut [f32]) {
        for (o, t) in out.iter_mut().zip(&self.taps) {
            *o = if t.at == OUTSIDE {
                0.0
            } else {
                let i = t.at as usize;
                let (r, d) = (t.right as usize, t.down as usize);
                let (a, b, c, e) = (plane[i], plane[i + r], plane[i + d], plane[i + d + r]);
                let top = a + t.fx * (b - a);
                let bottom = c + t.fx * (e - c);
                top + t.fy * (bottom - top)
            };
        }
    }

    /// [`RemapPlan::remap`] written into `spare`'s planes where it has the output's size (an
    /// earlier frame's output: a stream's frames need no fresh memory); the same values.
    pub fn remap_reusing(&self, img: &ColorImage, spare: Option<ColorImage>) -> Result<ColorImage> {
        let out = spare
            .filter(|s| (s.width(), s.height()) == (self.width, self.height))
            .unwrap_or_else(|| ColorImage::filled(self.width, self.height, [0.0; CHANNELS]));
        self.remap_into(img, out)
    }

    /// `img` resampled through the plan: [`remap`] with the plan's table, bit for bit. A grey
    /// image (three equal planes) is resampled once, into a grey image.
    pub fn remap(&self, img: &ColorImage) -> Result<ColorImage> {
        self.remap_reusing(img, None)
    }

    /// `img` resampled into `out`, of the output's size; every pixel is written.
    fn remap_into(&self, img: &ColorImage, mut out: ColorImage) -> Result<ColorImage> {
        self.check_source(img)?;
        if img.is_grey() {
            self.plane_into(img.plane(0), out.grey_plane_mut());
        } else {
            self.plane_into(img.plane(0), out.plane_mut(0));
            for c in 1..CHANNELS {
                self.plane_into(img.plane(c), out.plane_mut(c));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rect;

    fn ramp() -> ColorImage {
        // value = 10 x + y: bilinear interpolation is exact on it.
        let (w, h) = (7, 5);
        let grey = (0..w * h).map(|i| (10 * (i % w) + i / w) as f32).collect();
        ColorImage::from_grey(w, h, grey).unwrap()
    }

    #[test]
    fn integer_centre_equals_crop() {
        let img = ramp();
        let r = Rect::new(1, 2, 4, 3);
        let win = sample_window(&img, Point2::centre_of(r), 4, 3).unwrap();
        assert_eq!(win, img.crop(r).unwrap());
    }

    #[test]
    fn sub_pixel_window_is_bilinear() {
        let img = ramp();
        let win = sample_window(&img, (3.25, 2.5), 3, 3).unwrap();
        // top-left sample at (2.25, 1.5): 10 * 2.25 + 1.5.
        assert!((win.get(0, 0, 0) - 24.0).abs() < 1e-4);
        assert!((win.get(0, 2, 2) - (10.0 * 4.25 + 3.5)).abs() < 1e-4);
        assert!(sample_window(&img, (0.5, 2.0), 3, 3).is_err());
        assert!(sample_window(&img, (1.0, 2.0), 3, 3).is_ok());
    }

    /// A colour image whose planes differ, and its grey.
    fn colour(w: usize, h: usize) -> ColorImage {
        let plane = |k: usize| (0..w * h).map(|i| ((i * 37 + k * 11) % 251) as f32 / 3.0).collect();
        ColorImage::from_planes(w, h, [plane(0), plane(1), plane(2)]).unwrap()
    }

    #[test]
    fn the_plan_remaps_bit_for_bit_as_remap() {
        let (w, h) = (23, 17);
        // Sub-pixel shifts, a rotation, points on the last row and column, and outside.
        let table = RemapTable::from_fn(w, h, |p| {
            Point2::new(0.93 * p.x + 0.11 * p.y - 0.7, -0.08 * p.x + 1.02 * p.y + 0.35)
        });
        let mut edges = table.clone();
        edges.map_x[0] = (w - 1) as f32;
        edges.map_y[0] = (h - 1) as f32;
        edges.map_x[1] = (w - 1) as f32;
        edges.map_y[1] = 3.5;
        for t in [&table, &edges] {
            let plan = RemapPlan::new(t, w, h).unwrap();
            for img in [
                colour(w, h),
                ColorImage::from_grey(w, h, colour(w, h).plane(1).to_vec()).unwrap(),
            ] {
                assert_eq!(plan.remap(&img).unwrap(), remap(&img, t).unwrap());
                // Written into an earlier output (another image's, every pixel stale), or a
                // spare of another size (not used): the same image.
                let stale = ColorImage::filled(w, h, [f32::NAN, 7.0, -3.0]);
                assert_eq!(plan.remap_reusing(&img, Some(stale)).unwrap(), remap(&img, t).unwrap());
                let small = ColorImage::filled(w - 1, h, [1.0; 3]);
                assert_eq!(plan.remap_reusing(&img, Some(small)).unwrap(), remap(&img, t).unwrap());
            }
        }
        let plan = RemapPlan::new(&table, w, h).unwrap();
        assert!(plan.remap(&colour(w + 1, h)).is_err());
        assert!(RemapPlan::new(&table, 0, h).is_err());
    }

    #[test]
    fn remap_shifts_and_blanks_outside() {
        let img = ramp();
        let table = RemapTable::from_fn(7, 5, |p| Point2::new(p.x + 0.5, p.y));
        let out = remap(&img, &table).unwrap();
        assert!((out.get(0, 0, 1) - 6.0).abs() < 1e-4);
        assert_eq!(out.get(0, 6, 0), 0.0);
    }
}
