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
//! by a Cholesky factor of `H_FF` (`reduced_factor`: a leading block of a
//! factor of `H` when `F` is the first or the last variables, else formed
//! and kept while `F` recurs), and the multipliers of the working
//! bounds come from stationarity, `y_i = -(H u + f)_c / g_i`. If every
//! multiplier has the sign of its side, every other row holds and the final
//! check passes (the residuals of `verify`, formed from what this path
//! knows: `bounds_check`), that is the solution: no Gram matrix, no factor
//! updates, O(|F|^2 + n^2 + nnz(G)) (the `n^2` of `H u` drops to O(n) when
//! `u_B` recurs; plus O(|F|^3) when an `F` that is not at an edge
//! changed).
//!
//! **Passes.** When every row of `G` is a simple bound (an input-bounded
//! MPC) a wrong prediction is corrected in place, as a primal-dual active
//! set method on the box (Hintermueller, Ito and Kunisch, SIAM J. Optim.
//! 13(3), 2003): the bounds whose multiplier has the wrong sign are
//! released, the violated bounds are fixed (at the violated side), and the
//! reduced system is solved again, up to [`MAX_PASSES`] times. A point that
//! passes is a KKT point (and passes the final check like any other); one
//! that still fails after the last pass, or a prediction that is wrong on a
//! general row, leaves the solve to the dual active-set iteration,
//! warm-started from the original prediction. Every release and fix counts
//! as one working-set change (the passes stop short of
//! [`DualActiveSetSettings::max_iterations`](super::DualActiveSetSettings::max_iterations)). This is the shape of MPC solves whose warm
//! start is right or nearly right: input saturation predicted by the
//! shifted working set, or nothing active.

use super::bounds_check::{Gradient, SMALL_N};
use super::factor::max_abs;
use super::reduced_factor::ReducedFactor;
use super::{DualActiveSet, RowState, Side};
use crate::problem::{QpStatus, SolveInfo};

/// No row / no column.
pub(super) const NONE: usize = usize::MAX;

/// Most reduced solves of one bounds-path attempt (the first one included).
pub(super) const MAX_PASSES: u32 = 4;

/// Set-up data and buffers of the bounds path (sized once).
#[derive(Clone, Debug)]
pub(super) struct BoundsPath {
    /// Per row: the column of its one nonzero if it is a hard simple bound,
    /// else [`NONE`]; and that nonzero.
    pub(super) col: Vec<usize>,
    pub(super) coef: Vec<f64>,
    /// `1 / coef` (zero where `coef` is).
    inv_coef: Vec<f64>,
    /// Per variable: the working bound row fixing it, or [`NONE`], and the
    /// side it is fixed at.
    pub(super) var_row: Vec<usize>,
    pub(super) var_side: Vec<Side>,
    /// Per row: whether it is a working bound of this pass.
    working: Vec<bool>,
    /// Free and fixed variables of this pass (the first `n_free`,
    /// `n_fixed` entries; plain arrays: no capacity checks per entry).
    pub(super) free: Vec<usize>,
    pub(super) fixed: Vec<usize>,
    pub(super) n_free: usize,
    pub(super) n_fixed: usize,
    /// Factors of `H_FF`.
    pub(super) reduced: ReducedFactor,
    /// `H u + f` and the cached `H_B u_B`.
    pub(super) gradient: Gradient,
    /// Right-hand side / solution of the reduced system.
    rhs: Vec<f64>,
    /// Whether a fixed variable's multiplier of the last pass is not the
    /// finite `fl(-g_c / G_ic)` (set to zero for a wrong sign at rounding
    /// level, or not finite): then the check forms the residuals of the
    /// fixed variables (`bounds_check` module docs).
    pub(super) form_fixed: bool,
    /// `max_c |u_c|` of the last pass.
    pub(super) umax: f64,
    /// Whether every row is a hard simple bound (then `G u` needs no
    /// product with `G`, and wrong predictions are corrected by passes).
    all_simple: bool,
}

