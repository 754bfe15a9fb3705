//! Many runs at compiled speed: `_ControllerBank` (M controllers of one order stepped in one
//! call, threads through rayon, GIL released) and `_Recorder` (one controller that writes
//! every recorded signal of a sample into preallocated rows, for `fxtc.simulate`).
//!
//! Controllers are built from the configuration dict through the binding's parser and the
//! core's validation, once per run (with the run's overrides); a step allocates nothing.

use fxtc_core::bank::{step_block, Metrics, Refs, Run, Sample, Status, BANDS};
use fxtc_core::{Controller, StepError, MAX_NODES};
use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;

use crate::config::{parse, Parsed};
use crate::dispatch::Inner;
use crate::errors::{config_error, from_config_error, from_step_error, input_error};

/// Runs per rayon task: large enough to amortise scheduling, small enough to balance.
const CHUNK: usize = 64;

/// The runs of a bank, sized for the order (as `dispatch::Inner`).
enum Runs {
    O1(Vec<Run<1, MAX_NODES, 3>>),
    O2(Vec<Run<2, MAX_NODES, 4>>),
    O3(Vec<Run<3, MAX_NODES, 5>>),
    O4(Vec<Run<4, MAX_NODES, 6>>),
    O5(Vec<Run<5, MAX_NODES, 7>>),
    O6(Vec<Run<6, MAX_NODES, 8>>),
    O7(Vec<Run<7, MAX_NODES, 9>>),
    O8(Vec<Run<8, MAX_NODES, 10>>),
}

macro_rules! with_runs {
    ($runs:expr, $r:ident => $body:expr) => {
        match $runs {
            Runs::O1($r) => $body,
            Runs::O2($r) => $body,
            Runs::O3($r) => $body,
            Runs::O4($r) => $body,
            Runs::O5($r) => $body,
            Runs::O6($r) => $body,
            Runs::O7($r) => $body,
            Runs::O8($r) => $body,
        }
    };
}

impl Runs {
    fn empty(order: usize, m: usize) -> Self {
        match order {
            1 => Self::O1(Vec::with_capacity(m)),
            2 => Self::O2(Vec::with_capacity(m)),
            3 => Self::O3(Vec::with_capacity(m)),
            4 => Self::O4(Vec::with_capacity(m)),
            5 => Self::O5(Vec::with_capacity(m)),
            6 => Self::O6(Vec::with_capacity(m)),
            7 => Self::O7(Vec::with_capacity(m)),
            _ => Self::O8(Vec::with_capacity(m)),
        }
    }

    /// Appends the controller of `inner` (of the bank's order).
    fn push(&mut self, inner: Inner) {
        match (self, inner) {
            (Self::O1(v), Inner::O1(c)) => v.push(Run::new(*c)),
            (Self::O2(v), Inner::O2(c)) => v.push(Run::new(*c)),
            (Self::O3(v), Inner::O3(c)) => v.push(Run::new(*c)),
            (Self::O4(v), Inner::O4(c)) => v.push(Run::new(*c)),
            (Self::O5(v), Inner::O5(c)) => v.push(Run::new(*c)),
            (Self::O6(v), Inner::O6(c)) => v.push(Run::new(*c)),
            (Self::O7(v), Inner::O7(c)) => v.push(Run::new(*c)),
            (Self::O8(v), Inner::O8(c)) => v.push(Run::new(*c)),
            _ => {}
        }
    }

    fn len(&self) -> usize {
        with_runs!(self, r => r.len())
    }
}

/// Names of the scalar and list fields that may be overridden per run.
const SCALARS: [&str; 3] = ["alpha", "beta", "b"];
const LISTS: [&str; 9] = ["kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0"];

/// One override: the field, and its values row by row (`width` per run).
struct Override {
    name: String,
    width: usize,
    values: Vec<f64>,
    /// Whether the field is a list (an index is printed in messages).
    list: bool,
}

fn repr_f64(v: f64) -> String {
    // Python's repr: the shortest form that round-trips.
    let s = format!("{v:?}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

/// Reads `overrides` (a dict of float64 arrays with leading dimension `m`).
fn read_overrides(
    py: Python<'_>,
    parsed: &Parsed,
    overrides: Option<&Bound<'_, PyDict>>,
    m: usize,
) -> PyResult<Vec<Override>> {
    let mut out = Vec::new();
    let Some(dict) = overrides else {
        return Ok(out);
    };
    for (key, value) in dict.iter() {
        let name: String = key.extract()?;
        let list_pos = LISTS.iter().position(|k| *k == name);
        let is_scalar = SCALARS.contains(&name.as_str());
        if list_pos.is_none() && !is_scalar {
            return Err(config_error(
                py,
                &format!(
                    "overrides.{name}: not a numeric configuration field (expected one of {}, {})",
                    SCALARS.join(", "),
                    LISTS.join(", ")
                ),
                Some(&name),
                None,
                None,
            ));
        }
        let width = list_pos
            .and_then(|p| parsed.lists.get(p))
            .map_or(1, Vec::len);
        let arr: PyReadonlyArray1<'_, f64> = value.extract().map_err(|_| {
            input_error(
                py,
                &format!("overrides.{name}: expected a float64 array of shape ({m}, ...)"),
                "overrides",
            )
        })?;
        let flat = arr.as_slice().map_err(|_| {
            input_error(
                py,
                &format!("overrides.{name}: expected a contiguous array"),
                "overrides",
            )
        })?;
        if flat.len() != m.saturating_mul(width) {
            return Err(input_error(
                py,
                &format!(
                    "overrides.{name}: expected {} values ({m} runs x {width}), got {}",
                    m.saturating_mul(width),
                    flat.len()
                ),
                "overrides",
            ));
        }
        out.push(Override {
            name,
            width,
            values: flat.to_vec(),
            list: list_pos.is_some(),
        });
    }
    Ok(out)
}

/// The configuration of run `i`: `base` with the run's overrides.
fn run_config(base: &Parsed, overrides: &[Override], i: usize) -> Parsed {
    let mut p = base.clone();
    for o in overrides {
        let row = o.values.get(i * o.width..(i + 1) * o.width).unwrap_or(&[]);
        match o.name.as_str() {
            "alpha" => p.alpha = row.first().copied().unwrap_or(f64::NAN),
            "beta" => p.beta = row.first().copied().unwrap_or(f64::NAN),
            "b" => p.b = row.first().copied().unwrap_or(f64::NAN),
            name => {
                if let Some(slot) = LISTS
                    .iter()
                    .position(|k| *k == name)
                    .and_then(|pos| p.lists.get_mut(pos))
                {
                    slot.clear();
                    slot.extend_from_slice(row);
                }
            }
        }
    }
    p
}

