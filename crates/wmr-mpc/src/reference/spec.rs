//! The serde description of a reference, as written in scenario files.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::path_spec::{PathLimits, PathSpec, ReadFile};
use super::path_table::Column;
use super::time_law::Start;
use super::{Circle, FigureEight, Lemniscate, Line, Reference, RoundedSquare, TwoCircles};
use crate::error::{finite, length, position, positive, Error, Result};
use crate::feedback::OutputPoint;
use crate::model::RobotParams;

/// A reference trajectory as a scenario names it (`kind = "circle"`, ...).
///
/// [`validate`](Self::validate) accepts centres and start points with
/// coordinates within +-[`MAX_POSITION`](crate::error::MAX_POSITION) and
/// radii, amplitudes and sides up to it, so that the tracking error of a
/// run stays finite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", try_from = "RawReference")]
#[non_exhaustive]
pub enum ReferenceSpec {
    /// [`Circle`]; the paper's is radius 2, rate 1, centre the origin.
    Circle {
        /// Centre (m). Default `[0, 0]`.
        center: [f64; 2],
        /// Radius (m). Default 2.
        radius: f64,
        /// Angular rate (rad/s). Default 1.
        rate: f64,
        /// Angle at `t = 0` (rad). Default 0.
        phase: f64,
    },
    /// [`FigureEight`].
    FigureEight {
        /// Centre (m). Default `[0, 0]`.
        center: [f64; 2],
        /// Half width (m). Default 2.
        amplitude_x: f64,
        /// Loop height (m). Default 2.
        amplitude_y: f64,
        /// Rate (rad/s). Default 0.5.
        rate: f64,
    },
    /// [`Line`].
    Line {
        /// Position at `t = 0` (m). Default `[0, 0]`.
        start: [f64; 2],
        /// Velocity (m/s). Default `[1, 0]`.
        velocity: [f64; 2],
    },
    /// [`Lemniscate`] of Bernoulli.
    Lemniscate {
        /// Centre (m). Default `[0, 0]`.
        center: [f64; 2],
        /// Half width (m). Default 2.5.
        amplitude: f64,
        /// Rate (rad/s). Default 0.5.
        rate: f64,
    },
    /// [`TwoCircles`]: figure-eight of two tangent circles.
    TwoCircles {
        /// Radius of each circle (m). Default 2.
        radius: f64,
        /// Angular rate (rad/s). Default 0.5.
        rate: f64,
    },
    /// [`RoundedSquare`].
    RoundedSquare {
        /// Centre (m). Default `[0, 0]`.
        center: [f64; 2],
        /// Straight side length (m). Default 3.
        side: f64,
        /// Corner radius (m). Default 0.5.
        corner_radius: f64,
        /// Speed along the path (m/s). Default 1.
        speed: f64,
    },
    /// A [`Path`](super::Path) through sampled points: timed (`t, x, y`) or
    /// untimed (`x, y`, optional `speed` caps) with a time law under
    /// `[reference.limits]` ([`PathSpec`]).
    Path(PathSpec),
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn half() -> f64 {
    0.5
}
fn two_and_half() -> f64 {
    2.5
}
fn three() -> f64 {
    3.0
}
fn unit_x() -> [f64; 2] {
    [1.0, 0.0]
}

/// The kinds of [`ReferenceSpec`], as the `kind` key names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum RawKind {
    Circle,
    FigureEight,
    Line,
    Lemniscate,
    TwoCircles,
    RoundedSquare,
    Path,
}

/// The `[reference]` table as written: the keys of every kind. Read as a
/// plain struct so that the TOML parser reports a wrong type or length at
/// its key, with the key's line (an internally tagged enum loses the key);
/// the conversion to [`ReferenceSpec`] refuses the keys the kind does not
/// have and fills in the defaults.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawReference {
    kind: RawKind,
    /// `[[reference.replan]]` entries only: when the plan takes over (s).
    pub(super) at: Option<f64>,
    /// `[[reference.replan]]`: the plans that replace this one.
    pub(super) replan: Option<Vec<RawReference>>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    center: Option<[f64; 2]>,
    radius: Option<f64>,
    rate: Option<f64>,
    phase: Option<f64>,
    amplitude_x: Option<f64>,
    amplitude_y: Option<f64>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    start: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    velocity: Option<[f64; 2]>,
    amplitude: Option<f64>,
    side: Option<f64>,
    corner_radius: Option<f64>,
    speed: Option<f64>,
    file: Option<String>,
    points: Option<Vec<Vec<f64>>>,
    columns: Option<Vec<Column>>,
    limits: Option<PathLimits>,
}

