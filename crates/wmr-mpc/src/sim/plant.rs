//! The simulated robot: the reduced dynamic model integrated with RK4, with
//! the actuator and the disturbances of [`effects`](super::effects).
//!
//! Per control period `h` the plant makes `substeps` RK4 steps of
//! `h / substeps`, each split further at the start and end times of pulses
//! and slips so that the right-hand side is smooth on every piece. The
//! motor lag `T_m tau' = u - tau` under the held, saturated command `u` is
//! solved exactly, `tau(s) = u + (tau_0 - u) exp(-s / T_m)`, and the RK4
//! stages use its values at their times. Without motor lag and disturbances
//! the plant does exactly what [`Plant::advance`] does.

use nalgebra::{Vector2, Vector5};

use super::effects::{self, Disturbances};
use crate::model::{RobotModel, RobotState};

/// How the wheels are driven.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Drive {
    /// The command is the wheel torques (the paper's robot). Default.
    #[default]
    Torque,
    /// The command is wheel-speed set-points, tracked by a PI loop per wheel
    /// of bandwidth `w_b` (rad/s) (module docs).
    Velocity {
        /// `w_b` (rad/s): both closed-loop poles of one wheel sit at `-w_b`.
        bandwidth: f64,
    },
}

/// What the plant is given for one control period, held over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DriveInput {
    /// Wheel torques, already saturated ([`Plant::applied_torque`]) (N m).
    Torque(Vector2<f64>),
    /// Wheel-speed set-points of the velocity drive (rad/s).
    WheelSpeed(Vector2<f64>),
}

/// The plant: its own (true) model, drive, torque saturation, motor lag,
/// disturbances and the number of RK4 steps per control period.
#[derive(Clone, Debug)]
pub struct Plant {
    model: RobotModel,
    torque_limit: Option<f64>,
    wheel_speed_limit: Option<f64>,
    substeps: usize,
    motor_lag: Option<f64>,
    disturbances: Disturbances,
    drive: Drive,
}

/// The plant's state beyond the robot's: the motors' torques and the slip
/// factors the wheel speeds are consistent with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// The robot.
    pub robot: RobotState,
    /// Torques the motors deliver now (N m): the lag's state; without motor
    /// lag the saturated command of the last step (zero at the start).
    pub motor: Vector2<f64>,
    /// Effective-radius factors `(1 - s_r, 1 - s_l)` of the constraint the
    /// velocities satisfy.
    pub wheel_factors: Vector2<f64>,
    /// Integrals of the wheel-speed errors of the velocity drive's PI loops
    /// (rad); zero with the torque drive.
    pub drive_integral: Vector2<f64>,
}

impl Plant {
    /// A plant with `substeps >= 1` RK4 steps per control period and, if
    /// given, `|tau_i| <= torque_limit`; no motor lag, no disturbances.
    pub fn new(model: RobotModel, torque_limit: Option<f64>, substeps: usize) -> Self {
        Plant {
            model,
            torque_limit,
            wheel_speed_limit: None,
            substeps: substeps.max(1),
            motor_lag: None,
            disturbances: Disturbances::default(),
            drive: Drive::Torque,
        }
    }

    /// The same plant with `drive`.
    pub fn with_drive(mut self, drive: Drive) -> Self {
        self.drive = drive;
        self
    }

    /// The drive.
    pub fn drive(&self) -> Drive {
        self.drive
    }

    /// The same plant with a first-order motor lag of time constant
    /// `time_constant` (s; `None` or a non-positive value: none).
    pub fn with_motor_lag(mut self, time_constant: Option<f64>) -> Self {
        self.motor_lag = time_constant.filter(|&t| t > 0.0);
        self
    }

