//! The coupled QP of `constraint_mode = "wheel"`: both axes in one QP with
//! the wheel and body limits of [`Limits`] as general rows.
//!
//! # Frame
//!
//! The cost of the error system is the same on both axes and the axes obey
//! the same double integrator, so the QP does not change when all world
//! vectors are rotated by one angle. Every step works in the frame of the
//! current heading `phi_0` (world vectors rotated by `-phi_0`). There the
//! torque map of the current state is `Mbar K^-1`, a constant, and the maps of a
//! predicted step depend only on the heading change `delta_j = phi_j - phi_0`
//! ([`super::limits`]). The variables are the stacked corrections
//! `U = (u~x_0 .. u~x_{N-1}, u~y_0 .. u~y_{N-1})` in this frame (`u~ = v - y*''`),
//! the cost `1/2 U' blockdiag(H, H) U + f' U` that of the two per-axis QPs.
//!
//! # Rows
//!
//! Step `j` of the horizon has, for each limit set, with `a` the matching
//! row of the map at `delta_j` (input rows) or `delta_{j+1}` (state rows):
//!
//! ```text
//! torque (2 rows)       | a . (u~_j + y*''_j) + q_tau(nu_j)_i | <= tau_max   hard for j = 0
//! motor envelope (2)    | a . (u~_j + y*''_j) + q_tau(nu_j)_i + b . y'_j | <= tau_max
//! v', w' (1 row each)   | a . (u~_j + y*''_j) + q_acc(nu_j)_i | <= acc_max, alpha_max
//! wheel speeds (2)      | a . y'_{j+1} | <= omega_max
//! v, w (1 row each)     | a . y'_{j+1} | <= v_max, w_max
//! y'_{j+1} = y'_0 + h sum_{i <= j} (u~_i + y*''_i)
//! ```
//!
//! (`b = (tau_max / omega_0)` times the wheel-speed row: the DC-motor
//! envelope of `limits.no_load_speed`.) The torque rows of step 0 use the
//! measured state: they are the linearizing law itself, `tau = offset + gain v`
//! of [`TorqueMap`](crate::feedback::TorqueMap), hard, bounded by the torques
//! the plant gives at the measured wheel speeds (`|tau_i| <= tau_max` and,
//! with `no_load_speed`, the envelope; the envelope rows of step 0 are then
//! unbounded). The applied torque never leaves that interval (the solution is
//! projected onto it if a solve fails). All other rows involve predicted
//! states and are soft with the exact penalty
//! `soft_linear s + 1/2 soft_quadratic s^2`, so the QP is always
//! feasible (two hard rows on two variables with an invertible map). Rows
//! are ordered step by step (`k` rows per step, the same kinds each step);
//! the warm start is the previous working set, not shifted.
//!
//! # Prediction along the horizon
//!
//! Two quantities of the predicted states are not linear in `U`: the
//! heading (it sets the directions of the rows) and the wheel speeds in the
//! velocity terms `q(nu_j)` (they shift the bounds). Step 0 needs neither:
//! its rows use the measured state.
//!
//! * **Heading: from the reference.** `delta_j` is the change of the
//!   reference's direction of motion `atan2(y*'_y, y*'_x)` from `t` to
//!   `t + j h` (unwrapped; held where the reference stops), i.e. the robot
//!   is predicted to turn as the reference turns. This is exact on a steady
//!   turn (the heading then lags the direction of motion by a constant
//!   angle) and on straight lines; it is poor far off the reference, but
//!   those rows are soft and the applied step is exact. The reason for the
//!   reference rather than the previous solution: the rows then do not
//!   depend on the solution. Rows built from the last solution's heading
//!   feed each solution back into the next step's constraint directions (a
//!   one-iteration SQP without damping, which can limit-cycle when stiff
//!   weights make the plans bang-bang), and its rows change at almost
//!   every step (a rebuild costs some 10 to 100 us at `N = 20`, a solve a
//!   few us), whereas on circles and lines the reference's heading changes
//!   never move and the QP is never refactored.
//! * **Wheel speeds: from the previous solution, shifted.** From the
//!   measured state the output is driven by the last solution's
//!   accelerations (world frame, one step later, the last one repeated; on
//!   the first solve, or after a reset or a jump in time, zero: the output
//!   keeps its velocity),
//!   `y'_{j+1} = y'_j + h v_j`, the heading by its own (zero) dynamics
//!   `phi' = r/(2b) (nu_r - nu_l)`, `nu = Phi(phi)^-1 y'` (midpoint rule),
//!   and `nu_j = Phi(phi_j)^-1 y'_j`. The velocity terms grow with the
//!   square of the speed, so evaluating them at the reference's speed would
//!   be badly wrong whenever the robot is slower or faster than the
//!   reference (start-up from rest); they enter only the bounds, so this
//!   costs nothing.
//!
//! Rows of time index `j` are rebuilt (through [`QpSolver::update_rows`])
//! when `delta_j` has moved by more than `limits.heading_tolerance` from the
//! value they were built with *and* one of them, with its old or its new
//! coefficients, comes within [`REFRESH_FRACTION`] of its limit on the
//! predicted trajectory. A row far from its limit does not shape the
//! solution; rebuilding it would only cost time. If the solution moves
//! towards such a stale row, the next step's prediction catches it.

