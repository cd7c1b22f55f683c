//! `ltv-mpc`: linear time-varying MPC on the kinematic error model
//! linearized about the reference, after Kuhne, Lages & da Silva, "Model
//! predictive control of a mobile robot using linearization", Proc.
//! Mechatronics and Robotics, 2004; on the torque-level [`InnerLoop`].
//!
//! **Model.** The axle midpoint is a unicycle `x' = v cos phi`,
//! `y' = v sin phi`, `phi' = omega`. Its reference is the reference robot of
//! [`super::kinematic`] (pose `x_r = (x*, y*, phi*)`, inputs
//! `u_r = (v*, omega*)`, predicted over the horizon by integrating the
//! reference robot at steps of `dt`; when the control period is a whole
//! number of prediction steps, the last step's prediction is shifted and
//! only its end is integrated afresh, module `preview`). Linearized about
//! the reference and discretized by Euler with step `T = dt`, the error
//! `x~ = x - x_r` (world frame, heading wrapped) and `u~ = u - u_r` obey
//!
//! ```text
//! x~_{k+1} = A_k x~_k + B_k u~_k,
//! A_k = [1 0 -v*_k sin(phi*_k) T; 0 1 v*_k cos(phi*_k) T; 0 0 1],
//! B_k = [cos(phi*_k) T 0; sin(phi*_k) T 0; 0 T].
//! ```
//!
//! **QP.** Condensed over the horizon `N`, `X~ = Abar x~_0 + Bbar U~`, the cost
//! `sum_{k=1}^{N} x~_k' Q x~_k + sum_{k=0}^{N-1} u~_k' R u~_k` is the dense QP
//! `1/2 U~' H U~ + f' U~` with `H = Bbar' Qbar Bbar + Rbar`,
//! `f = Bbar' Qbar Abar x~_0` (both halved), subject to hard rows
//! `|v_k| <= v_max`, `|omega_k| <= omega_max` (shifted by `u_r,k`) and the
//! increments `|v_k - v_{k-1}| <= a_max T`, `|omega_k - omega_{k-1}| <= alpha_max T`,
//! with `u_{-1}` the previous command (the measured body speeds after a
//! reset), clipped into the box so that the rows are always feasible.
//! `u_0 = u~_0 + u_r,0` goes to the inner loop with the feedforward
//! `(u_1 - u_0) / T` from the plan.
//!
//! **Condensing in O(N^2).** With `Bbar_{k,j} = A_k ... A_{j+1} B_j` the
//! block of state `x~_{k+1}` and input `u~_j` (`k >= j`) and
//! `S_i = sum_{k >= i} (A_k ... A_{i+1})' Q (A_k ... A_{i+1})`, i.e.
//! `S_{N-1} = Q`, `S_i = Q + A_{i+1}' S_{i+1} A_{i+1}`, the blocks of `H`
//! are `H_ij = B_i' S_i Bbar_{i,j} (+ R if i = j)` for `i >= j` (and
//! `H_ji = H_ij'`), and with the free response `c_k = A_k c_{k-1}`,
//! `c_{-1} = x~_0`, and `z_{N-1} = Q c_{N-1}`, `z_j = Q c_j + A_{j+1}' z_{j+1}`
//! the linear cost is `f_j = B_j' z_j`: O(N^2) work instead of the O(N^3)
//! product `Bbar' Qbar Bbar`.
//!
//! **Solver** ([`LtvSolver`]). `G` (box and increment rows) is constant;
//! `H`, `f` and the bounds change every step. The default,
//! [`LtvSolver::DualActiveSet`], sets the project's dual active-set solver
//! up once at construction and gives it the new `H` every step
//! ([`DualActiveSet::update_hessian`]: no allocation), warm-started from
//! the previous working set. [`LtvSolver::Clarabel`] builds a Clarabel
//! problem from scratch every step at its default tolerance `1e-13` (it
//! allocates; kept as the accuracy reference). On a status other than
//! `Solved` (including a refused `H`) the backend's fallback solution is
//! used, clipped to the first step's rows, as `fl-mpc` does, and the step
//! counts as a fallback step (`Metrics::qp_fallback_steps`); a refused `H`
//! falls back to `u~ = 0` (the reference input). The reported solve time
//! is the `H` update plus the solve (Clarabel: its set-up plus the solve).
//!
//! **Tuning.** `Q = diag(1, 1, 0.5)` is the value of a public reproduction
//! of Kuhne et al. and stays fixed, as do the speed and acceleration
//! bounds; the horizon, `R` and the wheel-speed gain come from
//! `wmr-mpc tune` (docs/tuning.md).

