//! The possibility of a voting match (stage 5), built from named terms in one place.

use crate::recognition::Possibility;

/// The texture terms of a possibility ([`crate::matching::texture`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TextureTerms {
    /// The weight of the rival's votes against the support (0 by default).
    pub rival_weight: f64,
    /// The share of the window's pixels voting for the answer's best rival
    /// ([`super::Ballot::rival_share`]).
    pub rival_share: f64,
    /// The contrast's factor: below 1 where the window's texture nears the noise floor.
    pub factor: f64,
}

/// What stands behind a voting match's answer: the terms of its possibility, each measured once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Evidence {
    /// The share of the window's pixels voting within `support_px` of the answer.
    pub support: f64,
    /// Where the votes are a minority, the share of the centre's pixels voting for the answer:
    /// the 3D point lies on the centre's ray, so the support is at most this.
    pub centre_support: Option<f64>,
    /// Where the window's curve answered alone, how well it pins its answer down: the support
    /// is at least this.
    pub localisation: Option<f64>,
    /// The texture terms; `None` without the texture term.
    pub texture: Option<TextureTerms>,
    /// The margin's term: 1, or less where the answer has a close rival a pattern period away.
    pub margin_scale: f64,
    /// The period's term: where the window's own pattern repeats within the range, the share of
    /// a clear margin its answer has over the best peak a period away (0 where it has none); 1
    /// elsewhere. A periodic window is ambiguous by construction: only this margin, not the
    /// votes, can make its possibility high.
    pub period_scale: f64,
    /// The answer lies at a range cut short by the left border: the match may lie outside the
    /// right image.
    pub border_cut: bool,
}

impl Evidence {
    /// The possibility: the support, bounded by the centre's and raised to the curve's
    /// localisation, less the rival's weighted share, times the texture's factor, the margin's
    /// term and the period's; 0 at a border cut.
    pub fn possibility(&self) -> Possibility {
        let support = self.centre_support.map_or(self.support, |c| self.support.min(c));
        let support = self.localisation.map_or(support, |l| support.max(l));
        let evidence = match self.texture {
            Some(t) => (support - t.rival_weight * t.rival_share).clamp(0.0, 1.0) * t.factor,
            None => support,
        };
        Possibility(if self.border_cut {
            0.0
        } else {
            self.margin_scale * self.period_scale * evidence
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(support: f64) -> Evidence {
        Evidence {
            support,
            centre_support: None,
            localisation: None,
            texture: None,
            margin_scale: 1.0,
            period_scale: 1.0,
            border_cut: false,
        }
    }

    #[test]
    fn each_term_moves_the_possibility_its_own_way() {
        assert_eq!(plain(0.8).possibility().0, 0.8);
        let centre = Evidence {
            centre_support: Some(0.5),
            ..plain(0.8)
        };
        assert_eq!(centre.possibility().0, 0.5);
        let located = Evidence {
            localisation: Some(0.9),
            ..centre
        };
        assert_eq!(located.possibility().0, 0.9);
        let textured = |rival_weight: f64, factor: f64| Evidence {
            texture: Some(TextureTerms {
                rival_weight,
                rival_share: 0.2,
                factor,
            }),
            ..plain(0.8)
        };
        assert_eq!(textured(0.0, 1.0).possibility().0, 0.8);
        assert!((textured(0.5, 1.0).possibility().0 - 0.7).abs() < 1e-12);
        assert!((textured(0.0, 0.45).possibility().0 - 0.36).abs() < 1e-12);
        let rival_wins = Evidence {
            texture: Some(TextureTerms {
                rival_weight: 0.5,
                rival_share: 0.9,
                factor: 1.0,
            }),
            ..plain(0.1)
        };
        assert_eq!(rival_wins.possibility().0, 0.0);
        let ambiguous = Evidence {
            margin_scale: 0.5,
            ..plain(0.8)
        };
        assert_eq!(ambiguous.possibility().0, 0.4);
        let periodic = Evidence {
            period_scale: 0.0,
            ..plain(0.8)
        };
        assert_eq!(periodic.possibility().0, 0.0);
        let cut = Evidence {
            border_cut: true,
            ..plain(0.8)
        };
        assert_eq!(cut.possibility().0, 0.0);
    }
}
