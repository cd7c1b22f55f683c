//! The unconstrained minimiser `u0 = -H^{-1} f` and its row values
//! `w0 = Gh u0` from a small cache of cost directions.
//!
//! In MPC the linear cost is a fixed linear map of a few parameters
//! (`f = F z0` for the error formulation of a double integrator: two), so
//! successive `f` lie in a subspace of small dimension. The solver keeps an
//! orthonormal basis `q_1 .. q_r` (`r <=` [`CAPACITY`]) of recent costs with
//! `U_j = -fl(X q_j)` (`X` the stored `H^{-1}`) and `W_j = fl(Gh U_j)`.
//! A new `f` is projected (Gram-Schmidt, a second sweep when the first
//! leaves it outside the span): `f = sum_j c_j q_j + r`. If `|r|_inf <=`
//! [`IN_SPAN`]` |f|_inf`, then
//!
//! ```text
//! u0 = sum_j c_j U_j,   w0 = sum_j c_j W_j
//! ```
//!
//! in O(r (n + m)) instead of O(n^2 + nnz(G)); else the oldest direction
//! makes room for `r / |r|_2`, whose `U` and `W` are formed by the full
//! products (then `f` is represented exactly up to rounding). `r` itself is
//! dropped: the final check sees it through the bound on `H u0 + f`,
//!
//! ```text
//! |H u0 + f|_i <= rb_i sum_j |c_j| |q_j|_inf + |r|_inf + |H_i|_1 gamma_{r+1} sum_j |c_j| |U_j|_inf
//! ```
//!
//! (`rb_i` the set-up bound per unit of `max |f|` of the verify module;
//! `r = f - sum_j c_j q_j` formed again from `f` when combining, with the
//! rounding of forming it, so that the bound does not rest on the cache's
//! bookkeeping), which the solver keeps as three numbers per solve
//! ([`Bound`]). The cache is dropped whenever `H`
//! or `G` changes (a new generation of the checked problem data).

use super::factor::{axpy, dot, max_abs};

/// Most cost directions kept.
pub(super) const CAPACITY: usize = 3;

/// A cost is in the span of the cache when its residual is at most this
/// share of `|f|_inf` (a few dozen units of rounding).
pub(super) const IN_SPAN: f64 = 64.0 * f64::EPSILON;

/// The terms of the bound on `|H u0 + f|_i` of this solve (module docs):
/// `rb_i * f_scale + residual + |H_i|_1 * u_error`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Bound {
    /// Multiplies the set-up bound `rb_i` (`max |f|` for a direct product).
    pub(super) f_scale: f64,
    /// The part of `f` left out (max norm, with its rounding).
    pub(super) residual: f64,
    /// Bound on the rounding of combining the cached directions (max norm).
    pub(super) u_error: f64,
}

/// The cache (sized once; no allocation after [`CostBasis::new`]).
#[derive(Clone, Debug)]
pub(super) struct CostBasis {
    n: usize,
    m: usize,
    len: usize,
    /// The data generation the cache belongs to.
    generation: u64,
    /// `q_j`, `U_j` (n each) and `W_j` (m each), direction by direction.
    q: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    /// `|q_j|_inf`, `|U_j|_inf` and the solve that added or last used `q_j`.
    q_max: Vec<f64>,
    u_max: Vec<f64>,
    stamp: Vec<u64>,
    clock: u64,
    /// Coefficients of this solve and the residual `r` (length n).
    c: Vec<f64>,
    r: Vec<f64>,
}

impl CostBasis {
    /// An empty cache for `n` variables and `m` rows.
    pub(super) fn new(n: usize, m: usize) -> Self {
        CostBasis {
            n,
            m,
            len: 0,
            generation: 0,
            q: vec![0.0; CAPACITY * n],
            u: vec![0.0; CAPACITY * n],
            w: vec![0.0; CAPACITY * m],
            q_max: vec![0.0; CAPACITY],
            u_max: vec![0.0; CAPACITY],
            stamp: vec![0; CAPACITY],
            clock: 0,
            c: vec![0.0; CAPACITY],
            r: vec![0.0; n],
        }
    }

