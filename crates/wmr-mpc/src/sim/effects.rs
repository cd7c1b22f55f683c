//! Plant-side effects: the ways the simulated robot differs from the
//! controller's model and the ideal sensors. Every effect is a scenario
//! setting under `[plant]` and is off by default.
//!
//! | effect | setting | model |
//! |---|---|---|
//! | parameter mismatch | `[plant.mismatch]` | the plant's parameters are the base set (`[plant.params]`, else `[robot]`) times per-parameter factors |
//! | sensor noise | `[plant.noise]` | seeded Gaussian noise on the measured pose and wheel speeds ([`Sensor`](super::Sensor)) |
//! | measurement delay | `plant.delay` | the controller gets the measurement of `delay` periods ago |
//! | torque saturation | `plant.torque_limit` | the command is clipped to `|tau_i| <= limit` |
//! | motor lag | `plant.motor_lag` | `T_m tau' = tau_sat - tau`, solved exactly inside the integration |
//! | force pulses | `[[plant.pulses]]` | a force at the centre of mass and a yaw torque over an interval, entering as the generalized force `S(q)' F_q` |
//! | wheel slip | `[[plant.slip]]` | a wheel's rolling constraint is scaled over an interval |
//!
//! **Force pulses.** A force `F = (F_x, F_y)` at the centre of mass `P_c`
//! (world frame, or body frame rotated by `phi`) and a yaw torque `M_z` are
//! the generalized force `F_q = (F_x, F_y, M_z, 0, 0)` on
//! `q = (x_c, y_c, phi, theta_r, theta_l)`. The constraint forces do no work,
//! so the reduced model becomes `S'MS nu' + S'(M S' nu + V) = tau + S' F_q`,
//! and the kinetic energy changes by the work `dT/dt = tau . nu + F . v_c + M_z phi'`.
//!
//! **Wheel slip.** A slip `s` in `[0, 1]` on a wheel over an interval scales
//! that wheel's rolling constraint: the ground sees `(1 - s) r theta'`
//! instead of `r theta'` (an effective radius `(1 - s) r`; `s = 1` is a wheel
//! spinning freely on ice). The kinematics `q' = S_s(q) nu` use the effective
//! radii (the platform rows of the wheel's column of `S` are scaled by
//! `1 - s`), while the Lagrangian — the inertia `M(q)`, including the
//! wheel's own inertia `I_w` about its axle — stays the same; the reduced
//! model is `S_s'MS_s nu' + S_s'(M S_s' nu + V) = tau` with the scaled `S_s`.
//! The constraint forces remain ideal (workless): slip here models a loss
//! of traction that changes the wheel's kinematic ratio, not friction losses.
//! When the slip switches on or off the constraint changes abruptly; the
//! velocities jump as in a plastic impact with the new constraint: the
//! platform keeps its momentum as far as the new constraint allows,
//! `nu+ = (S_new'MS_new)^-1 S_new'M S_old nu-` (the kinetic energy can only
//! drop; with the small wheel inertia the wheel speed jumps and the platform
//! velocity barely changes).

use nalgebra::{Matrix2, Vector2, Vector5};

use crate::error::{non_negative, positive, within, Error, Result, MAX_PUSH};
use crate::model::{Matrix5x2, RobotModel, RobotParams, RobotState};

/// Multiplicative factors of the plant's parameters against the base set
/// (`[plant.params]` if given, else `[robot]`). Every factor defaults to 1
/// (no mismatch); `m_c = 1.3` makes the plant's platform 30 % heavier than
/// the base value. The mass coupling model is not scaled.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Mismatch {
    /// Factor on `m_c`. Default 1.
    pub m_c: f64,
    /// Factor on `m_w`. Default 1.
    pub m_w: f64,
    /// Factor on `i_c`. Default 1.
    pub i_c: f64,
    /// Factor on `i_w`. Default 1.
    pub i_w: f64,
    /// Factor on `i_m`. Default 1.
    pub i_m: f64,
    /// Factor on `r`. Default 1.
    pub r: f64,
    /// Factor on `b`. Default 1.
    pub b: f64,
    /// Factor on `d`. Default 1.
    pub d: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Mismatch {
            m_c: 1.0,
            m_w: 1.0,
            i_c: 1.0,
            i_w: 1.0,
            i_m: 1.0,
            r: 1.0,
            b: 1.0,
            d: 1.0,
        }
    }
}

