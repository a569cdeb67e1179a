//! Every window's outcome under two matching methods, for finding which windows a step of the
//! matcher moves (`docs/EVALUATION.md`): `eval stereo` reports only the summaries.
//!
//! `stereo_windows DATASET MAX_DISPARITY METHOD_A METHOD_B`: one JSON line per window of the
//! protocol whose answer or possibility differs between the two methods (`rect`, `gt`, `edge`,
//! then each method's `disparity`, `possibility`, `accepted`), then a line with the counts.

use cogstereo_eval::dataset::{GroundTruthSource, StereoDataset};
use cogstereo_eval::metrics::CORRECT_PX;
use cogstereo_eval::stereo::{run_method, stereo_method, summarise, WindowOutcome};
use cogstereo_eval::windows::WindowProtocol;
use cogstereo_eval::NoProgress;
use serde_json::json;

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

fn outcome(o: &WindowOutcome, gt: f64) -> serde_json::Value {
    json!({
        "disparity": o.disparity,
        "possibility": o.possibility,
        "accepted": o.accepted,
        "correct": (o.disparity - gt).abs() <= CORRECT_PX,
    })
}

fn main() -> AnyResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dataset, max_d, a, b] = args.as_slice() else {
        return Err("usage: stereo_windows DATASET MAX_DISPARITY METHOD_A METHOD_B".into());
    };
    let ds = StereoDataset::open(dataset, &GroundTruthSource::MiddleburyPfm)?;
    let max_d = ds.max_disparity(Some(max_d.parse()?));
    let windows = WindowProtocol::default().windows(&ds.ground_truth, max_d);
    let run = |name: &str| -> AnyResult<Vec<WindowOutcome>> {
        Ok(run_method(
            &ds,
            &windows,
            (stereo_method(name)?.config)(),
            max_d,
            &NoProgress,
        )?)
    };
    let (oa, ob) = (run(a)?, run(b)?);
    let mut differ = 0;
    for (w, (x, y)) in windows.iter().zip(oa.iter().zip(&ob)) {
        if x.disparity == y.disparity && x.possibility == y.possibility {
            continue;
        }
        differ += 1;
        let r = w.rect;
        println!(
            "{}",
            json!({
                "rect": [r.x, r.y, r.w, r.h],
                "gt": w.gt,
                "edge": w.edge,
                a.as_str(): outcome(x, w.gt),
                b.as_str(): outcome(y, w.gt),
            })
        );
    }
    println!(
        "{}",
        json!({
            "windows": windows.len(),
            "differ": differ,
            a.as_str(): summarise(&ds, &windows, &oa),
            b.as_str(): summarise(&ds, &windows, &ob),
        })
    );
    Ok(())
}
