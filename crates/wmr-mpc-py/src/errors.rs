//! Errors crossing into Python: the library's errors as `ValueError` or
//! `TypeError` with the library's message (the text the CLI prints), and
//! panics caught before they reach the interpreter.
//!
//! PyO3 already turns a panic into `pyo3_runtime.PanicException`, but that
//! derives from `BaseException`, which `except Exception` (and Ray, and
//! most test harnesses) let through as if the interpreter should stop.
//! Every entry point that runs library code goes through [`guard`], so a
//! panic becomes [`InternalError`], a `RuntimeError`.
//!
//! A setting name that does not exist, read as `scenario["robot.mc"]` or
//! `scenario.get(...)`, is bad input like any other: a `ValueError`. As
//! `[]` is a lookup, where Python code expects a `KeyError`, it raises
//! [`unknown_setting`]: `wmr_mpc.SettingError`, which is both (as numpy's
//! `AxisError` is a `ValueError` and an `IndexError`).

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyKeyError, PyOSError, PyPermissionError,
    PyRuntimeError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

pyo3::create_exception!(
    wmr_mpc,
    InternalError,
    PyRuntimeError,
    "A bug in wmr-mpc: the Rust code panicked (the message says where). \
     The object that raised it may be in an inconsistent state."
);

/// `wmr_mpc.SettingError(ValueError, KeyError)`, made once.
static SETTING_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The class `wmr_mpc.SettingError`: a `ValueError` and a `KeyError`
/// (module docs). PyO3's exception macro takes one base; `type()` takes two.
pub fn setting_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    SETTING_ERROR
        .get_or_try_init(py, || {
            let attributes = PyDict::new(py);
            attributes.set_item("__module__", "wmr_mpc")?;
            attributes.set_item(
                "__doc__",
                "An unknown setting name, or a value where a table of settings \
                 was expected: a ValueError, and a KeyError for lookups.",
            )?;
            // `KeyError` quotes its message (`'nope: ...'`); this prints it as is.
            let value_error = py.get_type::<PyValueError>();
            attributes.set_item("__str__", value_error.getattr("__str__")?)?;
            let bases = (value_error, py.get_type::<PyKeyError>());
            let class = py
                .get_type::<PyType>()
                .call1(("SettingError", bases, attributes))?;
            Ok(class.cast_into::<PyType>()?.unbind())
        })
        .map(|t| t.bind(py))
}

/// A `wmr_mpc.SettingError` with `message` (a plain `ValueError` if the
/// class cannot be made, which does not happen).
pub fn unknown_setting(message: String) -> PyErr {
    Python::attach(|py| match setting_error_type(py) {
        Ok(class) => PyErr::from_type(class.clone(), message),
        Err(_) => PyValueError::new_err(message),
    })
}

/// The library's error as a Python exception: a wrong type in a scenario
/// (`invalid type: ...`) is a `TypeError`, a file a scenario names that
/// cannot be read (a path file) the `OSError` of its cause
/// (`FileNotFoundError`, ...; one that reads but is not UTF-8 text is bad
/// input, a `ValueError`), every other error a `ValueError`.
pub fn to_py(e: wmr_mpc::Error) -> PyErr {
    let text = e.to_string();
    exception(&e, text)
}

/// The exception class of `e` with `message`.
pub fn exception(e: &wmr_mpc::Error, message: String) -> PyErr {
    let message = message.trim_end().to_string();
    match e {
        wmr_mpc::Error::Parse(text) if text.contains("invalid type") => {
            PyTypeError::new_err(message)
        }
        wmr_mpc::Error::FileUnreadable { kind, .. } if *kind != std::io::ErrorKind::InvalidData => {
            os_error(*kind, message)
        }
        _ => PyValueError::new_err(message),
    }
}

/// The `OSError` subclass Python raises for an I/O error of `kind`.
pub fn os_error(kind: std::io::ErrorKind, message: String) -> PyErr {
    use std::io::ErrorKind;
    match kind {
        ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        ErrorKind::IsADirectory => PyIsADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// The error of writing the CSV file `path`: the `OSError` of its cause.
pub fn write_error(path: &std::path::Path, e: &csv::Error) -> PyErr {
    let message = format!("writing {}: {e}", path.display());
    match e.kind() {
        csv::ErrorKind::Io(io) => os_error(io.kind(), message),
        _ => PyOSError::new_err(message),
    }
}

/// Runs `f`, turning a panic into [`InternalError`].
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        Err(InternalError::new_err(format!(
            "wmr-mpc {}",
            wmr_mpc::sweep::panic_message(panic.as_ref())
        )))
    })
}

/// For the test suite: panics inside [`guard`], as a bug in the library
/// would, so that a test can check what Python receives.
#[pyfunction]
pub fn _panic_for_tests(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}
