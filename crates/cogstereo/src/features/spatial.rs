//! Time-domain features (section 6, Eq. 2-11): Gaussian smoothing (zero order) and the Sobel
//! gradient magnitude (first order) of each colour channel, then Eq. 7-10 on each of the six
//! matrices.

use super::stats::{matrix_stats, MatrixStats};
use super::{DOMAIN_LEN, MATRICES_PER_DOMAIN, STATS_PER_MATRIX};
use crate::image::{ColorImage, CHANNELS};

/// Eq. 2 is separable: `[1 2 1] / 4` along each axis gives the 3x3 kernel `/ 16`.
const SMOOTH_TAP: [f32; 3] = [0.25, 0.5, 0.25];
/// Eq. 4 and 5 factor into a smoothing `[1 2 1]` and a difference `[1 0 -1]`.
pub const SOBEL_SMOOTH: [f32; 3] = [1.0, 2.0, 1.0];
pub const SOBEL_DIFF: [f32; 3] = [1.0, 0.0, -1.0];

/// OpenCV's default border, reflect-101 (`gfedcb|abcdefgh|gfedcba`): the index of `i` in `0..n`.
#[inline]
pub fn reflect101(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    // Inside, or one step outside (every 3x3 filter asks): no division.
    if (0..n as isize).contains(&i) {
        return i as usize;
    }
    if i == -1 {
        return 1;
    }
    if i == n as isize {
        return n - 2;
    }
    let n = n as isize;
    let period = 2 * (n - 1);
    let mut i = i.rem_euclid(period);
    if i >= n {
        i = period - i;
    }
    i as usize
}

/// One row correlated with a 3-tap kernel, reflect-101 at both ends. The interior is one loop over
/// three shifted slices, which the compiler vectorises.
#[inline(always)]
fn row_pass(row: &[f32], k: [f32; 3], out: &mut [f32]) {
    let w = row.len();
    if w == 1 {
        out[0] = row[0] * (k[0] + k[1] + k[2]);
        return;
    }
    out[0] = k[0] * row[1] + k[1] * row[0] + k[2] * row[1];
    for (((o, a), b), c) in out[1..w - 1]
        .iter_mut()
        .zip(&row[..w - 2])
        .zip(&row[1..w - 1])
        .zip(&row[2..])
    {
        *o = k[0] * a + k[1] * b + k[2] * c;
    }
    out[w - 1] = k[0] * row[w - 2] + k[1] * row[w - 1] + k[2] * row[w - 2];
}

/// Three rows combined with a 3-tap kernel: the column pass of a separable filter.
#[inline(always)]
fn column_pass(up: &[f32], mid: &[f32], down: &[f32], k: [f32; 3], out: &mut [f32]) {
    for (((o, a), b), c) in out.iter_mut().zip(up).zip(mid).zip(down) {
        *o = k[0] * a + k[1] * b + k[2] * c;
    }
}

/// The row passes of one kernel over the rows a column pass needs, three rows at a time: the
/// filters stream through a plane instead of writing a whole intermediate plane.
struct RowRing {
    k: [f32; 3],
    rows: [Vec<f32>; 3],
    /// The source row each slot holds (`usize::MAX`: none).
    held: [usize; 3],
}

impl RowRing {
    fn new(width: usize, k: [f32; 3]) -> Self {
        Self {
            k,
            rows: std::array::from_fn(|_| vec![0.0; width]),
            held: [usize::MAX; 3],
        }
    }

    /// The slots holding the row passes of source rows `up`, `y`, `down` (reflect-101 around `y`).
    /// Inlined into the filters so that it is compiled for AVX2 with them.
    #[inline(always)]
    fn slots(&mut self, src: &[f32], width: usize, height: usize, y: usize) -> [usize; 3] {
        let want = [
            reflect101(y as isize - 1, height),
            y,
            reflect101(y as isize + 1, height),
        ];
        let mut slots = [usize::MAX; 3];
        for (slot, &r) in slots.iter_mut().zip(&want) {
            if let Some(i) = self.held.iter().position(|&h| h == r) {
                *slot = i;
            }
        }
        for (j, &r) in want.iter().enumerate() {
            if slots[j] != usize::MAX {
                continue;
            }
            // A slot no wanted row uses.
            let free = (0..3).find(|i| !slots.contains(i)).unwrap_or(j);
            row_pass(&src[r * width..(r + 1) * width], self.k, &mut self.rows[free]);
            self.held[free] = r;
            slots[j] = free;
        }
        slots
    }
}

