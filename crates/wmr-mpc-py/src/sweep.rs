//! The native half of `wmr_mpc.sweep`: the runs of a sweep (the library's
//! [`wmr_mpc::sweep`]) on a local thread pool with the interpreter released,
//! the runs of a batch for the workers of other executors (Ray, process
//! pools: TOML in, small dicts out), and `SweepResult`, which turns rows
//! back into the library's rows and summarizes them.

use std::time::Instant;

use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use wmr_mpc::scenario::{ControllerKind, Scenario};
use wmr_mpc::sim::log::Cell;
use wmr_mpc::sweep::{self, Reported, Row, Summary, COLUMNS, MAX_RUNS};
use wmr_mpc::uncertainty::Verdict;

use crate::controller::kind_of;
use crate::convert::json_to_py;
use crate::errors::{guard, to_py, write_error};
use crate::scenario::PyScenario;

/// Checks the arguments of a sweep as `wmr-mpc sweep` does.
fn check(base: &Scenario, runs: u64, seed: u64) -> PyResult<()> {
    if runs == 0 || runs > MAX_RUNS {
        return Err(PyValueError::new_err(format!(
            "runs = {runs}: must be between 1 and {MAX_RUNS}"
        )));
    }
    if seed > i64::MAX as u64 {
        return Err(PyValueError::new_err(format!(
            "seed = {seed}: must be at most 2^63 - 1"
        )));
    }
    base.uncertainty
        .success
        .check_duration("uncertainty.success", base.duration)
        .map_err(to_py)?;
    // Points that no spline fits (a cusp), of the path or of a replan's,
    // pass validation and would fail every run: bad input, as `simulate`
    // and `Controller` say.
    base.check_paths().map_err(to_py)
}

/// A row as a dict: the columns of `runs.csv`, numbers as `float` or `int`,
/// `success` and `completed` as `bool`, a missing value as `None`.
fn row_dict<'py>(py: Python<'py>, header: &[&str], row: &Row) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, cell) in header.iter().zip(row.cells()) {
        match cell {
            Cell::Float(x) => d.set_item(name, x)?,
            Cell::Int(n) => d.set_item(name, n)?,
            Cell::Bool(b) => d.set_item(name, b)?,
            Cell::Text(s) => d.set_item(name, s.as_ref())?,
            Cell::Missing => d.set_item(name, py.None())?,
        }
    }
    Ok(d)
}

/// A row back from its dict ([`row_dict`]).
fn row_of_dict(base: &Scenario, d: &Bound<'_, PyAny>) -> PyResult<Row> {
    let d = d
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("a sweep row must be a dict"))?;
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?
            .ok_or_else(|| PyValueError::new_err(format!("sweep row without {k:?}")))
    };
    let float = |k: &str| -> PyResult<Option<f64>> {
        let v = get(k)?;
        if v.is_none() {
            Ok(None)
        } else {
            v.extract().map(Some)
        }
    };
    let values = base
        .uncertainty
        .names()
        .iter()
        .map(|n| get(n)?.extract::<f64>())
        .collect::<PyResult<Vec<_>>>()?;
    let metric = |k: &str| float(k);
    let metrics = match metric("rmse")? {
        None => None,
        Some(rmse) => Some(Reported {
            completed: get("completed")?.extract()?,
            rmse,
            max_error: metric("max_error")?.unwrap_or(f64::NAN),
            rmse_last_5s: metric("rmse_last_5s")?.unwrap_or(f64::NAN),
            settling_time: metric("settling_time")?,
            peak_torque: metric("peak_torque")?.unwrap_or(f64::NAN),
            saturated_steps: metric("saturated_steps")?.unwrap_or(0.0) as usize,
            qp_fallback_steps: metric("qp_fallback_steps")?.unwrap_or(0.0) as usize,
        }),
    };
    let failure = get("failure")?;
    Ok(Row {
        index: get("run")?.extract()?,
        values,
        noise_seed: get("noise_seed")?.extract()?,
        verdict: Verdict {
            success: get("success")?.extract()?,
            max_error_after: float("max_error_after")?.unwrap_or(f64::INFINITY),
        },
        final_error: float("final_error")?.unwrap_or(f64::INFINITY),
        metrics,
        failure: if failure.is_none() {
            None
        } else {
            Some(failure.extract()?)
        },
    })
}

