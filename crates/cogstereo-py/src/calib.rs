//! `cogstereo.Calibration`: a stereo rig read from any calibration file the CLI reads.

use crate::error::BindError;
use crate::json;
use cogstereo::geometry::{read_calibration_with, CalibrationOptions, KittiPair, StereoRig};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A stereo rig: both cameras, their pose, the image size. Read with `Calibration.from_file`.
#[pyclass(module = "cogstereo", frozen)]
pub struct Calibration {
    pub rig: StereoRig,
}

#[pymethods]
impl Calibration {
    /// Reads a calibration as `--calib FILE [--calib SECOND]` does: one Middlebury `calib.txt`
    /// or KITTI `calib_cam_to_cam.txt`; OpenCV `stereo_calib` YAML (one file, or intrinsics and
    /// extrinsics in either order); ROS `camera_info` (left, then right); EuRoC `sensor.yaml`
    /// (cam0, then cam1). `kitti_cameras` picks KITTI's pair: "00-01" (grey, default) or "02-03".
    #[staticmethod]
    #[pyo3(signature = (path, second = None, kitti_cameras = None))]
    fn from_file(
        py: Python<'_>,
        path: PathBuf,
        second: Option<PathBuf>,
        kitti_cameras: Option<&str>,
    ) -> PyResult<Self> {
        let kitti = match kitti_cameras {
            Some(k) => k
                .parse::<KittiPair>()
                .map_err(|e| BindError::argument("kitti_cameras", e))?,
            None => KittiPair::default(),
        };
        let paths: Vec<PathBuf> = std::iter::once(path).chain(second).collect();
        let options = CalibrationOptions { kitti };
        let rig = py
            .detach(|| read_calibration_with(&paths, &options))
            .map_err(BindError::from)?;
        Ok(Self { rig })
    }

    /// Image width in pixels the calibration is for (0 where the file does not say).
    #[getter]
    fn width(&self) -> usize {
        self.rig.width
    }

    /// Image height in pixels the calibration is for (0 where the file does not say).
    #[getter]
    fn height(&self) -> usize {
        self.rig.height
    }

    /// The baseline, in the calibration's units.
    #[getter]
    fn baseline(&self) -> f64 {
        self.rig.baseline()
    }

    /// Whether the pair is already rectified (rows shared); a raw pair is rectified internally.
    #[getter]
    fn is_rectified(&self) -> bool {
        self.rig.is_rectified()
    }

    /// The rig as a dict (cameras, rotation, translation, size), as it serialises in Rust.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json::to_py(py, &self.rig)
    }

    fn __repr__(&self) -> String {
        format!(
            "Calibration({}x{}, baseline {:.6}, {})",
            self.rig.width,
            self.rig.height,
            self.rig.baseline(),
            if self.rig.is_rectified() { "rectified" } else { "raw" }
        )
    }
}

/// The rig of an optional `calib` argument.
pub fn rig(calib: Option<&Calibration>) -> Option<StereoRig> {
    calib.map(|c| c.rig.clone())
}
