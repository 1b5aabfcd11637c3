//! Scalar arguments read by hand, so a wrong type or range raises `ValueError` naming the
//! parameter (PyO3's own conversion errors do not always name it).
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBool;

fn bad(name: &str, v: &Bound<'_, PyAny>, want: &str) -> PyErr {
    let shown = v.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into());
    PyValueError::new_err(format!("{name} = {shown}: expected {want}"))
}

/// A whole number ≥ 0 (Python int or numpy integer; not a bool).
pub fn count(v: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    if v.is_instance_of::<PyBool>() {
        return Err(bad(name, v, "a whole number >= 0, not a bool"));
    }
    v.extract::<u64>().map_err(|_| bad(name, v, "a whole number >= 0"))
}

/// [`count`] as a `usize`.
pub fn size(v: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    usize::try_from(count(v, name)?).map_err(|_| bad(name, v, "a smaller whole number"))
}

/// A whole number (Python int or numpy integer; not a bool).
pub fn int(v: &Bound<'_, PyAny>, name: &str) -> PyResult<i64> {
    if v.is_instance_of::<PyBool>() {
        return Err(bad(name, v, "a whole number, not a bool"));
    }
    v.extract::<i64>().map_err(|_| bad(name, v, "a whole number"))
}

/// A real number (float, int, numpy scalar).
pub fn real(v: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if v.is_instance_of::<PyBool>() {
        return Err(bad(name, v, "a number, not a bool"));
    }
    // Floats, ints and numpy scalars (through __float__).
    v.extract::<f64>().map_err(|_| bad(name, v, "a number"))
}

/// A truth value: `True`/`False` or a numpy bool.
pub fn flag(v: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    v.extract::<bool>().map_err(|_| bad(name, v, "True or False"))
}

/// Text.
pub fn text(v: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    v.extract::<String>().map_err(|_| bad(name, v, "a string"))
}

/// An optional argument: None when absent or None.
pub fn opt<'py, T>(
    v: Option<&Bound<'py, PyAny>>,
    name: &str,
    read: fn(&Bound<'py, PyAny>, &str) -> PyResult<T>,
) -> PyResult<Option<T>> {
    match v {
        Some(v) if !v.is_none() => read(v, name).map(Some),
        _ => Ok(None),
    }
}
