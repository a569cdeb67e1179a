//! `cogstereo.locate`: the whole pipeline on a stereo pair, as `cogstereo locate --json`.

use crate::array::ImageArg;
use crate::calib::{self, Calibration};
use crate::error::Result;
use crate::json;
use crate::kb::KnowledgeBase;
use crate::options::PipelineOptions;
use cogstereo::pipeline::locate as locate_pair;
use cogstereo::report::LocatedReport;
use pyo3::prelude::*;

/// Finds the learnt entities in the left image (section 9, Eq. 18-19), matches each along the
/// epipolar line in the right image (section 10, Eq. 20-21) and locates it in 3D with `calib`:
/// the `detections` of `cogstereo locate --json`, one dict each (label, possibility, box, and
/// `match` with disparity and `point` [X, Y, Z] in the calibration's units).
#[pyfunction]
#[pyo3(signature = (left, right, kb, calib = None, *, preset = "default", max_k = None,
    sampling = None, max_disparity = None, table_budget = None))]
#[allow(clippy::too_many_arguments)]
pub fn locate<'py>(
    py: Python<'py>,
    left: &Bound<'py, PyAny>,
    right: &Bound<'py, PyAny>,
    kb: PyRef<'py, KnowledgeBase>,
    calib: Option<PyRef<'py, Calibration>>,
    preset: &str,
    max_k: Option<usize>,
    sampling: Option<&str>,
    max_disparity: Option<usize>,
    table_budget: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let (left, right) = (ImageArg::extract(left, "left")?, ImageArg::extract(right, "right")?);
    let (left, right) = (left.pixels(), right.pixels());
    let rig = calib::rig(calib.as_deref());
    let config = PipelineOptions {
        preset,
        max_k,
        sampling,
        max_disparity,
        table_budget,
    }
    .config()?;
    let path = kb.path.clone();
    let found = py.detach(|| -> Result<Vec<LocatedReport>> {
        let (left, right) = (left.image()?, right.image()?);
        let cognizers = KnowledgeBase::cognizers_of(&path)?;
        let found = locate_pair(&left, &right, rig.as_ref(), &cognizers, &config)?;
        Ok(found.iter().map(LocatedReport::from).collect())
    })?;
    json::to_py(py, &found)
}
