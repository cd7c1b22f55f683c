//! Physical parameters of the differential-drive robot.

use crate::error::{positive, Error, Result};

/// How the mass coupling between translation and rotation is modelled: the
/// coefficient `kappa` in `M13 = kappa sin(phi)`, `M23 = -kappa cos(phi)` and
/// in the velocity terms `V = [kappa phi'^2 cos(phi), kappa phi'^2 sin(phi), 0, 0, 0]`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Coupling {
    /// `kappa = 2 m_w d`: derived from the kinetic energy with `(x_c, y_c)` at
    /// the platform's centre of mass, as the constraints (2) define it. Default.
    #[default]
    Derived,
    /// `kappa = m_c d`: the value written in much of the literature (and, as
    /// `m_r d`, in the paper). It does not match the constraint equations; kept
    /// to reproduce published simulations.
    Literature,
}

/// Robot parameters in SI units (kg, m, kg m^2).
///
/// The defaults are a parameter set used for this model in the literature
/// (the robot of Fierro & Lewis (1997) and the many papers that reuse it):
/// `b = 0.75, d = 0.3, r = 0.15, m_c = 30, m_w = 1, I_c = 15.625,
/// I_w = 0.005, I_m = 0.0025`, coupling [`Coupling::Derived`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct RobotParams {
    /// Platform mass without wheels and motors `m_c` (kg). Default 30.
    pub m_c: f64,
    /// Mass of each wheel with its motor `m_w` (kg). Default 1.
    pub m_w: f64,
    /// Platform moment of inertia about the vertical axis through its centre
    /// of mass `I_c` (kg m^2). Default 15.625.
    pub i_c: f64,
    /// Moment of inertia of each wheel with its motor about the wheel axle
    /// `I_w` (kg m^2). Default 0.005.
    pub i_w: f64,
    /// Moment of inertia of each wheel with its motor about a wheel diameter
    /// `I_m` (kg m^2). Default 0.0025.
    pub i_m: f64,
    /// Half the distance between the wheels `b` (m). Default 0.75.
    pub b: f64,
    /// Wheel radius `r` (m). Default 0.15.
    pub r: f64,
    /// Distance of the centre of mass `P_c` ahead of the axle midpoint `P_0`
    /// along the body x axis `d` (m; may be zero or negative). Default 0.3.
    pub d: f64,
    /// Model of the translation-rotation mass coupling. Default `derived`.
    pub coupling: Coupling,
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            m_c: 30.0,
            m_w: 1.0,
            i_c: 15.625,
            i_w: 0.005,
            i_m: 0.0025,
            b: 0.75,
            r: 0.15,
            d: 0.3,
            coupling: Coupling::Derived,
        }
    }
}

impl RobotParams {
    /// Total mass `m = m_c + 2 m_w`.
    pub fn mass(&self) -> f64 {
        self.m_c + 2.0 * self.m_w
    }

    /// Total rotational inertia about `P_c`: `I = I_c + 2 m_w (d^2 + b^2) + 2 I_m`.
    pub fn inertia(&self) -> f64 {
        self.i_c + 2.0 * self.m_w * (self.d * self.d + self.b * self.b) + 2.0 * self.i_m
    }

    /// The coupling coefficient `kappa` (kg m) of [`Coupling`].
    pub fn coupling_coefficient(&self) -> f64 {
        match self.coupling {
            Coupling::Derived => 2.0 * self.m_w * self.d,
            Coupling::Literature => self.m_c * self.d,
        }
    }

    /// `c = r / (2 b)`, the factor of the null-space matrix `S`.
    pub fn c(&self) -> f64 {
        self.r / (2.0 * self.b)
    }

    /// Checks every value; `prefix` is the settings path used in messages
    /// (e.g. `"robot"`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        positive(&f("m_c"), self.m_c)?;
        positive(&f("m_w"), self.m_w)?;
        positive(&f("i_c"), self.i_c)?;
        positive(&f("i_w"), self.i_w)?;
        positive(&f("i_m"), self.i_m)?;
        positive(&f("b"), self.b)?;
        positive(&f("r"), self.r)?;
        if !self.d.is_finite() {
            return Err(Error::invalid(f("d"), self.d, "must be finite"));
        }
        // The 3x3 platform block of M must be positive definite: I > kappa^2 / m.
        let kappa = self.coupling_coefficient();
        if self.inertia() <= kappa * kappa / self.mass() {
            return Err(Error::Inconsistent {
                // Every parameter of I, kappa and m: any of them can break it.
                fields: ["m_c", "m_w", "i_c", "i_m", "b", "d", "coupling"]
                    .map(|k| format!("{prefix}.{k}"))
                    .join(", "),
                reason: format!(
                    "inertia matrix M is not positive definite (I = {} <= kappa^2/m = {})",
                    self.inertia(),
                    kappa * kappa / self.mass()
                ),
            });
        }
        // Positive definite in exact arithmetic is not enough: with values
        // far apart in scale `S'MS` rounds to a singular (or overflowing)
        // matrix, and the model cannot be inverted.
        let mbar = super::RobotModel::reduced_mass_of(self);
        let det = mbar[(0, 0)] * mbar[(1, 1)] - mbar[(0, 1)] * mbar[(1, 0)];
        let inverse_ok = mbar
            .try_inverse()
            .is_some_and(|inv| inv.iter().all(|x| x.is_finite()));
        if !(inverse_ok && det > 1e-12 * mbar[(0, 0)] * mbar[(1, 1)]) {
            return Err(Error::Inconsistent {
                fields: ["m_c", "m_w", "i_c", "i_w", "i_m", "b", "r", "d", "coupling"]
                    .map(|k| format!("{prefix}.{k}"))
                    .join(", "),
                reason: format!(
                    "the reduced inertia matrix S'MS = {:?} is singular in floating point \
                     (the parameters differ too much in scale)",
                    [[mbar[(0, 0)], mbar[(0, 1)]], [mbar[(1, 0)], mbar[(1, 1)]]]
                ),
            });
        }
        Ok(())
    }
}
