//! The image type of the pipeline: three planar `f32` channels on a 0..255 scale.

use crate::{Error, Rect, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The image files a folder is listed for, by extension (the decoders built in: PNG, JPEG).
pub const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The image files of a folder ([`IMAGE_EXTENSIONS`], any case), sorted by name.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::Io {
        path: dir.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Number of colour channels (R, G, B).
pub const CHANNELS: usize = 3;

/// OpenCV's `cvtColor(RGB2GRAY)` weights (ITU-R BT.601), used wherever a grey level is needed.
pub const LUMA_WEIGHTS: [f32; CHANNELS] = [0.299, 0.587, 0.114];

/// A colour image as three planar channels, row-major, values on a 0..255 scale.
///
/// Grayscale input is R = G = B, as the core pipeline issue asks: an image made grey
/// ([`ColorImage::from_grey`], a decoded grey file, [`ColorImage::grey_plane_mut`]) stores its one
/// plane once and hands it out as each channel, so a grey frame is never copied into three.
#[derive(Debug, Clone)]
pub struct ColorImage {
    width: usize,
    height: usize,
    /// R, G, B; of a grey image only R, the other two empty.
    planes: [Vec<f32>; CHANNELS],
    /// The image is grey and stores R alone.
    grey: bool,
}

impl PartialEq for ColorImage {
    /// The same size and values, however each is stored.
    fn eq(&self, other: &Self) -> bool {
        (self.width, self.height) == (other.width, other.height)
            && (0..CHANNELS).all(|c| self.plane(c) == other.plane(c))
    }
}

/// Errors when a `width` x `height` image is empty or one of `planes` does not hold its pixels.
fn check_planes(width: usize, height: usize, planes: &[Vec<f32>]) -> Result<()> {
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
    Ok(())
}

impl ColorImage {
    /// A `width` x `height` image of one colour.
    pub fn filled(width: usize, height: usize, rgb: [f32; CHANNELS]) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            planes: rgb.map(|v| vec![v; n]),
            grey: false,
        }
    }

    /// Builds an image from three planes of `width * height` values each.
    pub fn from_planes(width: usize, height: usize, planes: [Vec<f32>; CHANNELS]) -> Result<Self> {
        check_planes(width, height, &planes)?;
        Ok(Self {
            width,
            height,
            planes,
            grey: false,
        })
    }

    /// A grey image (R = G = B) from one plane, stored once.
    pub fn from_grey(width: usize, height: usize, grey: Vec<f32>) -> Result<Self> {
        check_planes(width, height, std::slice::from_ref(&grey))?;
        Ok(Self {
            width,
            height,
            planes: [grey, Vec::new(), Vec::new()],
            grey: true,
        })
    }

    /// Converts a decoded `image` crate image. Grey, 16-bit and alpha images are brought to RGB 0..255.
    pub fn from_dynamic(img: &::image::DynamicImage) -> Result<Self> {
        // 8-bit grey (a machine-vision camera's frames) straight to R = G = B: the same values as
        // through `to_rgb8`, without its per-pixel colour conversion.
        if let ::image::DynamicImage::ImageLuma8(grey) = img {
            return Self::from_grey8(grey.width() as usize, grey.height() as usize, grey.as_raw());
        }
        let rgb = img.to_rgb8();
        Self::from_rgb8(rgb.width() as usize, rgb.height() as usize, rgb.as_raw())
    }

    /// An image from interleaved 8-bit RGB, row-major (`height x width x 3`, as numpy, PIL and the
    /// `image` crate hold it), read in place.
    pub fn from_rgb8(width: usize, height: usize, rgb: &[u8]) -> Result<Self> {
        let n = width * height;
        if rgb.len() != n * CHANNELS {
            return Err(Error::InvalidParameter {
                name: "image pixels",
                reason: format!(
                    "{} bytes given for {width}x{height} RGB, which holds {}",
                    rgb.len(),
                    n * CHANNELS
                ),
            });
        }
        // One pass, written through zipped iterators: no per-value capacity check, so the loop
        // vectorises (it runs on every decoded frame and every array from Python).
        let mut planes: [Vec<f32>; CHANNELS] = std::array::from_fn(|_| vec![0.0; n]);
        let [r, g, b] = &mut planes;
        for (((px, r), g), b) in rgb
            .chunks_exact(CHANNELS)
            .zip(r.iter_mut())
            .zip(g.iter_mut())
            .zip(b.iter_mut())
        {
            *r = f32::from(px[0]);
            *g = f32::from(px[1]);
            *b = f32::from(px[2]);
        }
        Self::from_planes(width, height, planes)
    }

    /// A grey image (R = G = B) from 8-bit grey levels, row-major, read in place.
    pub fn from_grey8(width: usize, height: usize, grey: &[u8]) -> Result<Self> {
        if grey.len() != width * height {
            return Err(Error::InvalidParameter {
                name: "image pixels",
                reason: format!("{} bytes given for {width}x{height} grey", grey.len()),
            });
        }
        Self::from_grey(width, height, grey.iter().map(|&v| f32::from(v)).collect())
    }

    /// Reads an image file (PNG or JPEG) within the process-wide [`ImageLimits::current`]. The
    /// error names the file and the problem; an image over the limit is refused before decoding.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(path, &ImageLimits::current())
    }

    /// Reads an image file (PNG or JPEG) within `limits`: an image of more than
    /// [`ImageLimits::max_pixels`] is refused from its header, before anything is decoded.
    pub fn open_with(path: impl AsRef<Path>, limits: &ImageLimits) -> Result<Self> {
        let path = path.as_ref();
        if !path.exists() {
            return Err(Error::ImageRead {
                path: path.to_path_buf(),
                reason: "no such file".into(),
            });
        }
        let reader = ::image::ImageReader::open(path).map_err(|e| read_error(path, e))?;
        decode_reader(reader, path, limits)
    }

    /// Decodes the bytes of an image file (PNG or JPEG, told by its content) within `limits`;
    /// `path` names the bytes in errors.
    pub fn decode_with(bytes: &[u8], path: &Path, limits: &ImageLimits) -> Result<Self> {
        decode_reader(::image::ImageReader::new(std::io::Cursor::new(bytes)), path, limits)
    }

    /// Decodes an image file's bytes (PNG or JPEG) within the process-wide
    /// [`ImageLimits::current`]; `name` says where they came from in the error.
    pub fn decode(bytes: &[u8], name: &str) -> Result<Self> {
        Self::decode_with(bytes, Path::new(name), &ImageLimits::current())
    }

    /// Converts to 8-bit RGB, rounding and clamping.
    pub fn to_rgb8(&self) -> ::image::RgbImage {
        let mut out = ::image::RgbImage::new(self.width as u32, self.height as u32);
        for (i, px) in out.pixels_mut().enumerate() {
            px.0 = std::array::from_fn(|c| self.plane(c)[i].round().clamp(0.0, 255.0) as u8);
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
    #[inline]
    pub fn plane(&self, c: usize) -> &[f32] {
        &self.planes[if self.grey { 0 } else { c }]
    }

    /// Channel `c` to write in place (a grey image's planes become three, which it then no
    /// longer shares).
    pub fn plane_mut(&mut self, c: usize) -> &mut [f32] {
        self.store_colour();
        &mut self.planes[c]
    }

    /// The three planes (a grey image's one plane three times).
    pub fn planes(&self) -> [&[f32]; CHANNELS] {
        std::array::from_fn(|c| self.plane(c))
    }

    /// The three planes, to write in place (see [`ColorImage::plane_mut`]).
    pub fn planes_mut(&mut self) -> [&mut [f32]; CHANNELS] {
        self.store_colour();
        let [r, g, b] = &mut self.planes;
        [r, g, b]
    }

    /// The one plane of the image made grey, to write in place: R = G = B from now on (an image
    /// that stored three planes keeps R's memory and drops the other two).
    pub fn grey_plane_mut(&mut self) -> &mut [f32] {
        if !self.grey {
            self.planes[1] = Vec::new();
            self.planes[2] = Vec::new();
            self.grey = true;
        }
        &mut self.planes[0]
    }

    /// A grey image's planes stored three times, each to be written on its own.
    fn store_colour(&mut self) {
        if self.grey {
            self.planes[1] = self.planes[0].clone();
            self.planes[2] = self.planes[0].clone();
            self.grey = false;
        }
    }

    /// An image of this one's kind, `width` x `height`, whose channel `c` is `plane(c)`: `plane`
    /// is asked once, for channel 0, where this image is grey (every channel the same).
    fn with_planes(&self, width: usize, height: usize, plane: impl Fn(usize) -> Vec<f32>) -> Self {
        let planes = if self.grey {
            [plane(0), Vec::new(), Vec::new()]
        } else {
            std::array::from_fn(plane)
        };
        Self {
            width,
            height,
            planes,
            grey: self.grey,
        }
    }

    /// Value of channel `c` at column `x`, row `y`.
    #[inline]
    pub fn get(&self, c: usize, x: usize, y: usize) -> f32 {
        self.plane(c)[y * self.width + x]
    }

    /// The pixels inside `rect`, as a new image. Errors when the window is empty or outside.
    pub fn crop(&self, rect: Rect) -> Result<Self> {
        rect.check_inside(self.width, self.height)?;
        Ok(self.with_planes(rect.w, rect.h, |c| {
            let src = self.plane(c);
            let mut out = Vec::with_capacity(rect.area());
            for y in rect.y..rect.bottom() {
                out.extend_from_slice(&src[y * self.width + rect.x..y * self.width + rect.right()]);
            }
            out
        }))
    }

    /// The image turned by `turn` (an exact permutation of its pixels).
    pub fn turned(&self, turn: QuarterTurn) -> Self {
        let (w, h) = (self.width, self.height);
        let (ow, oh) = match turn {
            QuarterTurn::None | QuarterTurn::Half => (w, h),
            QuarterTurn::Clockwise | QuarterTurn::Anticlockwise => (h, w),
        };
        match turn {
            QuarterTurn::None => return self.clone(),
            // Pixel (x, y) takes (w-1-x, h-1-y): index i takes n-1-i, the plane reversed.
            QuarterTurn::Half => return self.with_planes(w, h, |c| self.plane(c).iter().rev().copied().collect()),
            QuarterTurn::Clockwise | QuarterTurn::Anticlockwise => {}
        }
        self.with_planes(ow, oh, |c| {
            let src = self.plane(c);
            let mut out = Vec::with_capacity(w * h);
            for y in 0..oh {
                for x in 0..ow {
                    let (sx, sy) = turn.source(x, y, w, h);
                    out.push(src[sy * w + sx]);
                }
            }
            out
        })
    }

    /// The pixels of `rect` turned by `angle` radians (anticlockwise on screen) about its centre,
    /// sampled bilinearly; points that fall outside the image take the nearest edge pixel.
    pub fn rotated_crop(&self, rect: Rect, angle: f64) -> Result<Self> {
        rect.check_inside(self.width, self.height)?;
        let (cx, cy) = rect.centre();
        let (sin, cos) = angle.sin_cos();
        Ok(self.with_planes(rect.w, rect.h, |c| {
            let mut out = Vec::with_capacity(rect.area());
            for y in 0..rect.h {
                for x in 0..rect.w {
                    // Pixel centres about the rect's centre, turned back into the source.
                    let (dx, dy) = (rect.x as f64 + x as f64 + 0.5 - cx, rect.y as f64 + y as f64 + 0.5 - cy);
                    let sx = cx + cos * dx + sin * dy - 0.5;
                    let sy = cy - sin * dx + cos * dy - 0.5;
                    out.push(self.bilinear(c, sx, sy));
                }
            }
            out
        }))
    }

    /// A `w` x `h` image whose corners (top-left, top-right, bottom-right, bottom-left) sample the
    /// points `quad` of this image (continuous pixel coordinates), the inside bilinearly between
    /// them: the view of a patch turned away from the camera. Points outside take the nearest edge.
    pub fn quad_crop(&self, quad: [[f64; 2]; 4], w: usize, h: usize) -> Result<Self> {
        if w == 0 || h == 0 || quad.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "quad crop",
                reason: format!("{w}x{h} from {quad:?}"),
            });
        }
        let [tl, tr, br, bl] = quad;
        Ok(self.with_planes(w, h, |c| {
            let mut out = Vec::with_capacity(w * h);
            for y in 0..h {
                let v = (y as f64 + 0.5) / h as f64;
                for x in 0..w {
                    let u = (x as f64 + 0.5) / w as f64;
                    let at =
                        |k: usize| (1.0 - v) * ((1.0 - u) * tl[k] + u * tr[k]) + v * ((1.0 - u) * bl[k] + u * br[k]);
                    out.push(self.bilinear(c, at(0) - 0.5, at(1) - 0.5));
                }
            }
            out
        }))
    }

    /// Channel `c` at continuous pixel coordinates (pixel centres at integers), clamped to the edge.
    fn bilinear(&self, c: usize, x: f64, y: f64) -> f32 {
        let max_x = (self.width - 1) as f64;
        let max_y = (self.height - 1) as f64;
        let (x, y) = (x.clamp(0.0, max_x), y.clamp(0.0, max_y));
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let top = self.get(c, x0, y0) * (1.0 - fx) + self.get(c, x1, y0) * fx;
        let bottom = self.get(c, x0, y1) * (1.0 - fx) + self.get(c, x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Every value multiplied by `gain` and clamped to 0..255, as a brighter or darker exposure.
    pub fn with_gain(&self, gain: f32) -> Self {
        self.with_planes(self.width, self.height, |c| {
            self.plane(c).iter().map(|v| (v * gain).clamp(0.0, 255.0)).collect()
        })
    }

    /// Whether the three planes hold the same values bit for bit (a grey frame stored as
    /// R = G = B): what is computed per plane need then be computed once.
    pub fn is_grey(&self) -> bool {
        if self.grey {
            return true;
        }
        let [r, g, b] = &self.planes;
        let same = |p: &[f32]| p.iter().zip(r).all(|(a, b)| a.to_bits() == b.to_bits());
        same(g) && same(b)
    }

    /// Grey levels with OpenCV's weights ([`LUMA_WEIGHTS`]).
    pub fn grey(&self) -> Vec<f32> {
        let [r, g, b] = self.planes();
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

/// The most pixels an image may have by default to be decoded: 64 megapixels (a 9248 x 6936
/// photo), far above any camera frame the pipeline scans, far below what exhausts memory.
pub const DEFAULT_MAX_PIXELS: u64 = 64 * 1_000_000;

/// Bytes per pixel the decoder may allocate: RGBA at 16 bits per channel, the widest layout the
/// built-in decoders (PNG, JPEG) produce.
const DECODER_BYTES_PER_PIXEL: u64 = 8;

/// The process-wide pixel limit [`ColorImage::open`] uses; [`ImageLimits::set_current`] sets it
/// (the CLI's `--max-pixels`). A global because every image reader of the CLI and of the stream
/// crate goes through `open`, and threading a limit through each call would change them all.
static CURRENT_MAX_PIXELS: AtomicU64 = AtomicU64::new(DEFAULT_MAX_PIXELS);

/// What reading one image may cost: images with more pixels are refused before decoding, so a
/// small file claiming a huge size (a "decompression bomb") cannot exhaust memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageLimits {
    /// The most pixels (width x height) an image may have.
    pub max_pixels: u64,
}

impl Default for ImageLimits {
    fn default() -> Self {
        Self {
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }
}

impl ImageLimits {
    /// The process-wide limits that [`ColorImage::open`] applies.
    pub fn current() -> Self {
        Self {
            max_pixels: CURRENT_MAX_PIXELS.load(Ordering::Relaxed),
        }
    }

    /// Sets the process-wide limits for every later [`ColorImage::open`].
    pub fn set_current(limits: Self) {
        CURRENT_MAX_PIXELS.store(limits.max_pixels, Ordering::Relaxed);
    }

    /// Refuses a `width` x `height` image of more than [`Self::max_pixels`]; `path` names it.
    pub fn check(&self, path: &Path, width: u64, height: u64) -> Result<()> {
        let pixels = width.saturating_mul(height);
        if pixels > self.max_pixels {
            return Err(Error::ImageTooLarge {
                path: path.to_path_buf(),
                width,
                height,
                max_pixels: self.max_pixels,
            });
        }
        Ok(())
    }

    /// The `image` crate's limits for a decoder: its allocations bounded by the pixel limit.
    fn decoder_limits(&self) -> ::image::Limits {
        let mut limits = ::image::Limits::default();
        limits.max_alloc = Some(self.max_pixels.saturating_mul(DECODER_BYTES_PER_PIXEL));
        limits
    }
}

fn read_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::ImageRead {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Guesses the format from the content (else the reader's, from the extension), reads the
/// header, refuses an image over `limits`, then decodes.
fn decode_reader<R: std::io::BufRead + std::io::Seek>(
    reader: ::image::ImageReader<R>,
    path: &Path,
    limits: &ImageLimits,
) -> Result<ColorImage> {
    let img = decode_dynamic(reader, path, limits)?;
    ColorImage::from_dynamic(&img).map_err(|e| read_error(path, e))
}

/// Decodes as the `image` crate stores it (any bit depth, as the file has it) within `limits`,
/// checked from the header before decoding.
fn decode_dynamic<R: std::io::BufRead + std::io::Seek>(
    reader: ::image::ImageReader<R>,
    path: &Path,
    limits: &ImageLimits,
) -> Result<::image::DynamicImage> {
    use ::image::ImageDecoder;
    let mut reader = reader.with_guessed_format().map_err(|e| read_error(path, e))?;
    reader.limits(limits.decoder_limits());
    let decoder = reader.into_decoder().map_err(|e| read_error(path, e))?;
    let (width, height) = decoder.dimensions();
    limits.check(path, u64::from(width), u64::from(height))?;
    ::image::DynamicImage::from_decoder(decoder).map_err(|e| read_error(path, e))
}

/// Reads an image file as the `image` crate decodes it, its values as stored (a 16-bit
/// ground-truth PNG stays 16-bit), within the process-wide [`ImageLimits::current`].
pub fn open_stored(path: impl AsRef<Path>) -> Result<::image::DynamicImage> {
    let path = path.as_ref();
    let reader = ::image::ImageReader::open(path).map_err(|e| read_error(path, e))?;
    decode_dynamic(reader, path, &ImageLimits::current())
}

/// A turn of an image by a multiple of 90 degrees (on screen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum QuarterTurn {
    #[default]
    None,
    Clockwise,
    Half,
    Anticlockwise,
}

impl QuarterTurn {
    pub const ALL: [QuarterTurn; 4] = [
        QuarterTurn::None,
        QuarterTurn::Clockwise,
        QuarterTurn::Half,
        QuarterTurn::Anticlockwise,
    ];

    /// Whether the turn swaps width and height.
    pub const fn transposes(self) -> bool {
        matches!(self, QuarterTurn::Clockwise | QuarterTurn::Anticlockwise)
    }

    /// The turn in degrees, anticlockwise positive.
    pub const fn degrees(self) -> i32 {
        match self {
            QuarterTurn::None => 0,
            QuarterTurn::Clockwise => -90,
            QuarterTurn::Half => 180,
            QuarterTurn::Anticlockwise => 90,
        }
    }

    /// The source pixel of output pixel `(x, y)` when a `w` x `h` image is turned.
    #[inline]
    pub const fn source(self, x: usize, y: usize, w: usize, h: usize) -> (usize, usize) {
        match self {
            QuarterTurn::None => (x, y),
            QuarterTurn::Clockwise => (y, h - 1 - x),
            QuarterTurn::Half => (w - 1 - x, h - 1 - y),
            QuarterTurn::Anticlockwise => (w - 1 - y, x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turns_move_the_corners() {
        // 3 x 2: 0 1 2 / 3 4 5.
        let img = ColorImage::from_grey(3, 2, (0..6).map(|v| v as f32).collect()).unwrap();
        assert_eq!(
            img.turned(QuarterTurn::Clockwise).plane(0),
            &[3.0, 0.0, 4.0, 1.0, 5.0, 2.0]
        );
        assert_eq!(
            img.turned(QuarterTurn::Anticlockwise).plane(0),
            &[2.0, 5.0, 1.0, 4.0, 0.0, 3.0]
        );
        assert_eq!(img.turned(QuarterTurn::Half).plane(0), &[5.0, 4.0, 3.0, 2.0, 1.0, 0.0]);
        let back = img.turned(QuarterTurn::Clockwise).turned(QuarterTurn::Anticlockwise);
        assert_eq!(back, img);
    }

    #[test]
    fn a_rotated_crop_of_no_angle_is_the_crop() {
        let img = ColorImage::from_grey(5, 4, (0..20).map(|v| v as f32 * 3.0).collect()).unwrap();
        let r = Rect::new(1, 1, 3, 2);
        let a = img.rotated_crop(r, 0.0).unwrap();
        let b = img.crop(r).unwrap();
        for (x, y) in a.plane(0).iter().zip(b.plane(0)) {
            assert!((x - y).abs() < 1e-4, "{x} vs {y}");
        }
        // A half turn of a centred crop is the crop turned.
        let h = img.rotated_crop(r, std::f64::consts::PI).unwrap();
        for (x, y) in h.plane(0).iter().zip(b.turned(QuarterTurn::Half).plane(0)) {
            assert!((x - y).abs() < 1e-3, "{x} vs {y}");
        }
    }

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
    fn grey_frames_convert_as_through_rgb() {
        let grey = ::image::GrayImage::from_fn(7, 5, |x, y| ::image::Luma([(x * 37 + y * 11) as u8]));
        let img = ::image::DynamicImage::ImageLuma8(grey);
        let direct = ColorImage::from_dynamic(&img).unwrap();
        let via_rgb = ColorImage::from_dynamic(&::image::DynamicImage::ImageRgb8(img.to_rgb8())).unwrap();
        assert_eq!(direct, via_rgb);
    }

    /// A PNG of `w` x `h` grey pixels.
    fn png(w: u32, h: u32) -> Vec<u8> {
        let mut bytes = Vec::new();
        ::image::GrayImage::from_pixel(w, h, ::image::Luma([7]))
            .write_to(&mut std::io::Cursor::new(&mut bytes), ::image::ImageFormat::Png)
            .unwrap();
        bytes
    }

    #[test]
    fn an_image_over_the_pixel_limit_is_refused_by_name() {
        let bytes = png(40, 30);
        let path = Path::new("big.png");
        let small = ImageLimits { max_pixels: 1199 };
        let err = ColorImage::decode_with(&bytes, path, &small).unwrap_err().to_string();
        assert!(
            err.contains("big.png") && err.contains("40x30") && err.contains("1199"),
            "{err}"
        );
        assert!(err.contains("--max-pixels"), "{err}");
        let img = ColorImage::decode_with(&bytes, path, &ImageLimits { max_pixels: 1200 }).unwrap();
        assert_eq!((img.width(), img.height(), img.get(0, 39, 29)), (40, 30, 7.0));
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.png");
        std::fs::write(&file, &bytes).unwrap();
        assert!(ColorImage::open_with(&file, &small).is_err());
        assert_eq!(ColorImage::open_with(&file, &ImageLimits::default()).unwrap(), img);
    }

    #[test]
    fn the_limit_is_checked_from_the_header_before_decoding() {
        // Cut two bytes into the pixel data: the header (IHDR) is whole, the image is not.
        let bytes = png(40, 30);
        let idat = bytes.windows(4).position(|w| w == b"IDAT").unwrap();
        let header = &bytes[..idat + 6];
        let path = Path::new("cut.png");
        let over = ColorImage::decode_with(header, path, &ImageLimits { max_pixels: 1199 }).unwrap_err();
        assert!(
            matches!(
                over,
                Error::ImageTooLarge {
                    width: 40,
                    height: 30,
                    ..
                }
            ),
            "{over}"
        );
        let within = ColorImage::decode_with(header, path, &ImageLimits { max_pixels: 1200 }).unwrap_err();
        assert!(matches!(within, Error::ImageRead { .. }), "{within}");
    }

    #[test]
    fn interleaved_bytes_become_planes() {
        // 3 x 2 (odd width), pixel i = (i, 10 + i, 20 + i).
        let rgb: Vec<u8> = (0..6u8).flat_map(|i| [i, 10 + i, 20 + i]).collect();
        let img = ColorImage::from_rgb8(3, 2, &rgb).unwrap();
        assert_eq!(img.plane(0), &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(img.plane(2), &[20.0, 21.0, 22.0, 23.0, 24.0, 25.0]);
        assert_eq!(img.get(1, 2, 1), 15.0);
        let grey = ColorImage::from_grey8(3, 2, &[0, 1, 2, 3, 4, 5]).unwrap();
        assert_eq!(grey.plane(1), grey.plane(0));
        assert!(grey.is_grey());
        let mut tinted = grey.clone();
        tinted.plane_mut(2)[5] = 5.5;
        assert!(!tinted.is_grey());
        // Equal as numbers is not equal in bits: -0 and 0 are told apart.
        let mut signed = ColorImage::from_grey(2, 1, vec![0.0, 1.0]).unwrap();
        signed.plane_mut(1)[0] = -0.0;
        assert!(!signed.is_grey());
        assert!(ColorImage::from_rgb8(3, 2, &rgb[..17]).is_err());
        assert!(ColorImage::from_grey8(3, 2, &[0; 5]).is_err());
        assert!(ColorImage::from_rgb8(0, 0, &[]).is_err());
    }

    #[test]
    fn every_turn_takes_each_pixel_from_its_source() {
        let (w, h) = (5, 3);
        let plane = |k: usize| (0..w * h).map(|i| (i * 3 + k * 50) as f32).collect();
        let img = ColorImage::from_planes(w, h, [plane(0), plane(1), plane(2)]).unwrap();
        for turn in QuarterTurn::ALL {
            let out = img.turned(turn);
            for c in 0..CHANNELS {
                for y in 0..out.height() {
                    for x in 0..out.width() {
                        let (sx, sy) = turn.source(x, y, w, h);
                        assert_eq!(out.get(c, x, y), img.get(c, sx, sy), "{turn:?} ({x}, {y})");
                    }
                }
            }
        }
    }

    #[test]
    fn a_grey_image_stored_once_is_its_three_plane_image() {
        let (w, h) = (5, 4);
        let grey: Vec<f32> = (0..w * h).map(|i| (i * 7 % 13) as f32 + 0.25).collect();
        let once = ColorImage::from_grey(w, h, grey.clone()).unwrap();
        let three = ColorImage::from_planes(w, h, [grey.clone(), grey.clone(), grey]).unwrap();
        assert_eq!(once, three);
        assert!(once.is_grey() && three.is_grey());
        assert_eq!(once.planes(), three.planes());
        let rect = Rect::new(1, 1, 3, 2);
        assert_eq!(once.crop(rect).unwrap(), three.crop(rect).unwrap());
        assert!(once.crop(rect).unwrap().is_grey());
        assert_eq!(
            once.turned(QuarterTurn::Clockwise),
            three.turned(QuarterTurn::Clockwise)
        );
        assert_eq!(
            once.rotated_crop(rect, 0.3).unwrap(),
            three.rotated_crop(rect, 0.3).unwrap()
        );
        assert_eq!(once.with_gain(1.5), three.with_gain(1.5));
        assert_eq!(once.grey(), three.grey());
        assert_eq!(once.to_rgb8(), three.to_rgb8());
        // Written as one plane, an image is grey; one channel written alone, it is not.
        let mut written = three.clone();
        written.grey_plane_mut()[3] = 100.0;
        assert!(written.is_grey());
        assert_eq!(written.get(2, 3, 0), 100.0);
        let mut tinted = once.clone();
        tinted.planes_mut()[1][0] = -1.0;
        assert!(!tinted.is_grey());
        assert_eq!((tinted.get(0, 0, 0), tinted.get(1, 0, 0)), (once.get(0, 0, 0), -1.0));
        assert!(ColorImage::from_grey(w, h, vec![0.0; w * h - 1]).is_err());
        assert!(ColorImage::from_grey(0, h, Vec::new()).is_err());
    }

    #[test]
    fn missing_file_is_named() {
        let err = ColorImage::open("/no/such/image.png").unwrap_err().to_string();
        assert!(err.contains("/no/such/image.png"), "{err}");
    }
}
