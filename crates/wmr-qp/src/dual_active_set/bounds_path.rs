//! The one-shot path of [`DualActiveSet`] for a predicted working set made
//! of simple bounds only (hard rows of `G` with one nonzero, `G = I` rows
//! of an MPC's inputs), including the empty one.
//!
//! With the working bounds fixing the variables `B` at their bounds
//! (`u_B = b / g`), the rest `F` solve the reduced system
//!
//! ```text
//! H_FF u_F = -(f_F + H_FB u_B)
//! ```
//!
//! by a Cholesky factor of `H_FF` (kept while `F` recurs; for `F` = all
//! variables the factor of `H` itself), and the multipliers of the working
//! bounds come from stationarity, `y_i = -(H u + f)_c / g_i`. If every
//! multiplier has the sign of its side, every other row holds and the final
//! check passes, that is the solution: no Gram matrix, no factor updates,
//! O(|F|^2 + |F||B| + n^2 + nnz(G)) (plus O(|F|^3) when `F` changed). Else
//! the solve goes on along the dual active-set iteration, warm-started from
//! the same prediction. This is the shape of MPC solves whose warm start
//! is right: input saturation predicted by the shifted working set, or
//! nothing active.

use super::{DualActiveSet, RowState, Side};
use crate::problem::{QpStatus, SolveInfo};

/// No row / no column.
const NONE: usize = usize::MAX;

/// Set-up data and buffers of the bounds path (sized once).
#[derive(Clone, Debug)]
pub(super) struct BoundsPath {
    /// Per row: the column of its one nonzero if it is a hard simple bound,
    /// else [`NONE`]; and that nonzero.
    col: Vec<usize>,
    coef: Vec<f64>,
    /// Per variable: the working bound row fixing it, or [`NONE`].
    var_row: Vec<usize>,
    /// Per row: whether it is a working bound of this solve.
    working: Vec<bool>,
    /// Free and fixed variables of this solve.
    free: Vec<usize>,
    fixed: Vec<usize>,
    /// The free set of `factor`, and whether `factor` holds it.
    factored: Vec<usize>,
    factor_valid: bool,
    /// Cholesky factor of `H_FF` (row-major, stride `|F|`).
    factor: Vec<f64>,
    /// Right-hand side / solution of the reduced system.
    rhs: Vec<f64>,
    /// Whether every row is a hard simple bound (then `G u` needs no
    /// product with `G`).
    all_simple: bool,
}

impl BoundsPath {
    pub(super) fn new(n: usize, m: usize) -> Self {
        BoundsPath {
            col: vec![NONE; m],
            coef: vec![0.0; m],
            var_row: vec![NONE; n],
            working: vec![false; m],
            free: Vec::with_capacity(n),
            fixed: Vec::with_capacity(n),
            factored: Vec::with_capacity(n),
            factor_valid: false,
            factor: vec![0.0; n * n],
            rhs: vec![0.0; n],
            all_simple: false,
        }
    }

    /// Forgets the cached factor of `H_FF` (after `H` changed).
    pub(super) fn invalidate_factor(&mut self) {
        self.factor_valid = false;
    }

    /// Records row `i` (`raw`, its nonzeros in `span`).
    pub(super) fn set_row(&mut self, i: usize, raw: &[f64], span: (usize, usize), hard: bool) {
        let (a, b) = span;
        let simple = hard && b == a + 1 && raw[a] != 0.0;
        self.col[i] = if simple { a } else { NONE };
        self.coef[i] = if simple { raw[a] } else { 0.0 };
        self.all_simple = self.col.iter().all(|&c| c != NONE);
    }
}

/// Dot product of two short slices (a plain loop: the systems here are a
/// few rows, too short for [`super::factor::dot`]'s four accumulators).
#[inline]
fn short_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Cholesky factorization in place of the row-major `k x k` matrix `a`
/// (lower triangle). Returns false if a pivot is not positive.
fn cholesky_in_place(a: &mut [f64], k: usize) -> bool {
    for j in 0..k {
        let (head, tail) = a.split_at_mut(j * k);
        let row_j = &mut tail[..k];
        for i in 0..j {
            let row_i = &head[i * k..i * k + i + 1];
            let s = short_dot(&row_i[..i], &row_j[..i]);
            row_j[i] = (row_j[i] - s) / row_i[i];
        }
        let d = row_j[j] - short_dot(&row_j[..j], &row_j[..j]);
        // NaN fails too.
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        row_j[j] = d.sqrt();
    }
    true
}

/// Solves `L L' x = b` in place for the row-major lower factor `l` (`k x k`).
fn cholesky_solve(l: &[f64], k: usize, x: &mut [f64]) {
    for r in 0..k {
        let s = short_dot(&l[r * k..r * k + r], &x[..r]);
        x[r] = (x[r] - s) / l[r * k + r];
    }
    for r in (0..k).rev() {
        x[r] /= l[r * k + r];
        let xr = x[r];
        for (xc, lc) in x[..r].iter_mut().zip(&l[r * k..r * k + r]) {
            *xc -= lc * xr;
        }
    }
}

