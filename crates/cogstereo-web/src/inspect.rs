//! Inspect: why one detection was decided as it was. The heat map is the possibility of the
//! detection's label for windows of its size all over the image (Eq. 18-19, before the p_min
//! floor); the epipolar scan and the votes are the matcher's own numbers
//! ([`cogstereo::matching::explain`]).

use crate::dto::FrameDetection;
use crate::error::{Result, WebError};
use crate::state::App;
use cogstereo::cognition::Cognizer;
use cogstereo::features::extract_sample;
use cogstereo::matching::explain::EpipolarScan;
use cogstereo::matching::rig::RigMatcher;
use cogstereo::recognition::node_log_possibility;
use cogstereo::{ColorImage, Rect};
use rayon::prelude::*;
use serde::Serialize;
use utoipa::ToSchema;

/// Windows per box side between two heat-map samples: a step of a quarter box.
const HEAT_STEPS_PER_BOX: usize = 4;
/// The smallest step of the heat map, in pixels.
const MIN_HEAT_STEP: usize = 4;

/// The possibility of one label at windows of one size over the image.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct HeatMap {
    /// The window's size `[w, h]`: the detection's.
    #[schema(value_type = Vec<usize>)]
    pub window: [usize; 2],
    /// Pixels between two windows, across and down.
    pub step: usize,
    pub cols: usize,
    pub rows: usize,
    /// Row-major: the window at column c, row r has its top-left corner at `(c, r) * step`;
    /// its possibility from 0 to 1 before the p_min floor.
    pub values: Vec<f64>,
}

/// The epipolar scan of the detection's window (section 10), in the rectified pair.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ScanView {
    /// The window scanned, in the rectified left image.
    #[schema(value_type = Vec<usize>)]
    pub rect: [usize; 4],
    pub max_disparity: usize,
    /// The forward process's possibility (Eq. 21) at each disparity 0..=max_disparity.
    pub forward: Vec<f64>,
    /// The grey ZNCC at each disparity; `null` where the candidate leaves the image.
    pub zncc: Vec<Option<f64>>,
    /// How many of the window's pixels voted for each disparity.
    pub votes: Vec<usize>,
    /// The window's pixel count.
    pub pixels: usize,
}

impl From<EpipolarScan> for ScanView {
    fn from(s: EpipolarScan) -> Self {
        Self {
            rect: [s.rect.x, s.rect.y, s.rect.w, s.rect.h],
            max_disparity: s.max_disparity,
            forward: s.forward,
            zncc: s.zncc,
            votes: s.votes,
            pixels: s.pixels,
        }
    }
}

/// One number behind the decision, with what it means.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Number {
    pub name: String,
    pub value: String,
    pub meaning: String,
}

/// `GET /api/frames/{i}/inspect`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Inspection {
    pub frame: usize,
    pub detection: FrameDetection,
    pub heat: HeatMap,
    /// `null` when the window could not be matched.
    pub scan: Option<ScanView>,
    pub numbers: Vec<Number>,
}

fn number(name: &str, value: String, meaning: &str) -> Number {
    Number {
        name: name.into(),
        value,
        meaning: meaning.into(),
    }
}

/// The best node's exponent of Eq. 18 for the window: -|F - c|^2 / (2 sigma^2), and the node.
fn best_node(c: &Cognizer, img: &ColorImage, rect: Rect) -> Result<Option<(f64, usize)>> {
    let f = extract_sample(img, rect, &c.features)?;
    Ok(c.nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (node_log_possibility(n, &f), i))
        .max_by(|a, b| a.0.total_cmp(&b.0)))
}

fn heat_map(c: &Cognizer, img: &ColorImage, window: Rect) -> Result<HeatMap> {
    let step = (window.w.min(window.h) / HEAT_STEPS_PER_BOX).max(MIN_HEAT_STEP);
    let cols = (img.width().saturating_sub(window.w)) / step + 1;
    let rows = (img.height().saturating_sub(window.h)) / step + 1;
    let values = (0..rows * cols)
        .into_par_iter()
        .map(|k| {
            let rect = Rect::new((k % cols) * step, (k / cols) * step, window.w, window.h);
            Ok(best_node(c, img, rect)?.map_or(0.0, |(e, _)| e.exp()))
        })
        .collect::<Result<Vec<f64>>>()?;
    Ok(HeatMap {
        window: [window.w, window.h],
        step,
        cols,
        rows,
        values,
    })
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "none".into(), |v| format!("{v:.digits$}"))
}