    /// The same plant with motors whose torque falls linearly with speed, as
    /// a DC motor's does (back EMF): at wheel speed `nu` the motor can give
    /// torques in `tau_max [-1 - nu/omega_max, 1 - nu/omega_max]`, clipped to
    /// `[-tau_max, tau_max]`, so no torque can drive a wheel beyond
    /// `omega_max` (rad/s). Needs a torque limit; `None`: no such limit.
    pub fn with_wheel_speed_limit(mut self, omega_max: Option<f64>) -> Self {
        self.wheel_speed_limit = omega_max;
        self
    }

    /// The same plant with `disturbances`.
    pub fn with_disturbances(mut self, disturbances: Disturbances) -> Self {
        self.disturbances = disturbances;
        self
    }

    /// The plant's model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The torque the motor drivers pass on for the command `tau` at wheel
    /// speeds `nu` (saturated; the speed-dependent limit of
    /// [`with_wheel_speed_limit`](Self::with_wheel_speed_limit) is evaluated
    /// at the start of the control period and held over it).
    pub fn applied_torque(&self, tau: &Vector2<f64>, nu: &Vector2<f64>) -> Vector2<f64> {
        let Some(l) = self.torque_limit else {
            return *tau;
        };
        let mut out = *tau;
        for i in 0..2 {
            let (lo, hi) = match self.wheel_speed_limit {
                Some(w) => {
                    let ratio = nu[i] / w;
                    ((-l * (1.0 + ratio)).max(-l), (l * (1.0 - ratio)).min(l))
                }
                None => (-l, l),
            };
            out[i] = tau[i].clamp(lo.min(hi), hi);
        }
        out
    }

    /// The velocity drive's torques at `state` for the set-points `target`:
    /// `(unsaturated, saturated)` (module docs); zero without a velocity drive.
    pub fn drive_torque(
        &self,
        state: &PlantState,
        target: &Vector2<f64>,
    ) -> (Vector2<f64>, Vector2<f64>) {
        let Drive::Velocity { bandwidth: w } = self.drive else {
            return (Vector2::zeros(), Vector2::zeros());
        };
        let j = self.model.reduced_mass();
        let e = target - state.robot.nu;
        let z = state.drive_integral;
        let raw = Vector2::new(
            j[(0, 0)] * (2.0 * w * e[0] + w * w * z[0]),
            j[(1, 1)] * (2.0 * w * e[1] + w * w * z[1]),
        );
        (raw, self.applied_torque(&raw, &state.robot.nu))
    }

    /// The torque the motors deliver at the start of a step in `state` with
    /// the saturated command `tau`: `tau` itself without motor lag.
    pub fn delivered_torque(&self, state: &PlantState, tau: &Vector2<f64>) -> Vector2<f64> {
        match self.motor_lag {
            Some(_) => state.motor,
            None => *tau,
        }
    }

    /// Advances `state` by `h` with `tau` (already saturated) held constant,
    /// on the nominal model: no motor lag, no disturbances. The heading's
    /// sine and cosine are evaluated once, at the start; every substep takes
    /// its own from them by `rotated` (so rounding does not accumulate
    /// over the substeps).
    pub fn advance(&self, state: &RobotState, tau: &Vector2<f64>, h: f64) -> RobotState {
        let dt = h / self.substeps as f64;
        let (phi0, start) = (state.phi(), state.phi().sin_cos());
        let mut x = *state;
        for _ in 0..self.substeps {
            x = rk4_step_from(&self.model, &x, tau, dt, rotated(start, phi0, x.phi()));
        }
        x
    }

    /// The plant's state for the robot state `robot` at `t = 0`: motors at
    /// zero torque, the slip factors of `t = 0`.
    pub fn initial_state(&self, robot: RobotState) -> PlantState {
        PlantState {
            robot,
            motor: Vector2::zeros(),
            wheel_factors: self.disturbances.wheel_factors(0.0),
            drive_integral: Vector2::zeros(),
        }
    }

