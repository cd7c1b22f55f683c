//! `wmr_mpc.simulate`: one closed-loop run, with the interpreter released
//! while it runs, and its `Result`: the log (the columns and numbers of the
//! CLI's `log.csv`) and the metrics (those of `summary.json`).

use std::time::Instant;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList};
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sim::log::{self, Cell};
use wmr_mpc::sim::{Outcome, Simulation};

use crate::controller::kind_of;
use crate::convert::json_to_py;
use crate::errors::{guard, to_py, write_error};
use crate::scenario::PyScenario;

/// The result of `simulate`.
#[pyclass(name = "Result", module = "wmr_mpc", frozen)]
pub struct PyRunResult {
    scenario: Scenario,
    kind: ControllerKind,
    sim: Simulation,
    metrics: Metrics,
    wall_time_s: f64,
    log: PyOnceLock<Py<PyDict>>,
}

/// Runs `scenario` with controller `kind`, returning the simulation and
/// the wall-clock time of the closed loop (building the controller
/// excluded, as the CLI's `wall_time_s`).
fn run(scenario: &Scenario, kind: ControllerKind) -> PyResult<(Simulation, f64)> {
    // A replan's path no spline fits would fail the run when it takes
    // over: bad input, refused before the run (as the CLI does).
    scenario
        .reference
        .check_replans(&scenario.robot, scenario.controller.output_point)
        .map_err(to_py)?;
    let mut tracker = scenario.tracker_for(kind).map_err(to_py)?;
    let closed_loop = scenario.closed_loop().map_err(to_py)?;
    let start = Instant::now();
    let sim = closed_loop.run(&mut tracker);
    Ok((sim, start.elapsed().as_secs_f64()))
}

/// Runs `scenario` in closed loop (with `controller`, a controller name,
/// instead of the scenario's if given). The interpreter is released while
/// it runs, so threads can run simulations side by side.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None))]
pub fn simulate(
    py: Python<'_>,
    scenario: &PyScenario,
    controller: Option<&str>,
) -> PyResult<PyRunResult> {
    let scenario = scenario.inner.clone();
    let kind = kind_of(&scenario, controller)?;
    let (sim, wall_time_s) = guard(|| py.detach(|| guard(|| run(&scenario, kind))))?;
    let metrics = Metrics::of(&sim);
    Ok(PyRunResult {
        scenario,
        kind,
        sim,
        metrics,
        wall_time_s,
        log: PyOnceLock::new(),
    })
}

impl PyRunResult {
    fn build_log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.sim.records.len();
        let mut numbers: Vec<Vec<f64>> = vec![Vec::with_capacity(n); log::COLUMNS.len()];
        let mut status = Vec::with_capacity(n);
        for r in &self.sim.records {
            for (i, cell) in log::row(r).into_iter().enumerate() {
                match cell {
                    Cell::Text(s) => status.push(s),
                    c => numbers[i].push(c.as_f64().unwrap_or(f64::NAN)),
                }
            }
        }
        let d = PyDict::new(py);
        let np = py.import("numpy")?;
        for (i, name) in log::COLUMNS.iter().enumerate() {
            if *name == "qp_status" {
                let list = PyList::new(py, status.iter().map(|s| s.as_ref()))?;
                d.set_item(name, np.call_method1("array", (list, "U"))?)?;
            } else {
                d.set_item(
                    name,
                    PyArray1::from_vec(py, std::mem::take(&mut numbers[i])),
                )?;
            }
        }
        Ok(d)
    }
}

#[pymethods]
impl PyRunResult {
    /// The log: a dict of 1-D arrays, one per column of `log.csv`
    /// (`wmr_mpc.LOG_COLUMNS`), float64 except `qp_status`, an array of
    /// strings (`"solved"`, ..., `"none"` for controllers without QPs).
    /// The same dict on every access.
    #[getter]
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self
            .log
            .get_or_try_init(py, || self.build_log(py).map(Bound::unbind))?;
        Ok(d.bind(py).clone())
    }

    /// The metrics: a dict equal to `summary.json`'s `metrics`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.metrics)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// Whether the run completed (no NaN, no divergence).
    #[getter]
    fn completed(&self) -> bool {
        self.metrics.completed
    }

    /// Why the run did not complete (`None` if it did).
    #[getter]
    fn failure(&self) -> Option<String> {
        self.metrics.failure.clone()
    }

    /// `"completed"` or `"non-finite"`.
    #[getter]
    fn outcome(&self) -> &'static str {
        match self.sim.outcome {
            Outcome::Completed => "completed",
            _ => "non-finite",
        }
    }

    /// Number of recorded control steps.
    fn __len__(&self) -> usize {
        self.sim.records.len()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt
    }

    /// Wall-clock time of the closed loop (s), as `summary.json`'s
    /// `wall_time_s`.
    #[getter]
    fn wall_time_s(&self) -> f64 {
        self.wall_time_s
    }

    /// The controller's name.
    #[getter]
    fn controller(&self) -> &'static str {
        self.kind.as_str()
    }

    /// The scenario that ran (a copy).
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.scenario.clone(),
        }
    }

    /// Writes the log as CSV, the file the CLI writes as `log.csv`.
    fn to_csv(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        guard(|| {
            py.detach(|| {
                let io = |e: &csv::Error| write_error(&path, e);
                let mut w = csv::Writer::from_path(&path).map_err(|e| io(&e))?;
                w.write_record(log::COLUMNS).map_err(|e| io(&e))?;
                let mut row: Vec<String> = Vec::with_capacity(log::COLUMNS.len());
                for r in &self.sim.records {
                    row.clear();
                    row.extend(log::row(r).iter().map(|c| c.to_string()));
                    w.write_record(&row).map_err(|e| io(&e))?;
                }
                w.flush().map_err(|e| io(&csv::Error::from(e)))
            })
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Result(scenario={:?}, controller={:?}, steps={}, {})",
            self.scenario.name,
            self.kind.as_str(),
            self.sim.records.len(),
            match &self.metrics.failure {
                None => format!("rmse={:.4} m", self.metrics.rmse),
                Some(f) => format!("failed: {f}"),
            }
        )
    }
}