use nalgebra::{DMatrix, Matrix2, Vector2};

use super::limits::{Limits, RowKind, RowMaps};
use super::prediction::{dare, Condensed};
use super::settings::{MpcSettings, SolverKind};
use crate::error::Result;
use crate::feedback::FeedbackLinearization;
use crate::model::RobotState;
use crate::qp::{
    DualActiveSet, DualActiveSetSettings, QpProblem, QpSolver, QpStatus, SoftPenalty, SolveInfo,
};
use crate::reference::RefSample;

/// Rows of a predicted step are rebuilt only when one of them comes within
/// this fraction of its limit on the predicted trajectory (module docs).
pub const REFRESH_FRACTION: f64 = 0.5;

/// Below this reference speed (m/s) its direction of motion is held.
const MIN_SPEED: f64 = 1e-6;

const TAU: f64 = std::f64::consts::TAU;

/// The coupled two-axis QP with wheel and body rows: set up once, then
/// [`update`](Self::update) and [`solve`](Self::solve) every step without
/// allocating.
pub struct CoupledQp {
    n: usize,
    dt: f64,
    law: FeedbackLinearization,
    maps: RowMaps,
    limits: Limits,
    rows: Rows,
    /// `F = Theta' Qbar Psi` of one axis (N x 2).
    cost_gain: DMatrix<f64>,
    /// Torque map of step 0 in the current frame and its inverse.
    gain0: Matrix2<f64>,
    gain0_inv: Matrix2<f64>,
    problem: QpProblem,
    solver: Box<dyn QpSolver>,
    f: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Heading change each time index's rows were built with (N + 1).
    built: Vec<f64>,
    /// Predicted heading changes `delta_j` (N + 1).
    delta: Vec<f64>,
    /// Predicted wheel speeds `nu_j` (N + 1), output velocities (N + 1) and
    /// accelerations (N) of the previous solution shifted (world frame).
    nu: Vec<Vector2<f64>>,
    pred_vel: Vec<Vector2<f64>>,
    pred_acc: Vec<Vector2<f64>>,
    /// The last solution's output accelerations, world frame (N), and its time.
    plan: Vec<Vector2<f64>>,
    plan_t: Option<f64>,
    /// Reference accelerations in the current frame (N).
    acc: Vec<Vector2<f64>>,
    /// `(cos phi_0, sin phi_0)` of the current frame.
    rot: (f64, f64),
    /// Velocity terms of the torque at the measured state (exact), and the
    /// torques the plant gives there (lower, upper).
    offset0: Vector2<f64>,
    torque0: (Vector2<f64>, Vector2<f64>),
    /// Torque added to the linearizing law's ([`Self::set_torque_bias`]).
    torque_bias: Vector2<f64>,
    t: f64,
    refreshed: usize,
    rows_valid: bool,
}

