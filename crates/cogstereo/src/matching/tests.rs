//! Tests of the matching stage ([`super`]).

use super::*;
use crate::features::cosine;
use crate::sampling::Grid;

/// A textured left image and its right view shifted by `d` pixels.
fn shifted_pair(w: usize, h: usize, d: usize) -> (ColorImage, ColorImage) {
    // Hash noise in 4x4 blocks plus fine noise: no period along the rows.
    let hash = |x: usize, y: usize, c: usize| -> f32 {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ (c as u64 + 1);
        v ^= v >> 29;
        v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v ^= v >> 32;
        (v % 256) as f32
    };
    let tex = |x: usize, y: usize, c: usize| -> f32 { 0.7 * hash(x / 4, y / 4, c) + 0.3 * hash(x, y, c) };
    let left = std::array::from_fn(|c| (0..w * h).map(|i| tex(i % w, i / w, c)).collect());
    let right = std::array::from_fn(|c| (0..w * h).map(|i| tex((i % w) + d, i / w, c)).collect());
    (
        ColorImage::from_planes(w, h, left).unwrap(),
        ColorImage::from_planes(w, h, right).unwrap(),
    )
}

/// `planes` with Gaussian noise of `sigma` grey levels added (deterministic, from `seed`).
fn with_noise(img: &ColorImage, sigma: f32, seed: u64) -> ColorImage {
    let (w, h) = (img.width(), img.height());
    let planes = std::array::from_fn(|c| {
        let noise = texture::tests::noisy_flat(w, h, 0.0, sigma, seed * 3 + c as u64);
        img.plane(c).iter().zip(noise).map(|(v, n)| v + n).collect()
    });
    ColorImage::from_planes(w, h, planes).unwrap()
}

/// Blocks of 4 x 4 hashed grey levels: a texture with no white component (which a noise
/// estimate from one image cannot tell from sensor noise), shifted by `d` in the right view.
fn blocky_pair(w: usize, h: usize, d: usize) -> (ColorImage, ColorImage) {
    let hash = |x: usize, y: usize| -> f32 {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        v ^= v >> 29;
        v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v ^= v >> 32;
        (v % 256) as f32
    };
    let img = |shift: usize| {
        let planes = std::array::from_fn(|_| (0..w * h).map(|i| hash((i % w + shift) / 4, i / w / 4)).collect());
        ColorImage::from_planes(w, h, planes).unwrap()
    };
    (img(0), img(d))
}

/// The default matching without the texture term and the centre's support.
fn without_texture(cfg: MatchConfig) -> MatchConfig {
    MatchConfig {
        ablations: cfg.ablations.with(Ablation::NoTexture).with(Ablation::WindowSupport),
        ..cfg
    }
}