mod preview;

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector2};

use super::inner_loop::InnerLoop;
use super::kinematic::{axle_pose, wrap_angle, PoseRef, ReferencePose, ReferenceRobot};
use super::{Command, Controller, QpReport};
use crate::error::{non_negative, positive, Error, Result};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::qp::{
    ClarabelQp, ClarabelSettings, DualActiveSet, DualActiveSetSettings, QpProblem, QpSolver,
    QpStatus,
};
use crate::reference::Reference;

/// Largest accepted horizon of [`LtvMpc`].
pub const LTV_MAX_HORIZON: usize = 200;

/// Settings of [`LtvMpc`].
///
/// Defaults: `N = 28`, `dt = 0.05 s`, `Q = diag(1, 1, 0.5)`,
/// `R = diag(0.00804, 0.0137)`, `v_max = 4 m/s`, `omega_max = 4 rad/s`,
/// `a_max = 4 m/s^2`, `alpha_max = 8 rad/s^2`, reference pose `feasible`,
/// wheel-speed gain `18.8 1/s`, solver `dual-active-set`. The horizon, `R`
/// and the wheel-speed gain were found by `wmr-mpc tune --controller
/// ltv-mpc --budget 200` on the tuning scenarios
/// [`crate::tuning::SCENARIOS`] (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LtvMpcSettings {
    /// Prediction horizon `N` (steps). Default 28.
    pub horizon: usize,
    /// Prediction step `T` (s); the MPC plans on this grid whatever the
    /// control period. Default 0.05.
    pub dt: f64,
    /// State weights `(q_x, q_y, q_phi)` (1/m^2, 1/m^2, 1/rad^2). Default `[1, 1, 0.5]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub q: [f64; 3],
    /// Input weights `(r_v, r_omega)` (s^2/m^2, s^2/rad^2). Default `[0.00804, 0.0137]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub r: [f64; 2],
    /// Bound on the forward speed `|v|` (m/s). Default 4.
    pub v_max: f64,
    /// Bound on the yaw rate `|omega|` (rad/s). Default 4.
    pub omega_max: f64,
    /// Bound on the forward acceleration, `|v_k - v_{k-1}| <= a_max T` (m/s^2). Default 4.
    pub a_max: f64,
    /// Bound on the yaw acceleration, `|omega_k - omega_{k-1}| <= alpha_max T`
    /// (rad/s^2). Default 8.
    pub alpha_max: f64,
    /// How the pose reference is built from the output point's reference.
    /// Default `feasible`.
    pub reference_pose: ReferencePose,
    /// Gain `k_w` of the wheel-speed inner loop (1/s). Default 18.8.
    pub wheel_gain: f64,
    /// The QP backend (module docs). Default `dual-active-set`.
    pub solver: LtvSolver,
}

/// The QP backend of [`LtvMpc`] (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum LtvSolver {
    /// The project's dual active-set solver, set up once, `H` updated every
    /// step, warm-started (the default).
    #[default]
    DualActiveSet,
    /// Clarabel, set up every step at tolerance `1e-13` (allocates).
    Clarabel,
}

