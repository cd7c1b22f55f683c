//! Quintic Hermite interpolation of timed samples, with the first and
//! second derivatives at the knots from local polynomial fits.
//!
//! # The interpolant
//!
//! At each knot `t_i` the derivatives `f'_i`, `f''_i` are those of the
//! polynomial of degree 6 through the 7 nearest samples (the window
//! centred on `i`, shifted inside at the ends; all samples when there are
//! fewer), with the weights of Fornberg's algorithm (Fornberg 1988,
//! "Generation of finite difference formulas on arbitrarily spaced grids").
//! On each interval the interpolant is the quintic with the values, first
//! and second derivatives at both ends. Neighbouring quintics share them,
//! so the interpolant is C2; it is exact for polynomials up to degree 5.
//!
//! # Interpolation error
//!
//! On one interval of length `h` write `S = H + E`, `H` the quintic Hermite
//! interpolant with the exact `f, f', f''` at both ends, `E` the one of zero
//! values and the derivative errors `d_i = S'(t_i) - f'(t_i)`, `e_i =
//! S''(t_i) - f''(t_i)`:
//!
//! 1. `f - H = f^(6)(xi) / 6! (t - t_i)^3 (t - t_{i+1})^3`, at most
//!    `h^6 / (720 * 64) |f^(6)| = h^6 / 46080 |f^(6)|`;
//! 2. the local fit's slope error at a node of its stencil is
//!    `f'(t_i) - p'(t_i) = f^(7)(xi) / 7! prod_{j != i} (t_i - t_j)`: on the
//!    centred uniform stencil (`prod = (h 2h 3h)^2 = 36 h^6`) `|d| <= h^6 /
//!    140 |f^(7)|`; the centred second derivative's error is `h^6 / 560
//!    |f^(8)|` (the stencil's symmetry cancels the odd term); the shifted
//!    stencils at the ends keep the orders with larger constants;
//! 3. the quintic Hermite basis functions of the two slopes, `u (1-u)^3 (1 +
//!    3u)` and `u^3 (1-u) (4 - 3u)` times `h`, sum in absolute value to at
//!    most `0.3125 h` (at `u = 1/2`), those of the second derivatives to
//!    `h^2 / 32`: `|E| <= 0.3125 h |d| + h^2 / 32 |e|`.
//!
//! Together, away from the ends,
//! `|f - S| <= h^6 / 46080 |f^(6)| + h^7 / 448 |f^(7)| + h^8 / 17920 |f^(8)|`:
//! sixth order, and each time derivative costs one power of `h`, so the
//! acceleration error is `O(h^4)` against the cubic spline's `O(h^2)`. For
//! the paper's circle at 10 Hz (`|f^(k)| = 2`) the bound is `4.9e-10 m`;
//! measured (unit tests): `2.1e-10 m` away from the ends, `3.8e-9 m` in the
//! end intervals (the shifted stencils), acceleration error `1.4e-5 m/s^2`
//! (against `1.4e-2 m/s^2` for the cubic spline with not-a-knot ends). That is what the feedforward needs: with
//! the paper's gentle weights an acceleration bias goes straight into the
//! tracking error (a cubic spline's `2e-4` relative bias at the MPC's
//! sample times, half-way between knots and on them, leaves 0.4 mm).
//!
//! The price: fits of degree 6 amplify noise in the samples (the second
//! derivative by about `1 / h^2`), so timed samples should be smooth (a
//! plan, a filtered recording), and sparse, irregular keyframes are better
//! given as an untimed path with a time law.

use nalgebra::Vector2;

use super::piecewise::{quintic_hermite, Piecewise};

/// Samples per local fit.
const STENCIL: usize = 7;

/// A planar C2 quintic Hermite interpolant.
pub(crate) type QuinticHermite = Piecewise<6>;

impl Piecewise<6> {
    /// The interpolant through `(knots[i], values[i])`: at least two knots,
    /// strictly increasing, finite values (checked by the caller).
    pub fn quintic_hermite(knots: &[f64], values: &[Vector2<f64>]) -> QuinticHermite {
        let n = knots.len();
        let m = STENCIL.min(n);
        let derivs: Vec<(Vector2<f64>, Vector2<f64>)> = (0..n)
            .map(|i| {
                let lo = i.saturating_sub(m / 2).min(n - m);
                let w = fornberg(&knots[lo..lo + m], knots[i]);
                let (mut d1, mut d2) = (Vector2::zeros(), Vector2::zeros());
                for (j, wj) in w.iter().enumerate() {
                    d1 += values[lo + j] * wj[1];
                    d2 += values[lo + j] * wj[2];
                }
                (d1, d2)
            })
            .collect();
        let coefs = (0..n - 1)
            .map(|i| {
                let ((d0, e0), (d1, e1)) = (derivs[i], derivs[i + 1]);
                let h = knots[i + 1] - knots[i];
                quintic_hermite(values[i], d0, e0, values[i + 1], d1, e1, h)
            })
            .collect();
        Piecewise::new(knots, coefs)
    }
}