impl RawReference {
    /// The keys given besides `kind`, with their names.
    fn given(&self) -> [(&'static str, bool); 16] {
        [
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("rate", self.rate.is_some()),
            ("phase", self.phase.is_some()),
            ("amplitude_x", self.amplitude_x.is_some()),
            ("amplitude_y", self.amplitude_y.is_some()),
            ("start", self.start.is_some()),
            ("velocity", self.velocity.is_some()),
            ("amplitude", self.amplitude.is_some()),
            ("side", self.side.is_some()),
            ("corner_radius", self.corner_radius.is_some()),
            ("speed", self.speed.is_some()),
            ("file", self.file.is_some()),
            ("points", self.points.is_some()),
            ("columns", self.columns.is_some()),
            ("limits", self.limits.is_some()),
        ]
    }
}

impl TryFrom<RawReference> for ReferenceSpec {
    type Error = String;

    fn try_from(raw: RawReference) -> std::result::Result<Self, String> {
        if raw.at.is_some() {
            return Err(
                "`at` belongs to a `[[reference.replan]]` entry, not to `[reference]`".into(),
            );
        }
        if raw.replan.is_some() {
            return Err("a `[[reference.replan]]` entry cannot hold replans of its own".into());
        }
        let (name, keys): (&str, &[&str]) = match raw.kind {
            RawKind::Circle => ("circle", &["center", "radius", "rate", "phase"]),
            RawKind::FigureEight => (
                "figure-eight",
                &["center", "amplitude_x", "amplitude_y", "rate"],
            ),
            RawKind::Line => ("line", &["start", "velocity"]),
            RawKind::Lemniscate => ("lemniscate", &["center", "amplitude", "rate"]),
            RawKind::TwoCircles => ("two-circles", &["radius", "rate"]),
            RawKind::RoundedSquare => (
                "rounded-square",
                &["center", "side", "corner_radius", "speed"],
            ),
            RawKind::Path => ("path", &["file", "points", "columns", "limits"]),
        };
        if let Some((key, _)) = raw
            .given()
            .into_iter()
            .find(|&(key, given)| given && !keys.contains(&key))
        {
            let expected: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
            return Err(format!(
                "unknown field `{key}` for reference kind `{name}`, expected one of `kind`, {}",
                expected.join(", ")
            ));
        }
        let center = raw.center.unwrap_or_default();
        Ok(match raw.kind {
            RawKind::Circle => ReferenceSpec::Circle {
                center,
                radius: raw.radius.unwrap_or_else(two),
                rate: raw.rate.unwrap_or_else(one),
                phase: raw.phase.unwrap_or_default(),
            },
            RawKind::FigureEight => ReferenceSpec::FigureEight {
                center,
                amplitude_x: raw.amplitude_x.unwrap_or_else(two),
                amplitude_y: raw.amplitude_y.unwrap_or_else(two),
                rate: raw.rate.unwrap_or_else(half),
            },
            RawKind::Line => ReferenceSpec::Line {
                start: raw.start.unwrap_or_default(),
                velocity: raw.velocity.unwrap_or_else(unit_x),
            },
            RawKind::Lemniscate => ReferenceSpec::Lemniscate {
                center,
                amplitude: raw.amplitude.unwrap_or_else(two_and_half),
                rate: raw.rate.unwrap_or_else(half),
            },
            RawKind::TwoCircles => ReferenceSpec::TwoCircles {
                radius: raw.radius.unwrap_or_else(two),
                rate: raw.rate.unwrap_or_else(half),
            },
            RawKind::RoundedSquare => ReferenceSpec::RoundedSquare {
                center,
                side: raw.side.unwrap_or_else(three),
                corner_radius: raw.corner_radius.unwrap_or_else(half),
                speed: raw.speed.unwrap_or_else(one),
            },
            RawKind::Path => ReferenceSpec::Path(PathSpec::from_keys(
                raw.file,
                raw.points,
                raw.columns,
                raw.limits,
            )?),
        })
    }
}

impl Default for ReferenceSpec {
    /// The paper's circle `(2 cos t, 2 sin t)`.
    fn default() -> Self {
        ReferenceSpec::Circle {
            center: [0.0, 0.0],
            radius: 2.0,
            rate: 1.0,
            phase: 0.0,
        }
    }
}

fn finite2(field: &str, v: [f64; 2]) -> Result<()> {
    finite(&format!("{field}[0]"), v[0])?;
    finite(&format!("{field}[1]"), v[1])
}

/// A point within [`MAX_POSITION`](crate::error::MAX_POSITION).
fn position2(field: &str, v: [f64; 2]) -> Result<()> {
    position(&format!("{field}[0]"), v[0])?;
    position(&format!("{field}[1]"), v[1])
}

fn nonzero_rate(field: &str, rate: f64) -> Result<()> {
    if rate.is_finite() && rate != 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, rate, "must be finite and non-zero"))
    }
}

