//! Image messages to the pipeline's [`ColorImage`]: `sensor_msgs/msg/Image` in mono8, rgb8,
//! bgr8, rgba8 or bgra8, and `sensor_msgs/msg/CompressedImage` in JPEG or PNG. Every size
//! is checked against the data before anything is allocated.

use crate::cdr;
use crate::error::{Result, RosError};
use crate::msg::sensor::{CompressedImage, Image};
use crate::msg::{Header, RosMessage};
use cogstereo::image::ImageLimits;
use cogstereo::ColorImage;
use std::path::Path;

/// The raw encodings read.
pub const RAW_ENCODINGS: &str = "mono8, rgb8, bgr8, rgba8, bgra8";
/// The compressed formats read.
pub const COMPRESSED_FORMATS: &str = "jpeg, png";

/// Where the red, green and blue bytes of a pixel sit, and how many bytes it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    bytes: usize,
    rgb: [usize; 3],
}

fn layout(encoding: &str) -> Result<Layout> {
    let (bytes, rgb) = match encoding {
        "mono8" | "8UC1" => (1, [0, 0, 0]),
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" | "8UC3" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" | "8UC4" => (4, [2, 1, 0]),
        other => {
            return Err(RosError::UnknownEncoding {
                encoding: other.to_string(),
                supported: RAW_ENCODINGS,
            })
        }
    };
    Ok(Layout { bytes, rgb })
}

/// A raw image message's pixels.
pub fn raw_to_color(m: &Image) -> Result<ColorImage> {
    let layout = layout(&m.encoding.0)?;
    let (w, h, step) = (m.width as u64, m.height as u64, m.step as u64);
    if w == 0 || h == 0 {
        return Err(RosError::BadImage(format!("{w}x{h} is empty")));
    }
    // The pixel limit of every image the pipeline reads (`--max-pixels`), before allocating.
    ImageLimits::current().check(Path::new("sensor_msgs/Image"), w, h)?;
    let row = w * layout.bytes as u64;
    if step < row {
        return Err(RosError::BadImage(format!(
            "step {step} is shorter than a row of {w} {} pixels ({row} bytes)",
            m.encoding.0
        )));
    }
    let data = &m.data.0;
    // The last row need not be padded to the step.
    let need = step * (h - 1) + row;
    if (data.len() as u64) < need {
        return Err(RosError::BadImage(format!(
            "{} bytes of data, but {w}x{h} with step {step} needs {need}",
            data.len()
        )));
    }
    let (w, h, step) = (w as usize, h as usize, step as usize);
    let mut planes: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(w * h));
    for y in 0..h {
        let line = &data[y * step..y * step + w * layout.bytes];
        for px in line.chunks_exact(layout.bytes) {
            for (plane, &c) in planes.iter_mut().zip(&layout.rgb) {
                plane.push(f32::from(px[c]));
            }
        }
    }
    Ok(ColorImage::from_planes(w, h, planes)?)
}

/// A compressed image message's pixels (JPEG or PNG, told by its bytes; `format` must name one).
pub fn compressed_to_color(m: &CompressedImage) -> Result<ColorImage> {
    let format = m.format.0.to_ascii_lowercase();
    if !(format.contains("jpeg") || format.contains("jpg") || format.contains("png")) {
        return Err(RosError::UnknownEncoding {
            encoding: m.format.0.clone(),
            supported: COMPRESSED_FORMATS,
        });
    }
    // The file decoder of the pipeline, with its pixel limit checked before decoding.
    Ok(ColorImage::decode(
        &m.data.0,
        &format!("sensor_msgs/CompressedImage ({format})"),
    )?)
}

/// An image message of either kind, decoded from CDR.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageMessage {
    Raw(Image),
    Compressed(CompressedImage),
}

/// Which image type a ROS type name is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    Raw,
    Compressed,
}

impl ImageKind {
    /// The kind of `type_name` (`sensor_msgs/msg/Image`, or `sensor_msgs/Image` as ROS 1
    /// spells it), if an image.
    pub fn of(type_name: &str) -> Option<Self> {
        let plain = type_name.replace("/msg/", "/");
        if plain == Image::TYPE_NAME.replace("/msg/", "/") {
            Some(Self::Raw)
        } else if plain == CompressedImage::TYPE_NAME.replace("/msg/", "/") {
            Some(Self::Compressed)
        } else {
            None
        }
    }
}

impl ImageMessage {
    pub fn header(&self) -> &Header {
        match self {
            Self::Raw(m) => &m.header,
            Self::Compressed(m) => &m.header,
        }
    }

    pub fn to_color(&self) -> Result<ColorImage> {
        match self {
            Self::Raw(m) => raw_to_color(m),
            Self::Compressed(m) => compressed_to_color(m),
        }
    }
}

