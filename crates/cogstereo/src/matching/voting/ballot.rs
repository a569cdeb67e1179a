//! What the votes of one window say: their median, and the share of votes near a disparity,
//! counted one way for every use (the window's support, its centre's, a rival's).

use crate::Rect;
use std::ops::Range;

/// The window's centre, whose votes carry the 3D point's ray: the middle 1 / this of the window's
/// width and of its height.
const CENTRE_DIVISOR: usize = 4;
/// Votes survive the left-right check in fewer than this share of the window's pixels: they are
/// a minority view of the window (uniform patches, repeated edges), and the window's own curve
/// and centre have a say.
const MINORITY: f64 = 0.75;

/// The votes of one window.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ballot {
    /// Median of the votes (sub-pixel).
    pub median: f64,
    /// Share of the window's pixels whose vote survived the left-right check.
    pub survived: f64,
    /// Every vote counted (surviving or filled), sorted.
    pub votes: Vec<f64>,
    /// The votes of the window's [`centre`], sorted.
    pub centre: Vec<f64>,
    /// The window's pixel count: a share of votes is a count over it.
    pub total: usize,
    /// The pixel count of the window's centre.
    pub centre_total: usize,
}

/// The votes of `sorted` within `support_px` of `d`, as a range of it.
fn near(sorted: &[f64], d: f64, support_px: f64) -> Range<usize> {
    let lo = sorted.partition_point(|v| *v < d - support_px);
    let hi = sorted.partition_point(|v| *v <= d + support_px);
    lo..hi
}

/// `count` over `of`, 0 when `of` is 0.
fn share(count: usize, of: usize) -> f64 {
    count as f64 / of.max(1) as f64
}

impl Ballot {
    /// Whether the votes are a minority view of the window (see [`MINORITY`]).
    pub fn is_minority(&self) -> bool {
        self.survived < MINORITY
    }

    /// The window's votes within `support_px` of `d`, as a range of [`Self::votes`].
    pub fn near(&self, d: f64, support_px: f64) -> Range<usize> {
        near(&self.votes, d, support_px)
    }

    /// The support of `d`: the share of the window's pixels voting within `support_px` of it.
    pub fn support(&self, d: f64, support_px: f64) -> f64 {
        share(self.near(d, support_px).len(), self.total)
    }

    /// The share of the window centre's pixels voting within `support_px` of `d`. The 3D point
    /// lies on the centre's ray, so an answer the centre does not vote for (a textureless centre,
    /// or another surface's) is not that point's depth, however many other pixels support it.
    pub fn centre_support(&self, d: f64, support_px: f64) -> f64 {
        share(near(&self.centre, d, support_px).len(), self.centre_total)
    }

    /// The share of the centre's *votes* within `support_px` of `d`: how much the centre agrees
    /// on `d` among the depths it votes for; 0 without any.
    pub fn centre_agreement(&self, d: f64, support_px: f64) -> f64 {
        share(near(&self.centre, d, support_px).len(), self.centre.len())
    }

    /// The share of the window's pixels voting for the best rival of `d`: the most votes within
    /// `support_px` of any vote farther than twice `support_px` from `d` (so that the rival's
    /// votes and `d`'s support are disjoint); 0 without such a vote. Random votes (a window of
    /// sensor noise) spread over many peaks of similar height, a textured window's pile on one.
    pub fn rival_share(&self, d: f64, support_px: f64) -> f64 {
        // The votes are sorted: the bounds of each vote's neighbourhood only move right, so two
        // cursors give every count `near` would, in one pass.
        let votes = &self.votes;
        let (mut lo, mut hi, mut best) = (0, 0, 0);
        for &x in votes.iter().filter(|x| (**x - d).abs() > 2.0 * support_px) {
            while lo < votes.len() && votes[lo] < x - support_px {
                lo += 1;
            }
            while hi < votes.len() && votes[hi] <= x + support_px {
                hi += 1;
            }
            best = best.max(hi - lo);
        }
        share(best, self.total)
    }
}

/// The centre of a window: its middle 1 / [`CENTRE_DIVISOR`] in each direction (at least one
/// pixel), around its centre pixel.
pub(crate) fn centre(rect: Rect) -> Rect {
    let (w, h) = ((rect.w / CENTRE_DIVISOR).max(1), (rect.h / CENTRE_DIVISOR).max(1));
    Rect::new(
        rect.x + rect.w.saturating_sub(w) / 2,
        rect.y + rect.h.saturating_sub(h) / 2,
        w.min(rect.w),
        h.min(rect.h),
    )
}

/// The ballot of a window's votes; `centre` are the votes of its centre, sorted, `survived` the
/// count of votes that passed the left-right check, `[total, centre_total]` the two pixel counts.
/// `None` without any vote.
pub(crate) fn summarise(
    mut votes: Vec<f64>,
    centre: Vec<f64>,
    survived: usize,
    [total, centre_total]: [usize; 2],
) -> Option<Ballot> {
    if votes.is_empty() {
        return None;
    }
    // Votes equal in this order are the same bits: an unstable sort gives the same list.
    votes.sort_unstable_by(f64::total_cmp);
    Some(Ballot {
        median: votes[votes.len() / 2],
        survived: survived as f64 / total as f64,
        votes,
        centre,
        total,
        centre_total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The one-pass rival share counts as the neighbourhood of each vote does.
        #[test]
        fn the_rival_share_is_the_largest_neighbourhood_of_a_far_vote(
            mut votes in proptest::collection::vec((0u32..400).prop_map(|v| f64::from(v) / 8.0), 0..200),
            d in 0.0f64..50.0, support in 0.5f64..4.0,
        ) {
            votes.sort_by(f64::total_cmp);
            let ballot = Ballot { median: 0.0, survived: 1.0, votes, centre: Vec::new(), total: 300, centre_total: 1 };
            let plain = ballot
                .votes
                .iter()
                .filter(|x| (**x - d).abs() > 2.0 * support)
                .map(|x| ballot.near(*x, support).len())
                .max()
                .unwrap_or(0);
            prop_assert_eq!(ballot.rival_share(d, support).to_bits(), share(plain, 300).to_bits());
        }
    }

    #[test]
    fn the_centre_is_the_middle_quarter_around_the_centre_pixel() {
        assert_eq!(centre(Rect::new(10, 20, 48, 48)), Rect::new(28, 38, 12, 12));
        assert_eq!(centre(Rect::new(0, 0, 29, 500)), Rect::new(11, 187, 7, 125));
        assert_eq!(centre(Rect::new(5, 5, 3, 1)), Rect::new(6, 5, 1, 1));
    }

    #[test]
    fn every_share_counts_the_votes_near_a_disparity_over_its_own_pixels() {
        let ballot = Ballot {
            median: 10.0,
            survived: 0.5,
            votes: vec![1.0, 2.0, 9.0, 10.0, 10.5, 13.0, 14.0],
            centre: vec![10.0, 20.0],
            total: 10,
            centre_total: 4,
        };
        assert_eq!(ballot.support(10.0, 3.0), 0.4);
        assert_eq!(ballot.centre_support(10.0, 3.0), 0.25);
        assert_eq!(ballot.centre_agreement(10.0, 3.0), 0.5);
        // The best rival farther than 6 px: 1 and 2 (the votes near 2.0: 1.0 and 2.0).
        assert_eq!(ballot.rival_share(10.0, 3.0), 0.2);
        assert!(ballot.is_minority());
        assert!(!Ballot {
            survived: 0.75,
            ..ballot
        }
        .is_minority());
    }
}
