//! `wmr_mpc.Path`: a reference through sampled points, from a numpy array:
//! the library's [`wmr_mpc::reference::Path`], built as the scenario's
//! `[reference] kind = "path"` builds it ([`PathSpec::build`]).
//!
//! An `(n, 2)` array `[x, y]` is an untimed path: the library fits a curve
//! in arc length and a time law under the limits of `[reference.limits]`
//! (the keyword arguments `speed`, `acceleration`, `lateral_acceleration`,
//! `wheel_speed`, `smoothing`; defaults those of the scenario file), from
//! `start_time` at `start_speed`. An `(n, 3)` array `[t, x, y]` is a timed
//! path (a quintic Hermite interpolant in time), followed at its times.
//! `columns` names the columns of other layouts (`["x", "y", "speed"]`:
//! per-point speed caps).
//!
//! The wheel-speed limit needs the robot's geometry (`r`, `b`, `d`) and the
//! output point: those of `scenario` (default the paper's robot). A
//! `Controller` refuses a path whose wheel-speed limit was planned for
//! another geometry than its own. Assigned to a scenario (`s.reference =
//! path`), a path is its `[reference]` table and the scenario's geometry
//! applies.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use wmr_mpc::feedback::OutputPoint;
use wmr_mpc::model::RobotParams;
use wmr_mpc::reference::{
    Column, PathLimits, PathSource, PathSpec, PathTable, Reference, ReferenceSpec, Start,
};
use wmr_mpc::scenario::Scenario;

use crate::convert::{check_finite, number, rows};
use crate::errors::{exception, guard};
use crate::reference::{PyReference, Source};
use crate::scenario::PyScenario;

/// A reference through sampled points (module docs): a `Reference`.
#[pyclass(name = "Path", module = "wmr_mpc", extends = PyReference, frozen)]
pub struct PyPath {
    /// The points and the limits, as a scenario's `[reference]` holds them.
    pub spec: PathSpec,
    /// Where the time law of an untimed path starts.
    pub start: Start,
    /// The geometry the wheel-speed limit was planned for.
    pub robot: RobotParams,
    /// The output point the wheel-speed limit was planned for.
    pub point: OutputPoint,
    /// The scenario given for the geometry (pickling), if any.
    scenario: Option<String>,
    /// The library's path (its length and times).
    path: Arc<wmr_mpc::reference::Path>,
}

/// The names of `[reference.limits]`, in the order of [`limit_values`].
const LIMITS: [&str; 5] = [
    "speed",
    "acceleration",
    "lateral_acceleration",
    "wheel_speed",
    "smoothing",
];

fn limit_values(l: &PathLimits) -> [Option<f64>; 5] {
    [
        Some(l.speed),
        Some(l.acceleration),
        Some(l.lateral_acceleration),
        l.wheel_speed,
        Some(l.smoothing),
    ]
}

/// The library's message about `reference.points[i][j]` or
/// `reference.limits.speed` in terms of this class's arguments.
fn argument_error(e: wmr_mpc::Error) -> PyErr {
    let text = e
        .to_string()
        .replace("reference.limits.", "")
        .replace("reference.limits", "limits")
        .replace("reference.points", "points")
        .replace("reference.columns", "columns")
        .replace("start.time", "start_time")
        .replace("start.speed", "start_speed");
    exception(&e, text)
}

fn column(name: &str) -> PyResult<Column> {
    Column::ALL
        .into_iter()
        .find(|c| c.name() == name)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "columns: {name:?} is not a column (t, x, y, speed)"
            ))
        })
}

/// The arguments of `Path(...)`, checked.
pub struct PathArgs {
    columns: Vec<Column>,
    rows: Vec<Vec<f64>>,
    limits: [Option<f64>; 5],
    start: Start,
    scenario: Option<Scenario>,
}