/// Decodes one CDR image message of `kind` (with its encapsulation header).
pub fn decode_image_message(bytes: &[u8], kind: ImageKind) -> Result<ImageMessage> {
    Ok(match kind {
        ImageKind::Raw => ImageMessage::Raw(cdr::decode(bytes, Image::TYPE_NAME)?),
        ImageKind::Compressed => ImageMessage::Compressed(cdr::decode(bytes, CompressedImage::TYPE_NAME)?),
    })
}

/// Decodes one CDR `sensor_msgs/msg/Image` payload into the pipeline's image: the entry point
/// of the `cdr_image` fuzzer.
pub fn decode_cdr_image(bytes: &[u8]) -> Result<ColorImage> {
    decode_image_message(bytes, ImageKind::Raw)?.to_color()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::{Seq, Text};

    fn image(encoding: &str, w: u32, h: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            encoding: Text(encoding.into()),
            width: w,
            height: h,
            step,
            data: Seq(data),
            ..Image::default()
        }
    }

    #[test]
    fn each_raw_encoding_gives_the_same_colours() {
        // One pixel of (r, g, b) = (10, 20, 30), with a padded step.
        let cases = [
            ("rgb8", vec![10, 20, 30, 0]),
            ("bgr8", vec![30, 20, 10, 0]),
            ("rgba8", vec![10, 20, 30, 255]),
            ("bgra8", vec![30, 20, 10, 255]),
        ];
        for (enc, px) in cases {
            let m = image(enc, 1, 2, 4, [px.clone(), px].concat());
            let bytes = cdr::encode(&m, "Image").unwrap();
            let c = decode_cdr_image(&bytes).unwrap();
            assert_eq!((c.width(), c.height()), (1, 2), "{enc}");
            assert_eq!(
                [c.get(0, 0, 1), c.get(1, 0, 1), c.get(2, 0, 1)],
                [10.0, 20.0, 30.0],
                "{enc}"
            );
        }
        let grey = raw_to_color(&image("mono8", 2, 1, 2, vec![7, 9])).unwrap();
        assert_eq!([grey.get(0, 1, 0), grey.get(2, 1, 0)], [9.0, 9.0]);
    }

    #[test]
    fn bad_images_are_refused_with_a_reason() {
        let e = raw_to_color(&image("yuv422", 1, 1, 2, vec![0, 0])).unwrap_err();
        assert!(
            e.to_string().contains("yuv422") && e.to_string().contains("mono8"),
            "{e}"
        );
        assert!(raw_to_color(&image("rgb8", 2, 2, 6, vec![0; 11])).is_err());
        assert!(raw_to_color(&image("rgb8", 2, 2, 5, vec![0; 12])).is_err());
        assert!(raw_to_color(&image("rgb8", 0, 2, 6, vec![])).is_err());
        let huge = raw_to_color(&image("mono8", u32::MAX, u32::MAX, u32::MAX, vec![])).unwrap_err();
        assert!(huge.to_string().contains("limit"), "{huge}");
        let c = CompressedImage {
            format: Text("tiff".into()),
            ..CompressedImage::default()
        };
        assert!(matches!(compressed_to_color(&c), Err(RosError::UnknownEncoding { .. })));
        let broken = CompressedImage {
            format: Text("png".into()),
            data: Seq(vec![0x89, b'P', b'N', b'G', 1, 2, 3]),
            ..CompressedImage::default()
        };
        let e = compressed_to_color(&broken).unwrap_err();
        assert!(
            matches!(e, RosError::Core(cogstereo::Error::ImageRead { .. }))
                && e.to_string().contains("CompressedImage (png)"),
            "{e}"
        );
        // The pipeline's pixel limit holds for compressed images too, before decoding.
        let mut png = Vec::new();
        ::image::GrayImage::new(9000, 8000)
            .write_to(&mut std::io::Cursor::new(&mut png), ::image::ImageFormat::Png)
            .unwrap();
        let big = CompressedImage {
            format: Text("png".into()),
            data: Seq(png),
            ..CompressedImage::default()
        };
        let e = compressed_to_color(&big).unwrap_err();
        assert!(
            matches!(e, RosError::Core(cogstereo::Error::ImageTooLarge { .. })),
            "{e}"
        );
    }

    #[test]
    fn a_png_message_decodes() {
        let img = ::image::RgbImage::from_pixel(3, 2, ::image::Rgb([1, 2, 3]));
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), ::image::ImageFormat::Png)
            .unwrap();
        let m = CompressedImage {
            format: Text("png".into()),
            data: Seq(png),
            ..CompressedImage::default()
        };
        let c = compressed_to_color(&m).unwrap();
        assert_eq!((c.width(), c.height(), c.get(2, 1, 1)), (3, 2, 3.0));
    }
}