impl Mismatch {
    /// Names of the factors, as in the scenario file.
    pub const NAMES: [&'static str; 8] = ["m_c", "m_w", "i_c", "i_w", "i_m", "r", "b", "d"];

    /// The factor called `name` (one of [`NAMES`](Self::NAMES)).
    pub fn factor_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "m_c" => &mut self.m_c,
            "m_w" => &mut self.m_w,
            "i_c" => &mut self.i_c,
            "i_w" => &mut self.i_w,
            "i_m" => &mut self.i_m,
            "r" => &mut self.r,
            "b" => &mut self.b,
            "d" => &mut self.d,
            _ => return None,
        })
    }

    /// The parameters `base` with every factor applied.
    pub fn apply(&self, base: &RobotParams) -> RobotParams {
        RobotParams {
            m_c: base.m_c * self.m_c,
            m_w: base.m_w * self.m_w,
            i_c: base.i_c * self.i_c,
            i_w: base.i_w * self.i_w,
            i_m: base.i_m * self.i_m,
            r: base.r * self.r,
            b: base.b * self.b,
            d: base.d * self.d,
            coupling: base.coupling,
        }
    }

    /// Checks that every factor is positive and finite.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let mut copy = *self;
        for name in Self::NAMES {
            let value = *copy.factor_mut(name).expect("a known name");
            positive(&format!("{prefix}.{name}"), value)?;
        }
        Ok(())
    }
}

/// Gaussian measurement noise (standard deviations; zero means exact).
/// Default: no noise, seed 0.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SensorNoise {
    /// Standard deviation of the measured `x_c` (m). Default 0.
    pub x: f64,
    /// Standard deviation of the measured `y_c` (m). Default 0.
    pub y: f64,
    /// Standard deviation of the measured heading `phi` (rad). Default 0.
    pub phi: f64,
    /// Standard deviation of each measured wheel speed (rad/s). Default 0.
    pub omega: f64,
    /// Seed of the noise generator (at most `2^63 - 1`). Default 0.
    pub seed: u64,
}

impl SensorNoise {
    /// Whether every standard deviation is zero (the sensor is exact).
    pub fn is_off(&self) -> bool {
        self.x == 0.0 && self.y == 0.0 && self.phi == 0.0 && self.omega == 0.0
    }

    /// Checks the values.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        non_negative(&format!("{prefix}.x"), self.x)?;
        non_negative(&format!("{prefix}.y"), self.y)?;
        non_negative(&format!("{prefix}.phi"), self.phi)?;
        non_negative(&format!("{prefix}.omega"), self.omega)?;
        if self.seed > i64::MAX as u64 {
            return Err(Error::invalid(
                format!("{prefix}.seed"),
                self.seed,
                "must be at most 2^63 - 1 (a TOML integer)",
            ));
        }
        Ok(())
    }
}

/// The frame a pulse's force is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Frame {
    /// The world frame. Default.
    #[default]
    World,
    /// The body frame (x forward, y left), turning with the robot.
    Body,
}

/// An external force and yaw torque on the platform over an interval
/// `[start, start + duration)`. Defaults: start 0, duration 0.1 s, no force,
/// world frame, no torque.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ForcePulse {
    /// Start time (s). Default 0.
    pub start: f64,
    /// Duration (s). Default 0.1.
    pub duration: f64,
    /// Force `(F_x, F_y)` at the centre of mass (N), each within
    /// +-[`MAX_PUSH`]. Default `[0, 0]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub force: [f64; 2],
    /// Frame of `force`. Default `world`.
    pub frame: Frame,
    /// Yaw torque about the vertical axis (N m), within +-[`MAX_PUSH`]. Default 0.
    pub torque: f64,
}

impl Default for ForcePulse {
    fn default() -> Self {
        ForcePulse {
            start: 0.0,
            duration: 0.1,
            force: [0.0, 0.0],
            frame: Frame::World,
            torque: 0.0,
        }
    }
}