/// A config error of run `i`, named after the override when the field is overridden.
fn override_error(
    py: Python<'_>,
    err: &fxtc_core::ConfigError,
    overrides: &[Override],
    i: usize,
) -> PyErr {
    let field = err.field.name();
    let Some(o) = overrides.iter().find(|o| o.name == field) else {
        // Not an overridden field: the base configuration is invalid.
        return from_config_error(py, err);
    };
    let text = err.to_string();
    let problem = text.split_once(": ").map_or(text.as_str(), |(_, p)| p);
    let position = match (o.list, err.index) {
        (true, Some(j)) => format!("[{i}, {j}]"),
        _ => format!("[{i}]"),
    };
    let value = o
        .values
        .get(i * o.width + err.index.unwrap_or(0))
        .copied()
        .unwrap_or(f64::NAN);
    let message = format!(
        "overrides.{field}{position} = {}: {problem}",
        repr_f64(value)
    );
    let obj = value.into_pyobject(py).ok().map(Bound::into_any);
    config_error(py, &message, Some(field), err.index, obj.as_ref())
}

/// A per-sample input given as a float or an `(M,)` float64 array.
enum Input<'py> {
    All(f64),
    PerRun(PyReadonlyArray1<'py, f64>),
}

fn read_input<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    m: usize,
) -> PyResult<Input<'py>> {
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(Input::All(v));
    }
    let arr: PyReadonlyArray1<'py, f64> = obj.extract().map_err(|_| {
        input_error(
            py,
            &format!("{name}: expected a float or a float64 array of shape ({m},)"),
            name,
        )
    })?;
    if arr.len() != m || arr.as_slice().is_err() {
        return Err(input_error(
            py,
            &format!("{name}: expected shape ({m},), got {:?}", arr.shape()),
            name,
        ));
    }
    Ok(Input::PerRun(arr))
}

fn as_refs<'a>(input: &'a Input<'_>) -> Refs<'a> {
    match input {
        Input::All(v) => Refs::All(*v),
        Input::PerRun(a) => Refs::PerRun(a.as_slice().unwrap_or(&[])),
    }
}

/// A bank of `M` controllers of one order (internal; used by :func:`fxtc.simulate_many`).
///
/// Parameters
/// ----------
/// cfg : dict
///     Configuration in the schema of ``docs/law.md`` §15.1.
/// m : int
///     Number of runs ``M >= 1``.
/// overrides : dict of str to numpy.ndarray, optional
///     Per-run values of numeric fields: float64 arrays of shape ``(M,)`` for ``alpha``,
///     ``beta``, ``b`` and ``(M, len)`` for the list fields.
/// threads : int, optional
///     Worker threads (default: one per core).
#[pyclass(name = "_ControllerBank", module = "fxtc._fxtc")]
pub(crate) struct PyBank {
    runs: Runs,
    order: usize,
    /// Worker threads; `None` for one thread (the calling one: no hand-off per sample).
    pool: Option<rayon::ThreadPool>,
}

fn build_pool(py: Python<'_>, threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    match threads {
        Some(0) => return Err(input_error(py, "threads = 0: must be >= 1", "threads")),
        Some(1) => return Ok(None),
        Some(t) => builder = builder.num_threads(t),
        None => {}
    }
    builder
        .build()
        .map(Some)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

