//! The checks of [`DualActiveSet`] in the problem's own units: the final
//! point before `Solved` is reported, and the dual ray before `Infeasible`
//! is.
//!
//! **Final point.** With `umax = max_j |u_j|`, every relative residual must
//! be at most [`check_tolerance`](super::DualActiveSetSettings::check_tolerance):
//!
//! ```text
//! stationarity   |H u + f + G' y|_i / (1 + |f_i| + |H_i|_1 umax + sum_k |G_ki y_k|)
//! rows           max(lo_i - s_i - G_i u, G_i u - hi_i - s_i, 0) / (1 + |G_i|_1 umax + |b_i|)
//! complementarity  y_i < 0 only at lo_i - s_i, y_i > 0 only at hi_i + s_i:
//!                |G_i u - b_i| / (1 + |G_i|_1 umax + |b_i|) * |y_i| / (1 + |y_i|)
//!                (|y_i| / (1 + |y_i|) if that side is infinite)
//! slacks         hard rows s_i = 0; soft rows s_i >= 0, |y_i| <= c_i = rho1_i + rho2_i s_i,
//!                |y_i| = c_i where s_i > 0 (relative to 1 + c_i)
//! ```
//!
//! At the unconstrained minimiser `u0 = -fl(X f)`, with `X` the computed
//! `H^{-1}`, the stationarity residual is not formed but bounded, by a
//! bound set up once: with `R = fl(H X) - I` (computed at set-up) and
//! `|fl(A B) - A B| <= gamma_n |A| |B|` (Higham, *Accuracy and Stability of
//! Numerical Algorithms*, 2nd ed., 2002, Section 3.5),
//! `H u0 + f = -(H X - I) f - H e` with `|e| <= gamma_n |X| |f|`, so
//! `|H u0 + f|_i <= (sum_j |R_ij| + 2 gamma_n (|H| |X| 1)_i) max_j |f_j|`.
//! Only if that bound exceeds the tolerance is `H u0 + f` formed.
//!
//! `|H_i|_1 umax` bounds `sum_j |H_ij u_j|`, the size of the terms whose
//! rounding the residual sees (likewise for the rows; `G_i u` is the row
//! value the solver formed from the final `u`, times `nu_i`). A soft row with
//! `lo > hi` is checked as its equivalent soft equality row at the midpoint
//! (as [`crate::kkt_residual`] does). O(n^2 + m) per solve, plus
//! O(n) per row with a nonzero multiplier.
//!
//! **Dual ray.** `r` (one entry per row, zero on soft rows) certifies that
//! the hard rows admit no point when `G' r = 0` and
//! `sigma(r) = sum_i (hi_i max(r_i, 0) + lo_i min(r_i, 0)) < 0`: for any
//! `u` with `lo <= G u <= hi`, `0 = r' G u <= sigma(r)`. It is accepted when
//! `|G' r|_inf <= tol max_c sum_i |G_ic r_i|` and
//! `sigma(r) < -tol sum_i |b_i r_i|` (every `b_i` used finite).

use nalgebra::DMatrix;

use super::factor::axpy;
use super::{DualActiveSet, Kind};
use crate::problem::QpProblem;

/// The set-up data the checks need, and their buffers.
#[derive(Clone, Debug)]
pub(super) struct Check {
    /// The problem as set up (rows as last updated).
    pub(super) problem: QpProblem,
    /// `H` row-major (n x n).
    h: Vec<f64>,
    /// `|H_i|_1` per row.
    h_l1: Vec<f64>,
    /// `|G_i|_1` per row.
    g_l1: Vec<f64>,
    /// Scratch of length n: `G' y` and `sum_k |G_ki y_k|`.
    gy: Vec<f64>,
    gy_abs: Vec<f64>,
    /// The dual ray of the last certified infeasibility (length m).
    pub(super) ray: Vec<f64>,
    /// `H u + f` of the last check (length n).
    grad: Vec<f64>,
    /// Per row of `H`, the bound on `|H u0 + f|_i` per unit of `max |f|`
    /// ([`inverse_residual_bound`]).
    residual_bound: Vec<f64>,
}

