//! Reading numbers, vectors and their sizes from Python objects: the one set of type rules of
//! the binding, used by `step`, `step_batch`, `set_state`, the configuration dict and the
//! analysis helpers alike.
//!
//! **A real number** is a Python `float` (or a subclass, such as `numpy.float64`), an `int`
//! other than `bool` (an `int` too large for a float is refused), or a NumPy real scalar
//! (signed, unsigned or floating, e.g. `numpy.float32`, `numpy.int64`). Nothing else is:
//! `bool`, `complex`, `str`, `bytes`, `Decimal`, `Fraction`, 0-d arrays, NumPy `bool_`,
//! complex and `datetime64` scalars are a `TypeError`.
//!
//! **A vector** is a `list`, a `tuple` or another sequence of real numbers, or a 1-D NumPy
//! array of a real dtype (signed, unsigned, floating). Masked arrays are refused (their masked
//! entries would be read). The fast paths are an exact `list` or `tuple` of `float`s and an
//! aligned 1-D `float64` array in native byte order, read in place through its strides.
//!
//! **Sizes before contents**: a sequence is measured with `len()` and an array by its shape
//! before anything is read, and never more than the capacity of the destination is read or
//! allocated, so an oversized argument is refused in `O(1)` time and memory.
//!
//! **Exceptions**: an exception raised while converting a value (by `__float__`, `__index__`,
//! `__len__`, `__getitem__` or `__array__`) is never swallowed. `KeyboardInterrupt`,
//! `SystemExit`, `MemoryError` and any other `BaseException` that is not an `Exception`
//! propagate as they are; an ordinary exception becomes the `__cause__` of the `TypeError`
//! that names the argument.
//!
//! Failures are returned as [`ArgError`] values and turned into Python exceptions only by
//! [`ArgError::into_pyerr`], after every borrow of the controller has been released.

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyMemoryError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyFloat, PyInt, PyList, PySequence, PyString, PyTuple,
};

use crate::errors;

/// A Python object imported once per interpreter, named by its module and attribute.
struct Cached {
    /// The module.
    module: &'static str,
    /// The attribute of the module.
    name: &'static str,
    /// The object, once imported.
    cell: PyOnceLock<Py<PyAny>>,
}

impl Cached {
    /// `module.name`, not imported yet.
    const fn new(module: &'static str, name: &'static str) -> Self {
        Self {
            module,
            name,
            cell: PyOnceLock::new(),
        }
    }

    /// The object, imported on the first call.
    fn get<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyAny>> {
        self.cell.import(py, self.module, self.name)
    }
}

static ARRAY: Cached = Cached::new("numpy", "array");
static ASARRAY: Cached = Cached::new("numpy", "asarray");
static FLOAT64: Cached = Cached::new("numpy", "float64");
/// The base class of NumPy scalars.
static GENERIC: Cached = Cached::new("numpy", "generic");
static MASKED: Cached = Cached::new("numpy.ma", "MaskedArray");

/// Imports the NumPy objects used by the slow paths, so that no first call pays for them.
pub(crate) fn warm_up(py: Python<'_>) -> PyResult<()> {
    for cached in [&ARRAY, &ASARRAY, &FLOAT64, &GENERIC, &MASKED] {
        cached.get(py)?;
    }
    // Loads NumPy's C API (the first array check of a process would otherwise pay for it).
    let probe = PyArray1::<f64>::zeros(py, 1, false);
    let _ = probe.as_any().cast::<PyArray1<f64>>()?.is_aligned();
    Ok(())
}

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
    /// A Python exception, raised while reading the argument or built from one.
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

/// Whether `err` must propagate as it is: `MemoryError` and every `BaseException` that is not
/// an `Exception` (`KeyboardInterrupt`, `SystemExit`, `GeneratorExit`).
pub(crate) fn is_fatal(py: Python<'_>, err: &PyErr) -> bool {
    err.is_instance_of::<PyMemoryError>(py) || !err.is_instance_of::<PyException>(py)
}

/// The exception for a conversion that raised `err`: `err` itself if it is fatal
/// ([`is_fatal`]), else a `TypeError(message)` whose `__cause__` is `err`.
pub(crate) fn conversion_error(py: Python<'_>, err: PyErr, message: String) -> PyErr {
    if is_fatal(py, &err) {
        return err;
    }
    let wrapped = PyTypeError::new_err(message);
    wrapped.set_cause(py, Some(err));
    wrapped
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
    let array = ARRAY.get(py)?;
    let float64 = FLOAT64.get(py)?;
    array.call1((obj, float64))
}

