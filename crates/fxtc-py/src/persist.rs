//! State and persistence of `fxtc.Controller`: the plain state vector (`get_state`,
//! `set_state`), the pure `update`, and pickling (`__reduce__`, `_restore`), which keeps the
//! configuration, the state and the last output.
//!
//! A plain state vector is `[initialised (0 or 1), theta_hat_1 .. theta_hat_n, s_2 .. s_n]`:
//! `2n` finite numbers, the estimates `>= 0` (as `theta0`). A pickled last output is
//! `(u, n * 18 finite numbers)` (the terms of each stage in the order of
//! [`TERM_NAMES`](crate::dispatch::TERM_NAMES)); anything else is refused, so a tampered pickle
//! cannot put a non-finite value into the last output.

use fxtc_core::{StageTerms, MAX_ORDER};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use crate::controller::PyController;
use crate::convert::{real_at, vector, vector_exact, ArgError};
use crate::dispatch::{self, with_controller, Failure, Restored, TERM_COUNT};
use crate::errors;

/// The plain state vector of `c`.
pub(crate) fn state_vec(c: &PyController) -> Vec<f64> {
    let mut buf = [0.0; 2 * MAX_ORDER];
    let len = with_controller!(&c.inner, c => c.export_state(&mut buf).unwrap_or(0));
    buf.get(..len).unwrap_or(&[]).to_vec()
}

/// Reads a plain state vector of `2n` entries from `state` (length, then the estimates'
/// sign; the core checks finiteness and the flag).
fn read_state(py: Python<'_>, n: usize, state: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let expected = 2 * n;
    let values =
        vector_exact(state, "state", expected).map_err(|e| e.into_pyerr(py, &[expected]))?;
    let estimates = values.iter().enumerate().skip(1).take(n);
    if let Some((i, v)) = estimates.clone().find(|(_, v)| **v < 0.0) {
        return Err(errors::input_error(
            py,
            &format!("state[{i}] = {v:?}: the estimate theta_hat_{i} must be >= 0"),
            "state",
        ));
    }
    Ok(values)
}

/// Imports a plain state vector into `c` (clears a restored last output).
fn import_state(py: Python<'_>, c: &mut PyController, values: &[f64]) -> PyResult<()> {
    with_controller!(&mut c.inner, c => c.import_state(values))
        .map_err(|e| errors::from_state_error(py, &e))?;
    c.restored = None;
    Ok(())
}

/// `Controller.set_state(state)`.
pub(crate) fn set_state(slf: &Bound<'_, PyController>, state: &Bound<'_, PyAny>) -> PyResult<()> {
    let py = slf.py();
    let n = slf.try_borrow()?.n();
    let values = read_state(py, n, state)?;
    let mut me = slf.try_borrow_mut()?;
    import_state(py, &mut me, &values)
}

/// `Controller.update(state, x, xd, xd_dot, xd_ddot, dt)`: one step of a copy of `c` started
/// from `state`; `c` itself is not touched.
pub(crate) fn update<'py>(
    c: &PyController,
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    args: [&Bound<'py, PyAny>; 5],
) -> PyResult<(f64, Bound<'py, PyArray1<f64>>)> {
    let n = c.n();
    let values = read_state(py, n, state)?;
    let mut buf = [0.0; 2 * MAX_ORDER];
    let result = with_controller!(&c.inner, c => {
        let mut copy = c.clone();
        copy.import_state(&values)
            .map_err(|e| Failure::Py(errors::from_state_error(py, &e)))
            .and_then(|()| {
                let mut a = dispatch::StepArgs::new();
                dispatch::read_args(args, &mut a).map_err(Failure::Arg)?;
                dispatch::step(&mut copy, &a)
            })
            .map(|u| (u, copy.export_state(&mut buf).unwrap_or(0)))
    });
    match result {
        Ok((u, len)) => Ok((u, PyArray1::from_slice(py, buf.get(..len).unwrap_or(&[])))),
        Err(Failure::Arg(e)) => Err(e.into_pyerr(py, &[n])),
        Err(Failure::Length { expected, got }) => Err(ArgError::Shape {
            argument: "x",
            shape: vec![got],
        }
        .into_pyerr(py, &[expected])),
        Err(Failure::Step(e)) => Err(errors::from_step_error(py, &e)),
        Err(Failure::Py(e)) => Err(e),
    }
}

/// The last output as `(u, n * TERM_COUNT values)`, if there is one.
fn last_flat(c: &PyController) -> Option<(f64, Vec<f64>)> {
    let restored = c.restored.as_ref();
    with_controller!(&c.inner, c => dispatch::last(&**c, restored).map(|(u, stages)| {
        (u, stages.iter().flat_map(StageTerms::to_array).collect())
    }))
}

/// `Controller.__reduce__()`: `(Controller._restore, (config, state, last))`.
pub(crate) fn reduce<'py>(
    slf: &Bound<'py, PyController>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
    let py = slf.py();
    let me = slf.try_borrow()?;
    let cfg = with_controller!(&me.inner, c => crate::config::to_dict(py, c.config()))?.into_any();
    let state = PyList::new(py, state_vec(&me))?.into_any();
    let last = match last_flat(&me) {
        Some((u, values)) => (u, PyList::new(py, values)?).into_pyobject(py)?.into_any(),
        None => py.None().into_bound(py),
    };
    drop(me);
    let restore = slf.get_type().getattr("_restore")?;
    Ok((restore, PyTuple::new(py, [cfg, state, last])?))
}

/// Reads a pickled last output `(u, n * TERM_COUNT finite numbers)`.
fn read_last(py: Python<'_>, n: usize, last: &Bound<'_, PyAny>) -> PyResult<Restored> {
    let count = n * TERM_COUNT;
    let bad = || {
        errors::input_error(
            py,
            &format!("last: expected (u, {count} finite numbers) as written by __reduce__"),
            "last",
        )
    };
    let Ok(pair) = last.cast::<PyTuple>() else {
        return Err(bad());
    };
    if pair.len() != 2 {
        return Err(bad());
    }
    let u = real_at(&pair.get_item(0)?, "last[0]").map_err(|e| e.into_pyerr(py, &[]))?;
    let mut values = [0.0; MAX_ORDER * TERM_COUNT];
    let room = values.get_mut(..count).unwrap_or(&mut []);
    let len = vector(&pair.get_item(1)?, "last", room).map_err(|e| e.into_pyerr(py, &[count]))?;
    if len != count || !u.is_finite() || room.iter().any(|v| !v.is_finite()) {
        return Err(bad());
    }
    let mut out = Restored {
        u,
        order: n,
        terms: [fxtc_core::StageTerms::default(); MAX_ORDER],
    };
    for (slot, chunk) in out.terms.iter_mut().zip(room.chunks_exact(TERM_COUNT)) {
        let mut arr = [0.0; TERM_COUNT];
        for (d, s) in arr.iter_mut().zip(chunk) {
            *d = *s;
        }
        *slot = StageTerms::from_array(arr);
    }
    Ok(out)
}

/// `Controller._restore(cfg, state, last)`: rebuilds a pickled controller (no warning is
/// repeated).
pub(crate) fn restore(
    cfg: &Bound<'_, PyAny>,
    state: &Bound<'_, PyAny>,
    last: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyController> {
    let py = cfg.py();
    let mut me = PyController::from_mapping(cfg, false)?;
    let n = me.n();
    let values = read_state(py, n, state)?;
    import_state(py, &mut me, &values)?;
    if let Some(last) = last.filter(|l| !l.is_none()) {
        me.restored = Some(read_last(py, n, last)?);
    }
    Ok(me)
}
