//! Mapping of `fxtc_core` errors to the Python exception classes of `fxtc.errors`.
//!
//! The classes are written in Python (`python/fxtc/errors.py`) so that the pure-Python modules
//! and this binding raise the very same types. They are imported once per interpreter and
//! cached in [`PyOnceLock`] cells; an instance is built only when an error is raised, never on
//! the success path.
//!
//! | core error                                   | Python exception                          |
//! |----------------------------------------------|-------------------------------------------|
//! | `ConfigError`                                | `ConfigError(message, field, index, value)` |
//! | `StepError::InputLength/NonFiniteInput/InvalidDt/DtTooLarge` | `InputError(message, argument)` |
//! | `StepError::BarrierViolation`                | `BarrierViolation(index, z, kb)`          |
//! | `StepError::NonFinite`                       | `NumericalError(message)`                 |
//! | `StateError`                                 | `InputError(message, "state")`            |
//! | `BoundError`                                 | `InputError` / `ConfigError`              |

use std::ffi::CString;

use fxtc_core::{BoundError, ConfigError, Field, Input, StateError, StepError, Value};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// The Python module holding the exception classes.
const MODULE: &str = "fxtc.errors";

/// `fxtc.errors.ConfigError`.
static CONFIG_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
/// `fxtc.errors.InputError`.
static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
/// `fxtc.errors.BarrierViolation`.
static BARRIER_VIOLATION: PyOnceLock<Py<PyType>> = PyOnceLock::new();
/// `fxtc.errors.NumericalError`.
static NUMERICAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
/// `fxtc.errors.FxtcWarning`.
static FXTC_WARNING: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Imports the exception classes once, at module initialisation.
pub(crate) fn warm_up(py: Python<'_>) -> PyResult<()> {
    for (cell, name) in [
        (&CONFIG_ERROR, "ConfigError"),
        (&INPUT_ERROR, "InputError"),
        (&BARRIER_VIOLATION, "BarrierViolation"),
        (&NUMERICAL_ERROR, "NumericalError"),
        (&FXTC_WARNING, "FxtcWarning"),
    ] {
        cell.import(py, MODULE, name)?;
    }
    Ok(())
}

/// Instantiates the cached class `name` of `fxtc.errors` with `args` and returns it as a
/// `PyErr`; a failure to import or instantiate is returned instead (never a panic).
fn raise<'py, A>(
    py: Python<'py>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
    args: A,
) -> PyErr
where
    A: pyo3::call::PyCallArgs<'py>,
{
    match cell.import(py, MODULE, name) {
        Ok(cls) => match cls.call1(args) {
            Ok(instance) => PyErr::from_value(instance),
            Err(err) => err,
        },
        Err(err) => err,
    }
}

/// A `ConfigError` built by the binding itself (type and structure problems of the dict).
pub(crate) fn config_error(
    py: Python<'_>,
    message: &str,
    field: Option<&str>,
    index: Option<usize>,
    value: Option<&Bound<'_, PyAny>>,
) -> PyErr {
    raise(
        py,
        &CONFIG_ERROR,
        "ConfigError",
        (message, field, index, value),
    )
}

/// The schema name of a core field located at `index` (`"kb"`, `"rbf[1].width"`).
fn field_name(field: Field, index: Option<usize>) -> String {
    match (field.is_rbf_member(), index) {
        (true, Some(i)) => format!("rbf[{i}].{}", field.name()),
        _ => field.name().to_owned(),
    }
}

/// A core `ConfigError`: the message is the core's `Display`, the field its schema name
/// (`"rbf[i].width"` for members of a network), the value a Python `int` for a count and a
/// `float` for a number.
pub(crate) fn from_config_error(py: Python<'_>, err: &ConfigError) -> PyErr {
    let message = err.to_string();
    let field = field_name(err.field, err.index);
    let value: Option<Bound<'_, PyAny>> = match err.value {
        Value::Real(v) => v.into_pyobject(py).ok().map(Bound::into_any),
        Value::Count(n) => n.into_pyobject(py).ok().map(Bound::into_any),
        Value::Absent => None,
    };
    config_error(py, &message, Some(&field), err.index, value.as_ref())
}

/// An `InputError` naming `argument`.
pub(crate) fn input_error(py: Python<'_>, message: &str, argument: &str) -> PyErr {
    raise(py, &INPUT_ERROR, "InputError", (message, argument))
}

/// A core `StepError` mapped to its Python class (module documentation).
pub(crate) fn from_step_error(py: Python<'_>, err: &StepError) -> PyErr {
    match *err {
        StepError::InputLength { .. } => input_error(py, &err.to_string(), "x"),
        StepError::NonFiniteInput { input, .. } => {
            let argument = match input {
                Input::X(_) => "x",
                Input::Xd => "xd",
                Input::XdDot => "xd_dot",
                Input::XdDdot => "xd_ddot",
            };
            input_error(py, &err.to_string(), argument)
        }
        StepError::InvalidDt { .. } | StepError::DtTooLarge { .. } => {
            input_error(py, &err.to_string(), "dt")
        }
        StepError::BarrierViolation { index, z, kb } => {
            raise(py, &BARRIER_VIOLATION, "BarrierViolation", (index, z, kb))
        }
        StepError::NonFinite { .. } => {
            raise(py, &NUMERICAL_ERROR, "NumericalError", (err.to_string(),))
        }
    }
}

/// A core `StateError` (bad plain state vector) as an `InputError` on `"state"`.
pub(crate) fn from_state_error(py: Python<'_>, err: &StateError) -> PyErr {
    input_error(py, &err.to_string(), "state")
}

/// A core `BoundError`: a bad analysis constant is an `InputError` naming it; a zero leakage
/// `r_i` or a too slow filter `tau_j` is a `ConfigError` on that field.
pub(crate) fn from_bound_error(py: Python<'_>, err: &BoundError, tau: &[f64]) -> PyErr {
    let message = err.to_string();
    match *err {
        BoundError::InvalidConstant { name, .. } => input_error(py, &message, name),
        BoundError::NoLeakage { index } => {
            let value = 0.0_f64.into_pyobject(py).ok().map(Bound::into_any);
            config_error(
                py,
                &message,
                Some("r"),
                index.checked_sub(1),
                value.as_ref(),
            )
        }
        BoundError::FilterTooSlow { index, .. } => {
            let position = index.checked_sub(2);
            let value = position
                .and_then(|p| tau.get(p).copied())
                .and_then(|v| v.into_pyobject(py).ok())
                .map(Bound::into_any);
            config_error(py, &message, Some("tau"), position, value.as_ref())
        }
    }
}

/// A `TypeError` with `message`.
pub(crate) fn type_error(message: String) -> PyErr {
    PyTypeError::new_err(message)
}

/// Emits `message` as an `fxtc.errors.FxtcWarning` (a `UserWarning`) attributed to the
/// caller; returns the exception if warnings are turned into errors.
pub(crate) fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let cls = FXTC_WARNING.import(py, MODULE, "FxtcWarning")?;
    // The message is built by the binding and contains no NUL byte; replace any to be safe.
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    PyErr::warn(py, cls.as_any(), &text, 1)
}
