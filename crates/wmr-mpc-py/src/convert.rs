//! Conversions between Python values and the library's: fixed-size vectors
//! and point arrays from numpy arrays or sequences (checked for shape, type
//! and finiteness, the error naming the argument), and TOML or JSON values
//! to and from Python objects.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `N` finite numbers from a 1-D numpy array or a sequence; `what` names
/// the argument and its parts in errors (`"pose (x, y, yaw)"`).
pub fn vector<const N: usize>(
    name: &str,
    what: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<[f64; N]> {
    let mut out = [0.0; N];
    if let Ok(array) = obj.cast::<PyArrayDyn<f64>>() {
        // The fast path: a float64 array.
        let shape = array.shape();
        if shape != [N] {
            return Err(PyValueError::new_err(format!(
                "{name} must be {N} numbers {what}, got an array of shape {}",
                shape_text(shape)
            )));
        }
        let view = array.readonly();
        for (o, x) in out.iter_mut().zip(view.as_array().iter()) {
            *o = *x;
        }
    } else {
        let items = sequence(name, obj)?;
        if items.len() != N {
            let shape = match obj.getattr("shape") {
                Ok(s) => format!("an array of shape {s}"),
                Err(_) => format!("{} values", items.len()),
            };
            return Err(PyValueError::new_err(format!(
                "{name} must be {N} numbers {what}, got {shape}"
            )));
        }
        for (i, (o, item)) in out.iter_mut().zip(&items).enumerate() {
            *o = number(&format!("{name}[{i}]"), item)?;
        }
    }
    check_finite(name, &out)?;
    Ok(out)
}

/// The rows of an `(n, k)` array of finite numbers for `k` in `widths`
/// (a numpy array or a sequence of sequences).
pub fn rows(name: &str, widths: &[usize], obj: &Bound<'_, PyAny>) -> PyResult<(usize, Vec<f64>)> {
    let expected = widths
        .iter()
        .map(|w| format!("(n, {w})"))
        .collect::<Vec<_>>()
        .join(" or ");
    if let Ok(array) = obj.cast::<PyArrayDyn<f64>>() {
        let shape = array.shape().to_vec();
        if shape.len() != 2 || !widths.contains(&shape[1]) {
            return Err(PyValueError::new_err(format!(
                "{name} must be an array of shape {expected}, got shape {}",
                shape_text(&shape)
            )));
        }
        let values: Vec<f64> = array.readonly().as_array().iter().copied().collect();
        check_finite_rows(name, shape[1], &values).map(|()| (shape[1], values))
    } else {
        let items = sequence(name, obj)?;
        let mut width = None;
        let mut values = Vec::new();
        for (i, item) in items.iter().enumerate() {
            let row = sequence(&format!("{name}[{i}]"), item)?;
            if !widths.contains(&row.len()) || width.is_some_and(|w| w != row.len()) {
                return Err(PyValueError::new_err(format!(
                    "{name} must be an array of shape {expected}, but row {i} has {} values",
                    row.len()
                )));
            }
            width = Some(row.len());
            for (j, x) in row.iter().enumerate() {
                values.push(number(&format!("{name}[{i}][{j}]"), x)?);
            }
        }
        let width = width.ok_or_else(|| {
            PyValueError::new_err(format!(
                "{name} must be an array of shape {expected}, got no rows"
            ))
        })?;
        check_finite_rows(name, width, &values).map(|()| (width, values))
    }
}

/// Refuses NaN and infinities in rows of `width` values, naming the first
/// one as `name[i][j]`.
fn check_finite_rows(name: &str, width: usize, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => Err(PyValueError::new_err(format!(
            "{name}[{}][{}] = {}: must be finite",
            k / width,
            k % width,
            values[k]
        ))),
    }
}

/// The items of a sequence (list, tuple, array): refuses strings and
/// mappings, which Python would also iterate.
fn sequence<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let kind = obj.get_type().name()?;
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyDict>() {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a sequence or an array of numbers, not {kind}"
        )));
    }
    let iter = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a sequence or an array of numbers, not {kind}"
        ))
    })?;
    iter.collect()
}

/// One number (a float, an int or a numpy scalar; not a bool or a string).
pub fn number(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    // numpy's complex scalars convert to float, dropping the imaginary part.
    // numpy's booleans (`numpy.bool_`) convert to float too.
    let numpy_bool = obj
        .get_type()
        .name()
        .is_ok_and(|n| n == "bool_" || n == "bool");
    if obj.is_instance_of::<PyBool>()
        || numpy_bool
        || obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyComplex>()
    {
        return Err(not_a_number(name, obj));
    }
    obj.extract::<f64>().map_err(|_| not_a_number(name, obj))
}

fn not_a_number(name: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    let kind = obj
        .get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string());
    let repr = obj
        .repr()
        .map_or_else(|_| "?".to_string(), |r| r.to_string());
    PyTypeError::new_err(format!("{name} = {repr}: must be a number, not {kind}"))
}

/// Refuses NaN and infinities, naming the first one.
pub fn check_finite(name: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(PyValueError::new_err(format!(
            "{name}[{i}] = {}: must be finite",
            values[i]
        ))),
    }
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A JSON value as a Python object (`null` is `None`).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A TOML value as a Python object (tables are dicts, arrays lists).
pub fn toml_to_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    use toml::Value;
    Ok(match v {
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(x) => PyFloat::new(py, *x).into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(toml_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, item) in table {
                dict.set_item(k, toml_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A Python value as TOML (`key` names it in errors). `None` has no TOML
/// form: the caller removes the key instead.
pub fn py_to_toml(key: &str, obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use toml::Value;
    // A path or a reference: its `[reference]` table.
    if let Ok(p) = obj.cast::<crate::path::PyPath>() {
        return p.get().reference_table();
    }
    if let Ok(r) = obj.cast::<crate::reference::PyReference>() {
        return r.get().reference_table();
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Boolean(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj.extract::<i64>().map(Value::Integer).map_err(|_| {
            PyValueError::new_err(format!("{key} = {obj}: does not fit a 64-bit integer"))
        });
    }
    if let Ok(x) = obj.cast::<PyFloat>() {
        return Ok(Value::Float(x.value()));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in dict.iter() {
            let k: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("{key}: setting names must be strings, got {k}"))
            })?;
            if !item.is_none() {
                let value = py_to_toml(&format!("{key}.{k}"), &item)?;
                table.insert(k, value);
            }
        }
        return Ok(Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()?
            .enumerate()
            .map(|(i, item)| py_to_toml(&format!("{key}[{i}]"), &item?))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(Value::Array(items));
    }
    // numpy arrays and scalars: their Python equivalent.
    if let Ok(plain) = obj.call_method0("tolist") {
        if !plain.is(obj) {
            return py_to_toml(key, &plain);
        }
    }
    let kind = obj.get_type().name()?;
    Err(PyTypeError::new_err(format!(
        "{key} = {}: a scenario holds numbers, strings, booleans, lists and dicts, not {kind}",
        obj.repr()?
    )))
}