impl ForcePulse {
    /// Whether the pulse acts at time `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }

    /// Whether the pulse pushes at all.
    pub fn is_zero(&self) -> bool {
        self.force == [0.0, 0.0] && self.torque == 0.0
    }

    /// The generalized force `F_q = (F_x, F_y, M_z, 0, 0)` at heading `phi`.
    pub fn generalized_force(&self, phi: f64) -> Vector5<f64> {
        let [fx, fy] = self.force;
        let (wx, wy) = match self.frame {
            Frame::World => (fx, fy),
            Frame::Body => {
                let (s, c) = phi.sin_cos();
                (c * fx - s * fy, s * fx + c * fy)
            }
        };
        Vector5::new(wx, wy, self.torque, 0.0, 0.0)
    }

    fn validate(&self, prefix: &str) -> Result<()> {
        interval(prefix, self.start, self.duration)?;
        within(&format!("{prefix}.force[0]"), self.force[0], MAX_PUSH, "N")?;
        within(&format!("{prefix}.force[1]"), self.force[1], MAX_PUSH, "N")?;
        within(&format!("{prefix}.torque"), self.torque, MAX_PUSH, "N m")
    }
}

/// Which wheel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Wheel {
    /// The right wheel (`theta_r`). Default.
    #[default]
    Right,
    /// The left wheel (`theta_l`).
    Left,
}

/// Slip of one wheel over `[start, start + duration)`: the ground sees
/// `(1 - slip) r theta'` (module docs). Defaults: right wheel, start 0,
/// duration 1 s, slip 0.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct WheelSlip {
    /// The slipping wheel. Default `right`.
    pub wheel: Wheel,
    /// Start time (s). Default 0.
    pub start: f64,
    /// Duration (s). Default 1.
    pub duration: f64,
    /// Slip `s` in `[0, 1]`: the fraction of the rolling speed lost. Default 0.
    pub slip: f64,
}

impl Default for WheelSlip {
    fn default() -> Self {
        WheelSlip {
            wheel: Wheel::Right,
            start: 0.0,
            duration: 1.0,
            slip: 0.0,
        }
    }
}

impl WheelSlip {
    fn validate(&self, prefix: &str) -> Result<()> {
        interval(prefix, self.start, self.duration)?;
        if !(0.0..=1.0).contains(&self.slip) {
            return Err(Error::invalid(
                format!("{prefix}.slip"),
                self.slip,
                "must be between 0 and 1",
            ));
        }
        Ok(())
    }
}

fn interval(prefix: &str, start: f64, duration: f64) -> Result<()> {
    non_negative(&format!("{prefix}.start"), start)?;
    positive(&format!("{prefix}.duration"), duration)
}

/// Checks a list of pulses (`prefix` = `"plant.pulses"`).
pub fn validate_pulses(prefix: &str, pulses: &[ForcePulse]) -> Result<()> {
    for (i, p) in pulses.iter().enumerate() {
        p.validate(&format!("{prefix}[{i}]"))?;
    }
    Ok(())
}

/// Checks a list of slips (`prefix` = `"plant.slip"`).
pub fn validate_slips(prefix: &str, slips: &[WheelSlip]) -> Result<()> {
    for (i, s) in slips.iter().enumerate() {
        s.validate(&format!("{prefix}[{i}]"))?;
    }
    Ok(())
}

/// The time-dependent disturbances of a plant (pulses and slips that do
/// something), with what integrating them needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Disturbances {
    pulses: Vec<ForcePulse>,
    slips: Vec<WheelSlip>,
}

impl Disturbances {
    /// Keeps the pulses and slips that act (a zero force or a zero slip is dropped).
    pub fn new(pulses: &[ForcePulse], slips: &[WheelSlip]) -> Self {
        Disturbances {
            pulses: pulses.iter().filter(|p| !p.is_zero()).copied().collect(),
            slips: slips.iter().filter(|s| s.slip != 0.0).copied().collect(),
        }
    }

    /// Whether there is nothing to apply.
    pub fn is_empty(&self) -> bool {
        self.pulses.is_empty() && self.slips.is_empty()
    }

