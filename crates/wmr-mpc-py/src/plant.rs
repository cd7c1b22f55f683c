//! `wmr_mpc.Plant`: the simulated robot of a scenario, stepped from Python.
//!
//! Its state is the model's, `(x_c, y_c, phi, theta_r, theta_l, omega_r,
//! omega_l)` (centre of mass, heading, wheel angles, wheel speeds). One
//! `step(command)` does what the simulator does with a controller's
//! command over one control period: the torque drive saturates the
//! torques ([`Plant::applied_torque`](wmr_mpc::sim::Plant::applied_torque)); the velocity drive tracks the
//! wheel-speed set-points (a twist converted with the plant's own
//! geometry); RK4 with the plant's substeps, motor lag and disturbances.
//! `measure()` is the sensor of the scenario (noise, delay), so the loop
//! `pose, ws = plant.measure(); plant.step(controller.compute(plant.t, pose, ws))`
//! is the simulator's loop.

use std::sync::Mutex;

use nalgebra::{Vector2, Vector5};
use numpy::PyArray1;
use pyo3::exceptions::PyFloatingPointError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use wmr_mpc::control::odometry::wheel_speeds_of_twist;
use wmr_mpc::control::{Motion, OutputMode};
use wmr_mpc::model::RobotState;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{ClosedLoop, Drive, DriveInput, PlantState, Sensor};

use crate::convert::vector;
use crate::errors::{guard, to_py};
use crate::scenario::PyScenario;

struct Inner {
    closed_loop: ClosedLoop,
    sensor: Sensor,
    state: PlantState,
    /// Control steps taken since the reset: `t = steps dt`.
    steps: usize,
    /// Torques passed on to the motors in the last step.
    applied: Vector2<f64>,
}

impl Inner {
    fn new(scenario: &Scenario, initial: RobotState) -> PyResult<Self> {
        let closed_loop = scenario.closed_loop().map_err(to_py)?;
        let sensor = Sensor::new(
            closed_loop.noise,
            closed_loop.delay,
            *closed_loop.plant.model().params(),
        );
        let state = closed_loop.plant.initial_state(initial);
        Ok(Inner {
            closed_loop,
            sensor,
            state,
            steps: 0,
            applied: Vector2::zeros(),
        })
    }

    fn t(&self) -> f64 {
        self.steps as f64 * self.closed_loop.dt
    }
}

fn state_array<'py>(py: Python<'py>, s: &RobotState) -> Bound<'py, PyArray1<f64>> {
    let q = &s.q;
    PyArray1::from_slice(py, &[q[0], q[1], q[2], q[3], q[4], s.nu[0], s.nu[1]])
}

/// A noise seed: an integer in `0 ..= 2^64 - 1`.
fn seed_of(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    if !obj.is_instance_of::<pyo3::types::PyInt>() || obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "seed = {}: must be an integer",
            obj.repr()?
        )));
    }
    obj.extract::<u64>().map_err(|_| {
        pyo3::exceptions::PyValueError::new_err(format!(
            "seed = {obj}: must be between 0 and 2^64 - 1"
        ))
    })
}

/// The simulated robot of `scenario`, at the scenario's initial state.
#[pyclass(name = "Plant", module = "wmr_mpc", frozen)]
pub struct PyPlant {
    scenario: Scenario,
    inner: Mutex<Inner>,
}

impl PyPlant {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

#[pymethods]
impl PyPlant {
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        guard(|| {
            let s = scenario.inner.clone();
            let inner = Inner::new(&s, s.initial.state())?;
            Ok(PyPlant {
                scenario: s,
                inner: Mutex::new(inner),
            })
        })
    }

