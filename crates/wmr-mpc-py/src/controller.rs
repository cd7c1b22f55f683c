//! `wmr_mpc.Controller`: the robot-facing control loop ([`Tracker`]) in
//! Python. Each period the robot's loop calls `compute(t, pose,
//! wheel_speeds)` with the measured `base_link` pose `(x, y, yaw)` and
//! wheel speeds `(omega_r, omega_l)` (or `twist=(v, w)`), and sends the
//! returned pair to its drive: torques `(tau_r, tau_l)`, wheel-speed
//! set-points or a twist `(v, w)`, as the scenario's `[controller] output`
//! says.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyFloatingPointError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use wmr_mpc::control::{Motion, Odometry, Pose2, Tracker, TrackerStep};
use wmr_mpc::scenario::{ControllerKind, Scenario};

use crate::convert::{check_finite, vector};
use crate::errors::{guard, to_py};
use crate::path::PyPath;
use crate::reference::PyReference;
use crate::scenario::PyScenario;

/// The controller kind named `name` (`None`: the scenario's).
pub fn kind_of(scenario: &Scenario, name: Option<&str>) -> PyResult<ControllerKind> {
    match name {
        None => Ok(scenario.controller.kind),
        Some(n) => n.parse().map_err(to_py),
    }
}

/// A library error of `compute`: a command that is not finite is a
/// `FloatingPointError`, anything else a `ValueError`.
fn compute_error(e: wmr_mpc::Error) -> PyErr {
    match e {
        wmr_mpc::Error::NonFiniteCommand { .. } => PyFloatingPointError::new_err(e.to_string()),
        e => to_py(e),
    }
}

/// A controller on a robot: the scenario's controller (or `controller`, a
/// name of `wmr_mpc.CONTROLLERS`), its model of the robot, the scenario's
/// reference and output mode.
#[pyclass(name = "Controller", module = "wmr_mpc", frozen)]
pub struct PyController {
    scenario: Scenario,
    kind: ControllerKind,
    tracker: Mutex<Tracker>,
    /// The reference given to `set_reference` (`None`: the scenario's).
    reference: Mutex<Option<Py<PyReference>>>,
}

impl PyController {
    fn tracker(&self) -> std::sync::MutexGuard<'_, Tracker> {
        // A panic inside `compute` is caught by `guard`; the tracker is
        // still a valid value, so a poisoned lock is taken over.
        self.tracker
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// The last step as a dict (module docs of the Python package).
fn step_dict<'py>(py: Python<'py>, s: &TrackerStep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let q = &s.state.q;
    d.set_item("t", s.t)?;
    d.set_item(
        "state",
        PyArray1::from_slice(
            py,
            &[q[0], q[1], q[2], q[3], q[4], s.state.nu[0], s.state.nu[1]],
        ),
    )?;
    d.set_item(
        "torque",
        PyArray1::from_slice(py, s.setpoints.torque.as_slice()),
    )?;
    d.set_item(
        "wheel_speed",
        PyArray1::from_slice(py, s.setpoints.wheel_speed.as_slice()),
    )?;
    d.set_item(
        "twist",
        PyArray1::from_slice(py, s.setpoints.twist.as_slice()),
    )?;
    d.set_item("v", PyArray1::from_slice(py, s.v.as_slice()))?;
    match &s.qp {
        Some(qp) => {
            let r = PyDict::new(py);
            r.set_item("status", qp.status.as_str())?;
            r.set_item("iterations", qp.iterations)?;
            r.set_item("active_rows", qp.active_rows)?;
            r.set_item("solve_us", qp.solve_us)?;
            d.set_item("qp", r)?;
        }
        None => d.set_item("qp", py.None())?,
    }
    Ok(d)
}

#[pymethods]
impl PyController {
    /// The controller of `scenario` (or `controller`, a name of
    /// `wmr_mpc.CONTROLLERS`) sending commands of `output` (`"torque"`,
    /// `"wheel-speed"` or `"twist"`; default the scenario's
    /// `controller.output`).
    #[new]
    #[pyo3(signature = (scenario, controller = None, *, output = None))]
    fn new(
        scenario: &PyScenario,
        controller: Option<&str>,
        output: Option<&str>,
    ) -> PyResult<Self> {
        guard(|| {
            let mut scenario = scenario.clone();
            if let Some(mode) = output {
                let value = toml::Value::String(mode.to_string());
                scenario.apply(&[("controller.output".to_string(), Some(value))])?;
            }
            let kind = kind_of(&scenario.inner, controller)?;
            let tracker = scenario.inner.tracker_for(kind).map_err(to_py)?;
            Ok(PyController {
                scenario: scenario.inner.clone(),
                kind,
                tracker: Mutex::new(tracker),
                reference: Mutex::new(None),
            })
        })
    }