    /// Advances `state` from `t` to `t + h` with `input` held over the
    /// period, with every effect of the plant.
    pub fn step(&self, t: f64, state: &PlantState, input: &DriveInput, h: f64) -> PlantState {
        let simple = self.motor_lag.is_none() && self.disturbances.is_empty();
        if let (DriveInput::Torque(tau), true) = (input, simple) {
            return PlantState {
                robot: self.advance(&state.robot, tau, h),
                motor: *tau,
                ..*state
            };
        }
        let dt = h / self.substeps as f64;
        let mut x = *state;
        for i in 0..self.substeps {
            let end = t + (i + 1) as f64 * dt;
            let mut a = t + i as f64 * dt;
            while a < end {
                let b = self.disturbances.next_breakpoint(a, end);
                let k = self.disturbances.wheel_factors(0.5 * (a + b));
                if k != x.wheel_factors {
                    x.robot.nu =
                        effects::switch_constraint(&self.model, &x.robot, &x.wheel_factors, &k);
                    x.wheel_factors = k;
                }
                x = self.piece(&x, 0.5 * (a + b), b - a, input);
                a = b;
            }
        }
        x
    }

    /// One RK4 step of length `dt` over a piece on which the pulses and slips
    /// do not change (`t_mid` inside it).
    fn piece(&self, x: &PlantState, t_mid: f64, dt: f64, input: &DriveInput) -> PlantState {
        let k = x.wheel_factors;
        let rolling = k == Vector2::new(1.0, 1.0);
        let dynamics = |s: &RobotState, tau: &Vector2<f64>| {
            let force = self.disturbances.generalized_force(t_mid, s.phi());
            if rolling {
                let tau_q = tau + self.model.null_space(s.phi()).transpose() * force;
                self.model.derivative(s, &tau_q)
            } else {
                effects::derivative(&self.model, s, tau, &force, &k)
            }
        };
        match *input {
            DriveInput::Torque(command) => {
                let motor_at = |s: f64| match self.motor_lag {
                    Some(lag) => command + (x.motor - command) * (-s / lag).exp(),
                    None => command,
                };
                let tau_mid = motor_at(0.5 * dt);
                let (robot, _) = rk4(&(x.robot, x.drive_integral), dt, |s, stage| {
                    let tau = match stage {
                        0 => motor_at(0.0),
                        3 => motor_at(dt),
                        _ => tau_mid,
                    };
                    (dynamics(&s.0, &tau), Vector2::zeros())
                });
                PlantState {
                    robot,
                    motor: motor_at(dt),
                    ..*x
                }
            }
            DriveInput::WheelSpeed(target) => {
                let torque = |s: &(RobotState, Vector2<f64>)| {
                    let state = PlantState {
                        robot: s.0,
                        drive_integral: s.1,
                        ..*x
                    };
                    self.drive_torque(&state, &target)
                };
                let (robot, drive_integral) = rk4(&(x.robot, x.drive_integral), dt, |s, _| {
                    let (raw, tau) = torque(s);
                    let e = target - s.0.nu;
                    // Anti-windup: no integration while saturated towards the error.
                    let mut z_dot = e;
                    for i in 0..2 {
                        if tau[i] != raw[i] && raw[i] * e[i] > 0.0 {
                            z_dot[i] = 0.0;
                        }
                    }
                    (dynamics(&s.0, &tau), z_dot)
                });
                let end = (robot, drive_integral);
                PlantState {
                    robot,
                    drive_integral,
                    motor: torque(&end).1,
                    ..*x
                }
            }
        }
    }
}

type Derivative = (Vector5<f64>, Vector2<f64>);

/// The robot's state plus the drive's integrators.
type Augmented = (RobotState, Vector2<f64>);

