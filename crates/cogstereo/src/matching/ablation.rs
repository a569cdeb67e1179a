//! The steps of the default matcher that lost when measured (docs/EVALUATION.md), kept so that
//! `cogstereo eval` can show what each is worth. No preset switches one on.

/// A step of the default voting matcher switched back (or a variant that lost against it), named
/// after its `eval stereo` method or `eval rig` flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ablation {
    /// `voting-bare`: no left-right check and no row fill (the median of every vote).
    Bare,
    /// `voting-no-fill`: no row fill of the pixels whose vote failed the left-right check.
    NoFill,
    /// `voting-colour`: the three smoothed colours only (gradient weight 0).
    Colour,
    /// `voting-support-1px`: votes within 1 px, not 3, support a disparity.
    NarrowSupport,
    /// `voting-r2`: 5 x 5 sub-samples (radius 2, not 3).
    SmallSubSamples,
    /// `voting-r5`: 11 x 11 sub-samples (radius 5, not 3).
    LargeSubSamples,
    /// `eval rig --votes-only`: the votes alone, without the window's ZNCC evidence and margin.
    VotesOnly,
    /// `voting-no-context`: ambiguous windows are not looked at again over larger supports.
    NoContext,
    /// `voting-no-centre`: where the votes split over depths, their median stands rather than the
    /// cluster of the window's centre.
    NoCentre,
    /// `voting-voted-peak`: on split votes, the ZNCC peak the most votes support answers.
    VotedPeak,
    /// `voting-no-texture`: no texture term (contrast over the camera's noise floor).
    NoTexture,
    /// `voting-window-support`: the window's support alone, not also its centre's.
    WindowSupport,
    /// `voting-noise-votes`: at the noise floor the votes' median answers, not the window's peak.
    NoiseVotes,
    /// `voting-rival`: half the share of the votes' second peak counts against the support.
    Rival,
    /// `voting-plain-margin`: the ZNCC margin on the plain curve, not along the rows.
    PlainMargin,
    /// `voting-weak-margin`: a margin also on windows whose ZNCC curve is weak at its top.
    WeakMargin,
    /// `voting-noise-support`: at the noise floor the answer is supported by the votes alone, not
    /// also by the curve's localisation.
    NoiseSupport,
    /// `voting-no-period`: a window whose own pattern repeats within the range is answered and
    /// scored as any other (no period term, no following along the row).
    NoPeriod,
}

/// A set of [`Ablation`]s: empty in both presets, and not read from configuration files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Ablations(u32);

impl Ablations {
    /// No ablation: the matcher as the presets run it.
    pub const NONE: Self = Self(0);

    /// This set with `ablation` added.
    #[must_use]
    pub const fn with(self, ablation: Ablation) -> Self {
        Self(self.0 | 1 << ablation as u32)
    }

    /// Whether `ablation` is in the set.
    pub const fn has(self, ablation: Ablation) -> bool {
        self.0 & 1 << ablation as u32 != 0
    }

    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl FromIterator<Ablation> for Ablations {
    fn from_iter<I: IntoIterator<Item = Ablation>>(iter: I) -> Self {
        iter.into_iter().fold(Self::NONE, Self::with)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_holds_what_was_added() {
        let set: Ablations = [Ablation::Bare, Ablation::NoiseSupport].into_iter().collect();
        assert!(set.has(Ablation::Bare) && set.has(Ablation::NoiseSupport));
        assert!(!set.has(Ablation::NoFill) && !set.is_empty());
        assert!(Ablations::default().is_empty());
    }
}
