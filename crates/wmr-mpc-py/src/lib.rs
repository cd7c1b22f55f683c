//! The Python package `wmr_mpc`: its native module `wmr_mpc._native`.
//!
//! The classes wrap the library's API ([`wmr_mpc`]): [`scenario`] the
//! scenario files, [`simulate`] closed-loop runs and their logs,
//! [`controller`] the robot-facing control loop, [`plant`] the simulated
//! robot, [`reference`](mod@reference) reference trajectories, [`sweep`] Monte-Carlo
//! sweeps. Python code in
//! `python/wmr_mpc/` adds the sweep executors and the gymnasium
//! environment. Bad input raises `ValueError` or `TypeError` naming the
//! argument or the setting ([`convert`], [`errors`]); a panic of the Rust
//! code is caught and raised as `wmr_mpc.InternalError`.

pub mod bench;
pub mod controller;
pub mod convert;
pub mod errors;
pub mod path;
pub mod plant;
pub mod reference;
pub mod scenario;
pub mod simulate;
pub mod sweep;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<scenario::Section>()?;
    m.add_class::<simulate::PyRunResult>()?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<plant::PyPlant>()?;
    m.add_class::<reference::PyReference>()?;
    m.add_class::<path::PyPath>()?;
    m.add_class::<sweep::PySweepResult>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(controller::_controller, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_local, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_check, m)?)?;
    m.add_function(wrap_pyfunction!(reference::_reference_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(path::_path, m)?)?;
    m.add_function(wrap_pyfunction!(errors::_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(bench::_bench_compute, m)?)?;
    m.add("InternalError", py.get_type::<errors::InternalError>())?;
    m.add("SettingError", errors::setting_error_type(py)?)?;
    m.add("PRESETS", scenario::presets())?;
    m.add(
        "CONTROLLERS",
        wmr_mpc::scenario::ControllerKind::ALL
            .iter()
            .map(|k| k.as_str())
            .collect::<Vec<_>>(),
    )?;
    m.add(
        "QP_STATUSES",
        wmr_mpc::qp::QpStatus::ALL
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>(),
    )?;
    m.add("LOG_COLUMNS", wmr_mpc::sim::log::COLUMNS.to_vec())?;
    m.add("SWEEP_METRICS", sweep::metric_columns())?;
    m.add("MAX_RUNS", wmr_mpc::sweep::MAX_RUNS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
