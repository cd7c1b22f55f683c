//! Errors crossing into Python: the library's errors as `ValueError` or
//! `TypeError` with the library's message (the text the CLI prints), and
//! panics caught before they reach the interpreter.
//!
//! PyO3 already turns a panic into `pyo3_runtime.PanicException`, but that
//! derives from `BaseException`, which `except Exception` (and Ray, and
//! most test harnesses) let through as if the interpreter should stop.
//! Every entry point that runs library code goes through [`guard`], so a
//! panic becomes [`InternalError`], a `RuntimeError`.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    wmr_mpc,
    InternalError,
    PyRuntimeError,
    "A bug in wmr-mpc: the Rust code panicked (the message says where). \
     The object that raised it may be in an inconsistent state."
);

/// The library's error as a Python exception: a wrong type in a scenario
/// (`invalid type: ...`) is a `TypeError`, every other error a `ValueError`.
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
        _ => PyValueError::new_err(message),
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
