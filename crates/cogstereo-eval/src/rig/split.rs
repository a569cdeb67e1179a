//! The corner protocol's splits: a board's border corners and its interior, per window size,
//! each with the same tally as a whole path.

use super::{RigOutcome, RigPath, RigSummary, DEPTH_TOLERANCE};
use serde::{Deserialize, Serialize};

/// Where an inner corner sits on the board's corner grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoardSplit {
    /// The outer ring of the grid: the window reaches past the board's last full square, where
    /// the background breaks the pattern.
    Border,
    /// Every other corner: the window sees the repeating squares.
    Interior,
}

impl BoardSplit {
    /// The split of corner `index` of a `cols` x `rows` grid in OpenCV's order (row by row,
    /// `cols` corners a row).
    pub fn of(index: usize, cols: usize, rows: usize) -> Self {
        let (c, r) = (index % cols.max(1), index / cols.max(1));
        if c == 0 || r == 0 || c + 1 >= cols || r + 1 >= rows {
            Self::Border
        } else {
            Self::Interior
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Border => "border",
            Self::Interior => "interior",
        }
    }
}

/// The counts of a set of outcomes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tally {
    pub windows: usize,
    /// Windows whose Z is within [`DEPTH_TOLERANCE`] of the truth, in %.
    pub within: f64,
    /// The same against the board plane, where every window has one.
    pub within_plane: Option<f64>,
    /// Windows with a wrong (or no) Z that were accepted.
    pub wrong_accepted: usize,
    /// Windows accepted, in %.
    pub accepted: f64,
    /// Right windows that were accepted, in % of the right ones.
    pub right_accepted: f64,
    /// Median |Z - Z_true| / Z_true, in %.
    pub median_error: f64,
}

impl Tally {
    pub fn of<'a>(outcomes: impl IntoIterator<Item = &'a RigOutcome>) -> Self {
        let outcomes: Vec<&RigOutcome> = outcomes.into_iter().collect();
        let n = outcomes.len().max(1) as f64;
        let count = |f: &dyn Fn(&RigOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
        let right = count(&|o| o.right);
        let mut errors: Vec<f64> = outcomes
            .iter()
            .map(|o| o.z.map_or(f64::INFINITY, |z| (z - o.truth_z).abs() / o.truth_z))
            .collect();
        errors.sort_by(f64::total_cmp);
        Self {
            windows: outcomes.len(),
            within: 100.0 * right as f64 / n,
            within_plane: outcomes
                .iter()
                .map(|o| o.right_on_plane)
                .collect::<Option<Vec<bool>>>()
                .map(|r| 100.0 * r.iter().filter(|&&x| x).count() as f64 / n),
            wrong_accepted: count(&|o| !o.right && o.accepted),
            accepted: 100.0 * count(&|o| o.accepted) as f64 / n,
            right_accepted: 100.0 * count(&|o| o.right && o.accepted) as f64 / right.max(1) as f64,
            median_error: errors.get(errors.len() / 2).map_or(f64::NAN, |e| 100.0 * e),
        }
    }
}

/// One split of one window size on one path.
#[derive(Debug, Clone, Serialize)]
pub struct SplitRow {
    /// The window side in pixels.
    pub size: usize,
    pub split: BoardSplit,
    #[serde(flatten)]
    pub tally: Tally,
    /// The windows that are wrong (or have no Z) and were accepted.
    pub wrong_accepted_windows: Vec<RigOutcome>,
}

/// The rows of the outcomes that sit on a corner, by size then split (border first).
pub fn rows(outcomes: &[RigOutcome]) -> Vec<SplitRow> {
    let mut keys: Vec<(usize, BoardSplit)> = outcomes.iter().filter_map(|o| Some((o.rect.w, o.split?))).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|(size, split)| {
            let group: Vec<&RigOutcome> = outcomes
                .iter()
                .filter(|o| o.rect.w == size && o.split == Some(split))
                .collect();
            SplitRow {
                size,
                split,
                tally: Tally::of(group.iter().copied()),
                wrong_accepted_windows: group.into_iter().filter(|o| o.accepted && !o.right).cloned().collect(),
            }
        })
        .collect()
}

fn path_name(path: RigPath) -> &'static str {
    match path {
        RigPath::Raw => "raw pair",
        RigPath::Rectified => "rectify, then match",
    }
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.decimals$}"))
}

