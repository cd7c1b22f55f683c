//! Replacing `H` of a set-up [`DualActiveSet`] without a new set-up: for
//! MPC on a model linearized along the horizon, whose condensed Hessian
//! changes every step while `G` stays.
//!
//! The new `H` is checked (shape, finite, symmetric as in
//! [`QpProblem::check`](crate::QpProblem::check), in one pass over its
//! lower triangle) and factored into a spare buffer with the relative pivot
//! test of the set-up; only when that succeeds does it replace the old
//! factor, so a refused `H` leaves the solver as it was. Then everything
//! that rests on `H` is formed again in the buffers of the set-up,
//! exploiting sparse rows of `G`:
//!
//! * `X = L^{-1}` column by column (column `c` is zero above `c`) and
//!   `H^{-1} = X' X`, n^3/6 multiply-adds each (the entries `(i, j)`,
//!   `i <= j`, are dot products of the columns `i` and `j` of `X` below
//!   row `j`, four `i` at a time so that column `j` is read once for four);
//! * per row, with `G_i` nonzero on the columns `a..b` only,
//!   `nu_i^2 = G_i H^{-1} G_i'` from the entries of `H^{-1}` in that block
//!   and `H^{-1} Gh_i' = sum_c (G_ic / nu_i) (H^{-1})_c` (O(n (b - a)));
//! * the Gram matrix `P = Gh H^{-1} Gh'`: with `Z = H^{-1} Gh'` stored
//!   transposed (column `c` of `Z'` is entry `c` of every row's
//!   `H^{-1} Gh_i'`), row `j` of `P` is `sum_c Gh_jc Z'_c`, a few
//!   contiguous `axpy`s of length `m` (only the part right of the diagonal,
//!   then mirrored: `P` stays exactly symmetric), O(m nnz(G)).
//!
//! For the box and increment rows of an MPC (one or two nonzeros) this is
//! O(n^3 / 2 + m n + m^2) instead of the set-up's O(n^3 + m n^2 + m^2 n).
//! What depends only on the pattern of `G` and on which rows are zero (the
//! runs of `Gh`, the bounds path's simple rows, the list of zero rows) is
//! formed again only if that changed (a row became zero or nonzero, or an
//! entry `G_ic / nu_i` is or was zero by underflow). The a-priori bound on
//! the unconstrained point's stationarity residual (module `verify`;
//! O(n^3)) is not formed: after an update that residual is always formed
//! directly (O(n^2) per solve). No allocation. The working set stays as
//! the warm start; its factors are rebuilt.

use nalgebra::DMatrix;

