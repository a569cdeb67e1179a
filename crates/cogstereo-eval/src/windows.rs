//! The query-window protocol: fixed, deterministic and documented.
//!
//! 1. Candidates: the paper's top-down grids for k = 1..=[`PROTOCOL_MAX_K`], every ordered
//!    factorisation ([`cogstereo::sampling::top_down`]), skipping cells wider than a third of the
//!    image (they leave little room to slide along the row); then [`RANDOM_WINDOWS`] random
//!    windows with width and height drawn uniformly from [`RANDOM_SIDE_MIN`]..=[`RANDOM_SIDE_MAX`]
//!    px and a uniform position, from a ChaCha8 generator seeded with [`WINDOW_SEED`].
//! 2. A candidate is kept when at least [`MIN_VALID_SHARE`] of its pixels have ground truth and
//!    its true match lies inside the right image: median ground truth <= x (the window at x - d
//!    starts inside) and <= the maximum disparity scanned.
//! 3. Its ground-truth disparity is the median of its valid pixels; it is an "edge" window (a
//!    partial view) when the 90th and 10th percentiles of its ground truth are more than
//!    [`EDGE_SPREAD_PX`] apart.
//!
//! The list is saved and read as JSON, `[{"rect": [x, y, w, h], "gt": d, "edge": bool}]`, so that
//! other tools (`bench/compare_opencv.py`) run on exactly the same windows.

use crate::dataset::DisparityMap;
use crate::error::read_existing;
use crate::metrics::quantile_sorted;
use crate::{EvalError, Result};
use cogstereo::sampling::{top_down, SamplingConfig};
use cogstereo::Rect;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Depth of the top-down grids (the paper's buoy is found at k = 28).
pub const PROTOCOL_MAX_K: usize = 28;
/// Cells wider than `image width / MAX_WIDTH_DIVISOR` are skipped.
pub const MAX_WIDTH_DIVISOR: usize = 3;
/// Number of random windows added to the grids.
pub const RANDOM_WINDOWS: usize = 300;
/// Smallest side of a random window (px).
pub const RANDOM_SIDE_MIN: usize = 24;
/// Largest side of a random window (px).
pub const RANDOM_SIDE_MAX: usize = 128;
/// Seed of the random windows.
pub const WINDOW_SEED: u64 = 2023;
/// Share of a window's pixels that must have ground truth.
pub const MIN_VALID_SHARE: f64 = 0.7;
/// p90 - p10 of a window's ground truth above this (px) makes it an edge window.
pub const EDGE_SPREAD_PX: f64 = 8.0;
/// The percentiles whose spread defines an edge window.
const EDGE_QUANTILES: [f64; 2] = [0.1, 0.9];

/// The protocol's parameters; [`Default`] is the fixed protocol above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowProtocol {
    pub max_k: usize,
    pub max_width_divisor: usize,
    pub random_windows: usize,
    pub random_side_min: usize,
    pub random_side_max: usize,
    pub seed: u64,
    pub min_valid_share: f64,
    pub edge_spread_px: f64,
}

impl Default for WindowProtocol {
    fn default() -> Self {
        Self {
            max_k: PROTOCOL_MAX_K,
            max_width_divisor: MAX_WIDTH_DIVISOR,
            random_windows: RANDOM_WINDOWS,
            random_side_min: RANDOM_SIDE_MIN,
            random_side_max: RANDOM_SIDE_MAX,
            seed: WINDOW_SEED,
            min_valid_share: MIN_VALID_SHARE,
            edge_spread_px: EDGE_SPREAD_PX,
        }
    }
}

/// One query window with its ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// The left window, `[x, y, w, h]` in JSON.
    pub rect: Rect,
    /// Median of its valid ground-truth disparities (px).
    pub gt: f64,
    /// Whether its ground truth spreads over more than [`EDGE_SPREAD_PX`] (a partial view).
    pub edge: bool,
}

