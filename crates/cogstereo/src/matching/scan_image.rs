//! One image prepared for scanning, and the memory its summed-area tables may take.
//!
//! Forward and inverse matching read time-domain features of windows from summed-area tables
//! ([`crate::features::integral`]). The whole tables of an image take 288 bytes per pixel (107 MB
//! for Motorcycle, 961 MB at 3x its size, 3.5 GB at 12 MP), so they are kept only where they are
//! worth their memory:
//! - a scan reads the table cells at its windows' edges only ([`TableRegion`]), and builds just
//!   those for one window (a few rows for a forward scan, the window's rows for an inverse one);
//! - once more windows than [`TableConfig::share_after`] are scanned, one set of tables is kept
//!   and shared: the cells of all the windows announced with
//!   [`crate::matching::StereoMatcher::prepare_windows`], else the whole tables;
//! - whatever is kept, shared or for one window, stays within [`TableConfig::budget`]: a scan
//!   that would need more is refused with [`Error::MemoryBudget`], and shared tables that would
//!   exceed it are not built (each window then gets its own cells). The budget bounds each set of
//!   tables: windows matched in parallel hold one set of their own each, besides the shared one.
//!
//! The cells are the whole tables' own, summed in the same order: features, distances and
//! matches do not depend on which path was taken. The matcher's side (which cells a method's
//! scan of a window reads, and the windows announced) is at the end of this file.

use crate::features::integral::{TableRegion, TimeIntegrals};
use crate::features::spatial::TimeMatrices;
use crate::features::{frequency, Domain, FeatureVector};
use crate::image::ColorImage;
use crate::sampling::{resize, SampleSize};
use crate::{Error, Rect, Result};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use super::zncc::GreyIntegral;
use super::{inverse, MatchMethod, StereoMatcher};

/// Bytes in a mebibyte.
const MIB: usize = 1 << 20;

/// An amount of memory, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct MemoryBudget(pub usize);

impl MemoryBudget {
    pub const fn from_mib(mib: usize) -> Self {
        Self(mib.saturating_mul(MIB))
    }

    pub const fn bytes(self) -> usize {
        self.0
    }

    /// Whether `bytes` fit.
    pub const fn allows(self, bytes: usize) -> bool {
        bytes <= self.0
    }
}

impl fmt::Display for MemoryBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.1} MiB", self.0 as f64 / MIB as f64)
    }
}

/// The default budget of one image's tables. Motorcycle's whole tables (107 MB) fit, so scans of
/// many windows on pairs of that size share them as before; and at 3x Motorcycle (2223 x 1500)
/// the two images, their matrices (36 bytes per pixel each together) and two full budgets stay
/// under 512 MiB whatever the windows (485 MiB), at 4x (5.9 MP) under 1 GiB.
pub const DEFAULT_TABLE_BUDGET: MemoryBudget = MemoryBudget::from_mib(128);

/// Tables are shared once more windows than this have been scanned on one image. One window's
/// own cells cost one pass over the pixels above and left of it; the whole tables cost about a
/// pass over the whole image plus their 288 bytes per pixel, which a handful of windows repays.
pub const DEFAULT_SHARE_AFTER: usize = 4;

/// How much of an image's summed-area tables a matcher may keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableConfig {
    /// The most that one image's tables may take, shared or built for one window.
    pub budget: MemoryBudget,
    /// Tables are shared only when more windows than this read them.
    pub share_after: usize,
}

impl Default for TableConfig {
    fn default() -> Self {
        Self {
            budget: DEFAULT_TABLE_BUDGET,
            share_after: DEFAULT_SHARE_AFTER,
        }
    }
}

/// The tables one scan reads: the shared ones, or cells built for it.
pub type ScanTables<'s> = Cow<'s, TimeIntegrals>;

/// One image prepared for scanning: its six time matrices; its summed-area tables (shared, see
/// the module's doc) and grey integral built on first use, so that a matcher that only votes
/// (which reads the matrices) never pays for them.
pub struct ScanImage<'a> {
    pub(super) img: Cow<'a, ColorImage>,
    pub(super) matrices: TimeMatrices,
    config: TableConfig,
    shared: OnceLock<TimeIntegrals>,
    /// Scans that asked for tables so far.
    scans: AtomicUsize,
    grey: OnceLock<GreyIntegral>,
}

impl<'a> ScanImage<'a> {
    pub fn new(img: &'a ColorImage) -> Self {
        Self::with_config(Cow::Borrowed(img), TableConfig::default())
    }

