//! Generated families of hard cases: Hessians that are singular to
//! rounding, duplicate and nearly parallel rows, equality rows, and
//! infeasible problems whose dual ray is known by construction.

use nalgebra::DMatrix;
use wmr_qp::{QpProblem, SoftPenalty};

use crate::{Case, Expect};

const INF: f64 = f64::INFINITY;

/// Small deterministic generator (SplitMix64), so that a failing case is
/// reproducible from its seed.
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.unit().max(1e-300);
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// Uniform in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// A random orthogonal n x n matrix (QR of a Gaussian matrix).
fn orthogonal(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.normal());
    a.qr().q()
}

/// `H = Q diag(lambda) Q'` with eigenvalues spread log-uniformly from 1
/// down to `1 / condition` (the last `rank_loss` of them set to that
/// smallest value), symmetrised.
pub fn hessian(rng: &mut Rng, n: usize, condition: f64, rank_loss: usize) -> DMatrix<f64> {
    let q = orthogonal(rng, n);
    let lambda: Vec<f64> = (0..n)
        .map(|i| {
            let t = if n == 1 {
                1.0
            } else {
                i as f64 / (n - 1) as f64
            };
            let t = if i + rank_loss >= n { 1.0 } else { t };
            condition.powf(-t)
        })
        .collect();
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambda));
    let h = &q * d * q.transpose();
    (&h + h.transpose()) * 0.5
}

/// Rows around a feasible point `u_f`: `n` unit rows with a box, then
/// `general` random rows with two-sided bounds (some equal: equality rows).
fn rows_around(
    rng: &mut Rng,
    n: usize,
    general: usize,
    u_f: &[f64],
) -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
    let m = n + general;
    let mut g = DMatrix::zeros(m, n);
    for i in 0..n {
        g[(i, i)] = 1.0;
    }
    for r in n..m {
        for c in 0..n {
            g[(r, c)] = rng.normal();
        }
    }
    let mut lo = vec![0.0; m];
    let mut hi = vec![0.0; m];
    for r in 0..m {
        let gu: f64 = (0..n).map(|c| g[(r, c)] * u_f[c]).sum();
        if r >= n && rng.unit() < 0.2 {
            (lo[r], hi[r]) = (gu, gu);
        } else {
            lo[r] = gu - rng.range(0.0, 1.0);
            hi[r] = gu + rng.range(0.0, 1.0);
        }
    }
    (g, lo, hi)
}

/// Feasible problems whose Hessian has condition number `condition` (and,
/// from 1e12 on, several eigenvalues at the smallest value: numerically
/// rank-deficient), a linear cost that pushes the minimiser out of the box.
pub fn ill_conditioned(seed: u64, condition: f64) -> Case {
    let mut rng = Rng::new(seed);
    let n = 6 + rng.below(5);
    let rank_loss = if condition >= 1e12 {
        1 + rng.below(3)
    } else {
        0
    };
    let h = hessian(&mut rng, n, condition, rank_loss);
    let u_f: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
    let general = 2 + rng.below(4);
    let (g, lo, hi) = rows_around(&mut rng, n, general, &u_f);
    let m = g.nrows();
    Case {
        name: format!("ill-conditioned cond={condition:e} seed={seed}"),
        problem: QpProblem {
            h,
            g,
            soft: vec![None; m],
        },
        f: (0..n).map(|_| 3.0 * rng.normal()).collect(),
        lo,
        hi,
        expect: Expect::Feasible,
    }
}

