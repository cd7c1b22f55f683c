//! `wmr_mpc.Scenario`: a scenario file in Python, every setting readable
//! and writable by attribute (`s.controller.mpc.horizon`) or by dotted key
//! (`s["controller.mpc.horizon"]`).
//!
//! The settings are those of the fully resolved TOML ([`Scenario::to_toml`]).
//! A write builds the changed TOML and parses it with
//! [`Scenario::from_toml`], so the scenario only ever holds what the
//! library accepts: a write that the library refuses raises (`TypeError`
//! for a wrong type, `ValueError` for an unknown key or a value out of
//! range, with the library's message) and changes nothing. A scenario is
//! checked for paths no spline fits (a cusp) wherever it is built: by
//! `load`, `from_toml`, `from_dict` and every write. Settings that
//! are unset options (`plant.motor_lag`, `uncertainty.m_c`, ...) read as
//! `None`; writing `None` unsets a setting (back to its default).

use pyo3::exceptions::{PyAttributeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};
use wmr_mpc::scenario::{Scenario, PRESETS};

use crate::convert::{py_to_toml, toml_to_py};
use crate::errors::{exception, guard, os_error, to_py, unknown_setting};

/// A complete, reproducible description of one closed-loop run (module
/// docs of the Rust crate's `scenario`): `Scenario()` is the built-in
/// `paper-circle`.
#[pyclass(name = "Scenario", module = "wmr_mpc")]
#[derive(Clone)]
pub struct PyScenario {
    /// The scenario.
    pub inner: Scenario,
}

/// `scenario` with its paths checked ([`Scenario::check_paths`]): points
/// that pass validation but that no spline fits (a cusp, an overflow), of
/// the reference or of a replan, are refused where a scenario is built, as
/// the CLI refuses them when it loads a scenario, not when a run or a
/// sweep starts.
fn checked(scenario: Scenario) -> PyResult<Scenario> {
    scenario.check_paths().map_err(to_py)?;
    Ok(scenario)
}

impl PyScenario {
    /// A scenario from TOML text, the library's error as an exception.
    pub fn from_toml_text(text: &str) -> PyResult<Self> {
        Scenario::from_toml(text)
            .map_err(to_py)
            .and_then(checked)
            .map(|inner| PyScenario { inner })
    }

    /// The resolved settings as a TOML table (what reads show).
    fn table(&self) -> toml::Table {
        // `to_toml` of a valid scenario always parses.
        toml::from_str(&self.inner.to_toml()).unwrap_or_default()
    }

    /// The settings as stated, derived defaults left unset (what writes
    /// change): `plant.drive` follows `controller.output` unless stated.
    fn stated_table(&self) -> toml::Table {
        toml::Table::try_from(&self.inner).unwrap_or_default()
    }

