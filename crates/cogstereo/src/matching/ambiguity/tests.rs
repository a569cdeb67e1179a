//! Unit tests of the window's answer.

use super::*;
use crate::Rect;

/// A periodic ZNCC curve: peaks of height `h` every `period` px from `first`.
fn periodic(n: usize, first: f64, period: f64, h: f64) -> Vec<f64> {
    (0..n)
        .map(|d| h * (2.0 * std::f64::consts::PI * (d as f64 - first) / period).cos())
        .collect()
}

fn votes(sorted: &[f64], median: f64, survived: f64) -> Ballot {
    Ballot {
        median,
        survived,
        votes: sorted.to_vec(),
        centre: Vec::new(),
        total: 400,
        centre_total: 0,
    }
}

const SUPPORT_PX: f64 = 3.0;

/// [`decide`] on `ballot`.
fn decide_on_votes(ballot: Ballot, curves: WindowCurves, cfg: &AmbiguityConfig, ctx: Option<&Context>) -> Answer {
    decide(
        &Votes {
            ballot: &ballot,
            support_px: SUPPORT_PX,
        },
        &curves,
        cfg,
        ctx,
    )
}

/// [`window_answer`] on `ballot`.
fn window_answer_on(ballot: Ballot, curves: WindowCurves, cfg: &AmbiguityConfig) -> Option<Answer> {
    window_answer(
        &Votes {
            ballot: &ballot,
            support_px: SUPPORT_PX,
        },
        &curves,
        cfg,
    )
}

#[test]
fn the_lobe_reaches_the_first_minima() {
    let c = periodic(200, 100.0, 40.0, 0.9);
    assert_eq!(lobe(&c, 100, 0.01), (80, 120));
}

#[test]
fn at_the_noise_floor_the_window_peak_answers_at_its_vertex() {
    // Random votes; the window's curve a broad peak (soft clouds) between 3 and 4.
    let v: Vec<f64> = (0..40).map(|i| f64::from(i % 9)).collect();
    let c: Vec<f64> = (0..60).map(|d| 0.98 - 0.01 * (d as f64 - 3.4).powi(2)).collect();
    let cfg = AmbiguityConfig::default();
    let e = window_answer_on(votes(&v, 4.0, 0.1), WindowCurves::one(&c), &cfg).unwrap();
    assert!((e.disparity - 3.4).abs() < 0.05, "{e:?}");
    assert_eq!(e.margin, Some(FULL_MARGIN), "nothing outside the lobe: {e:?}");
    // The curve pins its peak down: 4 disparities within 0.05 of its top, fewer than a support.
    assert_eq!(e.localisation, Some(1.0), "{e:?}");
    // A featureless sky correlates as well everywhere: its curve pins nothing down.
    let flat: Vec<f64> = (0..60).map(|d| 0.99 - 1e-4 * d as f64).collect();
    let e = window_answer_on(votes(&v, 4.0, 0.1), WindowCurves::one(&flat), &cfg).unwrap();
    assert_eq!(e.localisation, Some(7.0 / 60.0), "{e:?}");
    let off = AmbiguityConfig {
        curve_support: false,
        ..cfg
    };
    assert_eq!(
        window_answer_on(votes(&v, 4.0, 0.1), WindowCurves::one(&flat), &off)
            .unwrap()
            .localisation,
        None
    );
    // A weak peak is no answer: the usual decision stands.
    let weak: Vec<f64> = c.iter().map(|x| x - 0.2).collect();
    assert!(window_answer_on(votes(&v, 4.0, 0.1), WindowCurves::one(&weak), &cfg).is_none());
    assert!(window_answer_on(votes(&v, 4.0, 0.1), WindowCurves::one(&[f64::NAN; 4]), &cfg).is_none());
}

#[test]
fn a_pattern_repeating_within_the_range_leaves_no_margin() {
    // A few votes at 60, the window's curve as high one period further.
    let v: Vec<f64> = vec![60.0; 50];
    let c = periodic(200, 60.0, 40.0, 0.95);
    let cfg = AmbiguityConfig::default();
    let e = decide_on_votes(votes(&v, 60.0, 0.3), WindowCurves::one(&c), &cfg, None);
    assert_eq!(e.disparity, 60.0);
    assert!(e.margin.unwrap().abs() < 1e-9, "{e:?}");
    assert_eq!(e.margin_scale(), 0.0);
}