use super::factor::{axpy, dot, dot4};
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
        check_hessian(h)?;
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
        self.gram_from_rows();
        self.factor_valid = false;
        self.bounds.invalidate_factor();
        Ok(())
    }

    /// `X = L^{-1}` into `l_inv` (column-major), `H^{-1} = X' X` into
    /// `h_inv` and the spans of its columns.
    fn inverse_from_factor(&mut self) {
        let n = self.n;
        self.chol.inverse_lower(&mut self.l_inv);
        // (X'X)_ij = X_j[j..] . X_i[j..] for i <= j (X_i is zero above i).
        let x = &self.l_inv;
        for j in 0..n {
            let xj = &x[j * n + j..(j + 1) * n];
            let mut i = 0;
            while i + 4 <= j + 1 {
                let col = |r: usize| &x[r * n + j..(r + 1) * n];
                let v = dot4([col(i), col(i + 1), col(i + 2), col(i + 3)], xj);
                for (r, v) in (i..i + 4).zip(v) {
                    self.h_inv[r * n + j] = v;
                    self.h_inv[j * n + r] = v;
                }
                i += 4;
            }
            for r in i..=j {
                let v = dot(&x[r * n + j..(r + 1) * n], xj);
                self.h_inv[r * n + j] = v;
                self.h_inv[j * n + r] = v;
            }
        }
        for (c, span) in self.h_inv_span.iter_mut().enumerate() {
            let col = &self.h_inv[c * n..(c + 1) * n];
            let first = col.iter().position(|&x| x != 0.0).unwrap_or(0);
            let last = col.iter().rposition(|&x| x != 0.0).map_or(0, |r| r + 1);
            *span = (first, last.max(first));
        }
    }

    /// `nu`, the normalised rows, `H^{-1} Gh'` and the penalties of every
    /// nonzero row from `h_inv` and the sparse rows of `G` (the zero rows
    /// stay zero); what rests on the pattern of `Gh` only if it changed.
    fn rows_from_inverse(&mut self) {
        let (n, m) = (self.n, self.m);
        let mut pattern_changed = false;
        for i in 0..m {
            let (a, b) = self.span[i];
            let raw = &self.g_raw[i * n..(i + 1) * n];
            if raw[a..b].iter().all(|&x| x == 0.0) {
                continue;
            }
            // nu^2 = G_i H^{-1} G_i' over the block a..b of H^{-1}.
            let mut nu2 = 0.0;
            for c in a..b {
                if raw[c] != 0.0 {
                    nu2 += raw[c] * dot(&raw[a..b], &self.h_inv[c * n + a..c * n + b]);
                }
            }
            let nu = nu2.max(0.0).sqrt();
            let ok = nu > 0.0 && nu.is_finite();
            let inv = if ok { 1.0 / nu } else { 0.0 };
            let zc = &mut self.zc[i * n..(i + 1) * n];
            let mut first = true;
            for c in a..b {
                let g = raw[c] * inv;
                if raw[c] != 0.0 {
                    let col = &self.h_inv[c * n..(c + 1) * n];
                    if first {
                        zc.iter_mut().zip(col).for_each(|(z, h)| *z = g * h);
                        first = false;
                    } else {
                        axpy(g, col, zc);
                    }
                }
            }
            // The pattern of Gh_i = G_i / nu_i, before and after (set by
            // `set_row_divided`, whose quotients these are).
            let old = self.norm[i];
            let underflow = |d: f64| raw[a..b].iter().any(|&x| x != 0.0 && x / d == 0.0);
            pattern_changed |=
                (old > 0.0) != ok || (old > 0.0 && underflow(old)) || (ok && underflow(nu));
            self.norm[i] = if ok { nu } else { 0.0 };
            self.inv_norm[i] = inv;
            if ok {
                // Outside its span the row is zero in G and in Gh (set-up).
                let raw = &self.g_raw[i * n..(i + 1) * n];
                self.gh.set_row_span_divided(i, raw, (a, b), nu);
            } else {
                self.gh.clear_row(i);
            }
            self.scale_penalties(i);
        }
        if pattern_changed {
            for i in 0..m {
                self.scale_row(i);
            }
            self.rows_changed();
        }
    }

    /// The Gram matrix `P = Gh H^{-1} Gh'` from `zc` and the sparse rows
    /// (module docs), with `mh` as the scratch for `zc` transposed.
    fn gram_from_rows(&mut self) {
        let (n, m) = (self.n, self.m);
        let zt = &mut self.mh[..n * m];
        for (i, z) in self.zc.chunks_exact(n).enumerate() {
            for (c, &x) in z.iter().enumerate() {
                zt[c * m + i] = x;
            }
        }
        for j in 0..m {
            let (a, b) = self.span[j];
            let raw = &self.g_raw[j * n..(j + 1) * n];
            let inv = self.inv_norm[j];
            let row = &mut self.gram[j * m + j..(j + 1) * m];
            row.fill(0.0);
            if inv == 0.0 {
                continue;
            }
            for c in a..b {
                if raw[c] != 0.0 {
                    axpy(raw[c] * inv, &zt[c * m + j..(c + 1) * m], row);
                }
            }
        }
        for j in 0..m {
            for i in j + 1..m {
                self.gram[i * m + j] = self.gram[j * m + i];
            }
        }
    }
}

