//! Batch replay (`Controller.step_batch`) and the fixed-time bound.
//!
//! `step_batch` reads its arguments with the type rules of `step` (see [`crate::convert`]):
//! `x` is a 2-D real-valued array or a sequence of rows of real numbers, each column argument
//! a real number or a 1-D real-valued array or sequence. Shapes are checked before anything is
//! copied, and every buffer (the copied inputs and the results) is reserved up front with a
//! fallible reservation, so a batch too large for memory is a `MemoryError` raised before any
//! row is computed, never an abort. The GIL is released while the rows are computed.

use fxtc_core::{AnalysisConstants, Controller, FixedTimeBound, Inputs, StepError};
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PySequence};

use crate::controller::PyController;
use crate::convert::{
    asarray, conversion_error, float64_copy, fmt_shape, is_masked, is_real_kind, is_text, real,
    real_at, scalar, type_name, vector_capped, vector_exact, ArgError,
};
use crate::dispatch::with_controller;
use crate::errors;

/// The inputs of a whole batch, row-major.
struct Batch {
    /// Order `n`.
    n: usize,
    /// `K * n` states.
    x: Vec<f64>,
    /// `xd, xd_dot, xd_ddot, dt`, each `K` values.
    cols: [Vec<f64>; 4],
}

/// The results of a batch up to the first failing row.
struct BatchOut {
    /// `u` per completed row.
    u: Vec<f64>,
    /// `z`, `n` per row.
    z: Vec<f64>,
    /// `varrho`, `n` per row.
    varrho: Vec<f64>,
    /// `theta_hat` after each row, `n` per row.
    theta_hat: Vec<f64>,
    /// `s_2..s_n` after each row, `n - 1` per row.
    s: Vec<f64>,
    /// The failing row and its error.
    error: Option<(usize, StepError)>,
}

/// A vector of `len` zeros, or a `MemoryError` (never an abort).
fn zeros(len: usize) -> PyResult<Vec<f64>> {
    let mut v = room(len, "the batch")?;
    v.resize(len, 0.0);
    Ok(v)
}

/// An empty vector with room for `len` numbers, or a `MemoryError`.
fn reserve(len: usize) -> PyResult<Vec<f64>> {
    room(len, "the results")
}

/// An empty vector with room for `len` numbers of `what`, or a `MemoryError` naming them.
fn room(len: usize, what: &str) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        PyMemoryError::new_err(format!(
            "step_batch: cannot allocate {len} numbers for {what}"
        ))
    })?;
    Ok(v)
}

/// `rows * cols`, or a `MemoryError` if it overflows.
fn product(rows: usize, cols: usize) -> PyResult<usize> {
    rows.checked_mul(cols)
        .ok_or_else(|| PyMemoryError::new_err("step_batch: the batch is too large"))
}

/// Replays `batch` on `c`, stopping at the first error (the state is then as after the
/// previous row). `out` has room for every row.
fn run<const N: usize, const L: usize, const D: usize>(
    c: &mut Controller<N, L, D>,
    batch: &Batch,
    out: &mut BatchOut,
) {
    let n = batch.n;
    let [xd, xd_dot, xd_ddot, dt] = &batch.cols;
    let rows = batch
        .x
        .chunks_exact(n.max(1))
        .zip(xd)
        .zip(xd_dot)
        .zip(xd_ddot)
        .zip(dt)
        .enumerate();
    for (k, ((((row, &xd), &xd_dot), &xd_ddot), &dt)) in rows {
        let inputs = Inputs {
            x: core::array::from_fn(|i| row.get(i).copied().unwrap_or(0.0)),
            xd,
            xd_dot,
            xd_ddot,
        };
        match c.step_inputs(&inputs, dt) {
            Ok(o) => {
                out.u.push(o.u);
                out.z.extend(o.stages().iter().map(|t| t.z));
                out.varrho.extend(o.stages().iter().map(|t| t.varrho));
            }
            Err(e) => {
                out.error = Some((k, e));
                break;
            }
        }
        let state = c.state();
        out.theta_hat.extend(state.theta_hat.iter().take(n));
        out.s.extend(state.s.iter().take(n.saturating_sub(1)));
    }
}

/// A `(rows, cols)` array from row-major data.
fn matrix<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, data).reshape([rows, cols])
}