    /// The value at the dotted `key`, `None` for an unset option; an
    /// unknown key is an error (its message names the known ones).
    pub fn get_value(&self, key: &str) -> Result<Option<toml::Value>, String> {
        let table = self.table();
        let mut at = &table;
        let parts: Vec<&str> = key.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let here = parts[..i].join(".");
            match at.get(*part) {
                Some(toml::Value::Table(t)) if i + 1 < parts.len() => at = t,
                Some(v) if i + 1 == parts.len() => return Ok(Some(v.clone())),
                Some(_) => {
                    return Err(format!(
                        "{key}: {} is a value, not a table of settings",
                        parts[..=i].join(".")
                    ))
                }
                None => {
                    let known = known_keys(&table, &here);
                    if !known.iter().any(|k| k == part) {
                        return Err(unknown_key(key, &here, &known));
                    }
                    // A known setting left unset (an option).
                    return if i + 1 == parts.len() {
                        Ok(None)
                    } else {
                        Err(format!("{key}: {} is not set", parts[..=i].join(".")))
                    };
                }
            }
        }
        Ok(Some(toml::Value::Table(table)))
    }

    /// [`get_value`](Self::get_value) with a `wmr_mpc.SettingError` (a
    /// `ValueError` and a `KeyError`).
    fn lookup(&self, key: &str) -> PyResult<Option<toml::Value>> {
        self.get_value(key).map_err(unknown_setting)
    }

    /// Applies `changes` (dotted key, value or `None` to unset) all at
    /// once; the scenario is unchanged if the library refuses the result.
    pub fn apply(&mut self, changes: &[(String, Option<toml::Value>)]) -> PyResult<()> {
        let mut table = self.stated_table();
        for (key, value) in changes {
            check_known(&table, key)?;
            let parts: Vec<&str> = key.split('.').collect();
            let (last, path) = parts.split_last().expect("split gives one part");
            let mut at = &mut table;
            for (i, part) in path.iter().enumerate() {
                let entry = at
                    .entry(part.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                at = entry.as_table_mut().ok_or_else(|| {
                    unknown_setting(format!(
                        "{key}: {} is a value, not a table of settings",
                        parts[..=i].join(".")
                    ))
                })?;
            }
            match value {
                Some(v) => at.insert(last.to_string(), v.clone()),
                None => at.remove(*last),
            };
        }
        // The parser's messages name the setting (`in `controller.mpc``);
        // say it the Python way.
        let parsed: Result<Scenario, toml::de::Error> = table.clone().try_into();
        if let Err(e) = parsed {
            return Err(setting_error(&e.to_string()));
        }
        let text = toml::to_string(&table).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let new = Scenario::from_toml(&text).map_err(to_py)?;
        // The paths are built from the reference, the robot and the output
        // point only (`Scenario::check_paths`): a write that keeps them
        // needs no new check (building a path costs milliseconds, a write
        // a tenth of one).
        let same_paths = new.reference == self.inner.reference
            && new.robot == self.inner.robot
            && new.controller.output_point == self.inner.controller.output_point;
        self.inner = if same_paths { new } else { checked(new)? };
        Ok(())
    }

    fn set_py(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = if value.is_none() {
            None
        } else {
            Some(py_to_toml(key, value)?)
        };
        self.apply(&[(key.to_string(), v)])
    }
}

/// Refuses a dotted `key` whose last part the parser does not know in its
/// table (when that table exists), with the known keys.
fn check_known(table: &toml::Table, key: &str) -> PyResult<()> {
    let (here, last) = key.rsplit_once('.').unwrap_or(("", key));
    let mut at = table;
    if !here.is_empty() {
        for part in here.split('.') {
            match at.get(part) {
                Some(toml::Value::Table(t)) => at = t,
                _ => return Ok(()),
            }
        }
    }
    if at.contains_key(last) {
        return Ok(());
    }
    let known = known_keys(table, here);
    if known.is_empty() || known.iter().any(|k| k == last) {
        Ok(())
    } else {
        Err(PyValueError::new_err(unknown_key(key, here, &known)))
    }
}

/// The keys the table at `path` accepts: the parser lists them when asked
/// for one it does not know.
fn known_keys(table: &toml::Table, path: &str) -> Vec<String> {
    const PROBE: &str = "\u{1}";
    let mut probe = table.clone();
    let mut at = &mut probe;
    if !path.is_empty() {
        for part in path.split('.') {
            match at.get_mut(part).and_then(|v| v.as_table_mut()) {
                Some(t) => at = t,
                None => return Vec::new(),
            }
        }
    }
    at.insert(PROBE.into(), toml::Value::Integer(0));
    let Err(e) = probe.try_into::<Scenario>() else {
        return Vec::new();
    };
    let text = e.to_string();
    let Some(list) = text
        .split("expected one of ")
        .nth(1)
        .or_else(|| text.split("expected ").nth(1))
    else {
        return Vec::new();
    };
    list.lines()
        .next()
        .unwrap_or("")
        .split(", ")
        .map(|k| k.trim_matches('`').to_string())
        .filter(|k| !k.is_empty())
        .collect()
}

fn unknown_key(key: &str, here: &str, known: &[String]) -> String {
    let place = if here.is_empty() {
        "at the top level".to_string()
    } else {
        format!("in {here}")
    };
    format!(
        "{key}: no such setting (settings {place}: {})",
        known.join(", ")
    )
}

/// A parser message `reason\nin `path`` as `path: reason`, a `TypeError`
/// for a wrong type and a `ValueError` otherwise.
fn setting_error(text: &str) -> PyErr {
    let mut lines = text.trim().lines();
    let reason = lines.next().unwrap_or("").to_string();
    let path = lines
        .find_map(|l| l.strip_prefix("in `").and_then(|l| l.strip_suffix('`')))
        .map(str::to_string);
    let reason = reason.replace('\u{1}', "");
    let message = match path {
        Some(p) => format!("{p}: {reason}"),
        None => reason.clone(),
    };
    if reason.starts_with("invalid type") {
        PyTypeError::new_err(message)
    } else {
        PyValueError::new_err(message)
    }
}