#[pymethods]
impl PyBank {
    #[new]
    #[pyo3(signature = (cfg, m, overrides=None, threads=None))]
    fn new(
        py: Python<'_>,
        cfg: &Bound<'_, PyAny>,
        m: usize,
        overrides: Option<&Bound<'_, PyDict>>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if m == 0 {
            return Err(input_error(py, "M = 0: at least one run is needed", "x0"));
        }
        let base = parse(cfg)?;
        let ovr = read_overrides(py, &base, overrides, m)?;
        let mut runs = Runs::empty(base.order, m);
        for i in 0..m {
            let p = if ovr.is_empty() {
                base.clone()
            } else {
                run_config(&base, &ovr, i)
            };
            let inner = Inner::new(&p).map_err(|e| override_error(py, &e, &ovr, i))?;
            runs.push(inner);
        }
        Ok(Self {
            runs,
            order: base.order,
            pool: build_pool(py, threads)?,
        })
    }

    /// int: Number of runs ``M``.
    #[getter]
    fn size(&self) -> usize {
        self.runs.len()
    }

    /// int: The order ``n``.
    #[getter]
    fn order(&self) -> usize {
        self.order
    }

    /// Step every running run by one sample (stopped runs are skipped).
    ///
    /// Parameters
    /// ----------
    /// k : int
    ///     Sample index.
    /// t : float
    ///     Sample time ``t_k`` [s].
    /// x : numpy.ndarray
    ///     ``(M, n)`` float64 measured states (C-contiguous).
    /// xd : float or numpy.ndarray
    ///     Reference, a float or ``(M,)`` float64.
    /// xd_dot : float or numpy.ndarray
    ///     Reference velocity.
    /// xd_ddot : float or numpy.ndarray
    ///     Reference acceleration.
    /// dt : float
    ///     Time to the next sample [s].
    /// end : float or numpy.ndarray
    ///     End of the settling window of the metrics (fault onset; ``inf`` for none).
    /// u : numpy.ndarray
    ///     ``(M,)`` float64, receives the controls of the running runs.
    /// z : numpy.ndarray, optional
    ///     ``(M, n)`` float64, receives the error surfaces.
    ///
    /// Returns
    /// -------
    /// int
    ///     How many runs stopped at this sample.
    #[pyo3(signature = (k, t, x, xd, xd_dot, xd_ddot, dt, end, u, z=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        k: u64,
        t: f64,
        x: PyReadonlyArray2<'py, f64>,
        xd: &Bound<'py, PyAny>,
        xd_dot: &Bound<'py, PyAny>,
        xd_ddot: &Bound<'py, PyAny>,
        dt: f64,
        end: &Bound<'py, PyAny>,
        mut u: PyReadwriteArray1<'py, f64>,
        z: Option<PyReadwriteArray2<'py, f64>>,
    ) -> PyResult<usize> {
        let m = self.runs.len();
        let n = self.order;
        if x.shape() != [m, n] {
            return Err(input_error(
                py,
                &format!("x: expected shape ({m}, {n}), got {:?}", x.shape()),
                "x",
            ));
        }
        let inputs = [
            read_input(py, xd, "xd", m)?,
            read_input(py, xd_dot, "xd_dot", m)?,
            read_input(py, xd_ddot, "xd_ddot", m)?,
            read_input(py, end, "end", m)?,
        ];
        let [a, b, c, e] = &inputs;
        let sample = Sample {
            k,
            t,
            dt,
            xd: as_refs(a),
            xd_dot: as_refs(b),
            xd_ddot: as_refs(c),
            end: as_refs(e),
        };
        let xs = x
            .as_slice()
            .map_err(|_| input_error(py, "x: expected a contiguous array", "x"))?;
        let us = u
            .as_slice_mut()
            .map_err(|_| input_error(py, "u: expected a contiguous array", "u"))?;
        if us.len() != m {
            return Err(input_error(py, &format!("u: expected shape ({m},)"), "u"));
        }
        let mut z = z;
        let zs = match z.as_mut() {
            Some(arr) => {
                let s = arr
                    .as_slice_mut()
                    .map_err(|_| input_error(py, "z: expected a contiguous array", "z"))?;
                if s.len() != m * n {
                    return Err(input_error(
                        py,
                        &format!("z: expected shape ({m}, {n})"),
                        "z",
                    ));
                }
                Some(s)
            }
            None => None,
        };
        let pool = &self.pool;
        let runs = &mut self.runs;
        let stopped = py.detach(|| match pool {
            Some(pool) if m > CHUNK => {
                pool.install(|| with_runs!(runs, r => par_step(r, &sample, xs, us, zs, n)))
            }
            _ => with_runs!(runs, r => step_block(r, 0, &sample, xs, us, zs)),
        });
        Ok(stopped)
    }

    /// Write into ``out`` whether each run is still going.
    ///
    /// Parameters
    /// ----------
    /// out : numpy.ndarray
    ///     ``(M,)`` bool array.
    fn running(&self, mut out: PyReadwriteArray1<'_, bool>) -> PyResult<()> {
        let out = out.as_slice_mut()?;
        with_runs!(&self.runs, r => {
            for (d, run) in out.iter_mut().zip(r.iter()) {
                *d = run.status.is_running();
            }
        });
        Ok(())
    }

    /// Stop runs from outside (a plant failure) at sample ``k``.
    ///
    /// Parameters
    /// ----------
    /// k : int
    ///     Sample index recorded as the run's stop.
    /// mask : numpy.ndarray
    ///     ``(M,)`` bool, the runs to stop (stopped runs keep their first status).
    fn halt(&mut self, k: u64, mask: PyReadonlyArray1<'_, bool>) -> PyResult<()> {
        let mask = mask.as_slice()?;
        with_runs!(&mut self.runs, r => {
            for (run, stop) in r.iter_mut().zip(mask) {
                if *stop {
                    run.halt(k);
                }
            }
        });
        Ok(())
    }

    /// Return the status of every run.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``code`` (0 running, 1 step error, 2 halted), ``k`` (sample of the stop or -1),
    ///     ``stage`` (barrier index or -1) as ``(M,)`` int64 arrays, and ``error`` (a list of
    ///     the step errors as exceptions, ``None`` where there is none).
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.runs.len();
        let mut code = Vec::with_capacity(m);
        let mut ks = Vec::with_capacity(m);
        let mut stage = Vec::with_capacity(m);
        let errors = PyList::empty(py);
        with_runs!(&self.runs, r => {
            for run in r {
                match run.status {
                    Status::Running => {
                        code.push(0_i64);
                        ks.push(-1_i64);
                        stage.push(-1_i64);
                        errors.append(py.None())?;
                    }
                    Status::Stopped { k, error } => {
                        code.push(1);
                        ks.push(i64::try_from(k).unwrap_or(i64::MAX));
                        let idx = match error {
                            StepError::BarrierViolation { index, .. } => {
                                i64::try_from(index).unwrap_or(-1)
                            }
                            _ => -1,
                        };
                        stage.push(idx);
                        errors.append(from_step_error(py, &error).into_value(py))?;
                    }
                    Status::Halted { k } => {
                        code.push(2);
                        ks.push(i64::try_from(k).unwrap_or(i64::MAX));
                        stage.push(-1);
                        errors.append(py.None())?;
                    }
                }
            }
        });
        let d = PyDict::new(py);
        d.set_item("code", PyArray1::from_vec(py, code))?;
        d.set_item("k", PyArray1::from_vec(py, ks))?;
        d.set_item("stage", PyArray1::from_vec(py, stage))?;
        d.set_item("error", errors)?;
        Ok(d)
    }

    /// Return the online metrics of every run.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``(M,)`` arrays ``samples``, ``max_abs_z1``, ``max_abs_z1_window`` (on
    ///     ``1 <= t < end``), ``window_samples``, ``max_abs_z1_after`` (on ``t >= end``),
    ///     ``after_samples``; ``settle`` ``(M, 3)`` (sample index of ``t_c`` per band, or -1)
    ///     and ``barrier_min`` ``(M, n)``.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_runs!(&self.runs, r => metrics_dict(py, r, self.order))
    }
}

/// The metrics of every run as a dict of arrays (see `PyBank::metrics`).
fn metrics_dict<'py, const N: usize, const L: usize, const D: usize>(
    py: Python<'py>,
    runs: &[Run<N, L, D>],
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let m = runs.len();
    let ms = || runs.iter().map(|r| &r.metrics);
    let d = PyDict::new(py);
    let u64s = |f: fn(&Metrics<N>) -> u64| PyArray1::from_iter(py, ms().map(f));
    let f64s = |f: fn(&Metrics<N>) -> f64| PyArray1::from_iter(py, ms().map(f));
    d.set_item("samples", u64s(|x| x.samples))?;
    d.set_item("max_abs_z1", f64s(|x| x.max_abs_z1))?;
    d.set_item("max_abs_z1_window", f64s(|x| x.max_abs_z1_window))?;
    d.set_item("window_samples", u64s(|x| x.window_samples))?;
    d.set_item("max_abs_z1_after", f64s(|x| x.max_abs_z1_after))?;
    d.set_item("after_samples", u64s(|x| x.after_samples))?;
    let settle = PyArray1::from_iter(
        py,
        ms().flat_map(|x| {
            (0..BANDS).map(move |b| {
                x.settling_sample(b, true)
                    .and_then(|j| i64::try_from(j).ok())
                    .unwrap_or(-1)
            })
        }),
    );
    d.set_item("settle", settle.reshape([m, BANDS])?)?;
    let barrier = PyArray1::from_iter(py, ms().flat_map(|x| x.barrier_min.iter().take(n).copied()));
    d.set_item("barrier_min", barrier.reshape([m, n])?)?;
    Ok(d)
}

