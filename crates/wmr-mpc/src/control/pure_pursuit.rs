//! `pure-pursuit`: geometric pure pursuit (Coulter, "Implementation of the
//! pure pursuit path tracking algorithm", CMU-RI-TR-92-01, 1992) on the
//! reference's path, with the speed taken from the reference's timing, on
//! the torque-level [`InnerLoop`].
//!
//! **Path and point.** The path is the one traced by the axle midpoint of
//! the reference robot of [`super::kinematic`] (whose output point follows
//! the scenario's reference; `reference_pose = "feasible"` by default),
//! parameterized by the reference time `tau`; pure pursuit steers the axle
//! midpoint `P_0`, the point whose heading is the robot's.
//!
//! **Each step.** (1) *Closest point*: from the previous closest time
//! `tau_c`, walk the path forward in steps of 10 ms while the distance to
//! `P_0` decreases (at most 10 s of path per step; the search never goes
//! back, so a self-crossing path such as the figure-eight is followed in
//! order). (2) *Look-ahead point*: from `tau_c`, walk forward until the
//! path point `P_g` is at the look-ahead distance
//! `L_d = lookahead + lookahead_time |v*(t)|` from `P_0` (linear
//! interpolation between the last two samples; the point 10 s ahead if
//! none is that far). (3) *Steering*: with `(g_x, g_y) = R(-phi)(P_g - P_0)`,
//! the arc through `P_g` tangent to the heading has curvature
//! `kappa = 2 g_y / |g|^2`, and `omega = v kappa`.
//! (4) *Speed*: `v = v*(t) + k_s s_lag`, clipped to `[0, v_max]`, where
//! `v*(t)` is the reference robot's speed at the current time and
//! `s_lag = (P_0*(t) - P_0) . t_c` is how far the robot trails the
//! reference's current position along the path tangent `t_c` at the closest
//! point, so a robot that has fallen behind catches up (and one ahead waits).
//!
//! Pure pursuit is exact on paths of constant curvature once on the path,
//! and cuts corners where the curvature changes (larger `L_d`, more cutting).
//!
//! **Tuning.** Look-ahead, `k_s` and the wheel-speed gain come from
//! `wmr-mpc tune` (docs/tuning.md); `v_max` is a shared bound and is not
//! tuned.

use nalgebra::Vector2;

use super::inner_loop::InnerLoop;
use super::kinematic::{axle_pose, PoseRef, ReferencePose, ReferenceRobot};
use super::{Command, Controller};
use crate::error::{non_negative, positive, Result};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotState};
use crate::reference::Reference;

/// Step of the closest-point and look-ahead searches along the reference time (s).
const SEARCH_STEP: f64 = 0.01;
/// Longest stretch of reference time searched per control step (s).
const SEARCH_SPAN: f64 = 10.0;

/// Settings of [`PurePursuit`].
///
/// Defaults: `lookahead = 0.0559 m`, `lookahead_time = 0.549 s`,
/// `k_s = 2.99 1/s`, `v_max = 4 m/s`, reference pose `feasible`,
/// wheel-speed gain `4.84 1/s`. Look-ahead, `k_s` and wheel-speed gain were
/// found by `wmr-mpc tune --controller pure-pursuit --budget 200` on the
/// tuning scenarios [`crate::tuning::SCENARIOS`] (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PurePursuitSettings {
    /// Constant part of the look-ahead distance (m). Default 0.0559.
    pub lookahead: f64,
    /// Look-ahead time: the look-ahead distance grows by this times the
    /// reference speed (s). Default 0.549.
    pub lookahead_time: f64,
    /// Gain `k_s` of the speed correction on the along-path lag (1/s). Default 2.99.
    pub k_s: f64,
    /// Largest forward speed (m/s). Default 4.
    pub v_max: f64,
    /// How the path is built from the output point's reference. Default `feasible`.
    pub reference_pose: ReferencePose,
    /// Gain `k_w` of the wheel-speed inner loop (1/s). Default 4.84.
    pub wheel_gain: f64,
}

impl Default for PurePursuitSettings {
    fn default() -> Self {
        PurePursuitSettings {
            // wmr-mpc tune --controller pure-pursuit --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml)
            lookahead: 0.0559205828281954,
            lookahead_time: 0.549274872202932,
            k_s: 2.9938796114110637,
            v_max: 4.0,
            reference_pose: ReferencePose::Feasible,
            wheel_gain: 4.836170443936034,
        }
    }
}

impl PurePursuitSettings {
    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"controller.pure_pursuit"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        positive(&format!("{prefix}.lookahead"), self.lookahead)?;
        non_negative(&format!("{prefix}.lookahead_time"), self.lookahead_time)?;
        non_negative(&format!("{prefix}.k_s"), self.k_s)?;
        positive(&format!("{prefix}.v_max"), self.v_max)?;
        positive(&format!("{prefix}.wheel_gain"), self.wheel_gain)
    }
}