/// The result of `wmr_mpc.sweep`: the rows of `runs.csv` and the summary
/// of `summary.json`.
#[pyclass(name = "SweepResult", module = "wmr_mpc", frozen)]
pub struct PySweepResult {
    base: Scenario,
    kind: ControllerKind,
    rows: Vec<Row>,
    summary: Summary,
}

#[pymethods]
impl PySweepResult {
    /// The rows from `rows` (dicts of `runs.csv` columns, as the workers
    /// return them, in any order) of the sweep of `scenario` with `seed`,
    /// run by `jobs` workers in `wall_time_s`.
    #[staticmethod]
    #[pyo3(signature = (scenario, controller, seed, jobs, rows, wall_time_s))]
    fn from_rows(
        scenario: &PyScenario,
        controller: Option<&str>,
        seed: u64,
        jobs: usize,
        rows: &Bound<'_, PyList>,
        wall_time_s: f64,
    ) -> PyResult<Self> {
        let base = scenario.inner.clone();
        let kind = kind_of(&base, controller)?;
        let mut rows = rows
            .iter()
            .map(|d| row_of_dict(&base, &d))
            .collect::<PyResult<Vec<Row>>>()?;
        rows.sort_by_key(|r| r.index);
        if rows.iter().enumerate().any(|(i, r)| r.index != i as u64) {
            return Err(PyValueError::new_err(
                "the rows of a sweep must be the runs 0, 1, ..., n - 1, each once",
            ));
        }
        let summary = sweep::summarize(&base, kind, seed, jobs, &rows, wall_time_s);
        Ok(PySweepResult {
            base,
            kind,
            rows,
            summary,
        })
    }

    /// The rows: one dict per run, in run order, with the columns of
    /// `runs.csv` (`columns`).
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let header = sweep::header(&self.base.uncertainty);
        let list = PyList::empty(py);
        for r in &self.rows {
            list.append(row_dict(py, &header, r)?)?;
        }
        Ok(list)
    }

    /// The column names of `runs.csv`, in order.
    #[getter]
    fn columns(&self) -> Vec<&'static str> {
        sweep::header(&self.base.uncertainty)
    }

    /// The summary: a dict equal to `summary.json` of `wmr-mpc sweep`
    /// (`jobs` and `wall_time_s` are this sweep's).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.summary)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// The scenario of run `index` (default the worst run), named
    /// `<name>-run<index>`: `simulate` repeats the run.
    #[pyo3(signature = (index = None))]
    fn run_scenario(&self, index: Option<&Bound<'_, PyAny>>) -> PyResult<PyScenario> {
        let out_of_range = |shown: &dyn std::fmt::Display| {
            PyValueError::new_err(format!(
                "index = {shown}: the sweep has runs 0 to {}",
                self.rows.len().saturating_sub(1)
            ))
        };
        let index = match index.filter(|i| !i.is_none()) {
            // An int beyond 64 bits, or negative, is out of range too (pyo3
            // would raise OverflowError).
            Some(obj) => match obj.extract::<u64>() {
                Ok(i) => Some(i),
                Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => {
                    return Err(out_of_range(obj))
                }
                Err(e) => return Err(e),
            },
            None => self.summary.worst_run,
        };
        let index = match index {
            Some(i) if i < self.rows.len() as u64 => i,
            Some(i) => return Err(out_of_range(&i)),
            None => return Err(out_of_range(&"None")),
        };
        Ok(PyScenario {
            inner: sweep::run_scenario(&self.base, self.summary.seed, index),
        })
    }

    /// Writes the rows as CSV: the file `wmr-mpc sweep` writes as `runs.csv`.
    fn to_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        let io = |e: &csv::Error| write_error(&path, e);
        let mut w = csv::Writer::from_path(&path).map_err(|e| io(&e))?;
        w.write_record(sweep::header(&self.base.uncertainty))
            .map_err(|e| io(&e))?;
        for r in &self.rows {
            w.write_record(r.cells().iter().map(|c| c.to_string()))
                .map_err(|e| io(&e))?;
        }
        w.flush().map_err(|e| io(&csv::Error::from(e)))
    }

    /// The controller's name.
    #[getter]
    fn controller(&self) -> &'static str {
        self.kind.as_str()
    }

    fn __len__(&self) -> usize {
        self.rows.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "SweepResult(scenario={:?}, runs={}, success_rate={:.3})",
            self.summary.scenario, self.summary.runs, self.summary.success_rate
        )
    }
}