impl Check {
    pub(super) fn new(problem: &QpProblem, residual_bound: Vec<f64>) -> Self {
        let (n, m) = (problem.num_variables(), problem.num_rows());
        let mut h = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                h[r * n + c] = problem.h[(r, c)];
            }
        }
        let h_l1 = h
            .chunks_exact(n)
            .map(|r| r.iter().map(|x| x.abs()).sum())
            .collect();
        let mut check = Check {
            problem: problem.clone(),
            h,
            h_l1,
            g_l1: vec![0.0; m],
            gy: vec![0.0; n],
            gy_abs: vec![0.0; n],
            ray: vec![0.0; m],
            grad: vec![0.0; n],
            residual_bound,
        };
        check.set_rows(&problem.g);
        check
    }

    /// `H` (row-major).
    pub(super) fn h(&self) -> &[f64] {
        &self.h
    }

    /// `|H_c|_1`.
    pub(super) fn h_l1(&self, c: usize) -> f64 {
        self.h_l1[c]
    }

    /// Forms `H u + f` (a sum of the columns of the symmetric `H`, which
    /// vectorises). O(n^2).
    pub(super) fn gradient(&mut self, u: &[f64], f: &[f64]) {
        let n = u.len();
        self.grad.copy_from_slice(f);
        for (c, &uc) in u.iter().enumerate() {
            if uc != 0.0 {
                axpy(uc, &self.h[c * n..(c + 1) * n], &mut self.grad);
            }
        }
    }

    /// Entry `c` of the last [`Self::gradient`].
    pub(super) fn gradient_entry(&self, c: usize) -> f64 {
        self.grad[c]
    }

    /// Takes a new `H` (same shape) without the a-priori bound of the
    /// unconstrained point's residual: that residual is then always formed
    /// (`unconstrained_residual`). No allocation.
    pub(super) fn set_hessian(&mut self, h: &DMatrix<f64>) {
        let n = h.nrows();
        self.problem.h.copy_from(h);
        for r in 0..n {
            for c in 0..n {
                self.h[r * n + c] = h[(r, c)];
            }
            self.h_l1[r] = self.h[r * n..(r + 1) * n].iter().map(|x| x.abs()).sum();
        }
        self.residual_bound.fill(f64::INFINITY);
    }

    /// Takes the rows of `g` (same shape). No allocation.
    pub(super) fn set_rows(&mut self, g: &DMatrix<f64>) {
        self.problem.g.copy_from(g);
        for (i, l1) in self.g_l1.iter_mut().enumerate() {
            *l1 = g.row(i).iter().map(|x| x.abs()).sum();
        }
    }
}

/// Per row `i`, `sum_j |R_ij| + 2 gamma_n (|H| |X| 1)_i` with
/// `R = fl(H X) - I` for the computed inverse `X` (row-major): the bound on
/// `|H u0 + f|_i` per unit of `max |f|` for `u0 = -fl(X f)` (module docs),
/// doubled as a margin for the rounding of the bound itself. O(n^3), for
/// set-up.
pub(super) fn inverse_residual_bound(h: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let n = h.nrows();
    let unit = f64::EPSILON / 2.0;
    let gamma = n as f64 * unit / (1.0 - n as f64 * unit);
    (0..n)
        .map(|i| {
            let mut r = 0.0;
            let mut size = 0.0;
            for j in 0..n {
                let (mut hx, mut abs) = (0.0, 0.0);
                for k in 0..n {
                    hx += h[(i, k)] * x[k * n + j];
                    abs += (h[(i, k)] * x[k * n + j]).abs();
                }
                r += (hx - if i == j { 1.0 } else { 0.0 }).abs();
                size += abs;
            }
            // Twice: a margin for the rounding of the bound itself.
            2.0 * (r + 2.0 * gamma * size)
        })
        .collect()
}

/// `max(lo - gu, gu - hi, 0)` relative to `scale + |bound|` (module docs),
/// dividing only for a violated row (most rows hold: no division).
#[inline]
fn row_violation(lo: f64, hi: f64, gu: f64, scale: f64) -> f64 {
    let (below, above) = (lo - gu, gu - hi);
    if below > 0.0 || above > 0.0 {
        (below.max(0.0) / (scale + lo.abs())).max(above.max(0.0) / (scale + hi.abs()))
    } else {
        0.0
    }
}

