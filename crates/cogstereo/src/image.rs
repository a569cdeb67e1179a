//! The image type of the pipeline: three planar `f32` channels on a 0..255 scale.

use crate::{Error, Rect, Result};
use std::path::Path;

/// Number of colour channels (R, G, B).
pub const CHANNELS: usize = 3;

/// OpenCV's `cvtColor(RGB2GRAY)` weights (ITU-R BT.601), used wherever a grey level is needed.
pub const LUMA_WEIGHTS: [f32; CHANNELS] = [0.299, 0.587, 0.114];

/// A colour image as three planar channels, row-major, values on a 0..255 scale.
///
/// Grayscale input is stored as R = G = B, as the core pipeline issue asks.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorImage {
    width: usize,
    height: usize,
    planes: [Vec<f32>; CHANNELS],
}

impl ColorImage {
    /// A `width` x `height` image of one colour.
    pub fn filled(width: usize, height: usize, rgb: [f32; CHANNELS]) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            planes: rgb.map(|v| vec![v; n]),
        }
    }

    /// Builds an image from three planes of `width * height` values each.
    pub fn from_planes(width: usize, height: usize, planes: [Vec<f32>; CHANNELS]) -> Result<Self> {
        let n = width * height;
        if width == 0 || height == 0 {
            return Err(Error::InvalidParameter {
                name: "image size",
                reason: format!("{width}x{height} is empty"),
            });
        }
        if planes.iter().any(|p| p.len() != n) {
            return Err(Error::InvalidParameter {
                name: "image planes",
                reason: format!("each plane must hold {width}x{height} = {n} values"),
            });
        }
        Ok(Self { width, height, planes })
    }

    /// A grey image (R = G = B) from one plane.
    pub fn from_grey(width: usize, height: usize, grey: Vec<f32>) -> Result<Self> {
        Self::from_planes(width, height, [grey.clone(), grey.clone(), grey])
    }

    /// Converts a decoded `image` crate image. Grey, 16-bit and alpha images are brought to RGB 0..255.
    pub fn from_dynamic(img: &::image::DynamicImage) -> Result<Self> {
        let rgb = img.to_rgb8();
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        let mut planes: [Vec<f32>; CHANNELS] = std::array::from_fn(|_| Vec::with_capacity(w * h));
        for px in rgb.pixels() {
            for (plane, v) in planes.iter_mut().zip(px.0) {
                plane.push(f32::from(v));
            }
        }
        Self::from_planes(w, h, planes)
    }

    /// Reads an image file (PNG or JPEG). The error names the file and the problem.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        if !path.exists() {
            return Err(Error::ImageRead {
                path: path.to_path_buf(),
                reason: "no such file".into(),
            });
        }
        let img = ::image::open(path).map_err(|e| Error::ImageRead {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::from_dynamic(&img).map_err(|e| Error::ImageRead {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    /// Converts to 8-bit RGB, rounding and clamping.
    pub fn to_rgb8(&self) -> ::image::RgbImage {
        let mut out = ::image::RgbImage::new(self.width as u32, self.height as u32);
        for (i, px) in out.pixels_mut().enumerate() {
            px.0 = std::array::from_fn(|c| self.planes[c][i].round().clamp(0.0, 255.0) as u8);
        }
        out
    }

    /// Writes a PNG (or any format the extension names).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.to_rgb8().save(path).map_err(|e| Error::ImageWrite {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The whole image as a rectangle.
    pub fn rect(&self) -> Rect {
        Rect::new(0, 0, self.width, self.height)
    }

    /// Channel `c` (0 = R, 1 = G, 2 = B), row-major.
    pub fn plane(&self, c: usize) -> &[f32] {
        &self.planes[c]
    }

    pub fn plane_mut(&mut self, c: usize) -> &mut [f32] {
        &mut self.planes[c]
    }

    pub fn planes(&self) -> &[Vec<f32>; CHANNELS] {
        &self.planes
    }

    /// Value of channel `c` at column `x`, row `y`.
    #[inline]
    pub fn get(&self, c: usize, x: usize, y: usize) -> f32 {
        self.planes[c][y * self.width + x]
    }

    /// The pixels inside `rect`, as a new image. Errors when the window is empty or outside.
    pub fn crop(&self, rect: Rect) -> Result<Self> {
        rect.check_inside(self.width, self.height)?;
        let planes = std::array::from_fn(|c| {
            let src = &self.planes[c];
            let mut out = Vec::with_capacity(rect.area());
            for y in rect.y..rect.bottom() {
                out.extend_from_slice(&src[y * self.width + rect.x..y * self.width + rect.right()]);
            }
            out
        });
        Ok(Self {
            width: rect.w,
            height: rect.h,
            planes,
        })
    }

    /// Grey levels with OpenCV's weights ([`LUMA_WEIGHTS`]).
    pub fn grey(&self) -> Vec<f32> {
        let [r, g, b] = &self.planes;
        r.iter()
            .zip(g)
            .zip(b)
            .map(|((r, g), b)| LUMA_WEIGHTS[0] * r + LUMA_WEIGHTS[1] * g + LUMA_WEIGHTS[2] * b)
            .collect()
    }

    /// Errors unless `other` has the same size; used for stereo pairs.
    pub fn check_same_size(&self, other: &ColorImage) -> Result<()> {
        if self.width != other.width || self.height != other.height {
            return Err(Error::SizeMismatch {
                left_width: self.width,
                left_height: self.height,
                right_width: other.width,
                right_height: other.height,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_takes_the_window() {
        let grey: Vec<f32> = (0..12).map(|v| v as f32).collect();
        let img = ColorImage::from_grey(4, 3, grey).unwrap();
        let c = img.crop(Rect::new(1, 1, 2, 2)).unwrap();
        assert_eq!(c.plane(0), &[5.0, 6.0, 9.0, 10.0]);
        assert!(img.crop(Rect::new(3, 0, 2, 1)).is_err());
        assert!(img.crop(Rect::new(0, 0, 0, 1)).is_err());
    }

    #[test]
    fn missing_file_is_named() {
        let err = ColorImage::open("/no/such/image.png").unwrap_err().to_string();
        assert!(err.contains("/no/such/image.png"), "{err}");
    }
}