impl BoundsPath {
    pub(super) fn new(n: usize, m: usize) -> Self {
        BoundsPath {
            col: vec![NONE; m],
            coef: vec![0.0; m],
            inv_coef: vec![0.0; m],
            var_row: vec![NONE; n],
            var_side: vec![Side::Lower; n],
            working: vec![false; m],
            free: vec![0; n],
            fixed: vec![0; n],
            n_free: 0,
            n_fixed: 0,
            reduced: ReducedFactor::new(n),
            gradient: Gradient::new(n),
            rhs: vec![0.0; n],
            form_fixed: false,
            umax: 0.0,
            all_simple: false,
        }
    }

    /// Whether row `i` is a hard simple bound (a row this path can fix).
    pub(super) fn is_simple(&self, i: usize) -> bool {
        self.col[i] != NONE
    }

    /// Whether every row is a hard simple bound.
    pub(super) fn all_simple(&self) -> bool {
        self.all_simple
    }

    /// Forgets the factors of `H_FF` (after `H` changed).
    pub(super) fn invalidate_factor(&mut self) {
        self.reduced.invalidate();
        self.gradient.invalidate();
    }

    /// Records row `i` (`raw`, its nonzeros in `span`).
    pub(super) fn set_row(&mut self, i: usize, raw: &[f64], span: (usize, usize), hard: bool) {
        let (a, b) = span;
        let simple = hard && b == a + 1 && raw[a] != 0.0;
        self.col[i] = if simple { a } else { NONE };
        self.coef[i] = if simple { raw[a] } else { 0.0 };
        self.inv_coef[i] = if simple { 1.0 / raw[a] } else { 0.0 };
        self.all_simple = self.col.iter().all(|&c| c != NONE);
    }
}

/// What one pass of the bounds path found.
enum Pass {
    /// Every multiplier has its sign and every row holds.
    Optimal(u32),
    /// This many bounds were released or fixed for the next pass.
    Changed(u32),
    /// Not for this path (a general row is violated, a variable would be
    /// fixed twice, `H_FF` did not factor).
    Decline,
}

impl DualActiveSet {
    /// Solves along the bounds path if the prediction in `state_prev` has
    /// only working simple bounds on their hard piece (module docs); `cold`:
    /// the prediction is empty (no need to read it). `None`: not
    /// applicable, or the prediction could not be corrected; nothing the
    /// dual path needs has been changed.
    pub(super) fn bounds_path(
        &mut self,
        f: &[f64],
        lo: &[f64],
        hi: &[f64],
        cold: bool,
    ) -> Option<SolveInfo> {
        if self.special {
            return None;
        }
        let bp = &mut self.bounds;
        bp.var_row.fill(NONE);
        if !cold {
            let m = self.m;
            let (var_row, var_side) = (&mut bp.var_row[..], &mut bp.var_side[..]);
            for (i, (&state, &c)) in self.state_prev[..m].iter().zip(&bp.col[..m]).enumerate() {
                match state {
                    RowState::Inactive => {}
                    RowState::Working { side, quad: false } => {
                        if c == NONE || var_row[c] != NONE {
                            return None;
                        }
                        var_row[c] = i;
                        var_side[c] = side;
                    }
                    _ => return None,
                }
            }
        }
        self.bounds_passes(f, lo, hi)
    }