    /// An image the scan owns (a pair rectified on the fly).
    pub fn owned(img: ColorImage) -> ScanImage<'static> {
        ScanImage::with_config(Cow::Owned(img), TableConfig::default())
    }

    pub(super) fn with_config(img: Cow<'a, ColorImage>, config: TableConfig) -> Self {
        Self {
            matrices: TimeMatrices::of(&img),
            img,
            config,
            shared: OnceLock::new(),
            scans: AtomicUsize::new(0),
            grey: OnceLock::new(),
        }
    }

    /// The grey levels and their integral, for the ZNCC baseline.
    pub(super) fn grey(&self) -> &GreyIntegral {
        self.grey
            .get_or_init(|| GreyIntegral::new(self.img.grey(), self.img.width(), self.img.height()))
    }

    pub fn image(&self) -> &ColorImage {
        &self.img
    }

    /// The table cells that time-domain features of `rects` read; none outside the time domain.
    pub(super) fn region(&self, domain: Domain, rects: impl IntoIterator<Item = Rect>) -> TableRegion {
        let (w, h) = (self.img.width(), self.img.height());
        if domain.has_time() {
            TableRegion::of_rects(w, h, rects)
        } else {
            TableRegion::empty(w, h)
        }
    }

    /// The cells of `region` over the whole image's matrices.
    fn build(&self, region: &TableRegion) -> Result<TimeIntegrals> {
        TimeIntegrals::build(self.matrices.all(), self.img.width(), self.img.height(), region)
    }

    /// Tables that hold `region`, the cells one scan of `window` reads: the shared tables where
    /// they hold it, else its own cells. After [`TableConfig::share_after`] scans the whole
    /// tables become the shared ones, when they fit the budget. A region over the budget is
    /// [`Error::MemoryBudget`].
    pub(super) fn tables(&self, region: &TableRegion, window: Rect) -> Result<ScanTables<'_>> {
        if region.is_empty() {
            return self.build(region).map(Cow::Owned);
        }
        if let Some(s) = self.shared.get().filter(|s| s.covers(region)) {
            return Ok(Cow::Borrowed(s));
        }
        let scans = self.scans.fetch_add(1, Ordering::Relaxed) + 1;
        let (w, h) = (self.img.width(), self.img.height());
        let whole = TableRegion::whole(w, h);
        if scans > self.config.share_after && self.config.budget.allows(whole.bytes()) {
            // `get_or_init` keeps tables shared before (by `share`) when there are some. The
            // build cannot fail (the region is of the matrices' own size); if it did, tables
            // with no cell would leave every scan to its own cells.
            let s = self
                .shared
                .get_or_init(|| self.build(&whole).unwrap_or_else(|_| TimeIntegrals::none(w, h)));
            if s.covers(region) {
                return Ok(Cow::Borrowed(s));
            }
        }
        if !self.config.budget.allows(region.bytes()) {
            return Err(Error::MemoryBudget {
                what: format!("the summed-area tables that window {window} reads"),
                needed: region.bytes(),
                budget: self.config.budget.bytes(),
            });
        }
        self.build(region).map(Cow::Owned)
    }

    /// Shares the tables of `region`, the cells `windows` scans will read, when those are more
    /// than [`TableConfig::share_after`] and the cells fit the budget; otherwise each scan keeps
    /// to its own cells. Tables shared already stay.
    pub(super) fn share(&self, region: &TableRegion, windows: usize) -> Result<()> {
        if windows <= self.config.share_after
            || region.is_empty()
            || !self.config.budget.allows(region.bytes())
            || self.shared.get().is_some()
        {
            return Ok(());
        }
        let tables = self.build(region)?;
        // Another thread may have shared first: either set of tables is exact.
        let _ = self.shared.set(tables);
        Ok(())
    }

    /// Bytes of the shared tables, if any (0 without).
    pub fn shared_bytes(&self) -> usize {
        self.shared.get().map_or(0, TimeIntegrals::bytes)
    }

    /// Feature vector of a window in `domain`: time-domain at native resolution via the tables,
    /// frequency-domain after resizing to `frequency_size`.
    pub fn features(&self, rect: Rect, domain: Domain, frequency_size: SampleSize) -> Result<FeatureVector> {
        let tables = self.tables(&self.region(domain, [rect]), rect)?;
        self.features_from(&tables, rect, domain, frequency_size)
    }

    /// [`ScanImage::features`] from `tables`, which hold the window's edges.
    pub(super) fn features_from(
        &self,
        tables: &TimeIntegrals,
        rect: Rect,
        domain: Domain,
        frequency_size: SampleSize,
    ) -> Result<FeatureVector> {
        let mut v = Vec::with_capacity(domain.len());
        self.features_into(tables, rect, domain, frequency_size, &mut v)?;
        Ok(FeatureVector(v))
    }

    /// [`ScanImage::features`] from `tables` (which hold the window's edges), appended to `out`,
    /// without a vector of its own per window; non-finite values are refused as
    /// [`FeatureVector::new`] does.
    pub(super) fn features_into(
        &self,
        tables: &TimeIntegrals,
        rect: Rect,
        domain: Domain,
        frequency_size: SampleSize,
        out: &mut Vec<f64>,
    ) -> Result<()> {
        let start = out.len();
        if domain.has_time() {
            out.extend_from_slice(&tables.window_features(rect)?);
        }
        if domain.has_frequency() {
            let sample = resize(&self.img, rect, frequency_size)?;
            out.extend_from_slice(&frequency::frequency_features(&sample));
        }
        match out[start..].iter().position(|v| !v.is_finite()) {
            Some(index) => Err(Error::NonFiniteFeature { index }),
            None => Ok(()),
        }
    }
}