impl CoupledQp {
    /// Sets the QP up for `settings` (its `limits`; the weights, horizon,
    /// period, soft penalty and solver as the per-axis QPs use them) and the
    /// linearizing law `law`.
    pub fn new(settings: &MpcSettings, law: FeedbackLinearization) -> Result<Self> {
        let n = settings.horizon;
        let q = Matrix2::new(settings.q_pos, 0.0, 0.0, settings.q_vel);
        let (a, b) = crate::discrete::double_integrator(settings.dt);
        let p = settings.terminal.then(|| dare(&a, &b, &q, settings.r));
        let prediction = Condensed::new(n, settings.dt, q, settings.r, p);
        let hessian = prediction.hessian();
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(&hessian);
        h.view_mut((n, n), (n, n)).copy_from(&hessian);
        let kinds = settings.limits.row_kinds();
        let k = kinds.len();
        let penalty = SoftPenalty {
            linear: settings.soft_linear,
            quadratic: settings.soft_quadratic,
        };
        let soft = (0..n * k)
            .map(|row| {
                let hard = row < k
                    && matches!(
                        kinds[row],
                        RowKind::Torque { .. } | RowKind::MotorEnvelope { .. }
                    );
                (!hard).then_some(penalty)
            })
            .collect();
        let maps = RowMaps::new(&law);
        let gain0 = maps.torque_gain(0.0);
        let mut rows = Rows {
            n,
            dt: settings.dt,
            kinds,
            coef: vec![Vector2::zeros(); n * k],
            coef_state: vec![Vector2::zeros(); n * k],
        };
        let mut problem = QpProblem {
            h,
            g: DMatrix::zeros(n * k, 2 * n),
            soft,
        };
        for index in 0..=n {
            rows.write(&mut problem.g, &maps, index, 0.0);
        }
        let solver: Box<dyn QpSolver> = match settings.solver {
            SolverKind::DualActiveSet => Box::new(DualActiveSet::new(
                &problem,
                DualActiveSetSettings {
                    // No shift of the warm start: measured on fast-circle-wheel
                    // (the torque rows active along the whole horizon), the
                    // unshifted working set needs 3 (p50) to 7 (p90) changes
                    // per step, the one shifted by a step 17 to 80.
                    shift_stride: 0,
                    ..DualActiveSetSettings::default()
                },
            )?),
            SolverKind::Clarabel => crate::qp::clarabel_solver(&problem)?,
        };
        Ok(CoupledQp {
            n,
            dt: settings.dt,
            law,
            maps,
            limits: settings.limits,
            rows,
            cost_gain: prediction.cost_gain(),
            gain0,
            gain0_inv: gain0.try_inverse().unwrap_or_else(Matrix2::zeros),
            problem,
            solver,
            f: vec![0.0; 2 * n],
            lo: vec![0.0; n * k],
            hi: vec![0.0; n * k],
            built: vec![0.0; n + 1],
            delta: vec![0.0; n + 1],
            nu: vec![Vector2::zeros(); n + 1],
            pred_vel: vec![Vector2::zeros(); n + 1],
            pred_acc: vec![Vector2::zeros(); n],
            plan: vec![Vector2::zeros(); n],
            plan_t: None,
            acc: vec![Vector2::zeros(); n],
            rot: (1.0, 0.0),
            offset0: Vector2::zeros(),
            torque0: (Vector2::zeros(), Vector2::zeros()),
            torque_bias: Vector2::zeros(),
            t: 0.0,
            refreshed: 0,
            rows_valid: true,
        })
    }

