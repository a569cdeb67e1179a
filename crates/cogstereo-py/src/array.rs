//! numpy arrays in and out: `uint8` images, `H x W x 3` RGB or `H x W` grey, read in place when
//! C-contiguous; rects as four integers.

use crate::error::{BindError, Result};
use cogstereo::features::FeatureVector;
use cogstereo::image::CHANNELS;
use cogstereo::{ColorImage, Rect};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use std::borrow::Cow;

/// An image array borrowed from Python, checked, and not yet converted: it can cross into a
/// computation that runs without the GIL.
pub struct ImageArg<'py> {
    array: PyReadonlyArrayDyn<'py, u8>,
    width: usize,
    height: usize,
    grey: bool,
}

impl<'py> ImageArg<'py> {
    /// Checks `obj` as the image argument `name`: a numpy `uint8` array of `H x W x 3` (RGB) or
    /// `H x W` (grey), neither side empty.
    pub fn extract(obj: &Bound<'py, PyAny>, name: &str) -> Result<Self> {
        let untyped = obj.cast::<PyUntypedArray>().map_err(|_| {
            let kind = obj
                .get_type()
                .name()
                .map_or_else(|_| "an object".to_string(), |n| n.to_string());
            BindError::argument(name, format!("expected a numpy uint8 array, got {kind}"))
        })?;
        let dtype = untyped.dtype();
        let typed = untyped.cast::<PyArrayDyn<u8>>().map_err(|_| {
            BindError::argument(
                name,
                format!(
                    "dtype {dtype} given, expected uint8 (0..255); convert with array.astype(numpy.uint8) after scaling"
                ),
            )
        })?;
        let shape = untyped.shape().to_vec();
        let (height, width, grey) = match shape[..] {
            [h, w] => (h, w, true),
            [h, w, CHANNELS] => (h, w, false),
            [_, _, c] => {
                return Err(BindError::argument(
                    name,
                    format!("{c} channels given, expected 3 (RGB, H x W x 3) or a grey H x W array"),
                ))
            }
            _ => {
                return Err(BindError::argument(
                    name,
                    format!("shape {shape:?} given, expected H x W x 3 (RGB) or H x W (grey)"),
                ))
            }
        };
        if width == 0 || height == 0 {
            return Err(BindError::argument(name, format!("empty image: shape {shape:?}")));
        }
        let array = typed
            .try_readonly()
            .map_err(|e| BindError::argument(name, e.to_string()))?;
        Ok(Self {
            array,
            width,
            height,
            grey,
        })
    }

    /// The pixels, row-major and interleaved: the array's own buffer when it is C-contiguous
    /// (no copy), else a contiguous copy.
    pub fn pixels(&self) -> PixelsRef<'_> {
        let bytes = match self.array.as_slice() {
            Ok(slice) => Cow::Borrowed(slice),
            Err(_) => Cow::Owned(self.array.as_array().iter().copied().collect()),
        };
        PixelsRef {
            bytes,
            width: self.width,
            height: self.height,
            grey: self.grey,
        }
    }
}

/// An image's bytes as [`ImageArg::pixels`] gives them; `Send`, to be converted without the GIL.
pub struct PixelsRef<'a> {
    bytes: Cow<'a, [u8]>,
    width: usize,
    height: usize,
    grey: bool,
}

impl PixelsRef<'_> {
    /// The pipeline's image (planar `f32`, grey as R = G = B).
    pub fn image(&self) -> Result<ColorImage> {
        Ok(if self.grey {
            ColorImage::from_grey8(self.width, self.height, &self.bytes)?
        } else {
            ColorImage::from_rgb8(self.width, self.height, &self.bytes)?
        })
    }
}

/// `image` as a new `H x W x 3` `uint8` RGB array (rounded and clamped).
pub fn rgb_array<'py>(py: Python<'py>, image: &ColorImage) -> Result<Bound<'py, PyArray3<u8>>> {
    let raw = image.to_rgb8().into_raw();
    let shape = (image.height(), image.width(), CHANNELS);
    let array = Array3::from_shape_vec(shape, raw).map_err(|e| BindError::argument("image", e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// One row per vector, as a `len x dim` `float64` array (`0 x 0` for none).
pub fn rows_array<'py>(py: Python<'py>, rows: &[FeatureVector]) -> Result<Bound<'py, PyArray2<f64>>> {
    let dim = rows.first().map_or(0, |r| r.len());
    let flat: Vec<f64> = rows.iter().flat_map(|r| r.as_slice().iter().copied()).collect();
    let array =
        Array2::from_shape_vec((rows.len(), dim), flat).map_err(|e| BindError::argument("rects", e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// A list of rect arguments, as [`rect`] reads each.
pub fn rects(obj: &Bound<'_, PyAny>, name: &str) -> Result<Vec<Rect>> {
    let items: Vec<Bound<'_, PyAny>> = obj
        .extract()
        .map_err(|_| BindError::argument(name, "expected a list of (x, y, w, h)"))?;
    items
        .iter()
        .enumerate()
        .map(|(i, r)| rect(r, &format!("{name}[{i}]")))
        .collect()
}

/// A rect argument: four integers `(x, y, w, h)` in any sequence.
pub fn rect(obj: &Bound<'_, PyAny>, name: &str) -> Result<Rect> {
    let values: Vec<i64> = obj
        .extract()
        .map_err(|_| BindError::argument(name, "expected four integers (x, y, w, h)"))?;
    let parts: Vec<usize> = values.iter().filter_map(|&v| usize::try_from(v).ok()).collect();
    match parts[..] {
        [x, y, w, h] if values.len() == 4 => Ok(Rect::new(x, y, w, h)),
        _ if values.len() != 4 => Err(BindError::argument(
            name,
            format!("{} values given, expected four integers (x, y, w, h)", values.len()),
        )),
        _ => Err(BindError::argument(
            name,
            format!("{values:?} has a negative value: x, y, w, h are pixels, at least 0"),
        )),
    }
}