impl PathArgs {
    /// Reads and checks the arguments (shapes, types, finiteness).
    pub fn read(
        points: &Bound<'_, PyAny>,
        columns: Option<Vec<String>>,
        limits: [Option<f64>; 5],
        start_time: f64,
        start_speed: f64,
        scenario: Option<&PyScenario>,
    ) -> PyResult<Self> {
        let columns = columns
            .map(|c| c.iter().map(|n| column(n)).collect::<PyResult<Vec<_>>>())
            .transpose()?;
        let widths: Vec<usize> = match &columns {
            Some(c) => vec![c.len()],
            None => vec![2, 3],
        };
        let (width, values) = rows("points", &widths, points)?;
        let columns = columns.unwrap_or_else(|| match width {
            3 => vec![Column::T, Column::X, Column::Y],
            _ => vec![Column::X, Column::Y],
        });
        for (name, value) in LIMITS.iter().zip(&limits) {
            if let Some(v) = value {
                // inf is a value of lateral_acceleration ("none").
                if v.is_nan() {
                    return Err(PyValueError::new_err(format!(
                        "{name} = NaN: must be a number"
                    )));
                }
            }
        }
        for (name, value) in [("start_time", start_time), ("start_speed", start_speed)] {
            if !value.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "{name} = {value}: must be finite"
                )));
            }
        }
        Ok(PathArgs {
            rows: values.chunks(width).map(<[f64]>::to_vec).collect(),
            columns,
            limits,
            start: Start {
                time: start_time,
                speed: start_speed,
                heading: None,
            },
            scenario: scenario.map(|s| s.inner.clone()),
        })
    }

    /// Builds the path.
    pub fn build(self) -> PyResult<PyClassInitializer<PyPath>> {
        let table = PathTable {
            columns: self.columns,
            rows: self.rows,
        };
        let timed = table.is_timed();
        let given: Vec<&str> = LIMITS
            .iter()
            .zip(&self.limits)
            .filter(|(_, v)| v.is_some())
            .map(|(n, _)| *n)
            .collect();
        let limits = if timed {
            if !given.is_empty() {
                return Err(PyValueError::new_err(format!(
                    "{}: a timed path (a t column) is followed at its times; the limits of \
                     the time law are for untimed paths only",
                    given.join(", ")
                )));
            }
            if self.start != Start::default() {
                return Err(PyValueError::new_err(
                    "start_time, start_speed: a timed path is followed at its times; the \
                     start is for untimed paths only",
                ));
            }
            None
        } else {
            let d = PathLimits::default();
            let [speed, acceleration, lateral, wheel, smoothing] = self.limits;
            Some(PathLimits {
                speed: speed.unwrap_or(d.speed),
                acceleration: acceleration.unwrap_or(d.acceleration),
                lateral_acceleration: lateral.unwrap_or(d.lateral_acceleration),
                wheel_speed: wheel.or(d.wheel_speed),
                smoothing: smoothing.unwrap_or(d.smoothing),
            })
        };
        let spec = PathSpec {
            source: PathSource::Points(table),
            limits,
        };
        let geometry = self.scenario.clone().unwrap_or_default();
        let (robot, point) = (geometry.robot, geometry.controller.output_point);
        let path = Arc::new(
            spec.build(&robot, point, self.start)
                .map_err(argument_error)?,
        );
        let inner: Arc<dyn Reference> = path.clone();
        let base = PyReference {
            inner,
            source: Source::Path,
        };
        Ok(PyClassInitializer::from(base).add_subclass(PyPath {
            spec,
            start: self.start,
            robot,
            point,
            scenario: self.scenario.map(|s| s.to_toml()),
            path,
        }))
    }
}

impl PyPath {
    fn table(&self) -> &PathTable {
        match &self.spec.source {
            PathSource::Points(t) => t,
            PathSource::File(_) => unreachable!("a Path holds its points"),
        }
    }

