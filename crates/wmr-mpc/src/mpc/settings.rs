//! Settings of the feedback-linearization MPC.

use super::limits::{ConstraintMode, Limits};
use super::observer::ObserverSettings;
use crate::error::{non_negative, positive, Error, Result};

/// Which cost the MPC minimizes (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Formulation {
    /// MPC on the error system `e = y - y*`, input `u~ = v - y*''`, the
    /// reference known over the horizon. Default.
    #[default]
    Error,
    /// Eq. (24) of the paper as printed: output error plus the whole input
    /// `v` penalized. Kept to show why it fails on a circle.
    Literal,
}

/// QP backend used by the MPC.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SolverKind {
    /// The project's dense dual active-set solver: exact, warm-started,
    /// allocation-free. Default.
    #[default]
    DualActiveSet,
    /// The interior-point solver Clarabel (the reference; allocates, no warm start).
    Clarabel,
}

/// Lower and upper bound of one axis, `[min, max]`.
pub type Interval = [f64; 2];

/// Box bounds on the two output axes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AxisBounds {
    /// Bounds on the x axis `[min, max]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub x: Interval,
    /// Bounds on the y axis `[min, max]`.
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::fixed_array::exact")
    )]
    pub y: Interval,
}

impl AxisBounds {
    /// Bounds of axis `i` (0 = x, 1 = y).
    pub fn axis(&self, i: usize) -> Interval {
        if i == 0 {
            self.x
        } else {
            self.y
        }
    }

    fn validate(&self, field: &str) -> Result<()> {
        for (name, b) in [("x", self.x), ("y", self.y)] {
            if b[0].is_nan() || b[1].is_nan() || b[0] >= b[1] {
                return Err(Error::invalid(
                    format!("{field}.{name}"),
                    format!("[{}, {}]", b[0], b[1]),
                    "must be [min, max] with min < max (infinite allowed, NaN not)",
                ));
            }
        }
        Ok(())
    }
}

/// Settings of the MPC on the two double integrators.
///
/// Defaults: `N = 20`, `h = 0.05 s`, `q_pos = 0.1`, `q_vel = 0`, `r = 1` (the
/// paper's weights), terminal weight from the Riccati equation, the `error`
/// formulation, `|v| <= 3 m/s^2` per axis, no output bounds, soft-row penalty
/// `1e4 s + 1/2 10 s^2`, the dual active-set solver, `constraint_mode =
/// "box"` with no wheel limits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct MpcSettings {
    /// Prediction horizon `N` (steps). Default 20.
    pub horizon: usize,
    /// Control period `h` (s). Default 0.05.
    pub dt: f64,
    /// Weight on the squared position error. Default 0.1.
    pub q_pos: f64,
    /// Weight on the squared velocity error. Default 0.
    pub q_vel: f64,
    /// Weight on the squared input. Default 1.
    pub r: f64,
    /// Terminal weight from the discrete algebraic Riccati equation (else the
    /// stage weight). Default true.
    pub terminal: bool,
    /// Cost formulation. Default `error`.
    pub formulation: Formulation,
    /// Bound on each component of the commanded output acceleration `|v_i|`
    /// (m/s^2), hard. Default 3.
    pub a_max: f64,
    /// Optional box on the output position (m), soft. Default none.
    pub position_bounds: Option<AxisBounds>,
    /// Optional box on the output velocity (m/s), soft. Default none.
    pub velocity_bounds: Option<AxisBounds>,
    /// Linear (exact) penalty on the slack of a soft row. Default 1e4.
    pub soft_linear: f64,
    /// Quadratic penalty on the slack of a soft row. Default 10.
    pub soft_quadratic: f64,
    /// QP backend. Default `dual-active-set`.
    pub solver: SolverKind,
    /// State and disturbance observer (not in the paper; see
    /// [`observer`](super::observer)). Default none.
    pub observer: Option<ObserverSettings>,
    /// How the inputs are bounded: `box` (the paper's per-axis `a_max`) or
    /// `wheel` (one coupled QP with the rows of `limits`; `a_max` is then not
    /// used). Default `box`.
    pub constraint_mode: ConstraintMode,
    /// Wheel and body limits of `constraint_mode = "wheel"` (the table
    /// `[controller.mpc.limits]`). Default none set.
    pub limits: Limits,
}