/// Weights `w[j][k]` of the `k`-th derivative (`k = 0, 1, 2`) at `z` of the
/// polynomial through `f` at `nodes`: `p^(k)(z) = sum_j w[j][k] f_j`
/// (Fornberg's recursion).
fn fornberg(nodes: &[f64], z: f64) -> Vec<[f64; 3]> {
    let m = nodes.len();
    let mut c = vec![[0.0; 3]; m];
    c[0][0] = 1.0;
    let (mut c1, mut c4) = (1.0, nodes[0] - z);
    for i in 1..m {
        let mn = i.min(2);
        let mut c2 = 1.0;
        let c5 = c4;
        c4 = nodes[i] - z;
        for j in 0..i {
            let c3 = nodes[i] - nodes[j];
            c2 *= c3;
            if j == i - 1 {
                for k in (1..=mn).rev() {
                    c[i][k] = c1 * (k as f64 * c[i - 1][k - 1] - c5 * c[i - 1][k]) / c2;
                }
                c[i][0] = -c1 * c5 * c[i - 1][0] / c2;
            }
            for k in (1..=mn).rev() {
                c[j][k] = (c4 * c[j][k] - k as f64 * c[j][k - 1]) / c3;
            }
            c[j][0] = c4 * c[j][0] / c3;
        }
        c1 = c2;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weights differentiate polynomials up to the stencil's degree
    /// exactly, on irregular nodes, at a node and between nodes.
    #[test]
    fn fornberg_weights_are_exact_for_polynomials() {
        let nodes = [0.0, 0.13, 0.3, 0.42, 0.61, 0.7, 0.95];
        let p = |x: f64| 1.0 - x + 2.0 * x.powi(3) - 0.5 * x.powi(6);
        let dp = |x: f64| -1.0 + 6.0 * x * x - 3.0 * x.powi(5);
        let ddp = |x: f64| 12.0 * x - 15.0 * x.powi(4);
        for z in [0.0, 0.3, 0.5, 0.95] {
            let w = fornberg(&nodes, z);
            let f = |k: usize| nodes.iter().zip(&w).map(|(&x, w)| w[k] * p(x)).sum::<f64>();
            assert!((f(0) - p(z)).abs() < 1e-12);
            assert!((f(1) - dp(z)).abs() < 1e-10, "first derivative at {z}");
            assert!((f(2) - ddp(z)).abs() < 1e-8, "second derivative at {z}");
        }
    }

    /// A quintic is reproduced exactly, with its derivatives.
    #[test]
    fn reproduces_quintics() {
        let f = |t: f64| Vector2::new(t.powi(5) - 2.0 * t * t, 1.0 + 0.3 * t.powi(4) - t);
        let df = |t: f64| Vector2::new(5.0 * t.powi(4) - 4.0 * t, 1.2 * t.powi(3) - 1.0);
        let ddf = |t: f64| Vector2::new(20.0 * t.powi(3) - 4.0, 3.6 * t * t);
        let knots = [0.0, 0.2, 0.5, 0.6, 1.0, 1.3, 1.45, 1.8, 2.0];
        let values: Vec<_> = knots.iter().map(|&t| f(t)).collect();
        let s = QuinticHermite::quintic_hermite(&knots, &values);
        for k in 0..=200 {
            let t = 2.0 * k as f64 / 200.0;
            let p = s.eval(t);
            assert!((p.value - f(t)).amax() < 1e-11, "value at {t}");
            assert!((p.d1 - df(t)).amax() < 1e-9, "slope at {t}");
            assert!((p.d2 - ddf(t)).amax() < 1e-8, "second derivative at {t}");
        }
    }

    /// C2 at every knot, and two or three samples give the line or the parabola.
    #[test]
    fn continuity_and_few_samples() {
        let knots: Vec<f64> = (0..15)
            .map(|i| 0.1 * i as f64 + 0.02 * (i as f64).sin())
            .collect();
        let values: Vec<_> = knots
            .iter()
            .map(|&t| Vector2::new(t.cos(), (3.0 * t).sin()))
            .collect();
        let s = QuinticHermite::quintic_hermite(&knots, &values);
        for i in 1..s.intervals() {
            let (a, b) = (s.eval_on(i - 1, knots[i]), s.eval_on(i, knots[i]));
            assert!((a.value - b.value).amax() < 1e-12);
            assert!((a.d1 - b.d1).amax() < 1e-10);
            assert!((a.d2 - b.d2).amax() < 1e-8);
        }
        let s = QuinticHermite::quintic_hermite(
            &[0.0, 2.0],
            &[Vector2::new(0.0, 1.0), Vector2::new(4.0, 1.0)],
        );
        assert!((s.eval(0.5).value - Vector2::new(1.0, 1.0)).amax() < 1e-14);
        assert!(s.eval(0.5).d2.amax() < 1e-14);
        let f = |t: f64| Vector2::new(t * t, 1.0 - t);
        let knots = [0.0, 0.7, 1.0];
        let s = QuinticHermite::quintic_hermite(&knots, &knots.map(f));
        assert!((s.eval(0.4).value - f(0.4)).amax() < 1e-14);
    }

    /// The cubic spline's acceleration error on the 10 Hz circle, against
    /// the quintic's (module docs): 1.4e-2 against 1.4e-5 m/s^2.
    #[test]
    fn acceleration_error_cubic_against_quintic() {
        let knots: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let values: Vec<_> = knots
            .iter()
            .map(|&t| Vector2::new(2.0 * t.cos(), 2.0 * t.sin()))
            .collect();
        let cubic = super::super::spline::Spline::not_a_knot(&knots, &values);
        let quintic = QuinticHermite::quintic_hermite(&knots, &values);
        let worst = |s: &dyn Fn(f64) -> Vector2<f64>| {
            (0..=10_000)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    (s(t) + Vector2::new(2.0 * t.cos(), 2.0 * t.sin())).norm()
                })
                .fold(0.0, f64::max)
        };
        let c = worst(&|t| cubic.eval(t).d2);
        let q = worst(&|t| quintic.eval(t).d2);
        eprintln!("acceleration error at 10 Hz: cubic {c:e}, quintic {q:e} m/s^2");
        assert!(c > 1e-2 && q < 2e-5, "cubic {c:e}, quintic {q:e}");
    }

    /// On the paper's circle the error falls as `h^6` (position), `h^5`
    /// (velocity), `h^4` (acceleration); at 10 Hz it is below the module
    /// doc's bound away from the ends, below 1e-8 m in the end
    /// intervals (the shifted stencils' larger constant), and the
    /// acceleration error is below 1e-4 m/s^2.
    #[test]
    fn circle_error_orders() {
        let circle = |t: f64| Vector2::new(2.0 * t.cos(), 2.0 * t.sin());
        let errors = |h: f64| {
            let knots: Vec<f64> = (0..=(10.0 / h).round() as usize)
                .map(|i| i as f64 * h)
                .collect();
            let values: Vec<_> = knots.iter().map(|&t| circle(t)).collect();
            let s = QuinticHermite::quintic_hermite(&knots, &values);
            let (mut e0, mut e1, mut e2, mut inner) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for k in 0..=20_000 {
                let t = 10.0 * k as f64 / 20_000.0;
                let p = s.eval(t);
                let (sn, cs) = t.sin_cos();
                e0 = e0.max((p.value - circle(t)).norm());
                if (1.0..=9.0).contains(&t) {
                    inner = inner.max((p.value - circle(t)).norm());
                }
                e1 = e1.max((p.d1 - Vector2::new(-2.0 * sn, 2.0 * cs)).norm());
                e2 = e2.max((p.d2 + circle(t)).norm());
            }
            (e0, e1, e2, inner)
        };
        let (a, b) = (errors(0.2), errors(0.1));
        eprintln!(
            "10 Hz: position {:e} m ({:e} m away from the ends), acceleration {:e} m/s^2",
            b.0, b.3, b.2
        );
        let order = |x: f64, y: f64| (x / y).log2();
        assert!(order(a.0, b.0) > 5.5, "position order {}", order(a.0, b.0));
        assert!(order(a.1, b.1) > 4.5, "velocity order {}", order(a.1, b.1));
        assert!(
            order(a.2, b.2) > 3.5,
            "acceleration order {}",
            order(a.2, b.2)
        );
        let h = 0.1f64;
        let bound = 2.0 * (h.powi(6) / 46080.0 + h.powi(7) / 448.0 + h.powi(8) / 17920.0);
        assert!(
            b.3 < bound,
            "10 Hz position error inside {:e} m, bound {bound:e}",
            b.3
        );
        assert!(b.0 < 1e-8, "10 Hz position error {:e} m", b.0);
        assert!(b.2 < 1e-4, "10 Hz acceleration error {:e} m/s^2", b.2);
    }
}
