//! `_ControllerBank`: M runs of one order stepped in one call, threads through rayon, GIL
//! released (internal; used by `fxtc.simulate_many`).
//!
//! A bank holds one lane per run (the run's gains and state, see `fxtc_core::bank`) and the
//! RBF networks once: per-run configurations are built from the configuration dict and the
//! run's overrides through the binding's parser and the core's validation, and a step
//! allocates nothing.

use fxtc_core::bank::{step_block, Lane, LawLane, Metrics, Refs, Run, Sample, Status, BANDS};
use fxtc_core::baseline::Baseline;
use fxtc_core::{Controller, StepError, MAX_NODES};
use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::baseline;
use crate::config::parse;
use crate::cpu::wide;
use crate::dispatch::{with_controller, Inner};
use crate::errors::{from_step_error, input_error};
use crate::overrides::{override_error, read_overrides, run_config};

/// Runs per rayon task: large enough to amortise scheduling, small enough to balance.
pub(crate) const CHUNK: usize = 64;

/// The runs of one bank and the data they share (for the law, the RBF networks once).
pub(crate) struct Group<const N: usize, C: Lane<N>> {
    pub(crate) shared: Box<C::Shared>,
    pub(crate) runs: Vec<Run<N, C>>,
}

/// The runs of a bank, sized for the order (as `dispatch::Inner`): the law (`O`) or a
/// baseline (`B`).
pub(crate) enum Runs {
    O1(Group<1, LawLane<1, MAX_NODES, 3>>),
    O2(Group<2, LawLane<2, MAX_NODES, 4>>),
    O3(Group<3, LawLane<3, MAX_NODES, 5>>),
    O4(Group<4, LawLane<4, MAX_NODES, 6>>),
    O5(Group<5, LawLane<5, MAX_NODES, 7>>),
    O6(Group<6, LawLane<6, MAX_NODES, 8>>),
    O7(Group<7, LawLane<7, MAX_NODES, 9>>),
    O8(Group<8, LawLane<8, MAX_NODES, 10>>),
    B1(Group<1, Baseline<1>>),
    B2(Group<2, Baseline<2>>),
    B3(Group<3, Baseline<3>>),
    B4(Group<4, Baseline<4>>),
    B5(Group<5, Baseline<5>>),
    B6(Group<6, Baseline<6>>),
    B7(Group<7, Baseline<7>>),
    B8(Group<8, Baseline<8>>),
    /// No runs (a bank whose runs were handed to a compiled loop).
    Empty,
}

/// Evaluates `$body` with `$g` bound to the [`Group`] inside `$runs` (a place expression of
/// type [`Runs`]); `$empty` for [`Runs::Empty`].
macro_rules! with_runs {
    ($runs:expr, $g:ident => $body:expr, $empty:expr) => {
        match $runs {
            Runs::O1($g) => $body,
            Runs::O2($g) => $body,
            Runs::O3($g) => $body,
            Runs::O4($g) => $body,
            Runs::O5($g) => $body,
            Runs::O6($g) => $body,
            Runs::O7($g) => $body,
            Runs::O8($g) => $body,
            Runs::B1($g) => $body,
            Runs::B2($g) => $body,
            Runs::B3($g) => $body,
            Runs::B4($g) => $body,
            Runs::B5($g) => $body,
            Runs::B6($g) => $body,
            Runs::B7($g) => $body,
            Runs::B8($g) => $body,
            Runs::Empty => $empty,
        }
    };
}
pub(crate) use with_runs;

impl<const N: usize, const L: usize, const D: usize> Group<N, LawLane<N, L, D>> {
    /// A group sharing the networks of `first`, with room for `m` runs.
    fn of(first: &Controller<N, L, D>, m: usize) -> Self {
        Self {
            shared: Box::new(first.config().rbf),
            runs: Vec::with_capacity(m),
        }
    }

