//! The Python class `fxtc.Controller` (spec 15.3).
//!
//! Hot path (`step`): the arguments are read first (see [`crate::convert`]), without touching
//! the controller; then the controller is borrowed mutably, the core step runs, and the borrow
//! is released before any exception object is built. No Python object is created on success
//! except the returned `float`, and the GIL is held throughout (releasing and re-acquiring it
//! would cost more than the step).
//!
//! Concurrency: the class is `Send + Sync` and the module declares `gil_used = false`. Each
//! controller is guarded by PyO3's borrow flag: a second thread that calls a method while
//! another call holds the controller gets a `RuntimeError("Already borrowed")` and the
//! controller is left intact. With the GIL this can only happen while `step_batch` (which
//! releases the GIL during the computation) runs; on a free-threaded build, any overlapping
//! calls on one controller.

use fxtc_core::{AnalysisConstants, Controller, FixedTimeBound, Inputs, StepError, MAX_ORDER};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple, PyType};

use crate::config::{self, Parsed};
use crate::convert::{float64_copy, fmt_shape, scalar, type_name, vector, vector_owned, ArgError};
use crate::dispatch::{self, with_controller, Inner, Restored, TERM_COUNT, TERM_NAMES};
use crate::errors;

/// Why a step failed once its arguments were read.
enum Failure {
    /// `x` has `got` entries instead of `expected`.
    Length {
        /// The order `n`.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The core refused the step.
    Step(StepError),
}

/// Neuroadaptive fixed-time barrier backstepping controller (spec sections 8, 9, 15).
///
/// Build it with :meth:`from_config` (or ``Controller(cfg)``) from a configuration dict in
/// the schema of spec 15.1, then call :meth:`step` once per sample.
///
/// Parameters
/// ----------
/// cfg : Mapping
///     Configuration; see :meth:`from_config`.
///
/// Raises
/// ------
/// fxtc.errors.ConfigError
///     If the configuration is invalid.
/// TypeError
///     If `cfg` is not a mapping.
///
/// Notes
/// -----
/// Before the first step ``z`` and ``varrho`` are zeros, ``theta_hat`` equals ``theta0``
/// and ``filter_state`` is zeros. Every error of :meth:`step` leaves the controller exactly
/// as it was; a first call that fails leaves it uninitialised.
///
/// A controller may be used from any thread. Concurrent calls on *one* controller are
/// serialised by the GIL for :meth:`step`; a call made while :meth:`step_batch` runs on the
/// same controller in another thread (it releases the GIL), or any overlapping call on a
/// free-threaded Python build, raises ``RuntimeError`` and changes nothing. Independent
/// controllers run in parallel without interference. Copies (:func:`copy.copy`,
/// :func:`copy.deepcopy`) and pickles keep the configuration, the state and the last
/// output, so a restored controller continues the same trajectory bit for bit.
#[pyclass(module = "fxtc._fxtc", name = "Controller")]
#[derive(Clone)]
pub struct PyController {
    /// The core controller, sized for its order.
    inner: Inner,
    /// A last output restored by unpickling; shown until the next step, reset or
    /// `set_state` (the core keeps the output of its own steps).
    restored: Option<Restored>,
}

/// The arguments of one step: entries of `x` read into `buf`, then `xd, xd_dot, xd_ddot`
/// and `dt`.
#[inline]
fn read_step_args(
    args: [&Bound<'_, PyAny>; 5],
    buf: &mut [f64],
) -> Result<(usize, [f64; 3], f64), ArgError> {
    let [x, xd, xd_dot, xd_ddot, dt] = args;
    let len = vector(x, "x", buf)?;
    let refs = [
        scalar(xd, "xd")?,
        scalar(xd_dot, "xd_dot")?,
        scalar(xd_ddot, "xd_ddot")?,
    ];
    Ok((len, refs, scalar(dt, "dt")?))
}

/// The inputs of a whole batch, row-major.
struct Batch {
    /// Order `n`.
    n: usize,
    /// Number of rows `K`.
    rows: usize,
    /// `K * n` states.
    x: Vec<f64>,
    /// `xd, xd_dot, xd_ddot, dt`, each `K` values.
    cols: [Vec<f64>; 4],
}

/// The results of a batch up to the first failing row.
#[derive(Default)]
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

/// Replays `batch` on `c`, stopping at the first error (the state is then as after the
/// previous row).
fn run_batch<const N: usize, const L: usize, const D: usize>(
    c: &mut Controller<N, L, D>,
    batch: &Batch,
) -> BatchOut {
    let n = batch.n;
    let mut out = BatchOut {
        u: Vec::with_capacity(batch.rows),
        z: Vec::with_capacity(batch.rows * n),
        varrho: Vec::with_capacity(batch.rows * n),
        theta_hat: Vec::with_capacity(batch.rows * n),
        s: Vec::with_capacity(batch.rows * n.saturating_sub(1)),
        error: None,
    };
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
        let mut x = [0.0; N];
        for (d, s) in x.iter_mut().zip(row) {
            *d = *s;
        }
        let inputs = Inputs {
            x,
            xd,
            xd_dot,
            xd_ddot,
        };
        match c.step_inputs(&inputs, dt) {
            Ok(o) => {
                out.u.push(o.u);
                out.z.extend(o.steps().iter().map(|t| t.z));
                out.varrho.extend(o.steps().iter().map(|t| t.varrho));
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
    out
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

/// A batch column: a scalar (broadcast) or a 1-D array of `rows` values.
fn column(obj: &Bound<'_, PyAny>, name: &'static str, rows: usize) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let arr = float64_copy(obj).map_err(|_| {
        errors::type_error(format!(
            "{name}: expected a real number or a 1-D array of real numbers, got {}",
            type_name(obj)
        ))
    })?;
    let Ok(arr) = arr.cast::<numpy::PyArrayDyn<f64>>() else {
        return Err(errors::type_error(format!(
            "{name}: expected real numbers, got {}",
            type_name(obj)
        )));
    };
    match arr.shape() {
        [] => {
            let v = arr.get_owned(numpy::IxDyn(&[])).unwrap_or(f64::NAN);
            Ok(vec![v; rows])
        }
        [len] if *len == rows => {
            let view = arr.try_readonly()?;
            Ok(view.as_array().iter().copied().collect())
        }
        shape => Err(errors::input_error(
            py,
            &format!(
                "{name}: expected shape ({rows},) or a scalar, got {}",
                fmt_shape(shape)
            ),
            name,
        )),
    }
}

impl PyController {
    /// Builds a controller from a configuration mapping; warns about `alpha < 0.6` if `warn`.
    fn from_mapping(cfg: &Bound<'_, PyAny>, warn: bool) -> PyResult<Self> {
        let py = cfg.py();
        let parsed: Parsed = config::parse(cfg)?;
        let inner = Inner::new(&parsed).map_err(|e| errors::from_config_error(py, &e))?;
        let below = with_controller!(&inner, c => c.config().alpha_below_remark_4());
        if warn && below {
            errors::warn(
                py,
                &format!(
                    "alpha = {}: below 0.6, outside the range (0.6, 1) of the paper's Remark 4",
                    parsed.alpha
                ),
            )?;
        }
        Ok(Self {
            inner,
            restored: None,
        })
    }

    /// The order `n`.
    fn n(&self) -> usize {
        self.inner.order()
    }

    /// One per-step term of the last output as an `(n,)` array (zeros before any step).
    fn term_array<'py>(&self, py: Python<'py>, index: usize) -> Bound<'py, PyArray1<f64>> {
        let restored = self.restored.as_ref();
        with_controller!(&self.inner, c => match dispatch::last(&**c, restored) {
            Some((_, steps)) => PyArray1::from_iter(
                py,
                steps
                    .iter()
                    .map(|t| dispatch::term_values(t).get(index).copied().unwrap_or(f64::NAN)),
            ),
            None => PyArray1::zeros(py, c.order(), false),
        })
    }

    /// The last output as `(u, n * TERM_COUNT values)`, if there is one.
    fn last_flat(&self) -> Option<(f64, Vec<f64>)> {
        let restored = self.restored.as_ref();
        with_controller!(&self.inner, c => dispatch::last(&**c, restored).map(|(u, steps)| {
            (u, steps.iter().flat_map(dispatch::term_values).collect())
        }))
    }

    /// The plain state vector `[flag, theta_hat(n), s(n-1)]`.
    fn state_vec(&self) -> Vec<f64> {
        let mut buf = [0.0; 2 * MAX_ORDER];
        let len = with_controller!(&self.inner, c => c.export_state(&mut buf).unwrap_or(0));
        buf.get(..len).unwrap_or(&[]).to_vec()
    }

    /// Imports a plain state vector read from `state` (clears the last output).
    fn import_state(&mut self, py: Python<'_>, values: &[f64], len: usize) -> PyResult<()> {
        let expected = 2 * self.n();
        if len != expected {
            return Err(ArgError::Shape {
                argument: "state",
                shape: vec![len],
            }
            .into_pyerr(py, &[expected]));
        }
        let data = values.get(..len).unwrap_or(&[]);
        with_controller!(&mut self.inner, c => c.import_state(data))
            .map_err(|e| errors::from_state_error(py, &e))?;
        self.restored = None;
        Ok(())
    }

    /// Restores a last output pickled as `(u, values)`.
    fn restore_last(&mut self, py: Python<'_>, last: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.n();
        let bad = || {
            errors::input_error(
                py,
                &format!(
                    "last: expected (u, {} numbers) as written by __reduce__",
                    n * TERM_COUNT
                ),
                "last",
            )
        };
        let (u, values): (f64, Vec<f64>) = last.extract().map_err(|_| bad())?;
        if values.len() != n * TERM_COUNT {
            return Err(bad());
        }
        let mut out = Restored {
            u,
            order: n,
            terms: [fxtc_core::StepTerms::default(); MAX_ORDER],
        };
        for (slot, chunk) in out.terms.iter_mut().zip(values.chunks_exact(TERM_COUNT)) {
            let mut arr = [0.0; TERM_COUNT];
            for (d, s) in arr.iter_mut().zip(chunk) {
                *d = *s;
            }
            *slot = dispatch::terms_from(arr);
        }
        self.restored = Some(out);
        Ok(())
    }
}

#[pymethods]
impl PyController {
    /// Build a controller; the same as :meth:`from_config`.
    ///
    /// Parameters
    /// ----------
    /// cfg : Mapping
    ///     Configuration in the schema of spec 15.1.
    ///
    /// Returns
    /// -------
    /// Controller
    ///     A new controller in its initial state.
    #[new]
    fn py_new(cfg: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_mapping(cfg, true)
    }

    /// Build a controller from a configuration dict (spec 15.1).
    ///
    /// Parameters
    /// ----------
    /// cfg : Mapping
    ///     Keys ``order`` (int, 1 to :data:`MAX_ORDER`), ``mode`` (``"paper"``, the default,
    ///     or ``"compensated"``), ``alpha`` in (0, 1), ``beta > 1``, ``b > 0``, the lists
    ///     ``kb, c1, c2, c3, a, gamma`` (``n`` numbers > 0), ``r`` and ``theta0`` (``n``
    ///     numbers >= 0), ``tau`` (``n - 1`` numbers > 0) and ``rbf``: ``n`` mappings
    ///     ``{"centers": l_i rows of d_i numbers, "width": > 0}`` with ``d_1 = 3``,
    ///     ``d_i = i + 2`` and ``l_i <= MAX_NODES``. Lists may be lists, tuples or NumPy
    ///     arrays. Unknown keys are refused.
    ///
    /// Returns
    /// -------
    /// Controller
    ///     A new controller in its initial state.
    ///
    /// Raises
    /// ------
    /// fxtc.errors.ConfigError
    ///     A missing or unknown key, a value of the wrong type, length or range; its
    ///     ``field``, ``index`` and ``value`` locate the problem (``field`` is e.g. ``"kb"``
    ///     or ``"rbf[1].width"``).
    /// TypeError
    ///     If `cfg` is not a mapping.
    ///
    /// Warns
    /// -----
    /// fxtc.errors.FxtcWarning
    ///     If ``alpha < 0.6`` (outside the range of the paper's Remark 4).
    #[classmethod]
    fn from_config(_cls: &Bound<'_, PyType>, cfg: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_mapping(cfg, true)
    }

    /// Rebuilds a pickled controller: configuration, state vector and last output (no
    /// warning is repeated).
    #[classmethod]
    #[pyo3(signature = (cfg, state, last = None))]
    fn _restore(
        _cls: &Bound<'_, PyType>,
        cfg: &Bound<'_, PyAny>,
        state: &Bound<'_, PyAny>,
        last: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let py = cfg.py();
        let mut me = Self::from_mapping(cfg, false)?;
        let mut buf = [0.0; 2 * MAX_ORDER];
        let len = vector(state, "state", &mut buf).map_err(|e| e.into_pyerr(py, &[2 * me.n()]))?;
        me.import_state(py, &buf, len)?;
        if let Some(last) = last {
            me.restore_last(py, last)?;
        }
        Ok(me)
    }

    /// Compute the control of one sample and advance the state (spec 15.2).
    ///
    /// Parameters
    /// ----------
    /// x : array_like
    ///     Measured state ``[x_1, ..., x_n]``, shape ``(n,)``: a float64 array (contiguous
    ///     or not, read in place), another real-valued array, a list or a tuple.
    /// xd : float
    ///     Reference ``xd(t_k)``.
    /// xd_dot : float
    ///     Reference velocity ``xd_dot(t_k)``.
    /// xd_ddot : float
    ///     Reference acceleration (checked, not used by the law).
    /// dt : float
    ///     Time to the next sample, finite and ``> 0`` [s].
    ///
    /// Returns
    /// -------
    /// float
    ///     The control ``u = varrho_n``, to be held over ``[t_k, t_k + dt)``.
    ///
    /// Raises
    /// ------
    /// fxtc.errors.InputError
    ///     `x` of the wrong shape (``"x: expected shape (2,), got (3,)"``), a non-finite
    ///     input, or an invalid `dt`; ``argument`` names the input.
    /// fxtc.errors.BarrierViolation
    ///     ``|z_i| >= kb_i`` or ``z_i`` not finite (``index`` is 1-based).
    /// fxtc.errors.NumericalError
    ///     The law overflowed to a non-finite value.
    /// TypeError
    ///     An argument is not a number (or `x` not a sequence or array of numbers).
    /// RuntimeError
    ///     The controller is in use by :meth:`step_batch` in another thread.
    fn step(
        slf: &Bound<'_, Self>,
        x: &Bound<'_, PyAny>,
        xd: &Bound<'_, PyAny>,
        xd_dot: &Bound<'_, PyAny>,
        xd_ddot: &Bound<'_, PyAny>,
        dt: &Bound<'_, PyAny>,
    ) -> PyResult<f64> {
        let py = slf.py();
        let mut buf = [0.0; MAX_ORDER];
        let (len, refs, dt) = match read_step_args([x, xd, xd_dot, xd_ddot, dt], &mut buf) {
            Ok(args) => args,
            Err(e) => {
                let n = slf.try_borrow()?.n();
                return Err(e.into_pyerr(py, &[n]));
            }
        };
        let result = {
            let mut me = slf.try_borrow_mut()?;
            let n = me.n();
            if len == n {
                with_controller!(&mut me.inner, c => dispatch::step(&mut **c, &buf, refs, dt))
                    .map_err(Failure::Step)
            } else {
                Err(Failure::Length {
                    expected: n,
                    got: len,
                })
            }
        };
        result.map_err(|f| match f {
            Failure::Length { expected, got } => ArgError::Shape {
                argument: "x",
                shape: vec![got],
            }
            .into_pyerr(py, &[expected]),
            Failure::Step(e) => errors::from_step_error(py, &e),
        })
    }

    /// Replay a recorded sequence of ``K`` samples in one call.
    ///
    /// Equivalent to calling :meth:`step` on each row in turn, without the per-call cost;
    /// the GIL is released while the rows are computed.
    ///
    /// Parameters
    /// ----------
    /// x : array_like
    ///     States, shape ``(K, n)``.
    /// xd : array_like
    ///     References, shape ``(K,)``, or a scalar used for every row.
    /// xd_dot : array_like
    ///     Reference velocities, shape ``(K,)`` or a scalar.
    /// xd_ddot : array_like
    ///     Reference accelerations, shape ``(K,)`` or a scalar.
    /// dt : array_like
    ///     Sampling periods, shape ``(K,)`` or a scalar.
    ///
    /// Returns
    /// -------
    /// dict of str to numpy.ndarray
    ///     ``u`` ``(K,)``; ``z``, ``varrho`` ``(K, n)`` of each step; ``theta_hat``
    ///     ``(K, n)`` and ``s`` ``(K, n - 1)`` after each step.
    ///
    /// Raises
    /// ------
    /// fxtc.errors.InputError
    ///     An argument of the wrong shape (nothing is computed).
    /// fxtc.errors.FxtcError
    ///     The error of the first failing row ``k`` (an ``InputError``,
    ///     ``BarrierViolation`` or ``NumericalError``). The controller is then in the
    ///     state after row ``k - 1``; the exception has the attributes ``row`` (``k``) and
    ///     ``partial`` (the result dict of rows ``0 .. k - 1``).
    /// TypeError
    ///     An argument is not numeric.
    fn step_batch<'py>(
        slf: &Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        xd_dot: &Bound<'py, PyAny>,
        xd_ddot: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let n = slf.try_borrow()?.n();
        if x.is_instance_of::<PyString>() {
            return Err(errors::type_error(format!(
                "x: expected a 2-D array of real numbers, got {}",
                type_name(x)
            )));
        }
        let xa = float64_copy(x).map_err(|_| {
            errors::type_error(format!(
                "x: expected a 2-D array of real numbers, got {}",
                type_name(x)
            ))
        })?;
        let xa = xa.cast::<numpy::PyArrayDyn<f64>>().map_err(|_| {
            errors::type_error(format!("x: expected real numbers, got {}", type_name(x)))
        })?;
        let rows = match xa.shape() {
            [rows, cols] if *cols == n => *rows,
            shape => {
                return Err(errors::input_error(
                    py,
                    &format!("x: expected shape (K, {n}), got {}", fmt_shape(shape)),
                    "x",
                ))
            }
        };
        let xs: Vec<f64> = xa.try_readonly()?.as_array().iter().copied().collect();
        let batch = Batch {
            n,
            rows,
            x: xs,
            cols: [
                column(xd, "xd", rows)?,
                column(xd_dot, "xd_dot", rows)?,
                column(xd_ddot, "xd_ddot", rows)?,
                column(dt, "dt", rows)?,
            ],
        };
        let out = {
            let mut me = slf.try_borrow_mut()?;
            let inner = &mut me.inner;
            py.detach(|| with_controller!(inner, c => run_batch(&mut **c, &batch)))
        };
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

    /// numpy.ndarray: ``(n,)`` error surfaces ``z_i`` of the last successful step.
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term_array(py, 0)
    }

    /// numpy.ndarray: ``(n,)`` virtual controls ``varrho_i`` of the last successful step.
    #[getter]
    fn varrho<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term_array(py, 1)
    }