#[test]
fn the_margin_is_measured_on_its_own_curve() {
    // The plain curve peaks at every 40 px (a horizon correlates at each surface's
    // disparity); along the rows only the answer's peak stands.
    let v: Vec<f64> = vec![60.0; 50];
    let plain = periodic(200, 60.0, 40.0, 0.95);
    let rows: Vec<f64> = (0..200).map(|d| if d == 60 { 0.9 } else { 0.2 }).collect();
    let cfg = AmbiguityConfig::default();
    let curves = WindowCurves::with_margin(&plain, &rows);
    let e = decide_on_votes(votes(&v, 60.0, 0.3), curves, &cfg, None);
    assert_eq!(e.disparity, 60.0);
    assert!((e.margin.unwrap() - 0.7).abs() < 1e-9, "{e:?}");
    assert_eq!(e.margin_scale(), 1.0);
}

#[test]
fn the_window_overrules_a_minority_of_votes() {
    // Sparse votes, most at 100 (a wrong period), some at 60; the window clearly at 60.
    let v: Vec<f64> = (0..20).map(|_| 60.0).chain((0..60).map(|_| 100.0)).collect();
    let mut c = periodic(200, 60.0, 40.0, 0.3);
    c[60] = 0.95;
    let cfg = AmbiguityConfig::default();
    let e = decide_on_votes(votes(&v, 100.0, 0.3), WindowCurves::one(&c), &cfg, None);
    assert_eq!(e.disparity, 60.0);
    assert!((e.margin.unwrap() - 0.65).abs() < 1e-9, "{e:?}");
    assert_eq!(e.margin_scale(), 1.0);
    assert!(
        (votes(&v, 100.0, 0.3).support(e.disparity, SUPPORT_PX) - 0.05).abs() < 1e-9,
        "{e:?}"
    );
    // Dense votes decide alone.
    let dense = decide_on_votes(votes(&v, 100.0, 0.9), WindowCurves::one(&c), &cfg, None);
    assert_eq!((dense.disparity, dense.margin), (100.0, None));
    assert!((votes(&v, 100.0, 0.9).support(dense.disparity, SUPPORT_PX) - 0.15).abs() < 1e-9);
}

/// Grey levels of a row seen in the left image: a sinusoid of period [`PERIOD`] on
/// `periodic`, a hashed texture elsewhere (the pattern's surroundings).
const PERIOD: f64 = 20.0;

fn texture(x: usize, seed: u64) -> f64 {
    let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seed;
    v ^= v >> 29;
    v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    v ^= v >> 32;
    (v % 100) as f64
}

fn row(n: usize, periodic: std::ops::Range<usize>, seed: u64) -> Vec<f64> {
    (0..n)
        .map(|x| {
            if periodic.contains(&x) {
                50.0 + 50.0 * (2.0 * std::f64::consts::PI * x as f64 / PERIOD).sin()
            } else {
                texture(x, seed)
            }
        })
        .collect()
}

/// The ZNCC of columns `a.x..a.right()` of `left` against `right` `d` pixels to the left (a
/// rig of vertical stripes: every row the same).
fn zncc_1d(left: &[f64], right: &[f64], a: Rect, d: usize) -> f64 {
    let l = &left[a.x..a.right()];
    let r = &right[a.x - d..a.right() - d];
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ml, mr) = (mean(l), mean(r));
    let cov: f64 = l.iter().zip(r).map(|(a, b)| (a - ml) * (b - mr)).sum();
    let var = |v: &[f64], m: f64| v.iter().map(|a| (a - m) * (a - m)).sum::<f64>();
    cov / (var(l, ml) * var(r, mr)).sqrt()
}

/// A rig at disparity [`TRUE_D`] (the right row is the left one moved left) and its window.
const TRUE_D: usize = 50;
const WINDOW: Rect = Rect::new(140, 40, 20, 20);
const WIDTH: usize = 300;