/// Steps all runs in chunks of [`CHUNK`] on the current rayon pool.
fn par_step<const N: usize, const L: usize, const D: usize>(
    runs: &mut [Run<N, L, D>],
    sample: &Sample<'_>,
    x: &[f64],
    u: &mut [f64],
    z: Option<&mut [f64]>,
    n: usize,
) -> usize {
    let width = CHUNK * n.max(1);
    match z {
        Some(z) => runs
            .par_chunks_mut(CHUNK)
            .zip(x.par_chunks(width))
            .zip(u.par_chunks_mut(CHUNK))
            .zip(z.par_chunks_mut(width))
            .enumerate()
            .map(|(c, (((r, xs), us), zs))| step_block(r, c * CHUNK, sample, xs, us, Some(zs)))
            .sum(),
        None => runs
            .par_chunks_mut(CHUNK)
            .zip(x.par_chunks(width))
            .zip(u.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((r, xs), us))| step_block(r, c * CHUNK, sample, xs, us, None))
            .sum(),
    }
}

// ------------------------------------------------------------------------------ recorder

/// The sized controller of a recorder.
enum One {
    O1(Box<Controller<1, MAX_NODES, 3>>),
    O2(Box<Controller<2, MAX_NODES, 4>>),
    O3(Box<Controller<3, MAX_NODES, 5>>),
    O4(Box<Controller<4, MAX_NODES, 6>>),
    O5(Box<Controller<5, MAX_NODES, 7>>),
    O6(Box<Controller<6, MAX_NODES, 8>>),
    O7(Box<Controller<7, MAX_NODES, 9>>),
    O8(Box<Controller<8, MAX_NODES, 10>>),
}

macro_rules! with_one {
    ($one:expr, $c:ident => $body:expr) => {
        match $one {
            One::O1($c) => $body,
            One::O2($c) => $body,
            One::O3($c) => $body,
            One::O4($c) => $body,
            One::O5($c) => $body,
            One::O6($c) => $body,
            One::O7($c) => $body,
            One::O8($c) => $body,
        }
    };
}

impl From<Inner> for One {
    fn from(inner: Inner) -> Self {
        match inner {
            Inner::O1(c) => Self::O1(c),
            Inner::O2(c) => Self::O2(c),
            Inner::O3(c) => Self::O3(c),
            Inner::O4(c) => Self::O4(c),
            Inner::O5(c) => Self::O5(c),
            Inner::O6(c) => Self::O6(c),
            Inner::O7(c) => Self::O7(c),
            Inner::O8(c) => Self::O8(c),
        }
    }
}

/// One controller recording a closed-loop run into preallocated rows (internal).
///
/// :func:`fxtc.simulate` steps it once per sample.
///
/// Parameters
/// ----------
/// cfg : dict
///     Configuration (``Controller.to_config()``).
/// state : numpy.ndarray
///     Start state (``Controller.get_state()``).
/// capacity : int
///     Number of rows ``K``.
/// nx : int
///     Physical state dimension.
#[pyclass(name = "_Recorder", module = "fxtc._fxtc")]
pub(crate) struct PyRecorder {
    ctrl: One,
    n: usize,
    nx: usize,
    capacity: usize,
    rows: usize,
    /// `x, x_ctrl, xd (3), u, v, z, varrho, theta_hat, s (n - 1)` per row.
    x: Vec<f64>,
    xc: Vec<f64>,
    xd: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    z: Vec<f64>,
    varrho: Vec<f64>,
    theta: Vec<f64>,
    s: Vec<f64>,
    /// State before the last successful step, and that step's inputs.
    prev_state: Vec<f64>,
    last_x: Vec<f64>,
    last_refs: [f64; 3],
    scratch: Vec<f64>,
}

fn read_row(obj: &Bound<'_, PyAny>, out: &mut [f64], name: &str) -> PyResult<()> {
    let py = obj.py();
    let len = out.len();
    let wrong = || input_error(py, &format!("{name}: expected {len} numbers"), name);
    if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() != out.len() {
            return Err(wrong());
        }
        for (d, item) in out.iter_mut().zip(t.iter()) {
            *d = item.extract::<f64>()?;
        }
        return Ok(());
    }
    if let Ok(l) = obj.cast::<PyList>() {
        if l.len() != out.len() {
            return Err(wrong());
        }
        for (d, item) in out.iter_mut().zip(l.iter()) {
            *d = item.extract::<f64>()?;
        }
        return Ok(());
    }
    let seq = obj.try_iter()?;
    let mut count = 0;
    for item in seq {
        let item = item?;
        let slot = out.get_mut(count).ok_or_else(wrong)?;
        *slot = item.extract::<f64>()?;
        count += 1;
    }
    if count != out.len() {
        return Err(wrong());
    }
    Ok(())
}

#[pymethods]
impl PyRecorder {
    #[new]
    fn new(
        py: Python<'_>,
        cfg: &Bound<'_, PyAny>,
        state: PyReadonlyArray1<'_, f64>,
        capacity: usize,
        nx: usize,
    ) -> PyResult<Self> {
        let parsed = parse(cfg)?;
        let n = parsed.order;
        let mut one: One = Inner::new(&parsed)
            .map_err(|e| from_config_error(py, &e))?
            .into();
        let st = state.as_slice()?;
        with_one!(&mut one, c => c.import_state(st))
            .map_err(|e| crate::errors::from_state_error(py, &e))?;
        let rows = |w: usize| -> PyResult<Vec<f64>> {
            let len = capacity
                .checked_mul(w)
                .ok_or_else(|| input_error(py, "capacity: too large", "capacity"))?;
            let mut v = Vec::new();
            v.try_reserve_exact(len)
                .map_err(|_| pyo3::exceptions::PyMemoryError::new_err("result arrays"))?;
            Ok(v)
        };
        Ok(Self {
            n,
            nx,
            capacity,
            rows: 0,
            x: rows(nx)?,
            xc: rows(n)?,
            xd: rows(3)?,
            u: rows(1)?,
            v: rows(1)?,
            z: rows(n)?,
            varrho: rows(n)?,
            theta: rows(n)?,
            s: rows(n - 1)?,
            prev_state: st.to_vec(),
            last_x: vec![0.0; n],
            last_refs: [0.0; 3],
            scratch: vec![0.0; nx.max(n)],
            ctrl: one,
        })
    }

