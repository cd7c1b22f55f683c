//! Shared helpers of the QP backend tests: random problems, a condensed MPC
//! problem like the controller's, the Clarabel reference and the
//! independent KKT check of `wmr-qp-testkit`.

#![allow(dead_code)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::DMatrix;
use wmr_qp::problem::{QpProblem, SoftPenalty};

pub const INF: f64 = f64::INFINITY;

pub use wmr_qp_testkit::families::Rng;

/// One QP instance: set-up data plus per-solve data.
#[derive(Clone, Debug)]
pub struct Instance {
    pub problem: QpProblem,
    pub f: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
}

/// A random strictly convex QP with `n` variables, `n_box` simple-bound rows
/// and `n_gen` dense rows, some soft, bounds placed so that a good share of
/// the rows is active at the solution.
pub fn random_instance(rng: &mut Rng, n: usize, n_box: usize, n_gen: usize) -> Instance {
    // H = B B' + diag, condition number up to ~1e4.
    let b = DMatrix::from_fn(n, n, |_, _| rng.normal());
    let mut h = &b * b.transpose() / n as f64;
    for i in 0..n {
        h[(i, i)] += 10f64.powf(rng.range(-2.0, 0.0));
    }
    let h = (&h + h.transpose()) * 0.5;
    let m = n_box + n_gen;
    let mut g = DMatrix::zeros(m, n);
    for r in 0..n_box {
        g[(r, rng.below(n))] = 1.0;
    }
    for r in n_box..m {
        for c in 0..n {
            g[(r, c)] = rng.normal();
        }
    }
    let soft = (0..m)
        .map(|r| {
            if r >= n_box && rng.unit() < 0.5 {
                let quadratic = if rng.unit() < 0.5 {
                    0.0
                } else {
                    rng.range(0.1, 10.0)
                };
                Some(SoftPenalty {
                    linear: 10f64.powf(rng.range(-1.0, 2.0)),
                    quadratic,
                })
            } else {
                None
            }
        })
        .collect();
    // The unconstrained minimiser lies well outside a box around the origin;
    // bounds are placed around a feasible point u_f (so hard rows are feasible).
    let f: Vec<f64> = (0..n).map(|_| 5.0 * rng.normal()).collect();
    let u_f: Vec<f64> = (0..n).map(|_| 0.3 * rng.normal()).collect();
    let mut lo = vec![0.0; m];
    let mut hi = vec![0.0; m];
    for r in 0..m {
        let gu: f64 = (0..n).map(|c| g[(r, c)] * u_f[c]).sum();
        let width = rng.range(0.0, 2.0);
        let (a, bnd) = (
            gu - rng.range(0.0, 1.0) * width,
            gu + rng.range(0.0, 1.0) * width,
        );
        match rng.below(8) {
            0 => {
                lo[r] = -INF;
                hi[r] = bnd;
            }
            1 => {
                lo[r] = a;
                hi[r] = INF;
            }
            2 => {
                lo[r] = gu;
                hi[r] = gu;
            }
            _ => {
                lo[r] = a;
                hi[r] = bnd;
            }
        }
    }
    Instance {
        problem: QpProblem { h, g, soft },
        f,
        lo,
        hi,
    }
}

/// A condensed per-axis MPC like the controller's: a double integrator
/// (position, velocity) sampled at `dt`, input = acceleration over `horizon`
/// stages. Rows (block layout, `horizon` rows per block): input box (hard),
/// velocity (soft), position (soft).
pub struct Mpc {
    pub horizon: usize,
    pub dt: f64,
    pub problem: QpProblem,
    /// Prediction of the states: x_k = a_pow[k] x0 + gamma_k u.
    a_pow: Vec<[[f64; 2]; 2]>,
    gamma: DMatrix<f64>,
    q_pos: f64,
    pub u_max: f64,
    pub v_max: f64,
    pub p_max: f64,
}