/// Planes of at most this many pixels (a standard 32 x 32 sample has 1,024) are filtered whole,
/// in two passes over the flat plane ([`separable3_flat`]); larger ones stream through a ring of
/// rows ([`separable3_rows`]), which keeps the working set in cache.
const FLAT_FILTER_PIXELS: usize = 64 * 64;

/// Correlates a row-major plane with a separable 3-tap kernel (`kx` along rows, `ky` along
/// columns), reflect-101 at the borders. Both paths give bit-identical values.
pub fn separable3(src: &[f32], width: usize, height: usize, kx: [f32; 3], ky: [f32; 3]) -> Vec<f32> {
    if width * height <= FLAT_FILTER_PIXELS && width >= 2 && height >= 2 {
        separable3_flat(src, width, height, kx, ky)
    } else {
        separable3_rows(src, width, height, kx, ky)
    }
}

crate::avx2_dispatch! {
    /// [`separable3`] streaming through a ring of row passes.
    fn separable3_rows(src: &[f32], width: usize, height: usize, kx: [f32; 3], ky: [f32; 3]) -> Vec<f32> {
        // Each row is made in a buffer of one row and appended: the plane is written once,
        // never zeroed first.
        let mut out = Vec::with_capacity(width * height);
        let mut ring = RowRing::new(width, kx);
        let mut dst = vec![0.0f32; width];
        for y in 0..height {
            let [a, b, c] = ring.slots(src, width, height, y);
            column_pass(&ring.rows[a], &ring.rows[b], &ring.rows[c], ky, &mut dst);
            out.extend_from_slice(&dst);
        }
        out
    }
}

crate::avx2_dispatch! {
    /// [`separable3`] of a small plane (at least 2 x 2): the row pass as one loop over the flat
    /// plane, its first and last column of each row redone with the reflected neighbour; then the
    /// column pass as one loop over three planes shifted by a row, the first and last rows redone.
    /// A 32-pixel row is too short for per-row loops to fill the vector lanes. Each value is the
    /// same expression as in [`row_pass`] and [`column_pass`].
    fn separable3_flat(src: &[f32], width: usize, height: usize, kx: [f32; 3], ky: [f32; 3]) -> Vec<f32> {
        let (w, n) = (width, width * height);
        let mut rows = vec![0.0f32; n];
        column_pass(&src[..n - 2], &src[1..n - 1], &src[2..n], kx, &mut rows[1..n - 1]);
        for (y, r) in rows.chunks_exact_mut(w).enumerate() {
            let s = &src[y * w..(y + 1) * w];
            r[0] = kx[0] * s[1] + kx[1] * s[0] + kx[2] * s[1];
            r[w - 1] = kx[0] * s[w - 2] + kx[1] * s[w - 1] + kx[2] * s[w - 2];
        }
        let mut out = vec![0.0f32; n];
        column_pass(&rows[..n - 2 * w], &rows[w..n - w], &rows[2 * w..], ky, &mut out[w..n - w]);
        // Row -1 is row 1 and row h is row h - 2 (reflect-101).
        column_pass(&rows[w..2 * w], &rows[..w], &rows[w..2 * w], ky, &mut out[..w]);
        let last = (height - 1) * w;
        column_pass(&rows[last - w..last], &rows[last..], &rows[last - w..last], ky, &mut out[last..]);
        out
    }
}

/// Eq. 2: 3x3 Gaussian `/16` of one channel.
pub fn smooth(src: &[f32], width: usize, height: usize) -> Vec<f32> {
    separable3(src, width, height, SMOOTH_TAP, SMOOTH_TAP)
}