    /// The passes from the prediction in `bounds.var_row`, `var_side`.
    pub(super) fn bounds_passes(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Option<SolveInfo> {
        let passes = if self.bounds.all_simple {
            MAX_PASSES
        } else {
            1
        };
        let mut changes = 0;
        // A pass writes only its fixed rows' multipliers and no slack:
        // zeroed once here, and the multipliers again after a pass that
        // changed the fixed set (rare).
        self.y.fill(0.0);
        self.s.fill(0.0);
        for _ in 0..passes {
            match self.bounds_pass(f, lo, hi) {
                Pass::Optimal(active) => return self.bounds_accept(f, lo, hi, active, changes),
                // The passes stay within the iteration cap; beyond it the
                // dual path takes over (and keeps the cap itself).
                Pass::Changed(c) if changes + c < self.settings.max_iterations => {
                    changes += c;
                    self.y.fill(0.0);
                }
                Pass::Changed(_) => return None,
                Pass::Decline => return None,
            }
        }
        None
    }

    /// One reduced solve with the variables of `bounds.var_row` fixed; on
    /// a wrong sign or a violated bound, the fixed set of the next pass.
    fn bounds_pass(&mut self, f: &[f64], lo: &[f64], hi: &[f64]) -> Pass {
        let (n, m) = (self.n, self.m);
        let bp = &mut self.bounds;
        bp.working.fill(false);
        let (mut n_free, mut n_fixed) = (0, 0);
        {
            // Local slices: no reloads of the buffers through `self`.
            let (u, working) = (&mut self.u[..n], &mut bp.working[..m]);
            let (free, fixed) = (&mut bp.free[..n], &mut bp.fixed[..n]);
            let (lo, hi, inv_coef) = (&lo[..m], &hi[..m], &bp.inv_coef[..m]);
            for (c, (&i, &side)) in bp.var_row[..n].iter().zip(&bp.var_side[..n]).enumerate() {
                if i == NONE {
                    free[n_free] = c;
                    n_free += 1;
                } else {
                    working[i] = true;
                    fixed[n_fixed] = c;
                    n_fixed += 1;
                    let b = if side == Side::Upper { hi[i] } else { lo[i] };
                    u[c] = b * inv_coef[i];
                }
            }
        }
        (bp.n_free, bp.n_fixed) = (n_free, n_fixed);
        let k = n_free;
        let unconstrained = k == n;
        // `u` is formed here, not by the dual path's `primal`.
        self.u_err = f64::INFINITY;
        if unconstrained && !self.u0_fresh {
            // Nothing fixed: the unconstrained minimiser (the dual path
            // reuses it if this path declines).
            self.unconstrained(f);
        }
        let bp = &mut self.bounds;
        let h = self.check.h();
        if unconstrained {
            self.u.copy_from_slice(&self.u0);
        } else if n <= SMALL_N {
            // A tighter kernel for small `n` (bounds_check docs).
            let (free, reduced) = (&bp.free[..k], &mut bp.reduced);
            let solve = |rhs: &mut [f64]| {
                let ok = reduced.prepare(h, free);
                if ok {
                    reduced.solve(rhs);
                }
                ok
            };
            let (u, rhs) = (&mut self.u[..n], &mut bp.rhs[..k]);
            if !bp.gradient.form_small(h, free, u, f, rhs, solve) {
                return Pass::Decline;
            }
        } else {
            // The fixed columns' part of the gradient, and from it the
            // reduced right-hand side -(f_F + H_FB u_B).
            let (free, fixed) = (&bp.free[..k], &bp.fixed[..n_fixed]);
            bp.gradient.form_fixed_part(h, fixed, &self.u);
            if k > 0 {
                let hb = bp.gradient.fixed_part();
                for (x, &r) in bp.rhs.iter_mut().zip(free) {
                    *x = -(f[r] + hb[r]);
                }
                if !bp.reduced.prepare(h, free) {
                    return Pass::Decline;
                }
                bp.reduced.solve(&mut bp.rhs[..k]);
                for (&r, &x) in free.iter().zip(&bp.rhs[..k]) {
                    self.u[r] = x;
                }
            }
            // Gradient H u + f (kept for the final check) and the
            // multipliers of the fixed variables.
            bp.gradient.form(h, free, &self.u, f);
        }
        let umax = max_abs(&self.u);
        bp.umax = umax;
        let dtol = self.settings.dual_tolerance;
        let mut changes = 0;
        bp.form_fixed = false;
        {
            let (y_out, grad) = (&mut self.y[..m], &bp.gradient.grad[..n]);
            for &c in &bp.fixed[..n_fixed] {
                let i = bp.var_row[c];
                let g = grad[c];
                let mut y = -g * bp.inv_coef[i];
                let wrong = match bp.var_side[c] {
                    Side::Upper => y < 0.0,
                    Side::Lower => y > 0.0,
                } && lo[i] != hi[i];
                if wrong {
                    // A multiplier of the wrong sign at rounding level is zero.
                    let scale = 1.0 + f[c].abs() + self.check.h_l1(c) * umax;
                    if g.abs() > dtol * scale {
                        if !bp.all_simple {
                            return Pass::Decline;
                        }
                        // Released for the next pass.
                        bp.var_row[c] = NONE;
                        changes += 1;
                    }
                    y = 0.0;
                    bp.form_fixed = true;
                }
                bp.form_fixed |= !y.is_finite();
                y_out[i] = y;
            }
        }
        // Every other row within its bounds (as the dual path's test).
        if unconstrained {
            self.w.copy_from_slice(&self.w0);
        } else if bp.all_simple {
            let (w, u) = (&mut self.w[..m], &self.u[..n]);
            for (((w, &a), &c), &s) in w
                .iter_mut()
                .zip(&bp.coef[..m])
                .zip(&bp.col[..m])
                .zip(&self.inv_norm[..m])
            {
                *w = a * u[c] * s;
            }
        } else {
            self.gh.mul(&self.u, &mut self.w);
        }
        // Branch-free (it vectorises): no row may be violated, and the
        // active rows are the working bounds and the rows at a bound.
        let ptol = self.settings.primal_tolerance;
        let (mut ok, mut active) = (true, 0u32);
        let rows = self.w[..m]
            .iter()
            .zip(&self.lo_s[..m])
            .zip(&self.hi_s[..m])
            .zip(&bp.working[..m]);
        for (((&w, &l), &h), &working) in rows {
            let violated = (w - h > ptol * (1.0 + h.abs())) | (l - w > ptol * (1.0 + l.abs()));
            let near_l = (l.abs() < f64::INFINITY) & ((w - l).abs() <= ptol * (1.0 + l.abs()));
            let near_h = (h.abs() < f64::INFINITY) & ((w - h).abs() <= ptol * (1.0 + h.abs()));
            ok &= working | !violated;
            active += u32::from(working | near_l | near_h);
        }
        if ok && changes == 0 {
            return Pass::Optimal(active);
        }
        if !bp.all_simple {
            return Pass::Decline;
        }
        // Fix the violated bounds at their violated side.
        for i in 0..m {
            let (w, l, h) = (self.w[i], self.lo_s[i], self.hi_s[i]);
            let side = if bp.working[i] {
                continue;
            } else if w - h > ptol * (1.0 + h.abs()) {
                Side::Upper
            } else if l - w > ptol * (1.0 + l.abs()) {
                Side::Lower
            } else {
                continue;
            };
            let c = bp.col[i];
            if bp.var_row[c] != NONE && bp.var_row[c] != i {
                // Another row of the same variable is fixed: two bounds on
                // one variable are left to the dual path.
                return Pass::Decline;
            }
            bp.var_row[c] = i;
            bp.var_side[c] = side;
            changes += 1;
        }
        Pass::Changed(changes)
    }

    /// The point of the last pass passed the signs and the rows: runs the
    /// final check and, if it passes, makes its working set the next warm
    /// start.
    fn bounds_accept(
        &mut self,
        f: &[f64],
        lo: &[f64],
        hi: &[f64],
        active: u32,
        changes: u32,
    ) -> Option<SolveInfo> {
        let unconstrained = self.bounds.n_fixed == 0;
        self.residual = if unconstrained {
            self.unconstrained_residual(f, lo, hi)
        } else {
            self.bounds_residual(f, lo, hi)
        };
        if self.residual > self.settings.check_tolerance {
            return None;
        }
        // The solution's working set becomes the next warm start. The
        // dual path's Gram factor was not kept up: rebuilt when next used.
        self.clear_working_set();
        self.factor_valid = false;
        let bp = &self.bounds;
        let (state, yh) = (&mut self.state[..self.m], &mut self.yh[..self.m]);
        let (y, norm) = (&self.y[..self.m], &self.norm[..self.m]);
        for &c in &bp.fixed[..bp.n_fixed] {
            let i = bp.var_row[c];
            state[i] = RowState::Working {
                side: bp.var_side[c],
                quad: false,
            };
            yh[i] = y[i] * norm[i];
            self.ws.push(i);
        }
        self.n_hard = self.ws.len();
        Some(SolveInfo {
            status: QpStatus::Solved,
            iterations: changes,
            active_rows: active,
        })
    }
}
