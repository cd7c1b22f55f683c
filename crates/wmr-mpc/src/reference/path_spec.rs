//! The scenario description of a path reference, `[reference] kind = "path"`.
//!
//! ```toml
//! [reference]
//! kind = "path"
//! file = "path.csv"              # or: points = [[x, y], ...] / [[t, x, y], ...]
//! # columns = ["x", "y", "speed"] # names the values of each `points` row
//!
//! [reference.limits]             # untimed paths only
//! speed = 1.0                    # m/s
//! acceleration = 0.5             # m/s^2, along the path
//! lateral_acceleration = 0.5     # m/s^2, inf for none
//! wheel_speed = 30.0             # rad/s; default none
//! smoothing = 0.2                # s, window that makes the profile C2
//! ```
//!
//! `file` is read by [`Scenario::load`](crate::scenario::Scenario::load),
//! relative to the scenario file's folder, and replaced by the points it
//! holds, so that the resolved scenario is self-contained.
//!
//! The wheel-speed limit is a planning limit of its own: the plant's
//! `wheel_speed_limit` is the motors' no-load speed, where the torque is
//! gone (a plan at that speed leaves the controller nothing to correct
//! with), and the MPC's `omega_max` is a soft limit of the tracking
//! controller, which needs a margin above the plan. The geometry it needs
//! (`r`, `b`, `d`) comes from `[robot]`, the controller's model of the
//! robot (not the plant's true parameters), and the output point from
//! `[controller.output_point]`.

use serde::ser::SerializeStruct;
use serde::{Deserialize, Serialize, Serializer};

use super::path::Path;
use super::path_table::{Column, Locator, PathTable};
use super::time_law::{check_limit_values, SpeedLimits, Start, WheelSpeedLimit};
use crate::error::{positive, Error, Result};
use crate::feedback::OutputPoint;
use crate::model::RobotParams;

/// Reads a path file for [`PathSpec::resolve`]: given the file name as
/// written, returns the name to show in errors and the file's text.
pub type ReadFile<'a> = dyn Fn(&str) -> Result<(String, String)> + 'a;

/// Where the points of a path come from.
#[derive(Clone, Debug, PartialEq)]
pub enum PathSource {
    /// `file = "..."`: a CSV file, relative to the scenario file's folder,
    /// not read yet ([`PathSpec::resolve`] reads it).
    File(String),
    /// `points = [...]` (with `columns`): the points themselves.
    Points(PathTable),
}

/// `[reference.limits]`: the limits of the time law of an untimed path.
///
/// Defaults: `speed = 1`, `acceleration = 0.5`, `lateral_acceleration =
/// 0.5`, no `wheel_speed`, `smoothing = 0.2`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PathLimits {
    /// Path speed (m/s). Default 1.
    pub speed: f64,
    /// Acceleration along the path (m/s^2). Default 0.5.
    pub acceleration: f64,
    /// Lateral (centripetal) acceleration (m/s^2), `inf` for none. Default 0.5.
    pub lateral_acceleration: f64,
    /// Wheel speed (rad/s), with the geometry of `[robot]` and the output
    /// point. Default none.
    pub wheel_speed: Option<f64>,
    /// Window of the moving average that makes the profile C2 (s). Default 0.2.
    pub smoothing: f64,
}

impl Default for PathLimits {
    fn default() -> Self {
        let d = SpeedLimits::default();
        PathLimits {
            speed: d.speed,
            acceleration: d.acceleration,
            lateral_acceleration: d.lateral_acceleration,
            wheel_speed: None,
            smoothing: d.smoothing,
        }
    }
}

impl PathLimits {
    /// The time law's limits for `robot` controlled at `point`.
    pub fn speed_limits(&self, robot: &RobotParams, point: OutputPoint) -> SpeedLimits {
        SpeedLimits {
            speed: self.speed,
            acceleration: self.acceleration,
            lateral_acceleration: self.lateral_acceleration,
            wheel_speed: self
                .wheel_speed
                .map(|w| WheelSpeedLimit::new(robot, point, w)),
            smoothing: self.smoothing,
        }
    }

    fn validate(&self) -> Result<()> {
        check_limit_values(
            "reference.limits",
            self.speed,
            self.acceleration,
            self.lateral_acceleration,
            self.smoothing,
        )?;
        if let Some(w) = self.wheel_speed {
            positive("reference.limits.wheel_speed", w)?;
        }
        Ok(())
    }
}

/// `kind = "path"`: the points and, for an untimed path, the limits.
#[derive(Clone, Debug, PartialEq)]
pub struct PathSpec {
    /// The points, or the file holding them.
    pub source: PathSource,
    /// The time law's limits: `Some` (default values when not given) for an
    /// untimed path, `None` for a timed one (which refuses them).
    pub limits: Option<PathLimits>,
}

impl Serialize for PathSpec {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("PathSpec", 3)?;
        match &self.source {
            PathSource::File(f) => st.serialize_field("file", f)?,
            PathSource::Points(t) => {
                st.serialize_field("columns", &t.columns)?;
                st.serialize_field("points", &t.rows)?;
            }
        }
        if let Some(l) = &self.limits {
            st.serialize_field("limits", l)?;
        }
        st.end()
    }
}

