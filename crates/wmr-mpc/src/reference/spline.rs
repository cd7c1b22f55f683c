//! Interpolating cubic splines with not-a-knot ends, for planar curves.
//!
//! # The spline
//!
//! Given knots `x_0 < x_1 < ... < x_n` and values `f_i` (here points of the
//! plane), the spline `S` is the cubic on each interval `[x_i, x_{i+1}]`
//! with `S(x_i) = f_i`, `S` twice continuously differentiable, and the
//! *not-a-knot* end conditions: `S'''` is also continuous at `x_1` and
//! `x_{n-1}` (the first two and the last two pieces are one cubic). In the
//! moments `M_i = S''(x_i)`, with `h_i = x_{i+1} - x_i` and
//! `d_i = (f_{i+1} - f_i) / h_i`, continuity of `S'` at the interior knots reads
//!
//! ```text
//! h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),   i = 1 .. n-1
//! ```
//!
//! and not-a-knot at `x_1` is `(M_1 - M_0) / h_0 = (M_2 - M_1) / h_1`, i.e.
//! `M_0 = ((h_0 + h_1) M_1 - h_0 M_2) / h_1` (likewise at the other end).
//! Substituting `M_0` and `M_n` leaves a tridiagonal system in
//! `M_1 .. M_{n-1}` whose first row is `(h_0 + h_1)(h_0 + 2 h_1)/h_1 M_1 +
//! (h_1^2 - h_0^2)/h_1 M_2`: strictly diagonally dominant, since
//! `h_0 + 2 h_1 > |h_1 - h_0|`. It is solved once, without pivoting
//! (Thomas), in `O(n)`. Two knots give the straight segment, three the
//! parabola through the three points (the not-a-knot spline of three
//! points), four or more the system above.
//!
//! # Interpolation error
//!
//! For `f` with a bounded fourth derivative and equal spacing `h`, on one
//! interval write `S = H + E`, with `H` the cubic Hermite interpolant of the
//! values and the *exact* slopes `f'(x_i)`, and `E` the cubic Hermite
//! interpolant of zero values and the slope errors `e_i = S'(x_i) - f'(x_i)`:
//!
//! 1. `f(x) - H(x) = f''''(xi) / 4! (x - x_i)^2 (x - x_{i+1})^2`, at most
//!    `h^4 / 384 |f''''|` (the product is largest, `h^4 / 16`, mid-interval);
//! 2. the Hermite slope basis `h t (1-t)^2` and `-h t^2 (1-t)` (`t` in
//!    `[0, 1]`) sum in absolute value to `h t (1-t) <= h / 4`, so
//!    `|E| <= h / 4 max |e_i|`;
//! 3. in slopes, continuity of `S''` at an interior knot is
//!    `e_{i-1} + 4 e_i + e_{i+1} = rho_i` with the consistency residual
//!    `rho_i = 3 (f_{i+1} - f_{i-1}) / h - (f'_{i-1} + 4 f'_i + f'_{i+1})`.
//!    Taylor expansion about `x_i` to third order with a fourth-order
//!    remainder gives `3 (f_{i+1} - f_{i-1}) / h = 6 f' + h^2 f''' + R_1`,
//!    `|R_1| <= h^3 / 4 |f''''|`, and `f'_{i-1} + 4 f'_i + f'_{i+1} = 6 f' +
//!    h^2 f''' + R_2`, `|R_2| <= h^3 / 3 |f''''|`: the leading terms cancel,
//!    `|rho_i| <= 7/12 h^3 |f''''|`. The system is diagonally dominant by
//!    `4 - 2 = 2`, so `max |e_i| <= 7/24 h^3 |f''''|` (the not-a-knot end rows,
//!    exact for cubics, keep the same order).
//!
//! Together `|f - S| <= (1/384 + 7/96) h^4 |f''''| = 29/384 h^4 |f''''|`: the
//! error falls as `h^4`. The sharp constant is `5/384` (Hall and Meyer,
//! 1976, for the clamped spline). Each derivative costs one power of `h`:
//! the velocity error is `O(h^3)`, the acceleration error `O(h^2)`. For the
//! paper's circle (`|f''''| = R w^4 = 2 m/s^4`) sampled at 10 Hz the bound is
//! `1.5e-5 m`; the unit tests measure the error, its order, and the bound.

use nalgebra::Vector2;

use super::piecewise::Piecewise;