/// Classical RK4 of `x' = f(x, stage)` on the robot state and two extra
/// states (`stage` 0 to 3 tells the time: start, middle twice, end).
fn rk4(
    x: &Augmented,
    dt: f64,
    f: impl Fn(&Augmented, usize) -> (Derivative, Vector2<f64>),
) -> Augmented {
    let shift = |s: &Augmented, k: &(Derivative, Vector2<f64>), a: f64| {
        (
            RobotState {
                q: s.0.q + k.0 .0 * a,
                nu: s.0.nu + k.0 .1 * a,
            },
            s.1 + k.1 * a,
        )
    };
    let k1 = f(x, 0);
    let k2 = f(&shift(x, &k1, 0.5 * dt), 1);
    let k3 = f(&shift(x, &k2, 0.5 * dt), 2);
    let k4 = f(&shift(x, &k3, dt), 3);
    let w = dt / 6.0;
    (
        RobotState {
            q: x.0.q + (k1.0 .0 + 2.0 * k2.0 .0 + 2.0 * k3.0 .0 + k4.0 .0) * w,
            nu: x.0.nu + (k1.0 .1 + 2.0 * k2.0 .1 + 2.0 * k3.0 .1 + k4.0 .1) * w,
        },
        x.1 + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * w,
    )
}

/// One classical Runge-Kutta step of the reduced model. The heading's sine
/// and cosine are evaluated once, at the start; the stages' headings differ
/// from it by `delta = phi - phi_0` (a fraction of `dt phi'`), whose sine and
/// cosine come from `small_angle` (a series) and the addition theorems.
pub fn rk4_step(model: &RobotModel, x: &RobotState, tau: &Vector2<f64>, dt: f64) -> RobotState {
    rk4_step_from(model, x, tau, dt, x.phi().sin_cos())
}

/// [`rk4_step`] given `(sin phi_0, cos phi_0)` of the start's heading. The
/// right-hand side depends on the state through the wheel speeds and the
/// heading only, so the stages shift just those; the step adds the four
/// slopes to the whole state.
fn rk4_step_from(
    model: &RobotModel,
    x: &RobotState,
    tau: &Vector2<f64>,
    dt: f64,
    start: (f64, f64),
) -> RobotState {
    let (phi0, nu0) = (x.phi(), x.nu);
    let f = |nu: &Vector2<f64>, phi: f64| model.derivative_at(nu, tau, rotated(start, phi0, phi));
    let half = 0.5 * dt;
    let (q1, n1) = f(&nu0, phi0);
    let (q2, n2) = f(&(nu0 + n1 * half), phi0 + q1[2] * half);
    let (q3, n3) = f(&(nu0 + n2 * half), phi0 + q2[2] * half);
    let (q4, n4) = f(&(nu0 + n3 * dt), phi0 + q3[2] * dt);
    let w = dt / 6.0;
    RobotState {
        q: x.q + (q1 + 2.0 * q2 + 2.0 * q3 + q4) * w,
        nu: nu0 + (n1 + 2.0 * n2 + 2.0 * n3 + n4) * w,
    }
}

/// `(sin phi, cos phi)` from `(sin phi_0, cos phi_0)`: by the addition
/// theorems with [`small_angle`] of `phi - phi_0` when that is small, else
/// directly.
fn rotated((s0, c0): (f64, f64), phi0: f64, phi: f64) -> (f64, f64) {
    let delta = phi - phi0;
    if delta == 0.0 {
        return (s0, c0);
    }
    match small_angle(delta) {
        Some((sd, cd)) => (s0 * cd + c0 * sd, c0 * cd - s0 * sd),
        None => phi.sin_cos(),
    }
}