    /// Appends a run with the gains and state of `c` (whose networks are the group's: the
    /// overrides never touch `rbf`).
    fn push(&mut self, c: &Controller<N, L, D>) {
        self.runs.push(Run::new(LawLane::new(c)));
    }
}

macro_rules! runs_from_groups {
    ($($v:ident: $n:literal => $lane:ty;)*) => {$(
        impl From<Group<$n, $lane>> for Runs {
            fn from(g: Group<$n, $lane>) -> Self {
                Self::$v(g)
            }
        }
    )*};
}
runs_from_groups! {
    O1: 1 => LawLane<1, MAX_NODES, 3>;
    O2: 2 => LawLane<2, MAX_NODES, 4>;
    O3: 3 => LawLane<3, MAX_NODES, 5>;
    O4: 4 => LawLane<4, MAX_NODES, 6>;
    O5: 5 => LawLane<5, MAX_NODES, 7>;
    O6: 6 => LawLane<6, MAX_NODES, 8>;
    O7: 7 => LawLane<7, MAX_NODES, 9>;
    O8: 8 => LawLane<8, MAX_NODES, 10>;
    B1: 1 => Baseline<1>;
    B2: 2 => Baseline<2>;
    B3: 3 => Baseline<3>;
    B4: 4 => Baseline<4>;
    B5: 5 => Baseline<5>;
    B6: 6 => Baseline<6>;
    B7: 7 => Baseline<7>;
    B8: 8 => Baseline<8>;
}

impl Runs {
    /// The runs of the controllers `controllers` (all of one order).
    fn of(controllers: impl ExactSizeIterator<Item = PyResult<Inner>>) -> PyResult<Self> {
        let m = controllers.len();
        let mut runs = Self::Empty;
        for inner in controllers {
            let inner = inner?;
            match (&mut runs, &inner) {
                (Self::O1(g), Inner::O1(c)) => g.push(c),
                (Self::O2(g), Inner::O2(c)) => g.push(c),
                (Self::O3(g), Inner::O3(c)) => g.push(c),
                (Self::O4(g), Inner::O4(c)) => g.push(c),
                (Self::O5(g), Inner::O5(c)) => g.push(c),
                (Self::O6(g), Inner::O6(c)) => g.push(c),
                (Self::O7(g), Inner::O7(c)) => g.push(c),
                (Self::O8(g), Inner::O8(c)) => g.push(c),
                (Self::Empty, _) => {
                    runs = with_controller!(&inner, c => {
                        let mut g = Group::of(c, m);
                        g.push(c);
                        g.into()
                    });
                }
                _ => {} // unreachable: one parsed order for every run
            }
        }
        Ok(runs)
    }

    pub(crate) fn len(&self) -> usize {
        with_runs!(self, g => g.runs.len(), 0)
    }

    /// The order of the runs (0 without runs).
    pub(crate) fn order(&self) -> usize {
        with_runs!(self, g => g.runs.first().map_or(0, |r| r.lane.order()), 0)
    }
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

#[doc = stub_doc!("_ControllerBank")]
#[pyclass(name = "_ControllerBank", module = "fxtc._fxtc")]
pub(crate) struct PyBank {
    pub(crate) runs: Runs,
    pub(crate) order: usize,
    /// Worker threads; `None` for one thread (the calling one: no hand-off per sample).
    pub(crate) pool: Option<rayon::ThreadPool>,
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
        let runs = if let Some(kind) = baseline::kind_of(cfg)? {
            baseline::runs(py, cfg, kind, overrides, m)?
        } else {
            let base = parse(cfg)?;
            let ovr = read_overrides(py, &base, overrides, m)?;
            Runs::of((0..m).map(|i| {
                let p = if ovr.is_empty() {
                    base.clone()
                } else {
                    run_config(&base, &ovr, i)
                };
                Inner::new(&p).map_err(|e| override_error(py, &e, &ovr, i))
            }))?
        };
        let order = runs.order();
        Ok(Self {
            runs,
            order,
            pool: build_pool(py, threads)?,
        })
    }