    /// Writes the QP data of the measured `state` at time `t` with the
    /// reference `samples` (`samples[j]` at `t + j h`, `N + 1` of them):
    /// predicts the heading, rebuilds the rows whose heading moved, and
    /// forms the linear cost and the bounds.
    ///
    /// # Panics
    ///
    /// If `samples` holds fewer than `N + 1` entries.
    pub fn update(&mut self, t: f64, state: &RobotState, samples: &[RefSample]) {
        let (n, h) = (self.n, self.dt);
        let phi0 = state.phi();
        let (s, c) = phi0.sin_cos();
        self.rot = (c, s);
        self.t = t;
        let local = |w: Vector2<f64>| Vector2::new(c * w[0] + s * w[1], c * w[1] - s * w[0]);
        let y = self.law.output(state);
        let y_dot = self.law.output_velocity(state);
        let e_pos = local(y - samples[0].position);
        let e_vel = local(y_dot - samples[0].velocity);
        for i in 0..n {
            let (g0, g1) = (self.cost_gain[(i, 0)], self.cost_gain[(i, 1)]);
            self.f[i] = g0 * e_pos[0] + g1 * e_vel[0];
            self.f[n + i] = g0 * e_pos[1] + g1 * e_vel[1];
        }
        for j in 0..n {
            self.acc[j] = local(samples[j].acceleration);
        }
        self.predict(t, state, samples);
        self.refreshed = 0;
        for index in 1..=n {
            let d = self.delta[index];
            let moved = (d - self.built[index]).abs() > self.limits.heading_tolerance;
            if d.is_finite() && moved && self.near_limit(index, d) {
                self.built[index] = d;
                self.refreshed += self.rows.write(&mut self.problem.g, &self.maps, index, d);
            }
        }
        if self.refreshed > 0 {
            self.rows_valid = self.solver.update_rows(&self.problem.g).is_ok();
        }
        self.offset0 = self.law.torque_map(state).offset + self.torque_bias;
        self.torque0 = self.torque_interval(&state.nu);
        let k = self.rows.kinds.len();
        let mut vel = local(y_dot);
        for j in 0..n {
            let next = vel + self.acc[j] * h;
            let torque = self.maps.torque_terms(&self.nu[j]);
            let acceleration = self.maps.acceleration_terms(&self.nu[j]);
            for (p, kind) in self.rows.kinds.iter().enumerate() {
                let row = j * k + p;
                let (a, b) = (self.rows.coef[row], self.rows.coef_state[row]);
                let (lo, hi) = match *kind {
                    // Step 0: the measured state, the plant's own envelope.
                    RowKind::Torque { wheel, .. } if j == 0 => {
                        let c = self.offset0[wheel] + a.dot(&self.acc[0]);
                        (self.torque0.0[wheel] - c, self.torque0.1[wheel] - c)
                    }
                    RowKind::MotorEnvelope { .. } if j == 0 => (f64::NEG_INFINITY, f64::INFINITY),
                    _ => {
                        let c = if kind.is_input() {
                            kind.velocity_term(&torque, &acceleration)
                                + a.dot(&self.acc[j])
                                + b.dot(&vel)
                                + self.bias_of(kind)
                        } else {
                            a.dot(&next)
                        };
                        (-kind.max() - c, kind.max() - c)
                    }
                };
                self.lo[row] = lo;
                self.hi[row] = hi;
            }
            vel = next;
        }
    }

    /// Sets a torque (N m per wheel) that will be added to the linearizing
    /// law's on every step of the horizon, such as the disturbance
    /// compensation of the observer ([`super::observer`]); the torque rows
    /// then bound the sum. Takes effect at the next [`Self::update`].
    /// Default zero.
    pub fn set_torque_bias(&mut self, bias: Vector2<f64>) {
        self.torque_bias = bias;
    }

    /// The torque bias' share of a row of `kind`.
    fn bias_of(&self, kind: &RowKind) -> f64 {
        match *kind {
            RowKind::Torque { wheel, .. } | RowKind::MotorEnvelope { wheel, .. } => {
                self.torque_bias[wheel]
            }
            _ => 0.0,
        }
    }

    /// The torques the plant gives at wheel speeds `nu`: `|tau_i| <= tau_max`
    /// and, with `no_load_speed`, the motor envelope (a single torque where
    /// the envelope is empty, as the plant clamps). Unbounded without `tau_max`.
    fn torque_interval(&self, nu: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        let Some(l) = self.limits.tau_max else {
            let inf = Vector2::repeat(f64::INFINITY);
            return (-inf, inf);
        };
        let (mut lo, mut hi) = (Vector2::repeat(-l), Vector2::repeat(l));
        if let Some(w) = self.limits.no_load_speed {
            for i in 0..2 {
                lo[i] = lo[i].max(-l - l * nu[i] / w);
                hi[i] = hi[i].min(l - l * nu[i] / w);
                lo[i] = lo[i].min(hi[i]);
            }
        }
        (lo, hi)
    }