/// A real-valued, non-masked NumPy array for `obj` (`obj` itself if it is one), or the
/// reason it is not one. Anything that is neither an array nor a sequence goes through
/// `numpy.asarray` (its `__array__`), whose exceptions propagate by the rules of
/// [`crate::convert`].
fn real_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let py = obj.py();
    let expected = || format!("{name}: expected {what}, got {}", type_name(obj));
    let arr = if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        arr.clone()
    } else {
        let converted = asarray(obj).map_err(|e| conversion_error(py, e, expected()))?;
        converted
            .cast_into::<PyUntypedArray>()
            .map_err(|_| errors::type_error(expected()))?
    };
    if is_masked(obj)? {
        return Err(errors::type_error(format!(
            "{name}: masked arrays are not accepted (fill or compress it first)"
        )));
    }
    if !is_real_kind(arr.dtype().kind()) {
        return Err(errors::type_error(format!(
            "{name}: expected a real-valued array, got dtype {}",
            arr.dtype()
        )));
    }
    Ok(arr)
}

/// The elements of a real-valued array of `len` elements, row-major, as float64 (one copy
/// for a float64 array, two for another dtype).
fn array_values(arr: &Bound<'_, PyUntypedArray>, len: usize) -> PyResult<Vec<f64>> {
    let mut out = reserve(len)?;
    let converted;
    let typed = if let Ok(a) = arr.cast::<PyArrayDyn<f64>>() {
        a
    } else {
        converted = float64_copy(arr.as_any())?;
        converted.cast::<PyArrayDyn<f64>>().map_err(PyErr::from)?
    };
    let view = typed.try_readonly()?;
    out.extend(view.as_array().iter().copied());
    Ok(out)
}

/// The states `x` of a batch of an order-`n` controller: `(rows, values)`.
fn states(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<(usize, Vec<f64>)> {
    let py = obj.py();
    let what = "a 2-D array of real numbers";
    if is_text(obj) {
        return Err(errors::type_error(format!(
            "x: expected {what}, got {}",
            type_name(obj)
        )));
    }
    let shape_error = |shape: &[usize]| {
        errors::input_error(
            py,
            &format!("x: expected shape (K, {n}), got {}", fmt_shape(shape)),
            "x",
        )
    };
    if obj.cast::<PyUntypedArray>().is_err() {
        if let Ok(seq) = obj.cast::<PySequence>() {
            // Rows of real numbers, each read with the rules of `step`.
            let rows = seq.len()?;
            let mut out = reserve(product(rows, n)?)?;
            for k in 0..rows {
                let row = seq.get_item(k)?;
                let values = vector_capped(&row, "x", n).map_err(|e| match e {
                    ArgError::Shape { shape, .. } => {
                        let mut full = vec![rows];
                        full.extend(shape);
                        shape_error(&full)
                    }
                    ArgError::Type(message) => errors::type_error(format!(
                        "x[{k}]{}",
                        message.strip_prefix('x').unwrap_or(&message)
                    )),
                    other => other.into_pyerr(py, &[n]),
                })?;
                if values.len() != n {
                    return Err(shape_error(&[rows, values.len()]));
                }
                out.extend(values);
            }
            return Ok((rows, out));
        }
    }
    let arr = real_array(obj, "x", what)?;
    let rows = match arr.shape() {
        [rows, cols] if *cols == n => *rows,
        shape => return Err(shape_error(shape)),
    };
    let len = product(rows, n)?;
    Ok((rows, array_values(&arr, len)?))
}

/// A batch column: a real number (used for every row) or `rows` real numbers.
fn column(obj: &Bound<'_, PyAny>, name: &'static str, rows: usize) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let shape_error = |shape: &[usize]| {
        errors::input_error(
            py,
            &format!(
                "{name}: expected shape ({rows},) or a scalar, got {}",
                fmt_shape(shape)
            ),
            name,
        )
    };
    let is_array = obj.cast::<PyUntypedArray>().is_ok_and(|a| a.ndim() != 0)
        || (obj.cast::<PyUntypedArray>().is_err()
            && obj.cast::<PySequence>().is_err()
            && matches!(real(obj), Ok(None))
            && obj.hasattr(pyo3::intern!(py, "__array__"))?);
    let is_sequence = !is_array
        && !is_text(obj)
        && obj.cast::<PyUntypedArray>().is_err()
        && obj.cast::<PySequence>().is_ok();
    if is_sequence {
        let seq = obj.cast::<PySequence>().map_err(PyErr::from)?;
        let len = seq.len()?;
        if len != rows {
            return Err(shape_error(&[len]));
        }
        let mut out = reserve(rows)?;
        for k in 0..rows {
            let item = seq.get_item(k)?;
            out.push(real_at(&item, &format!("{name}[{k}]")).map_err(|e| e.into_pyerr(py, &[]))?);
        }
        return Ok(out);
    }
    if is_array {
        let arr = real_array(obj, name, "real numbers")?;
        return match arr.shape() {
            [len] if *len == rows => array_values(&arr, rows),
            shape => Err(shape_error(shape)),
        };
    }
    let value = scalar(obj, name).map_err(|e| e.into_pyerr(py, &[rows]))?;
    let mut out = zeros(rows)?;
    out.fill(value);
    Ok(out)
}