/// `check_matrix("H", h)` and `check_symmetric(h)` in two branch-free
/// passes (the largest magnitude and whether every entry is finite, then
/// the lower triangle against the upper); on a failure the error comes
/// from those functions.
fn check_hessian(h: &DMatrix<f64>) -> Result<(), QpError> {
    let n = h.nrows();
    let s = h.as_slice();
    // `a > m` is false for NaN: the maxima skip it, `bad` flags it.
    let (mut amax, mut bad) = ([0.0f64; 4], false);
    let chunks = s.chunks_exact(4);
    for &x in chunks.remainder() {
        let a = x.abs();
        amax[0] = if a > amax[0] { a } else { amax[0] };
        bad |= !x.is_finite();
    }
    for x in chunks {
        for (m, &x) in amax.iter_mut().zip(x) {
            let a = x.abs();
            *m = if a > *m { a } else { *m };
            bad |= !x.is_finite();
        }
    }
    if bad {
        check_matrix("H", h)?;
    }
    let tol = 1e-12 * amax.iter().fold(1.0f64, |a, &m| a.max(m));
    let mut asym = false;
    for j in 0..n {
        for i in j + 1..n {
            asym |= (s[j * n + i] - s[i * n + j]).abs() > tol;
        }
    }
    if bad || asym {
        check_symmetric(h)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{QpProblem, SoftPenalty};
    use crate::DualActiveSetSettings;

    /// A dense SPD matrix (condition number about 1e3) scaled by `scale`.
    fn spd(n: usize, seed: u64, scale: f64) -> DMatrix<f64> {
        let mut rng = wmr_qp_testkit::families::Rng::new(seed);
        wmr_qp_testkit::families::hessian(&mut rng, n, 1e3, 0) * scale
    }

    /// Largest difference relative to the largest magnitude of `b`.
    fn rel(a: &[f64], b: &[f64]) -> f64 {
        let s = b.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / s
    }

    /// Every buffer resting on `H` after `update_hessian` equals that of a
    /// fresh set-up with the same `H`, and `Gh x` agrees.
    fn assert_like_fresh(qp: &DualActiveSet, problem: &QpProblem, tol: f64, what: &str) {
        let fresh = DualActiveSet::new(problem, DualActiveSetSettings::default()).unwrap();
        let fields: [(&str, &[f64], &[f64]); 8] = [
            ("h_inv", &qp.h_inv, &fresh.h_inv),
            ("norm", &qp.norm, &fresh.norm),
            ("inv_norm", &qp.inv_norm, &fresh.inv_norm),
            ("zc", &qp.zc, &fresh.zc),
            ("gram", &qp.gram, &fresh.gram),
            ("r1_base", &qp.r1_base, &fresh.r1_base),
            ("rho2h", &qp.rho2h, &fresh.rho2h),
            ("cq", &qp.cq, &fresh.cq),
        ];
        for (name, a, b) in fields {
            let d = rel(a, b);
            assert!(d <= tol, "{what}: {name} differs by {d:e}");
        }
        let m = qp.m;
        for i in 0..m {
            for j in 0..m {
                assert_eq!(
                    qp.gram[i * m + j],
                    qp.gram[j * m + i],
                    "{what}: P symmetric"
                );
            }
        }
        assert_eq!(qp.zero_rows, fresh.zero_rows, "{what}");
        assert_eq!(qp.h_inv_span, fresh.h_inv_span, "{what}");
        // Column by column, so that a tiny entry cannot hide behind others.
        let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
        for c in 0..qp.n {
            let mut x = vec![0.0; qp.n];
            x[c] = 1.0;
            qp.gh.mul(&x, &mut a);
            fresh.gh.mul(&x, &mut b);
            let d = rel(&a, &b);
            assert!(d <= tol, "{what}: column {c} of Gh differs by {d:e}");
        }
    }

    /// MPC rows (box, increments), a dense row, a zero row and soft rows.
    fn mpc_rows(n: usize) -> (DMatrix<f64>, Vec<Option<SoftPenalty>>) {
        let m = 2 * n + 2;
        let mut g = DMatrix::zeros(m, n);
        for i in 0..n {
            g[(i, i)] = 1.0;
            g[(n + i, i)] = 1.0;
            if i >= 2 {
                g[(n + i, i - 2)] = -1.0;
            }
        }
        for c in 0..n {
            g[(2 * n, c)] = 0.5 - 0.1 * c as f64;
        }
        let mut soft = vec![None; m];
        soft[2 * n] = Some(SoftPenalty {
            linear: 10.0,
            quadratic: 2.0,
        });
        soft[n + 3] = Some(SoftPenalty {
            linear: 5.0,
            quadratic: 0.0,
        });
        (g, soft)
    }

    #[test]
    fn updated_buffers_equal_a_fresh_set_up() {
        let n = 14;
        let (g, soft) = mpc_rows(n);
        let mut problem = QpProblem {
            h: spd(n, 1, 1.0),
            g,
            soft,
        };
        let mut qp = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
        for step in 0..6 {
            problem.h = spd(n, 10 + step, 10f64.powi(step as i32 - 3));
            qp.update_hessian(&problem.h).unwrap();
            assert_like_fresh(&qp, &problem, 1e-11, &format!("step {step}"));
        }
    }

    /// An entry `G_ic / nu_i` that underflows to zero changes the pattern
    /// of `Gh`: its runs follow, both ways.
    #[test]
    fn an_underflowing_row_entry_updates_the_runs() {
        // Column 1 is nonzero in row 0 only: without its run, `Gh x` misses it.
        let g = DMatrix::from_row_slice(3, 3, &[1.0, 1e-200, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
        let normal = spd(3, 5, 1.0);
        let mut problem = QpProblem {
            h: normal.clone(),
            g,
            soft: vec![None; 3],
        };
        let mut qp = DualActiveSet::new(&problem, DualActiveSetSettings::default()).unwrap();
        let tiny = DMatrix::identity(3, 3) * 1e-300;
        for (h, what) in [
            (&tiny, "tiny H"),
            (&normal, "normal H"),
            (&tiny, "tiny again"),
        ] {
            problem.h.copy_from(h);
            qp.update_hessian(h).unwrap();
            assert_like_fresh(&qp, &problem, 1e-12, what);
        }
        let mut x = vec![0.0; 3];
        let mut out = vec![0.0; 3];
        x[1] = 1.0;
        qp.gh.mul(&x, &mut out);
        assert_eq!(out, [0.0; 3], "the entry underflowed with the tiny H");
    }

    #[test]
    fn the_fused_check_reports_what_the_separate_checks_do() {
        let h = spd(5, 3, 1.0);
        assert!(check_hessian(&h).is_ok());
        let mut nan = h.clone();
        nan[(4, 2)] = f64::NAN;
        // NaN != NaN: compare the messages.
        let msg = |r: Result<(), QpError>| format!("{r:?}");
        assert_eq!(msg(check_hessian(&nan)), msg(check_matrix("H", &nan)));
        assert!(check_hessian(&nan).is_err());
        let mut inf = h.clone();
        inf[(1, 3)] = f64::NEG_INFINITY;
        assert_eq!(check_hessian(&inf), check_matrix("H", &inf));
        let mut asym = h.clone();
        asym[(3, 1)] += 1e-9;
        assert!(check_hessian(&asym).is_err());
        assert_eq!(check_hessian(&asym), check_symmetric(&asym));
        // Within the relative tolerance of `check_symmetric`.
        let mut close = h * 1e6;
        close[(3, 1)] += 1e-7;
        assert_eq!(check_hessian(&close), check_symmetric(&close));
        assert!(check_hessian(&close).is_ok());
    }
}
