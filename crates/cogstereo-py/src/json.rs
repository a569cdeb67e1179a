//! Results as Python objects: the very JSON the CLI prints (`serde_json`), as dicts and lists.

use pyo3::prelude::*;
use serde::Serialize;

/// `value` as the CLI's JSON would parse in Python: through a `serde_json::Value` first, so that
/// every field (flattened ones, NaN as `None`) is what `--json` prints.
pub fn to_py<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(value).map_err(crate::error::BindError::from)?;
    pythonize::pythonize(py, &json).map_err(PyErr::from)
}
