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

use super::factor::{dot, max_abs};

/// Most cost directions kept.
pub(super) const CAPACITY: usize = 3;

// The combinations below are written out for three slots.
const _: () = assert!(CAPACITY == 3);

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
///
/// Projecting `f` and combining `U`, `W` take every slot at once, with a
/// fixed number of terms per entry (unused and negligible slots get
/// coefficient 0, their entries are finite): one pass over each buffer, in
/// loops that vectorise.
#[derive(Clone, Debug)]
pub(super) struct CostBasis {
    len: usize,
    /// The data generation the cache belongs to.
    generation: u64,
    /// `q_j`, `U_j` (n each) and `W_j` (m each), slot by slot.
    q: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    /// `|q_j|_inf`, `|U_j|_inf` and the solve that added or last used `q_j`.
    q_max: [f64; CAPACITY],
    u_max: [f64; CAPACITY],
    stamp: [u64; CAPACITY],
    clock: u64,
    /// Coefficients of this solve (zero beyond `len`) and the residual
    /// `r` (length n).
    c: [f64; CAPACITY],
    r: Vec<f64>,
}

/// The `CAPACITY` slots of `src` (each `len` long, one after the other).
#[inline]
fn slots(src: &[f64], len: usize) -> (&[f64], &[f64], &[f64]) {
    let (a, rest) = src.split_at(len);
    let (b, c) = rest.split_at(len);
    (a, b, &c[..len])
}

/// `out = sum_j c_j src_j` over the first `k` slots of `src` (zero for
/// `k = 0`): one pass, one loop per `k` (they vectorise).
#[inline]
fn combine_into(c: &[f64; CAPACITY], k: usize, src: &[f64], out: &mut [f64]) {
    let (s0, s1, s2) = slots(src, out.len());
    match k {
        0 => out.fill(0.0),
        1 => {
            for (o, a) in out.iter_mut().zip(s0) {
                *o = c[0] * a;
            }
        }
        2 => {
            for ((o, a), b) in out.iter_mut().zip(s0).zip(s1) {
                *o = c[0] * a + c[1] * b;
            }
        }
        _ => {
            for (((o, a), b), d) in out.iter_mut().zip(s0).zip(s1).zip(s2) {
                *o = c[0] * a + c[1] * b + c[2] * d;
            }
        }
    }
}

/// `r -= sum_j d_j q_j` over the first `k` slots of `q`; returns `|r|_inf`
/// (NaN entries passed over, as by [`max_abs`]).
#[inline]
fn subtract_slots(d: &[f64; CAPACITY], k: usize, q: &[f64], r: &mut [f64]) -> f64 {
    let (q0, q1, q2) = slots(q, r.len());
    match k {
        0 => {}
        1 => {
            for (ri, a) in r.iter_mut().zip(q0) {
                *ri -= d[0] * a;
            }
        }
        2 => {
            for ((ri, a), b) in r.iter_mut().zip(q0).zip(q1) {
                *ri = *ri - d[0] * a - d[1] * b;
            }
        }
        _ => {
            for (((ri, a), b), c) in r.iter_mut().zip(q0).zip(q1).zip(q2) {
                *ri = *ri - d[0] * a - d[1] * b - d[2] * c;
            }
        }
    }
    max_abs(r)
}

impl CostBasis {
    /// An empty cache for `n` variables and `m` rows.
    pub(super) fn new(n: usize, m: usize) -> Self {
        CostBasis {
            len: 0,
            generation: 0,
            q: vec![0.0; CAPACITY * n],
            u: vec![0.0; CAPACITY * n],
            w: vec![0.0; CAPACITY * m],
            q_max: [0.0; CAPACITY],
            u_max: [0.0; CAPACITY],
            stamp: [0; CAPACITY],
            clock: 0,
            c: [0.0; CAPACITY],
            r: vec![0.0; n],
        }
    }

