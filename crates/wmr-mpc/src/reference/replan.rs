//! `[reference]` with its replans: the reference a run starts with and the
//! plans that replace it at given times, as a planner's new plan replaces
//! the old one on a robot.
//!
//! ```toml
//! [reference]
//! kind = "circle"
//!
//! [[reference.replan]]
//! at = 12.0                      # s: the plan takes over at the first step at or after it
//! kind = "path"
//! points = [[0.0, 2.0], [-1.0, 3.0], [-3.0, 3.0]]
//! ```
//!
//! A replan entry is any reference (`kind` and its keys) plus `at`. An
//! untimed path's time law starts at the step's time with the speed the old
//! reference has then (so the reference's speed is continuous), lowered to
//! the fastest speed the new path can start with if it cannot take that one
//! (bisection on the start speed; a path can always start at rest). A timed
//! path or an analytic shape is followed at the run's time. The controller
//! is not reset ([`Tracker::set_reference`](crate::control::Tracker::set_reference)):
//! it follows the new plan from the measured state.

use serde::{Deserialize, Serialize};

use super::spec::{RawReference, ReferenceSpec};
use super::{PathSource, ReadFile, RefSample, Reference, Start};
use crate::error::{Error, Result};
use crate::feedback::OutputPoint;
use crate::model::RobotParams;

/// A plan that replaces the reference during a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Replan {
    /// When it takes over (s): at the first control step at or after `at`.
    pub at: f64,
    /// The new reference.
    #[serde(flatten)]
    pub spec: ReferenceSpec,
}

/// `[reference]`: the reference the run starts with and its replans.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawReference")]
pub struct ReferenceSettings {
    /// The reference at the start.
    #[serde(flatten)]
    pub spec: ReferenceSpec,
    /// The plans that replace it, in time order. Default none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub replan: Vec<Replan>,
}

impl From<ReferenceSpec> for ReferenceSettings {
    fn from(spec: ReferenceSpec) -> Self {
        ReferenceSettings {
            spec,
            replan: Vec::new(),
        }
    }
}

impl TryFrom<RawReference> for ReferenceSettings {
    type Error = String;

    fn try_from(mut raw: RawReference) -> std::result::Result<Self, String> {
        let entries = raw.replan.take().unwrap_or_default();
        let spec = ReferenceSpec::try_from(raw)?;
        let replan = entries
            .into_iter()
            .enumerate()
            .map(|(i, mut entry)| {
                let at = entry.at.take().ok_or_else(|| {
                    format!("reference.replan[{i}] needs `at`, the time it takes over (s)")
                })?;
                let spec = ReferenceSpec::try_from(entry)
                    .map_err(|e| format!("reference.replan[{i}]: {e}"))?;
                Ok(Replan { at, spec })
            })
            .collect::<std::result::Result<_, String>>()?;
        Ok(ReferenceSettings { spec, replan })
    }
}

/// `error` of a replan entry's reference, its keys named as the entry's
/// (`reference.replan[i].points[3][0]`).
fn in_entry(i: usize, error: Error) -> Error {
    let rename = |field: String| {
        let prefix = format!("reference.replan[{i}]");
        match field.strip_prefix("reference") {
            Some(rest) => format!("{prefix}{rest}"),
            None => format!("{prefix}: {field}"),
        }
    };
    match error {
        Error::InvalidValue {
            field,
            value,
            reason,
        } => Error::InvalidValue {
            field: rename(field),
            value,
            reason,
        },
        Error::FileUnreadable {
            field,
            value,
            path,
            kind,
            reason,
        } => Error::FileUnreadable {
            field: rename(field),
            value,
            path,
            kind,
            reason,
        },
        Error::Inconsistent { fields, reason } => Error::Inconsistent {
            fields: fields
                .split(", ")
                .map(|f| rename(f.to_string()))
                .collect::<Vec<_>>()
                .join(", "),
            reason,
        },
        other => other,
    }
}

impl ReferenceSettings {
    /// Checks the reference and every replan: valid references, times
    /// finite, positive and increasing, before `duration` (s).
    pub fn validate(&self, duration: f64) -> Result<()> {
        self.spec.validate()?;
        let mut previous = 0.0;
        for (i, r) in self.replan.iter().enumerate() {
            let field = format!("reference.replan[{i}].at");
            if !(r.at.is_finite() && r.at > previous) {
                return Err(Error::invalid(
                    field,
                    r.at,
                    format!("must be finite and after {previous} s (the run's start or the previous replan)"),
                ));
            }
            if r.at >= duration {
                return Err(Error::invalid(
                    field,
                    r.at,
                    format!("must be before the end of the run ({duration} s)"),
                ));
            }
            previous = r.at;
            r.spec.validate().map_err(|e| in_entry(i, e))?;
        }
        Ok(())
    }

    /// Reads the CSV files of `file` paths, the replans' too
    /// ([`ReferenceSpec::resolve`]).
    pub fn resolve(&mut self, read: &ReadFile) -> Result<()> {
        self.spec.resolve(read)?;
        for (i, r) in self.replan.iter_mut().enumerate() {
            r.spec.resolve(read).map_err(|e| in_entry(i, e))?;
        }
        Ok(())
    }
}

impl ReferenceSettings {
    /// Builds every replan's reference as it would take over at its `at`
    /// from rest, for `robot` controlled at `point`: what cannot be built
    /// then (a path no spline fits: a cusp, an overflow) cannot be built
    /// during the run either (a path that takes a start speed takes a
    /// start at rest), so a run can refuse it before it starts. The error
    /// names the entry (`reference.replan[1]: path points: ...`).
    pub fn check_replans(&self, robot: &RobotParams, point: OutputPoint) -> Result<()> {
        for (i, r) in self.replan.iter().enumerate() {
            r.check(i, robot, point)?;
        }
        Ok(())
    }
}

impl Replan {
    /// Builds the plan as it would take over at its `at` from rest (see
    /// [`ReferenceSettings::check_replans`]); the error names it as entry
    /// `index` (`reference.replan[index]: path points: ...`).
    pub fn check(&self, index: usize, robot: &RobotParams, point: OutputPoint) -> Result<()> {
        let start = Start {
            time: self.at,
            speed: 0.0,
            heading: None,
        };
        self.spec
            .build_from(robot, point, start)
            .map(|_| ())
            .map_err(|e| in_entry(index, e))
    }

    /// The new reference, taking over at time `t` (the step at or after
    /// [`at`](Self::at)) from a reference whose sample then is `old`, for
    /// `robot` controlled at `point` (module docs for the start speed).
    pub fn build(
        &self,
        robot: &RobotParams,
        point: OutputPoint,
        t: f64,
        old: &RefSample,
    ) -> Result<Box<dyn Reference>> {
        let build = |speed: f64| {
            let start = Start {
                time: t,
                speed,
                heading: None,
            };
            self.spec.build_from(robot, point, start)
        };
        let untimed = matches!(&self.spec, ReferenceSpec::Path(p)
            if matches!(&p.source, PathSource::Points(table) if !table.is_timed()));
        let speed = old.speed();
        match build(speed) {
            Ok(r) => Ok(r),
            Err(e) if !untimed || speed == 0.0 => Err(e),
            Err(_) => {
                // The fastest start speed the path takes, by bisection.
                let (mut lo, mut hi) = (0.0, speed);
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if build(mid).is_ok() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                build(lo)
            }
        }
    }
}