    /// Back to `t = 0` at `state` (7 numbers, module docs; default the
    /// scenario's initial state), motors at rest, the sensor's delay line
    /// empty and its noise generator seeded with `seed` (default the
    /// scenario's `plant.noise.seed`). Returns the state.
    #[pyo3(signature = (state = None, *, seed = None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        state: Option<&Bound<'py, PyAny>>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let seed = seed.filter(|s| !s.is_none()).map(seed_of).transpose()?;
        let initial = match state {
            Some(s) => {
                let v = vector::<7>(
                    "state",
                    "(x_c, y_c, phi, theta_r, theta_l, omega_r, omega_l)",
                    s,
                )?;
                RobotState {
                    q: Vector5::new(v[0], v[1], v[2], v[3], v[4]),
                    nu: Vector2::new(v[5], v[6]),
                }
            }
            None => self.scenario.initial.state(),
        };
        let mut scenario = self.scenario.clone();
        if let Some(seed) = seed {
            scenario.plant.noise.seed = seed;
        }
        let fresh = guard(|| {
            scenario.validate().map_err(to_py)?;
            Inner::new(&scenario, initial)
        })?;
        let mut inner = self.lock();
        *inner = fresh;
        Ok(state_array(py, &inner.state.robot))
    }

    /// Advances one control period with `command` (two numbers in the
    /// scenario's output mode: torques, wheel-speed set-points or a twist)
    /// held over it. Returns the new state; a state that would not be
    /// finite raises `FloatingPointError` and the plant keeps its state.
    fn step<'py>(
        &self,
        py: Python<'py>,
        command: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let output = self.scenario.controller.output;
        let what = match output {
            OutputMode::Torque => "(tau_r, tau_l)",
            OutputMode::WheelSpeed => "(omega_r, omega_l)",
            OutputMode::Twist => "(v, w)",
        };
        let c = Vector2::from(vector::<2>("command", what, command)?);
        let mut inner = self.lock();
        let next = guard(|| {
            let plant = &inner.closed_loop.plant;
            let now = &inner.state;
            let (applied, input) = match plant.drive() {
                Drive::Torque => {
                    let tau = plant.applied_torque(&c, &now.robot.nu);
                    (tau, DriveInput::Torque(tau))
                }
                Drive::Velocity { .. } => {
                    let target = match output {
                        OutputMode::Twist => wheel_speeds_of_twist(&c, plant.model().params()),
                        _ => c,
                    };
                    (
                        plant.drive_torque(now, &target).1,
                        DriveInput::WheelSpeed(target),
                    )
                }
            };
            let next = plant.step(inner.t(), now, &input, inner.closed_loop.dt);
            Ok((applied, next))
        })?;
        let (applied, next) = next;
        if !next.robot.is_finite() {
            return Err(PyFloatingPointError::new_err(format!(
                "the plant's state became NaN or infinite in the step from t = {} s \
                 with command {:?}",
                inner.t(),
                [c[0], c[1]]
            )));
        }
        inner.state = next;
        inner.applied = applied;
        inner.steps += 1;
        Ok(state_array(py, &next.robot))
    }

    /// The odometry the controller would receive now: the `base_link` pose
    /// `(x, y, yaw)` and wheel speeds `(omega_r, omega_l)`, with the
    /// scenario's sensor noise and delay (advances the noise generator).
    fn measure<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let mut inner = self.lock();
        let robot = inner.state.robot;
        let m = inner.sensor.measure(&robot);
        let ws = match m.motion {
            Motion::WheelSpeeds { right, left } => [right, left],
            Motion::Twist { .. } => {
                let w = m.wheel_speeds(inner.closed_loop.plant.model().params());
                [w[0], w[1]]
            }
        };
        PyTuple::new(
            py,
            [
                PyArray1::from_slice(py, &[m.pose.x, m.pose.y, m.pose.yaw]),
                PyArray1::from_slice(py, &ws),
            ],
        )
    }

    /// The state (7 numbers, module docs).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        state_array(py, &self.lock().state.robot)
    }

    /// Time since the reset (s).
    #[getter]
    fn t(&self) -> f64 {
        self.lock().t()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.scenario.controller.mpc.dt
    }

    /// The true `base_link` pose `(x, y, yaw)`, without sensor noise.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let inner = self.lock();
        let params = inner.closed_loop.plant.model().params();
        let m = wmr_mpc::control::Odometry::of_state(&inner.state.robot, params);
        PyArray1::from_slice(py, &[m.pose.x, m.pose.y, m.pose.yaw])
    }

    /// The true wheel speeds `(omega_r, omega_l)` (rad/s).
    #[getter]
    fn wheel_speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().state.robot.nu.as_slice())
    }

    /// The true position of the controlled output point (m).
    #[getter]
    fn output_point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let inner = self.lock();
        let p = inner.closed_loop.measure.output(&inner.state.robot);
        PyArray1::from_slice(py, p.as_slice())
    }

    /// The torques passed on to the motors in the last step (N m; after
    /// saturation).
    #[getter]
    fn applied_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().applied.as_slice())
    }

    /// The drive: `"torque"` or `"velocity"`.
    #[getter]
    fn drive(&self) -> &'static str {
        self.scenario.drive_kind().as_str()
    }

    /// The scenario (a copy).
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.scenario.clone(),
        }
    }

    /// Pickles as a new plant of the same scenario, at its initial state.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let cls = py.get_type::<PyPlant>().into_any();
        let args = (self.scenario(),).into_pyobject(py)?.into_any();
        PyTuple::new(py, [cls, args])
    }

    fn __repr__(&self) -> String {
        format!(
            "Plant(scenario={:?}, drive={:?}, t={})",
            self.scenario.name,
            self.drive(),
            self.t()
        )
    }
}
