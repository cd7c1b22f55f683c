//! The unconstrained minimiser `u0 = -H^{-1} f` as the solution of a
//! solve whose rows it satisfies: formed (or taken from the cost cache),
//! checked against every row in one branch-free scan that also gives the
//! final check's row residuals, and accepted with zero multipliers and
//! slacks (its stationarity bounded as in module `verify`).

use super::*;

impl DualActiveSet {
    /// The unconstrained minimiser `u0 = -H^{-1} f` and its normalised row
    /// values `w0`, from the cache of cost directions when `f` lies in its
    /// span (`cost_basis`), and the terms of the bound on `H u0 + f`.
    pub(super) fn unconstrained(&mut self, f: &[f64]) {
        let f_max = max_abs(f);
        let residual = self.basis.project(f, f_max, self.check.generation());
        let in_span = residual <= cost_basis::IN_SPAN * f_max;
        // Whether the projection's residual belongs to the coefficients
        // used (not after a direction was added).
        let projected = in_span.then_some(residual);
        if !in_span {
            match self.basis.add_residual() {
                Some(slot) => {
                    let q = self.basis.direction(slot);
                    minus_inverse_times(&self.h_inv, &self.h_inv_span, q, &mut self.u0);
                    self.gh.mul(&self.u0, &mut self.w0);
                    self.basis.set_products(slot, &self.u0, &self.w0);
                }
                None => {
                    minus_inverse_times(&self.h_inv, &self.h_inv_span, f, &mut self.u0);
                    self.gh.mul(&self.u0, &mut self.w0);
                    self.u0_bound = cost_basis::Bound {
                        f_scale: f_max,
                        ..Default::default()
                    };
                    self.unconstrained_done();
                    return;
                }
            }
        }
        self.u0_bound = self
            .basis
            .combine(f, &mut self.u0, &mut self.w0, f_max, projected);
        self.unconstrained_done();
    }

    pub(super) fn unconstrained_done(&mut self) {
        (self.u0_max, self.u0_finite) = max_abs_finite(&self.u0);
        self.u0_fresh = true;
    }

    /// The unconstrained minimiser (formed, no special rows) as the
    /// solution if it satisfies every row: the final check (its
    /// stationarity bounded in O(1) after one pass over `f`, verify module
    /// docs) and the outputs in one scan of the rows. `None` if a row is
    /// violated.
    pub(super) fn accept_unconstrained(
        &mut self,
        f: &[f64],
        lo: &[f64],
        hi: &[f64],
    ) -> Option<SolveInfo> {
        if !self.u0_finite {
            self.residual = f64::INFINITY;
            return Some(self.fallback_unconstrained(QpStatus::NumericalError, 0));
        }
        let (feasible, active, rows) = self.unconstrained_rows(lo, hi);
        if !feasible {
            return None;
        }
        self.drop_working_set();
        // `u`, `w` are `u0`, `w0` (which the next solve forms again).
        std::mem::swap(&mut self.u, &mut self.u0);
        std::mem::swap(&mut self.w, &mut self.w0);
        self.u0_fresh = false;
        (self.u_err, self.coef_err) = (0.0, 0.0);
        if !self.outputs_zero {
            self.y.fill(0.0);
            self.s.fill(0.0);
            self.outputs_zero = true;
        }
        let residual = self.unconstrained_stationarity(f).max(rows);
        self.residual = if residual.is_nan() {
            f64::INFINITY
        } else {
            residual
        };
        let status = if self.residual <= self.settings.check_tolerance {
            QpStatus::Solved
        } else {
            QpStatus::Inaccurate
        };
        Some(SolveInfo {
            status,
            iterations: 0,
            active_rows: active,
        })
    }

    /// Whether the unconstrained minimiser satisfies every row.
    pub(super) fn unconstrained_is_feasible(&self) -> bool {
        let ptol = self.settings.primal_tolerance;
        // Branch-free (zero rows have w0 = 0 and bounds 0 here): the test
        // of the unconstrained try's scan.
        let rows = self.w0.iter().zip(&self.lo_s).zip(&self.hi_s);
        rows.fold(true, |ok, ((&w, &l), &h)| {
            ok & verify::unconstrained_row_holds(w, l, h, ptol)
        })
    }
}