impl DualActiveSet {
    /// The largest relative KKT residual of the outputs `u`, `y`, `s` (see
    /// the module docs); with `gradient_ready`, `H u + f` of this `u` is
    /// already in the check's buffer.
    pub(super) fn final_residual(
        &mut self,
        f: &[f64],
        lo: &[f64],
        hi: &[f64],
        gradient_ready: bool,
    ) -> f64 {
        let (n, m) = (self.n, self.m);
        if !gradient_ready {
            self.check.gradient(&self.u, f);
        }
        let umax = self.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let c = &mut self.check;
        c.gy.fill(0.0);
        c.gy_abs.fill(0.0);
        for k in (0..m).filter(|&k| self.y[k] != 0.0) {
            let (a, b) = self.span[k];
            let yk = self.y[k];
            let row = &self.g_raw[k * n + a..k * n + b];
            for ((g, ga), x) in c.gy[a..b].iter_mut().zip(&mut c.gy_abs[a..b]).zip(row) {
                *g += x * yk;
                *ga += (x * yk).abs();
            }
        }
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let r = c.grad[i] + c.gy[i];
            let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax + c.gy_abs[i];
            worst = worst.max(r.abs() / scale);
        }
        if self.special {
            for k in 0..m {
                worst = worst.max(self.row_residual(k, lo, hi, umax));
            }
        } else {
            // Without zero rows and crossed soft rows only rows with a
            // multiplier can have a slack or a complementarity gap (the
            // outputs are zero elsewhere): a branch-free scan of the row
            // bounds, then those rows in full.
            for k in 0..m {
                let gu = self.w[k] * self.norm[k];
                let scale = 1.0 + c.g_l1[k] * umax;
                let (l, h, s) = (lo[k], hi[k], self.s[k]);
                worst = worst.max(row_violation(l - s, h + s, gu, scale));
            }
            for k in 0..m {
                let y = self.y[k];
                if self.hard[k] && y != 0.0 {
                    // Complementarity of a hard row (its slack is zero).
                    let side = if y < 0.0 { lo[k] } else { hi[k] };
                    let gu = self.w[k] * self.norm[k];
                    let scale = 1.0 + self.check.g_l1[k] * umax + side.abs();
                    let gap = if side.is_finite() {
                        (gu - side).abs() / scale
                    } else {
                        1.0
                    };
                    worst = worst.max(gap * y.abs() / (1.0 + y.abs()));
                } else if y != 0.0 || self.s[k] != 0.0 {
                    worst = worst.max(self.row_residual(k, lo, hi, umax));
                }
            }
        }
        if worst.is_nan() {
            f64::INFINITY
        } else {
            worst
        }
    }

    /// [`Self::final_residual`] at the unconstrained minimiser (`u = u0`,
    /// `y = 0`, `s = 0`, no special rows): the stationarity residual is
    /// bounded (module docs) and formed only if the bound exceeds the
    /// tolerance; then the rows, in one pass. O(n + m).
    pub(super) fn unconstrained_residual(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
        let umax = self.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let fmax = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let c = &self.check;
        let mut worst: f64 = 0.0;
        for i in 0..self.n {
            let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax;
            worst = worst.max(c.residual_bound[i] * fmax / scale);
        }
        if worst.is_nan() || worst > self.settings.check_tolerance {
            return self.final_residual(f, lo, hi, false);
        }
        for k in 0..self.m {
            let gu = self.w[k] * self.norm[k];
            let scale = 1.0 + c.g_l1[k] * umax;
            let (l, h) = (lo[k], hi[k]);
            worst = worst.max(row_violation(l, h, gu, scale));
        }
        if worst.is_nan() {
            f64::INFINITY
        } else {
            worst
        }
    }

    /// The residuals of row `k` (bounds, complementarity, slack; module
    /// docs) with `umax = max |u_j|`.
    fn row_residual(&self, k: usize, lo: &[f64], hi: &[f64], umax: f64) -> f64 {
        // The row values of the final `u` (`w = Gh u`, formed from it by
        // the last `primal`/`refine`) back in the problem's units.
        let gu = self.w[k] * self.norm[k];
        let scale = 1.0 + self.check.g_l1[k] * umax;
        let (mut l, mut h, mut s) = (lo[k], hi[k], self.s[k]);
        let (mut rho1, rho2) = (self.rho1[k], self.rho2[k]);
        let hard = self.kind[k] == Kind::Hard;
        if !hard && l > h {
            let d = 0.5 * (l - h);
            rho1 += rho2 * d;
            (l, h, s) = (l - d, l - d, s - d);
        }
        let rel = |gap: f64, b: f64| gap / (scale + b.abs());
        let mut worst = rel((l - s - gu).max(0.0), l).max(rel((gu - h - s).max(0.0), h));
        let y = self.y[k];
        if y != 0.0 {
            let weight = y.abs() / (1.0 + y.abs());
            let side = if y < 0.0 { l - s } else { h + s };
            let gap = if side.is_finite() {
                rel((gu - side).abs(), side)
            } else {
                1.0
            };
            worst = worst.max(gap * weight);
        }
        if hard {
            worst = worst.max(s.abs() / scale);
        } else {
            let cap = rho1 + rho2 * s;
            worst = worst.max((-s).max(0.0) / scale);
            worst = worst.max((y.abs() - cap).max(0.0) / (1.0 + cap));
            if s > 0.0 {
                let share = (s / scale).min(1.0);
                worst = worst.max(share * (cap - y.abs()).abs() / (1.0 + cap));
            }
        }
        worst
    }

    /// Whether the ray held in `check.ray` (problem units) certifies that
    /// the hard rows admit no point (module docs).
    pub(super) fn certifies_infeasibility(&mut self, lo: &[f64], hi: &[f64]) -> bool {
        let (n, m) = (self.n, self.m);
        let tol = self.settings.check_tolerance;
        let c = &mut self.check;
        c.gy.fill(0.0);
        c.gy_abs.fill(0.0);
        let (mut sigma, mut sigma_abs) = (0.0, 0.0);
        for i in (0..m).filter(|&i| c.ray[i] != 0.0) {
            let r = c.ray[i];
            let b = if r > 0.0 { hi[i] } else { lo[i] };
            if self.kind[i] != Kind::Hard || !b.is_finite() {
                return false;
            }
            sigma += b * r;
            sigma_abs += (b * r).abs();
            let (a, e) = self.span[i];
            let row = &self.g_raw[i * n + a..i * n + e];
            for ((g, ga), x) in c.gy[a..e].iter_mut().zip(&mut c.gy_abs[a..e]).zip(row) {
                *g += x * r;
                *ga += (x * r).abs();
            }
        }
        let size = c.gy_abs.iter().fold(0.0f64, |a, x| a.max(*x));
        let residual = c.gy.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        size > 0.0 && residual <= tol * size && sigma < -tol * sigma_abs
    }
}