impl Default for LtvMpcSettings {
    fn default() -> Self {
        LtvMpcSettings {
            // wmr-mpc tune --controller ltv-mpc --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml):
            // horizon, r, wheel_gain.
            horizon: 28,
            dt: 0.05,
            q: [1.0, 1.0, 0.5],
            r: [0.008037718877596429, 0.013706446699112699],
            v_max: 4.0,
            omega_max: 4.0,
            a_max: 4.0,
            alpha_max: 8.0,
            reference_pose: ReferencePose::Feasible,
            wheel_gain: 18.813435599856902,
            solver: LtvSolver::DualActiveSet,
        }
    }
}

impl LtvMpcSettings {
    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"controller.ltv_mpc"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        if self.horizon == 0 || self.horizon > LTV_MAX_HORIZON {
            return Err(Error::invalid(
                f("horizon"),
                self.horizon,
                format!("must be between 1 and {LTV_MAX_HORIZON}"),
            ));
        }
        positive(&f("dt"), self.dt)?;
        for (i, q) in self.q.iter().enumerate() {
            non_negative(&format!("{prefix}.q[{i}]"), *q)?;
        }
        for (i, r) in self.r.iter().enumerate() {
            positive(&format!("{prefix}.r[{i}]"), *r)?;
        }
        positive(&f("v_max"), self.v_max)?;
        positive(&f("omega_max"), self.omega_max)?;
        positive(&f("a_max"), self.a_max)?;
        positive(&f("alpha_max"), self.alpha_max)?;
        positive(&f("wheel_gain"), self.wheel_gain)
    }
}

/// Linear time-varying MPC on the kinematic error model (`ltv-mpc`).
pub struct LtvMpc {
    settings: LtvMpcSettings,
    reference_robot: ReferenceRobot,
    inner: InnerLoop,
    /// Reference over the horizon, `N + 1` entries.
    refs: Vec<PoseRef>,
    /// What the next step can reuse of `refs` (module `preview`).
    preview: preview::Preview,
    /// `Bbar` (3N x 2N; blocks above the diagonal stay zero).
    b_bar: DMatrix<f64>,
    /// Per stage `(a02, a12, sin phi*, cos phi*)` of `A_k`, `B_k`.
    lin: Vec<(f64, f64, f64, f64)>,
    /// `S_i` (module docs), free response `c_k` and `z_k`, one per stage.
    s_mat: Vec<[[f64; 3]; 3]>,
    free: Vec<[f64; 3]>,
    z: Vec<[f64; 3]>,
    /// Hessian and rows (the rows are constant: box then increments).
    problem: QpProblem,
    f: DVector<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The dual active-set backend, set up once (`None` for Clarabel).
    qp: Option<DualActiveSet>,
    /// The previous command `u_{-1}`.
    previous: Option<Vector2<f64>>,
}

