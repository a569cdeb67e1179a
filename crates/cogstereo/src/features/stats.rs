//! The four statistics of Eq. 7-10 on one matrix, shared by both domains.

use crate::Rect;
use serde::{Deserialize, Serialize};

/// `[mean, std, sigma_u, sigma_v]` of one matrix (Eq. 11).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MatrixStats {
    /// Eq. 7.
    pub mean: f64,
    /// Eq. 8, population standard deviation.
    pub std: f64,
    /// Eq. 9: intensity-weighted spread of the column coordinate about the weighted centroid.
    pub sigma_u: f64,
    /// Eq. 10: the same for the row coordinate.
    pub sigma_v: f64,
}

impl MatrixStats {
    pub fn to_array(self) -> [f64; 4] {
        [self.mean, self.std, self.sigma_u, self.sigma_v]
    }
}

/// Raw sums of a matrix over a window: count and the sums of I, I^2, I*u, I*u^2, I*v, I*v^2,
/// with (u, v) the coordinates used for the spreads. Eq. 7-10 follow from these alone, which is
/// what lets summed-area tables compute them in O(1) (see [`super::integral`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moments {
    pub n: f64,
    pub s: f64,
    pub s2: f64,
    pub su: f64,
    pub suu: f64,
    pub sv: f64,
    pub svv: f64,
}

impl Moments {
    /// Accumulates one value at coordinates (u, v).
    #[inline]
    pub fn add(&mut self, value: f64, u: f64, v: f64) {
        self.n += 1.0;
        self.s += value;
        self.s2 += value * value;
        self.su += value * u;
        self.suu += value * u * u;
        self.sv += value * v;
        self.svv += value * v * v;
    }

    /// The same values' moments in coordinates moved by `(du, dv)` (u' = u + du, v' = v + dv):
    /// what lets the moments of a grid's cells, each in its own coordinates, add up to the whole's.
    pub fn offset(&self, du: f64, dv: f64) -> Self {
        Self {
            n: self.n,
            s: self.s,
            s2: self.s2,
            su: self.su + du * self.s,
            suu: self.suu + 2.0 * du * self.su + du * du * self.s,
            sv: self.sv + dv * self.s,
            svv: self.svv + 2.0 * dv * self.sv + dv * dv * self.s,
        }
    }

    /// Accumulates the moments of disjoint values in the same coordinates.
    pub fn merge(&mut self, other: &Moments) {
        self.n += other.n;
        self.s += other.s;
        self.s2 += other.s2;
        self.su += other.su;
        self.suu += other.suu;
        self.sv += other.sv;
        self.svv += other.svv;
    }

    /// Eq. 7-10. A matrix that sums to zero has no centroid: its spreads are 0, never NaN.
    pub fn stats(&self) -> MatrixStats {
        if self.n <= 0.0 {
            return MatrixStats::default();
        }
        let mean = self.s / self.n;
        let std = (self.s2 / self.n - mean * mean).max(0.0).sqrt();
        let (sigma_u, sigma_v) = if self.s.abs() > f64::EPSILON * self.s2.sqrt().max(1.0) {
            let uc = self.su / self.s;
            let vc = self.sv / self.s;
            // sum I (u - uc)^2 = sum I u^2 - uc^2 sum I; clamp tiny negatives from rounding.
            let su2 = (self.suu / self.s - uc * uc).max(0.0);
            let sv2 = (self.svv / self.s - vc * vc).max(0.0);
            (su2.sqrt(), sv2.sqrt())
        } else {
            (0.0, 0.0)
        };
        MatrixStats {
            mean,
            std,
            sigma_u,
            sigma_v,
        }
    }
}

/// Rows summed side by side in [`matrix_stats`]: each row keeps its own sequential sums, so the
/// result is the same as one row at a time, but the four rows' additions do not wait on each other.
const ROWS_AT_ONCE: usize = 4;

/// Sums of [`ROWS_AT_ONCE`] rows side by side: I, I^2, I*u, I*u^2.
#[derive(Clone, Copy, Default)]
pub struct RowSums {
    s: [f64; ROWS_AT_ONCE],
    s2: [f64; ROWS_AT_ONCE],
    su: [f64; ROWS_AT_ONCE],
    suu: [f64; ROWS_AT_ONCE],
}

/// Coordinates of up to this many columns stay on the stack in [`region_moments`].
const STACK_COLUMNS: usize = 64;

/// Statistics of a row-major `width` x `height` matrix of non-negative values, with column and row
/// coordinates given by `coord_u(col)` and `coord_v(row)`.
pub fn matrix_stats<T: MomentValue>(
    values: &[T],
    width: usize,
    height: usize,
    coord_u: impl Fn(usize) -> f64,
    coord_v: impl Fn(usize) -> f64,
) -> MatrixStats {
    region_moments(values, width, Rect::new(0, 0, width, height), coord_u, coord_v).stats()
}

/// The [`Moments`] of the `rect` part of a row-major matrix `stride` values wide, with coordinates
/// `coord_u(col)` and `coord_v(row)` counted from the region's corner. The caller keeps `rect`
/// inside the matrix.
pub fn region_moments<T: MomentValue>(
    values: &[T],
    stride: usize,
    rect: Rect,
    coord_u: impl Fn(usize) -> f64,
    coord_v: impl Fn(usize) -> f64,
) -> Moments {
    let (width, height) = (rect.w, rect.h);
    let mut stack = [0.0f64; STACK_COLUMNS];
    let heap: Vec<f64>;
    let us: &[f64] = if width <= STACK_COLUMNS {
        for (u, c) in stack.iter_mut().take(width).enumerate() {
            *c = coord_u(u);
        }
        &stack[..width]
    } else {
        heap = (0..width).map(coord_u).collect();
        &heap
    };
    let mut m = Moments::default();
    // Sums per row first: fewer multiplications and better rounding; then the rows in order.
    let mut row = 0;
    while row < height {
        let n = ROWS_AT_ONCE.min(height - row);
        let r = T::row_sums(values, stride, Rect::new(rect.x, rect.y + row, width, n), us);
        for i in 0..n {
            let (s, s2, su, suu) = (r.s[i], r.s2[i], r.su[i], r.suu[i]);
            let v = coord_v(row + i);
            m.n += width as f64;
            m.s += s;
            m.s2 += s2;
            m.su += su;
            m.suu += suu;
            m.sv += s * v;
            m.svv += s * v * v;
        }
        row += n;
    }
    m
}