    /// Step and record the next row (nothing is recorded on an error).
    ///
    /// Parameters
    /// ----------
    /// x : sequence of float
    ///     Physical state.
    /// x_ctrl : sequence of float
    ///     State in controller coordinates.
    /// refs : tuple of float
    ///     ``(xd, xd_dot, xd_ddot)``.
    /// dt : float
    ///     Sampling period [s].
    /// actuate : callable, optional
    ///     ``actuate(u) -> v``; the identity if ``None``.
    ///
    /// Returns
    /// -------
    /// float
    ///     The physical input ``v``.
    #[pyo3(signature = (x, x_ctrl, refs, dt, actuate=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        x_ctrl: &Bound<'_, PyAny>,
        refs: &Bound<'_, PyAny>,
        dt: f64,
        actuate: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        if self.rows >= self.capacity {
            return Err(input_error(py, "recorder is full", "capacity"));
        }
        let n = self.n;
        let mut xc = [0.0_f64; fxtc_core::MAX_ORDER];
        let xc = xc.get_mut(..n).unwrap_or(&mut []);
        read_row(x_ctrl, xc, "x_ctrl")?;
        let mut r = [0.0_f64; 3];
        read_row(refs, &mut r, "reference")?;
        let [xd, xd_dot, xd_ddot] = r;
        let mut before = [0.0_f64; 2 * fxtc_core::MAX_ORDER];
        let before = before.get_mut(..2 * n).unwrap_or(&mut []);
        let out = with_one!(&mut self.ctrl, c => {
            let _ = c.export_state(before);
            match c.step(xc, xd, xd_dot, xd_ddot, dt) {
                Ok(out) => {
                    let terms = out.terms;
                    let u = out.u;
                    for t in terms.iter().take(n) {
                        self.z.push(t.z);
                        self.varrho.push(t.varrho);
                    }
                    let st = c.state();
                    self.theta.extend(st.theta_hat.iter().take(n));
                    self.s.extend(st.s.iter().take(n - 1));
                    Ok(u)
                }
                Err(e) => Err(e),
            }
        });
        let u = out.map_err(|e| from_step_error(py, &e))?;
        let v = match actuate {
            Some(f) => f.call1((u,)).and_then(|o| o.extract::<f64>()),
            None => Ok(u),
        };
        let v = match v {
            Ok(v) => v,
            Err(e) => {
                // Roll back the rows written above; the controller has stepped (the caller
                // records the failure and stops).
                self.z.truncate(self.rows * n);
                self.varrho.truncate(self.rows * n);
                self.theta.truncate(self.rows * n);
                self.s.truncate(self.rows * (n - 1));
                return Err(e);
            }
        };
        let scratch = self.scratch.get_mut(..self.nx).unwrap_or(&mut []);
        if let Err(e) = read_row(x, scratch, "x") {
            self.z.truncate(self.rows * n);
            self.varrho.truncate(self.rows * n);
            self.theta.truncate(self.rows * n);
            self.s.truncate(self.rows * (n - 1));
            return Err(e);
        }
        self.x.extend_from_slice(scratch);
        self.xc.extend_from_slice(xc);
        self.xd.extend_from_slice(&r);
        self.u.push(u);
        self.v.push(v);
        self.prev_state.clear();
        self.prev_state.extend_from_slice(before);
        self.last_x.clear();
        self.last_x.extend_from_slice(xc);
        self.last_refs = r;
        self.rows += 1;
        Ok(v)
    }

    /// int: Number of rows recorded.
    #[getter]
    fn rows(&self) -> usize {
        self.rows
    }

    /// Return the inputs of the last recorded step.
    ///
    /// Returns
    /// -------
    /// tuple or None
    ///     ``(state_before, x_ctrl, (xd, xd_dot, xd_ddot))``, ``None`` before any step.
    fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        if self.rows == 0 {
            return Ok(None);
        }
        let st = PyArray1::from_slice(py, &self.prev_state);
        let x = PyArray1::from_slice(py, &self.last_x);
        let [a, b, c] = self.last_refs;
        Ok(Some(PyTuple::new(
            py,
            [
                st.into_any(),
                x.into_any(),
                PyTuple::new(py, [a, b, c])?.into_any(),
            ],
        )?))
    }

    /// Hand over the recorded rows (the recorder is empty afterwards).
    ///
    /// Returns
    /// -------
    /// dict
    ///     Arrays ``x, x_ctrl, xd, u, v, z, varrho, theta_hat, s`` with one row per sample.
    fn take<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let k = self.rows;
        let d = PyDict::new(py);
        let put = |name: &str, data: Vec<f64>, w: Option<usize>| -> PyResult<()> {
            let a = PyArray1::from_vec(py, data);
            match w {
                Some(w) => d.set_item(name, a.reshape([k, w])?),
                None => d.set_item(name, a),
            }
        };
        put("x", std::mem::take(&mut self.x), Some(self.nx))?;
        put("x_ctrl", std::mem::take(&mut self.xc), Some(self.n))?;
        put("xd", std::mem::take(&mut self.xd), Some(3))?;
        put("u", std::mem::take(&mut self.u), None)?;
        put("v", std::mem::take(&mut self.v), None)?;
        put("z", std::mem::take(&mut self.z), Some(self.n))?;
        put("varrho", std::mem::take(&mut self.varrho), Some(self.n))?;
        put("theta_hat", std::mem::take(&mut self.theta), Some(self.n))?;
        put("s", std::mem::take(&mut self.s), Some(self.n - 1))?;
        self.rows = 0;
        Ok(d)
    }
}

/// Return ``exp`` of every entry through the platform's C library.
///
/// This is the function behind :func:`math.exp`, so vectorised plants and faults give the
/// bits of the scalar ones (NumPy's own ``exp`` may differ in the last bit).
///
/// Parameters
/// ----------
/// x : numpy.ndarray
///     ``(M,)`` float64 values.
///
/// Returns
/// -------
/// numpy.ndarray
///     ``(M,)`` values ``exp(x)``.
#[pyfunction]
#[pyo3(name = "_libm_exp")]
pub(crate) fn libm_exp<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let values: Vec<f64> = x.as_array().iter().map(|v| v.exp()).collect();
    Ok(PyArray1::from_vec(py, values))
}

// ------------------------------------------------------------------------ compiled plants

/// A parameter of a compiled fault: one value, or one per run of the bank.
#[derive(Clone, Debug)]
enum Param {
    All(f64),
    PerRun(Vec<f64>),
}

impl Param {
    #[inline]
    fn at(&self, i: usize) -> f64 {
        match self {
            Self::All(v) => *v,
            Self::PerRun(v) => v.get(i).copied().unwrap_or(f64::NAN),
        }
    }
}

/// A fault time profile.
#[derive(Clone, Debug)]
enum Profile {
    Abrupt { t0: Param },
    Incipient { t0: Param, nu: Param },
}

impl Profile {
    /// `kappa(t)` of run `i`, as `fxtc.faults.Abrupt` / `Incipient` compute it.
    #[inline]
    fn kappa(&self, t: f64, i: usize) -> f64 {
        match self {
            Self::Abrupt { t0 } => {
                if t < t0.at(i) {
                    0.0
                } else {
                    1.0
                }
            }
            Self::Incipient { t0, nu } => {
                let t0 = t0.at(i);
                if t < t0 {
                    0.0
                } else {
                    1.0 - (-nu.at(i) * (t - t0)).exp()
                }
            }
        }
    }
}