/// Inspects detection `k` of frame `i`.
pub fn inspect(app: &App, i: usize, k: usize) -> Result<Inspection> {
    let result = app.process(i)?;
    let detection = result.detections.get(k).cloned().ok_or_else(|| {
        WebError::NotFound(format!(
            "frame {i} has {} detection(s), not {}",
            result.detections.len(),
            k + 1
        ))
    })?;
    let cognizers = app.cognizers()?;
    let cognizer = cognizers
        .iter()
        .find(|c| c.label == detection.label)
        .ok_or_else(|| WebError::NotFound(format!("'{}' is no longer in the knowledge base", detection.label)))?;
    let (left, right) = app.load(i)?;
    let [x, y, w, h] = detection.rect;
    let rect = Rect::new(x, y, w, h);
    let heat = heat_map(cognizer, &left, rect)?;
    let matcher = RigMatcher::new(&left, &right, app.frames.rig(), app.config.pipeline.matching)?;
    let scan = match matcher.match_window(rect, None) {
        Ok(m) => Some(ScanView::from(
            matcher.matcher().explain(m.rectified_rect.unwrap_or(rect), None)?,
        )),
        Err(_) => None,
    };
    let p_min = app.config.pipeline.recognition.p_min;
    let best = best_node(cognizer, &left, rect)?;
    let runner_up = cognizers
        .iter()
        .filter(|c| c.label != detection.label)
        .map(|c| {
            Ok((
                c.label.clone(),
                best_node(c, &left, rect)?.map_or(0.0, |(e, _)| e.exp()),
            ))
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let mut numbers = vec![
        number("label", detection.label.clone(), "the entity the box was recognised as"),
        number(
            "P",
            format!("{:.3}", detection.possibility),
            "how possible the label is for the box (Eq. 19): the best node's possibility, at least p_min",
        ),
        number(
            "p_min",
            format!("{p_min:.3}"),
            "below this the box would be 'not this entity'",
        ),
        number(
            "nodes",
            cognizer.nodes.len().to_string(),
            "the label's nodes: one per taught sample (default preset) or per session (paper)",
        ),
    ];
    if let Some((exponent, n)) = best {
        let node = &cognizer.nodes[n];
        numbers.push(number(
            "nearest node",
            format!(
                "#{n}: distance {:.3}, sigma {:.3}",
                (-2.0 * exponent).sqrt() * node.sigma,
                node.sigma
            ),
            "Eq. 18: p = exp(-|F - c|^2 / (2 sigma^2)) of the node closest to the box's features",
        ));
    }
    if let Some((label, p)) = runner_up {
        numbers.push(number(
            "next label",
            format!("{label}: {p:.3}"),
            "the most possible other label for the same box",
        ));
    }
    numbers.extend([
        number(
            "disparity",
            fmt(detection.disparity, 2),
            "pixels between the box in the left and in the right image",
        ),
        number(
            "match possibility",
            fmt(detection.match_possibility, 3),
            "how sure the match along the epipolar line is",
        ),
        number(
            "match accepted",
            format!(
                "{} (threshold {:.2})",
                detection.accepted, app.config.pipeline.matching.accept
            ),
            "a match below the threshold gives no trusted 3D point",
        ),
        number(
            "Z",
            match (detection.point, app.frames.rig()) {
                (Some(p), Some(rig)) => format!("{:.3} {}", p[2], crate::frames::unit_name(rig)),
                _ => fmt(None, 3),
            },
            "distance along the camera's axis, in the calibration's unit (none without calibration)",
        ),
    ]);
    Ok(Inspection {
        frame: i,
        detection,
        heat,
        scan,
        numbers,
    })
}
