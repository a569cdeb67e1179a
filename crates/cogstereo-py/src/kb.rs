//! `cogstereo.KnowledgeBase`: the SQLite file of the CLI's `--kb`, learnt into and read through
//! the store crate, so that a session taught from Python is the CLI's and the other way round.

use crate::array::{self, ImageArg, PixelsRef};
use crate::error::{BindError, Result};
use crate::json;
use crate::options::PipelineOptions;
use cogstereo::cognition::Cognizer;
use cogstereo::pipeline::Preset;
use cogstereo::recognition::calibration::Calibration;
use cogstereo::recognition::{detect, recognize_whole, Recognition};
use cogstereo::report::DetectionReport;
use cogstereo::Rect;
use cogstereo_store::report::EntitySummary;
use cogstereo_store::teach::{self, Lesson, LessonImage};
use cogstereo_store::{ExistingFile, KnowledgeBase as Store, SessionId};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A knowledge base file, as the CLI's `--kb FILE`. Each call opens it as the matching command
/// does: learning and editing open it for writing (creating it when missing), listing and
/// recognition read-only; every change is one transaction, so the CLI and other processes may
/// use the same file at once.
#[pyclass(module = "cogstereo", frozen)]
pub struct KnowledgeBase {
    pub path: PathBuf,
}

/// An image of a lesson as given: an array or a file path.
enum Input<'py> {
    Array(ImageArg<'py>),
    File(PathBuf),
}

