//! The QP of one output axis: built once, updated and solved every step.
//!
//! Variables: the `N` inputs of the axis (`u~_j = v_j - y*''_j` in the error
//! formulation, `v_j` in the literal one). Rows, in this order:
//! `N` hard input rows (`G = I`), then optionally `N` soft rows on the
//! predicted position and `N` soft rows on the predicted velocity
//! (`G = Theta` rows), states `x_1 .. x_N`.

use nalgebra::{DMatrix, Vector2};

use super::prediction::Condensed;
use super::settings::{Formulation, Interval, MpcSettings, SolverKind};
use crate::error::Result;
use crate::qp::{
    DualActiveSet, DualActiveSetSettings, QpProblem, QpSolver, SoftPenalty, SolveInfo,
};

/// Position, velocity and acceleration of the reference on one axis at one
/// time of the horizon.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisRef {
    /// `y*` (m).
    pub p: f64,
    /// `y*'` (m/s).
    pub v: f64,
    /// `y*''` (m/s^2).
    pub a: f64,
}

/// One axis of the MPC: condensed matrices, QP backend and its buffers.
pub struct AxisQp {
    n: usize,
    formulation: Formulation,
    a_max: f64,
    position: Option<Interval>,
    velocity: Option<Interval>,
    prediction: Condensed,
    /// `F = Theta' Qbar Psi` (N x 2).
    cost_gain: DMatrix<f64>,
    /// `Theta' Qbar` (N x 2N), for the literal formulation's reference term.
    theta_t_qbar: DMatrix<f64>,
    problem: QpProblem,
    solver: Box<dyn QpSolver>,
    f: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Free response plus reference offset of the predicted states (2N).
    offset: Vec<f64>,
    /// The QP's initial state `z_0` of the last update.
    z0: Vector2<f64>,
}

impl AxisQp {
    /// Sets up the QP of axis `axis` (0 = x, 1 = y).
    pub fn new(settings: &MpcSettings, axis: usize) -> Result<Self> {
        let n = settings.horizon;
        let q = nalgebra::Matrix2::new(settings.q_pos, 0.0, 0.0, settings.q_vel);
        let (a, b) = crate::discrete::double_integrator(settings.dt);
        let p = settings
            .terminal
            .then(|| super::prediction::dare(&a, &b, &q, settings.r));
        let prediction = Condensed::new(n, settings.dt, q, settings.r, p);
        let position = settings.position_bounds.map(|b| b.axis(axis));
        let velocity = settings.velocity_bounds.map(|b| b.axis(axis));
        let rows = n * (1 + position.is_some() as usize + velocity.is_some() as usize);
        let mut g = DMatrix::zeros(rows, n);
        let mut soft = vec![None; rows];
        for i in 0..n {
            g[(i, i)] = 1.0;
        }
        let penalty = SoftPenalty {
            linear: settings.soft_linear,
            quadratic: settings.soft_quadratic,
        };
        let mut next = n;
        for (present, comp) in [(position.is_some(), 0), (velocity.is_some(), 1)] {
            if present {
                for j in 0..n {
                    for i in 0..n {
                        g[(next + j, i)] = prediction.theta[(2 * j + comp, i)];
                    }
                    soft[next + j] = Some(penalty);
                }
                next += n;
            }
        }
        let problem = QpProblem {
            h: prediction.hessian(),
            g,
            soft,
        };
        let solver: Box<dyn QpSolver> = match settings.solver {
            SolverKind::DualActiveSet => Box::new(DualActiveSet::new(
                &problem,
                DualActiveSetSettings {
                    // Rows are blocks of N stages: warm start from the
                    // previous working set shifted by one stage.
                    shift_stride: 1,
                    shift_block: n,
                    ..DualActiveSetSettings::default()
                },
            )?),
            SolverKind::Clarabel => crate::qp::clarabel_solver(&problem)?,
        };
        Ok(AxisQp {
            n,
            formulation: settings.formulation,
            a_max: settings.a_max,
            position,
            velocity,
            cost_gain: prediction.cost_gain(),
            theta_t_qbar: prediction.theta_t_qbar(),
            prediction,
            problem,
            solver,
            f: vec![0.0; n],
            lo: vec![0.0; rows],
            hi: vec![0.0; rows],
            offset: vec![0.0; 2 * n],
            z0: Vector2::zeros(),
        })
    }

    /// The fixed QP data (Hessian, rows, soft flags).
    pub fn problem(&self) -> &QpProblem {
        &self.problem
    }

    /// The condensed prediction matrices.
    pub fn condensed(&self) -> &Condensed {
        &self.prediction
    }