/// A compiled actuator fault (the models of `fxtc.faults`).
#[derive(Clone, Debug)]
enum Fault {
    None,
    Additive {
        profile: Profile,
        gain: Param,
        weight: Param,
        offset: Param,
    },
    Loss {
        profile: Profile,
        rho: Param,
    },
    Bias {
        profile: Profile,
        b: Param,
    },
    Stuck {
        t0: Param,
        value: Param,
    },
    Composite(Vec<Fault>),
}

/// Python's `math.sin`/`math.cos` raise on an infinite argument; so does the compiled plant.
#[inline]
fn checked(arg: f64) -> Result<f64, ()> {
    if arg.is_infinite() {
        Err(())
    } else {
        Ok(arg)
    }
}

impl Fault {
    /// The applied input of run `i`, with the operations of the Python `apply`.
    fn apply(&self, t: f64, x: &[f64], u: f64, i: usize) -> Result<f64, ()> {
        Ok(match self {
            Self::None => u,
            Self::Additive {
                profile,
                gain,
                weight,
                offset,
            } => {
                let kappa = profile.kappa(t, i);
                if kappa == 0.0 {
                    u
                } else {
                    let x0 = x.first().copied().unwrap_or(0.0);
                    let x1 = x.get(1).copied().unwrap_or(0.0);
                    let chi =
                        gain.at(i) * (x0 * x1 + weight.at(i) * checked(u)?.sin()) + offset.at(i);
                    u + kappa * chi
                }
            }
            Self::Loss { profile, rho } => (1.0 - rho.at(i) * profile.kappa(t, i)) * u,
            Self::Bias { profile, b } => u + profile.kappa(t, i) * b.at(i),
            Self::Stuck { t0, value } => {
                if t < t0.at(i) {
                    u
                } else {
                    value.at(i)
                }
            }
            Self::Composite(parts) => {
                let mut v = u;
                for f in parts {
                    v = f.apply(t, x, v, i)?;
                }
                v
            }
        })
    }
}

/// A compiled plant (`fxtc.plants.ExampleA`, `fxtc.plants.Electromechanical`).
#[derive(Clone, Debug)]
enum Plant {
    ExampleA,
    Electro {
        bm: f64,
        nm: f64,
        inv_dm: f64,
        inv_l: f64,
        kb_emf: f64,
        r: f64,
        l_dm: f64,
        disturbances: bool,
    },
}

impl Plant {
    fn dim(&self) -> usize {
        match self {
            Self::ExampleA => 2,
            Self::Electro { .. } => 3,
        }
    }

    /// `rhs(t, x, u)` of the Python plant, the same operations in the same order.
    #[inline]
    fn rhs(&self, fault: &Fault, t: f64, x: [f64; 3], u: f64, i: usize) -> Result<[f64; 3], ()> {
        let [x1, x2, x3] = x;
        let n = self.dim();
        let u = fault.apply(t, x.get(..n).unwrap_or(&x), u, i)?;
        Ok(match self {
            Self::ExampleA => [x2 + 0.1 * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + u, 0.0],
            Self::Electro {
                bm,
                nm,
                inv_dm,
                inv_l,
                kb_emf,
                r,
                disturbances,
                ..
            } => {
                let mut dx1 = x2;
                let mut dx2 = (x3 - bm * x2 - nm * checked(x1)?.sin()) * inv_dm;
                let mut dx3 = (u - kb_emf * x2 - r * x3) * inv_l;
                if *disturbances {
                    dx1 += 0.5 * checked(x1 * x1)?.sin() + 0.01 * checked(0.1 * x1 * t)?.cos();
                    dx2 += 0.02 * checked(x2 * t)?.cos();
                    dx3 += 0.03 * checked(x3 * t)?.sin();
                }
                [dx1, dx2, dx3]
            }
        })
    }

    #[inline]
    fn measure(&self, x: [f64; 3]) -> [f64; 3] {
        match self {
            Self::ExampleA => x,
            Self::Electro { inv_dm, .. } => [x[0], x[1], x[2] * inv_dm],
        }
    }

    #[inline]
    fn actuate(&self, u: f64) -> f64 {
        match self {
            Self::ExampleA => u,
            Self::Electro { l_dm, .. } => l_dm * u,
        }
    }
}

/// The reference `fxtc.Sine`.
#[derive(Clone, Copy, Debug)]
struct SineRef {
    amplitude: f64,
    omega: f64,
    phase: f64,
    offset: f64,
}

impl SineRef {
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        let (a, w) = (self.amplitude, self.omega);
        let arg = w * t + self.phase;
        let sn = arg.sin();
        [self.offset + a * sn, a * w * arg.cos(), -a * w * w * sn]
    }
}

/// `x + s k`, component by component (as `a + h2 * b` in `fxtc.simulation`).
#[inline]
fn axpy(x: [f64; 3], s: f64, k: [f64; 3]) -> [f64; 3] {
    let ([a, b, c], [p, q, r]) = (x, k);
    [a + s * p, b + s * q, c + s * r]
}

/// Everything the compiled loop needs besides the runs.
#[derive(Clone, Debug)]
struct Sim {
    plant: Plant,
    fault: Fault,
    reference: SineRef,
    dt: f64,
    substeps: usize,
    steps: u64,
    end: Vec<f64>,
    every: u64,
    records: usize,
}

/// Per-run state of the compiled loop besides the controller.
#[derive(Clone, Copy, Debug)]
struct Lane {
    x: [f64; 3],
    vmin: f64,
    vmax: f64,
    peak: [f64; 3],
    /// Sample whose integration failed (a math domain error in the plant).
    failed_at: Option<u64>,
}

impl Sim {
    /// One sampling period of RK4 (as `fxtc.simulation` computes it).
    #[inline]
    fn advance(&self, t: f64, x: [f64; 3], v: f64, i: usize) -> Result<[f64; 3], ()> {
        let h = self.dt / self.substeps as f64;
        let h2 = 0.5 * h;
        let h6 = h / 6.0;
        let (p, f) = (&self.plant, &self.fault);
        let mut x = x;
        for m in 0..self.substeps {
            let ts = t + m as f64 * h;
            let k1 = p.rhs(f, ts, x, v, i)?;
            let k2 = p.rhs(f, ts + h2, axpy(x, h2, k1), v, i)?;
            let k3 = p.rhs(f, ts + h2, axpy(x, h2, k2), v, i)?;
            let k4 = p.rhs(f, ts + h, axpy(x, h, k3), v, i)?;
            let ([a, b, c], [p1, q1, r1], [p2, q2, r2]) = (x, k1, k2);
            let ([p3, q3, r3], [p4, q4, r4]) = (k3, k4);
            x = [
                a + h6 * (p1 + 2.0 * (p2 + p3) + p4),
                b + h6 * (q1 + 2.0 * (q2 + q3) + q4),
                c + h6 * (r1 + 2.0 * (r2 + r3) + r4),
            ];
        }
        Ok(x)
    }