/// Eq. 4-6: L2 norm of the two Sobel responses of a (smoothed) channel.
pub fn sobel_magnitude(src: &[f32], width: usize, height: usize) -> Vec<f32> {
    if width * height <= FLAT_FILTER_PIXELS && width >= 2 && height >= 2 {
        let (gh, gv) = sobel_responses(src, width, height);
        magnitude(&gh, &gv)
    } else {
        sobel_magnitude_rows(src, width, height)
    }
}

/// C_h and C_v of Eq. 4-5 (C_h differentiates across rows, C_v across columns).
pub fn sobel_responses(src: &[f32], width: usize, height: usize) -> (Vec<f32>, Vec<f32>) {
    (
        separable3(src, width, height, SOBEL_SMOOTH, SOBEL_DIFF),
        separable3(src, width, height, SOBEL_DIFF, SOBEL_SMOOTH),
    )
}

crate::avx2_dispatch! {
    /// Eq. 6 on two whole responses.
    pub fn magnitude(gh: &[f32], gv: &[f32]) -> Vec<f32> {
        gh.iter().zip(gv).map(|(h, v)| (h * h + v * v).sqrt()).collect()
    }
}

crate::avx2_dispatch! {
    /// [`sobel_magnitude`] of a large plane: both responses stream through the plane together,
    /// one row at a time, and are never stored whole.
    fn sobel_magnitude_rows(src: &[f32], width: usize, height: usize) -> Vec<f32> {
        // C_h differentiates across rows, C_v across columns.
        // Each row is made in a buffer of one row and appended, as in `separable3_rows`.
        let mut out = Vec::with_capacity(width * height);
        let mut h_ring = RowRing::new(width, SOBEL_SMOOTH);
        let mut v_ring = RowRing::new(width, SOBEL_DIFF);
        let (mut dst, mut gv) = (vec![0.0f32; width], vec![0.0f32; width]);
        for y in 0..height {
            let [a, b, c] = h_ring.slots(src, width, height, y);
            column_pass(&h_ring.rows[a], &h_ring.rows[b], &h_ring.rows[c], SOBEL_DIFF, &mut dst);
            let [a, b, c] = v_ring.slots(src, width, height, y);
            column_pass(&v_ring.rows[a], &v_ring.rows[b], &v_ring.rows[c], SOBEL_SMOOTH, &mut gv);
            for (h, v) in dst.iter_mut().zip(&gv) {
                *h = (*h * *h + v * v).sqrt();
            }
            out.extend_from_slice(&dst);
        }
        out
    }
}

/// The six time-domain matrices `[R0, G0, B0, R1, G1, B1]` (Eq. 3 and 6) of an image, a grey
/// image's equal ones stored once: its channels are filtered once, `R0 = G0 = B0` and
/// `R1 = G1 = B1`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeMatrices {
    /// The six matrices; of a grey image only the smoothed plane and its gradient.
    stored: Vec<Vec<f32>>,
}

impl TimeMatrices {
    /// The matrices of `img`.
    pub fn of(img: &ColorImage) -> Self {
        let (w, h) = (img.width(), img.height());
        if img.is_grey() {
            let smoothed = smooth(img.plane(0), w, h);
            let grad = sobel_magnitude(&smoothed, w, h);
            return Self {
                stored: vec![smoothed, grad],
            };
        }
        let smoothed: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| smooth(img.plane(c), w, h));
        let grads: [Vec<f32>; CHANNELS] = std::array::from_fn(|c| sobel_magnitude(&smoothed[c], w, h));
        Self {
            stored: smoothed.into_iter().chain(grads).collect(),
        }
    }

    /// The six matrices, in order.
    pub fn all(&self) -> [&[f32]; MATRICES_PER_DOMAIN] {
        let grey = self.stored.len() < MATRICES_PER_DOMAIN;
        std::array::from_fn(|m| self.stored[if grey { m / CHANNELS } else { m }].as_slice())
    }
}

/// The six time-domain matrices `[R0, G0, B0, R1, G1, B1]` (Eq. 3 and 6) of an image, each its
/// own plane ([`TimeMatrices`] keeps a grey image's once).
pub fn time_matrices(img: &ColorImage) -> [Vec<f32>; MATRICES_PER_DOMAIN] {
    TimeMatrices::of(img).all().map(<[f32]>::to_vec)
}