/// The markdown table of the splits of some summaries, then one line per window that is wrong
/// and accepted, with its cost curve.
pub fn table(dataset: &str, summaries: &[RigSummary]) -> String {
    let mut out = format!(
        "| dataset | path | size | split | windows | Z within {:.0} % | accepted % | right and accepted % | wrong but accepted |\n|---|---|---:|---|---:|---:|---:|---:|---:|\n",
        100.0 * DEPTH_TOLERANCE
    );
    for s in summaries {
        for r in &s.splits {
            out.push_str(&format!(
                "| {dataset} | {} | {} | {} | {} | {:.1} % | {:.1} | {:.1} | {} |\n",
                path_name(s.path),
                r.size,
                r.split.name(),
                r.tally.windows,
                r.tally.within,
                r.tally.accepted,
                r.tally.right_accepted,
                r.tally.wrong_accepted
            ));
        }
    }
    let wrong: Vec<(RigPath, &RigOutcome)> = summaries
        .iter()
        .flat_map(|s| {
            s.splits
                .iter()
                .flat_map(move |r| r.wrong_accepted_windows.iter().map(move |o| (s.path, o)))
        })
        .collect();
    if wrong.is_empty() {
        return out;
    }
    out.push_str(
        "\nWrong but accepted (disparities in rectified px; the curve is the window's ZNCC along the rows):\n\n\
         | path | size | pair | corner | split | Z | true Z | d | true d | possibility | margin | period (px) | off by (periods) | ZNCC at d / at true d | peaks within 0.05 of the best | best d at 2x / 4x support |\n\
         |---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for (path, o) in wrong {
        let c = o.curve.as_ref();
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.3} | {} | {} | {:.2} | {} | {} | {} | {} | {} | {} |\n",
            path_name(path),
            o.rect.w,
            o.pair,
            o.corner.map_or("-".into(), |c| c.to_string()),
            o.split.map_or("-", BoardSplit::name),
            opt(o.z, 3),
            o.truth_z,
            opt(o.disparity, 1),
            opt(c.map(|c| c.truth_disparity), 1),
            o.possibility,
            opt(o.margin, 3),
            opt(c.and_then(|c| c.period), 1),
            opt(c.and_then(|c| c.periods_off), 2),
            c.map_or("-".into(), |c| format!("{:.3} / {:.3}", c.at_answer, c.at_truth)),
            c.map_or("-".into(), |c| c.equal_peaks.to_string()),
            c.map_or("-".into(), |c| c
                .wider
                .iter()
                .map(|w| format!("{} ({:.3})", w.best.disparity, w.best.zncc))
                .collect::<Vec<_>>()
                .join(" / ")),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use cogstereo::Rect;

    #[test]
    fn the_border_is_the_outer_ring_of_the_grid() {
        // 9 x 6: 2 * 9 + 2 * 4 = 26 border corners, 7 x 4 = 28 interior.
        let splits: Vec<BoardSplit> = (0..54).map(|i| BoardSplit::of(i, 9, 6)).collect();
        assert_eq!(splits.iter().filter(|s| **s == BoardSplit::Border).count(), 26);
        for i in [0, 8, 9, 17, 45, 53, 4, 49, 18, 26] {
            assert_eq!(splits[i], BoardSplit::Border, "corner {i}");
        }
        for i in [10, 16, 12, 30, 33, 43] {
            assert_eq!(splits[i], BoardSplit::Interior, "corner {i}");
        }
        // 7 x 6: 5 x 4 = 20 interior of 42.
        assert_eq!(
            (0..42)
                .filter(|&i| BoardSplit::of(i, 7, 6) == BoardSplit::Interior)
                .count(),
            20
        );
    }

    fn outcome(size: usize, split: BoardSplit, z: Option<f64>, accepted: bool) -> RigOutcome {
        RigOutcome {
            pair: 0,
            rect: Rect::new(0, 0, size, size),
            rectified_rect: None,
            truth_z: 1.0,
            plane_truth_z: None,
            z,
            accepted,
            possibility: 0.5,
            disparity: None,
            margin: None,
            right: z.is_some_and(|z: f64| (z - 1.0).abs() <= DEPTH_TOLERANCE),
            right_on_plane: None,
            corner: Some(0),
            split: Some(split),
            curve: None,
        }
    }

    #[test]
    fn rows_tally_each_size_and_split_apart() {
        use BoardSplit::{Border, Interior};
        let outcomes = vec![
            outcome(48, Interior, Some(1.01), true),
            outcome(32, Border, Some(1.0), false),
            outcome(48, Interior, Some(12.0), true),
            outcome(48, Border, Some(1.0), true),
            outcome(48, Interior, None, false),
            outcome(48, Interior, Some(0.5), false),
        ];
        let rows = rows(&outcomes);
        let keys: Vec<(usize, BoardSplit)> = rows.iter().map(|r| (r.size, r.split)).collect();
        assert_eq!(keys, vec![(32, Border), (48, Border), (48, Interior)]);
        let inner = &rows[2];
        assert_eq!(inner.tally.windows, 4);
        assert_eq!(inner.tally.within, 25.0);
        assert_eq!(inner.tally.accepted, 50.0);
        assert_eq!(inner.tally.wrong_accepted, 1);
        assert_eq!(inner.tally.right_accepted, 100.0);
        assert_eq!(inner.wrong_accepted_windows.len(), 1);
        assert_eq!(inner.wrong_accepted_windows[0].z, Some(12.0));
        assert_eq!(rows[0].tally.accepted, 0.0);
        assert_eq!(rows[1].tally.within, 100.0);
        // Windows off the corner grid are in no split.
        let mut centre = outcome(32, Border, Some(1.0), true);
        centre.split = None;
        assert!(super::rows(&[centre]).is_empty());
    }
}
