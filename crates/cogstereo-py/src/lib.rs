//! # cogstereo for Python
//!
//! The Rust core as the Python package `cogstereo` (pyo3, built by maturin into abi3 wheels for
//! CPython >= 3.9). Images are numpy `uint8` arrays, `H x W x 3` RGB or `H x W` grey, read in
//! place when C-contiguous; results are numpy arrays or the dicts of the CLI's `--json`. Every
//! computation runs with the GIL released, so Python threads run in parallel. Every bad input
//! raises `cogstereo.Error`, a `ValueError` with the CLI's message.
//!
//! `python/cogstereo/__init__.py` re-exports this module (`cogstereo._native`); the stubs beside
//! it (`__init__.pyi`) document the API for type checkers.

mod array;
mod calib;
mod error;
mod json;
mod kb;
mod locate;
mod matching;
mod options;
mod stream;

use crate::array::ImageArg;
use crate::error::{BindError, Context, Result};
use cogstereo::features::{extract, extract_each, Domain, FeatureConfig};
use cogstereo::sampling::SampleSize;
use cogstereo::ColorImage;
use numpy::{PyArray3, ToPyArray};
use pyo3::prelude::*;
use std::path::PathBuf;

/// The default `size` of [`features`], the CLI's (`cogstereo features --size`).
const DEFAULT_FEATURE_SIZE: usize = 32;

/// Reads a PNG or JPEG file as an `H x W x 3` `uint8` RGB array (grey files as R = G = B), as
/// the CLI reads it.
#[pyfunction]
fn read_image(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArray3<u8>>> {
    let image = py.detach(|| ColorImage::open(&path)).map_err(BindError::from)?;
    Ok(array::rgb_array(py, &image)?)
}

/// The paper's feature vector of a whole image, the numbers of `cogstereo features`: the image
/// resized to `size x size` (section 5, Eq. 1), then the time-domain statistics of the Gaussian
/// and Sobel responses per channel (section 6, Eq. 2-11: F1-F24) and the frequency-domain ones of
/// the DFT's |A| and |B| (section 7, Eq. 12-14: F25-F48). `size=None` takes the image at its own
/// size. With `rects` (a list of (x, y, w, h)), the vector of each of those windows instead, one
/// row each, computed in one pass as scene recognition does for its top-down samples.
#[pyfunction]
#[pyo3(signature = (image, domain = "hybrid", size = Some(DEFAULT_FEATURE_SIZE), *, rects = None))]
fn features<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    domain: &str,
    size: Option<usize>,
    rects: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let domain: Domain = domain.parse().map_err(|e: String| BindError::argument("domain", e))?;
    let arg = ImageArg::extract(image, "image")?;
    let windows = rects.map(|r| array::rects(r, "rects")).transpose()?;
    let pixels = arg.pixels();
    let config = FeatureConfig {
        domain,
        size: size.map(SampleSize::square),
        ..FeatureConfig::default()
    };
    match windows {
        None => {
            let vector = py.detach(|| -> Result<_> { Ok(extract(&pixels.image()?, &config)?) })?;
            Ok(vector.as_slice().to_pyarray(py).into_any())
        }
        Some(windows) => {
            let rows = py.detach(|| -> Result<_> {
                let img = pixels.image()?;
                for (i, r) in windows.iter().enumerate() {
                    r.check_inside(img.width(), img.height())
                        .context(|| format!("rects[{i}]"))?;
                }
                Ok(extract_each(&img, &windows, &config, |_, f| Ok(f))?)
            })?;
            Ok(array::rows_array(py, &rows)?.into_any())
        }
    }
}

/// The package's native module, `cogstereo._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", m.py().get_type::<error::Error>())?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(features, m)?)?;
    m.add_function(wrap_pyfunction!(matching::match_window, m)?)?;
    m.add_function(wrap_pyfunction!(locate::locate, m)?)?;
    m.add_function(wrap_pyfunction!(stream::run, m)?)?;
    m.add_class::<calib::Calibration>()?;
    m.add_class::<kb::KnowledgeBase>()?;
    m.add_class::<stream::RunIter>()?;
    Ok(())
}