/// `Controller.step_batch(x, xd, xd_dot, xd_ddot, dt)`.
pub(crate) fn step_batch<'py>(
    slf: &Bound<'py, PyController>,
    args: [&Bound<'py, PyAny>; 5],
) -> PyResult<Bound<'py, PyDict>> {
    let py = slf.py();
    let [x, xd, xd_dot, xd_ddot, dt] = args;
    let n = slf.try_borrow()?.n();
    let (rows, xs) = states(x, n)?;
    let batch = Batch {
        n,
        x: xs,
        cols: [
            column(xd, "xd", rows)?,
            column(xd_dot, "xd_dot", rows)?,
            column(xd_ddot, "xd_ddot", rows)?,
            column(dt, "dt", rows)?,
        ],
    };
    let per_row = product(rows, n)?;
    let mut out = BatchOut {
        u: reserve(rows)?,
        z: reserve(per_row)?,
        varrho: reserve(per_row)?,
        theta_hat: reserve(per_row)?,
        s: reserve(product(rows, n.saturating_sub(1))?)?,
        error: None,
    };
    {
        let mut me = slf.try_borrow_mut()?;
        let inner = &mut me.inner;
        py.detach(|| with_controller!(inner, c => run(&mut **c, &batch, &mut out)));
    }
    let done = out.u.len();
    let dict = PyDict::new(py);
    dict.set_item("u", PyArray1::from_vec(py, out.u))?;
    dict.set_item("z", matrix(py, out.z, done, n)?)?;
    dict.set_item("varrho", matrix(py, out.varrho, done, n)?)?;
    dict.set_item("theta_hat", matrix(py, out.theta_hat, done, n)?)?;
    dict.set_item("s", matrix(py, out.s, done, n.saturating_sub(1))?)?;
    match out.error {
        None => Ok(dict),
        Some((row, e)) => {
            let err = errors::from_step_error(py, &e);
            let value = err.value(py);
            // Best effort: an exception class without a __dict__ simply lacks them.
            let _ = value.setattr("row", row);
            let _ = value.setattr("partial", dict);
            Err(err)
        }
    }
}

/// The arguments of `Controller.fixed_time_bound` after conversion.
pub(crate) struct BoundArgs {
    /// `Nbar_j`, `n - 1` entries.
    nbar: Vec<f64>,
    /// `theta` of Lemma 2.
    theta: f64,
    /// `varsigma`, or the recipe's.
    varsigma: Option<f64>,
    /// `Vbar`.
    vbar: f64,
    /// Assumed NN error bounds `eps_i`, `n` entries.
    eps: Vec<f64>,
    /// Assumed ideal parameters `Theta_i`, `n` entries.
    theta_ideal: Vec<f64>,
}

/// An optional scalar argument (the real-number rules of [`crate::convert`]), or `default`.
fn opt_scalar(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    default: f64,
) -> PyResult<f64> {
    match obj {
        None => Ok(default),
        Some(o) => scalar(o, name).map_err(|e| e.into_pyerr(py, &[])),
    }
}

/// `eps` or `theta_ideal`: one real number for every stage, or `n` of them; each finite
/// and `>= 0`.
fn per_stage(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    n: usize,
) -> PyResult<Vec<f64>> {
    let values = match obj {
        None => vec![0.0; n],
        Some(o) => {
            let list_like = match o.cast::<PyUntypedArray>() {
                Ok(arr) => arr.ndim() > 0,
                Err(_) => !is_text(o) && o.cast::<PySequence>().is_ok(),
            };
            if list_like {
                vector_exact(o, name, n).map_err(|e| e.into_pyerr(py, &[n]))?
            } else {
                vec![scalar(o, name).map_err(|e| e.into_pyerr(py, &[]))?; n]
            }
        }
    };
    if let Some((i, v)) = values
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(errors::input_error(
            py,
            &format!(
                "{name}[{i}] = {}: must be finite and >= 0 for the fixed-time bound",
                fxtc_core::repr::PyFloat(*v)
            ),
            name,
        ));
    }
    Ok(values)
}