    /// The predicted heading changes (from the reference) and the predicted
    /// trajectory of the previous solution (module docs).
    fn predict(&mut self, t: f64, state: &RobotState, samples: &[RefSample]) {
        let (n, h) = (self.n, self.dt);
        // The change of the reference's direction of motion, unwrapped; held
        // where the reference (nearly) stops.
        let mut direction = None::<f64>;
        let mut change = 0.0;
        for (d, sample) in self.delta.iter_mut().zip(samples) {
            let v = sample.velocity;
            if v.norm() > MIN_SPEED {
                let now = v[1].atan2(v[0]);
                if let Some(before) = direction {
                    let step = now - before;
                    change += step - TAU * (step / TAU).round();
                }
                direction = Some(now);
            }
            *d = change;
        }
        // The previous solution shifted, from the measured state.
        let shifted = self
            .plan_t
            .is_some_and(|tp| ((t - tp) - h).abs() <= 1e-6 * h);
        let law = &self.law;
        let model = law.model();
        let mut phi = state.phi();
        let mut vel = law.output_velocity(state);
        self.nu[0] = state.nu;
        self.pred_vel[0] = vel;
        for j in 0..n {
            let a = if shifted {
                self.plan[(j + 1).min(n - 1)]
            } else {
                Vector2::zeros()
            };
            self.pred_acc[j] = a;
            // The rate at (phi_j, y'_j) is that of nu_j = Phi(phi_j)^-1 y'_j.
            let k1 = model.heading_rate(&self.nu[j]);
            let mid = law.wheel_speeds_for(phi + 0.5 * h * k1, &(vel + a * (0.5 * h)));
            let k2 = model.heading_rate(&mid);
            phi += h * k2;
            vel += a * h;
            self.pred_vel[j + 1] = vel;
            self.nu[j + 1] = law.wheel_speeds_for(phi, &vel);
        }
    }

    /// Whether a row of time index `index` comes within [`REFRESH_FRACTION`]
    /// of its limit on the predicted trajectory, with its current
    /// coefficients or with those of heading change `delta`.
    fn near_limit(&self, index: usize, delta: f64) -> bool {
        let (n, k) = (self.n, self.rows.kinds.len());
        let (c, s) = self.rot;
        let local = |w: Vector2<f64>| Vector2::new(c * w[0] + s * w[1], c * w[1] - s * w[0]);
        self.rows.kinds.iter().enumerate().any(|(p, kind)| {
            let step = if kind.is_input() {
                index
            } else {
                index.wrapping_sub(1)
            };
            if step >= n {
                return false;
            }
            let row = step * k + p;
            let (old, new) = if kind.is_input() {
                let drift = self.maps.velocity_term(kind, &self.nu[step]);
                let (z, y) = (local(self.pred_acc[step]), local(self.pred_vel[step]));
                let (a, b) = (self.rows.coef[row], self.rows.coef_state[row]);
                let (a2, b2) = (
                    self.maps.coefficients(kind, delta),
                    self.maps.state_coefficients(kind, delta),
                );
                (
                    a.dot(&z) + b.dot(&y) + drift,
                    a2.dot(&z) + b2.dot(&y) + drift,
                )
            } else {
                let z = local(self.pred_vel[step + 1]);
                (
                    self.rows.coef[row].dot(&z),
                    self.maps.coefficients(kind, delta).dot(&z),
                )
            };
            old.abs().max(new.abs()) >= REFRESH_FRACTION * kind.max()
        })
    }

    /// Solves the QP of the last [`update`](Self::update); returns the output
    /// acceleration to apply now (world frame) and the solve report. The
    /// torque of that acceleration at the measured state never exceeds
    /// `tau_max`: if the solution violates the hard rows (a failed solve,
    /// or rounding), the torque is clipped to them and the acceleration
    /// recomputed from it. The torque includes the bias of
    /// [`Self::set_torque_bias`].
    pub fn solve(&mut self) -> (Vector2<f64>, SolveInfo) {
        let n = self.n;
        let info = if self.rows_valid {
            self.solver.solve(&self.f, &self.lo, &self.hi)
        } else {
            SolveInfo {
                status: QpStatus::InvalidData,
                iterations: 0,
                active_rows: 0,
            }
        };
        let sol = self.solver.solution();
        let finite = info.status != QpStatus::InvalidData && sol.iter().all(|x| x.is_finite());
        let (c, s) = self.rot;
        let world = |w: Vector2<f64>| Vector2::new(c * w[0] - s * w[1], s * w[0] + c * w[1]);
        for j in 0..n {
            let u = if finite {
                Vector2::new(sol[j], sol[n + j])
            } else {
                Vector2::zeros()
            };
            self.plan[j] = world(u + self.acc[j]);
        }
        let mut v0 = self.acc[0]
            + if finite {
                Vector2::new(sol[0], sol[n])
            } else {
                Vector2::zeros()
            };
        let tau = self.gain0 * v0 + self.offset0;
        let (lo, hi) = self.torque0;
        if (0..2).any(|i| tau[i] < lo[i] || tau[i] > hi[i]) {
            let clipped = Vector2::new(tau[0].clamp(lo[0], hi[0]), tau[1].clamp(lo[1], hi[1]));
            v0 = self.gain0_inv * (clipped - self.offset0);
        }
        let v = world(v0);
        self.plan[0] = v;
        self.plan_t = Some(self.t);
        (v, info)
    }

