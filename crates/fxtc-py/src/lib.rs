//! # fxtc-py
//!
//! The Python extension module `fxtc._fxtc`: a thin PyO3 binding of `fxtc-core`. It exposes
//! one class, `Controller` (spec 15.3), plus the capacities `MAX_ORDER` and `MAX_NODES`, the
//! crate version as `__version__`, and `_noop`, an empty function with the argument list of
//! `Controller.step` that benchmarks use as the floor of a Python-to-Rust call.
//!
//! Layout:
//! * `controller`: the `Controller` class;
//! * `dispatch`: one compile-time-sized core controller per order (1 to `MAX_ORDER`);
//! * `config`: the configuration dict of spec 15.1, both ways;
//! * `convert`: reading step arguments (fast paths for `float64` arrays, lists, tuples);
//! * `errors`: core errors mapped to the exception classes of `fxtc.errors`.
//!
//! The binding never panics (no `unwrap`, `expect`, indexing or slicing that could) and holds
//! no `unsafe` code of its own.

mod bank;
mod config;
mod controller;
mod convert;
mod dispatch;
mod errors;

use pyo3::prelude::*;

/// Do nothing with the arguments of :meth:`Controller.step` and return ``0.0``.
///
/// Parameters
/// ----------
/// x : object
///     Ignored.
/// xd : object
///     Ignored.
/// xd_dot : object
///     Ignored.
/// xd_ddot : object
///     Ignored.
/// dt : object
///     Ignored.
///
/// Returns
/// -------
/// float
///     ``0.0`` (a new float object, as :meth:`Controller.step` returns one).
#[pyfunction]
#[pyo3(name = "_noop")]
fn noop(
    x: &Bound<'_, PyAny>,
    xd: &Bound<'_, PyAny>,
    xd_dot: &Bound<'_, PyAny>,
    xd_ddot: &Bound<'_, PyAny>,
    dt: &Bound<'_, PyAny>,
) -> f64 {
    let _ = (x, xd, xd_dot, xd_ddot, dt);
    0.0
}

/// Compiled core of fxtc: the neuroadaptive fixed-time controller (Rust, via PyO3).
///
/// The module holds :class:`Controller` (re-exported as :class:`fxtc.Controller`), the
/// capacities :data:`MAX_ORDER` and :data:`MAX_NODES`, and :func:`_noop`, an empty call used by
/// benchmarks as the floor of a Python-to-Rust call.
///
/// Errors are the classes of :mod:`fxtc.errors`: :class:`~fxtc.errors.ConfigError`,
/// :class:`~fxtc.errors.InputError`, :class:`~fxtc.errors.BarrierViolation` and
/// :class:`~fxtc.errors.NumericalError`; a Python object of the wrong type gives a
/// :class:`TypeError`. After any error the controller is exactly as it was before the call.
#[pymodule(gil_used = false)]
fn _fxtc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<controller::PyController>()?;
    m.add_class::<bank::PyBank>()?;
    m.add_class::<bank::PyRecorder>()?;
    m.add_function(wrap_pyfunction!(bank::libm_exp, m)?)?;
    m.add_function(wrap_pyfunction!(noop, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ORDER", fxtc_core::MAX_ORDER)?;
    m.add("MAX_NODES", fxtc_core::MAX_NODES)?;
    Ok(())
}
