//! The outputs of a solve: the solution, multipliers and slacks in the
//! problem's units from the scaled multipliers and the primal point, the
//! final check before the status is reported, and the unconstrained
//! fallback.

use super::*;

impl DualActiveSet {
    /// Writes the outputs for `status` from the current multipliers and the
    /// primal point `u`, `w` formed from them.
    pub(super) fn finish(
        &mut self,
        status: QpStatus,
        iterations: u32,
        f: &[f64],
        lo: &[f64],
        hi: &[f64],
    ) -> SolveInfo {
        self.residual = f64::INFINITY;
        if status == QpStatus::NumericalError || self.u.iter().any(|x| !x.is_finite()) {
            return self.fallback_unconstrained(QpStatus::NumericalError, iterations);
        }
        let active = if self.special {
            self.outputs_general(lo, hi)
        } else {
            self.outputs(lo, hi)
        };
        let tol = self.settings.check_tolerance;
        let status = match status {
            QpStatus::Solved => {
                self.residual = self.final_residual(f, lo, hi, false);
                if self.residual <= tol {
                    QpStatus::Solved
                } else {
                    QpStatus::Inaccurate
                }
            }
            QpStatus::Infeasible if !self.certifies_infeasibility(lo, hi) => {
                self.has_certificate = false;
                QpStatus::NumericalError
            }
            other => other,
        };
        if matches!(
            status,
            QpStatus::Infeasible | QpStatus::Inaccurate | QpStatus::NumericalError
        ) {
            self.clear_working_set();
        }
        SolveInfo {
            status,
            iterations,
            active_rows: active,
        }
    }

    /// [`Self::finish`]'s outputs without zero rows and soft rows with
    /// `lo > hi`: only working and fixed rows have multipliers, only soft
    /// ones on their slack piece or fixed have slacks. Returns the active
    /// rows (working, fixed, or within the primal tolerance of a bound).
    pub(super) fn outputs(&mut self, lo: &[f64], hi: &[f64]) -> u32 {
        let ptol = self.settings.primal_tolerance;
        // Branch-free.
        let mut active = 0;
        let rows = self
            .w
            .iter()
            .zip(&self.lo_s)
            .zip(&self.hi_s)
            .zip(&self.state);
        for (((&w, &l), &h), &state) in rows {
            // Distances to the bounds, infinite for an infinite bound.
            let (dl, dh) = ((w - l).abs(), (h - w).abs());
            let near_l = (dl <= ptol * (1.0 + l.abs())) & (dl < f64::INFINITY);
            let near_h = (dh <= ptol * (1.0 + h.abs())) & (dh < f64::INFINITY);
            active += u32::from(near_l | near_h | (state != RowState::Inactive));
        }
        self.y.fill(0.0);
        self.s.fill(0.0);
        for &j in self.ws.iter().chain(&self.fixed) {
            self.y[j] = self.yh[j] * self.inv_norm[j];
            let on_slack = matches!(
                self.state[j],
                RowState::Fixed { .. } | RowState::Working { quad: true, .. }
            );
            if on_slack && !self.hard[j] {
                let gu = self.w[j] * self.norm[j];
                self.s[j] = (lo[j] - gu).max(gu - hi[j]).max(0.0);
            }
        }
        active
    }

    /// [`Self::finish`]'s outputs, row by row, for any data.
    pub(super) fn outputs_general(&mut self, lo: &[f64], hi: &[f64]) -> u32 {
        let ptol = self.settings.primal_tolerance;
        let mut active = 0;
        for i in 0..self.m {
            let nu = self.norm[i];
            let gu = self.w[i] * nu;
            let (l, h) = (lo[i], hi[i]);
            let at_bound = |b: f64| b.is_finite() && (gu - b).abs() <= ptol * (nu + b.abs());
            let viol = (l - gu).max(gu - h).max(0.0);
            let (yi, si) = if nu == 0.0 {
                match self.kind[i] {
                    Kind::Hard => (0.0, 0.0),
                    _ if viol > 0.0 => {
                        let cap = self.rho1[i] + self.rho2[i] * viol;
                        (if -h >= l { cap } else { -cap }, viol)
                    }
                    _ => (0.0, 0.0),
                }
            } else {
                let slack_free = l <= h
                    && matches!(
                        self.state[i],
                        RowState::Inactive | RowState::Working { quad: false, .. }
                    );
                let si = if self.kind[i] == Kind::Hard || slack_free {
                    0.0
                } else {
                    viol
                };
                (self.yh[i] * self.inv_norm[i], si)
            };
            self.y[i] = yi;
            self.s[i] = si;
            if self.state[i] != RowState::Inactive || si > 0.0 || at_bound(l) || at_bound(h) {
                active += 1;
            }
        }
        active
    }

    /// Unconstrained minimiser, zero multipliers and slacks, cold next start.
    pub(super) fn fallback_unconstrained(
        &mut self,
        status: QpStatus,
        iterations: u32,
    ) -> SolveInfo {
        self.u.copy_from_slice(&self.u0);
        self.y.fill(0.0);
        self.s.fill(0.0);
        self.clear_working_set();
        SolveInfo {
            status,
            iterations,
            active_rows: 0,
        }
    }
}