/// `numpy.asarray(obj)`.
pub(crate) fn asarray<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    ASARRAY.get(obj.py())?.call1((obj,))
}

/// Whether `obj` is text or bytes (sequences that must never be read as numbers).
pub(crate) fn is_text(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<PyByteArray>()
}

/// Whether `obj` is a NumPy masked array.
pub(crate) fn is_masked(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let masked = MASKED.get(obj.py())?;
    obj.is_instance(masked.as_any())
}

/// Whether a NumPy dtype kind is real-valued: signed, unsigned or floating (`bool`,
/// `complex`, `datetime64`, text and `object` are not real numbers here).
pub(crate) fn is_real_kind(kind: u8) -> bool {
    matches!(kind, b'i' | b'u' | b'f')
}

/// A real number (module documentation): `Ok(Some(value))`, `Ok(None)` if `obj` is not one,
/// or the exception its conversion raised (an `int` too large for a float is `Ok(None)`).
#[inline]
pub(crate) fn real(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if let Ok(f) = obj.cast_exact::<PyFloat>() {
        return Ok(Some(f.value()));
    }
    real_slow(obj)
}

/// The slow path of [`real`].
#[cold]
fn real_slow(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() {
        return Ok(None);
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        // A float subclass (`numpy.float64`): its value, without calling `__float__`.
        return Ok(Some(f.value()));
    }
    if obj.is_instance_of::<PyInt>() {
        return match obj.extract::<f64>() {
            Ok(v) => Ok(Some(v)),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(py) => Ok(None),
            Err(e) => Err(e),
        };
    }
    let generic = GENERIC.get(py)?;
    if obj.is_instance(generic.as_any())? {
        let dtype = obj.getattr(pyo3::intern!(py, "dtype"))?;
        let kind = dtype
            .cast::<numpy::PyArrayDescr>()
            .map(|d| d.kind())
            .unwrap_or(b'O');
        if is_real_kind(kind) {
            return obj.extract::<f64>().map(Some);
        }
    }
    Ok(None)
}

/// The message for an object that is not a real number.
fn not_real(location: &str, obj: &Bound<'_, PyAny>) -> String {
    let py = obj.py();
    if obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>() {
        let bits = obj
            .call_method0(pyo3::intern!(py, "bit_length"))
            .and_then(|b| b.extract::<u64>())
            .unwrap_or(0);
        return format!(
            "{location}: expected a real number, got int (too large for a float, {bits} bits)"
        );
    }
    format!("{location}: expected a real number, got {}", type_name(obj))
}

/// A real number at `location` (e.g. `"x[1]"` or `"alpha"`), as an [`ArgError`].
pub(crate) fn real_at(obj: &Bound<'_, PyAny>, location: &str) -> Result<f64, ArgError> {
    match real(obj) {
        Ok(Some(v)) => Ok(v),
        Ok(None) => Err(ArgError::Type(not_real(location, obj))),
        Err(e) => Err(ArgError::Py(conversion_error(
            obj.py(),
            e,
            not_real(location, obj),
        ))),
    }
}

/// Reads the scalar argument `name` (see the module documentation).
#[inline(always)]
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
    real_at(obj, name)
}

/// Reads one item of a sequence argument, or explains why it is not a number.
#[inline]
fn item(len: usize, obj: &Bound<'_, PyAny>, name: &'static str, i: usize) -> Result<f64, ArgError> {
    if let Ok(f) = obj.cast_exact::<PyFloat>() {
        return Ok(f.value());
    }
    item_slow(len, obj, name, i)
}

/// The slow path of [`item`]: a nested sequence is a shape error, anything else a type error.
#[cold]
fn item_slow(
    len: usize,
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    i: usize,
) -> Result<f64, ArgError> {
    match real(obj) {
        Ok(Some(v)) => return Ok(v),
        Ok(None) => {}
        Err(e) => {
            let message = not_real(&format!("{name}[{i}]"), obj);
            return Err(ArgError::Py(conversion_error(obj.py(), e, message)));
        }
    }
    if !is_text(obj) {
        if let Some(arr) = obj.cast::<PyUntypedArray>().ok().filter(|a| a.ndim() > 0) {
            let mut shape = vec![len];
            shape.extend_from_slice(arr.shape());
            return Err(ArgError::Shape {
                argument: name,
                shape,
            });
        }
        if let Some(seq) = obj
            .cast::<PySequence>()
            .ok()
            .filter(|_| obj.cast::<PyUntypedArray>().is_err())
        {
            let inner = seq.len()?;
            return Err(ArgError::Shape {
                argument: name,
                shape: vec![len, inner],
            });
        }
    }
    real_at(obj, &format!("{name}[{i}]")).map(|_| 0.0)
}