/// A pair of flat grey 128 images with independent sensor noise of sigma 2 holds no
/// texture: not accepted, its contrast below the noise floor, and the noise sigma estimated
/// within 15 %. A textured pair with the same noise still is accepted.
#[test]
fn a_pure_noise_window_is_not_accepted_and_a_textured_one_is() {
    let (w, h) = (160, 60);
    let flat = ColorImage::from_planes(w, h, std::array::from_fn(|_| vec![128.0; w * h])).unwrap();
    let (l, r) = (with_noise(&flat, 2.0, 1), with_noise(&flat, 2.0, 2));
    let cfg = MatchConfig {
        max_disparity: Some(30),
        ..MatchConfig::default()
    };
    let rect = Rect::new(70, 15, 32, 32);
    let noise = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let m = noise.match_window(rect, None).unwrap();
    assert!(m.possibility.0 < cfg.accept && !m.accepted, "{m:?}");
    assert!(noise.contrast(rect).unwrap() < texture::NOISE_CONTRAST);
    // One estimate per colour channel, each of sigma 2.
    let estimate = noise.noise_sigma().unwrap();
    for sigma in estimate {
        assert!((sigma / 2.0 - 1.0).abs() < 0.15, "{sigma}");
    }
    // Once estimated, the matcher keeps its estimate; a fresh one takes a stream's, and then
    // weighs the same window's contrast against it: at a tenth of the noise it is no longer
    // noise.
    assert!(!noise.reuse_noise_sigma([0.2; 3]));
    assert_eq!(noise.noise_sigma(), Some(estimate));
    let handed = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    assert!(handed.reuse_noise_sigma([0.2; 3]));
    assert_eq!(handed.noise_sigma(), Some([0.2; 3]));
    assert!(handed.contrast(rect).unwrap() > texture::FULL_CONTRAST);

    let (tl, tr) = blocky_pair(w, h, 9);
    let (tl, tr) = (with_noise(&tl, 2.0, 3), with_noise(&tr, 2.0, 4));
    let textured = StereoMatcher::new(&tl, &tr, None, cfg).unwrap();
    let t = textured.match_window(rect, None).unwrap();
    assert!(t.accepted && (t.disparity - 9.0).abs() < 0.5, "{t:?}");
    assert!(t.contrast.unwrap() > texture::FULL_CONTRAST, "{t:?}");
    assert!(t.possibility.0 > 0.9, "{t:?}");
}

/// On the synthetic maritime scene (seed 1, 640 x 480, as `eval stereo` sees it): two
/// windows of clear sky (ground truth 0, a smooth vertical gradient, soft clouds and sensor
/// noise) that the voting matcher answered wrongly at 2.5-2.9 px and accepted without the
/// texture term (and the centre's support) are no longer accepted, and the window's own ZNCC
/// peak, which sees the clouds, answers them within 1 px of the truth.
#[test]
fn sky_windows_of_the_synthetic_scene_are_no_longer_accepted() {
    let scene = crate::synthetic::generate(&crate::synthetic::SceneConfig {
        seed: 1,
        width: 640,
        height: 480,
        ..crate::synthetic::SceneConfig::default()
    })
    .unwrap();
    let cfg = MatchConfig {
        max_disparity: Some(112),
        ..MatchConfig::default()
    };
    let with = StereoMatcher::new(&scene.left, &scene.right, None, cfg).unwrap();
    let bare = StereoMatcher::new(&scene.left, &scene.right, None, without_texture(cfg)).unwrap();
    for rect in [Rect::new(426, 120, 107, 120), Rect::new(512, 96, 128, 96)] {
        let (m, b) = (
            with.match_window(rect, None).unwrap(),
            bare.match_window(rect, None).unwrap(),
        );
        assert!(b.accepted && b.disparity > 2.0, "{b:?}");
        assert!(!m.accepted && m.possibility.0 < cfg.accept, "{m:?}");
        assert!(m.contrast.unwrap() < texture::NOISE_CONTRAST, "{m:?}");
        assert!(m.disparity.abs() <= 1.0, "{m:?}");
    }
}

/// A window at the left border can only answer disparity 0 there. That is the range's own near
/// end, not a cut: on a textured pair without shift the votes' support of 0 is the possibility
/// at x = 0 (the range edge, which no scan could look beyond, still withholds acceptance), while
/// an answer at the border's cut further right gets none.
#[test]
fn an_answer_at_zero_on_the_left_border_is_not_cut() {
    let (l, r) = shifted_pair(120, 40, 0);
    let cfg = MatchConfig {
        max_disparity: Some(20),
        ..MatchConfig::default()
    };
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let at_border = m.match_window(Rect::new(0, 10, 40, 20), None).unwrap();
    assert!(
        at_border.disparity.abs() < 0.5 && at_border.possibility.0 > 0.5,
        "{at_border:?}"
    );
    assert!(at_border.at_range_edge && !at_border.accepted, "{at_border:?}");
    let (l, r) = shifted_pair(120, 40, 9);
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let cut = m.match_window(Rect::new(9, 10, 30, 20), None).unwrap();
    assert!(
        cut.disparity >= 8.0 && cut.possibility.0 == 0.0 && !cut.accepted,
        "{cut:?}"
    );
}