/// Values whose moments [`region_moments`] takes: the time matrices' `f32`, the spectra's `f64`.
pub trait MomentValue: Copy + Into<f64> {
    /// The sums of up to [`ROWS_AT_ONCE`] rows (`rect.h`) of a matrix `stride` wide, with column
    /// coordinates `us`.
    fn row_sums(values: &[Self], stride: usize, rect: Rect, us: &[f64]) -> RowSums;
}

/// The sums of one to [`ROWS_AT_ONCE`] rows, each field one register of the rows side by side;
/// each row's sums run over its columns in order, as a row alone would.
#[inline(always)]
fn row_sums_body<T: Copy + Into<f64>>(values: &[T], stride: usize, rect: Rect, us: &[f64]) -> RowSums {
    let mut r = RowSums::default();
    let line = |y: usize| {
        let start = (rect.y + y) * stride + rect.x;
        &values[start..start + rect.w]
    };
    if rect.h == ROWS_AT_ONCE {
        let (a, b, c, d) = (line(0), line(1), line(2), line(3));
        for (x, &u) in us.iter().enumerate() {
            let vals: [f64; ROWS_AT_ONCE] = [a[x].into(), b[x].into(), c[x].into(), d[x].into()];
            for (i, val) in vals.into_iter().enumerate() {
                r.s[i] += val;
                r.s2[i] += val * val;
                r.su[i] += val * u;
                r.suu[i] += val * u * u;
            }
        }
    } else {
        for i in 0..rect.h.min(ROWS_AT_ONCE) {
            for (&u, &val) in us.iter().zip(line(i)) {
                let val: f64 = val.into();
                r.s[i] += val;
                r.s2[i] += val * val;
                r.su[i] += val * u;
                r.suu[i] += val * u * u;
            }
        }
    }
    r
}

/// [`MomentValue`] for `$t`, its row sums compiled for AVX2 where the CPU has it.
macro_rules! moment_value {
    ($t:ty, $kernel:ident) => {
        crate::avx2_dispatch! {
            fn $kernel(values: &[$t], stride: usize, rect: Rect, us: &[f64]) -> RowSums {
                row_sums_body(values, stride, rect, us)
            }
        }

        impl MomentValue for $t {
            fn row_sums(values: &[Self], stride: usize, rect: Rect, us: &[f64]) -> RowSums {
                $kernel(values, stride, rect, us)
            }
        }
    };
}

moment_value!(f32, row_sums_f32);
moment_value!(f64, row_sums_f64);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_matrix_has_zero_std_and_uniform_spread() {
        let n = 7;
        let values = vec![3.0f32; n * n];
        let s = matrix_stats(&values, n, n, |u| u as f64, |v| v as f64);
        assert!((s.mean - 3.0).abs() < 1e-12);
        assert!(s.std.abs() < 1e-12);
        // Spread of a uniform distribution over 0..n-1: sqrt((n^2 - 1) / 12).
        let expected = (((n * n - 1) as f64) / 12.0).sqrt();
        assert!((s.sigma_u - expected).abs() < 1e-12);
        assert!((s.sigma_v - expected).abs() < 1e-12);
    }

    #[test]
    fn cells_moments_offset_and_merged_equal_the_whole() {
        let (w, h) = (11, 9);
        let values: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 23) as f32 + 0.5).collect();
        let coord = |i: usize| i as f64;
        let whole = region_moments(&values, w, Rect::new(0, 0, w, h), coord, coord);
        let mut merged = Moments::default();
        for r in [Rect::new(0, 0, 4, 9), Rect::new(4, 0, 7, 5), Rect::new(4, 5, 7, 4)] {
            let local = region_moments(&values, w, r, coord, coord);
            merged.merge(&local.offset(r.x as f64, r.y as f64));
        }
        let (a, b) = (whole.stats().to_array(), merged.stats().to_array());
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12 * x.abs().max(1.0), "{a:?} vs {b:?}");
        }
        assert_eq!(whole.n, merged.n);
    }

    #[test]
    fn zero_matrix_gives_zero_spreads_not_nan() {
        let s = matrix_stats(&[0.0f32; 16], 4, 4, |u| u as f64, |v| v as f64);
        assert_eq!(s.to_array(), [0.0; 4]);
    }

    #[test]
    fn hand_computed_two_by_two() {
        // [[0, 1], [2, 3]]: mean 1.5, std sqrt(1.25); uc = (1 + 3)/6, vc = (2 + 3)/6.
        let s = matrix_stats(&[0.0f32, 1.0, 2.0, 3.0], 2, 2, |u| u as f64, |v| v as f64);
        assert!((s.mean - 1.5).abs() < 1e-12);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
        let uc: f64 = 4.0 / 6.0;
        let su = ((1.0 + 3.0) / 6.0 - uc * uc).sqrt();
        assert!((s.sigma_u - su).abs() < 1e-12);
        let vc: f64 = 5.0 / 6.0;
        let sv = ((2.0 + 3.0) / 6.0 - vc * vc).sqrt();
        assert!((s.sigma_v - sv).abs() < 1e-12);
    }
}