    /// Samples `k0 .. k1` of run `i` (global index), recording into the run's rows.
    #[allow(clippy::too_many_arguments)]
    fn run<const N: usize, const L: usize, const D: usize>(
        &self,
        run: &mut Run<N, L, D>,
        lane: &mut Lane,
        i: usize,
        k0: u64,
        k1: u64,
        rec_x: &mut [f64],
        rec_v: &mut [f64],
        rec_z: &mut [f64],
    ) {
        let nx = self.plant.dim();
        let n = run.controller.order();
        let end = self.end.get(i).copied().unwrap_or(f64::INFINITY);
        for k in k0..k1.min(self.steps + 1) {
            let t = k as f64 * self.dt;
            let refs = self.reference.eval(t);
            let xc = self.plant.measure(lane.x);
            let Some((u, z)) =
                run.step_sample(k, t, end, xc.get(..n).unwrap_or(&xc), refs, self.dt)
            else {
                return;
            };
            let v = self.plant.actuate(u);
            lane.vmin = lane.vmin.min(v);
            lane.vmax = lane.vmax.max(v);
            for (p, xv) in lane.peak.iter_mut().zip(lane.x.iter()).take(nx) {
                *p = p.max(xv.abs());
            }
            if self.every > 0 && k % self.every == 0 {
                let j = usize::try_from(k / self.every).unwrap_or(usize::MAX);
                if let Some(dst) = rec_x.get_mut(j * nx..(j + 1) * nx) {
                    dst.copy_from_slice(lane.x.get(..nx).unwrap_or(&lane.x));
                }
                if let Some(dst) = rec_v.get_mut(j) {
                    *dst = v;
                }
                if let Some(dst) = rec_z.get_mut(j * n..(j + 1) * n) {
                    dst.copy_from_slice(z.get(..n).unwrap_or(&z));
                }
            }
            if k == self.steps {
                return;
            }
            match self.advance(t, lane.x, v, i) {
                Ok(x) => lane.x = x,
                Err(()) => {
                    lane.failed_at = Some(k);
                    run.halt(k + 1);
                    return;
                }
            }
        }
    }
}

fn param(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Param> {
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(Param::All(v));
    }
    let arr: PyReadonlyArray1<'_, f64> = obj.extract()?;
    let v = arr.as_array().to_vec();
    if v.len() != m {
        return Err(input_error(
            obj.py(),
            &format!("fault parameter: expected shape ({m},), got ({},)", v.len()),
            "plant",
        ));
    }
    Ok(Param::PerRun(v))
}