/// Largest accepted speed (m/s) and acceleration (m/s^2) scale of a
/// reference: far beyond any robot, and small enough that the controllers'
/// arithmetic on them (squares, products with weights) stays finite.
pub const MAX_MOTION_SCALE: f64 = 1e100;

/// Checks that a reference of speed scale `speed` and acceleration scale
/// `acceleration` (bounds of `|y*'|`, `|y*''|`) stays within
/// [`MAX_MOTION_SCALE`]; `fields` are the settings that set them.
pub(super) fn motion_scale(fields: &str, speed: f64, acceleration: f64) -> Result<()> {
    if speed <= MAX_MOTION_SCALE && acceleration <= MAX_MOTION_SCALE {
        return Ok(());
    }
    Err(Error::Inconsistent {
        fields: fields.into(),
        reason: format!(
            "the reference's speed reaches {speed:e} m/s and its acceleration \
             {acceleration:e} m/s^2; both must be at most {MAX_MOTION_SCALE:e}"
        ),
    })
}

impl ReferenceSpec {
    /// Checks every value.
    pub fn validate(&self) -> Result<()> {
        if let ReferenceSpec::Path(p) = self {
            return p.validate();
        }
        self.validate_values()?;
        // Bounds of the speed and the acceleration of each shape.
        match *self {
            ReferenceSpec::Circle { radius, rate, .. } => motion_scale(
                "reference.radius, reference.rate",
                radius * rate.abs(),
                radius * rate * rate,
            ),
            ReferenceSpec::FigureEight {
                amplitude_x,
                amplitude_y,
                rate,
                ..
            } => motion_scale(
                "reference.amplitude_x, reference.amplitude_y, reference.rate",
                (amplitude_x + amplitude_y) * rate.abs(),
                (amplitude_x + 2.0 * amplitude_y) * rate * rate,
            ),
            ReferenceSpec::Line { velocity, .. } => {
                motion_scale("reference.velocity", velocity[0].hypot(velocity[1]), 0.0)
            }
            // The lemniscate's speed is at most A w, its acceleration 3 A w^2.
            ReferenceSpec::Lemniscate {
                amplitude, rate, ..
            } => motion_scale(
                "reference.amplitude, reference.rate",
                amplitude * rate.abs(),
                3.0 * amplitude * rate * rate,
            ),
            ReferenceSpec::TwoCircles { radius, rate } => motion_scale(
                "reference.radius, reference.rate",
                radius * rate,
                radius * rate * rate,
            ),
            ReferenceSpec::RoundedSquare {
                corner_radius,
                speed,
                ..
            } => motion_scale(
                "reference.corner_radius, reference.speed",
                speed,
                speed * speed / corner_radius,
            ),
            ReferenceSpec::Path(_) => Ok(()),
        }
    }