impl Mpc {
    pub fn new(horizon: usize, u_max: f64, quadratic_penalty: f64) -> Self {
        let dt = 0.05;
        let n = horizon;
        // x_{k+1} = A x_k + B u_k,  A = [1 dt; 0 1], B = [dt^2/2; dt].
        let mut a_pow = Vec::with_capacity(n + 1);
        let mut ak = [[1.0, 0.0], [0.0, 1.0]];
        for _ in 0..=n {
            a_pow.push(ak);
            ak = [
                [ak[0][0], ak[0][0] * dt + ak[0][1]],
                [ak[1][0], ak[1][0] * dt + ak[1][1]],
            ];
        }
        // gamma rows 2k, 2k+1: position / velocity at stage k+1.
        let mut gamma = DMatrix::zeros(2 * n, n);
        for k in 0..n {
            for j in 0..=k {
                let s = (k - j) as f64;
                gamma[(2 * k, j)] = dt * dt * (s + 0.5);
                gamma[(2 * k + 1, j)] = dt;
            }
        }
        let q_pos = 100.0;
        let q_vel = 1.0;
        let r = 0.01;
        let mut h = DMatrix::zeros(n, n);
        for k in 0..n {
            let gp = gamma.row(2 * k).transpose();
            let gv = gamma.row(2 * k + 1).transpose();
            h += &gp * gp.transpose() * q_pos + &gv * gv.transpose() * q_vel;
        }
        for i in 0..n {
            h[(i, i)] += r;
        }
        let h = (&h + h.transpose()) * 0.5;
        let mut g = DMatrix::zeros(3 * n, n);
        for k in 0..n {
            g[(k, k)] = 1.0;
            for j in 0..n {
                g[(n + k, j)] = gamma[(2 * k + 1, j)];
                g[(2 * n + k, j)] = gamma[(2 * k, j)];
            }
        }
        let pen = Some(SoftPenalty {
            linear: 1e3,
            quadratic: quadratic_penalty,
        });
        let soft = (0..3 * n).map(|r| if r < n { None } else { pen }).collect();
        Self {
            horizon,
            dt,
            problem: QpProblem { h, g, soft },
            a_pow,
            gamma,
            q_pos,
            u_max,
            v_max: 1.0,
            p_max: 1.0,
        }
    }

    /// Cost and bounds for initial state `x0` and position reference `r`
    /// (one value per stage 1..=N).
    pub fn data(&self, x0: [f64; 2], r: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.horizon;
        let mut f = vec![0.0; n];
        let mut lo = vec![0.0; 3 * n];
        let mut hi = vec![0.0; 3 * n];
        for k in 0..n {
            let a = self.a_pow[k + 1];
            let p_free = a[0][0] * x0[0] + a[0][1] * x0[1];
            let v_free = a[1][0] * x0[0] + a[1][1] * x0[1];
            let e = self.q_pos * (p_free - r[k]);
            let ev = v_free;
            for (j, fj) in f.iter_mut().enumerate() {
                *fj += self.gamma[(2 * k, j)] * e + self.gamma[(2 * k + 1, j)] * ev;
            }
            lo[k] = -self.u_max;
            hi[k] = self.u_max;
            lo[n + k] = -self.v_max - v_free;
            hi[n + k] = self.v_max - v_free;
            lo[2 * n + k] = -self.p_max - p_free;
            hi[2 * n + k] = self.p_max - p_free;
        }
        (f, lo, hi)
    }

    /// Applies the first input for one step.
    pub fn step(&self, x: [f64; 2], u0: f64) -> [f64; 2] {
        let dt = self.dt;
        [x[0] + dt * x[1] + 0.5 * dt * dt * u0, x[1] + dt * u0]
    }
}

/// A position reference sampled over the horizon.
#[derive(Clone, Copy, Debug)]
pub enum Reference {
    /// Square wave: steps make the input saturate for a while.
    Square { amp: f64, period: f64 },
    /// Sine wave: with `amp (2 pi / period)^2` above the input bound the
    /// input saturates most of the time.
    Sine { amp: f64, period: f64 },
}

impl Reference {
    /// Values at stages 1..=n after time `t`.
    pub fn sample(&self, t: f64, dt: f64, n: usize) -> Vec<f64> {
        (1..=n)
            .map(|k| {
                let tk = t + k as f64 * dt;
                match *self {
                    Reference::Square { amp, period } => {
                        if (tk / period).fract() < 0.5 {
                            amp
                        } else {
                            -amp
                        }
                    }
                    Reference::Sine { amp, period } => {
                        amp * (2.0 * std::f64::consts::PI * tk / period).sin()
                    }
                }
            })
            .collect()
    }
}

