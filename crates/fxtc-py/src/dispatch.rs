//! Run-time order, compile-time sizes: [`Inner`] holds one `Controller<K, MAX_NODES, D_K>`
//! for the order `K` of the configuration (`D_K = max(3, K + 2)`, the NN input dimension of
//! the last step), boxed.
//!
//! Compared with the single run-time-sized `DynController` (`Controller<8, 64, 10>`), the
//! order-sized controllers compute the RBF distances over `D_K` coordinates instead of 10 and
//! copy `K` instead of 8 step terms per output; on Example A (n = 2, 11 nodes) that is about
//! 10 % of the core step time (measured while writing the binding: 224 ns against 199 ns per
//! step), for the price of eight monomorphised copies of the law in the extension module. The
//! node capacity stays `MAX_NODES` for every order: the node loop runs over the configured
//! `l_i` nodes only, so unused capacity costs memory, not time.
//!
//! `with_controller!` expands an expression once per order, with the controller bound to a
//! name, so every generic helper below is instantiated for the eight sizes.

use fxtc_core::config::Config;
use fxtc_core::{Controller, Gains, Rbf, StageTerms, StepError, StepOutput, MAX_NODES, MAX_ORDER};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::{Centers, Parsed};
use crate::convert::{scalar, vector, ArgError};
use crate::errors;

/// The controller of a configuration of order `K`, sized for it.
#[derive(Clone, Debug)]
pub(crate) enum Inner {
    /// Order 1.
    O1(Box<Controller<1, MAX_NODES, 3>>),
    /// Order 2.
    O2(Box<Controller<2, MAX_NODES, 4>>),
    /// Order 3.
    O3(Box<Controller<3, MAX_NODES, 5>>),
    /// Order 4.
    O4(Box<Controller<4, MAX_NODES, 6>>),
    /// Order 5.
    O5(Box<Controller<5, MAX_NODES, 7>>),
    /// Order 6.
    O6(Box<Controller<6, MAX_NODES, 8>>),
    /// Order 7.
    O7(Box<Controller<7, MAX_NODES, 9>>),
    /// Order 8.
    O8(Box<Controller<8, MAX_NODES, 10>>),
}

/// Evaluates `$body` with `$c` bound to the sized controller inside `$inner` (a place
/// expression of type [`Inner`], matched by reference or by mutable reference).
macro_rules! with_controller {
    ($inner:expr, $c:ident => $body:expr) => {
        match $inner {
            $crate::dispatch::Inner::O1($c) => $body,
            $crate::dispatch::Inner::O2($c) => $body,
            $crate::dispatch::Inner::O3($c) => $body,
            $crate::dispatch::Inner::O4($c) => $body,
            $crate::dispatch::Inner::O5($c) => $body,
            $crate::dispatch::Inner::O6($c) => $body,
            $crate::dispatch::Inner::O7($c) => $body,
            $crate::dispatch::Inner::O8($c) => $body,
        }
    };
}
pub(crate) use with_controller;

/// Builds the sized controller of a parsed configuration (the core validates every value).
fn build<const N: usize, const D: usize>(
    p: &Parsed,
) -> Result<Box<Controller<N, MAX_NODES, D>>, fxtc_core::ConfigError> {
    let mut nets: Vec<Rbf<MAX_NODES, D>> = Vec::with_capacity(p.rbf.len());
    for (i, net) in p.rbf.iter().enumerate() {
        let built = match net.centers {
            Centers::Rows(ref flat) => Rbf::from_flat(net.dim, flat, net.width),
            Centers::Diagonal { nodes, low, high } => {
                Rbf::diagonal(net.dim, low, high, nodes, net.width)
            }
        };
        nets.push(built.map_err(|e| e.at(i))?);
    }
    let gains = Gains::from_lists(p.lists.each_ref().map(Vec::as_slice));
    let [alpha, beta, b] = p.scalars;
    let mut cfg =
        Config::<N, MAX_NODES, D>::from_slices(p.order, p.mode, alpha, beta, b, &gains, &nets)?;
    cfg.filter_init = p.filter_init;
    cfg.discretisation = p.discretisation;
    Ok(Box::new(Controller::new(cfg)?))
}

impl Inner {
    /// The sized controller for `p.order` (1 to `MAX_ORDER`, checked by the parser).
    pub(crate) fn new(p: &Parsed) -> Result<Self, fxtc_core::ConfigError> {
        Ok(match p.order {
            1 => Self::O1(build::<1, 3>(p)?),
            2 => Self::O2(build::<2, 4>(p)?),
            3 => Self::O3(build::<3, 5>(p)?),
            4 => Self::O4(build::<4, 6>(p)?),
            5 => Self::O5(build::<5, 7>(p)?),
            6 => Self::O6(build::<6, 8>(p)?),
            7 => Self::O7(build::<7, 9>(p)?),
            _ => Self::O8(build::<8, 10>(p)?),
        })
    }

    /// The order `n`.
    pub(crate) fn order(&self) -> usize {
        with_controller!(self, c => c.order())
    }
}

