//! What stands behind one match, for a person to look at (the web UI's Inspect page): the
//! possibility of every candidate along the epipolar line and the histogram of the votes. These
//! are the numbers the matcher computes when it decides; reading them changes no result.

use super::{match_possibility, zncc, MatchMethod, StereoMatcher};
use crate::{Rect, Result};
use serde::{Deserialize, Serialize};

/// One window's scan along its epipolar line (section 10), disparity `d` at index `d`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpipolarScan {
    /// The left window (in the matched, rectified image).
    pub rect: Rect,
    /// Largest disparity scanned (the candidates keep the window inside the right image).
    pub max_disparity: usize,
    /// The forward process (steps 1-9): Eq. 21 on the cosine distance d = 1 - cos (note 1) of
    /// each candidate, with sigma0 as the matcher resolves it for this scan.
    pub forward: Vec<f64>,
    /// The grey ZNCC of each candidate, the curve voting consults where its votes are a
    /// minority; `None` where the candidate leaves the image.
    pub zncc: Vec<Option<f64>>,
    /// Voting: how many of the window's pixels voted for each integer disparity (after the
    /// left-right check and the fill); empty when no vote survived.
    pub votes: Vec<usize>,
    /// The window's pixel count: the votes are shares of it.
    pub pixels: usize,
}

impl StereoMatcher<'_> {
    /// The scan behind [`StereoMatcher::match_window`] of `rect`, over its full range.
    pub fn explain(&self, rect: Rect, session_sigma0: Option<f64>) -> Result<EpipolarScan> {
        rect.check_inside(self.left.img.width(), self.left.img.height())?;
        let max_d = self.max_disparity.min(rect.x);
        let tables = self.tables(MatchMethod::Forward, rect, max_d)?;
        let dists = self.forward_distances(rect, max_d, &tables)?;
        let sigma0 = self.sigma0(session_sigma0, &dists);
        let forward = dists.iter().map(|&d| match_possibility(d, sigma0).0).collect();
        let zncc = self
            .candidates_up_to(rect, max_d)
            .map(|(_, cand)| {
                Some(zncc::zncc(self.left.grey(), rect, self.right.grey(), cand)).filter(|z| z.is_finite())
            })
            .collect();
        let vote_max = max_d.min(rect.x + rect.w - 1);
        let mut votes = vec![0; vote_max + 1];
        let result = self.ballot(rect, vote_max);
        let pixels = result.as_ref().map_or(rect.w * rect.h, |v| v.total);
        for v in result.iter().flat_map(|v| v.votes.iter()) {
            // Votes are sub-pixel; the histogram bins them to the nearest disparity.
            if let Some(bin) = votes.get_mut(v.round().max(0.0) as usize) {
                *bin += 1;
            }
        }
        Ok(EpipolarScan {
            rect,
            max_disparity: max_d,
            forward,
            zncc,
            votes,
            pixels,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::matching::{MatchConfig, MatchMethod, StereoMatcher};
    use crate::synthetic::{generate, SceneConfig};

    #[test]
    fn the_scan_peaks_where_the_matcher_decides() {
        let scene = generate(&SceneConfig::default()).expect("scene");
        let config = MatchConfig {
            method: MatchMethod::Voting,
            ..MatchConfig::default()
        };
        let m = StereoMatcher::new(&scene.left, &scene.right, Some(&scene.rig), config).expect("matcher");
        let object = &scene.objects[0];
        let rect = object.rect_left;
        let scan = m.explain(rect, None).expect("scan");
        let decided = m.match_window(rect, None).expect("match");
        assert_eq!(scan.forward.len(), scan.max_disparity + 1);
        let (peak, _) = scan.votes.iter().enumerate().max_by_key(|(_, n)| **n).expect("votes");
        assert!(
            (peak as f64 - decided.disparity).abs() <= 1.0,
            "votes peak {peak}, decided {}",
            decided.disparity
        );
        assert!(
            (decided.disparity - object.disparity).abs() <= 1.0,
            "the truth is {}",
            object.disparity
        );
        assert!(scan.votes.iter().sum::<usize>() <= scan.pixels);
        assert!(scan.forward.iter().all(|p| (0.0..=1.0).contains(p)));
    }
}