#[cfg(test)]
mod tests {
    use super::super::factor::CholeskyFactor;
    use super::*;

    #[test]
    fn the_bound_on_the_unconstrained_residual_holds() {
        // H = B B' + t I for t from 1 down to 1e-10, n = 12.
        let n = 12;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        for t in [1.0, 1e-4, 1e-7, 1e-10] {
            let h = &b * b.transpose() + DMatrix::identity(n, n) * t;
            let h = (&h + h.transpose()) * 0.5;
            let l = nalgebra::Cholesky::new(h.clone()).unwrap().l();
            let mut x = vec![0.0; n * n];
            CholeskyFactor::from_lower(&l).inverse(&mut x);
            let bound = inverse_residual_bound(&h, &x);
            let f: Vec<f64> = (0..n).map(|i| 100.0 * (i as f64 * 1.3).cos()).collect();
            let fmax = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let u0: Vec<f64> = (0..n)
                .map(|r| -(0..n).map(|c| x[c * n + r] * f[c]).sum::<f64>())
                .collect();
            let r = &h * nalgebra::DVector::from_column_slice(&u0)
                + nalgebra::DVector::from_column_slice(&f);
            for i in 0..n {
                assert!(
                    r[i].abs() <= bound[i] * fmax,
                    "t = {t}, row {i}: {:e} > {:e}",
                    r[i].abs(),
                    bound[i] * fmax
                );
            }
        }
    }
}
