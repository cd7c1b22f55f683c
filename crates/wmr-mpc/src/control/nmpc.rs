//! `nmpc`: nonlinear MPC on the kinematic unicycle with a terminal-state
//! penalty, in the manner of Gu & Hu, "Receding horizon tracking control of
//! wheeled mobile robots", IEEE TCST 14(4), 2006; solved by PANOC
//! (`optimization_engine`) and run on the torque-level [`InnerLoop`].
//!
//! **Model.** The axle midpoint is a unicycle `x' = v cos phi`,
//! `y' = v sin phi`, `phi' = omega`, discretized exactly for inputs held
//! over each step `T = dt`: with `a = omega_k T / 2`, `phi_m = phi_k + a`
//! and `sigma = sin(a) / a`,
//! `x_{k+1} = x_k + T v_k sigma cos phi_m`, `y_{k+1} = y_k + T v_k sigma sin phi_m`,
//! `phi_{k+1} = phi_k + T omega_k` (an arc of the chord `T v_k sigma`), so
//! the reference inputs reproduce the reference poses. The reference is the
//! reference robot of [`super::kinematic`] over the horizon (pose
//! `x*_k`, inputs `u*_k = (v*_k, omega*_k)`), whose output point lies on the
//! scenario's reference.
//!
//! **Problem.** Single shooting over `U = (v_0, omega_0, ..., v_{N-1}, omega_{N-1})`
//! from the measured pose:
//!
//! ```text
//! min_U  sum_{k=1}^{N-1} l(x_k - x*_k; q) + l(x_N - x*_N; p) + sum_{k=0}^{N-1} (u_k - u*_k)' R (u_k - u*_k)
//! l(e; w) = w_pos (e_x^2 + e_y^2) + w_head 2 (1 - cos e_phi)
//! s.t.   |v_k| <= v_max,  |omega_k| <= omega_max
//! ```
//!
//! The heading term `2 (1 - cos e_phi)` is `e_phi^2` near zero and needs no
//! angle wrapping. The terminal penalty `l(.; p)` has the form of the
//! Lyapunov function `(e_x^2 + e_y^2)/2 + (1 - cos e_phi)/k_y` of Kanayama's
//! law, the local controller that the stability argument of Gu & Hu rests
//! on (a terminal penalty that is a control Lyapunov function near the
//! reference); the weights here are ours, tuned as below. The gradient is
//! computed exactly by the adjoint (backward) recursion.
//!
//! **Solver.** PANOC with L-BFGS directions, box projection, tolerance on
//! the fixed-point residual and an iteration cap; warm-started from the
//! previous solution shifted by one step (last input repeated), or from
//! the reference inputs after a reset or a failed solve. The PANOC cache is
//! allocated once; PANOC's Lipschitz estimate allocates one vector of `2N`
//! per solve. No time limit is set, so runs are reproducible.
//! `u_0` goes to the inner loop with the feedforward `(u_1 - u_0) / T`.
//! Statistics: `status` is `solved` (converged), `max_iterations`, or
//! `invalid_data`/`numerical_error` when PANOC reports a non-finite value
//! (e.g. a NaN state), `iterations` are PANOC iterations, `active_rows` the
//! inputs at a bound.
//!
//! **Iterations.** The iteration count grows with the horizon more than
//! in proportion (the terminal penalty couples every input, and its weight
//! is about 10^3 times the stage weights): on `fast-circle`, where the
//! torque envelope keeps the robot metres behind the reference, PANOC
//! with the default weights needs 17.5 iterations on average at `N = 7`
//! and 93 at the tuned `N = 17` (p90 37 and 188, most 76 and 333); on the
//! five tuning scenarios at most 173. A cap of 100, chosen when the
//! horizon was 7, stopped 53 % of the `fast-circle` solves before they
//! converged (with the weights tuned under that cap). The problem has box
//! constraints only, so it is always feasible; PANOC converges on every
//! step of the suite when let run. The cap (1000) is set well above what
//! the suite needs (the counts move with the run: a change of the plant's
//! rounding by 1e-15 moved the most on `fast-circle` from 393 to 583 with
//! earlier weights), so that `max_iterations` means a solve that did not
//! converge. The counts are the `qp_iterations` column of `log.csv` from
//! `wmr-mpc run` of each suite scenario with `kind = "nmpc"` and
//! `max_iterations = 100000` (`horizon = 7` for the `N = 7` figures).
//!
//! **Tuning.** Stage weights `q = (1, 0.5)` and `R = 0.1 I` as the LTV-MPC
//! (Kuhne et al.'s values) and the bounds stay fixed; the horizon, the
//! terminal weights and the wheel-speed gain come from `wmr-mpc tune`
//! (docs/tuning.md).

