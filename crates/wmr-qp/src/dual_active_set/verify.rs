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
//! Only if that bound exceeds the tolerance is `H u0 + f` formed. (For the
//! unconstrained point of an empty prediction the relative bound is taken
//! in O(1) from set-up extremes: with `rb_i = sum_j |R_ij| + ...` as above,
//! `bound_i = rb_i f_scale + residual + |H_i|_1 u_error` and
//! `scale_i = 1 + |f_i| + |H_i|_1 umax`,
//! `max_i bound_i / scale_i <= (max_i rb_i f_scale + residual +
//! max_i |H_i|_1 u_error) / (1 + min_i |f_i| + min_i |H_i|_1 umax)`.
//! It is never below the per-row bound and at most
//! `3 (1 + max_i |f_i| + max_i |H_i|_1 umax) / (1 + min_i |f_i| +
//! min_i |H_i|_1 umax)` times it (about 1.2 times on rows of one size in
//! the tests, 100 times where `|H_i|_1` spans a factor 100; a bound above
//! the tolerance only means that the residual is formed). It needs no
//! pass over the rows after `umax`, which keeps it off the solve's
//! critical path.)
//!
//! **Dual path.** Its `u` is `fl(u0 - sum_j c_j zc_j)` with
//! `zc_j = fl(H^{-1} G_j' / nu_j)` over the working and fixed rows (then
//! possibly moved in place by refinement, `c_j` the coefficients applied),
//! and its multipliers are `y_j = fl(yh_j / nu_j)`. So
//!
//! ```text
//! H u + f + G' y = (H u0 + f) - sum_j c_j d_j + sum_j G_j' (y_j - c_j / nu_j) + H e
//! ```
//!
//! with `d_j = H zc_j - G_j' / nu_j` (formed once per row at set-up, plus
//! the rounding of forming it) and `e` the rounding error of the sums that
//! formed `u` (`|e| <= gamma_{k+2} (|u0| + sum_j |c_j| |zc_j|)`, kept by the
//! solver as it forms `u`). Every term is bounded in O(n + k) per solve:
//! the first as above, the second by `sum_j |yh_j| |d_j|_inf`, the third
//! by the rounding of `yh_j / nu_j` and of the refinement's coefficients,
//! the last by `|H_i|_1 |e|_inf`. The sum, doubled, replaces the formed
//! residual when it is within the tolerance (over the scale without the
//! `G' y` term, which makes the test stricter); else the residual is
//! formed as for any other point. An `H` or a row set that rounding
//! distorts (`d_j` large, `H^{-1}` inaccurate) makes the bound large, so
//! such points are always checked in full.
//!
//! `|H_i|_1 umax` bounds `sum_j |H_ij u_j|`, the size of the terms whose
//! rounding the residual sees (likewise for the rows; `G_i u` is the row
//! value the solver formed from the final `u`, times `nu_i`). A soft row with
//! `lo > hi` is checked as its equivalent soft equality row at the midpoint
//! (as [`crate::kkt_residual`] does). O(n + m) per solve when the
//! stationarity is bounded (below), else O(n^2 + m) plus O(n) per row with
//! a nonzero multiplier.
//!
//! **Dual ray.** `r` (one entry per row, zero on soft rows) certifies that
//! the hard rows admit no point when `G' r = 0` and
//! `sigma(r) = sum_i (hi_i max(r_i, 0) + lo_i min(r_i, 0)) < 0`: for any
//! `u` with `lo <= G u <= hi`, `0 = r' G u <= sigma(r)`. It is accepted when
//! `|G' r|_inf <= tol max_c sum_i |G_ic r_i|` and
//! `sigma(r) < -tol sum_i |b_i r_i|` (every `b_i` used finite).

use nalgebra::DMatrix;