/// Largest accepted horizon: the dense QP grows as `N^2` memory and `N^3` set-up.
pub const MAX_HORIZON: usize = 500;

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            horizon: 20,
            dt: 0.05,
            q_pos: 0.1,
            q_vel: 0.0,
            r: 1.0,
            terminal: true,
            formulation: Formulation::Error,
            a_max: 3.0,
            position_bounds: None,
            velocity_bounds: None,
            soft_linear: 1e4,
            soft_quadratic: 10.0,
            solver: SolverKind::DualActiveSet,
            observer: None,
            constraint_mode: ConstraintMode::Box,
            limits: Limits::default(),
        }
    }
}

impl MpcSettings {
    /// The paper's controller with weights tuned on the bench's criterion
    /// (the criterion every controller was tuned on: docs/tuning.md), found
    /// by `wmr-mpc tune --controller fl-mpc-tuned --budget 200` on the
    /// tuning scenarios [`crate::tuning::SCENARIOS`]:
    /// `q_pos = 3162, q_vel = 2.15`, everything else as
    /// [`MpcSettings::default`]. Stiffer weights gain less than 1 % (the
    /// bound `a_max` then decides the transient), so the softest setting
    /// within 1 % of the best is the one shipped.
    pub fn tuned() -> Self {
        MpcSettings {
            // wmr-mpc tune --controller fl-mpc-tuned --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml)
            q_pos: 3162.2776601683795,
            q_vel: 2.1544346900318834,
            ..MpcSettings::default()
        }
    }

    /// Checks every value; `prefix` is the settings path used in messages.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(Error::invalid(
                f("horizon"),
                self.horizon,
                format!("must be between 1 and {MAX_HORIZON}"),
            ));
        }
        positive(&f("dt"), self.dt)?;
        non_negative(&f("q_pos"), self.q_pos)?;
        non_negative(&f("q_vel"), self.q_vel)?;
        positive(&f("r"), self.r)?;
        positive(&f("a_max"), self.a_max)?;
        positive(&f("soft_linear"), self.soft_linear)?;
        non_negative(&f("soft_quadratic"), self.soft_quadratic)?;
        if let Some(b) = &self.position_bounds {
            b.validate(&f("position_bounds"))?;
        }
        if let Some(b) = &self.velocity_bounds {
            b.validate(&f("velocity_bounds"))?;
        }
        if let Some(o) = &self.observer {
            o.validate(&f("observer"))?;
        }
        self.limits.validate(&f("limits"))?;
        self.validate_mode(prefix)?;
        Ok(())
    }
}

impl MpcSettings {
    /// Checks that `constraint_mode` and the settings it uses fit together.
    fn validate_mode(&self, prefix: &str) -> Result<()> {
        let f = |names: &[&str]| {
            names
                .iter()
                .map(|n| format!("{prefix}.{n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let inconsistent = |names: &[&str], reason: &str| {
            Err(Error::Inconsistent {
                fields: f(names),
                reason: reason.into(),
            })
        };
        match self.constraint_mode {
            ConstraintMode::Box if !self.limits.is_empty() => inconsistent(
                &["constraint_mode", "limits"],
                "limits are used only with constraint_mode = \"wheel\" (the mode is \"box\")",
            ),
            ConstraintMode::Wheel if self.limits.is_empty() => inconsistent(
                &["constraint_mode", "limits"],
                "constraint_mode = \"wheel\" needs at least one of limits.tau_max, omega_max, \
                 v_max, w_max, acc_max, alpha_max",
            ),
            ConstraintMode::Wheel
                if self.position_bounds.is_some() || self.velocity_bounds.is_some() =>
            {
                inconsistent(
                    &["constraint_mode", "position_bounds", "velocity_bounds"],
                    "the output boxes are not supported with constraint_mode = \"wheel\"",
                )
            }
            ConstraintMode::Wheel if self.formulation != Formulation::Error => inconsistent(
                &["constraint_mode", "formulation"],
                "constraint_mode = \"wheel\" needs formulation = \"error\"",
            ),
            _ => Ok(()),
        }
    }
}