    /// Linear cost, lower and upper bounds of the last update.
    pub fn data(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.f, &self.lo, &self.hi)
    }

    /// The QP's initial state `z_0` of the last update (the error state in
    /// the error formulation, the measured state in the literal one): with
    /// it the QP can be written in the sparse state-space form.
    pub fn initial_state(&self) -> Vector2<f64> {
        self.z0
    }

    /// The backend.
    pub fn solver(&self) -> &dyn QpSolver {
        self.solver.as_ref()
    }

    /// Writes the linear cost and the bounds for the measured axis state
    /// `(y, y')` and the reference over the horizon (`refs[j]` at `t + j h`,
    /// `N + 1` entries). Returns the QP's initial state `z_0`.
    pub fn update(&mut self, measured: Vector2<f64>, refs: &[AxisRef]) -> Vector2<f64> {
        let n = self.n;
        let error = self.formulation == Formulation::Error;
        let z0 = if error {
            Vector2::new(measured[0] - refs[0].p, measured[1] - refs[0].v)
        } else {
            measured
        };
        for i in 0..n {
            self.f[i] = self.cost_gain[(i, 0)] * z0[0] + self.cost_gain[(i, 1)] * z0[1];
        }
        if !error {
            // f = F x_0 - Theta' Qbar X*.
            for i in 0..n {
                let mut s = 0.0;
                for j in 0..n {
                    s += self.theta_t_qbar[(i, 2 * j)] * refs[j + 1].p
                        + self.theta_t_qbar[(i, 2 * j + 1)] * refs[j + 1].v;
                }
                self.f[i] -= s;
            }
        }
        for j in 0..n {
            let shift = if error { refs[j].a } else { 0.0 };
            self.lo[j] = -self.a_max - shift;
            self.hi[j] = self.a_max - shift;
        }
        if self.position.is_none() && self.velocity.is_none() {
            // No output bounds: the offsets below would go unused.
            self.z0 = z0;
            return z0;
        }
        // Predicted absolute states without the inputs' contribution.
        for j in 0..n {
            for c in 0..2 {
                let free = self.prediction.psi[(2 * j + c, 0)] * z0[0]
                    + self.prediction.psi[(2 * j + c, 1)] * z0[1];
                let reference = match (error, c) {
                    (false, _) => 0.0,
                    (true, 0) => refs[j + 1].p,
                    (true, _) => refs[j + 1].v,
                };
                self.offset[2 * j + c] = free + reference;
            }
        }
        let mut next = n;
        for (bounds, c) in [(self.position, 0), (self.velocity, 1)] {
            if let Some([min, max]) = bounds {
                for j in 0..n {
                    self.lo[next + j] = min - self.offset[2 * j + c];
                    self.hi[next + j] = max - self.offset[2 * j + c];
                }
                next += n;
            }
        }
        self.z0 = z0;
        z0
    }

    /// Solves the QP of the last [`update`](Self::update) and returns the
    /// output acceleration to apply now and the solve report. Whatever the
    /// status, the returned input is the backend's solution (or its fallback:
    /// on `Inaccurate` the point that failed the backend's check) clipped to
    /// the hard input bounds; any status but `Solved` makes the step count
    /// as a fallback step (`Metrics::qp_fallback_steps`).
    pub fn solve(&mut self, refs: &[AxisRef]) -> (f64, SolveInfo) {
        let info = self.solver.solve(&self.f, &self.lo, &self.hi);
        let u0 = self.solver.solution()[0];
        // max/min rather than clamp: a NaN bound (from a NaN reference) must
        // not panic; the NaN then reaches the command and the run reports it.
        let u0 = if u0.is_finite() { u0 } else { 0.0 };
        let u0 = u0.max(self.lo[0]).min(self.hi[0]);
        let v = match self.formulation {
            Formulation::Error => u0 + refs[0].a,
            Formulation::Literal => u0,
        };
        (v, info)
    }
}

impl AxisQp {
    /// Writes the output accelerations `v_j` (m/s^2) that the last solution
    /// plans over the horizon into component `axis` of `plan` (`N` entries;
    /// `refs` as given to [`solve`](Self::solve)). Step 0 is what
    /// [`solve`](Self::solve) returned; a non-finite solution plans zero
    /// corrections.
    pub fn write_plan(&self, refs: &[AxisRef], axis: usize, plan: &mut [Vector2<f64>]) {
        let u = self.solver.solution();
        let error = self.formulation == Formulation::Error;
        for (j, (planned, &uj)) in plan.iter_mut().zip(u).enumerate() {
            let mut uj = if uj.is_finite() { uj } else { 0.0 };
            if j == 0 {
                uj = uj.max(self.lo[0]).min(self.hi[0]);
            }
            planned[axis] = if error { uj + refs[j].a } else { uj };
        }
    }

    /// Forgets the backend's warm start.
    pub fn reset(&mut self) {
        self.solver.reset();
    }
}