use super::factor::{axpy, max_abs, min_abs};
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
    /// ([`inverse_residual_bound`]); infinite after a new `H`.
    residual_bound: Vec<f64>,
    /// The largest `residual_bound` entry (infinite if one is NaN), and
    /// the largest and smallest `|H_i|_1`, for the unconstrained point's
    /// O(1) bound (module docs).
    residual_bound_max: f64,
    h_l1_max: f64,
    h_l1_min: f64,
    /// Per row `j` of `G`: `|H zc_j - gh_j'|_inf` (the residual of the
    /// computed `zc_j = H^{-1} gh_j'`), `|zc_j|_inf` and `|gh_j|_inf`, for
    /// the bound on the stationarity residual of the dual path (module
    /// docs). Formed with the set-up `H` ([`Self::set_zc_row`]); only used
    /// while `residual_bound` is finite, i.e. while that `H` is the one in
    /// use.
    zc_residual: Vec<f64>,
    zc_max: Vec<f64>,
    gh_max: Vec<f64>,
    /// Counts the changes of `H` and `G` (for the cost cache).
    generation: u64,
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
            residual_bound_max: 0.0,
            h_l1_max: 0.0,
            h_l1_min: 0.0,
            zc_residual: vec![f64::INFINITY; m],
            zc_max: vec![0.0; m],
            gh_max: vec![0.0; m],
            generation: 1,
        };
        check.set_rows(&problem.g);
        check.set_maxima();
        check
    }

    /// `residual_bound_max`, `h_l1_max` and `h_l1_min` from the entries.
    fn set_maxima(&mut self) {
        let largest = |v: &[f64]| {
            v.iter().fold(
                0.0f64,
                |m, &x| if x.is_nan() { f64::INFINITY } else { m.max(x) },
            )
        };
        self.residual_bound_max = largest(&self.residual_bound);
        self.h_l1_max = largest(&self.h_l1);
        self.h_l1_min = self.h_l1.iter().fold(f64::INFINITY, |m, &x| m.min(x));
    }

    /// `H` (row-major).
    pub(super) fn h(&self) -> &[f64] {
        &self.h
    }

    /// `|H_c|_1`.
    pub(super) fn h_l1(&self, c: usize) -> f64 {
        self.h_l1[c]
    }

    /// `|H_c|_1` of every row.
    pub(super) fn h_l1_all(&self) -> &[f64] {
        &self.h_l1
    }

    /// `|G_i|_1` of every row.
    pub(super) fn g_l1_all(&self) -> &[f64] {
        &self.g_l1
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
        self.set_maxima();
        self.generation += 1;
    }

    /// Records row `j`'s `zc_j = H^{-1} gh_j'` (length n) and `gh_j` for
    /// the stationarity bound: forms `|H zc_j - gh_j'|_inf` with the `H`
    /// held here. O(n^2), no allocation.
    pub(super) fn set_zc_row(&mut self, j: usize, zc: &[f64], gh_row: &[f64], inv_norm: f64) {
        let n = zc.len();
        let unit = f64::EPSILON / 2.0;
        let gamma = (n + 2) as f64 * unit / (1.0 - (n + 2) as f64 * unit);
        let zc_max = zc.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let mut worst: f64 = 0.0;
        for (r, &g) in gh_row.iter().enumerate() {
            let hz = super::factor::dot(&self.h[r * n..(r + 1) * n], zc);
            // The computed residual plus the rounding of computing it.
            let rounding = gamma * (self.h_l1[r] * zc_max + (g * inv_norm).abs());
            worst = worst.max((hz - g * inv_norm).abs() + rounding);
        }
        self.zc_residual[j] = if worst.is_nan() { f64::INFINITY } else { worst };
        self.zc_max[j] = zc_max;
        self.gh_max[j] = gh_row.iter().fold(0.0f64, |a, x| a.max(x.abs())) * inv_norm;
    }

    /// Changes whenever `H` or `G` changes.
    pub(super) fn generation(&self) -> u64 {
        self.generation
    }

    /// `|zc_j|_inf` of [`Self::set_zc_row`].
    pub(super) fn zc_max(&self, j: usize) -> f64 {
        self.zc_max[j]
    }

    /// `|gh_j|_inf` of [`Self::set_zc_row`].
    pub(super) fn gh_max(&self, j: usize) -> f64 {
        self.gh_max[j]
    }

    /// Takes the rows of `g` (same shape). No allocation.
    pub(super) fn set_rows(&mut self, g: &DMatrix<f64>) {
        self.generation += 1;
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

/// The largest of the values offered, by one compare-and-select each (a
/// shorter dependency chain than `f64::max`'s NaN handling); a NaN makes it
/// infinite.
#[derive(Clone, Copy, Debug, Default)]
struct Largest {
    value: f64,
    nan: bool,
}

impl Largest {
    #[inline]
    fn offer(&mut self, x: f64) {
        self.nan |= x.is_nan();
        self.value = if x > self.value { x } else { self.value };
    }

    fn get(self) -> f64 {
        if self.nan {
            f64::INFINITY
        } else {
            self.value
        }
    }
}

/// Whether the normalised row value `w` lies within `lo_s`, `hi_s` up to
/// the primal tolerance `ptol (1 + |bound|)` (an infinite bound holds: its
/// tolerance is infinite too).
#[inline]
pub(super) fn unconstrained_row_holds(w: f64, lo_s: f64, hi_s: f64, ptol: f64) -> bool {
    let (tl, th) = (ptol * (1.0 + lo_s.abs()), ptol * (1.0 + hi_s.abs()));
    (w - lo_s >= -tl) & (hi_s - w >= -th)
}

/// Whether a row that holds (`unconstrained_row_holds`) is active: within
/// the tolerance of a finite bound. `d - tol <= 0` is `d <= tol` for finite
/// terms and false for an infinite bound (`inf - inf` is NaN).
#[inline]
fn unconstrained_row_active(w: f64, lo_s: f64, hi_s: f64, ptol: f64) -> bool {
    let (tl, th) = (ptol * (1.0 + lo_s.abs()), ptol * (1.0 + hi_s.abs()));
    ((w - lo_s) - tl <= 0.0) | ((hi_s - w) - th <= 0.0)
}

/// Whether a row clears both bounds by more than their tolerances
/// (scaled units): `d - tol > 0` on each side, false for an infinite
/// scaled bound (`inf - inf` is NaN). A clear row holds in the problem's
/// units too, `lo <= fl(w nu) <= hi`, when `ptol >= CLEAR_ROW_TOLERANCE`
/// (`unconstrained_rows`).
#[inline]
fn unconstrained_row_clear(w: f64, lo_s: f64, hi_s: f64, ptol: f64) -> bool {
    let (tl, th) = (ptol * (1.0 + lo_s.abs()), ptol * (1.0 + hi_s.abs()));
    ((w - lo_s) - tl > 0.0) & ((hi_s - w) - th > 0.0)
}

/// The smallest primal tolerance at which a clear row
/// (`unconstrained_row_clear`) is known to hold in the problem's units:
/// `16 u`, with `u = 2^-53` the unit roundoff (the proof needs about
/// `3.2 u`; `unconstrained_rows`).
const CLEAR_ROW_TOLERANCE: f64 = 8.0 * f64::EPSILON;

/// `max(lo - gu, gu - hi, 0)` relative to `scale + |bound|` (module docs),
/// dividing only for a violated row (most rows hold: no division).
#[inline]
fn row_violation(lo: f64, hi: f64, gu: f64, scale: f64) -> f64 {
    let (below, above) = (lo - gu, gu - hi);
    if below.max(above) > 0.0 {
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
        let umax = max_abs(&self.u);
        let bounded = if gradient_ready || self.special {
            f64::INFINITY
        } else {
            self.stationarity_bound(f, umax)
        };
        let mut worst = if bounded <= self.settings.check_tolerance {
            bounded
        } else {
            self.stationarity_residual(f, umax, gradient_ready)
        };
        let m = self.m;
        let c = &self.check;
        if self.special {
            for k in 0..m {
                worst = worst.max(self.row_residual(k, lo, hi, umax));
            }
        } else {
            // Without zero rows and crossed soft rows only rows with a
            // multiplier can have a slack or a complementarity gap (the
            // outputs are zero elsewhere): a branch-free scan of the row
            // bounds, then those rows in full.
            // The relative row residuals only if a row is outside its
            // bounds at all (a branch-free scan first; not after the
            // bounds path, whose working bounds hold only to rounding).
            let rows = self
                .w
                .iter()
                .zip(&self.norm)
                .zip(lo.iter().zip(hi))
                .zip(&self.s);
            let mut outside = gradient_ready;
            if !outside {
                for (((&w, &nu), (&l, &h)), &s) in rows.clone() {
                    let gu = w * nu;
                    outside |= (l - s > gu) | (gu > h + s);
                }
            }
            if outside {
                let mut rows_worst = Largest::default();
                for ((((&w, &nu), (&l, &h)), &s), &g_l1) in rows.zip(&c.g_l1) {
                    let scale = 1.0 + g_l1 * umax;
                    rows_worst.offer(row_violation(l - s, h + s, w * nu, scale));
                }
                worst = worst.max(rows_worst.get());
            }
            // The rows with a multiplier or a slack: the working and fixed
            // ones on the dual path (`outputs` writes no other), any row
            // after the bounds path (`gradient_ready`; its working set is
            // not listed yet).
            let (k_ws, k_all) = (self.ws.len(), self.ws.len() + self.fixed.len());
            let listed = if gradient_ready { m } else { k_all };
            let mut gaps = Largest::default();
            for t in 0..listed {
                let k = if gradient_ready {
                    t
                } else if t < k_ws {
                    self.ws[t]
                } else {
                    self.fixed[t - k_ws]
                };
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
                    gaps.offer(gap * y.abs() / (1.0 + y.abs()));
                } else if y != 0.0 || self.s[k] != 0.0 {
                    worst = worst.max(self.row_residual(k, lo, hi, umax));
                }
            }
            worst = worst.max(gaps.get());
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
        let umax = max_abs(&self.u);
        let b = self.u0_bound;
        let c = &self.check;
        let mut worst = Largest::default();
        for i in 0..self.n {
            let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax;
            let bound = c.residual_bound[i] * b.f_scale + b.residual + c.h_l1[i] * b.u_error;
            worst.offer(bound / scale);
        }
        if worst.get() > self.settings.check_tolerance {
            return self.final_residual(f, lo, hi, false);
        }
        for k in 0..self.m {
            let gu = self.w[k] * self.norm[k];
            let scale = 1.0 + c.g_l1[k] * umax;
            let (l, h) = (lo[k], hi[k]);
            worst.offer(row_violation(l, h, gu, scale));
        }
        worst.get()
    }

    /// The rows at the unconstrained minimiser (`u0`, `w0` of this solve,
    /// no special rows): whether every row holds within the primal
    /// tolerance (normalised units, the solver's test), the active rows
    /// (within the primal tolerance of a bound), and the final check's
    /// largest row residual (problem units, module docs; a point with
    /// `y = 0`, `s = 0` has no complementarity or slack residual). One
    /// branch-free scan, a second only when a row is not clear of its
    /// bounds (below). O(m).
    pub(super) fn unconstrained_rows(&self, lo: &[f64], hi: &[f64]) -> (bool, u32, f64) {
        let ptol = self.settings.primal_tolerance;
        let umax = self.u0_max;
        // One branch-free loop (it vectorises) in scaled units: the
        // solver's test, and whether every row clears both bounds by more
        // than their tolerances. A clear row also holds in the problem's
        // units: with `l_s = fl(lo fl(1/nu))` within `2u` of `lo / nu` and
        // `w > l_s + ptol (1 + |l_s|)` (to the rounding of the test),
        // `fl(w nu) >= lo` as soon as `ptol >= 3.2 u`, up to underflow
        // (likewise for `hi`; a finite bound whose scaled value overflowed
        // is not clear). So only if a row is not clear (rare: active, near
        // a bound, or an infinite bound), or the tolerance is below
        // `CLEAR_ROW_TOLERANCE`, are the active rows counted and the rows
        // tested in the problem's units, and the relative row residuals
        // formed only if one lies outside its bounds there.
        let (mut ok, mut clear) = (true, true);
        let scaled = self.w0.iter().zip(&self.lo_s).zip(&self.hi_s);
        for ((&w, &l), &h) in scaled.clone() {
            ok &= unconstrained_row_holds(w, l, h, ptol);
            clear &= unconstrained_row_clear(w, l, h, ptol);
        }
        if !ok {
            return (false, 0, f64::INFINITY);
        }
        let (mut active, mut outside) = (0, false);
        if !clear || ptol < CLEAR_ROW_TOLERANCE {
            let raw = self.norm.iter().zip(lo.iter().zip(hi));
            for (((&w, &l), &h), (&nu, (&lo, &hi))) in scaled.zip(raw) {
                active += u32::from(unconstrained_row_active(w, l, h, ptol));
                let gu = w * nu;
                outside |= (lo > gu) | (gu > hi);
            }
        }
        let rows = self.w0.iter().zip(&self.norm).zip(lo.iter().zip(hi));
        let mut worst = Largest::default();
        if outside {
            for (((&w, &nu), (&lo, &hi)), &g_l1) in rows.zip(&self.check.g_l1) {
                worst.offer(row_violation(lo, hi, w * nu, 1.0 + g_l1 * umax));
            }
        }
        (ok, active, worst.get())
    }

    /// The relative stationarity residual at `u = u0` (`y = 0`): bounded
    /// (module docs) and formed only if the bound exceeds the tolerance.
    /// O(n), or O(n^2) when formed.
    pub(super) fn unconstrained_stationarity(&mut self, f: &[f64]) -> f64 {
        let b = self.u0_bound;
        let c = &self.check;
        // `max_i bound_i / scale_i` is at most the largest numerator over
        // the smallest scale, bounded by the set-up extremes of the rows:
        // O(1) after one pass over `f`, and only one step after `u0_max`
        // (module docs).
        let numerator = c.residual_bound_max * b.f_scale + b.residual + c.h_l1_max * b.u_error;
        let least = 1.0 + min_abs(f) + c.h_l1_min * self.u0_max;
        let bound = numerator / least;
        if bound <= self.settings.check_tolerance {
            bound
        } else {
            self.stationarity_residual(f, self.u0_max, false)
        }
    }

    /// The relative stationarity residual of `u`, `y`, formed: `H u + f`
    /// (unless `gradient_ready`: already in the check's buffer) plus `G' y`.
    /// O(n^2 + nnz of the rows with a multiplier).
    fn stationarity_residual(&mut self, f: &[f64], umax: f64, gradient_ready: bool) -> f64 {
        let (n, m) = (self.n, self.m);
        if !gradient_ready {
            self.check.gradient(&self.u, f);
        }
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
        let mut worst = Largest::default();
        for i in 0..n {
            let r = c.grad[i] + c.gy[i];
            let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax + c.gy_abs[i];
            worst.offer(r.abs() / scale);
        }
        worst.get()
    }

    /// A bound on the relative stationarity residual of the dual path's
    /// `u`, `y` (module docs, "Dual path"), infinite where it does not
    /// apply. O(n + k) for k rows with a multiplier.
    fn stationarity_bound(&self, f: &[f64], umax: f64) -> f64 {
        let c = &self.check;
        let unit = f64::EPSILON / 2.0;
        let mut rows = 0.0;
        if !self.u_err.is_finite() {
            return f64::INFINITY;
        }
        for &j in self.ws.iter().chain(&self.fixed) {
            let y = self.yh[j].abs();
            rows += y * (c.zc_residual[j] + 8.0 * unit * c.gh_max[j]);
        }
        // Twice: a margin for the rounding of the bound itself.
        let rows = 2.0 * (rows + self.coef_err);
        let b = self.u0_bound;
        let e = 2.0 * self.u_err + b.u_error;
        let rows = rows + b.residual;
        let mut worst = Largest::default();
        for i in 0..self.n {
            let scale = 1.0 + f[i].abs() + c.h_l1[i] * umax;
            let bound = c.residual_bound[i] * b.f_scale + rows + c.h_l1[i] * e;
            worst.offer(bound / scale);
        }
        worst.get()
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
#[path = "verify_tests.rs"]
mod tests;