use std::time::Instant;

use nalgebra::Vector2;
use optimization_engine::constraints::Rectangle;
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{FunctionCallResult, Problem};

use super::inner_loop::InnerLoop;
use super::kinematic::{axle_pose, Pose, PoseRef, ReferencePose, ReferenceRobot};
use super::{Command, Controller, QpReport};
use crate::error::{non_negative, positive, Error, Result};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::qp::QpStatus;
use crate::reference::Reference;

/// Largest accepted horizon of [`Nmpc`].
pub const NMPC_MAX_HORIZON: usize = 200;

/// Settings of [`Nmpc`].
///
/// Defaults: `N = 17`, `dt = 0.05 s`, stage weights `q_position = 1`,
/// `q_heading = 0.5`, `r = [0.1, 0.1]`, terminal weights
/// `terminal_position = 1144`, `terminal_heading = 678`, `v_max = 4 m/s`,
/// `omega_max = 4 rad/s`, PANOC tolerance `1e-6`, at most 1000 iterations,
/// L-BFGS memory 10, reference pose `feasible`, wheel-speed gain
/// `11.2 1/s`. The horizon, terminal weights and wheel-speed gain were
/// found by `wmr-mpc tune --controller nmpc --budget 200` on the tuning
/// scenarios [`crate::tuning::SCENARIOS`] (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NmpcSettings {
    /// Prediction horizon `N` (steps). Default 17.
    pub horizon: usize,
    /// Prediction step `T` (s). Default 0.05.
    pub dt: f64,
    /// Stage weight on the squared position error (1/m^2). Default 1.
    pub q_position: f64,
    /// Stage weight on the heading error term `2 (1 - cos e_phi)`. Default 0.5.
    pub q_heading: f64,
    /// Weights on the squared input deviations `(v - v*, omega - omega*)`. Default `[0.1, 0.1]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub r: [f64; 2],
    /// Terminal weight on the squared position error (1/m^2). Default 1144.
    pub terminal_position: f64,
    /// Terminal weight on the heading term. Default 678.
    pub terminal_heading: f64,
    /// Bound on the forward speed `|v|` (m/s). Default 4.
    pub v_max: f64,
    /// Bound on the yaw rate `|omega|` (rad/s). Default 4.
    pub omega_max: f64,
    /// PANOC tolerance on the fixed-point residual. Default `1e-6`.
    pub tolerance: f64,
    /// PANOC iteration cap. Default 1000: at the tuned `N = 17` PANOC
    /// needs up to 173 iterations on the tuning scenarios and 333 on
    /// `fast-circle` (module docs, **Iterations**).
    pub max_iterations: usize,
    /// L-BFGS memory. Default 10.
    pub lbfgs_memory: usize,
    /// How the pose reference is built from the output point's reference.
    /// Default `feasible`.
    pub reference_pose: ReferencePose,
    /// Gain `k_w` of the wheel-speed inner loop (1/s). Default 11.2.
    pub wheel_gain: f64,
}

impl Default for NmpcSettings {
    fn default() -> Self {
        NmpcSettings {
            // wmr-mpc tune --controller nmpc --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml):
            // horizon, terminal_position, terminal_heading, wheel_gain.
            horizon: 17,
            dt: 0.05,
            q_position: 1.0,
            q_heading: 0.5,
            r: [0.1, 0.1],
            terminal_position: 1144.2702442181271,
            terminal_heading: 678.2854925461652,
            v_max: 4.0,
            omega_max: 4.0,
            tolerance: 1e-6,
            max_iterations: 1000,
            lbfgs_memory: 10,
            reference_pose: ReferencePose::Feasible,
            wheel_gain: 11.22101169548473,
        }
    }
}