/// Solves the instance with Clarabel at tight tolerances (soft rows with an
/// explicit slack). Returns `u`, or `None` if Clarabel did not solve it.
pub fn clarabel_reference(inst: &Instance) -> Option<Vec<f64>> {
    clarabel_reference_with(inst, 1e-13)
}

/// [`clarabel_reference`] with gap and feasibility tolerances `eps`.
pub fn clarabel_reference_with(inst: &Instance, eps: f64) -> Option<Vec<f64>> {
    let p = &inst.problem;
    let (n, m) = (p.num_variables(), p.num_rows());
    let soft_rows: Vec<usize> = (0..m).filter(|&r| p.soft[r].is_some()).collect();
    let nv = n + soft_rows.len();
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for c in 0..n {
        for r in 0..=c {
            if p.h[(r, c)] != 0.0 {
                pi.push(r);
                pj.push(c);
                pv.push(p.h[(r, c)]);
            }
        }
    }
    let mut q = inst.f.clone();
    for (t, &r) in soft_rows.iter().enumerate() {
        let pen = p.soft[r].unwrap();
        if pen.quadratic > 0.0 {
            pi.push(n + t);
            pj.push(n + t);
            pv.push(pen.quadratic);
        }
        q.push(pen.linear);
    }
    let pm = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
    // Rows: (coefficients over x, rhs). Equalities first.
    let mut eqs: Vec<(Vec<(usize, f64)>, f64)> = vec![];
    let mut ineqs: Vec<(Vec<(usize, f64)>, f64)> = vec![];
    for r in 0..m {
        let row = |sign: f64| -> Vec<(usize, f64)> {
            (0..n)
                .filter(|&c| p.g[(r, c)] != 0.0)
                .map(|c| (c, sign * p.g[(r, c)]))
                .collect()
        };
        match soft_rows.iter().position(|&s| s == r) {
            None if inst.lo[r] == inst.hi[r] => eqs.push((row(1.0), inst.hi[r])),
            None => {
                if inst.hi[r].is_finite() {
                    ineqs.push((row(1.0), inst.hi[r]));
                }
                if inst.lo[r].is_finite() {
                    ineqs.push((row(-1.0), -inst.lo[r]));
                }
            }
            Some(t) => {
                if inst.hi[r].is_finite() {
                    let mut e = row(1.0);
                    e.push((n + t, -1.0));
                    ineqs.push((e, inst.hi[r]));
                }
                if inst.lo[r].is_finite() {
                    let mut e = row(-1.0);
                    e.push((n + t, -1.0));
                    ineqs.push((e, -inst.lo[r]));
                }
                ineqs.push((vec![(n + t, -1.0)], 0.0));
            }
        }
    }
    let (neq, nin) = (eqs.len(), ineqs.len());
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    for (k, (coef, rhs)) in eqs.into_iter().chain(ineqs).enumerate() {
        for (c, v) in coef {
            ai.push(k);
            aj.push(c);
            av.push(v);
        }
        b.push(rhs);
    }
    let am = CscMatrix::new_from_triplets(neq + nin, nv, ai, aj, av);
    let mut cones: Vec<SupportedConeT<f64>> = vec![];
    if neq > 0 {
        cones.push(ZeroConeT(neq));
    }
    if nin > 0 {
        cones.push(NonnegativeConeT(nin));
    }
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: eps,
        tol_gap_rel: eps,
        tol_feas: eps,
        tol_ktratio: eps * 1e3,
        max_iter: 400,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved => Some(solver.solution.x[..n].to_vec()),
        _ => None,
    }
}

/// Largest relative violation of the KKT conditions of the instance at
/// `(u, y, s)`, by the testkit's verifier (written from the optimality
/// conditions, not the library's `kkt_residual`).
pub fn kkt_residual(inst: &Instance, u: &[f64], y: &[f64], s: &[f64]) -> f64 {
    wmr_qp_testkit::verify::kkt(&inst.problem, &inst.f, &inst.lo, &inst.hi, u, y, s).max()
}

/// Relative distance `max_i |a_i - b_i| / (1 + max |b|)`.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}