#[test]
fn every_method_finds_a_pure_shift() {
    let (l, r) = shifted_pair(120, 40, 9);
    let cfg = MatchConfig {
        max_disparity: Some(20),
        ..MatchConfig::default()
    };
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let rect = Rect::new(50, 10, 24, 20);
    for method in MatchMethod::ALL {
        let got = m.match_with(method, rect, None).unwrap();
        assert!((got.disparity - 9.0).abs() < 0.05, "{method}: {}", got.disparity);
        assert_eq!(got.match_rect.x, 41);
    }
    let c = m.match_with(MatchMethod::Combined, rect, None).unwrap();
    assert_eq!(c.agree, Some(true));
    assert!(c.winner.is_some());
}

#[test]
fn a_narrowed_range_finds_a_shift_inside_it_and_flags_one_beyond_it() {
    let (l, r) = shifted_pair(120, 40, 9);
    let cfg = MatchConfig {
        max_disparity: Some(40),
        reject_range_edge: false,
        ..MatchConfig::default()
    };
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let rect = Rect::new(60, 10, 24, 20);
    for method in MatchMethod::ALL {
        let full = m.match_with(method, rect, None).unwrap();
        let narrowed = m.match_in(method, rect, None, 14).unwrap();
        assert!(
            (narrowed.disparity - full.disparity).abs() < 0.05,
            "{method}: {narrowed:?} vs {full:?}"
        );
        assert!(!narrowed.at_range_edge, "{method}");
        // A range that ends on the shift is flagged at its edge, even with the check off.
        let edge = m.match_in(method, rect, None, 9).unwrap();
        assert!(edge.at_range_edge && !edge.accepted, "{method}: {edge:?}");
    }
    // A range that stops short of the shift can give a confident wrong match inside it (on
    // this texture voting finds d = 1 with most votes): why the tracker takes a narrowed
    // match only inside the window around the last disparity.
    let short = m.match_in(MatchMethod::Voting, rect, None, 5).unwrap();
    assert!(short.accepted && short.disparity < 5.0, "{short:?}");
    // The public call never widens the matcher's range.
    assert!(m.match_window_up_to(rect, None, 1000).unwrap().disparity < 41.0);
}

/// The inverse search pair by pair, as section 10 states it: the reference of the packed,
/// shared search of [`inverse::scan`].
fn reference_scan(m: &StereoMatcher, rect: Rect) -> inverse::InverseScan {
    let c = &m.config;
    let g = c.inverse_grid.min(rect.w).min(rect.h);
    let grid = Grid { dv: g, dh: g };
    let local = Rect::new(0, 0, rect.w, rect.h);
    let mut out = inverse::InverseScan {
        best: Vec::new(),
        displacement: Vec::new(),
    };
    for (_, cand) in m.candidates(rect) {
        let (mut per_sub, mut moved) = (Vec::new(), 0.0);
        for (_, sub) in grid.cells(local) {
            let r = Rect::new(cand.x + sub.x, cand.y + sub.y, sub.w, sub.h);
            let fe = m.right.features(r, c.domain, FREQUENCY_SIZE).unwrap();
            let (mut dmin, mut at) = (f64::INFINITY, (sub.x, sub.y));
            for oy in (0..=rect.h - sub.h).step_by(c.inverse_stride) {
                for ox in (0..=rect.w - sub.w).step_by(c.inverse_stride) {
                    let l = Rect::new(rect.x + ox, rect.y + oy, sub.w, sub.h);
                    let fl = m.left.features(l, c.domain, FREQUENCY_SIZE).unwrap();
                    let d = 1.0 - cosine(&fl.0, &fe.0);
                    if d < dmin {
                        (dmin, at) = (d, (ox, oy));
                    }
                }
            }
            per_sub.push(dmin);
            moved += (at.0 as f64 - sub.x as f64).abs() + (at.1 as f64 - sub.y as f64).abs();
        }
        out.best.push(per_sub);
        out.displacement.push(moved);
    }
    out
}