    /// numpy.ndarray: ``(n,)`` adaptive estimates ``Theta_hat_i`` after the last step.
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        with_controller!(&self.inner, c => PyArray1::from_slice(
            py,
            c.state().theta_hat.get(..c.order()).unwrap_or(&[]),
        ))
    }

    /// numpy.ndarray: ``(n-1,)`` filter states ``s_2 .. s_n`` after the last step.
    #[getter]
    fn filter_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        with_controller!(&self.inner, c => PyArray1::from_slice(
            py,
            c.state().s.get(..c.order().saturating_sub(1)).unwrap_or(&[]),
        ))
    }

    /// int: The system order ``n``.
    #[getter]
    fn order(&self) -> usize {
        self.n()
    }

    /// str: ``"paper"`` or ``"compensated"``.
    #[getter]
    fn mode(&self) -> &'static str {
        with_controller!(&self.inner, c => c.config().mode.name())
    }

    /// bool: Whether a first step has initialised the filters ``s_i``.
    #[getter]
    fn initialized(&self) -> bool {
        with_controller!(&self.inner, c => c.state().initialized)
    }

    /// The number of RBF nodes of each step, ``(l_1, ..., l_n)``.
    #[getter]
    fn nodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let nodes: Vec<usize> = with_controller!(&self.inner, c => c
            .config()
            .rbf
            .iter()
            .take(c.order())
            .map(fxtc_core::Rbf::nodes)
            .collect());
        PyTuple::new(py, nodes)
    }

    /// Return to the state right after construction (and forget the last output).
    fn reset(&mut self) {
        with_controller!(&mut self.inner, c => c.reset());
        self.restored = None;
    }

    /// Return the configuration as a dict in the schema of spec 15.1.
    ///
    /// Returns
    /// -------
    /// dict
    ///     Keys in canonical order, numbers as ``float`` (``order`` an ``int``), lists as
    ///     ``list``, centres as lists of rows. ``Controller.from_config(c.to_config())``
    ///     builds an identical controller.
    fn to_config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_controller!(&self.inner, c => config::to_dict(py, c.config()))
    }

    /// Return every term of the law at the last successful step.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``(n,)`` arrays ``z, varrho, xi, d, p, w, s, s_dot, ydot, barrier_margin,
    ///     theta_hat, theta_hat_dot, fixed_time_alpha, fixed_time_beta, coupling, nn,
    ///     robust, compensation`` (step ``i`` at index ``i - 1``; ``theta_hat`` is the
    ///     estimate *used* in that step) and the float ``u``. All zeros before any step.
    fn terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (index, name) in TERM_NAMES.iter().enumerate() {
            dict.set_item(*name, self.term_array(py, index))?;
        }
        let u = self.last_flat().map_or(0.0, |(u, _)| u);
        dict.set_item("u", u)?;
        Ok(dict)
    }

    /// Return the state as a plain vector.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(2n,)``: ``[initialised (0 or 1), theta_hat_1 .. theta_hat_n, s_2 .. s_n]``.
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.state_vec())
    }

    /// Replace the state by a vector written by :meth:`get_state`.
    ///
    /// The last output is forgotten (``z`` and ``varrho`` read zeros until the next step).
    ///
    /// Parameters
    /// ----------
    /// state : array_like
    ///     ``(2n,)`` finite numbers, the first one 0 or 1.
    ///
    /// Raises
    /// ------
    /// fxtc.errors.InputError
    ///     Wrong length, a non-finite entry or a bad flag; nothing changes.
    /// TypeError
    ///     If `state` is not a sequence or array of numbers.
    fn set_state(slf: &Bound<'_, Self>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let py = slf.py();
        let mut buf = [0.0; 2 * MAX_ORDER];
        let read = vector(state, "state", &mut buf);
        let mut me = slf.try_borrow_mut()?;
        let len = match read {
            Ok(len) => len,
            Err(e) => {
                let expected = 2 * me.n();
                drop(me);
                return Err(e.into_pyerr(py, &[expected]));
            }
        };
        let result = me.import_state(py, &buf, len);
        drop(me);
        result
    }

    /// Compute the fixed-time bound ``T_max`` of spec section 7 (a guarantee, not a prediction).
    ///
    /// Parameters
    /// ----------
    /// nbar : array_like
    ///     ``n - 1`` trajectory bounds ``Nbar_j >= sup |d varrho_{j-1}/dt|`` (``j = 2..n``),
    ///     e.g. from a simulation; empty for ``n = 1``.
    /// theta : float, optional
    ///     ``theta`` in (0, 1) of Lemma 2 (default 0.5).
    /// varsigma : float, optional
    ///     Young constant ``varsigma > 0``; default ``max_j Nbar_j^2 tau_j``.
    /// vbar : float, optional
    ///     Bound ``Vbar > 0`` of each estimate and filter component (default 1).
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``t_max``, ``t_max_paper`` (the paper's printed (73)), ``lambda1``, ``lambda2``,
    ///     ``mu`` (``(n-1,)`` array), ``p``, ``k`` (int), and the constants used: ``theta``,
    ///     ``varsigma``, ``vbar``, ``nbar``.
    ///
    /// Raises
    /// ------
    /// fxtc.errors.InputError
    ///     A constant out of range (``argument`` names it) or `nbar` of the wrong length.
    /// fxtc.errors.ConfigError
    ///     ``r_i = 0`` (no leakage, field ``"r"``) or a filter too slow for the bound
    ///     (``mu_j <= 0``, field ``"tau"``).
    #[pyo3(signature = (nbar, theta = 0.5, varsigma = None, vbar = 1.0))]
    fn fixed_time_bound<'py>(
        &self,
        py: Python<'py>,
        nbar: &Bound<'py, PyAny>,
        theta: f64,
        varsigma: Option<f64>,
        vbar: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let filters = self.n().saturating_sub(1);
        let nbar = vector_owned(nbar, "nbar").map_err(|e| e.into_pyerr(py, &[filters]))?;
        if nbar.len() != filters {
            return Err(ArgError::Shape {
                argument: "nbar",
                shape: vec![nbar.len()],
            }
            .into_pyerr(py, &[filters]));
        }
        with_controller!(&self.inner, c => bound_dict(py, &**c, &nbar, theta, varsigma, vbar))
    }

    /// Return an independent copy (configuration, state and last output).
    ///
    /// Returns
    /// -------
    /// Controller
    ///     The copy.
    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// Return an independent copy (a controller holds no Python object).
    ///
    /// Parameters
    /// ----------
    /// memo : object
    ///     The memo dict of :func:`copy.deepcopy` (unused).
    ///
    /// Returns
    /// -------
    /// Controller
    ///     The copy.
    fn __deepcopy__(&self, memo: &Bound<'_, PyAny>) -> Self {
        let _ = memo;
        self.clone()
    }

    /// Support pickling: configuration, state vector and last output.
    ///
    /// Returns
    /// -------
    /// tuple
    ///     ``(Controller._restore, (config, state, last))``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.try_borrow()?;
        let cfg = me.to_config(py)?.into_any();
        let state = PyList::new(py, me.state_vec())?.into_any();
        let last = match me.last_flat() {
            Some((u, values)) => (u, PyList::new(py, values)?).into_pyobject(py)?.into_any(),
            None => py.None().into_bound(py),
        };
        drop(me);
        let restore = slf.get_type().getattr("_restore")?;
        Ok((restore, PyTuple::new(py, [cfg, state, last])?))
    }

    /// `Controller(order=2, mode='paper', nodes=(11, 11), initialized=False)`.
    fn __repr__(&self) -> String {
        let nodes: Vec<String> = with_controller!(&self.inner, c => c
            .config()
            .rbf
            .iter()
            .take(c.order())
            .map(|r| r.nodes().to_string())
            .collect());
        let nodes = if nodes.len() == 1 {
            format!("({},)", nodes.join(""))
        } else {
            format!("({})", nodes.join(", "))
        };
        format!(
            "Controller(order={}, mode='{}', nodes={nodes}, initialized={})",
            self.n(),
            self.mode(),
            if self.initialized() { "True" } else { "False" }
        )
    }
}

/// The fixed-time bound as a dict (see `fixed_time_bound`).
fn bound_dict<'py, const N: usize, const L: usize, const D: usize>(
    py: Python<'py>,
    c: &Controller<N, L, D>,
    nbar: &[f64],
    theta: f64,
    varsigma: Option<f64>,
    vbar: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = c.config();
    let filters = cfg.order.saturating_sub(1);
    let mut nb = [0.0; N];
    for (d, s) in nb.iter_mut().zip(nbar) {
        *d = *s;
    }
    let mut consts = AnalysisConstants::recipe(cfg, nb);
    consts.theta = theta;
    consts.vbar = vbar;
    if let Some(v) = varsigma {
        consts.varsigma = v;
    }
    let bound = FixedTimeBound::new(cfg, &consts)
        .map_err(|e| errors::from_bound_error(py, &e, cfg.tau.get(..filters).unwrap_or(&[])))?;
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
    dict.set_item("theta", consts.theta)?;
    dict.set_item("varsigma", consts.varsigma)?;
    dict.set_item("vbar", consts.vbar)?;
    dict.set_item("nbar", PyArray1::from_slice(py, nbar))?;
    Ok(dict)
}