/// Pure pursuit with reference timing on a computed-torque wheel loop (`pure-pursuit`).
#[derive(Clone, Copy, Debug)]
pub struct PurePursuit {
    settings: PurePursuitSettings,
    /// The reference robot at the current time.
    now: ReferenceRobot,
    /// The reference robot at the closest point `tau_c`.
    closest: ReferenceRobot,
    inner: InnerLoop,
}

impl PurePursuit {
    /// Builds the controller for the controller's robot `model`, output
    /// point `point` and `settings`.
    pub fn new(
        model: RobotModel,
        point: OutputPoint,
        settings: PurePursuitSettings,
    ) -> Result<Self> {
        settings.validate("controller.pure_pursuit")?;
        FeedbackLinearization::new(model, point)?;
        let robot = ReferenceRobot::new(&model, point, settings.reference_pose);
        Ok(PurePursuit {
            settings,
            now: robot,
            closest: robot,
            inner: InnerLoop::new(
                model,
                settings.wheel_gain,
                "controller.pure_pursuit.wheel_gain",
            )?,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &PurePursuitSettings {
        &self.settings
    }

    /// Reference time of the closest path point found at the last step.
    pub fn closest_time(&self) -> Option<f64> {
        self.closest.time()
    }

    /// Body-speed command `(v, omega)` for `state` at `t`.
    pub fn body_command(
        &mut self,
        t: f64,
        state: &RobotState,
        reference: &dyn Reference,
    ) -> Vector2<f64> {
        let pose = axle_pose(self.inner.model(), state);
        let now = self.now.advance_to(t, reference);
        // (1) Closest point, searched forward from the previous one.
        let tau0 = match self.closest.time() {
            Some(tau) if tau <= t + SEARCH_SPAN => tau,
            _ => t,
        };
        let mut best = self.closest.advance_to(tau0, reference);
        let mut best_dist = (best.pose.p - pose.p).norm();
        let mut probe = self.closest;
        let mut tau = tau0;
        for _ in 0..(SEARCH_SPAN / SEARCH_STEP) as usize {
            tau += SEARCH_STEP;
            let r = probe.advance_to(tau, reference);
            let dist = (r.pose.p - pose.p).norm();
            // Stops at the first step that gets no closer (or on NaN).
            if dist.partial_cmp(&best_dist) != Some(std::cmp::Ordering::Less) {
                break;
            }
            (best, best_dist) = (r, dist);
            self.closest = probe;
        }
        // (2) Look-ahead point.
        let s = &self.settings;
        let l_d = s.lookahead + s.lookahead_time * now.v.abs();
        let goal = self.lookahead_point(&best, best_dist, l_d, &pose.p, reference);
        // (3) Steering and (4) speed.
        let (sn, cs) = pose.phi.sin_cos();
        let g = goal - pose.p;
        let (g_x, g_y) = (cs * g[0] + sn * g[1], -sn * g[0] + cs * g[1]);
        let kappa = 2.0 * g_y / (g_x * g_x + g_y * g_y).max(1e-12);
        let tangent = Vector2::new(best.pose.phi.cos(), best.pose.phi.sin());
        let lag = (now.pose.p - pose.p).dot(&tangent);
        let v = (now.v + s.k_s * lag).clamp(0.0, s.v_max);
        // NaN passes clamp unchanged; keep it visible.
        Vector2::new(v, v * kappa)
    }

    /// The first path point at distance `l_d` from `p`, walking forward from
    /// the closest point `start` (at distance `start_dist`).
    fn lookahead_point(
        &self,
        start: &PoseRef,
        start_dist: f64,
        l_d: f64,
        p: &Vector2<f64>,
        reference: &dyn Reference,
    ) -> Vector2<f64> {
        let mut probe = self.closest;
        let mut tau = probe.time().unwrap_or(0.0);
        let (mut prev, mut prev_dist) = (start.pose.p, start_dist);
        if prev_dist.partial_cmp(&l_d) != Some(std::cmp::Ordering::Less) {
            return prev;
        }
        for _ in 0..(SEARCH_SPAN / SEARCH_STEP) as usize {
            tau += SEARCH_STEP;
            let q = probe.advance_to(tau, reference).pose.p;
            let dist = (q - p).norm();
            if dist >= l_d {
                let a = (l_d - prev_dist) / (dist - prev_dist);
                return prev + a * (q - prev);
            }
            (prev, prev_dist) = (q, dist);
        }
        prev
    }
}

impl Controller for PurePursuit {
    fn name(&self) -> &'static str {
        "pure-pursuit"
    }

    fn reset(&mut self) {
        self.now.reset();
        self.closest.reset();
        self.inner.reset();
    }

    fn compute(&mut self, t: f64, state: &RobotState, reference: &dyn Reference) -> Command {
        let u = self.body_command(t, state, reference);
        self.inner.command(t, state, &u, None, None)
    }
}