/// A well-conditioned problem with duplicated rows (same bounds, shifted
/// bounds, negated) and nearly parallel rows (a copy perturbed by
/// `1e-9` to `1e-13` relative), some of them equality rows, some soft.
pub fn degenerate_rows(seed: u64) -> Case {
    let mut rng = Rng::new(seed);
    let n = 4 + rng.below(6);
    let h = hessian(&mut rng, n, 1e3, 0);
    let u_f: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
    let general = 3 + rng.below(4);
    let (g0, lo0, hi0) = rows_around(&mut rng, n, general, &u_f);
    let base = g0.nrows();
    let extra = 3 + rng.below(6);
    let mut g = DMatrix::zeros(base + extra, n);
    g.view_mut((0, 0), (base, n)).copy_from(&g0);
    let (mut lo, mut hi) = (lo0, hi0);
    let mut soft = vec![None; base];
    for r in base..base + extra {
        let src = rng.below(base);
        let kind = rng.below(4);
        let eps = 10f64.powf(rng.range(-13.0, -9.0));
        let sign = if kind == 2 { -1.0 } else { 1.0 };
        for c in 0..n {
            let noise = if kind == 3 { eps * rng.normal() } else { 0.0 };
            g[(r, c)] = sign * g[(src, c)] * (1.0 + noise);
        }
        let gu: f64 = (0..n).map(|c| g[(r, c)] * u_f[c]).sum();
        let (a, b) = if sign > 0.0 {
            (lo[src], hi[src])
        } else {
            (-hi[src], -lo[src])
        };
        let (l, h) = match kind {
            1 => (a.min(gu) - 0.1, b.max(gu) + 0.1),
            3 => (gu.min(a), gu.max(b)),
            _ => (a, b),
        };
        lo.push(l);
        hi.push(h);
        soft.push((rng.unit() < 0.25).then_some(SoftPenalty {
            linear: 10.0,
            quadratic: if rng.unit() < 0.5 { 0.0 } else { 1.0 },
        }));
    }
    Case {
        name: format!("degenerate rows seed={seed}"),
        problem: QpProblem { h, g, soft },
        f: (0..n).map(|_| 3.0 * rng.normal()).collect(),
        lo,
        hi,
        expect: Expect::Feasible,
    }
}

/// An infeasible problem: feasible rows around a point plus a group of
/// hard rows `a_1 .. a_k` (k = 2 or 3) with `sum_j a_j = 0` whose upper
/// bounds sum to `-gap < 0`, so that the ray `r` (1 on the group) proves
/// it: `G' r = 0` and `sum_j hi_j = -gap`.
pub fn infeasible(seed: u64) -> Case {
    let mut rng = Rng::new(seed);
    let n = 3 + rng.below(6);
    let h = hessian(&mut rng, n, 1e2, 0);
    let u_f: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
    let general = rng.below(4);
    let (g0, mut lo, mut hi) = rows_around(&mut rng, n, general, &u_f);
    let base = g0.nrows();
    let k = 2 + rng.below(2);
    let gap = 10f64.powf(rng.range(-3.0, 0.0));
    let mut g = DMatrix::zeros(base + k, n);
    g.view_mut((0, 0), (base, n)).copy_from(&g0);
    let mut last = vec![0.0; n];
    let mut bound_sum = 0.0;
    for j in 0..k - 1 {
        let scale = rng.range(0.5, 2.0);
        for c in 0..n {
            g[(base + j, c)] = scale * rng.normal();
            last[c] -= g[(base + j, c)];
        }
        let b = rng.normal();
        lo.push(-INF);
        hi.push(b);
        bound_sum += b;
    }
    for c in 0..n {
        g[(base + k - 1, c)] = last[c];
    }
    lo.push(-INF);
    hi.push(-gap - bound_sum);
    let mut ray = vec![0.0; base + k];
    ray[base..].fill(1.0);
    Case {
        name: format!("infeasible k={k} gap={gap:e} seed={seed}"),
        problem: QpProblem {
            h,
            g,
            soft: vec![None; base + k],
        },
        f: (0..n).map(|_| rng.normal()).collect(),
        lo,
        hi,
        expect: Expect::Infeasible { ray },
    }
}

/// The generated cases the solver suites run: ill-conditioned Hessians
/// with condition numbers 1e6 to 1e17, degenerate rows, infeasible
/// problems; `per_kind` seeds each.
pub fn all(per_kind: u64) -> Vec<Case> {
    let mut cases = Vec::new();
    for seed in 0..per_kind {
        for exponent in [6, 8, 10, 12, 14, 15, 16, 17] {
            cases.push(ill_conditioned(seed, 10f64.powi(exponent)));
        }
        cases.push(degenerate_rows(seed));
        cases.push(infeasible(seed));
    }
    cases
}