impl LtvMpc {
    /// Builds the controller for the controller's robot `model`, output
    /// point `point` and `settings`.
    pub fn new(model: RobotModel, point: OutputPoint, settings: LtvMpcSettings) -> Result<Self> {
        settings.validate("controller.ltv_mpc")?;
        FeedbackLinearization::new(model, point)?;
        let n = settings.horizon;
        let m = 2 * n;
        let mut g = DMatrix::zeros(2 * m, m);
        for i in 0..m {
            g[(i, i)] = 1.0;
            g[(m + i, i)] = 1.0;
            if i >= 2 {
                g[(m + i, i - 2)] = -1.0;
            }
        }
        let robot = ReferenceRobot::new(&model, point, settings.reference_pose);
        let zero_ref = PoseRef {
            pose: super::kinematic::Pose {
                p: Vector2::zeros(),
                phi: 0.0,
            },
            v: 0.0,
            omega: 0.0,
        };
        let problem = QpProblem {
            h: DMatrix::identity(m, m),
            g,
            soft: vec![None; 2 * m],
        };
        let qp = match settings.solver {
            LtvSolver::DualActiveSet => Some(
                DualActiveSet::new(&problem, DualActiveSetSettings::default()).map_err(|e| {
                    Error::invalid("controller.ltv_mpc", "QP set-up", e.to_string())
                })?,
            ),
            LtvSolver::Clarabel => None,
        };
        Ok(LtvMpc {
            settings,
            reference_robot: robot,
            inner: InnerLoop::new(model, settings.wheel_gain, "controller.ltv_mpc.wheel_gain")?,
            refs: vec![zero_ref; n + 1],
            preview: preview::Preview::new(n, settings.dt, robot),
            b_bar: DMatrix::zeros(3 * n, m),
            lin: vec![(0.0, 0.0, 0.0, 1.0); n],
            s_mat: vec![[[0.0; 3]; 3]; n],
            free: vec![[0.0; 3]; n],
            z: vec![[0.0; 3]; n],
            problem,
            f: DVector::zeros(m),
            lo: vec![0.0; 2 * m],
            hi: vec![0.0; 2 * m],
            qp,
            previous: None,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &LtvMpcSettings {
        &self.settings
    }

    /// The QP of the last step (Hessian and rows), its linear cost and bounds.
    pub fn qp_data(&self) -> (&QpProblem, &[f64], &[f64], &[f64]) {
        (&self.problem, self.f.as_slice(), &self.lo, &self.hi)
    }

    /// Writes the condensed QP for the error `x~_0` and the reference over
    /// the horizon (module docs, O(N^2)), and the bounds for the previous
    /// command `u_prev`.
    fn build(&mut self, x0: [f64; 3], u_prev: Vector2<f64>) {
        let s = self.settings;
        let (n, t) = (s.horizon, s.dt);
        let m = 2 * n;
        let q = s.q;
        // A_k = I + e_0 a02 e_2' + e_1 a12 e_2'; B_k = [cs t 0; sn t 0; 0 t].
        for (lin, r) in self.lin.iter_mut().zip(&self.refs) {
            let (sn, cs) = r.pose.phi.sin_cos();
            *lin = (-r.v * sn * t, r.v * cs * t, sn, cs);
        }
        let lin = &self.lin;
        // Bbar (block row k = state k+1) and the free response.
        let mut c = x0;
        for k in 0..n {
            let (a02, a12, sn, cs) = lin[k];
            for col in 0..2 * k {
                let p2 = self.b_bar[(3 * (k - 1) + 2, col)];
                self.b_bar[(3 * k, col)] = self.b_bar[(3 * (k - 1), col)] + a02 * p2;
                self.b_bar[(3 * k + 1, col)] = self.b_bar[(3 * (k - 1) + 1, col)] + a12 * p2;
                self.b_bar[(3 * k + 2, col)] = p2;
            }
            self.b_bar[(3 * k, 2 * k)] = cs * t;
            self.b_bar[(3 * k + 1, 2 * k)] = sn * t;
            self.b_bar[(3 * k + 2, 2 * k + 1)] = t;
            c = [c[0] + a02 * c[2], c[1] + a12 * c[2], c[2]];
            self.free[k] = c;
        }
        // S_i and z_i, backwards: S = Q + A' S_next A, z = Q c + A' z_next.
        for i in (0..n).rev() {
            let mut sm = [[0.0; 3]; 3];
            let mut z = [0.0; 3];
            for r in 0..3 {
                sm[r][r] = q[r];
                z[r] = q[r] * self.free[i][r];
            }
            if i + 1 < n {
                let (a02, a12, _, _) = lin[i + 1];
                let s_next = self.s_mat[i + 1];
                let zn = self.z[i + 1];
                // A' X A for A = I + (a02 e_0 + a12 e_1) e_2': only row and
                // column 2 change.
                let mut x = s_next;
                for r in 0..3 {
                    x[r][2] += a02 * s_next[r][0] + a12 * s_next[r][1];
                }
                for col in 0..3 {
                    x[2][col] += a02 * x[0][col] + a12 * x[1][col];
                }
                for r in 0..3 {
                    for col in 0..3 {
                        sm[r][col] += x[r][col];
                    }
                    z[r] += zn[r];
                }
                z[2] += a02 * zn[0] + a12 * zn[1];
            }
            self.s_mat[i] = sm;
            self.z[i] = z;
        }
        // H_ij = (S_i B_i)' Bbar_{i,j} for i >= j, f_j = B_j' z_j.
        for i in 0..n {
            let (_, _, sn, cs) = lin[i];
            let sm = &self.s_mat[i];
            // Columns of S_i B_i.
            let sb = [
                [
                    (sm[0][0] * cs + sm[0][1] * sn) * t,
                    (sm[1][0] * cs + sm[1][1] * sn) * t,
                    (sm[2][0] * cs + sm[2][1] * sn) * t,
                ],
                [sm[0][2] * t, sm[1][2] * t, sm[2][2] * t],
            ];
            let zi = self.z[i];
            self.f[2 * i] = (zi[0] * cs + zi[1] * sn) * t;
            self.f[2 * i + 1] = zi[2] * t;
            for a in 0..2 {
                let row = 2 * i + a;
                for col in 0..=row {
                    let v = sb[a][0] * self.b_bar[(3 * i, col)]
                        + sb[a][1] * self.b_bar[(3 * i + 1, col)]
                        + sb[a][2] * self.b_bar[(3 * i + 2, col)];
                    self.problem.h[(row, col)] = v;
                    self.problem.h[(col, row)] = v;
                }
                self.problem.h[(row, row)] += s.r[a];
            }
        }
        let bound = [s.v_max, s.omega_max];
        let step = [s.a_max * t, s.alpha_max * t];
        for k in 0..n {
            let ur = [self.refs[k].v, self.refs[k].omega];
            for c in 0..2 {
                let i = 2 * k + c;
                self.lo[i] = -bound[c] - ur[c];
                self.hi[i] = bound[c] - ur[c];
                let base = if k == 0 {
                    u_prev[c] - ur[c]
                } else {
                    let ur_prev = [self.refs[k - 1].v, self.refs[k - 1].omega];
                    ur_prev[c] - ur[c]
                };
                self.lo[m + i] = base - step[c];
                self.hi[m + i] = base + step[c];
            }
        }
    }

    /// Body-speed command `u_0`, its planned rate `(u_1 - u_0) / T` and the
    /// solve report for `state` at `t`.
    pub fn body_command(
        &mut self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> (Vector2<f64>, Option<Vector2<f64>>, QpReport) {
        let s = self.settings;
        self.preview
            .update(&mut self.refs, &mut self.reference_robot, t, reference);
        let pose = axle_pose(self.inner.model(), state);
        let r0 = self.refs[0].pose;
        let x0 = [
            pose.p[0] - r0.p[0],
            pose.p[1] - r0.p[1],
            wrap_angle(pose.phi - r0.phi),
        ];
        let bound = Vector2::new(s.v_max, s.omega_max);
        let u_prev = self
            .previous
            .unwrap_or_else(|| self.inner.model().body_velocity(&state.nu));
        let u_prev = Vector2::new(
            u_prev[0].clamp(-bound[0], bound[0]),
            u_prev[1].clamp(-bound[1], bound[1]),
        );
        self.build(x0, u_prev);
        let start = Instant::now();
        let mut sol = [0.0; 4];
        let mut take = |x: &[f64]| {
            for (d, x) in sol.iter_mut().zip(x) {
                *d = if x.is_finite() { *x } else { 0.0 };
            }
        };
        let (status, iterations, active_rows) = match &mut self.qp {
            Some(qp) => match qp.update_hessian(&self.problem.h) {
                Ok(()) => {
                    let info = qp.solve(self.f.as_slice(), &self.lo, &self.hi);
                    take(qp.solution());
                    (info.status, info.iterations, info.active_rows)
                }
                Err(_) => (QpStatus::NumericalError, 0, 0),
            },
            None => match ClarabelQp::new(&self.problem, ClarabelSettings::default()) {
                Ok(mut qp) => {
                    let info = qp.solve(self.f.as_slice(), &self.lo, &self.hi);
                    take(qp.solution());
                    (info.status, info.iterations, info.active_rows)
                }
                Err(_) => (QpStatus::NumericalError, 0, 0),
            },
        };
        let solve_us = start.elapsed().as_secs_f64() * 1e6;
        let m = 2 * s.horizon;
        let r0 = Vector2::new(self.refs[0].v, self.refs[0].omega);
        // Clip to the first step's rows; `max`/`min` pass NaN bounds by.
        let u0 = Vector2::from_fn(|c, _| {
            sol[c]
                .max(self.lo[c])
                .min(self.hi[c])
                .max(self.lo[m + c])
                .min(self.hi[m + c])
                + r0[c]
        });
        let rate = (s.horizon >= 2).then(|| {
            let u1 = Vector2::new(sol[2] + self.refs[1].v, sol[3] + self.refs[1].omega);
            (u1 - u0) / s.dt
        });
        self.previous = u0.iter().all(|x| x.is_finite()).then_some(u0);
        let report = QpReport {
            status,
            iterations,
            active_rows,
            solve_us,
        };
        (u0, rate, report)
    }
}

impl std::fmt::Debug for LtvMpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LtvMpc")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Controller for LtvMpc {
    fn name(&self) -> &'static str {
        "ltv-mpc"
    }

    fn reset(&mut self) {
        self.reference_robot.reset();
        self.preview.reset();
        self.inner.reset();
        self.previous = None;
        if let Some(qp) = &mut self.qp {
            qp.reset();
        }
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let (u, rate, report) = self.body_command(t, state, reference);
        self.inner.command(t, state, &u, rate, Some(report))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotParams;

    /// The condensed QP equals the cost of the stepped linear model:
    /// `J(U) - J(0) = U' H U + 2 f' U`.
    #[test]
    fn condensed_qp_matches_the_stepped_model() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let s = LtvMpcSettings {
            horizon: 5,
            dt: 0.1,
            ..LtvMpcSettings::default()
        };
        let mut c = LtvMpc::new(model, OutputPoint::default(), s).unwrap();
        for (k, r) in c.refs.iter_mut().enumerate() {
            r.pose.phi = 0.3 + 0.2 * k as f64;
            r.v = 1.0 + 0.1 * k as f64;
            r.omega = 0.5;
        }
        let x0 = [0.2, -0.1, 0.05];
        c.build(x0, Vector2::zeros());
        let cost = |u: &[f64]| {
            let mut x = x0;
            let mut j = 0.0;
            for k in 0..5 {
                let r = &c.refs[k];
                let (sn, cs) = r.pose.phi.sin_cos();
                let (du, dw) = (u[2 * k], u[2 * k + 1]);
                x = [
                    x[0] - r.v * sn * 0.1 * x[2] + cs * 0.1 * du,
                    x[1] + r.v * cs * 0.1 * x[2] + sn * 0.1 * du,
                    x[2] + 0.1 * dw,
                ];
                j += x[0] * x[0] + x[1] * x[1] + 0.5 * x[2] * x[2];
                j += s.r[0] * du * du + s.r[1] * dw * dw;
            }
            j
        };
        let u: Vec<f64> = (0..10).map(|i| 0.1 * i as f64 - 0.4).collect();
        let uv = DVector::from_column_slice(&u);
        let quad = (uv.transpose() * &c.problem.h * &uv)[(0, 0)] + 2.0 * c.f.dot(&uv);
        let direct = cost(&u) - cost(&[0.0; 10]);
        assert!((quad - direct).abs() < 1e-12, "{quad} vs {direct}");
    }
}