    #[doc = stub_doc!("_ControllerBank.size")]
    #[getter]
    fn size(&self) -> usize {
        self.runs.len()
    }

    #[doc = stub_doc!("_ControllerBank.order")]
    #[getter]
    fn order(&self) -> usize {
        self.order
    }

    #[doc = stub_doc!("_ControllerBank.step")]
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
                pool.install(|| with_runs!(runs, g => par_step(g, &sample, xs, us, zs, n), 0))
            }
            _ => with_runs!(runs, g => wide(#[inline(always)] || step_block(&*g.shared, &mut g.runs, 0, &sample, xs, us, zs)), 0),
        });
        Ok(stopped)
    }

    #[doc = stub_doc!("_ControllerBank.running")]
    fn running(&self, mut out: PyReadwriteArray1<'_, bool>) -> PyResult<()> {
        let out = out.as_slice_mut()?;
        with_runs!(&self.runs, g => {
            for (d, run) in out.iter_mut().zip(g.runs.iter()) {
                *d = run.status.is_running();
            }
        }, {});
        Ok(())
    }

    #[doc = stub_doc!("_ControllerBank.halt")]
    fn halt(&mut self, k: u64, mask: PyReadonlyArray1<'_, bool>) -> PyResult<()> {
        let mask = mask.as_slice()?;
        with_runs!(&mut self.runs, g => {
            for (run, stop) in g.runs.iter_mut().zip(mask) {
                if *stop {
                    run.halt(k);
                }
            }
        }, {});
        Ok(())
    }

    #[doc = stub_doc!("_ControllerBank.status")]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.runs.len();
        let mut code = Vec::with_capacity(m);
        let mut ks = Vec::with_capacity(m);
        let mut stage = Vec::with_capacity(m);
        let errors = PyList::empty(py);
        with_runs!(&self.runs, g => {
            for run in &g.runs {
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
        }, {});
        let d = PyDict::new(py);
        d.set_item("code", PyArray1::from_vec(py, code))?;
        d.set_item("k", PyArray1::from_vec(py, ks))?;
        d.set_item("stage", PyArray1::from_vec(py, stage))?;
        d.set_item("error", errors)?;
        Ok(d)
    }

    #[doc = stub_doc!("_ControllerBank.metrics")]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_runs!(&self.runs, g => metrics_dict(py, &g.runs, self.order), metrics_dict::<1, LawLane<1, MAX_NODES, 3>>(py, &[], self.order))
    }
}

/// The metrics of every run as a dict of arrays (see `PyBank::metrics`).
fn metrics_dict<'py, const N: usize, C: Lane<N>>(
    py: Python<'py>,
    runs: &[Run<N, C>],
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
fn par_step<const N: usize, C>(
    group: &mut Group<N, C>,
    sample: &Sample<'_>,
    x: &[f64],
    u: &mut [f64],
    z: Option<&mut [f64]>,
    n: usize,
) -> usize
where
    C: Lane<N> + Send,
    C::Shared: Sync,
{
    let width = CHUNK * n.max(1);
    let shared = &*group.shared;
    let runs = &mut group.runs;
    match z {
        Some(z) => runs
            .par_chunks_mut(CHUNK)
            .zip(x.par_chunks(width))
            .zip(u.par_chunks_mut(CHUNK))
            .zip(z.par_chunks_mut(width))
            .enumerate()
            .map(|(c, (((r, xs), us), zs))| {
                wide(
                    #[inline(always)]
                    || step_block(shared, r, c * CHUNK, sample, xs, us, Some(zs)),
                )
            })
            .sum(),
        None => runs
            .par_chunks_mut(CHUNK)
            .zip(x.par_chunks(width))
            .zip(u.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((r, xs), us))| {
                wide(
                    #[inline(always)]
                    || step_block(shared, r, c * CHUNK, sample, xs, us, None),
                )
            })
            .sum(),
    }
}