impl NmpcSettings {
    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"controller.nmpc"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        let count = |name: &str, value: usize, max: usize| {
            if value == 0 || value > max {
                Err(Error::invalid(
                    f(name),
                    value,
                    format!("must be between 1 and {max}"),
                ))
            } else {
                Ok(())
            }
        };
        count("horizon", self.horizon, NMPC_MAX_HORIZON)?;
        count("max_iterations", self.max_iterations, 100_000)?;
        count("lbfgs_memory", self.lbfgs_memory, 100)?;
        positive(&f("dt"), self.dt)?;
        non_negative(&f("q_position"), self.q_position)?;
        non_negative(&f("q_heading"), self.q_heading)?;
        positive(&format!("{prefix}.r[0]"), self.r[0])?;
        positive(&format!("{prefix}.r[1]"), self.r[1])?;
        non_negative(&f("terminal_position"), self.terminal_position)?;
        non_negative(&f("terminal_heading"), self.terminal_heading)?;
        positive(&f("v_max"), self.v_max)?;
        positive(&f("omega_max"), self.omega_max)?;
        positive(&f("tolerance"), self.tolerance)?;
        positive(&f("wheel_gain"), self.wheel_gain)
    }
}

/// The single-shooting problem of one step: measured pose and reference.
struct Shooting<'a> {
    s: &'a NmpcSettings,
    x0: Pose,
    refs: &'a [PoseRef],
}

impl Shooting<'_> {
    /// Weights `(position, heading)` of predicted state `k` (1..=N).
    fn weights(&self, k: usize) -> (f64, f64) {
        if k == self.s.horizon {
            (self.s.terminal_position, self.s.terminal_heading)
        } else {
            (self.s.q_position, self.s.q_heading)
        }
    }

    /// Predicted states `x_0 .. x_N` as `(x, y, phi)`.
    fn rollout(&self, u: &[f64], traj: &mut [[f64; 3]]) {
        let t = self.s.dt;
        traj[0] = [self.x0.p[0], self.x0.p[1], self.x0.phi];
        for k in 0..self.s.horizon {
            let [x, y, phi] = traj[k];
            let (v, w) = (u[2 * k], u[2 * k + 1]);
            let m = phi + 0.5 * t * w;
            let c = t * v * sinc(0.5 * t * w).0;
            traj[k + 1] = [x + c * m.cos(), y + c * m.sin(), phi + t * w];
        }
    }

    fn cost(&self, u: &[f64]) -> f64 {
        let mut traj = [[0.0; 3]; NMPC_MAX_HORIZON + 1];
        self.rollout(u, &mut traj);
        let mut j = 0.0;
        for k in 0..self.s.horizon {
            let r = &self.refs[k];
            let (dv, dw) = (u[2 * k] - r.v, u[2 * k + 1] - r.omega);
            j += self.s.r[0] * dv * dv + self.s.r[1] * dw * dw;
            let (wp, wh) = self.weights(k + 1);
            let r = &self.refs[k + 1].pose;
            let [x, y, phi] = traj[k + 1];
            let (ex, ey) = (x - r.p[0], y - r.p[1]);
            j += wp * (ex * ex + ey * ey) + wh * 2.0 * (1.0 - (phi - r.phi).cos());
        }
        j
    }

    /// Gradient of [`cost`](Self::cost) by the adjoint recursion.
    fn gradient(&self, u: &[f64], grad: &mut [f64]) {
        let t = self.s.dt;
        let mut traj = [[0.0; 3]; NMPC_MAX_HORIZON + 1];
        self.rollout(u, &mut traj);
        // lambda = dJ/dx_{k+1} of the cost from step k+1 on.
        let mut lam = [0.0; 3];
        for k in (0..self.s.horizon).rev() {
            let (wp, wh) = self.weights(k + 1);
            let r = &self.refs[k + 1].pose;
            let [x, y, phi] = traj[k + 1];
            lam[0] += 2.0 * wp * (x - r.p[0]);
            lam[1] += 2.0 * wp * (y - r.p[1]);
            lam[2] += 2.0 * wh * (phi - r.phi).sin();
            let (v, w) = (u[2 * k], u[2 * k + 1]);
            let m = traj[k][2] + 0.5 * t * w;
            let (sm, cm) = m.sin_cos();
            let (sigma, dsigma) = sinc(0.5 * t * w);
            // lambda . d(x, y)_{k+1} / d phi_m, and along the chord.
            let dphi = t * v * sigma * (-sm * lam[0] + cm * lam[1]);
            let along = cm * lam[0] + sm * lam[1];
            let r = &self.refs[k];
            grad[2 * k] = 2.0 * self.s.r[0] * (v - r.v) + t * sigma * along;
            grad[2 * k + 1] = 2.0 * self.s.r[1] * (w - r.omega)
                + 0.5 * t * (dphi + t * v * dsigma * along)
                + t * lam[2];
            lam[2] += dphi;
        }
    }
}