/// `(sin d, cos d)` by their Taylor series for `|d| <= 0.25` (a period's
/// turn at up to 5 rad/s): the first omitted terms, `d^13 / 13!` and
/// `d^14 / 14!`, are below `2.5e-18`, far below the rounding of the result.
/// `None` for larger angles. The series run in `d^2` by Horner's rule with
/// the coefficients `(-1)^k / (2k+1)!` and `(-1)^k / (2k)!` rounded once
/// (multiplications only: a division per term would cost more than the
/// rest of an RK4 stage).
fn small_angle(d: f64) -> Option<(f64, f64)> {
    const S: [f64; 5] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
    ];
    const C: [f64; 6] = [
        -0.5,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
    ];
    if d.abs() > 0.25 {
        return None;
    }
    let d2 = d * d;
    let sin = d + d * d2 * (S[0] + d2 * (S[1] + d2 * (S[2] + d2 * (S[3] + d2 * S[4]))));
    let cos = 1.0 + d2 * (C[0] + d2 * (C[1] + d2 * (C[2] + d2 * (C[3] + d2 * (C[4] + d2 * C[5])))));
    Some((sin, cos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angles_are_exact_to_rounding() {
        for i in -2500..=2500 {
            let d = 1e-4 * i as f64;
            let (s, c) = small_angle(d).unwrap();
            assert!(
                (s - d.sin()).abs() <= 2.0 * f64::EPSILON * d.abs(),
                "sin {d}"
            );
            assert!((c - d.cos()).abs() <= 2.0 * f64::EPSILON, "cos {d}");
        }
        assert!(small_angle(0.2501).is_none() && small_angle(-0.2501).is_none());
        // Rotation from a far heading agrees with evaluating it directly.
        let phi0: f64 = 123.456;
        for delta in [0.0, 1e-9, -0.03, 0.0999, 0.2499, -0.25, 0.5] {
            let (s, c) = rotated(phi0.sin_cos(), phi0, phi0 + delta);
            let (es, ec) = (phi0 + delta).sin_cos();
            assert!((s - es).abs() < 4.0 * f64::EPSILON && (c - ec).abs() < 4.0 * f64::EPSILON);
        }
    }
}

#[cfg(test)]
mod nominal_path {
    use super::*;
    use crate::model::RobotParams;
    use crate::sim::ForcePulse;

    /// The nominal path (`advance`: one `sin_cos` per period, the stages'
    /// by rotation, the derivative from the wheel speeds and heading only)
    /// against the general one of the same plant (`piece`: `sin_cos` and the
    /// matrices `S(q)`, `S'(M S' nu + V)` at every stage), which it takes
    /// when a pulse is scheduled, here one that starts long after the end.
    #[test]
    fn advance_agrees_with_the_general_integration_to_rounding() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let fast = Plant::new(model, Some(20.0), 10);
        let late = ForcePulse {
            start: 1e6,
            force: [1.0, 0.0],
            ..ForcePulse::default()
        };
        let general = fast
            .clone()
            .with_disturbances(Disturbances::new(&[late], &[]));
        let h = 0.05;
        let start = RobotState {
            q: nalgebra::Vector5::new(0.3, -0.2, 40.0, 1.0, -2.0),
            nu: Vector2::new(3.0, -1.0),
        };
        let (mut a, mut b) = (fast.initial_state(start), general.initial_state(start));
        let (mut worst, mut turn): (f64, f64) = (0.0, 0.0);
        for k in 0..600 {
            let t = k as f64 * h;
            // Turning hard both ways (headings change up to ~0.3 rad per
            // period, past the series' range) and speeding up.
            let tau = Vector2::new(19.0 * (0.9 * t).sin(), -19.0 * (0.4 * t).cos());
            let input = DriveInput::Torque(fast.applied_torque(&tau, &a.robot.nu));
            let phi = a.robot.q[2];
            a = fast.step(t, &a, &input, h);
            turn = turn.max((a.robot.q[2] - phi).abs());
            b = general.step(t, &b, &input, h);
            let scale = 1.0 + b.robot.q.amax() + b.robot.nu.amax();
            let gap = (a.robot.q - b.robot.q)
                .amax()
                .max((a.robot.nu - b.robot.nu).amax());
            worst = worst.max(gap / scale);
        }
        assert!(worst < 1e-12, "relative gap {worst}");
        assert!(turn > 0.25, "never past the series' range: {turn} rad");
        assert!(
            a.robot.nu.amax() > 5.0,
            "the run went nowhere: {:?}",
            a.robot
        );
    }
}