    /// The `[reference]` table of a scenario following this path. A path
    /// whose time law does not start at `t = 0` from rest has none.
    pub fn reference_table(&self) -> PyResult<toml::Value> {
        if self.start != Start::default() {
            return Err(PyValueError::new_err(format!(
                "reference: a scenario's path starts at t = 0 at rest; this one starts at \
                 start_time = {}, start_speed = {}",
                self.start.time, self.start.speed
            )));
        }
        toml::Value::try_from(ReferenceSpec::Path(self.spec.clone()))
            .map_err(|e| PyValueError::new_err(format!("reference: {e}")))
    }

    /// Whether a wheel-speed limit, if any, was planned for `robot` at `point`.
    pub fn check_geometry(&self, robot: &RobotParams, point: &OutputPoint) -> PyResult<()> {
        let limited = self.spec.limits.is_some_and(|l| l.wheel_speed.is_some());
        if limited && (self.robot != *robot || self.point != *point) {
            return Err(PyValueError::new_err(
                "reference: the path's wheel_speed limit was planned for another robot or \
                 output point than the controller's; build it with \
                 Path(..., scenario=controller.scenario)",
            ));
        }
        Ok(())
    }
}

#[pymethods]
impl PyPath {
    /// The path through `points` (module docs); `start_time` and
    /// `start_speed` default to 0.
    #[new]
    #[pyo3(signature = (points, *, columns = None, speed = None, acceleration = None,
        lateral_acceleration = None, wheel_speed = None, smoothing = None,
        start_time = None, start_speed = None, scenario = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        points: &Bound<'_, PyAny>,
        columns: Option<&Bound<'_, PyAny>>,
        speed: Option<&Bound<'_, PyAny>>,
        acceleration: Option<&Bound<'_, PyAny>>,
        lateral_acceleration: Option<&Bound<'_, PyAny>>,
        wheel_speed: Option<&Bound<'_, PyAny>>,
        smoothing: Option<&Bound<'_, PyAny>>,
        start_time: Option<&Bound<'_, PyAny>>,
        start_speed: Option<&Bound<'_, PyAny>>,
        scenario: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let given = [
            speed,
            acceleration,
            lateral_acceleration,
            wheel_speed,
            smoothing,
        ];
        let mut limits = [None; 5];
        for ((value, obj), name) in limits.iter_mut().zip(given).zip(LIMITS) {
            *value = match obj {
                Some(o) if !o.is_none() => Some(number(name, o)?),
                _ => None,
            };
        }
        let start_time = start_time.map_or(Ok(0.0), |t| number("start_time", t))?;
        let start_speed = start_speed.map_or(Ok(0.0), |v| number("start_speed", v))?;
        let columns = match columns {
            None => None,
            Some(c) if c.is_instance_of::<pyo3::types::PyString>() => {
                return Err(PyTypeError::new_err(
                    "columns must be a list of column names, not a str",
                ))
            }
            Some(c) => Some(c.extract::<Vec<String>>().map_err(|_| {
                PyTypeError::new_err("columns must be a list of column names (t, x, y, speed)")
            })?),
        };
        let scenario = match scenario {
            None => None,
            Some(s) => Some(s.cast::<PyScenario>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "scenario must be a wmr_mpc.Scenario, not {}",
                    s.get_type().name().map_or("?".into(), |n| n.to_string())
                ))
            })?),
        };
        let scenario = scenario.map(|s| s.borrow());
        let args = PathArgs::read(
            points,
            columns,
            limits,
            start_time,
            start_speed,
            scenario.as_deref(),
        )?;
        guard(|| args.build())
    }

    /// The points as given: an array of shape (n, len(columns)).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.table();
        let values: Vec<f64> = t.rows.iter().flatten().copied().collect();
        Ok(PyArray1::from_vec(py, values)
            .reshape([t.rows.len(), t.columns.len()])?
            .into_any())
    }

    /// The names of the columns of `points`.
    #[getter]
    fn columns(&self) -> Vec<&'static str> {
        self.table().columns.iter().map(|c| c.name()).collect()
    }

    /// Whether the path is timed (a `t` column).
    #[getter]
    fn timed(&self) -> bool {
        self.path.is_timed()
    }

    /// The limits of the time law (a dict of `[reference.limits]`); `None`
    /// for a timed path.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(l) = &self.spec.limits else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for (name, value) in LIMITS.iter().zip(limit_values(l)) {
            d.set_item(name, value)?;
        }
        Ok(Some(d))
    }

    /// Time the path starts (s).
    #[getter]
    fn start_time(&self) -> f64 {
        self.path.start_time()
    }

    /// Time the path ends (s): the reference rests at its last point after.
    #[getter]
    fn end_time(&self) -> f64 {
        self.path.end_time()
    }

    /// Length of the path (m).
    #[getter]
    fn length(&self) -> f64 {
        self.path.length()
    }

    /// The speed profile of an untimed path sampled every `dt` seconds: a
    /// dict of arrays `t` (s), `s` (arc length, m), `speed` (m/s),
    /// `acceleration` (m/s^2); `None` for a timed path.
    #[pyo3(signature = (dt = 0.05))]
    fn profile<'py>(&self, py: Python<'py>, dt: f64) -> PyResult<Option<Bound<'py, PyDict>>> {
        check_finite("dt", &[dt])?;
        if dt <= 0.0 {
            return Err(PyValueError::new_err(format!(
                "dt = {dt}: must be positive"
            )));
        }
        let Some(profile) = self.path.profile() else {
            return Ok(None);
        };
        let steps = (profile.end_time() - profile.start_time()) / dt;
        if steps > 1e7 {
            return Err(PyValueError::new_err(format!(
                "dt = {dt}: gives {steps:.0} samples, more than 1e7"
            )));
        }
        let samples = guard(|| Ok(profile.samples(dt)))?;
        let d = PyDict::new(py);
        let column = |f: fn(&wmr_mpc::reference::ProfilePoint) -> f64| {
            PyArray1::from_vec(py, samples.iter().map(f).collect())
        };
        d.set_item("t", column(|p| p.time))?;
        d.set_item("s", column(|p| p.arc_length))?;
        d.set_item("speed", column(|p| p.speed))?;
        d.set_item("acceleration", column(|p| p.acceleration))?;
        Ok(Some(d))
    }

    /// The `[reference]` table of a scenario following this path, as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::toml_to_py(py, &self.reference_table()?)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let rebuild = py.import("wmr_mpc._native")?.getattr("_path")?;
        let limits = match &this.spec.limits {
            Some(l) => limit_values(l).to_vec(),
            None => vec![None; 5],
        };
        let args = (
            this.points(py)?,
            this.columns(),
            limits,
            this.start.time,
            this.start.speed,
            this.scenario.clone(),
        );
        PyTuple::new(py, [rebuild, args.into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Path({} points, {}, length={:.3} m, t={}..{} s)",
            self.table().rows.len(),
            if self.path.is_timed() {
                "timed"
            } else {
                "untimed"
            },
            self.path.length(),
            self.path.start_time(),
            self.path.end_time()
        )
    }
}

/// Rebuilds a pickled path.
#[pyfunction]
pub fn _path(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    columns: Vec<String>,
    limits: Vec<Option<f64>>,
    start_time: f64,
    start_speed: f64,
    scenario: Option<String>,
) -> PyResult<Py<PyPath>> {
    let limits: [Option<f64>; 5] = limits
        .try_into()
        .map_err(|_| PyValueError::new_err("a pickled Path has 5 limits"))?;
    let scenario = scenario
        .map(|text| PyScenario::from_toml_text(&text))
        .transpose()?;
    let args = PathArgs::read(
        points,
        Some(columns),
        limits,
        start_time,
        start_speed,
        scenario.as_ref(),
    )?;
    Py::new(py, guard(|| args.build())?)
}