/// Votes mostly one period too near (70 px), a few at the truth: the 7 x 7 votes cannot tell.
fn wrong_period_votes() -> Vec<f64> {
    let mut v: Vec<f64> = (0..30).map(|_| 50.0).chain((0..90).map(|_| 70.0)).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The window's curve over 0..=90 px, the wrong-period votes and the context of `zncc`.
fn scene(zncc: &dyn Fn(Rect, usize) -> f64) -> (Vec<f64>, Vec<f64>, Context<'_>) {
    let curve = (0..=90).map(|d| zncc(WINDOW, d)).collect();
    let ctx = Context {
        rect: WINDOW,
        width: WIDTH,
        height: 100,
        zncc,
        // Every row of these rigs is the same: along the rows is the plain ZNCC.
        zncc_along_rows: zncc,
    };
    (curve, wrong_period_votes(), ctx)
}

/// What [`decide`] says of [`WINDOW`] on a left row whose pattern covers `periodic`.
fn decide_on(periodic: std::ops::Range<usize>) -> Answer {
    let left = row(WIDTH + TRUE_D, periodic, 1);
    let right: Vec<f64> = (0..WIDTH).map(|x| left[x + TRUE_D]).collect();
    let zncc = |a: Rect, d: usize| zncc_1d(&left, &right, a, d);
    let (curve, v, ctx) = scene(&zncc);
    let small = decide_on_votes(
        votes(&v, 70.0, 0.3),
        WindowCurves::one(&curve),
        &AmbiguityConfig::default(),
        None,
    );
    // On the window alone the pattern repeats: the votes' period stands, with no margin.
    assert_eq!(small.disparity, 70.0, "{small:?}");
    assert!(small.margin.unwrap() < 0.01, "{small:?}");
    decide_on_votes(
        votes(&v, 70.0, 0.3),
        WindowCurves::one(&curve),
        &AmbiguityConfig::default(),
        Some(&ctx),
    )
}

#[test]
fn a_larger_support_resolves_a_pattern_that_repeats_only_in_the_window() {
    // The stripes reach 25 px beyond the window on either side: shifted by a period the
    // window still sees them, a support twice or four times as wide does not.
    let e = decide_on(WINDOW.x - 25..WINDOW.right() + 25);
    assert_eq!(e.disparity, TRUE_D as f64, "{e:?}");
    // The margin of the larger support replaces the window's (under 0.01).
    assert!(e.margin.unwrap() > 0.2, "{e:?}");
    assert!(e.context.is_some(), "{e:?}");
    assert!(e.margin_scale() > 0.5, "{e:?}");
}

#[test]
fn a_pattern_that_repeats_everywhere_stays_ambiguous() {
    let e = decide_on(0..WIDTH + TRUE_D);
    assert!(e.margin.unwrap() < 0.01, "{e:?}");
    let support = votes(&wrong_period_votes(), 70.0, 0.3).support(e.disparity, SUPPORT_PX);
    assert!(support * e.margin_scale() < 0.01, "{e:?}");
}

#[test]
fn a_larger_support_that_does_not_correlate_is_not_trusted() {
    // The window's stripes repeat, and every larger support correlates at 0.8 at best (it
    // straddles depths): it decides nothing, the window stays ambiguous.
    let left = row(WIDTH + TRUE_D, 0..WIDTH + TRUE_D, 1);
    let right: Vec<f64> = (0..WIDTH).map(|x| left[x + TRUE_D]).collect();
    let zncc = |a: Rect, d: usize| {
        let z = zncc_1d(&left, &right, a, d);
        if a == WINDOW {
            z
        } else {
            0.8 * z
        }
    };
    let (curve, v, ctx) = scene(&zncc);
    let e = decide_on_votes(
        votes(&v, 70.0, 0.3),
        WindowCurves::one(&curve),
        &AmbiguityConfig::default(),
        Some(&ctx),
    );
    assert_eq!(e.context, None, "{e:?}");
    assert_eq!(e.disparity, 70.0, "{e:?}");
    assert!(e.margin.unwrap() < 0.01, "{e:?}");
}

#[test]
fn candidates_are_the_peaks_near_the_top_one_per_lobe() {
    let mut c = periodic(200, 60.0, 40.0, 0.9);
    // One peak pulled far below the top, a flat top that counts once.
    c[90..=110].iter_mut().for_each(|v| *v *= 0.5);
    c[141] = c[140];
    let mut got = candidates(&c, 0.3, 0.05);
    got.sort_unstable();
    assert_eq!(got, vec![20, 60, 140, 180]);
}

/// Votes for the board at 120 and for the wall at 20, the median (60) on neither, and a
/// window curve with a peak at each, as high.
fn split_scene() -> (Vec<f64>, Vec<f64>) {
    let v: Vec<f64> = (0..50).map(|_| 20.0).chain((0..51).map(|_| 120.0)).collect();
    let mut c = periodic(200, 20.0, 100.0, 0.55);
    c[120] = 0.56;
    (v, c)
}

#[test]
fn the_voted_peak_takes_the_cluster_both_support_over_a_median_between_clusters() {
    let (v, c) = split_scene();
    let on = AmbiguityConfig {
        voted_peak: true,
        ..AmbiguityConfig::default()
    };
    let e = decide_on_votes(votes(&v, 60.0, 0.3), WindowCurves::one(&c), &on, None);
    assert_eq!(e.disparity, 120.0, "{e:?}");
    // The curve is weak (0.56 at its top): it has no margin, the votes' support stands.
    assert_eq!(e.margin, None, "{e:?}");
    let off = decide_on_votes(
        votes(&v, 60.0, 0.3),
        WindowCurves::one(&c),
        &AmbiguityConfig::default(),
        None,
    );
    assert_eq!(off.disparity, 60.0, "{off:?}");
}

#[test]
fn split_votes_take_the_cluster_of_the_centre() {
    let (v, c) = split_scene();
    let cfg = AmbiguityConfig::default();
    let answer = |centre: &[f64], cfg: &AmbiguityConfig| {
        let all = votes(&v, 60.0, 0.3);
        let ballot = Ballot {
            centre: centre.to_vec(),
            ..all
        };
        decide_on_votes(ballot, WindowCurves::one(&c), cfg, None)
    };
    // The window's centre lies on the board.
    let e = answer(&[119.0; 10], &cfg);
    assert_eq!(e.disparity, 120.0, "{e:?}");
    // The two clusters' peaks are as high, but the curve is weak: it says nothing of a
    // repeating pattern, and only the ablation `sure_margin: false` keeps its margin.
    assert_eq!(e.margin, None, "{e:?}");
    let weak_margin = AmbiguityConfig {
        sure_margin: false,
        ..cfg
    };
    let e = answer(&[119.0; 10], &weak_margin);
    let support = votes(&v, 60.0, 0.3).support(e.disparity, SUPPORT_PX);
    assert!(support * e.margin_scale() < 0.05, "{e:?}");
    // A centre on the wall takes the wall, though it holds fewer votes.
    assert_eq!(answer(&[21.0; 10], &cfg).disparity, 20.0);
    // A centre on the edge itself (its votes split too) leaves the median; so does the
    // ablation.
    let straddling: Vec<f64> = (0..5).map(|_| 20.0).chain((0..5).map(|_| 120.0)).collect();
    assert_eq!(answer(&straddling, &cfg).disparity, 60.0);
    let off = AmbiguityConfig {
        centre_agreement: false,
        ..cfg
    };
    assert_eq!(answer(&[119.0; 10], &off).disparity, 60.0);
}

/// [`answer`] of [`WINDOW`] on a left row whose stripes cover `periodic`, with dense votes at the
/// truth, the stripes' period taken as the window's own.
fn answer_with_dense_votes(periodic: std::ops::Range<usize>) -> Answer {
    let left = row(WIDTH + TRUE_D, periodic, 1);
    let right: Vec<f64> = (0..WIDTH).map(|x| left[x + TRUE_D]).collect();
    let zncc = |a: Rect, d: usize| zncc_1d(&left, &right, a, d);
    let (curve, _, ctx) = scene(&zncc);
    let ballot = votes(&[TRUE_D as f64; 360], TRUE_D as f64, 0.9);
    assert!(!ballot.is_minority());
    let own = Period {
        lag: PERIOD as usize,
        self_zncc: 0.9,
    };
    answer(
        &Votes {
            ballot: &ballot,
            support_px: SUPPORT_PX,
        },
        &WindowCurves::one(&curve),
        &AmbiguityConfig::default(),
        false,
        Some(&ctx),
        &|| Some(own),
    )
}

#[test]
fn a_walk_along_the_row_that_confirms_the_votes_keeps_their_margin() {
    // The stripes end 25 px beside the window: followed along the row, the candidates a period
    // off break there, the truth goes on matching, and the walk confirms the dense votes.
    let e = answer_with_dense_votes(WINDOW.x - 25..WINDOW.right() + 25);
    assert_eq!(e.disparity, TRUE_D as f64, "{e:?}");
    let p = e.period.unwrap();
    assert!(p.confirmed, "{e:?}");
    assert!(p.scale() > 0.5, "{e:?}");
    // Stripes everywhere: nothing breaks the period, and its term leaves the possibility near 0.
    let e = answer_with_dense_votes(0..WIDTH + TRUE_D);
    assert!(e.period.is_some_and(|p| !p.confirmed), "{e:?}");
    assert!(e.period_scale() < 0.05, "{e:?}");
}