/// `sin(a) / a` and its derivative, with their series near zero.
fn sinc(a: f64) -> (f64, f64) {
    if a.abs() < 1e-4 {
        (1.0 - a * a / 6.0, -a / 3.0)
    } else {
        let (s, c) = a.sin_cos();
        (s / a, (a * c - s) / (a * a))
    }
}

/// Nonlinear MPC on the kinematic unicycle solved by PANOC (`nmpc`).
pub struct Nmpc {
    settings: NmpcSettings,
    reference_robot: ReferenceRobot,
    inner: InnerLoop,
    cache: PANOCCache,
    /// Reference over the horizon, `N + 1` entries.
    refs: Vec<PoseRef>,
    /// Decision variables (the warm start before a solve, the solution after).
    u: Vec<f64>,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
    /// Whether `u` holds a usable previous solution.
    warm: bool,
}

impl Nmpc {
    /// Builds the controller for the controller's robot `model`, output
    /// point `point` and `settings`.
    pub fn new(model: RobotModel, point: OutputPoint, settings: NmpcSettings) -> Result<Self> {
        settings.validate("controller.nmpc")?;
        FeedbackLinearization::new(model, point)?;
        let n = settings.horizon;
        let bound = [settings.v_max, settings.omega_max];
        let zero = PoseRef {
            pose: Pose {
                p: Vector2::zeros(),
                phi: 0.0,
            },
            v: 0.0,
            omega: 0.0,
        };
        Ok(Nmpc {
            settings,
            reference_robot: ReferenceRobot::new(&model, point, settings.reference_pose),
            inner: InnerLoop::new(model, settings.wheel_gain, "controller.nmpc.wheel_gain")?,
            cache: PANOCCache::new(2 * n, settings.tolerance, settings.lbfgs_memory),
            refs: vec![zero; n + 1],
            u: vec![0.0; 2 * n],
            u_min: (0..2 * n).map(|i| -bound[i % 2]).collect(),
            u_max: (0..2 * n).map(|i| bound[i % 2]).collect(),
            warm: false,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NmpcSettings {
        &self.settings
    }

    /// The planned inputs of the last step `(v_0, omega_0, ..., v_{N-1}, omega_{N-1})`.
    pub fn plan(&self) -> &[f64] {
        &self.u
    }

    /// Body-speed command `u_0`, its planned rate and the solve report for
    /// `state` at `t`.
    pub fn body_command(
        &mut self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> (Vector2<f64>, Option<Vector2<f64>>, QpReport) {
        let s = self.settings;
        let n = s.horizon;
        self.refs[0] = self.reference_robot.advance_to(t, reference);
        let mut probe = self.reference_robot;
        for k in 1..=n {
            self.refs[k] = probe.advance_to(t + k as f64 * s.dt, reference);
        }
        if self.warm {
            self.u.copy_within(2.., 0);
        } else {
            for k in 0..n {
                self.u[2 * k] = self.refs[k].v.clamp(-s.v_max, s.v_max);
                self.u[2 * k + 1] = self.refs[k].omega.clamp(-s.omega_max, s.omega_max);
            }
        }
        let mut pose = axle_pose(self.inner.model(), state);
        // Keep the heading near the reference's so cos/sin stay accurate.
        let turns = ((pose.phi - self.refs[0].pose.phi) / std::f64::consts::TAU).round();
        pose.phi -= turns * std::f64::consts::TAU;
        let problem_data = Shooting {
            s: &s,
            x0: pose,
            refs: &self.refs,
        };
        let cost = |u: &[f64], c: &mut f64| -> FunctionCallResult {
            *c = problem_data.cost(u);
            Ok(())
        };
        let gradient = |u: &[f64], g: &mut [f64]| -> FunctionCallResult {
            problem_data.gradient(u, g);
            Ok(())
        };
        let bounds = Rectangle::new(Some(&self.u_min), Some(&self.u_max));
        let start = Instant::now();
        let result = PANOCOptimizer::new(Problem::new(&bounds, gradient, cost), &mut self.cache)
            .with_tolerance(s.tolerance)
            .with_max_iter(s.max_iterations)
            .solve(&mut self.u);
        let solve_us = start.elapsed().as_secs_f64() * 1e6;
        let (status, iterations) = match result {
            Ok(st) => (
                match st.exit_status() {
                    ExitStatus::Converged => QpStatus::Solved,
                    _ => QpStatus::MaxIterations,
                },
                st.iterations() as u32,
            ),
            Err(_) if !state.is_finite() => (QpStatus::InvalidData, 0),
            Err(_) => (QpStatus::NumericalError, 0),
        };
        self.warm = self.u.iter().all(|x| x.is_finite())
            && matches!(status, QpStatus::Solved | QpStatus::MaxIterations);
        if !self.warm {
            // Fall back to the reference inputs (clipped).
            for k in 0..n {
                self.u[2 * k] = self.refs[k].v.clamp(-s.v_max, s.v_max);
                self.u[2 * k + 1] = self.refs[k].omega.clamp(-s.omega_max, s.omega_max);
            }
        }
        let active = self
            .u
            .iter()
            .zip(self.u_min.iter().zip(&self.u_max))
            .filter(|(x, (lo, hi))| (**x - **lo).abs() < 1e-9 || (**hi - **x).abs() < 1e-9)
            .count() as u32;
        let u0 = Vector2::new(self.u[0], self.u[1]);
        let rate = (n >= 2).then(|| (Vector2::new(self.u[2], self.u[3]) - u0) / s.dt);
        let report = QpReport {
            status,
            iterations,
            active_rows: active,
            solve_us,
        };
        (u0, rate, report)
    }
}

impl std::fmt::Debug for Nmpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Nmpc")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Controller for Nmpc {
    fn name(&self) -> &'static str {
        "nmpc"
    }

    fn reset(&mut self) {
        self.reference_robot.reset();
        self.inner.reset();
        self.warm = false;
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let (u, rate, report) = self.body_command(t, state, reference);
        self.inner.command(t, state, &u, rate, Some(report))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Held inputs `(v, omega)` move the pose exactly along the arc.
    #[test]
    fn rollout_is_exact_on_arcs() {
        let s = NmpcSettings {
            horizon: 8,
            dt: 0.2,
            ..NmpcSettings::default()
        };
        let refs = vec![
            PoseRef {
                pose: Pose {
                    p: Vector2::zeros(),
                    phi: 0.0,
                },
                v: 0.0,
                omega: 0.0,
            };
            9
        ];
        let shooting = Shooting {
            s: &s,
            x0: Pose {
                p: Vector2::new(2.0, 0.0),
                phi: std::f64::consts::FRAC_PI_2,
            },
            refs: &refs,
        };
        let u: Vec<f64> = (0..16)
            .map(|i| if i % 2 == 0 { 2.0 } else { 1.0 })
            .collect();
        let mut traj = [[0.0; 3]; NMPC_MAX_HORIZON + 1];
        shooting.rollout(&u, &mut traj);
        for (k, x) in traj.iter().take(9).enumerate() {
            let a = 0.2 * k as f64;
            assert!((x[0] - 2.0 * a.cos()).abs() < 1e-12 && (x[1] - 2.0 * a.sin()).abs() < 1e-12);
        }
    }

    /// The adjoint gradient matches central differences of the cost.
    #[test]
    fn gradient_matches_finite_differences() {
        let s = NmpcSettings {
            horizon: 6,
            dt: 0.1,
            ..NmpcSettings::default()
        };
        let refs: Vec<PoseRef> = (0..=6)
            .map(|k| PoseRef {
                pose: Pose {
                    p: Vector2::new(0.3 * k as f64, 0.1 * k as f64),
                    phi: 0.2 + 0.1 * k as f64,
                },
                v: 1.0 + 0.1 * k as f64,
                omega: 0.5,
            })
            .collect();
        let shooting = Shooting {
            s: &s,
            x0: Pose {
                p: Vector2::new(0.1, -0.2),
                phi: 0.5,
            },
            refs: &refs,
        };
        let u: Vec<f64> = (0..12).map(|i| 0.3 + 0.17 * i as f64).collect();
        let mut g = vec![0.0; 12];
        shooting.gradient(&u, &mut g);
        for i in 0..12 {
            let (mut up, mut um) = (u.clone(), u.clone());
            up[i] += 1e-6;
            um[i] -= 1e-6;
            let fd = (shooting.cost(&up) - shooting.cost(&um)) / 2e-6;
            assert!(
                (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
    }
}