/// The fast inverse search against [`reference_scan`] on `rects`: the same positions, the
/// same distances up to summation order (< 1e-12), and the same decision.
fn check_inverse_against_reference(l: &ColorImage, r: &ColorImage, cfg: MatchConfig, rects: &[Rect]) {
    let m = StereoMatcher::new(l, r, None, cfg).unwrap();
    for &rect in rects {
        let max_d = m.max_disparity();
        let fast = inverse::scan(&m, rect, max_d, &m.tables(MatchMethod::Inverse, rect, max_d).unwrap()).unwrap();
        let slow = reference_scan(&m, rect);
        assert_eq!(fast.displacement, slow.displacement, "{rect}");
        assert_eq!(fast.best.len(), slow.best.len(), "{rect}");
        for (f, s) in fast.best.iter().flatten().zip(slow.best.iter().flatten()) {
            assert!((f - s).abs() < 1e-12, "{rect}: {f} vs {s}");
        }
        for session in [None, Some(0.05)] {
            let got = m.match_with(MatchMethod::Inverse, rect, session).unwrap();
            let want = m
                .inverse_decision(rect, &slow, session)
                .flag_range_edge(m.max_disparity.min(rect.x));
            assert_eq!(got, want, "{rect}");
        }
    }
}

#[test]
fn inverse_search_equals_the_pairwise_reference() {
    let (l, r) = shifted_pair(150, 80, 7);
    let rects = [
        Rect::new(70, 6, 32, 32),
        // Odd sides: sub-samples of two sizes.
        Rect::new(45, 20, 27, 23),
        // Near the left border: fewer candidates than the range.
        Rect::new(6, 40, 20, 16),
    ];
    let cfg = MatchConfig {
        max_disparity: Some(40),
        sigma0: Sigma0::Auto,
        ..MatchConfig::default()
    };
    check_inverse_against_reference(&l, &r, cfg, &rects);
    let coarse = MatchConfig {
        inverse_grid: 3,
        inverse_stride: 3,
        ..cfg
    };
    check_inverse_against_reference(&l, &r, coarse, &rects);
    let hybrid = MatchConfig {
        domain: Domain::Hybrid,
        inverse_stride: 4,
        max_disparity: Some(12),
        ..cfg
    };
    check_inverse_against_reference(&l, &r, hybrid, &rects[1..]);
}

#[test]
fn inverse_search_equals_the_pairwise_reference_on_a_synthetic_scene() {
    let scene = crate::synthetic::generate(&crate::synthetic::SceneConfig {
        width: 200,
        height: 120,
        ..Default::default()
    })
    .unwrap();
    let cfg = MatchConfig {
        max_disparity: Some(48),
        sigma0: Sigma0::Fixed(PAPER_SIGMA0),
        ..MatchConfig::default()
    };
    let mut rects: Vec<Rect> = scene.objects.iter().map(|o| o.rect_left).collect();
    rects.push(Rect::new(100, 40, 40, 40));
    let rects: Vec<Rect> = rects
        .into_iter()
        .filter(|r| r.w >= 4 && r.h >= 4 && r.w <= 48 && r.h <= 48 && r.right() <= 200 && r.bottom() <= 120)
        .collect();
    assert!(!rects.is_empty());
    check_inverse_against_reference(&scene.left, &scene.right, cfg, &rects);
}

#[test]
fn eq21_on_hand_values_and_paper_sigma0_saturates() {
    assert!((match_possibility(0.1, 0.1).0 - (-0.5f64).exp()).abs() < 1e-12);
    // Note 1: with sigma0 = 10, any cosine distance in [0, 2] gives P >= 0.98.
    assert!(match_possibility(2.0, PAPER_SIGMA0).0 >= 0.98);
}