/// Runs `runs` runs of the sweep of `scenario` on `workers` threads
/// (default one per core), with the interpreter released.
#[pyfunction]
#[pyo3(signature = (scenario, runs, seed, controller = None, workers = None))]
pub fn _sweep_local(
    py: Python<'_>,
    scenario: &PyScenario,
    runs: u64,
    seed: u64,
    controller: Option<&str>,
    workers: Option<usize>,
) -> PyResult<PySweepResult> {
    let base = scenario.inner.clone();
    let kind = kind_of(&base, controller)?;
    check(&base, runs, seed)?;
    let jobs = match workers {
        Some(0) => return Err(PyValueError::new_err("workers = 0: must be at least 1")),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
    .min(runs as usize);
    let (rows, wall) = guard(|| {
        py.detach(|| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(jobs)
                .build()
                .map_err(|e| PyValueError::new_err(format!("starting the worker threads: {e}")))?;
            let start = Instant::now();
            let rows: Vec<Row> = pool.install(|| {
                (0..runs)
                    .into_par_iter()
                    .map(|i| sweep::run(&base, kind, seed, i))
                    .collect()
            });
            Ok((rows, start.elapsed().as_secs_f64()))
        })
    })?;
    let summary = sweep::summarize(&base, kind, seed, jobs, &rows, wall);
    Ok(PySweepResult {
        base,
        kind,
        rows,
        summary,
    })
}

/// The rows of the runs `indices` of the sweep of the scenario `toml`
/// (what a worker of another executor runs): dicts of `runs.csv` columns.
#[pyfunction]
#[pyo3(signature = (toml, seed, indices, controller = None))]
pub fn _sweep_runs<'py>(
    py: Python<'py>,
    toml: &str,
    seed: u64,
    indices: Vec<u64>,
    controller: Option<&str>,
) -> PyResult<Bound<'py, PyList>> {
    let base = Scenario::from_toml(toml).map_err(to_py)?;
    let kind = kind_of(&base, controller)?;
    let rows = guard(|| {
        Ok(py.detach(|| {
            indices
                .iter()
                .map(|&i| sweep::run(&base, kind, seed, i))
                .collect::<Vec<_>>()
        }))
    })?;
    let header = sweep::header(&base.uncertainty);
    let list = PyList::empty(py);
    for r in &rows {
        list.append(row_dict(py, &header, r)?)?;
    }
    Ok(list)
}

/// Checks the arguments of a sweep (for the executors run from Python).
#[pyfunction]
#[pyo3(signature = (scenario, runs, seed, controller = None))]
pub fn _sweep_check(
    scenario: &PyScenario,
    runs: u64,
    seed: u64,
    controller: Option<&str>,
) -> PyResult<()> {
    kind_of(&scenario.inner, controller)?;
    check(&scenario.inner, runs, seed)
}

/// The metric columns the summary covers (name, unit).
pub fn metric_columns() -> Vec<(&'static str, &'static str)> {
    COLUMNS.iter().map(|c| (c.name, c.unit)).collect()
}
