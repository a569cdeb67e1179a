//! `cogstereo.match`: one left window matched along the epipolar line, as `cogstereo match`.

use crate::array::{self, ImageArg};
use crate::calib::{self, Calibration};
use crate::error::{BindError, Context, Result};
use crate::json;
use cogstereo::matching::rig::RigMatcher;
use cogstereo::matching::{MatchMethod, MemoryBudget};
use cogstereo::pipeline::Preset;
use pyo3::prelude::*;

/// Matches the left window `rect` (x, y, w, h) in the right image, the JSON of
/// `cogstereo match --json`: disparity, possibility (Eq. 21 for the paper's methods),
/// acceptance, the right window, and with a calibration the 3D point of the window's centre.
/// `method` is forward, inverse or combined (section 10, Eq. 20-21), zncc or voting (default:
/// the preset's). A raw pair is rectified first; its point is in the raw left camera's frame.
#[pyfunction(name = "match")]
#[pyo3(signature = (left, right, rect, calib = None, method = None, *, preset = "default",
    max_disparity = None, min_depth = None, table_budget = None))]
#[allow(clippy::too_many_arguments)]
pub fn match_window<'py>(
    py: Python<'py>,
    left: &Bound<'py, PyAny>,
    right: &Bound<'py, PyAny>,
    rect: &Bound<'py, PyAny>,
    calib: Option<PyRef<'py, Calibration>>,
    method: Option<&str>,
    preset: &str,
    max_disparity: Option<usize>,
    min_depth: Option<f64>,
    table_budget: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let rect = array::rect(rect, "rect")?;
    let (left, right) = (ImageArg::extract(left, "left")?, ImageArg::extract(right, "right")?);
    let (left, right) = (left.pixels(), right.pixels());
    let rig = calib::rig(calib.as_deref());
    let mut config = Preset::from_name(preset).map_err(BindError::from)?.config().matching;
    if let Some(m) = method {
        config.method = m.parse::<MatchMethod>().map_err(|e| BindError::argument("method", e))?;
    }
    if max_disparity.is_some() {
        config.max_disparity = max_disparity;
    }
    if let Some(mib) = table_budget {
        config.tables.budget = MemoryBudget::from_mib(mib);
    }
    if let Some(z) = min_depth {
        if !(z.is_finite() && z > 0.0) {
            return Err(BindError::argument("min_depth", format!("{z} must be a positive number of metres")).into());
        }
        config.min_depth = Some(z);
    }
    let found = py.detach(|| -> Result<_> {
        let (left, right) = (left.image()?, right.image()?);
        left.check_same_size(&right)
            .context(|| "stereo pair left / right".into())?;
        let matcher = RigMatcher::new(&left, &right, rig.as_ref(), config)?;
        matcher.prepare_windows(&[rect])?;
        matcher
            .match_window(rect, None)
            .context(|| format!("left window {rect}"))
    })?;
    json::to_py(py, &found)
}