/// Reads a scenario file as the CLI does (with the path file it names,
/// relative to it); errors are those of the CLI.
///
/// A file that is missing or cannot be read, the scenario file or a path
/// file it names (`reference.file`, `reference.replan[i].file`), raises the
/// `OSError` of its cause (`FileNotFoundError`, `PermissionError`,
/// `IsADirectoryError`); a file that reads but is not UTF-8 text is bad
/// input, a `ValueError`.
///
/// Its paths are checked ([`Scenario::check_paths`]), with the CLI's message.
pub fn load_file(path: &str) -> PyResult<Scenario> {
    let invalid = |e: wmr_mpc::Error| {
        let message = format!("invalid scenario {path}: {e}");
        exception(&e, message)
    };
    let scenario = Scenario::load(path).map_err(|e| match e {
        wmr_mpc::Error::Io {
            path: shown,
            reason,
        } => {
            let message = format!("cannot read scenario file {shown}: {reason}");
            match std::fs::read(path) {
                Ok(_) => PyValueError::new_err(message),
                Err(io) => os_error(io.kind(), message),
            }
        }
        e => invalid(e),
    })?;
    scenario.check_paths().map_err(invalid)?;
    Ok(scenario)
}

/// A view of one table of a scenario (`s.controller.mpc`): reads and
/// writes go to the scenario.
#[pyclass(name = "Section", module = "wmr_mpc", frozen)]
pub struct Section {
    scenario: Py<PyScenario>,
    path: String,
}

fn wrap<'py>(
    py: Python<'py>,
    scenario: Py<PyScenario>,
    key: String,
    value: Option<toml::Value>,
) -> PyResult<Bound<'py, PyAny>> {
    match value {
        None => Ok(py.None().into_bound(py)),
        Some(toml::Value::Table(_)) => Ok(Bound::new(
            py,
            Section {
                scenario,
                path: key,
            },
        )?
        .into_any()),
        Some(v) => toml_to_py(py, &v),
    }
}

#[pymethods]
impl Section {
    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let full = format!("{}.{name}", self.path);
        let value = self
            .scenario
            .borrow(py)
            .get_value(&full)
            .map_err(PyAttributeError::new_err)?;
        wrap(py, self.scenario.clone_ref(py), full, value)
    }

    fn __setattr__(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.__setitem__(py, name, value)
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let full = format!("{}.{key}", self.path);
        let value = self.scenario.borrow(py).lookup(&full)?;
        wrap(py, self.scenario.clone_ref(py), full, value)
    }

    fn __setitem__(&self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let full = format!("{}.{key}", self.path);
        guard(|| self.scenario.borrow_mut(py).set_py(&full, value))
    }

    fn __contains__(&self, py: Python<'_>, key: &str) -> bool {
        self.keys(py).iter().any(|k| k == key)
    }

    /// The settings of this table (set or not).
    fn keys(&self, py: Python<'_>) -> Vec<String> {
        known_keys(&self.scenario.borrow(py).table(), &self.path)
    }

    fn __dir__(&self, py: Python<'_>) -> Vec<String> {
        let mut names = self.keys(py);
        names.extend(["keys", "to_dict"].map(String::from));
        names
    }

    /// The table as a dict (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self.scenario.borrow(py).lookup(&self.path)? {
            Some(v) => toml_to_py(py, &v),
            None => Ok(PyDict::new(py).into_any()),
        }
    }

    /// Equal to a dict (or section) of the same settings.
    fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let other = match other.cast::<Section>() {
            Ok(o) => o.get().to_dict(py)?,
            Err(_) => other.clone(),
        };
        self.to_dict(py)?.eq(other)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("<{} {}>", self.path, self.to_dict(py)?.repr()?))
    }
}

#[pymethods]
impl PyScenario {
    /// The built-in `paper-circle`.
    #[new]
    fn new() -> Self {
        PyScenario {
            inner: Scenario::default(),
        }
    }

