//! `wmr_mpc.Reference`: a reference trajectory of the output point, to
//! sample from Python and to hand to a `Controller` as a new plan.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use wmr_mpc::reference::Reference;
use wmr_mpc::scenario::Scenario;

use crate::convert::check_finite;
use crate::errors::{guard, to_py};
use crate::scenario::PyScenario;

/// Where a reference came from, so that it pickles.
#[derive(Clone)]
pub enum Source {
    /// The scenario whose `[reference]` it is, as TOML (the reference
    /// depends on the robot and the output point too: a path's time law).
    Scenario(String),
    /// A `wmr_mpc.Path` (the subclass pickles and prints itself).
    Path,
}

/// A reference trajectory: `Reference(scenario)` is the scenario's
/// `[reference]`.
#[pyclass(name = "Reference", module = "wmr_mpc", frozen, subclass)]
pub struct PyReference {
    /// The trajectory.
    pub inner: Arc<dyn Reference>,
    /// What rebuilds it.
    pub source: Source,
}

impl PyReference {
    /// The trajectory of `scenario`'s `[reference]`.
    pub fn of_scenario(scenario: &Scenario) -> PyResult<Self> {
        let inner: Arc<dyn Reference> = Arc::from(scenario.build_reference().map_err(to_py)?);
        Ok(PyReference {
            inner,
            source: Source::Scenario(scenario.to_toml()),
        })
    }
}

impl PyReference {
    /// The `[reference]` table of a scenario following this reference.
    pub fn reference_table(&self) -> PyResult<toml::Value> {
        let Source::Scenario(text) = &self.source else {
            unreachable!("a Path gives its own table");
        };
        let table: toml::Table =
            toml::from_str(text).map_err(|e| PyValueError::new_err(e.to_string()))?;
        table
            .get("reference")
            .cloned()
            .ok_or_else(|| PyValueError::new_err("reference: the scenario has no [reference]"))
    }
}

#[pymethods]
impl PyReference {
    /// The reference of `scenario` (its `[reference]` table).
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        guard(|| Self::of_scenario(&scenario.inner))
    }

    /// Position, velocity and acceleration at time `t` (s): three arrays
    /// of shape (2,).
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        check_finite("t", &[t])?;
        let s = guard(|| Ok(self.inner.sample(t)))?;
        PyTuple::new(
            py,
            [
                PyArray1::from_slice(py, s.position.as_slice()),
                PyArray1::from_slice(py, s.velocity.as_slice()),
                PyArray1::from_slice(py, s.acceleration.as_slice()),
            ],
        )
    }

    /// Positions at the times `t` (a 1-D array): shape (n, 2).
    fn positions<'py>(&self, py: Python<'py>, t: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        check_finite("t", &t)?;
        let values = guard(|| {
            Ok(t.iter()
                .flat_map(|&ti| {
                    let p = self.inner.sample(ti).position;
                    [p[0], p[1]]
                })
                .collect::<Vec<f64>>())
        })?;
        PyArray1::from_vec(py, values).reshape([t.len(), 2])
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let Source::Scenario(text) = &slf.get().source else {
            unreachable!("a Path pickles itself");
        };
        let rebuild = py
            .import("wmr_mpc._native")?
            .getattr("_reference_from_toml")?;
        PyTuple::new(py, [rebuild, PyTuple::new(py, [text.clone()])?.into_any()])
    }

    fn __repr__(&self) -> String {
        let Source::Scenario(text) = &self.source else {
            return "Path".to_string();
        };
        let kind = text
            .split("[reference]")
            .nth(1)
            .and_then(|t| t.lines().find_map(|l| l.strip_prefix("kind = ")))
            .unwrap_or("?");
        format!("Reference(kind={kind})")
    }
}

/// Rebuilds a pickled reference.
#[pyfunction]
pub fn _reference_from_toml(text: &str) -> PyResult<PyReference> {
    guard(|| {
        let scenario = Scenario::from_toml(text).map_err(to_py)?;
        PyReference::of_scenario(&scenario)
    })
}
