//! Reading step arguments from Python objects, fast path first.
//!
//! A vector argument (`x`, a state vector) is read, in this order, from
//!
//! 1. a `list` or `tuple` whose items are exact `float`s (or other real numbers),
//! 2. a 1-D, aligned `float64` NumPy array in native byte order, contiguous or not: its
//!    elements are read in place through the array's strides (no copy, no temporary object,
//!    no borrow bookkeeping),
//! 3. anything else that is a real-valued sequence or array (`int`/`float32`/`bool` arrays,
//!    byte-swapped or unaligned arrays, other sequences): converted with
//!    `numpy.array(x, float64)` or item by item. This path may create temporary objects.
//!
//! A scalar argument is read from an exact `float` first, then from any object with
//! `__float__` (`int`, NumPy scalars, 0-d arrays), refusing `bool` for `dt`, strings, and
//! arrays with a dimension.
//!
//! Failures are returned as [`ArgError`] values and turned into Python exceptions only by
//! [`ArgError::into_pyerr`], after every borrow of the controller has been released.

use numpy::{
    PyArray1, PyArrayDescr, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyComplex, PyFloat, PyInt, PyList, PySequence, PyString, PyTuple,
};

use crate::errors;

/// `numpy.array`.
static ARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
/// `numpy.shape`.
static SHAPE: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
/// `numpy.float64`.
static FLOAT64: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// Why an argument could not be read.
#[derive(Debug)]
pub(crate) enum ArgError {
    /// The argument has the wrong Python type (a `TypeError`).
    Type(String),
    /// The argument has the wrong shape (an `InputError`); the expected shape is filled in by
    /// [`ArgError::into_pyerr`].
    Shape {
        /// The argument's name.
        argument: &'static str,
        /// Its actual shape.
        shape: Vec<usize>,
    },
    /// Any other invalid value (an `InputError` with this message).
    Input {
        /// The argument's name.
        argument: &'static str,
        /// The message.
        message: String,
    },
    /// A Python exception raised while reading the argument.
    Py(PyErr),
}

impl From<PyErr> for ArgError {
    fn from(err: PyErr) -> Self {
        Self::Py(err)
    }
}

impl ArgError {
    /// The Python exception; `expected` is the shape the argument should have had.
    pub(crate) fn into_pyerr(self, py: Python<'_>, expected: &[usize]) -> PyErr {
        match self {
            Self::Type(message) => errors::type_error(message),
            Self::Shape { argument, shape } => errors::input_error(
                py,
                &format!(
                    "{argument}: expected shape {}, got {}",
                    fmt_shape(expected),
                    fmt_shape(&shape)
                ),
                argument,
            ),
            Self::Input { argument, message } => errors::input_error(py, &message, argument),
            Self::Py(err) => err,
        }
    }
}

/// A shape written like a Python tuple: `()`, `(3,)`, `(2, 2)`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [] => "()".to_owned(),
        [one] => format!("({one},)"),
        more => {
            let inner: Vec<String> = more.iter().map(ToString::to_string).collect();
            format!("({})", inner.join(", "))
        }
    }
}

/// The name of an object's type, for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "object".to_owned(), |n| n.to_string())
}

/// `numpy.array(obj, dtype=numpy.float64)`: always a new aligned, C-contiguous array.
pub(crate) fn float64_copy<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    let array = ARRAY.import(py, "numpy", "array")?;
    let float64 = FLOAT64.import(py, "numpy", "float64")?;
    array.call1((obj, float64))
}

/// `numpy.shape(obj)`, if NumPy can tell (ragged nested lists cannot).
fn numpy_shape(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    let shape = SHAPE.import(obj.py(), "numpy", "shape").ok()?;
    shape.call1((obj,)).ok()?.extract::<Vec<usize>>().ok()
}

/// Whether `obj` is text or bytes (sequences that must never be read as numbers).
fn is_text(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<PyByteArray>()
}

/// Whether a NumPy dtype kind is real-valued: signed, unsigned or floating (`bool` and
/// `complex` are not real numbers here).
fn is_real_kind(kind: u8) -> bool {
    matches!(kind, b'i' | b'u' | b'f')
}

/// A real number: an exact `float` or `int` (fast), or any other object with `__float__`
/// except `bool`, `complex`, text, NumPy bool/complex scalars and arrays with a dimension.
/// `None` if `obj` is not one.
pub(crate) fn real(obj: &Bound<'_, PyAny>) -> Option<f64> {
    if let Ok(f) = obj.cast_exact::<PyFloat>() {
        return Some(f.value());
    }
    if obj.is_exact_instance_of::<PyInt>() {
        return obj.extract::<f64>().ok();
    }
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyComplex>() || is_text(obj) {
        return None;
    }
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 0 || !is_real_kind(arr.dtype().kind()) {
            return None;
        }
    } else if let Ok(dtype) = obj.getattr(intern!(obj.py(), "dtype")) {
        // A NumPy scalar: refuse bool and complex ones (`float()` of a complex scalar only
        // warns and drops the imaginary part).
        if let Ok(descr) = dtype.cast::<PyArrayDescr>() {
            if !is_real_kind(descr.kind()) {
                return None;
            }
        }
    }
    obj.extract::<f64>().ok()
}

/// Reads the scalar argument `name` (see the module documentation).
#[inline]
pub(crate) fn scalar(obj: &Bound<'_, PyAny>, name: &'static str) -> Result<f64, ArgError> {
    if let Ok(f) = obj.cast_exact::<PyFloat>() {
        return Ok(f.value());
    }
    scalar_slow(obj, name)
}