    /// The command for the odometry measured at time `t` (s): `pose` the
    /// `base_link` pose `(x, y, yaw)` (m, m, rad), and either
    /// `wheel_speeds` `(omega_r, omega_l)` (rad/s) or `twist` `(v, w)`
    /// (m/s, rad/s). Returns an array of two numbers in the output mode.
    #[pyo3(signature = (t, pose, wheel_speeds = None, *, twist = None))]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        pose: &Bound<'py, PyAny>,
        wheel_speeds: Option<&Bound<'py, PyAny>>,
        twist: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        check_finite("t", &[t])?;
        let [x, y, yaw] = vector::<3>("pose", "(x, y, yaw)", pose)?;
        let motion = match (wheel_speeds, twist) {
            (Some(ws), None) => {
                let [right, left] = vector::<2>("wheel_speeds", "(omega_r, omega_l)", ws)?;
                Motion::WheelSpeeds { right, left }
            }
            (None, Some(tw)) => {
                let [v, w] = vector::<2>("twist", "(v, w)", tw)?;
                Motion::Twist { v, w }
            }
            _ => {
                return Err(PyTypeError::new_err(
                    "compute needs exactly one of wheel_speeds and twist",
                ))
            }
        };
        let odometry = Odometry {
            pose: Pose2 { x, y, yaw },
            motion,
        };
        let command = guard(|| self.tracker().compute(t, &odometry).map_err(compute_error))?;
        Ok(PyArray1::from_slice(py, command.values().as_slice()))
    }

    /// What the command is: `"torque"`, `"wheel-speed"` or `"twist"`.
    #[getter]
    fn output(&self) -> &'static str {
        self.scenario.controller.output.as_str()
    }

    /// The controller's name (`"fl-mpc"`, ...).
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.as_str()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.scenario.controller.mpc.dt
    }

    /// The scenario (a copy).
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.scenario.clone(),
        }
    }

    /// The last step: the command in every form (`torque`, `wheel_speed`,
    /// `twist`), the state the controller acted on, `v`, the QP report.
    /// `None` before the first `compute`.
    fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let step = self.tracker().last_step().copied();
        step.map(|s| step_dict(py, &s)).transpose()
    }

    /// The controller's plan after the last step: `t0`, `dt`, `outputs`
    /// (the predicted output-point positions, shape (N + 1, 2)) and
    /// `inputs` (the planned accelerations, shape (N, 2)). `None` for
    /// controllers without a horizon and before the first `compute`.
    fn prediction<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let tracker = self.tracker();
        let Some(p) = tracker.prediction() else {
            return Ok(None);
        };
        let flat = |v: &[nalgebra::Vector2<f64>]| {
            let values: Vec<f64> = v.iter().flat_map(|x| [x[0], x[1]]).collect();
            PyArray1::from_vec(py, values).reshape([v.len(), 2])
        };
        let d = PyDict::new(py);
        d.set_item("t0", p.t0)?;
        d.set_item("dt", p.dt)?;
        d.set_item("outputs", flat(p.outputs)?)?;
        d.set_item("inputs", flat(p.inputs)?)?;
        Ok(Some(d))
    }

    /// Replaces the reference (a new plan: a `Reference` or a `Path`);
    /// takes effect at the next `compute`. The controller keeps its warm
    /// start.
    fn set_reference(&self, reference: &Bound<'_, PyAny>) -> PyResult<()> {
        let reference = reference.cast::<PyReference>().map_err(|_| {
            PyTypeError::new_err(format!(
                "reference must be a wmr_mpc.Path or a wmr_mpc.Reference, not {}",
                reference
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".to_string(), |n| n.to_string())
            ))
        })?;
        if let Ok(path) = reference.cast::<PyPath>() {
            path.get()
                .check_geometry(&self.scenario.robot, &self.scenario.controller.output_point)?;
        }
        self.tracker().set_reference(reference.get().inner.clone());
        *self
            .reference
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(reference.clone().unbind());
        Ok(())
    }

    /// The reference being followed.
    #[getter]
    fn reference(&self, py: Python<'_>) -> PyResult<Py<PyReference>> {
        let set = self
            .reference
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        match &*set {
            Some(r) => Ok(r.clone_ref(py)),
            None => Py::new(py, PyReference::of_scenario(&self.scenario)?),
        }
    }

    /// Forgets the controller's internal state (warm start, integrators)
    /// and the last step.
    fn reset(&self) {
        self.tracker().reset();
    }

    /// Pickles as a new controller on the same scenario, controller kind
    /// and reference: the internal state (warm start) is not kept.
    fn __reduce__<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let this = slf.get();
        let rebuild = py.import("wmr_mpc._native")?.getattr("_controller")?;
        let args = (
            PyScenario {
                inner: this.scenario.clone(),
            },
            this.kind.as_str(),
            this.reference(py)?,
        );
        PyTuple::new(py, [rebuild, args.into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller({:?}, scenario={:?}, output={:?})",
            self.kind.as_str(),
            self.scenario.name,
            self.output()
        )
    }
}

/// Rebuilds a pickled controller.
#[pyfunction]
pub fn _controller(
    scenario: &PyScenario,
    controller: &str,
    reference: &Bound<'_, PyReference>,
) -> PyResult<PyController> {
    let c = PyController::new(scenario, Some(controller), None)?;
    c.set_reference(reference.as_any())?;
    Ok(c)
}