#[test]
fn windows_outside_and_size_mismatch_are_errors() {
    let (l, r) = shifted_pair(60, 30, 3);
    let m = StereoMatcher::new(&l, &r, None, MatchConfig::default()).unwrap();
    assert!(matches!(
        m.match_window(Rect::new(50, 0, 20, 10), None),
        Err(Error::WindowOutside { .. })
    ));
    let small = ColorImage::filled(10, 10, [0.0; 3]);
    assert!(matches!(
        StereoMatcher::new(&l, &small, None, MatchConfig::default()),
        Err(Error::SizeMismatch { .. })
    ));
}

/// The period along the rows of [`checker_pair`]'s squares (two squares).
const CHECKER_PERIOD: usize = 24;

/// A checker of 12 px squares (grey 60 and 190) over the scene columns `checker`, hashed
/// texture elsewhere, seen by a left view and a right one `d` pixels further along the scene.
fn checker_pair(w: usize, h: usize, d: usize, checker: std::ops::Range<usize>) -> (ColorImage, ColorImage) {
    let (tex, _) = shifted_pair(w + d, h, 0);
    let square = CHECKER_PERIOD / 2;
    let scene = |x: usize, y: usize, c: usize| -> f32 {
        if checker.contains(&x) {
            if (x / square + y / square).is_multiple_of(2) {
                60.0
            } else {
                190.0
            }
        } else {
            tex.plane(c)[y * (w + d) + x]
        }
    };
    let view = |shift: usize| {
        let planes = std::array::from_fn(|c| (0..w * h).map(|i| scene(i % w + shift, i / w, c)).collect());
        ColorImage::from_planes(w, h, planes).unwrap()
    };
    (view(0), view(d))
}

/// A window inside a checker that fills the image repeats within the range (periods at 6, 30,
/// 54 and 78 px): its cost curve has equal peaks a period apart, nothing in any support breaks
/// the period, so the match is ambiguous by construction and not accepted, whatever the votes
/// say.
#[test]
fn a_window_on_a_pattern_repeating_everywhere_is_not_accepted() {
    let (w, h, d) = (320, 80, 30);
    let (l, r) = checker_pair(w, h, d, 0..w + d);
    let cfg = MatchConfig {
        max_disparity: Some(80),
        ..MatchConfig::default()
    };
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    let rect = Rect::new(180, 24, 32, 32);
    let own = ambiguity::period::period(&m.self_curve(rect, 80)).unwrap();
    assert_eq!(own.lag, CHECKER_PERIOD, "{own:?}");
    let got = m.match_window(rect, None).unwrap();
    assert!(!got.accepted && got.possibility.0 < 0.05, "{got:?}");
    assert!(got.margin.is_some_and(|m| m < 0.05), "{got:?}");
    // The same window on a random texture is no period's.
    let (l, r) = shifted_pair(w, h, d);
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    assert_eq!(ambiguity::period::period(&m.self_curve(rect, 80)), None);
}

/// The same window where the checker ends a period beside it (texture beyond): the window alone
/// still repeats within the range, a support widened along its row reaches the texture, which
/// matches at the true disparity only: it answers the truth.
#[test]
fn a_break_in_the_support_lets_a_periodic_window_decide() {
    let (w, h, d) = (320, 80, 30);
    let rect = Rect::new(180, 24, 32, 32);
    // The checker covers the window and one period to its left, in scene columns.
    let (l, r) = checker_pair(w, h, d, rect.x - CHECKER_PERIOD - 4..rect.right() + 4);
    let cfg = MatchConfig {
        max_disparity: Some(80),
        ..MatchConfig::default()
    };
    let m = StereoMatcher::new(&l, &r, None, cfg).unwrap();
    assert!(ambiguity::period::period(&m.self_curve(rect, 80)).is_some());
    let got = m.match_window(rect, None).unwrap();
    assert!((got.disparity - d as f64).abs() < 1.0, "{got:?}");
}