/// The slow path of [`scalar`].
#[cold]
fn scalar_slow(obj: &Bound<'_, PyAny>, name: &'static str) -> Result<f64, ArgError> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 0 {
            return Err(ArgError::Input {
                argument: name,
                message: format!(
                    "{name}: expected a scalar, got an array of shape {}",
                    fmt_shape(arr.shape())
                ),
            });
        }
    }
    real(obj).ok_or_else(|| {
        ArgError::Type(format!(
            "{name}: expected a real number, got {}",
            type_name(obj)
        ))
    })
}

/// Reads one item of a sequence argument, or explains why it is not a number.
#[inline]
fn item(
    seq: &Bound<'_, PyAny>,
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    i: usize,
) -> Result<f64, ArgError> {
    if let Ok(f) = obj.cast_exact::<PyFloat>() {
        return Ok(f.value());
    }
    item_slow(seq, obj, name, i)
}

/// The slow path of [`item`]: a nested sequence is a shape error, anything else a type error.
#[cold]
fn item_slow(
    seq: &Bound<'_, PyAny>,
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    i: usize,
) -> Result<f64, ArgError> {
    if let Some(v) = real(obj) {
        return Ok(v);
    }
    let nested =
        !is_text(obj) && (obj.cast::<PySequence>().is_ok() || obj.cast::<PyUntypedArray>().is_ok());
    if nested {
        if let Some(shape) = numpy_shape(seq) {
            return Err(ArgError::Shape {
                argument: name,
                shape,
            });
        }
    }
    Err(ArgError::Type(format!(
        "{name}[{i}]: expected a real number, got {}",
        type_name(obj)
    )))
}

/// Reads the 1-D argument `name` into `buf` and returns its length. Entries beyond
/// `buf.len()` are not read (the caller rejects such a length anyway).
#[inline]
pub(crate) fn vector(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    buf: &mut [f64],
) -> Result<usize, ArgError> {
    if obj.is_exact_instance_of::<PyList>() {
        if let Ok(list) = obj.cast_exact::<PyList>() {
            let len = list.len();
            for (i, slot) in buf.iter_mut().enumerate().take(len) {
                *slot = item(obj, &list.get_item(i)?, name, i)?;
            }
            return Ok(len);
        }
    }
    if obj.is_exact_instance_of::<PyTuple>() {
        if let Ok(tuple) = obj.cast_exact::<PyTuple>() {
            let len = tuple.len();
            for (i, slot) in buf.iter_mut().enumerate().take(len) {
                *slot = item(obj, &tuple.get_borrowed_item(i)?.to_owned(), name, i)?;
            }
            return Ok(len);
        }
    }
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        if arr.is_aligned() {
            return Ok(read_array(arr, buf));
        }
    }
    vector_slow(obj, name, buf)
}

/// Copies the elements of an aligned 1-D `float64` array (any strides) into `buf`; returns
/// its length. (Reading an unaligned array in place would be undefined behaviour.)
#[inline]
fn read_array(arr: &Bound<'_, PyArray1<f64>>, buf: &mut [f64]) -> usize {
    let len = arr.len();
    for (i, slot) in buf.iter_mut().enumerate().take(len) {
        // `i < len`, so the element exists; NaN would be rejected by the core anyway.
        *slot = arr.get_owned(i).unwrap_or(f64::NAN);
    }
    len
}

/// The slow path of [`vector`]: other arrays and sequences.
#[cold]
fn vector_slow(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    buf: &mut [f64],
) -> Result<usize, ArgError> {
    if is_text(obj) {
        return Err(ArgError::Type(format!(
            "{name}: expected a sequence or 1-D array of real numbers, got {}",
            type_name(obj)
        )));
    }
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            return Err(ArgError::Shape {
                argument: name,
                shape: arr.shape().to_vec(),
            });
        }
        let kind = arr.dtype().kind();
        if !is_real_kind(kind) {
            return Err(ArgError::Type(format!(
                "{name}: expected a real-valued array, got dtype {}",
                arr.dtype()
            )));
        }
        // A copy: `asarray` would return an unaligned float64 array as it is.
        let converted = float64_copy(obj)?;
        let arr = converted
            .cast::<PyArray1<f64>>()
            .map_err(|e| ArgError::Py(e.into()))?;
        return Ok(read_array(arr, buf));
    }
    if let Ok(seq) = obj.cast::<PySequence>() {
        let len = seq.len()?;
        for (i, slot) in buf.iter_mut().enumerate().take(len) {
            *slot = item(obj, &seq.get_item(i)?, name, i)?;
        }
        return Ok(len);
    }
    Err(ArgError::Type(format!(
        "{name}: expected a sequence or 1-D array of real numbers, got {}",
        type_name(obj)
    )))
}

/// Reads a 1-D argument of any length into a new vector (configuration and batch use).
pub(crate) fn vector_owned(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
) -> Result<Vec<f64>, ArgError> {
    // Find the length without reading, then read into a buffer of that size.
    let len = if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            return Err(ArgError::Shape {
                argument: name,
                shape: arr.shape().to_vec(),
            });
        }
        arr.len()
    } else if is_text(obj) {
        return Err(ArgError::Type(format!(
            "{name}: expected a sequence or 1-D array of real numbers, got {}",
            type_name(obj)
        )));
    } else if let Ok(seq) = obj.cast::<PySequence>() {
        seq.len()?
    } else {
        return Err(ArgError::Type(format!(
            "{name}: expected a sequence or 1-D array of real numbers, got {}",
            type_name(obj)
        )));
    };
    let mut out = vec![0.0; len];
    let got = vector(obj, name, &mut out)?;
    out.truncate(got);
    Ok(out)
}