impl WindowProtocol {
    /// Step 1: the candidate rectangles over a `width` x `height` image, grids first.
    pub fn candidates(&self, width: usize, height: usize) -> Vec<Rect> {
        let max_w = width / self.max_width_divisor.max(1);
        let mut out: Vec<Rect> = top_down(
            width,
            height,
            &SamplingConfig {
                max_k: self.max_k,
                ..SamplingConfig::default()
            },
        )
        .into_iter()
        .map(|s| s.rect)
        .filter(|r| r.w <= max_w)
        .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let side = |rng: &mut ChaCha8Rng, limit: usize| -> Option<usize> {
            let hi = self.random_side_max.min(limit);
            (hi >= self.random_side_min && hi > 0).then(|| rng.random_range(self.random_side_min.max(1)..=hi))
        };
        for _ in 0..self.random_windows {
            let (Some(w), Some(h)) = (side(&mut rng, width), side(&mut rng, height)) else {
                break;
            };
            let x = rng.random_range(0..=width - w);
            let y = rng.random_range(0..=height - h);
            out.push(Rect::new(x, y, w, h));
        }
        out
    }

    /// Steps 2-3 for one rectangle: the window, or `None` when a filter drops it.
    pub fn window(&self, gt: &DisparityMap, rect: Rect, max_disparity: usize) -> Option<Window> {
        if !rect.fits(gt.width(), gt.height()) {
            return None;
        }
        let mut valid = gt.valid_in(rect);
        if (valid.len() as f64) < self.min_valid_share * rect.area() as f64 {
            return None;
        }
        valid.sort_by(f64::total_cmp);
        let median = quantile_sorted(&valid, 0.5)?;
        if median > rect.x as f64 || median > max_disparity as f64 {
            return None;
        }
        let [lo, hi] = EDGE_QUANTILES.map(|q| quantile_sorted(&valid, q));
        let edge = hi? - lo? > self.edge_spread_px;
        Some(Window { rect, gt: median, edge })
    }

    /// The protocol's window list for a ground truth and a disparity range.
    pub fn windows(&self, gt: &DisparityMap, max_disparity: usize) -> Vec<Window> {
        self.candidates(gt.width(), gt.height())
            .into_iter()
            .filter_map(|r| self.window(gt, r, max_disparity))
            .collect()
    }
}

/// A deterministic subset of `limit` windows spread evenly over the list (grid and random
/// windows alike); the whole list when `limit` is at least its length.
pub fn limit_windows(windows: &[Window], limit: usize) -> Vec<Window> {
    let n = windows.len();
    if limit >= n {
        return windows.to_vec();
    }
    (0..limit).map(|i| windows[i * n / limit]).collect()
}

