//! Replacing `H` of a set-up [`DualActiveSet`] without a new set-up: for
//! MPC on a model linearized along the horizon, whose condensed Hessian
//! changes every step while `G` stays.
//!
//! The new `H` is checked (shape, finite, symmetric as in
//! [`QpProblem::check`](crate::QpProblem::check)) and factored into a spare
//! buffer with the relative pivot test of the set-up; only when that
//! succeeds does it replace the old factor, so a refused `H` leaves the
//! solver as it was. Then everything that rests on `H` is formed again in
//! the buffers of the set-up, exploiting sparse rows of `G`:
//!
//! * `X = L^{-1}` column by column (column `c` is zero above `c`) and
//!   `H^{-1} = X' X`, n^3/6 multiply-adds each;
//! * per row, with `G_i` nonzero on the columns `a..b` only,
//!   `H^{-1} G_i' = sum_c G_ic (H^{-1})_c` and `L^{-1} G_i' = sum_c G_ic X_c`
//!   (O(n (b - a))), `nu_i^2 = G_i H^{-1} G_i'`;
//! * the Gram matrix `P_ij = G_j (H^{-1} G_i') / (nu_i nu_j)`, a dot product
//!   over the columns of row `j` only (O(m^2 (b - a))).
//!
//! For the box and increment rows of an MPC (one or two nonzeros) this is
//! O(n^3 / 2 + m n + m^2) instead of the set-up's O(n^3 + m n^2 + m^2 n).
//! The a-priori bound on the unconstrained point's stationarity residual
//! (module `verify`; O(n^3)) is not formed: after an update that residual
//! is always formed directly (O(n^2) per solve). No allocation. The working
//! set stays as the warm start; its factors are rebuilt.

use nalgebra::DMatrix;

use super::factor::{axpy, dot};
use super::DualActiveSet;
use crate::problem::{check_matrix, check_symmetric, QpError};

impl DualActiveSet {
    /// Replaces the Hessian `H` (same shape) and forms again everything that
    /// rests on it; `G`, the soft rows and the settings stay. No allocation.
    /// See the [module docs](super) and `hessian.rs` for the cost.
    ///
    /// Errors (the solver is then unchanged): [`QpError::Shape`] for another
    /// shape, [`QpError::NotFinite`], [`QpError::NotSymmetric`], and
    /// [`QpError::NotPositiveDefinite`] under the relative pivot test of
    /// [`DualActiveSet::new`].
    pub fn update_hessian(&mut self, h: &DMatrix<f64>) -> Result<(), QpError> {
        let n = self.n;
        if h.nrows() != n || h.ncols() != n {
            return Err(QpError::Shape {
                what: "new H must have the shape of the set-up H",
            });
        }
        check_matrix("H", h)?;
        check_symmetric(h)?;
        self.chol_spare
            .refactor(h, self.settings.pivot_tolerance)
            .map_err(|(row, relative_pivot)| QpError::NotPositiveDefinite {
                row,
                relative_pivot,
            })?;
        std::mem::swap(&mut self.chol, &mut self.chol_spare);
        self.inverse_from_factor();
        self.check.set_hessian(h);
        self.rows_from_inverse();
        self.factor_valid = false;
        self.bounds.invalidate_factor();
        Ok(())
    }

    /// `X = L^{-1}` into `l_inv` (column-major), `H^{-1} = X' X` into
    /// `h_inv` and the spans of its columns.
    fn inverse_from_factor(&mut self) {
        let n = self.n;
        for c in 0..n {
            let col = &mut self.l_inv[c * n..(c + 1) * n];
            col[..c].fill(0.0);
            self.chol.solve_lower_unit_from(c, col);
        }
        for i in 0..n {
            for j in i..n {
                let v = dot(
                    &self.l_inv[i * n + j..(i + 1) * n],
                    &self.l_inv[j * n + j..(j + 1) * n],
                );
                self.h_inv[i * n + j] = v;
                self.h_inv[j * n + i] = v;
            }
        }
        for (c, span) in self.h_inv_span.iter_mut().enumerate() {
            let col = &self.h_inv[c * n..(c + 1) * n];
            let first = col.iter().position(|&x| x != 0.0).unwrap_or(0);
            let last = col.iter().rposition(|&x| x != 0.0).map_or(0, |r| r + 1);
            *span = (first, last.max(first));
        }
    }

    /// `nu`, the normalised rows, `H^{-1} Gh'`, `L^{-1} Gh'`, the penalties
    /// and the Gram matrix of every nonzero row from `h_inv`, `l_inv` and
    /// the sparse rows of `G` (the zero rows stay zero).
    fn rows_from_inverse(&mut self) {
        let (n, m) = (self.n, self.m);
        for i in 0..m {
            let (a, b) = self.span[i];
            let raw = &self.g_raw[i * n..(i + 1) * n];
            if raw[a..b].iter().all(|&x| x == 0.0) {
                continue;
            }
            let zc = &mut self.zc[i * n..(i + 1) * n];
            let mh = &mut self.mh[i * n..(i + 1) * n];
            zc.fill(0.0);
            mh.fill(0.0);
            for c in a..b {
                let g = raw[c];
                if g != 0.0 {
                    axpy(g, &self.h_inv[c * n..(c + 1) * n], zc);
                    axpy(g, &self.l_inv[c * n + c..(c + 1) * n], &mut mh[c..]);
                }
            }
            let nu = dot(&raw[a..b], &zc[a..b]).max(0.0).sqrt();
            let ok = nu > 0.0 && nu.is_finite();
            let inv = if ok { 1.0 / nu } else { 0.0 };
            zc.iter_mut().for_each(|x| *x *= inv);
            mh.iter_mut().for_each(|x| *x *= inv);
            self.norm[i] = if ok { nu } else { 0.0 };
            self.inv_norm[i] = inv;
            if ok {
                self.gh
                    .set_row_divided(i, &self.g_raw[i * n..(i + 1) * n], nu);
            } else {
                self.gh.clear_row(i);
            }
            self.scale_row(i);
        }
        self.rows_changed();
        // P_ij = G_j (H^{-1} Gh_i') / nu_j over the columns of row j only
        // (short rows: a plain loop, no call).
        for i in 0..m {
            let zi = &self.zc[i * n..(i + 1) * n];
            for j in i..m {
                let (a, b) = self.span[j];
                let raw = &self.g_raw[j * n + a..j * n + b];
                let p = if b - a <= 4 {
                    raw.iter().zip(&zi[a..b]).map(|(g, z)| g * z).sum::<f64>()
                } else {
                    dot(&zi[a..b], raw)
                } * self.inv_norm[j];
                self.gram[i * m + j] = p;
                self.gram[j * m + i] = p;
            }
        }
    }
}