/// Why a step failed.
pub(crate) enum Failure {
    /// An argument could not be read.
    Arg(ArgError),
    /// `x` has `got` entries instead of `expected`.
    Length {
        /// The order `n`.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The core refused the step.
    Step(StepError),
    /// A Python error (filling a step record).
    Py(PyErr),
}

impl Failure {
    /// The Python exception, built once the controller `slf` is no longer borrowed.
    pub(crate) fn into_pyerr<T: HasOrder>(self, py: Python<'_>, slf: &Bound<'_, T>) -> PyErr {
        match self {
            Self::Arg(e) => {
                let n = slf.try_borrow().map_or(0, |me| me.order_n());
                e.into_pyerr(py, &[n])
            }
            Self::Length { expected, got } => ArgError::Shape {
                argument: "x",
                shape: vec![got],
            }
            .into_pyerr(py, &[expected]),
            Self::Step(e) => errors::from_step_error(py, &e),
            Self::Py(e) => e,
        }
    }
}

/// A Python class that knows the order of its controller (for shape messages).
pub(crate) trait HasOrder: pyo3::PyClass {
    /// The order `n`.
    fn order_n(&self) -> usize;
}

impl HasOrder for crate::controller::PyController {
    fn order_n(&self) -> usize {
        self.n()
    }
}

/// Runs one throwaway sample of the law (the pure `update`, at `x = 0`, which changes
/// nothing), so that the first real `step` of a process does not pay for faulting in the
/// law's code pages and resolving its math functions (about 11 us once per process and
/// order otherwise).
pub(crate) fn warm_up<const N: usize, const L: usize, const D: usize>(c: &Controller<N, L, D>) {
    let inputs = fxtc_core::Inputs {
        x: [0.0; N],
        xd: 0.0,
        xd_dot: 0.0,
        xd_ddot: 0.0,
    };
    let _ = c.update(c.state(), &inputs, 1e-3);
}

/// The step arguments as read from Python: `x` in a buffer, then `xd, xd_dot, xd_ddot, dt`.
pub(crate) struct StepArgs {
    /// `x[..len]` (entries beyond `MAX_ORDER` are not read).
    pub x: [f64; MAX_ORDER],
    /// The length of `x` as given.
    pub len: usize,
    /// `xd, xd_dot, xd_ddot`.
    pub refs: [f64; 3],
    /// `dt`.
    pub dt: f64,
}

/// Reads the step arguments `[x, xd, xd_dot, xd_ddot, dt]` into `out` (one copy of `x`, from
/// Python into a buffer; one instance for every order).
#[inline(always)]
pub(crate) fn read_args(args: [&Bound<'_, PyAny>; 5], out: &mut StepArgs) -> Result<(), ArgError> {
    let [x, xd, xd_dot, xd_ddot, dt] = args;
    out.len = vector(x, "x", &mut out.x)?;
    out.refs = [
        scalar(xd, "xd")?,
        scalar(xd_dot, "xd_dot")?,
        scalar(xd_ddot, "xd_ddot")?,
    ];
    out.dt = scalar(dt, "dt")?;
    Ok(())
}

impl StepArgs {
    /// Zeros.
    pub(crate) const fn new() -> Self {
        Self {
            x: [0.0; MAX_ORDER],
            len: 0,
            refs: [0.0; 3],
            dt: 0.0,
        }
    }
}

/// One step of `c` on arguments read by [`read_args`]; returns `u`. The core checks the
/// length of `x` (the binding only when it exceeds every order) and reads it in place.
#[inline(always)]
pub(crate) fn step<const N: usize, const L: usize, const D: usize>(
    c: &mut Controller<N, L, D>,
    args: &StepArgs,
) -> Result<f64, Failure> {
    let Some(x) = args.x.get(..args.len) else {
        return Err(Failure::Length {
            expected: c.order(),
            got: args.len,
        });
    };
    let [xd, xd_dot, xd_ddot] = args.refs;
    c.step(x, xd, xd_dot, xd_ddot, args.dt)
        .map(|out| out.u)
        .map_err(Failure::Step)
}

/// The number of per-step terms exposed by `terms()` and stored by pickling.
pub(crate) const TERM_COUNT: usize = StageTerms::COUNT;

/// Names of the per-step terms, in the order of [`StageTerms::to_array`].
pub(crate) const TERM_NAMES: [&str; TERM_COUNT] = StageTerms::NAMES;

/// The dict of a `terms` property: `term(index)` for every term, keyed by its name in the
/// order of [`TERM_NAMES`], then the float `u`.
pub(crate) fn terms_dict<'py, T: IntoPyObject<'py>>(
    py: Python<'py>,
    mut term: impl FnMut(usize) -> T,
    u: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (index, name) in TERM_NAMES.iter().enumerate() {
        dict.set_item(*name, term(index))?;
    }
    dict.set_item("u", u)?;
    Ok(dict)
}

/// A last output kept by the binding (after unpickling), sized for the largest order.
pub(crate) type Restored = StepOutput<{ fxtc_core::MAX_ORDER }>;

/// The output of the last successful step: the core's, else the restored one.
pub(crate) fn last<'a, const N: usize, const L: usize, const D: usize>(
    c: &'a Controller<N, L, D>,
    restored: Option<&'a Restored>,
) -> Option<(f64, &'a [StageTerms])> {
    c.last_output()
        .map(|o| (o.u, o.stages()))
        .or_else(|| restored.map(|o| (o.u, o.stages())))
}
