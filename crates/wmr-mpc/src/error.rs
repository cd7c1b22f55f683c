//! The crate's one error type: misuse and bad input. Outcomes of a run
//! (a QP at its iteration cap, a diverging robot) are status values, not errors.

use crate::qp::QpError;

/// Everything that can be wrong with the inputs of the library.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting has a value outside its range (negative mass, NaN, `N = 0`, ...).
    #[error("{field} = {value}: {reason}")]
    InvalidValue {
        /// Dotted path of the setting, as in the scenario file (`robot.m_c`).
        field: String,
        /// The value as given.
        value: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// The output point lies on (or too near) the wheel axle, where the
    /// decoupling matrix is singular.
    #[error(
        "output point x_r = {x_r} with d = {d} puts the point {offset} m from the wheel axle: \
         the decoupling matrix is singular (|d + x_r| must be at least {min} m)"
    )]
    SingularOutputPoint {
        /// Body-frame forward offset of the output point from the centre of mass.
        x_r: f64,
        /// Distance of the centre of mass ahead of the axle.
        d: f64,
        /// `d + x_r`.
        offset: f64,
        /// The smallest accepted `|d + x_r|`.
        min: f64,
    },
    /// Settings that are each valid but do not fit together.
    #[error("{fields}: {reason}")]
    Inconsistent {
        /// The settings involved.
        fields: String,
        /// Why they do not fit together.
        reason: String,
    },
    /// A controller's command is not finite (it diverged on its input).
    #[error("controller {controller} gave a command that is not finite at t = {t} s")]
    NonFiniteCommand {
        /// The controller's name.
        controller: &'static str,
        /// Time of the call (s).
        t: f64,
    },
    /// The scenario text could not be parsed.
    #[error("{0}")]
    Parse(String),
    /// A file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file, as given.
        path: String,
        /// What went wrong (the system's message).
        reason: String,
    },
    /// A file that a setting names (a scenario's path file, `reference.file`)
    /// could not be read. The message is that of [`Error::InvalidValue`]
    /// for the setting, with the file and the system's message.
    #[error("{field} = {value}: cannot read {path}: {reason}")]
    FileUnreadable {
        /// Dotted path of the setting (`reference.file`, `reference.replan[1].file`).
        field: String,
        /// The setting's value as written (quoted).
        value: String,
        /// The file as shown to the user (relative to the scenario file's folder).
        path: String,
        /// The kind of the I/O error, for callers that tell causes apart
        /// (a missing file, a folder, a file that is not UTF-8 text).
        kind: std::io::ErrorKind,
        /// What went wrong (the system's message).
        reason: String,
    },
    /// A QP backend refused its set-up data.
    #[error("QP set-up failed: {0}")]
    Qp(#[from] QpError),
}

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Shorthand for [`Error::InvalidValue`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Error::InvalidValue {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, value, "must be positive and finite"))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            value,
            "must be non-negative and finite",
        ))
    }
}

/// Largest accepted distance from the origin of a position (each
/// coordinate of an initial pose, a reference's centre or start point) and
/// largest accepted length (a reference's radius, amplitude or side, the
/// output point's offset), in metres: 1000 km, beyond any tracking
/// scenario. Within it the tracking error stays below a few 10^6 m, so its
/// square and its integrals over the longest accepted run stay finite, and
/// positions keep a resolution of about 1e-10 m in `f64`.
pub const MAX_POSITION: f64 = 1e6;

/// Largest accepted external force (N) and yaw torque (N m) of a push on
/// the platform: a meganewton, beyond any collision a robot survives.
/// Larger finite pushes moved a 30 kg robot beyond 1e150 m, where the
/// squared tracking error overflows while the state is still finite.
pub const MAX_PUSH: f64 = 1e6;

/// `value` as a message shows it: in exponent form when very large or
/// small (`1e308`, not its 309 digits).
pub(crate) fn number(value: f64) -> String {
    let a = value.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a) {
        format!("{value:e}")
    } else {
        value.to_string()
    }
}

/// Checks that `value` is finite with `|value| <= max`; `unit` is the unit
/// of `max` in the message.
pub(crate) fn within(field: &str, value: f64, max: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value.abs() <= max {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            number(value),
            format!("must be finite and within +-{max:e} {unit}"),
        ))
    }
}

/// Checks that `value` is a position coordinate within [`MAX_POSITION`].
pub(crate) fn position(field: &str, value: f64) -> Result<()> {
    within(field, value, MAX_POSITION, "m")
}

/// Checks that `value` is a positive length of at most [`MAX_POSITION`].
#[cfg_attr(not(feature = "scenario"), allow(dead_code))]
pub(crate) fn length(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= MAX_POSITION {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            number(value),
            format!("must be positive and at most {MAX_POSITION:e} m"),
        ))
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(field, value, "must be finite"))
    }
}