/// Writes the window list as JSON.
pub fn save_windows(path: impl AsRef<Path>, windows: &[Window]) -> Result<()> {
    let path = path.as_ref();
    let text = serde_json::to_string_pretty(windows).map_err(|e| EvalError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    std::fs::write(path, text + "\n").map_err(|e| EvalError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Reads a window list written by [`save_windows`] (or by another tool), checking every window
/// against the image size.
pub fn load_windows(path: impl AsRef<Path>, width: usize, height: usize) -> Result<Vec<Window>> {
    let path = path.as_ref();
    let text = read_existing(path, "window list", std::fs::read_to_string)?;
    let windows: Vec<Window> = serde_json::from_str(&text).map_err(|e| EvalError::Windows {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    for (i, w) in windows.iter().enumerate() {
        if !w.rect.fits(width, height) || !w.gt.is_finite() {
            return Err(EvalError::Windows {
                path: path.to_path_buf(),
                reason: format!(
                    "window {i} {} (gt {}) does not fit the {width}x{height} image",
                    w.rect, w.gt
                ),
            });
        }
    }
    Ok(windows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 60 x 20: disparity 5 on the left half, 30 on the right half; column 0..4 unknown.
    fn two_planes() -> DisparityMap {
        let (w, h) = (60, 20);
        let data = (0..w * h)
            .map(|i| match i % w {
                x if x < 4 => f32::INFINITY,
                x if x < 30 => 5.0,
                _ => 30.0,
            })
            .collect();
        DisparityMap::new(w, h, data).unwrap()
    }

    #[test]
    fn filters_keep_valid_reachable_windows() {
        let gt = two_planes();
        let p = WindowProtocol::default();
        // Inside the left plane: gt 5, not an edge.
        assert_eq!(
            p.window(&gt, Rect::new(6, 0, 10, 10), 64),
            Some(Window {
                rect: Rect::new(6, 0, 10, 10),
                gt: 5.0,
                edge: false
            })
        );
        // Over the unknown columns: 4 of 8 columns valid < 70%.
        assert_eq!(p.window(&gt, Rect::new(0, 0, 8, 10), 64), None);
        // gt 5 but x = 4 < 5: the true match would start outside the right image.
        assert_eq!(p.window(&gt, Rect::new(4, 0, 6, 6), 64), None);
        // gt 30 beyond a maximum disparity of 20.
        assert_eq!(p.window(&gt, Rect::new(35, 0, 10, 10), 20), None);
        // Across the step: p90 - p10 = 25 > 8, an edge; median of 10 x 5 and 10 x 30 = 17.5.
        let w = p.window(&gt, Rect::new(20, 0, 20, 10), 64).unwrap();
        assert!(w.edge);
        assert_eq!(w.gt, 17.5);
    }

    #[test]
    fn candidates_are_deterministic_and_skip_wide_cells() {
        let p = WindowProtocol::default();
        let a = p.candidates(741, 500);
        assert_eq!(a, p.candidates(741, 500));
        assert!(a.iter().all(|r| r.fits(741, 500)));
        let random = &a[a.len() - RANDOM_WINDOWS..];
        assert!(random.iter().all(|r| (RANDOM_SIDE_MIN..=RANDOM_SIDE_MAX).contains(&r.w)
            && (RANDOM_SIDE_MIN..=RANDOM_SIDE_MAX).contains(&r.h)));
        let grid = &a[..a.len() - RANDOM_WINDOWS];
        assert!(grid.iter().all(|r| r.w <= 741 / 3));
        // k = 3 as 1 x 3 has cells of 247 px (kept); k = 2 as 1 x 2 (370 px) is not.
        assert!(grid.contains(&Rect::new(0, 0, 247, 500)));
        assert!(!grid.contains(&Rect::new(0, 0, 370, 500)));
        // Tiny images get no random windows rather than a panic.
        assert!(p.candidates(10, 10).iter().all(|r| r.fits(10, 10)));
    }

    #[test]
    fn limit_is_an_even_deterministic_subset() {
        let ws: Vec<Window> = (0..10)
            .map(|i| Window {
                rect: Rect::new(i, 0, 1, 1),
                gt: 0.0,
                edge: false,
            })
            .collect();
        let sub = limit_windows(&ws, 3);
        assert_eq!(sub.iter().map(|w| w.rect.x).collect::<Vec<_>>(), vec![0, 3, 6]);
        assert_eq!(limit_windows(&ws, 50).len(), 10);
    }

    #[test]
    fn json_round_trip_in_the_documented_form() {
        let ws = vec![Window {
            rect: Rect::new(1, 2, 3, 4),
            gt: 5.5,
            edge: true,
        }];
        let text = serde_json::to_string(&ws).unwrap();
        assert_eq!(text, r#"[{"rect":[1,2,3,4],"gt":5.5,"edge":true}]"#);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.json");
        save_windows(&path, &ws).unwrap();
        assert_eq!(load_windows(&path, 10, 10).unwrap(), ws);
        let err = load_windows(&path, 3, 3).unwrap_err().to_string();
        assert!(err.contains("w.json") && err.contains("window 0"), "{err}");
        std::fs::write(&path, "[{\"rect\": [1, 2]}]").unwrap();
        assert!(matches!(load_windows(&path, 10, 10), Err(EvalError::Windows { .. })));
    }
}
