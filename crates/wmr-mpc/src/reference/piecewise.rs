//! Piecewise polynomial planar curves: the common form of the cubic spline
//! ([`spline`](super::spline)) and the quintic Hermite interpolant
//! ([`hermite`](super::hermite)), evaluated with their first two
//! derivatives by Horner's scheme.

use std::ops::{Add, Mul, Sub};

use nalgebra::Vector2;

use super::lookup::IntervalIndex;

/// Position, first and second derivative of a curve at one parameter value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CurvePoint {
    /// Value.
    pub value: Vector2<f64>,
    /// First derivative with respect to the parameter.
    pub d1: Vector2<f64>,
    /// Second derivative with respect to the parameter.
    pub d2: Vector2<f64>,
}

/// A curve that is a polynomial of degree `K - 1` on each interval between
/// knots: `S(x) = sum_k c_k (x - x_i)^k` on `[x_i, x_{i+1}]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Piecewise<const K: usize> {
    knots: Vec<f64>,
    index: IntervalIndex,
    coefs: Vec<[Vector2<f64>; K]>,
}

impl<const K: usize> Piecewise<K> {
    /// The curve with `coefs[i]` on `[knots[i], knots[i + 1]]` (at least two
    /// knots, increasing).
    pub fn new(knots: &[f64], coefs: Vec<[Vector2<f64>; K]>) -> Self {
        debug_assert_eq!(coefs.len() + 1, knots.len());
        Piecewise {
            knots: knots.to_vec(),
            index: IntervalIndex::new(knots),
            coefs,
        }
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.coefs.len()
    }

    /// `S, S', S''` at `x` (the end pieces continue outside the knots): an
    /// `O(1)` interval lookup, no allocation.
    pub fn eval(&self, x: f64) -> CurvePoint {
        self.eval_on(self.index.interval(&self.knots, x), x)
    }

    /// `S, S', S''` at `x` with the polynomial of interval `i`.
    pub fn eval_on(&self, i: usize, x: f64) -> CurvePoint {
        let c = &self.coefs[i];
        let u = x - self.knots[i];
        // Horner with derivatives: `half` accumulates S'' / 2.
        let (mut v, mut d1, mut half) = (c[K - 1], Vector2::zeros(), Vector2::zeros());
        for k in (0..K - 1).rev() {
            half = half * u + d1;
            d1 = d1 * u + v;
            v = v * u + c[k];
        }
        CurvePoint {
            value: v,
            d1,
            d2: half * 2.0,
        }
    }

    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.coefs
            .iter()
            .all(|c| c.iter().all(|v| v[0].is_finite() && v[1].is_finite()))
    }
}

/// Coefficients, in powers of `x - x_0`, of the quintic on `[x_0, x_0 + h]`
/// with value, first and second derivative `(y0, d0, e0)` at `x_0` and
/// `(y1, d1, e1)` at `x_0 + h`. In `u = (x - x_0) / h` the quintic is
/// `c0 + c1 u + ... + c5 u^5` with `c0 = y0`, `c1 = h d0`, `c2 = h^2 e0 / 2`
/// and, from the three conditions at `u = 1` (`A, B, C` the remainders of
/// value, slope and curvature), `c3 = 10A - 4B + C/2`, `c4 = -15A + 7B - C`,
/// `c5 = 6A - 3B + C/2`.
pub(crate) fn quintic_hermite<T>(y0: T, d0: T, e0: T, y1: T, d1: T, e1: T, h: f64) -> [T; 6]
where
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    let (c0, c1, c2) = (y0, d0 * h, e0 * (0.5 * h * h));
    let a = y1 - c0 - c1 - c2;
    let b = d1 * h - c1 - c2 * 2.0;
    let c = e1 * (h * h) - c2 * 2.0;
    let c3 = a * 10.0 - b * 4.0 + c * 0.5;
    let c4 = b * 7.0 - a * 15.0 - c;
    let c5 = a * 6.0 - b * 3.0 + c * 0.5;
    [
        c0,
        c1 * (1.0 / h),
        c2 * (1.0 / (h * h)),
        c3 * (1.0 / h.powi(3)),
        c4 * (1.0 / h.powi(4)),
        c5 * (1.0 / h.powi(5)),
    ]
}