    /// Drops every cached direction and the use counts: the state of
    /// [`Self::new`] (so that a reset solver solves as a fresh one, bit for
    /// bit).
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.clock = 0;
        self.stamp = [0; CAPACITY];
    }

    /// Projects `f` (`|f|_inf = f_max`) on the cache (dropped first if
    /// `generation` is not its own): the coefficients in `c`, the residual
    /// in `r`. Returns `|r|_inf`.
    pub(super) fn project(&mut self, f: &[f64], f_max: f64, generation: u64) -> f64 {
        if generation != self.generation {
            self.len = 0;
            self.generation = generation;
        }
        self.clock += 1;
        self.c = [0.0; CAPACITY];
        self.r.copy_from_slice(f);
        if self.len == 0 {
            return f_max;
        }
        let r_max = self.sweep();
        if r_max <= IN_SPAN * f_max {
            return r_max;
        }
        // Not in the span: reorthogonalise (the residual becomes the next
        // direction, which must be orthogonal to working precision).
        self.sweep()
    }

    /// One classical Gram-Schmidt sweep of `r` against the directions
    /// (`d_j = q_j' r` for every `j` in one pass, then `r -= sum_j d_j q_j`
    /// in another), adding the components to `c`. Returns `|r|_inf`.
    fn sweep(&mut self) -> f64 {
        let n = self.r.len();
        let mut d = [0.0; CAPACITY];
        for (j, dj) in d.iter_mut().enumerate().take(self.len) {
            *dj = dot(&self.q[j * n..(j + 1) * n], &self.r);
        }
        let r_max = subtract_slots(&d, self.len, &self.q, &mut self.r);
        for (c, d) in self.c.iter_mut().zip(&d) {
            *c += d;
        }
        r_max
    }

    /// Adds `r / |r|_2` of the last [`Self::project`] as a direction (in
    /// place of the least recently used one if full: its share of `f`
    /// joins `r`, which stays orthogonal to the others), with coefficient
    /// `|r|_2`; the residual becomes zero. Returns the slot, whose
    /// direction ([`Self::direction`]) is to be turned into `U` and `W`
    /// ([`Self::set_products`]); `None` (and an empty cache) if `r` is zero
    /// or not finite.
    pub(super) fn add_residual(&mut self) -> Option<usize> {
        let slot = if self.len < CAPACITY {
            self.len += 1;
            self.len - 1
        } else {
            let old = (0..CAPACITY).min_by_key(|&j| self.stamp[j]).unwrap_or(0);
            let n = self.r.len();
            let c = self.c[old];
            for (ri, q) in self.r.iter_mut().zip(&self.q[old * n..(old + 1) * n]) {
                *ri += c * q;
            }
            old
        };
        let norm = dot(&self.r, &self.r).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            self.len = 0;
            self.c = [0.0; CAPACITY];
            return None;
        }
        let inv = 1.0 / norm;
        let n = self.r.len();
        let q = &mut self.q[slot * n..(slot + 1) * n];
        for (qi, ri) in q.iter_mut().zip(&self.r) {
            *qi = ri * inv;
        }
        self.q_max[slot] = max_abs(q);
        self.c[slot] = norm;
        self.stamp[slot] = self.clock;
        self.r.fill(0.0);
        Some(slot)
    }

    /// `q_j` of `slot`, to be multiplied by `-H^{-1}`.
    pub(super) fn direction(&self, slot: usize) -> &[f64] {
        let n = self.r.len();
        &self.q[slot * n..(slot + 1) * n]
    }

    /// Stores `U = -fl(X q)` and `W = fl(Gh U)` of `slot`.
    pub(super) fn set_products(&mut self, slot: usize, u: &[f64], w: &[f64]) {
        let (n, m) = (u.len(), w.len());
        self.u[slot * n..(slot + 1) * n].copy_from_slice(u);
        self.w[slot * m..(slot + 1) * m].copy_from_slice(w);
        self.u_max[slot] = max_abs(u);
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
        let mut residual = match projected {
            Some(r_max) => r_max,
            None => {
                self.r.copy_from_slice(f);
                subtract_slots(&self.c, self.len, &self.q, &mut self.r)
            }
        };
        let unit = f64::EPSILON / 2.0;
        let (mut f_scale, mut size) = (0.0, 0.0);
        // Components at rounding level (a direction that entered through
        // rounding alone) join the residual instead (`|q_j|_inf <= 1`): at
        // most `IN_SPAN |f|_inf` in all.
        let negligible = IN_SPAN * f_max / CAPACITY as f64;
        let mut used = [0.0; CAPACITY];
        for j in 0..self.len {
            let c = self.c[j];
            if c.abs() <= negligible {
                residual += c.abs() * self.q_max[j];
                continue;
            }
            used[j] = c;
            self.stamp[j] = self.clock;
            f_scale += c.abs() * self.q_max[j];
            size += c.abs() * self.u_max[j];
        }
        combine_into(&used, self.len, &self.u, u0);
        combine_into(&used, self.len, &self.w, w0);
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