/// The summed-area tables one scan reads, of the left and the right image.
pub(super) struct PairTables<'s> {
    pub(super) left: ScanTables<'s>,
    pub(super) right: ScanTables<'s>,
}

/// The tables of a matcher's two images: what its windows read, and what it shares.
impl StereoMatcher<'_> {
    /// Announces the windows that will be matched with the configured method: when they are
    /// more than [`TableConfig::share_after`], each image builds the summed-area table cells
    /// they all read once, within [`TableConfig::budget`], and shares them (see
    /// [`ScanImage`]). Without it, windows are matched all the same, each reading its own cells
    /// until the whole tables are shared. Windows outside the image are left to `match_window`
    /// to refuse.
    pub fn prepare_windows(&self, rects: &[Rect]) -> Result<()> {
        let (w, h) = (self.left.img.width(), self.left.img.height());
        let (mut left, mut right) = (TableRegion::empty(w, h), TableRegion::empty(w, h));
        for &rect in rects.iter().filter(|r| r.fits(w, h)) {
            let (l, r) = self.regions(self.config.method, rect, self.max_disparity);
            left.merge(&l);
            right.merge(&r);
        }
        self.left.share(&left, rects.len())?;
        self.right.share(&right, rects.len())
    }

    /// Bytes of both images' shared summed-area tables (0 before any are shared).
    pub fn shared_table_bytes(&self) -> usize {
        self.left.shared_bytes() + self.right.shared_bytes()
    }

    /// The table cells that matching `rect` with `method` over disparities `0..=max_d` reads, in
    /// the left and the right image: the window's and its candidates' edges (forward), every
    /// sub-window's (inverse).
    fn regions(&self, method: MatchMethod, rect: Rect, max_d: usize) -> (TableRegion, TableRegion) {
        let domain = self.config.domain;
        match method {
            MatchMethod::Forward => (
                self.left.region(domain, [rect]),
                self.right
                    .region(domain, self.candidates_up_to(rect, max_d).map(|(_, c)| c)),
            ),
            MatchMethod::Inverse => inverse::regions(self, rect, max_d),
            MatchMethod::Combined => {
                let (mut left, mut right) = self.regions(MatchMethod::Forward, rect, max_d);
                let (l, r) = self.regions(MatchMethod::Inverse, rect, max_d);
                left.merge(&l);
                right.merge(&r);
                (left, right)
            }
            MatchMethod::Zncc | MatchMethod::Voting => {
                let (w, h) = (self.left.img.width(), self.left.img.height());
                (TableRegion::empty(w, h), TableRegion::empty(w, h))
            }
        }
    }

    /// Both images' tables for matching `rect` with `method` over disparities `0..=max_d`.
    pub(super) fn tables(&self, method: MatchMethod, rect: Rect, max_d: usize) -> Result<PairTables<'_>> {
        let (left, right) = self.regions(method, rect, max_d);
        Ok(PairTables {
            left: self.left.tables(&left, rect)?,
            right: self.right.tables(&right, rect)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matching::{MatchConfig, MatchMethod, Sigma0, StereoMatcher, PAPER_SIGMA0};
    use crate::synthetic::{generate, SceneConfig};

    /// The windows matched: more than [`DEFAULT_SHARE_AFTER`], of odd sizes, one near the left
    /// border (fewer candidates than the range).
    const WINDOWS: [Rect; 6] = [
        Rect::new(100, 40, 40, 40),
        Rect::new(60, 10, 27, 23),
        Rect::new(6, 70, 20, 16),
        Rect::new(150, 90, 33, 21),
        Rect::new(120, 5, 16, 48),
        Rect::new(40, 55, 31, 31),
    ];

    fn pair() -> (ColorImage, ColorImage) {
        let scene = generate(&SceneConfig {
            width: 200,
            height: 120,
            ..Default::default()
        })
        .unwrap();
        (scene.left, scene.right)
    }

    fn config(domain: Domain, tables: TableConfig) -> MatchConfig {
        MatchConfig {
            domain,
            max_disparity: Some(30),
            sigma0: Sigma0::Fixed(PAPER_SIGMA0),
            inverse_stride: if domain.has_frequency() { 4 } else { 1 },
            tables,
            ..MatchConfig::default()
        }
    }

    #[test]
    fn every_way_to_the_tables_gives_the_same_matches() {
        let (l, r) = pair();
        let never = TableConfig {
            share_after: usize::MAX,
            ..TableConfig::default()
        };
        let at_once = TableConfig {
            share_after: 0,
            ..TableConfig::default()
        };
        for domain in [Domain::Time, Domain::Hybrid] {
            for method in [MatchMethod::Forward, MatchMethod::Inverse, MatchMethod::Combined] {
                let with = |tables: TableConfig| {
                    StereoMatcher::new(
                        &l,
                        &r,
                        None,
                        MatchConfig {
                            method,
                            ..config(domain, tables)
                        },
                    )
                    .unwrap()
                };
                // Each window its own cells; the whole tables from the first window; the cells of
                // all the windows, announced first.
                let (own, whole, prepared) = (with(never), with(at_once), with(TableConfig::default()));
                prepared.prepare_windows(&WINDOWS).unwrap();
                for rect in WINDOWS {
                    let want = own.match_window(rect, None).unwrap();
                    assert_eq!(
                        whole.match_window(rect, None).unwrap(),
                        want,
                        "{method} {domain:?} {rect}"
                    );
                    assert_eq!(
                        prepared.match_window(rect, None).unwrap(),
                        want,
                        "{method} {domain:?} {rect}"
                    );
                }
                let all = 2 * TableRegion::whole(200, 120).bytes();
                assert_eq!(own.shared_table_bytes(), 0);
                assert_eq!(whole.shared_table_bytes(), all);
                assert!(prepared.shared_table_bytes() > 0 && prepared.shared_table_bytes() < all);
            }
        }
    }

    #[test]
    fn a_scan_over_the_budget_is_refused_and_says_so() {
        let (l, r) = pair();
        let small = TableConfig {
            budget: MemoryBudget(64 << 10),
            ..TableConfig::default()
        };
        let rect = WINDOWS[0];
        let inverse = MatchConfig {
            method: MatchMethod::Inverse,
            ..config(Domain::Time, small)
        };
        let m = StereoMatcher::new(&l, &r, None, inverse).unwrap();
        let err = m.match_window(rect, None).unwrap_err();
        assert!(
            matches!(err, Error::MemoryBudget { needed, budget, .. } if needed > budget && budget == 64 << 10),
            "{err}"
        );
        let text = err.to_string();
        assert!(
            text.contains("x=100, y=40") && text.contains("budget of 0.1 MiB"),
            "{text}"
        );
        // Forward reads a few rows only: it fits. Announced windows whose cells together exceed
        // the budget are not shared, and each window still gets its own.
        let forward = StereoMatcher::new(&l, &r, None, config(Domain::Time, small)).unwrap();
        let prepared = StereoMatcher::new(&l, &r, None, config(Domain::Time, small)).unwrap();
        prepared.prepare_windows(&WINDOWS).unwrap();
        assert_eq!(prepared.shared_table_bytes(), 0);
        assert_eq!(
            prepared.match_window(rect, None).unwrap(),
            forward.match_window(rect, None).unwrap()
        );
    }

    #[test]
    fn budgets_print_in_mebibytes() {
        assert_eq!(DEFAULT_TABLE_BUDGET.to_string(), "128.0 MiB");
        assert!(MemoryBudget::from_mib(1).allows(1 << 20) && !MemoryBudget::from_mib(1).allows((1 << 20) + 1));
    }
}