impl BoundArgs {
    /// Converts the arguments of `fixed_time_bound` for a controller of order `n`: `nbar`, then
    /// the optional `[theta, varsigma, vbar, eps, theta_ideal]`.
    pub(crate) fn read(
        py: Python<'_>,
        n: usize,
        nbar: &Bound<'_, PyAny>,
        optional: [Option<&Bound<'_, PyAny>>; 5],
    ) -> PyResult<Self> {
        let [theta, varsigma, vbar, eps, theta_ideal] = optional;
        let filters = n.saturating_sub(1);
        let nbar = vector_exact(nbar, "nbar", filters).map_err(|e| e.into_pyerr(py, &[filters]))?;
        let theta = opt_scalar(py, theta, "theta", 0.5)?;
        let varsigma = match varsigma {
            None => None,
            Some(o) if o.is_none() => None,
            Some(o) => Some(scalar(o, "varsigma").map_err(|e| e.into_pyerr(py, &[]))?),
        };
        let vbar = opt_scalar(py, vbar, "vbar", 1.0)?;
        let eps = per_stage(py, eps, "eps", n)?;
        let theta_ideal = per_stage(py, theta_ideal, "theta_ideal", n)?;
        Ok(Self {
            nbar,
            theta,
            varsigma,
            vbar,
            eps,
            theta_ideal,
        })
    }
}

/// `Controller.fixed_time_bound(nbar, theta, varsigma, vbar, *, eps, theta_ideal)`.
pub(crate) fn fixed_time_bound<'py>(
    c: &PyController,
    py: Python<'py>,
    args: &BoundArgs,
) -> PyResult<Bound<'py, PyDict>> {
    with_controller!(&c.inner, c => bound_dict(py, &**c, args))
}

/// Copies `src` into an array of capacity `N` (zeros beyond).
fn padded<const N: usize>(src: &[f64]) -> [f64; N] {
    let mut out = [0.0; N];
    for (d, s) in out.iter_mut().zip(src) {
        *d = *s;
    }
    out
}

/// The fixed-time bound as a dict (see `fixed_time_bound`).
fn bound_dict<'py, const N: usize, const L: usize, const D: usize>(
    py: Python<'py>,
    c: &Controller<N, L, D>,
    args: &BoundArgs,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = c.config();
    let n = cfg.order;
    let filters = n.saturating_sub(1);
    let mut consts = AnalysisConstants::recipe(cfg, padded::<N>(&args.nbar));
    consts.theta = args.theta;
    consts.vbar = args.vbar;
    if let Some(v) = args.varsigma {
        consts.varsigma = v;
    }
    let bound = FixedTimeBound::new(cfg, &consts)
        .map_err(|e| errors::from_bound_error(py, &e, cfg.tau.get(..filters).unwrap_or(&[])))?;
    let eps = padded::<N>(&args.eps);
    let theta_ideal = padded::<N>(&args.theta_ideal);
    let delta = bound.delta(cfg, &consts, &eps, &theta_ideal);
    let v_inf = bound.v_inf(delta);
    let kb1 = cfg.kb.first().copied().unwrap_or(f64::NAN);
    let z1_bound = FixedTimeBound::<N>::z1_bound(kb1, v_inf);
    let dict = PyDict::new(py);
    dict.set_item("t_max", bound.t_max)?;
    dict.set_item("t_max_paper", bound.t_max_paper)?;
    dict.set_item("lambda1", bound.lambda1)?;
    dict.set_item("lambda2", bound.lambda2)?;
    dict.set_item(
        "mu",
        PyArray1::from_slice(py, bound.mu.get(..filters).unwrap_or(&[])),
    )?;
    dict.set_item("p", bound.p)?;
    dict.set_item("k", bound.k)?;
    dict.set_item("delta", delta)?;
    dict.set_item("v_inf", v_inf)?;
    dict.set_item("z1_bound", z1_bound)?;
    dict.set_item("theta", consts.theta)?;
    dict.set_item("varsigma", consts.varsigma)?;
    dict.set_item("vbar", consts.vbar)?;
    dict.set_item("nbar", PyArray1::from_slice(py, &args.nbar))?;
    dict.set_item("eps", PyArray1::from_slice(py, &args.eps))?;
    dict.set_item("theta_ideal", PyArray1::from_slice(py, &args.theta_ideal))?;
    Ok(dict)
}