    /// The output acceleration (world frame) that the stacked input `u`
    /// (length 2N, in the frame of the last update) commands now:
    /// `R(phi_0) (u~_0 + y*''_0)`, without the torque clip of [`solve`](Self::solve).
    pub fn acceleration_of(&self, u: &[f64]) -> Vector2<f64> {
        let (c, s) = self.rot;
        let w = self.acc[0] + Vector2::new(u[0], u[self.n]);
        Vector2::new(c * w[0] - s * w[1], s * w[0] + c * w[1])
    }

    /// The output accelerations (world frame, m/s^2) the last solution plans
    /// over the horizon (`N` entries; entry 0 is what [`solve`](Self::solve)
    /// returned).
    pub fn planned_inputs(&self) -> &[Vector2<f64>] {
        &self.plan
    }

    /// Forgets the warm start and the previous solution.
    pub fn reset(&mut self) {
        self.solver.reset();
        self.plan_t = None;
    }

    /// The QP data as last updated (Hessian, rows, soft flags).
    pub fn problem(&self) -> &QpProblem {
        &self.problem
    }

    /// Linear cost, lower and upper bounds of the last update.
    pub fn data(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.f, &self.lo, &self.hi)
    }

    /// The backend.
    pub fn solver(&self) -> &dyn QpSolver {
        self.solver.as_ref()
    }

    /// Horizon `N`.
    pub fn horizon(&self) -> usize {
        self.n
    }

    /// The row kinds of one step; row `j k + p` is kind `p` of step `j`.
    pub fn row_kinds(&self) -> &[RowKind] {
        &self.rows.kinds
    }

    /// Predicted heading changes `delta_0 = 0, ..., delta_N` of the last update (rad).
    pub fn heading_changes(&self) -> &[f64] {
        &self.delta
    }

    /// Rows rebuilt by the last update.
    pub fn refreshed_rows(&self) -> usize {
        self.refreshed
    }

    /// Largest slack of a soft row at the last solution, in the row's units.
    pub fn max_slack(&self) -> f64 {
        self.solver.slacks().iter().copied().fold(0.0, f64::max)
    }
}

/// The row kinds and their coefficients in the current frame.
struct Rows {
    n: usize,
    dt: f64,
    kinds: Vec<RowKind>,
    /// Coefficients `a` of each row (module docs), and `b` of an input
    /// row's part on the velocity of its own step (motor envelope).
    coef: Vec<Vector2<f64>>,
    coef_state: Vec<Vector2<f64>>,
}

impl Rows {
    /// Writes into `g` the rows that depend on the heading of time index
    /// `index` (input rows of step `index`, state rows of step `index - 1`)
    /// at heading change `delta`; returns how many.
    fn write(&mut self, g: &mut DMatrix<f64>, maps: &RowMaps, index: usize, delta: f64) -> usize {
        let (n, k, h) = (self.n, self.kinds.len(), self.dt);
        let mut count = 0;
        for (p, kind) in self.kinds.iter().enumerate() {
            let step = if kind.is_input() {
                index
            } else {
                index.wrapping_sub(1)
            };
            if step >= n {
                continue;
            }
            let row = step * k + p;
            let a = maps.coefficients(kind, delta);
            let b = maps.state_coefficients(kind, delta);
            self.coef[row] = a;
            self.coef_state[row] = b;
            if kind.is_input() {
                for i in 0..step {
                    g[(row, i)] = h * b[0];
                    g[(row, n + i)] = h * b[1];
                }
                g[(row, step)] = a[0];
                g[(row, n + step)] = a[1];
            } else {
                for i in 0..=step {
                    g[(row, i)] = h * a[0];
                    g[(row, n + i)] = h * a[1];
                }
            }
            count += 1;
        }
        count
    }
}
