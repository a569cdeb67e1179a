//! Portable Float Map (PFM), the format of Middlebury's ground-truth disparities.
//!
//! A PFM file is a text header and raw `f32` samples:
//!
//! ```text
//! Pf            (one channel; "PF" for three, interleaved RGB)
//! 741 500       (width height)
//! -1.0          (scale: its sign gives the byte order, negative = little-endian)
//! <width * height * channels f32 values, rows stored bottom to top>
//! ```
//!
//! Middlebury writes `inf` where there is no ground truth; the reader keeps the values as they are
//! (see [`crate::dataset::DisparityMap`] for what counts as valid). In memory, rows run top to
//! bottom like every other image of the project.

use crate::error::read_existing;
use crate::{EvalError, Result};
use std::path::Path;

/// The scale the writer puts in the header: magnitude 1, little-endian.
pub const LITTLE_ENDIAN_SCALE: f32 = -1.0;
/// Bytes per sample.
const SAMPLE_BYTES: usize = 4;
/// Header fields before the raster: magic, width, height, scale.
const HEADER_FIELDS: usize = 4;

/// Channels of a PFM file, named by its magic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PfmChannels {
    /// `Pf`: one channel (disparity maps).
    Grey,
    /// `PF`: three interleaved channels.
    Color,
}

impl PfmChannels {
    /// Samples per pixel.
    pub const fn count(self) -> usize {
        match self {
            PfmChannels::Grey => 1,
            PfmChannels::Color => 3,
        }
    }

    const fn magic(self) -> &'static str {
        match self {
            PfmChannels::Grey => "Pf",
            PfmChannels::Color => "PF",
        }
    }
}

/// A decoded PFM image, rows top to bottom, channels interleaved.
#[derive(Debug, Clone, PartialEq)]
pub struct PfmImage {
    pub width: usize,
    pub height: usize,
    pub channels: PfmChannels,
    /// `width * height * channels` samples, row-major from the top row.
    pub data: Vec<f32>,
}

impl PfmImage {
    /// A one-channel image; errors unless `data` holds `width * height` values.
    pub fn grey(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if data.len() != width * height {
            return Err(EvalError::InvalidParameter {
                name: "PFM image",
                reason: format!("{} values for a {width}x{height} image", data.len()),
            });
        }
        Ok(Self {
            width,
            height,
            channels: PfmChannels::Grey,
            data,
        })
    }
}

/// Reads a PFM file. The error names the file and what is wrong with it.
pub fn read_pfm(path: impl AsRef<Path>) -> Result<PfmImage> {
    let path = path.as_ref();
    let bytes = read_existing(path, "PFM file", std::fs::read)?;
    decode_pfm(&bytes).map_err(|reason| EvalError::Pfm {
        path: path.to_path_buf(),
        reason,
    })
}