    /// Checks each value on its own.
    fn validate_values(&self) -> Result<()> {
        match *self {
            ReferenceSpec::Circle {
                center,
                radius,
                rate,
                phase,
            } => {
                position2("reference.center", center)?;
                length("reference.radius", radius)?;
                nonzero_rate("reference.rate", rate)?;
                finite("reference.phase", phase)
            }
            ReferenceSpec::FigureEight {
                center,
                amplitude_x,
                amplitude_y,
                rate,
            } => {
                position2("reference.center", center)?;
                length("reference.amplitude_x", amplitude_x)?;
                length("reference.amplitude_y", amplitude_y)?;
                nonzero_rate("reference.rate", rate)
            }
            ReferenceSpec::Line { start, velocity } => {
                position2("reference.start", start)?;
                finite2("reference.velocity", velocity)
            }
            ReferenceSpec::Lemniscate {
                center,
                amplitude,
                rate,
            } => {
                position2("reference.center", center)?;
                length("reference.amplitude", amplitude)?;
                nonzero_rate("reference.rate", rate)
            }
            ReferenceSpec::TwoCircles { radius, rate } => {
                length("reference.radius", radius)?;
                positive("reference.rate", rate)
            }
            ReferenceSpec::RoundedSquare {
                center,
                side,
                corner_radius,
                speed,
            } => {
                position2("reference.center", center)?;
                length("reference.side", side)?;
                length("reference.corner_radius", corner_radius)?;
                positive("reference.speed", speed)
            }
            ReferenceSpec::Path(_) => Ok(()),
        }
    }

    /// Builds the trajectory (after [`validate`](Self::validate)) for
    /// `robot` controlled at `point`: a path's wheel-speed limit needs the
    /// geometry (the analytic shapes do not use it).
    pub fn build(&self, robot: &RobotParams, point: OutputPoint) -> Result<Box<dyn Reference>> {
        self.build_from(robot, point, Start::default())
    }

    /// [`build`](Self::build) with the time law of an untimed path starting
    /// at `start` (a plan that takes over during a run); the other kinds
    /// ignore `start` (their time is the run's).
    pub fn build_from(
        &self,
        robot: &RobotParams,
        point: OutputPoint,
        start: Start,
    ) -> Result<Box<dyn Reference>> {
        self.validate()?;
        let v = |a: [f64; 2]| Vector2::new(a[0], a[1]);
        Ok(match *self {
            ReferenceSpec::Circle {
                center,
                radius,
                rate,
                phase,
            } => Box::new(Circle {
                center: v(center),
                radius,
                rate,
                phase,
            }),
            ReferenceSpec::FigureEight {
                center,
                amplitude_x,
                amplitude_y,
                rate,
            } => Box::new(FigureEight {
                center: v(center),
                amplitude_x,
                amplitude_y,
                rate,
            }),
            ReferenceSpec::Line { start, velocity } => Box::new(Line {
                start: v(start),
                velocity: v(velocity),
            }),
            ReferenceSpec::Lemniscate {
                center,
                amplitude,
                rate,
            } => Box::new(Lemniscate {
                center: v(center),
                amplitude,
                rate,
            }),
            ReferenceSpec::TwoCircles { radius, rate } => Box::new(TwoCircles { radius, rate }),
            ReferenceSpec::RoundedSquare {
                center,
                side,
                corner_radius,
                speed,
            } => Box::new(RoundedSquare {
                center: v(center),
                side,
                corner_radius,
                speed,
            }),
            ReferenceSpec::Path(ref p) => Box::new(p.build(robot, point, start)?),
        })
    }

    /// Reads the CSV file of a path given as `file` (see [`PathSpec::resolve`]);
    /// other references are left as they are.
    pub fn resolve(&mut self, read: &ReadFile) -> Result<()> {
        match self {
            ReferenceSpec::Path(p) => p.resolve(read),
            _ => Ok(()),
        }
    }
}