/// An image of a lesson ready to cross without the GIL: the array's pixels, or the file.
enum Pixels<'a> {
    Array(PixelsRef<'a>),
    File(&'a PathBuf),
}

#[pymethods]
impl KnowledgeBase {
    #[new]
    fn new(path: PathBuf) -> Self {
        Self { path }
    }

    /// The file's path.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }

    /// Learns one training session of `label`, as `cogstereo learn` (section 8, Eq. 15-17), and
    /// returns its id. `images` are arrays (or image file paths); `rects` are their boxes: none
    /// (whole images), one for all, or one per image (`None` for a whole one). Under the default
    /// preset one box on one image makes its session from the box and also learns what looked
    /// like it elsewhere in the image as a counter-example session. `negative` stores the
    /// session as a counter-example ("not this label").
    #[pyo3(signature = (label, images, rects = None, negative = false, *, preset = "default", notes = None))]
    #[allow(clippy::too_many_arguments)] // the Python keywords
    fn learn(
        &self,
        py: Python<'_>,
        label: &str,
        images: Vec<Bound<'_, PyAny>>,
        rects: Option<Vec<Option<Bound<'_, PyAny>>>>,
        negative: bool,
        preset: &str,
        notes: Option<&str>,
    ) -> PyResult<i64> {
        let crops = crops(rects, images.len())?;
        let args = images
            .iter()
            .enumerate()
            .map(|(i, obj)| match obj.extract::<PathBuf>() {
                Ok(path) => Ok(Input::File(path)),
                Err(_) => Ok(Input::Array(ImageArg::extract(obj, &format!("images[{i}]"))?)),
            })
            .collect::<Result<Vec<_>>>()?;
        let inputs: Vec<Pixels<'_>> = args
            .iter()
            .map(|a| match a {
                Input::Array(a) => Pixels::Array(a.pixels()),
                Input::File(path) => Pixels::File(path),
            })
            .collect();
        let preset = Preset::from_name(preset).map_err(BindError::from)?;
        let learnt = py.detach(|| -> Result<_> {
            let mut kb = Store::open(&self.path)?;
            // Refuse before the costly part, as the CLI does.
            kb.check_features(&preset.features())?;
            let images = inputs
                .iter()
                .zip(&crops)
                .enumerate()
                .map(|(i, (input, crop))| -> Result<LessonImage> {
                    Ok(match input {
                        Pixels::File(path) => LessonImage::open(path, *crop)?,
                        Pixels::Array(p) => LessonImage::from_image(p.image()?, &format!("images[{i}]"), *crop),
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let lesson = Lesson {
                label: label.to_string(),
                preset,
                negative,
                images,
            };
            let learnt = teach::learn(&mut kb, &lesson, &mut |_| {})?;
            if let Some(notes) = notes {
                kb.set_notes(label, notes)?;
            }
            Ok(learnt)
        })?;
        Ok(learnt.session.0)
    }

    /// The entities and their nodes: the JSON of `cogstereo entities --json`, one dict each.
    fn entities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let summaries = py.detach(|| -> Result<Vec<EntitySummary>> {
            let entities = Store::open_read_only(&self.path)?.entities()?;
            Ok(entities.iter().map(EntitySummary::of).collect())
        })?;
        json::to_py(py, &summaries)
    }

    /// The learnt entities found in `image`: the detections of `cogstereo recognize --json`
    /// (Eq. 18-19; the default preset scans the image at the taught sizes, `sampling="top-down"`
    /// takes the paper's samples S_1..S_max_k). With `whole=True`, the image is one sample, as
    /// `recognize --whole --json`: one dict with the decided `label` (`None` for unknown), its
    /// `possibility`, the `scores` per label, the `status` (identified, uncertain, unknown) and
    /// the `nearest` node's label.
    #[pyo3(signature = (image, *, whole = false, preset = "default", max_k = None, sampling = None))]
    fn recognize<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
        whole: bool,
        preset: &str,
        max_k: Option<usize>,
        sampling: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let arg = ImageArg::extract(image, "image")?;
        let pixels = arg.pixels();
        let config = PipelineOptions {
            preset,
            max_k,
            sampling,
            ..PipelineOptions::default()
        }
        .config()?;
        if whole {
            let found = py.detach(|| -> Result<Recognition> {
                let cognizers = Self::cognizers_of(&self.path)?;
                let calibration = Calibration::fit(&cognizers);
                Ok(recognize_whole(
                    &pixels.image()?,
                    &cognizers,
                    &config.recognition,
                    calibration.as_ref(),
                )?)
            })?;
            return json::to_py(py, &found);
        }
        let found = py.detach(|| -> Result<Vec<DetectionReport>> {
            let cognizers = Self::cognizers_of(&self.path)?;
            let img = pixels.image()?;
            let dets = detect(&img, &cognizers, &config.sampling, &config.recognition)?;
            Ok(dets.iter().map(DetectionReport::from).collect())
        })?;
        json::to_py(py, &found)
    }

    /// Forgets an entity with all its sessions, or with `session` only that session (the undo
    /// of a bad learn), as `cogstereo kb forget`; returns the dict of its `--json`.
    #[pyo3(signature = (label = None, session = None))]
    fn forget<'py>(&self, py: Python<'py>, label: Option<&str>, session: Option<i64>) -> PyResult<Bound<'py, PyAny>> {
        let done = py.detach(|| -> Result<serde_json::Value> {
            let mut kb = Store::open(&self.path)?;
            Ok(match (label, session) {
                (_, Some(id)) => {
                    let gone = kb.forget_session(SessionId(id))?;
                    serde_json::json!({ "forgot": "session", "session": gone.id, "label": gone.label, "entity_removed": gone.entity_removed })
                }
                (Some(label), None) => {
                    let sessions = kb.forget(label)?;
                    serde_json::json!({ "forgot": "entity", "label": label, "sessions": sessions })
                }
                (None, None) => return Err(BindError::argument("forget", "give a label or session=ID")),
            })
        })?;
        json::to_py(py, &done)
    }

    /// Renames an entity, as `cogstereo kb rename`.
    fn rename(&self, py: Python<'_>, old: &str, new: &str) -> PyResult<()> {
        py.detach(|| -> Result<()> { Ok(Store::open(&self.path)?.rename(old, new)?) })?;
        Ok(())
    }

    /// Writes the whole knowledge base as a versioned JSON document, as `cogstereo kb export`
    /// (an existing file is refused unless `force`).
    #[pyo3(signature = (path, force = false))]
    fn export(&self, py: Python<'_>, path: PathBuf, force: bool) -> PyResult<()> {
        let existing = if force {
            ExistingFile::Replace
        } else {
            ExistingFile::Refuse
        };
        py.detach(|| -> Result<()> { Ok(Store::open_read_only(&self.path)?.export_to_file(&path, existing)?) })?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!("KnowledgeBase({:?})", self.path.display().to_string())
    }
}

impl KnowledgeBase {
    /// The cognizers of the file at `path`, ready to recognise (opened read-only).
    pub fn cognizers_of(path: &std::path::Path) -> Result<Vec<Cognizer>> {
        Ok(Store::open_read_only(path)?.cognizers()?)
    }
}

/// One crop per image: none (whole images), one for all, or one each in order, as `learn
/// --crop` pairs them.
fn crops(rects: Option<Vec<Option<Bound<'_, PyAny>>>>, images: usize) -> Result<Vec<Option<Rect>>> {
    let given = match rects {
        None => return Ok(vec![None; images]),
        Some(r) => r,
    };
    let parsed = given
        .iter()
        .enumerate()
        .map(|(i, r)| r.as_ref().map(|r| array::rect(r, &format!("rects[{i}]"))).transpose())
        .collect::<Result<Vec<_>>>()?;
    match parsed[..] {
        [] => Ok(vec![None; images]),
        [one] => Ok(vec![one; images]),
        _ if parsed.len() == images => Ok(parsed),
        _ => Err(BindError::argument(
            "rects",
            format!(
                "{} given for {images} images: give one per image, one for all, or none",
                parsed.len()
            ),
        )),
    }
}