fn profile(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Profile> {
    let kind: String = obj.get_item(0)?.extract()?;
    match kind.as_str() {
        "abrupt" => Ok(Profile::Abrupt {
            t0: param(&obj.get_item(1)?, m)?,
        }),
        _ => Ok(Profile::Incipient {
            t0: param(&obj.get_item(1)?, m)?,
            nu: param(&obj.get_item(2)?, m)?,
        }),
    }
}

fn fault_tree(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Fault> {
    let kind: String = obj.get_item(0)?.extract()?;
    let item = |j: usize| obj.get_item(j);
    Ok(match kind.as_str() {
        "none" => Fault::None,
        "additive" => Fault::Additive {
            profile: profile(&item(1)?, m)?,
            gain: param(&item(2)?, m)?,
            weight: param(&item(3)?, m)?,
            offset: param(&item(4)?, m)?,
        },
        "loss" => Fault::Loss {
            profile: profile(&item(1)?, m)?,
            rho: param(&item(2)?, m)?,
        },
        "bias" => Fault::Bias {
            profile: profile(&item(1)?, m)?,
            b: param(&item(2)?, m)?,
        },
        "stuck" => Fault::Stuck {
            t0: param(&item(1)?, m)?,
            value: param(&item(2)?, m)?,
        },
        _ => {
            let parts = item(1)?;
            let mut out = Vec::new();
            for p in parts.try_iter()? {
                out.push(fault_tree(&p?, m)?);
            }
            Fault::Composite(out)
        }
    })
}

/// Many closed loops of a compiled plant (internal; used by :func:`fxtc.simulate_many`).
///
/// The plant, its fault and the reference are described by tuples built by
/// ``fxtc.ensemble``; every run advances with the operations of :func:`fxtc.simulate`.
///
/// Parameters
/// ----------
/// bank : _ControllerBank
///     The controllers (taken over: the bank is empty afterwards).
/// plant : tuple
///     ``("example_a",)`` or ``("electromechanical", bm, nm, inv_dm, inv_l, kb_emf, r,
///     l_dm, disturbances)``.
/// fault : tuple
///     The fault tree.
/// reference : tuple
///     ``(amplitude, omega, phase, offset)`` of a :class:`fxtc.Sine`.
/// x0 : numpy.ndarray
///     ``(M, n_x)`` initial states.
/// steps : int
///     Number of periods ``N``.
/// dt : float
///     Sampling period [s].
/// substeps : int
///     RK4 steps per period.
/// end : numpy.ndarray
///     ``(M,)`` settling-window ends.
/// every : int
///     Record every ``every``-th sample (0: none).
#[pyclass(name = "_CompiledRuns", module = "fxtc._fxtc")]
pub(crate) struct PyCompiled {
    runs: Runs,
    lanes: Vec<Lane>,
    sim: Sim,
    pool: Option<rayon::ThreadPool>,
    rec_x: Vec<f64>,
    rec_v: Vec<f64>,
    rec_z: Vec<f64>,
    order: usize,
}

#[pymethods]
impl PyCompiled {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        mut bank: PyRefMut<'_, PyBank>,
        plant: &Bound<'_, PyAny>,
        fault: &Bound<'_, PyAny>,
        reference: (f64, f64, f64, f64),
        x0: PyReadonlyArray2<'_, f64>,
        steps: u64,
        dt: f64,
        substeps: usize,
        end: PyReadonlyArray1<'_, f64>,
        every: u64,
    ) -> PyResult<Self> {
        let m = bank.runs.len();
        let kind: String = plant.get_item(0)?.extract()?;
        let plant = if kind == "example_a" {
            Plant::ExampleA
        } else {
            let g = |j: usize| -> PyResult<f64> { plant.get_item(j)?.extract() };
            Plant::Electro {
                bm: g(1)?,
                nm: g(2)?,
                inv_dm: g(3)?,
                inv_l: g(4)?,
                kb_emf: g(5)?,
                r: g(6)?,
                l_dm: g(7)?,
                disturbances: plant.get_item(8)?.extract()?,
            }
        };
        let nx = plant.dim();
        if x0.shape() != [m, nx] {
            return Err(input_error(
                py,
                "x0: wrong shape for the compiled plant",
                "x0",
            ));
        }
        let xs = x0.as_array();
        let lanes = (0..m)
            .map(|i| Lane {
                x: core::array::from_fn(|d| xs.get((i, d)).copied().unwrap_or(0.0)),
                vmin: f64::INFINITY,
                vmax: f64::NEG_INFINITY,
                peak: [0.0; 3],
                failed_at: None,
            })
            .collect();
        let records = steps
            .checked_div(every)
            .map_or(0, |q| usize::try_from(q + 1).unwrap_or(usize::MAX));
        let order = bank.order;
        let alloc = |len: usize| -> PyResult<Vec<f64>> {
            let mut v = Vec::new();
            v.try_reserve_exact(len)
                .map_err(|_| pyo3::exceptions::PyMemoryError::new_err("record arrays"))?;
            v.resize(len, f64::NAN);
            Ok(v)
        };
        let rec_x = alloc(m.saturating_mul(records).saturating_mul(nx))?;
        let rec_v = alloc(m.saturating_mul(records))?;
        let rec_z = alloc(m.saturating_mul(records).saturating_mul(order))?;
        let (a, w, ph, off) = reference;
        Ok(Self {
            runs: std::mem::replace(&mut bank.runs, Runs::empty(order, 0)),
            pool: bank.pool.take(),
            lanes,
            sim: Sim {
                plant,
                fault: fault_tree(fault, m)?,
                reference: SineRef {
                    amplitude: a,
                    omega: w,
                    phase: ph,
                    offset: off,
                },
                dt,
                substeps: substeps.max(1),
                steps,
                end: end.as_array().to_vec(),
                every,
                records,
            },
            rec_x,
            rec_v,
            rec_z,
            order,
        })
    }

    /// Advance every run over the samples ``k0 .. k1 - 1`` (GIL released).
    ///
    /// Parameters
    /// ----------
    /// k0 : int
    ///     First sample.
    /// k1 : int
    ///     One past the last sample.
    fn advance(&mut self, py: Python<'_>, k0: u64, k1: u64) {
        let Self {
            runs,
            lanes,
            sim,
            pool,
            rec_x,
            rec_v,
            rec_z,
            order,
        } = self;
        let (nx, n, k) = (sim.plant.dim(), *order, sim.records);
        let sim = &*sim;
        py.detach(|| {
            with_runs!(runs, r => {
                let work = |(i, (run, lane)): (usize, (&mut _, &mut Lane)), x: &mut [f64], v: &mut [f64], z: &mut [f64]| {
                    sim.run(run, lane, i, k0, k1, x, v, z);
                };
                if k == 0 {
                    let body = || {
                        r.par_iter_mut()
                            .zip(lanes.par_iter_mut())
                            .enumerate()
                            .with_min_len(CHUNK)
                            .for_each(|item| work(item, &mut [], &mut [], &mut []));
                    };
                    match pool {
                        Some(p) => p.install(body),
                        None => {
                            for (i, item) in r.iter_mut().zip(lanes.iter_mut()).enumerate() {
                                work((i, item), &mut [], &mut [], &mut []);
                            }
                        }
                    }
                } else {
                    let body = || {
                        r.par_iter_mut()
                            .zip(lanes.par_iter_mut())
                            .zip(rec_x.par_chunks_mut(k * nx))
                            .zip(rec_v.par_chunks_mut(k))
                            .zip(rec_z.par_chunks_mut(k * n.max(1)))
                            .enumerate()
                            .with_min_len(CHUNK)
                            .for_each(|(i, ((((run, lane), x), v), z))| work((i, (run, lane)), x, v, z));
                    };
                    match pool {
                        Some(p) => p.install(body),
                        None => {
                            let it = r
                                .iter_mut()
                                .zip(lanes.iter_mut())
                                .zip(rec_x.chunks_mut(k * nx))
                                .zip(rec_v.chunks_mut(k))
                                .zip(rec_z.chunks_mut(k * n.max(1)))
                                .enumerate();
                            for (i, ((((run, lane), x), v), z)) in it {
                                work((i, (run, lane)), x, v, z);
                            }
                        }
                    }
                }
            });
        });
    }

    /// Hand back the controllers as a bank, and the per-run plant figures.
    ///
    /// Parameters
    /// ----------
    /// bank : _ControllerBank
    ///     The bank this object was built from (it gets its runs back).
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``vmin``, ``vmax`` ``(M,)``, ``peak`` ``(M, n_x)``, ``failed_at`` ``(M,)`` (sample
    ///     whose integration failed, or -1), and ``x``, ``v``, ``z`` records ``(M, K, .)``
    ///     (empty without recording).
    fn finish<'py>(
        &mut self,
        py: Python<'py>,
        mut bank: PyRefMut<'_, PyBank>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let m = self.lanes.len();
        let nx = self.sim.plant.dim();
        let k = self.sim.records;
        let d = PyDict::new(py);
        d.set_item(
            "vmin",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.vmin)),
        )?;
        d.set_item(
            "vmax",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.vmax)),
        )?;
        let peak = PyArray1::from_iter(
            py,
            self.lanes
                .iter()
                .flat_map(|l| l.peak.iter().take(nx).copied()),
        );
        d.set_item("peak", peak.reshape([m, nx])?)?;
        d.set_item(
            "failed_at",
            PyArray1::from_iter(
                py,
                self.lanes.iter().map(|l| {
                    l.failed_at
                        .and_then(|k| i64::try_from(k).ok())
                        .unwrap_or(-1)
                }),
            ),
        )?;
        let n = self.order;
        d.set_item(
            "x",
            PyArray1::from_vec(py, std::mem::take(&mut self.rec_x)).reshape([m, k, nx])?,
        )?;
        d.set_item(
            "v",
            PyArray1::from_vec(py, std::mem::take(&mut self.rec_v)).reshape([m, k])?,
        )?;
        d.set_item(
            "z",
            PyArray1::from_vec(py, std::mem::take(&mut self.rec_z)).reshape([m, k, n])?,
        )?;
        bank.runs = std::mem::replace(&mut self.runs, Runs::empty(n, 0));
        Ok(d)
    }
}
