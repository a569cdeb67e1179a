//! The votes' tests.

use super::super::ballot::centre;
use super::super::reference::{box_sum, reference_vote};
use super::super::SUPPORT_PX;
use super::*;
use crate::Rect;
use proptest::prelude::*;

/// Six matrices of a textured `w` x `h` image and of its view shifted by `shift` pixels, with
/// a flat patch (textureless) and noise from `seed`.
fn mats<'a>(l: &'a [Vec<f32>; 6], r: &'a [Vec<f32>; 6], width: usize, height: usize) -> Matrices<'a> {
    Matrices {
        left: std::array::from_fn(|m| l[m].as_slice()),
        right: std::array::from_fn(|m| r[m].as_slice()),
        width,
        height,
    }
}

fn shifted_matrices(w: usize, h: usize, shift: usize, seed: u64) -> ([Vec<f32>; 6], [Vec<f32>; 6]) {
    let hash = |x: usize, y: usize, c: usize| -> f32 {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ (c as u64 + 1).wrapping_mul(seed | 1);
        v ^= v >> 29;
        v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v ^= v >> 32;
        (v % 256) as f32
    };
    let tex = |x: usize, y: usize, c: usize| -> f32 {
        if (10..18).contains(&x) && (5..12).contains(&y) {
            return 90.0;
        }
        0.6 * hash(x / 3, y / 3, c) + 0.4 * hash(x, y, c)
    };
    let left = std::array::from_fn(|c| (0..w * h).map(|i| tex(i % w, i / w, c)).collect());
    let right = std::array::from_fn(|c| (0..w * h).map(|i| tex(i % w + shift, i / w, c)).collect());
    (left, right)
}

#[test]
fn box_sum_of_ones_counts_the_neighbourhood() {
    let (w, h, r) = (7, 5, 1);
    let mut out = Vec::new();
    box_sum(&vec![1.0; w * h], w, h, r, &mut out);
    assert_eq!(out[2 * w + 3], 9.0);
    assert_eq!(out[w + 1], 9.0);
    assert_eq!(out[0], 0.0);
}

#[test]
fn a_pure_shift_gets_its_disparity_and_full_support() {
    let (w, h) = (90, 30);
    let (l, r) = shifted_matrices(w, h, 7, 3);
    let got = vote(mats(&l, &r, w, h), Rect::new(40, 8, 20, 14), 16, &VoteParams::default()).unwrap();
    assert!((got.median - 7.0).abs() < 0.05, "{got:?}");
    assert!(got.support(got.median, SUPPORT_PX) > 0.9, "{got:?}");
}

/// `win` cut to a `w` x `h` image (at least one pixel), and a range `max_d` that fits its columns.
fn window_in(w: usize, h: usize, win: Rect, max_d: usize) -> (Rect, usize) {
    let (x, y) = (win.x.min(w - 1), win.y.min(h - 1));
    let win = Rect::new(x, y, win.w.min(w - x).max(1), win.h.min(h - y).max(1));
    (win, max_d.min(win.right() - 1))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// The row-streaming vote agrees with the first implementation: the same disparity (the
    /// two differ only in f32 rounding), support and survival within a few pixels' share.
    #[test]
    fn streaming_vote_agrees_with_the_reference(
        seed in 0u64..1000, shift in 0usize..12, x in 0usize..70, y in 0usize..26,
        ww in 1usize..30, wh in 1usize..14, max_d in 0usize..20, fill in any::<bool>(),
    ) {
        let (w, h) = (97, 37);
        let (l, r) = shifted_matrices(w, h, shift, seed);
        let (win, max_d) = window_in(w, h, Rect::new(x, y, ww, wh), max_d);
        let cfg = VoteParams { fill, ..VoteParams::default() };
        let (a, b) = (vote(mats(&l, &r, w, h), win, max_d, &cfg), reference_vote(mats(&l, &r, w, h), win, max_d, &cfg));
        prop_assert_eq!(a.is_some(), b.is_some());
        if let (Some(a), Some(b)) = (a, b) {
            let px = 1.5 / win.area() as f64;
            let support = |v: &Ballot| v.support(v.median, SUPPORT_PX);
            prop_assert!((a.median - b.median).abs() < 1e-3, "{:?} vs {:?}", a, b);
            prop_assert!((support(&a) - support(&b)).abs() <= px && (a.survived - b.survived).abs() <= px, "{:?} vs {:?}", a, b);
        }
    }

    /// Scoring only what the window needs gives the ballot of scoring the whole span, bit for
    /// bit: on shifted views, and on unrelated ones where few votes survive and the filling
    /// reaches past the window.
    #[test]
    fn the_needed_scores_give_the_ballot_of_every_score(
        seed in 0u64..1000, shift in 0usize..12, x in 0usize..80, y in 0usize..30,
        ww in 1usize..40, wh in 1usize..12, max_d in 0usize..24, fill in any::<bool>(),
        unrelated in any::<bool>(), radius in 1usize..4,
    ) {
        let (w, h) = (97, 37);
        let (l, mut r) = shifted_matrices(w, h, shift, seed);
        if unrelated {
            r = shifted_matrices(w, h, shift, seed + 1).1;
        }
        let (win, max_d) = window_in(w, h, Rect::new(x, y, ww, wh), max_d);
        let cfg = VoteParams { fill, support_radius: radius, ..VoteParams::default() };
        let a = vote(mats(&l, &r, w, h), win, max_d, &cfg);
        let b = vote_every_score(mats(&l, &r, w, h), win, max_d, &cfg);
        prop_assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
}

#[test]
fn the_centre_support_counts_over_the_centre_pixels() {
    let (l, r) = shifted_matrices(60, 40, 7, 3);
    let win = crate::Rect::new(20, 8, 32, 24);
    let got = vote(mats(&l, &r, 60, 40), win, 16, &VoteParams::default()).unwrap();
    assert_eq!(got.centre_total, centre(win).area());
    assert!(got.centre_support(7.0, SUPPORT_PX) > 0.9, "{got:?}");
    assert_eq!(got.centre_support(14.0, SUPPORT_PX), 0.0);
    // A centre without votes supports nothing, however the rest of the window votes.
    let silent = Ballot {
        centre: Vec::new(),
        ..got
    };
    assert_eq!(silent.centre_support(7.0, SUPPORT_PX), 0.0);
}

#[test]
fn parabola_finds_the_vertex() {
    // Samples of -(x - 2.3)^2 at 1, 2, 3.
    let f = |x: f64| -((x - 2.3) * (x - 2.3)) as f32;
    let s = [f(0.0), f(1.0), f(2.0), f(3.0)];
    assert!((parabola(&s, 2) - 0.3).abs() < 1e-6);
}