    /// The first start or end of a pulse or slip strictly inside `(a, b)`,
    /// else `b` (the integration is split there).
    pub fn next_breakpoint(&self, a: f64, b: f64) -> f64 {
        let margin = 1e-12 * (1.0 + b.abs());
        let mut next = b;
        let starts = self.pulses.iter().map(|p| (p.start, p.duration));
        let all = starts.chain(self.slips.iter().map(|s| (s.start, s.duration)));
        for (start, duration) in all {
            for t in [start, start + duration] {
                if t > a + margin && t < next - margin {
                    next = t;
                }
            }
        }
        next
    }

    /// The total generalized force of the pulses active at `t`, heading `phi`.
    pub fn generalized_force(&self, t: f64, phi: f64) -> Vector5<f64> {
        self.pulses
            .iter()
            .filter(|p| p.active(t))
            .fold(Vector5::zeros(), |f, p| f + p.generalized_force(phi))
    }

    /// The effective-radius factors `(1 - s_r, 1 - s_l)` at `t` (overlapping
    /// slips of one wheel multiply).
    pub fn wheel_factors(&self, t: f64) -> Vector2<f64> {
        let mut k = Vector2::new(1.0, 1.0);
        for s in self
            .slips
            .iter()
            .filter(|s| t >= s.start && t < s.start + s.duration)
        {
            let i = match s.wheel {
                Wheel::Right => 0,
                Wheel::Left => 1,
            };
            k[i] *= 1.0 - s.slip;
        }
        k
    }
}

/// `m` with the platform rows (0 to 2) of column `j` scaled by `k[j]`.
fn scale_platform_rows(mut m: Matrix5x2, k: &Vector2<f64>) -> Matrix5x2 {
    for j in 0..2 {
        for i in 0..3 {
            m[(i, j)] *= k[j];
        }
    }
    m
}

/// The null space `S_s(q)` with the effective-radius factors `k`.
pub fn slipping_null_space(model: &RobotModel, phi: f64, k: &Vector2<f64>) -> Matrix5x2 {
    scale_platform_rows(model.null_space(phi), k)
}

/// Right-hand side of the reduced model under the wheel torques `tau`, the
/// generalized force `force` = `F_q` of the pulses and the effective-radius
/// factors `k`:
/// `(q', nu') = (S_s nu, (S_s'MS_s)^-1 (tau + S_s' F_q - S_s'(M S_s' nu + V)))`.
pub fn derivative(
    model: &RobotModel,
    state: &RobotState,
    tau: &Vector2<f64>,
    force: &Vector5<f64>,
    k: &Vector2<f64>,
) -> (Vector5<f64>, Vector2<f64>) {
    let phi = state.phi();
    let s = slipping_null_space(model, phi, k);
    let q_dot = s * state.nu;
    let phi_dot = q_dot[2];
    let sd = scale_platform_rows(model.null_space_dot(phi, phi_dot), k);
    let m = model.inertia(phi);
    let st = s.transpose();
    let mbar = st * m * s;
    let rhs = tau + st * force - st * (m * (sd * state.nu) + model.velocity_terms(phi, phi_dot));
    (q_dot, solve2(&mbar, &rhs))
}

/// The plastic-impact velocity update when the slip factors change from
/// `old` to `new` (module docs): `nu+ = (S_new'MS_new)^-1 S_new'M S_old nu-`.
pub fn switch_constraint(
    model: &RobotModel,
    state: &RobotState,
    old: &Vector2<f64>,
    new: &Vector2<f64>,
) -> Vector2<f64> {
    let phi = state.phi();
    let m = model.inertia(phi);
    let s_new = slipping_null_space(model, phi, new);
    let q_dot = slipping_null_space(model, phi, old) * state.nu;
    let st = s_new.transpose();
    solve2(&(st * m * s_new), &(st * (m * q_dot)))
}

/// Solves the 2 x 2 system `a x = b` in closed form (`a` symmetric positive
/// definite here, so the determinant is positive).
fn solve2(a: &Matrix2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    Vector2::new(
        a[(1, 1)] * b[0] - a[(0, 1)] * b[1],
        a[(0, 0)] * b[1] - a[(1, 0)] * b[0],
    ) / det
}