impl PathSpec {
    /// From the keys of `[reference]` as written (after the TOML parser):
    /// exactly one of `points` and `file`; `columns` only with `points`,
    /// else inferred from the first row (2 values `x, y`, 3 values `t, x, y`).
    pub(crate) fn from_keys(
        file: Option<String>,
        points: Option<Vec<Vec<f64>>>,
        columns: Option<Vec<Column>>,
        limits: Option<PathLimits>,
    ) -> std::result::Result<PathSpec, String> {
        let source = match (file, points) {
            (Some(_), Some(_)) => {
                return Err("reference kind `path` has both `points` and `file`: give one".into())
            }
            (None, None) => {
                return Err("reference kind `path` needs `points = [[x, y], ...]` (or \
                            `[[t, x, y], ...]`) or `file = \"path.csv\"`"
                    .into())
            }
            (Some(f), None) => {
                if columns.is_some() {
                    return Err(
                        "`columns` names the values of `points`; a `file` names its \
                                columns in its header row"
                            .into(),
                    );
                }
                PathSource::File(f)
            }
            (None, Some(rows)) => {
                let columns = match (columns, rows.first().map(Vec::len)) {
                    (Some(c), _) => c,
                    (None, Some(3)) => vec![Column::T, Column::X, Column::Y],
                    (None, Some(2) | None) => vec![Column::X, Column::Y],
                    (None, Some(n)) => {
                        return Err(format!(
                            "reference.points[0] has {n} values: rows are `[x, y]` or \
                             `[t, x, y]` (set `columns` for others, e.g. [\"x\", \"y\", \"speed\"])"
                        ))
                    }
                };
                PathSource::Points(PathTable { columns, rows })
            }
        };
        let mut spec = PathSpec { source, limits };
        spec.default_limits();
        Ok(spec)
    }

    /// Untimed points get the default limits when none are given.
    fn default_limits(&mut self) {
        if let PathSource::Points(t) = &self.source {
            if !t.is_timed() && self.limits.is_none() {
                self.limits = Some(PathLimits::default());
            }
        }
    }

    /// Reads the file of a `file` source: `read` gets the file name as
    /// written and returns the name to show in errors and the text. A
    /// points source is left as it is.
    pub fn resolve(&mut self, read: &ReadFile) -> Result<()> {
        if let PathSource::File(f) = &self.source {
            let (label, text) = read(f)?;
            self.source = PathSource::Points(PathTable::from_csv(&text, &label)?);
            self.default_limits();
        }
        Ok(())
    }

    /// Checks every value; the errors name the key (`reference.points[3][0]`).
    pub fn validate(&self) -> Result<()> {
        let table = match &self.source {
            PathSource::File(f) => {
                return Err(Error::invalid(
                    "reference.file",
                    format!("{f:?}"),
                    "is read by Scenario::load, relative to the scenario file \
                     (Scenario::from_toml has no folder to read it from)",
                ))
            }
            PathSource::Points(t) => t,
        };
        table.check(Locator::Inline)?;
        match (table.is_timed(), &self.limits) {
            (true, Some(_)) => Err(Error::Inconsistent {
                fields: "reference.limits, reference.columns".into(),
                reason: "the path is timed (a `t` column): it is followed at its times, and \
                         `[reference.limits]` is for untimed paths only"
                    .into(),
            }),
            (true, None) => {
                let (speed, acceleration) = timed_scale(table);
                super::spec::motion_scale("reference.points", speed, acceleration)
            }
            (false, None) => Err(Error::Inconsistent {
                fields: "reference.limits".into(),
                reason: "an untimed path needs its limits".into(),
            }),
            (false, Some(l)) => {
                l.validate()?;
                let lateral = if l.lateral_acceleration.is_finite() {
                    l.lateral_acceleration
                } else {
                    l.speed * l.speed
                };
                super::spec::motion_scale("reference.limits", l.speed, l.acceleration.max(lateral))
            }
        }
    }

    /// Builds the path (after [`validate`](Self::validate)) for `robot`
    /// controlled at `point` (the wheel-speed limit needs them), its time law
    /// (if untimed) from `start`.
    pub fn build(&self, robot: &RobotParams, point: OutputPoint, start: Start) -> Result<Path> {
        self.validate()?;
        let PathSource::Points(table) = &self.source else {
            unreachable!("validate refuses an unread file");
        };
        let limits = self.limits.unwrap_or_default().speed_limits(robot, point);
        table.to_path(&limits, start)
    }
}

/// Bounds of the speed and acceleration of a timed table's points: the
/// chord speeds and their divided differences (the spline's are of the same
/// size).
fn timed_scale(table: &PathTable) -> (f64, f64) {
    let (t, x, y) = (
        table.column(Column::T).unwrap_or_default(),
        table.column(Column::X).unwrap_or_default(),
        table.column(Column::Y).unwrap_or_default(),
    );
    let v: Vec<(f64, f64)> = (1..t.len())
        .map(|i| {
            let dt = t[i] - t[i - 1];
            ((x[i] - x[i - 1]) / dt, (y[i] - y[i - 1]) / dt)
        })
        .collect();
    let speed = v.iter().map(|&(a, b)| a.hypot(b)).fold(0.0, f64::max);
    let acceleration = (1..v.len())
        .map(|i| {
            let dt = 0.5 * (t[i + 1] - t[i - 1]);
            (v[i].0 - v[i - 1].0).hypot(v[i].1 - v[i - 1].1) / dt
        })
        .fold(0.0, f64::max);
    (speed, acceleration)
}