    /// A built-in scenario by name (`wmr_mpc.PRESETS`).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        guard(|| {
            Scenario::preset(name)
                .map_err(to_py)
                .and_then(checked)
                .map(|inner| PyScenario { inner })
        })
    }

    /// A scenario from TOML text (as in a scenario file), validated.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        guard(|| PyScenario::from_toml_text(text))
    }

    /// A scenario file (`wmr-mpc run FILE` reads the same file the same way).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let path = path.to_string_lossy().into_owned();
        guard(|| load_file(&path).map(|inner| PyScenario { inner }))
    }

    /// A scenario from a dict of settings: nested tables as dicts, omitted
    /// settings at their defaults.
    #[staticmethod]
    fn from_dict(settings: &Bound<'_, PyDict>) -> PyResult<Self> {
        let table = match py_to_toml("scenario", settings.as_any())? {
            toml::Value::Table(t) => t,
            _ => unreachable!("a dict is a table"),
        };
        guard(|| {
            if let Err(e) = table.clone().try_into::<Scenario>() {
                return Err(setting_error(&e.to_string()));
            }
            let text = toml::to_string(&table).map_err(|e| PyValueError::new_err(e.to_string()))?;
            PyScenario::from_toml_text(&text)
        })
    }

    /// The fully resolved scenario as TOML (every default spelled out):
    /// what `wmr-mpc run --print-config` prints.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Every setting as nested dicts (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &toml::Value::Table(self.table()))
    }

    /// Checks every value again (a scenario is always valid; kept for
    /// symmetry with the Rust API).
    fn validate(&self) -> PyResult<()> {
        guard(|| self.inner.validate().map_err(to_py))
    }

    /// The setting at the dotted `key` (`"controller.mpc.horizon"`);
    /// `default` if it is an unset option.
    #[pyo3(signature = (key, default = None))]
    fn get<'py>(
        slf: &Bound<'py, Self>,
        key: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let value = slf.borrow().lookup(key)?;
        match (value, default) {
            (None, Some(d)) => Ok(d),
            (v, _) => wrap(py, slf.clone().unbind(), key.to_string(), v),
        }
    }

    /// Sets the dotted `key` to `value` (`None`: back to the default).
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| self.set_py(key, value))
    }

    /// Sets several dotted keys at once (validated together, so that
    /// settings that must change together can).
    fn update(&mut self, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut list = Vec::new();
        for (k, v) in changes.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("setting names must be strings, got {k}"))
            })?;
            let value = if v.is_none() {
                None
            } else {
                Some(py_to_toml(&key, &v)?)
            };
            list.push((key, value));
        }
        guard(|| self.apply(&list))
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// The top-level settings.
    fn keys(&self) -> Vec<String> {
        known_keys(&self.table(), "")
    }

    fn __getattr__<'py>(slf: &Bound<'py, Self>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let value = slf
            .borrow()
            .get_value(name)
            .map_err(PyAttributeError::new_err)?;
        wrap(slf.py(), slf.clone().unbind(), name.to_string(), value)
    }

    fn __setattr__(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| self.set_py(name, value))
    }

    fn __getitem__<'py>(slf: &Bound<'py, Self>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let value = slf.borrow().lookup(key)?;
        wrap(slf.py(), slf.clone().unbind(), key.to_string(), value)
    }

    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| self.set_py(key, value))
    }

    fn __contains__(&self, key: &str) -> bool {
        self.get_value(key).is_ok()
    }

    fn __dir__(&self) -> Vec<String> {
        let mut names = self.keys();
        names.extend(
            [
                "preset",
                "from_toml",
                "load",
                "from_dict",
                "to_toml",
                "to_dict",
                "validate",
                "get",
                "set",
                "update",
                "copy",
                "keys",
            ]
            .map(String::from),
        );
        names
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyScenario>()
            .is_ok_and(|o| o.borrow().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, controller={:?}, duration={})",
            self.inner.name,
            self.inner.controller.kind.as_str(),
            self.inner.duration
        )
    }

    /// Pickles through the TOML text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let cls: Bound<'py, PyType> = py.get_type::<PyScenario>();
        let from_toml = cls.getattr("from_toml")?;
        PyTuple::new(
            py,
            [
                from_toml,
                PyTuple::new(py, [slf.borrow().inner.to_toml()])?.into_any(),
            ],
        )
    }
}

/// Names of the built-in scenarios.
pub fn presets() -> Vec<&'static str> {
    PRESETS.to_vec()
}