    /// Drops every cached direction and the use counts: the state of
    /// [`Self::new`] (so that a reset solver solves as a fresh one, bit for
    /// bit).
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.clock = 0;
        self.stamp.fill(0);
    }

    /// Projects `f` on the cache (dropped first if `generation` is not its
    /// own): the coefficients in `c`, the residual in `r`. Returns
    /// `|r|_inf`.
    pub(super) fn project(&mut self, f: &[f64], generation: u64) -> f64 {
        if generation != self.generation {
            self.len = 0;
            self.generation = generation;
        }
        self.clock += 1;
        self.r.copy_from_slice(f);
        self.c[..self.len].fill(0.0);
        self.sweep();
        let r_max = self.max_residual();
        let f_max = max_abs(f);
        if r_max <= IN_SPAN * f_max || self.len == 0 {
            return r_max;
        }
        // Not in the span: reorthogonalise (the residual becomes the next
        // direction, which must be orthogonal to working precision).
        self.sweep();
        self.max_residual()
    }

    /// One Gram-Schmidt sweep of `r` against the directions, adding the
    /// components to `c`.
    fn sweep(&mut self) {
        let n = self.n;
        for j in 0..self.len {
            let q = &self.q[j * n..(j + 1) * n];
            let d = dot(q, &self.r);
            self.c[j] += d;
            axpy(-d, q, &mut self.r);
        }
    }

    fn max_residual(&self) -> f64 {
        max_abs(&self.r)
    }

    /// Adds `r / |r|_2` of the last [`Self::project`] as a direction (in
    /// place of the least recently used one if full: its share of `f`
    /// joins `r`, which stays orthogonal to the others), with coefficient
    /// `|r|_2`; the residual becomes zero. Returns the slot, whose
    /// direction is to be turned into `U` and `W` ([`Self::set_products`]);
    /// `None` (and an empty cache) if `r` is zero or not finite.
    pub(super) fn add_residual(&mut self) -> Option<usize> {
        let n = self.n;
        let slot = if self.len < CAPACITY {
            self.len += 1;
            self.len - 1
        } else {
            let old = (0..CAPACITY).min_by_key(|&j| self.stamp[j]).unwrap_or(0);
            axpy(self.c[old], &self.q[old * n..(old + 1) * n], &mut self.r);
            old
        };
        let norm = dot(&self.r, &self.r).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            self.len = 0;
            return None;
        }
        let inv = 1.0 / norm;
        let q = &mut self.q[slot * n..(slot + 1) * n];
        for (qi, ri) in q.iter_mut().zip(&self.r) {
            *qi = ri * inv;
        }
        self.q_max[slot] = q.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        self.c[slot] = norm;
        self.stamp[slot] = self.clock;
        self.r.fill(0.0);
        Some(slot)
    }

    /// `q_j` of `slot`, to be multiplied by `-H^{-1}`.
    pub(super) fn direction(&self, slot: usize) -> &[f64] {
        &self.q[slot * self.n..(slot + 1) * self.n]
    }

    /// Stores `U = -fl(X q)` and `W = fl(Gh U)` of `slot`.
    pub(super) fn set_products(&mut self, slot: usize, u: &[f64], w: &[f64]) {
        let (n, m) = (self.n, self.m);
        self.u[slot * n..(slot + 1) * n].copy_from_slice(u);
        self.w[slot * m..(slot + 1) * m].copy_from_slice(w);
        self.u_max[slot] = u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    }

    /// `u0 = sum_j c_j U_j`, `w0 = sum_j c_j W_j` and the bound terms of
    /// this solve for the cost `f` (`|f|_inf = f_max`). `projected`: the
    /// coefficients and the residual are those of the last
    /// [`Self::project`] (its return value), whose residual
    /// `f - sum_j c_j q_j` was formed from `f` with exactly these `c_j`;
    /// `None` (a direction was added since):
    /// the residual is formed again here from `f`, so that the bound never
    /// rests on the cache's bookkeeping.
    pub(super) fn combine(
        &mut self,
        f: &[f64],
        u0: &mut [f64],
        w0: &mut [f64],
        f_max: f64,
        projected: Option<f64>,
    ) -> Bound {
        let (n, m) = (self.n, self.m);
        u0.fill(0.0);
        w0.fill(0.0);
        let mut residual = match projected {
            Some(r_max) => r_max,
            None => {
                self.r.copy_from_slice(f);
                for j in 0..self.len {
                    axpy(-self.c[j], &self.q[j * n..(j + 1) * n], &mut self.r);
                }
                self.max_residual()
            }
        };
        let unit = f64::EPSILON / 2.0;
        let (mut f_scale, mut size) = (0.0, 0.0);
        // Components at rounding level (a direction that entered through
        // rounding alone) join the residual instead (`|q_j|_inf <= 1`): at
        // most `IN_SPAN |f|_inf` in all.
        let negligible = IN_SPAN * f_max / CAPACITY as f64;
        for j in 0..self.len {
            let c = self.c[j];
            if c.abs() <= negligible {
                residual += c.abs() * self.q_max[j];
                continue;
            }
            self.stamp[j] = self.clock;
            axpy(c, &self.u[j * n..(j + 1) * n], u0);
            axpy(c, &self.w[j * m..(j + 1) * m], w0);
            f_scale += c.abs() * self.q_max[j];
            size += c.abs() * self.u_max[j];
        }
        // Two sweeps and the combination: at most 2 r + 4 rounded terms
        // per entry.
        let k = (2 * self.len + 4) as f64;
        let gamma = k * unit / (1.0 - k * unit);
        Bound {
            f_scale,
            // The residual as formed plus the rounding of forming it.
            residual: residual + gamma * (f_max + f_scale),
            u_error: gamma * size,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::DualActiveSet;
    use crate::problem::{QpProblem, QpSolver, QpStatus};
    use nalgebra::{DMatrix, DVector};

    fn problem(n: usize, m: usize) -> QpProblem {
        let v = |i: usize, j: usize| ((i * 13 + j * 7) as f64 * 0.37).sin();
        let b = DMatrix::from_fn(n, n, v);
        let h = &b * b.transpose() + DMatrix::identity(n, n) * 0.1;
        QpProblem {
            h: (&h + h.transpose()) * 0.5,
            g: DMatrix::from_fn(m, n, |i, j| v(i + 40, j)),
            soft: vec![None; m],
        }
    }

    /// After `reset` the solver solves as a fresh one, to the last bit: the
    /// cached cost directions (which give `u0` equal only to rounding) go
    /// with the warm start.
    #[test]
    fn a_reset_solver_solves_as_a_fresh_one() {
        let (n, m) = (9, 5);
        let p = problem(n, m);
        let costs: Vec<Vec<f64>> = (0..6)
            .map(|k| {
                (0..n)
                    .map(|i| ((i + k) as f64 * 0.9).cos() * (1.0 + k as f64))
                    .collect()
            })
            .collect();
        let (lo, hi) = (vec![-0.3; m], vec![0.4; m]);
        let run = |qp: &mut DualActiveSet| -> Vec<f64> {
            let mut out = vec![];
            for f in &costs {
                assert_eq!(qp.solve(f, &lo, &hi).status, QpStatus::Solved);
                out.extend_from_slice(qp.solution());
            }
            out
        };
        let mut fresh = DualActiveSet::new(&p, Default::default()).unwrap();
        let want = run(&mut fresh);
        let mut used = DualActiveSet::new(&p, Default::default()).unwrap();
        run(&mut used);
        assert!(used.basis.len > 0, "the cache was used");
        used.reset();
        assert_eq!(run(&mut used), want);
    }

    #[test]
    fn costs_in_a_small_subspace_give_the_direct_minimiser() {
        let (n, m) = (9, 5);
        let p = problem(n, m);
        let chol = p.h.clone().cholesky().unwrap();
        let mut qp = DualActiveSet::new(&p, Default::default()).unwrap();
        let f1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.9).cos()).collect();
        let f2: Vec<f64> = (0..n).map(|i| 1.0 - 0.1 * i as f64).collect();
        let f3: Vec<f64> = (0..n).map(|i| (i as f64 * 2.1).sin()).collect();
        // Wide bounds: every solve is the unconstrained minimiser.
        let (lo, hi) = (vec![-1e6; m], vec![1e6; m]);
        for k in 0..40 {
            let (a, b) = ((k as f64 * 0.3).sin() * 5.0, (k as f64 * 0.7).cos());
            // From solve 20 on the costs leave the plane of f1, f2.
            let c = if k >= 20 { 0.5 + 1e-3 * k as f64 } else { 0.0 };
            let f: Vec<f64> = (0..n).map(|i| a * f1[i] + b * f2[i] + c * f3[i]).collect();
            let info = qp.solve(&f, &lo, &hi);
            assert_eq!(info.status, QpStatus::Solved, "solve {k}");
            let exact = chol.solve(&(-DVector::from_column_slice(&f)));
            let scale = 1.0 + exact.amax();
            for (x, y) in qp.solution().iter().zip(exact.iter()) {
                assert!((x - y).abs() <= 1e-13 * scale, "solve {k}: {x} vs {y}");
            }
            assert!(qp.basis.len <= super::CAPACITY);
            if k == 19 {
                assert_eq!(qp.basis.len, 2, "the plane of f1, f2 is cached");
            }
        }
        assert_eq!(qp.basis.len, 3);
        // A fourth direction: the least recently used one makes room, and
        // every minimiser stays exact.
        let f4: Vec<f64> = (0..n).map(|i| ((i * i) as f64 * 0.3).cos()).collect();
        for k in 0..20 {
            let (a, b) = ((k as f64 * 0.4).cos(), 1.0 + 0.1 * k as f64);
            let f: Vec<f64> = (0..n).map(|i| a * f1[i] + b * f4[i]).collect();
            assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
            let exact = chol.solve(&(-DVector::from_column_slice(&f)));
            for (x, y) in qp.solution().iter().zip(exact.iter()) {
                assert!(
                    (x - y).abs() <= 1e-13 * (1.0 + exact.amax()),
                    "f4 {k}: {x} vs {y}"
                );
            }
            assert_eq!(qp.basis.len, 3);
        }
        // New rows (same shape): the cache is dropped and rebuilt.
        let mut g = p.g.clone();
        g[(0, 0)] += 0.5;
        qp.update_rows(&g).unwrap();
        let f: Vec<f64> = (0..n).map(|i| 2.0 * f1[i] - f2[i]).collect();
        assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
        assert_eq!(qp.basis.len, 1);
        let exact = chol.solve(&(-DVector::from_column_slice(&f)));
        for (x, y) in qp.solution().iter().zip(exact.iter()) {
            assert!((x - y).abs() <= 1e-13 * (1.0 + exact.amax()));
        }
        // A new H: the cached minimisers belong to the old one and go.
        let h2 = &p.h + DMatrix::identity(n, n) * 0.7;
        qp.update_hessian(&h2).unwrap();
        assert_eq!(qp.solve(&f, &lo, &hi).status, QpStatus::Solved);
        assert_eq!(qp.basis.len, 1);
        let exact = h2
            .cholesky()
            .unwrap()
            .solve(&(-DVector::from_column_slice(&f)));
        for (x, y) in qp.solution().iter().zip(exact.iter()) {
            assert!((x - y).abs() <= 1e-13 * (1.0 + exact.amax()), "{x} vs {y}");
        }
    }
}