/// Eq. 7-10 on one matrix in sample coordinates (u = column, v = row, from 0).
pub fn time_stats(matrix: &[f32], width: usize, height: usize) -> MatrixStats {
    matrix_stats(matrix, width, height, |u| u as f64, |v| v as f64)
}

/// F1..F24 of an image taken as one sample (filters on the sample itself).
pub fn time_features(img: &ColorImage) -> [f64; DOMAIN_LEN] {
    let (w, h) = (img.width(), img.height());
    let mut out = [0.0; DOMAIN_LEN];
    for (m, matrix) in time_matrices(img).iter().enumerate() {
        let s = time_stats(matrix, w, h).to_array();
        out[m * STATS_PER_MATRIX..(m + 1) * STATS_PER_MATRIX].copy_from_slice(&s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_mirrors_without_repeating_the_edge() {
        assert_eq!(reflect101(-1, 5), 1);
        assert_eq!(reflect101(-2, 5), 2);
        assert_eq!(reflect101(5, 5), 3);
        assert_eq!(reflect101(6, 5), 2);
        assert_eq!(reflect101(0, 1), 0);
        assert_eq!(reflect101(3, 1), 0);
    }

    #[test]
    fn constant_image_has_no_gradient_and_zero_std() {
        let img = ColorImage::filled(9, 6, [10.0, 20.0, 30.0]);
        let f = time_features(&img);
        for c in 0..3 {
            assert!((f[c * 4] - 10.0 * (c + 1) as f64).abs() < 1e-5);
            assert!(f[c * 4 + 1].abs() < 1e-5);
        }
        for m in 3..6 {
            assert!(f[m * 4].abs() < 1e-6, "gradient mean {}", f[m * 4]);
            // A zero matrix has no centroid: spreads are 0, not NaN.
            assert_eq!(f[m * 4 + 2], 0.0);
        }
    }

    #[test]
    fn a_grey_image_has_the_matrices_of_its_planes_filtered_one_by_one() {
        let (w, h) = (23, 17);
        let grey: Vec<f32> = (0..w * h).map(|i| ((i * 37 + i / w * 11) % 256) as f32).collect();
        let img = ColorImage::from_grey(w, h, grey).unwrap();
        assert!(img.is_grey());
        let once = time_matrices(&img);
        for c in 0..CHANNELS {
            let smoothed = smooth(img.plane(c), w, h);
            let grad = sobel_magnitude(&smoothed, w, h);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&once[c]), bits(&smoothed));
            assert_eq!(bits(&once[CHANNELS + c]), bits(&grad));
        }
    }

    proptest::proptest! {
        #[test]
        fn flat_and_streaming_filters_are_bit_identical(w in 2usize..40, h in 2usize..40, seed in 0u32..1000) {
            let src: Vec<f32> = (0..w * h)
                .map(|i| ((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) % 256) as f32)
                .collect();
            for (kx, ky) in [(SMOOTH_TAP, SMOOTH_TAP), (SOBEL_SMOOTH, SOBEL_DIFF), (SOBEL_DIFF, SOBEL_SMOOTH)] {
                proptest::prop_assert_eq!(separable3_flat(&src, w, h, kx, ky), separable3_rows(&src, w, h, kx, ky));
            }
            proptest::prop_assert_eq!(sobel_magnitude(&src, w, h), sobel_magnitude_rows(&src, w, h));
        }
    }

    #[test]
    fn sobel_of_a_ramp_is_eight_times_the_slope() {
        // I = x: Sobel [1 0 -1] x [1 2 1] gives 2 * 4 = 8 per unit slope inside the image.
        let (w, h) = (8, 5);
        let plane: Vec<f32> = (0..w * h).map(|i| (i % w) as f32).collect();
        let g = sobel_magnitude(&plane, w, h);
        assert!((g[2 * w + 3] - 8.0).abs() < 1e-5);
        // At the border, reflect-101 mirrors the ramp: the difference is 0.
        assert!(g[2 * w].abs() < 1e-5);
    }
}