/// A planar interpolating cubic spline with not-a-knot ends.
pub(crate) type Spline = Piecewise<4>;

impl Piecewise<4> {
    /// The spline through `(knots[i], values[i])`. The caller guarantees at
    /// least two knots, strictly increasing, and finite values.
    pub fn not_a_knot(knots: &[f64], values: &[Vector2<f64>]) -> Spline {
        let n = knots.len() - 1;
        debug_assert!(n >= 1 && values.len() == n + 1);
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let d: Vec<Vector2<f64>> = (0..n).map(|i| (values[i + 1] - values[i]) / h[i]).collect();
        let moments = match n {
            1 => vec![Vector2::zeros(); 2],
            2 => vec![(d[1] - d[0]) * (2.0 / (h[0] + h[1])); 3],
            _ => not_a_knot_moments(&h, &d),
        };
        let coefs = (0..n)
            .map(|i| {
                let (m0, m1) = (moments[i], moments[i + 1]);
                [
                    values[i],
                    d[i] - (m0 * 2.0 + m1) * (h[i] / 6.0),
                    m0 * 0.5,
                    (m1 - m0) / (6.0 * h[i]),
                ]
            })
            .collect();
        Piecewise::new(knots, coefs)
    }
}

/// The moments `M_0 .. M_n` of the not-a-knot spline, `n >= 3`.
fn not_a_knot_moments(h: &[f64], d: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let n = h.len();
    // Unknowns M_1 .. M_{n-1}: rows k = 0 .. m-1 for knots i = k + 1.
    let m = n - 1;
    let mut sub = vec![0.0; m];
    let mut diag = vec![0.0; m];
    let mut sup = vec![0.0; m];
    let mut rhs = vec![Vector2::zeros(); m];
    for k in 0..m {
        let i = k + 1;
        sub[k] = h[i - 1];
        diag[k] = 2.0 * (h[i - 1] + h[i]);
        sup[k] = h[i];
        rhs[k] = (d[i] - d[i - 1]) * 6.0;
    }
    // M_0 = ((h0 + h1) M_1 - h0 M_2) / h1 into the first row.
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (h0 + h1) / h1;
    sup[0] -= h0 * h0 / h1;
    // M_n = ((h_{n-1} + h_{n-2}) M_{n-1} - h_{n-1} M_{n-2}) / h_{n-2} into the last.
    let (ha, hb) = (h[n - 2], h[n - 1]);
    diag[m - 1] += hb * (ha + hb) / ha;
    sub[m - 1] -= hb * hb / ha;
    // With n = 3 the one unknown pair M_1, M_2 gets both corrections (m = 2).
    // Thomas algorithm.
    for k in 1..m {
        let w = sub[k] / diag[k - 1];
        diag[k] -= w * sup[k - 1];
        let r = rhs[k - 1];
        rhs[k] -= r * w;
    }
    let mut inner = vec![Vector2::zeros(); m];
    inner[m - 1] = rhs[m - 1] / diag[m - 1];
    for k in (0..m - 1).rev() {
        inner[k] = (rhs[k] - inner[k + 1] * sup[k]) / diag[k];
    }
    let mut moments = Vec::with_capacity(n + 1);
    moments.push((inner[0] * (h0 + h1) - inner[1] * h0) / h1);
    moments.extend_from_slice(&inner);
    moments.push((inner[m - 1] * (ha + hb) - inner[m - 2] * hb) / ha);
    moments
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(f: impl Fn(f64) -> Vector2<f64>, knots: &[f64]) -> Vec<Vector2<f64>> {
        knots.iter().map(|&x| f(x)).collect()
    }

    /// A cubic is reproduced exactly (not-a-knot is exact for cubics), on
    /// irregular knots, with its derivatives.
    #[test]
    fn reproduces_cubics() {
        let f = |x: f64| Vector2::new(1.0 - 2.0 * x + 0.5 * x.powi(3), 3.0 * x * x - x.powi(3));
        let df = |x: f64| Vector2::new(-2.0 + 1.5 * x * x, 6.0 * x - 3.0 * x * x);
        let ddf = |x: f64| Vector2::new(3.0 * x, 6.0 - 6.0 * x);
        for knots in [
            vec![0.0, 0.3, 1.1, 1.5, 2.6, 3.0],
            vec![-1.0, 0.2, 0.5, 2.0],
        ] {
            let s = Spline::not_a_knot(&knots, &pts(f, &knots));
            for k in 0..=100 {
                let x = knots[0] + (knots[knots.len() - 1] - knots[0]) * k as f64 / 100.0;
                let p = s.eval(x);
                assert!((p.value - f(x)).amax() < 1e-12, "value at {x}");
                assert!((p.d1 - df(x)).amax() < 1e-11, "slope at {x}");
                assert!((p.d2 - ddf(x)).amax() < 1e-10, "second derivative at {x}");
            }
        }
    }

    /// Three points give the parabola through them; two the segment.
    #[test]
    fn few_points() {
        let f = |x: f64| Vector2::new(x, 2.0 - x + 0.7 * x * x);
        let knots = [0.0, 0.4, 1.5];
        let s = Spline::not_a_knot(&knots, &pts(f, &knots));
        for x in [0.0, 0.2, 0.9, 1.5] {
            assert!((s.eval(x).value - f(x)).amax() < 1e-13);
            assert!((s.eval(x).d2 - Vector2::new(0.0, 1.4)).amax() < 1e-12);
        }
        let s = Spline::not_a_knot(
            &[1.0, 3.0],
            &[Vector2::new(0.0, 0.0), Vector2::new(2.0, 4.0)],
        );
        let p = s.eval(2.0);
        assert_eq!(p.value, Vector2::new(1.0, 2.0));
        assert_eq!(p.d1, Vector2::new(1.0, 2.0));
        assert_eq!(p.d2, Vector2::zeros());
    }

    /// Value, slope and second derivative are continuous at every knot
    /// (the two neighbouring cubics agree there).
    #[test]
    fn twice_continuously_differentiable() {
        let knots: Vec<f64> = (0..12)
            .map(|i| i as f64 + 0.3 * (i as f64 * 1.7).sin())
            .collect();
        let values: Vec<Vector2<f64>> = knots
            .iter()
            .map(|&x| Vector2::new((0.7 * x).cos() * 3.0, (x * 1.3).sin() + 0.1 * x))
            .collect();
        let s = Spline::not_a_knot(&knots, &values);
        for i in 1..s.intervals() {
            let x = knots[i];
            let (a, b) = (s.eval_on(i - 1, x), s.eval_on(i, x));
            assert!((a.value - b.value).amax() < 1e-12);
            assert!((a.d1 - b.d1).amax() < 1e-11);
            assert!((a.d2 - b.d2).amax() < 1e-10);
            assert!((b.value - values[i]).amax() < 1e-14, "interpolates");
        }
    }

    /// On the paper's circle the error falls as `h^4` and stays below the
    /// module doc's bound `29/384 h^4 |f''''|`; the velocity error falls as
    /// `h^3`, the acceleration error as `h^2`.
    #[test]
    fn circle_error_order_and_bound() {
        let circle = |t: f64| Vector2::new(2.0 * t.cos(), 2.0 * t.sin());
        let errors = |h: f64| {
            let knots: Vec<f64> = (0..=(10.0 / h).round() as usize)
                .map(|i| i as f64 * h)
                .collect();
            let s = Spline::not_a_knot(&knots, &pts(circle, &knots));
            let (mut e0, mut e1, mut e2) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..=20_000 {
                let t = 10.0 * k as f64 / 20_000.0;
                let p = s.eval(t);
                let (sn, cs) = t.sin_cos();
                e0 = e0.max((p.value - circle(t)).norm());
                e1 = e1.max((p.d1 - Vector2::new(-2.0 * sn, 2.0 * cs)).norm());
                e2 = e2.max((p.d2 + circle(t)).norm());
            }
            (e0, e1, e2)
        };
        let (a, b) = (errors(0.1), errors(0.05));
        let bound = 29.0 / 384.0 * 0.1f64.powi(4) * 2.0;
        assert!(
            a.0 < bound,
            "10 Hz error {} m above the bound {bound} m",
            a.0
        );
        let order = |x: f64, y: f64| (x / y).log2();
        assert!(
            (order(a.0, b.0) - 4.0).abs() < 0.3,
            "position order {}",
            order(a.0, b.0)
        );
        assert!(
            (order(a.1, b.1) - 3.0).abs() < 0.3,
            "velocity order {}",
            order(a.1, b.1)
        );
        assert!(
            (order(a.2, b.2) - 2.0).abs() < 0.3,
            "acceleration order {}",
            order(a.2, b.2)
        );
    }
}