/// A `TypeError` for an argument that is not a vector of real numbers.
fn not_vector(name: &str, obj: &Bound<'_, PyAny>) -> ArgError {
    ArgError::Type(format!(
        "{name}: expected a sequence or 1-D array of real numbers, got {}",
        type_name(obj)
    ))
}

/// Reads the 1-D argument `name` into `buf` and returns its length. Entries beyond
/// `buf.len()` are neither read nor converted (the caller refuses such a length), so an
/// argument of any size costs `O(buf.len())`.
#[inline(always)]
pub(crate) fn vector(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    buf: &mut [f64],
) -> Result<usize, ArgError> {
    if let Ok(list) = obj.cast_exact::<PyList>() {
        let len = list.len();
        if len <= buf.len() {
            for (i, slot) in buf.iter_mut().enumerate().take(len) {
                *slot = item(len, &list.get_item(i)?, name, i)?;
            }
        }
        return Ok(len);
    }
    if let Ok(tuple) = obj.cast_exact::<PyTuple>() {
        let len = tuple.len();
        if len <= buf.len() {
            for (i, slot) in buf.iter_mut().enumerate().take(len) {
                *slot = item(len, &*tuple.get_borrowed_item(i)?, name, i)?;
            }
        }
        return Ok(len);
    }
    if obj.is_exact_instance_of::<PyUntypedArray>() {
        if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
            if arr.is_aligned() {
                return Ok(read_array(arr, buf));
            }
        }
    }
    vector_slow(obj, name, buf)
}

/// Copies the elements of an aligned 1-D `float64` array (any strides) into `buf`; returns
/// its length. (Reading an unaligned array in place would be undefined behaviour.)
#[inline]
fn read_array(arr: &Bound<'_, PyArray1<f64>>, buf: &mut [f64]) -> usize {
    let len = arr.len();
    if len <= buf.len() {
        for (i, slot) in buf.iter_mut().enumerate().take(len) {
            // `i < len`, so the element exists; NaN would be refused by the core anyway.
            *slot = arr.get_owned(i).unwrap_or(f64::NAN);
        }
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
        return Err(not_vector(name, obj));
    }
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if is_masked(obj)? {
            return Err(ArgError::Type(format!(
                "{name}: masked arrays are not accepted (fill or compress it first)"
            )));
        }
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
        let len = arr.len();
        if len > buf.len() {
            return Ok(len);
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
        if len <= buf.len() {
            for (i, slot) in buf.iter_mut().enumerate().take(len) {
                *slot = item(len, &seq.get_item(i)?, name, i)?;
            }
        }
        return Ok(len);
    }
    Err(not_vector(name, obj))
}

/// Reads a 1-D argument of at most `cap` entries into a new vector; a longer one is a shape
/// error against `expected`, found without reading it.
pub(crate) fn vector_capped(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    cap: usize,
) -> Result<Vec<f64>, ArgError> {
    let mut buf = [0.0; 2 * fxtc_core::MAX_ORDER];
    let room = buf.get_mut(..cap).unwrap_or(&mut []);
    let len = vector(obj, name, room)?;
    if len > cap {
        return Err(ArgError::Shape {
            argument: name,
            shape: vec![len],
        });
    }
    Ok(buf.get(..len).unwrap_or(&[]).to_vec())
}

/// A vector of exactly `len` numbers (`len` at most `2 MAX_ORDER`): the rules of
/// [`vector_capped`], and an [`ArgError::Shape`] for any other length.
pub(crate) fn vector_exact(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    len: usize,
) -> Result<Vec<f64>, ArgError> {
    let values = vector_capped(obj, name, len)?;
    if values.len() != len {
        return Err(ArgError::Shape {
            argument: name,
            shape: vec![values.len()],
        });
    }
    Ok(values)
}