/// Writes a PFM file (little-endian, scale -1).
pub fn write_pfm(path: impl AsRef<Path>, img: &PfmImage) -> Result<()> {
    let path = path.as_ref();
    std::fs::write(path, encode_pfm(img)).map_err(|e| EvalError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Splits the header into its four whitespace-separated fields; returns them and where the raster
/// starts (one whitespace byte after the scale, as the format prescribes).
fn header_fields(bytes: &[u8]) -> Result<([&str; HEADER_FIELDS], usize), String> {
    let mut fields = [""; HEADER_FIELDS];
    let mut pos = 0;
    for (i, slot) in fields.iter_mut().enumerate() {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(format!(
                "header ends after {i} of its {HEADER_FIELDS} fields (magic, width, height, scale)"
            ));
        }
        *slot = std::str::from_utf8(&bytes[start..pos]).map_err(|_| format!("header field {} is not text", i + 1))?;
    }
    if pos >= bytes.len() {
        return Err("no raster after the header".into());
    }
    Ok((fields, pos + 1))
}

/// Decodes the bytes of a PFM file; the error says what is malformed.
pub fn decode_pfm(bytes: &[u8]) -> Result<PfmImage, String> {
    let (fields, raster_start) = header_fields(bytes)?;
    let channels = match fields[0] {
        "Pf" => PfmChannels::Grey,
        "PF" => PfmChannels::Color,
        m => return Err(format!("magic '{}' is neither 'Pf' nor 'PF'", m.escape_debug())),
    };
    let dim = |name: &str, s: &str| -> Result<usize, String> {
        match s.parse::<usize>() {
            Ok(v) if v > 0 => Ok(v),
            _ => Err(format!("{name} '{s}' is not a positive integer")),
        }
    };
    let width = dim("width", fields[1])?;
    let height = dim("height", fields[2])?;
    let scale: f32 = fields[3]
        .parse()
        .map_err(|_| format!("scale '{}' is not a number", fields[3]))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(format!(
            "scale {scale} must be a non-zero finite number (its sign gives the byte order)"
        ));
    }
    let little_endian = scale < 0.0;
    // Checked: a header may claim a size whose byte count overflows.
    let row_len = width
        .checked_mul(channels.count())
        .filter(|r| r.checked_mul(SAMPLE_BYTES).is_some());
    let expected = row_len.and_then(|r| r.checked_mul(height)?.checked_mul(SAMPLE_BYTES));
    let (Some(row_len), Some(expected)) = (row_len, expected) else {
        return Err(format!(
            "{width}x{height}x{} samples of {SAMPLE_BYTES} bytes overflow the address space",
            channels.count()
        ));
    };
    let raster = &bytes[raster_start..];
    if raster.len() < expected {
        return Err(format!(
            "truncated raster: {width}x{height}x{} needs {expected} bytes, found {}",
            channels.count(),
            raster.len()
        ));
    }
    let mut data = vec![0.0f32; row_len * height];
    // Rows are stored bottom to top.
    for (stored_row, chunk) in raster[..expected].chunks_exact(row_len * SAMPLE_BYTES).enumerate() {
        let row = height - 1 - stored_row;
        for (i, b) in chunk.chunks_exact(SAMPLE_BYTES).enumerate() {
            let b = [b[0], b[1], b[2], b[3]];
            data[row * row_len + i] = if little_endian {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    }
    Ok(PfmImage {
        width,
        height,
        channels,
        data,
    })
}

/// Encodes an image as PFM bytes: little-endian, scale -1, rows bottom to top.
pub fn encode_pfm(img: &PfmImage) -> Vec<u8> {
    let header = format!(
        "{}\n{} {}\n{:.1}\n",
        img.channels.magic(),
        img.width,
        img.height,
        LITTLE_ENDIAN_SCALE
    );
    let row_len = img.width * img.channels.count();
    let mut out = Vec::with_capacity(header.len() + img.data.len() * SAMPLE_BYTES);
    out.extend_from_slice(header.as_bytes());
    for row in img.data.chunks_exact(row_len.max(1)).rev() {
        for v in row {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_values_rows_and_inf() {
        let data = vec![1.0, 2.5, f32::INFINITY, -3.0, 0.0, 59.9];
        let img = PfmImage::grey(3, 2, data).unwrap();
        let bytes = encode_pfm(&img);
        assert!(bytes.starts_with(b"Pf\n3 2\n-1.0\n"));
        // The first stored row is the bottom one.
        let raster = &bytes[b"Pf\n3 2\n-1.0\n".len()..];
        assert_eq!(f32::from_le_bytes([raster[0], raster[1], raster[2], raster[3]]), -3.0);
        assert_eq!(decode_pfm(&bytes).unwrap(), img);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.pfm");
        write_pfm(&path, &img).unwrap();
        assert_eq!(read_pfm(&path).unwrap(), img);
    }

    #[test]
    fn big_endian_and_colour_are_read() {
        let mut bytes = b"PF\n1 1\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let img = decode_pfm(&bytes).unwrap();
        assert_eq!(img.channels, PfmChannels::Color);
        assert_eq!(img.data, vec![1.0, 2.0, 3.0]);
    }

    #[test]
    fn malformed_files_say_what_is_wrong() {
        assert!(decode_pfm(b"P6\n1 1\n-1.0\n\0\0\0\0").unwrap_err().contains("magic"));
        assert!(decode_pfm(b"Pf\n0 1\n-1.0\n\0\0\0\0").unwrap_err().contains("width"));
        assert!(decode_pfm(b"Pf\n1 1\n0\n\0\0\0\0").unwrap_err().contains("scale"));
        assert!(decode_pfm(b"Pf\n2 2\n-1.0\n\0\0\0\0")
            .unwrap_err()
            .contains("truncated"));
        assert!(decode_pfm(b"Pf\n2").unwrap_err().contains("header"));
        let err = read_pfm("/no/such/disp0.pfm").unwrap_err().to_string();
        assert!(err.contains("/no/such/disp0.pfm"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.pfm");
        std::fs::write(&path, b"Pf\n2 2\n-1.0\n\0").unwrap();
        let err = read_pfm(&path).unwrap_err().to_string();
        assert!(err.contains("bad.pfm") && err.contains("truncated"), "{err}");
    }
}