impl DualActiveSet {
    /// Solves along the bounds path if the prediction in `state_prev` has
    /// only working simple bounds on their hard piece (module docs).
    /// `None`: not applicable, or the prediction was wrong; nothing the
    /// dual path needs has been changed.
    pub(super) fn bounds_path(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Option<SolveInfo> {
        if self.special {
            return None;
        }
        let (n, m) = (self.n, self.m);
        let bp = &mut self.bounds;
        bp.var_row.fill(NONE);
        bp.working.fill(false);
        bp.fixed.clear();
        for i in 0..m {
            match self.state_prev[i] {
                RowState::Inactive => {}
                RowState::Working { side, quad: false } => {
                    let c = bp.col[i];
                    if c == NONE || bp.var_row[c] != NONE {
                        return None;
                    }
                    bp.var_row[c] = i;
                    bp.working[i] = true;
                    bp.fixed.push(c);
                    let b = if side == Side::Upper { hi[i] } else { lo[i] };
                    self.u[c] = b / bp.coef[i];
                }
                _ => return None,
            }
        }
        bp.free.clear();
        bp.free.extend((0..n).filter(|&c| bp.var_row[c] == NONE));
        let k = bp.free.len();
        let h = self.check.h();
        // Reduced right-hand side -(f_F + H_FB u_B) (not needed when
        // nothing is fixed).
        let fixed_any = k < n;
        for (t, &r) in bp.free.iter().enumerate().filter(|_| fixed_any) {
            let row = &h[r * n..(r + 1) * n];
            let coupled: f64 = bp.fixed.iter().map(|&c| row[c] * self.u[c]).sum();
            bp.rhs[t] = -(f[r] + coupled);
        }
        let unconstrained = k == n;
        if unconstrained {
            // Nothing fixed: the unconstrained minimiser (the dual path
            // reuses it if this path declines).
            self.unconstrained(f);
        } else if k > 0 {
            if !(bp.factor_valid && bp.factored == bp.free) {
                for (t, &r) in bp.free.iter().enumerate() {
                    for (s, &c) in bp.free.iter().enumerate() {
                        bp.factor[t * k + s] = h[r * n + c];
                    }
                }
                bp.factored.clear();
                bp.factored.extend_from_slice(&bp.free);
                bp.factor_valid = cholesky_in_place(&mut bp.factor[..k * k], k);
                if !bp.factor_valid {
                    return None;
                }
            }
            cholesky_solve(&bp.factor[..k * k], k, &mut bp.rhs[..k]);
        }
        let bp = &mut self.bounds;
        if unconstrained {
            self.u.copy_from_slice(&self.u0);
        } else {
            for (t, &r) in bp.free.iter().enumerate() {
                self.u[r] = bp.rhs[t];
            }
        }
        // Gradient H u + f and the multipliers of the fixed variables.
        if !unconstrained {
            // Kept for the final check (the multipliers need it anyway).
            self.check.gradient(&self.u, f);
        }
        self.y.fill(0.0);
        self.s.fill(0.0);
        let umax = self.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let dtol = self.settings.dual_tolerance;
        for &c in &bp.fixed {
            let i = bp.var_row[c];
            let grad = self.check.gradient_entry(c);
            let mut y = -grad / bp.coef[i];
            let wrong = match self.state_prev[i] {
                _ if lo[i] == hi[i] => false,
                RowState::Working {
                    side: Side::Upper, ..
                } => y < 0.0,
                _ => y > 0.0,
            };
            if wrong {
                // A multiplier of the wrong sign at rounding level is zero.
                let scale = 1.0 + f[c].abs() + self.check.h_l1(c) * umax;
                if grad.abs() > dtol * scale {
                    return None;
                }
                y = 0.0;
            }
            self.y[i] = y;
        }
        // Every other row within its bounds (as the dual path's test).
        if unconstrained {
            self.w.copy_from_slice(&self.w0);
        } else if bp.all_simple {
            for i in 0..m {
                self.w[i] = bp.coef[i] * self.u[bp.col[i]] * self.inv_norm[i];
            }
        } else {
            self.gh.mul(&self.u, &mut self.w);
        }
        // Branch-free (it vectorises): no row may be violated, and the
        // active rows are the working bounds and the rows at a bound.
        let ptol = self.settings.primal_tolerance;
        let (mut ok, mut active) = (true, 0u32);
        for i in 0..m {
            let (w, l, h) = (self.w[i], self.lo_s[i], self.hi_s[i]);
            let working = bp.working[i];
            let violated = (w - h > ptol * (1.0 + h.abs())) | (l - w > ptol * (1.0 + l.abs()));
            let near_l = (l.abs() < f64::INFINITY) & ((w - l).abs() <= ptol * (1.0 + l.abs()));
            let near_h = (h.abs() < f64::INFINITY) & ((w - h).abs() <= ptol * (1.0 + h.abs()));
            ok &= working | !violated;
            active += u32::from(working | near_l | near_h);
        }
        if !ok {
            return None;
        }
        self.residual = if unconstrained {
            self.unconstrained_residual(f, lo, hi)
        } else {
            self.final_residual(f, lo, hi, true)
        };
        if self.residual > self.settings.check_tolerance {
            return None;
        }
        // The solution's working set becomes the next warm start. The
        // dual path's Gram factor was not kept up: rebuilt when next used.
        self.clear_working_set();
        self.factor_valid = false;
        for &c in &self.bounds.fixed {
            let i = self.bounds.var_row[c];
            self.state[i] = self.state_prev[i];
            self.yh[i] = self.y[i] * self.norm[i];
            self.ws.push(i);
        }
        self.n_hard = self.ws.len();
        Some(SolveInfo {
            status: QpStatus::Solved,
            iterations: 0,
            active_rows: active,
        })
    }
}
