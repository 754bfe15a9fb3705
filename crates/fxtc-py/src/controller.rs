//! The Python class `fxtc.Controller` (see `docs/law.md` §15.3): construction, `step`, the
//! read-only views of the last output, and the entry points of the other roles (batch replay
//! in [`crate::batch`], state and pickling in [`crate::persist`], step records in
//! [`crate::record`]). Docstrings come from the stub (`python/fxtc/_fxtc.pyi`).
//!
//! Hot path (`step`): the controller is borrowed mutably, the arguments are read straight into
//! the core's `Inputs` (one copy, one length check, see [`crate::dispatch::step`]), the core
//! step runs, and the borrow is released before any exception object is built. No Python
//! object is created on success except the returned `float`, and the GIL is held throughout
//! (releasing and re-acquiring it would cost more than the step).
//!
//! Concurrency: the class is `Send + Sync` and the module declares `gil_used = false`. Each
//! controller is guarded by PyO3's borrow flag: a second thread that calls a method while
//! another call holds the controller gets a `RuntimeError("Already borrowed")` and the
//! controller is left intact. With the GIL this can only happen while `step_batch` (which
//! releases the GIL during the computation) runs; on a free-threaded build, any overlapping
//! calls on one controller.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};

use crate::config::{self, Parsed};
use crate::dispatch::{self, with_controller, Inner, Restored};
use crate::record::PyStepRecord;
use crate::{batch, errors, persist};

#[doc = stub_doc!("Controller")]
#[pyclass(module = "fxtc._fxtc", name = "Controller")]
#[derive(Clone)]
pub struct PyController {
    /// The core controller, sized for its order.
    pub(crate) inner: Inner,
    /// A last output restored by unpickling; shown until the next step, reset or
    /// `set_state` (the core keeps the output of its own steps).
    pub(crate) restored: Option<Restored>,
}

impl PyController {
    /// Builds a controller from a configuration mapping; warns about `alpha < 0.6` if `warn`.
    pub(crate) fn from_mapping(cfg: &Bound<'_, PyAny>, warn: bool) -> PyResult<Self> {
        let py = cfg.py();
        let parsed: Parsed = config::parse(cfg)?;
        let inner = Inner::new(&parsed).map_err(|e| errors::from_config_error(py, &e))?;
        with_controller!(&inner, c => dispatch::warm_up(&**c));
        let (below, alpha) =
            with_controller!(&inner, c => (c.config().alpha_below_remark_4(), c.config().alpha));
        if warn && below {
            errors::warn(
                py,
                &format!(
                    "alpha = {alpha:?}: below 0.6, outside the range (0.6, 1) of the paper's Remark 4"
                ),
            )?;
        }
        Ok(Self {
            inner,
            restored: None,
        })
    }

    /// The order `n`.
    pub(crate) fn n(&self) -> usize {
        self.inner.order()
    }

    /// One per-stage term of the last output as an `(n,)` array (zeros before any step).
    fn term_array<'py>(&self, py: Python<'py>, index: usize) -> Bound<'py, PyArray1<f64>> {
        let restored = self.restored.as_ref();
        with_controller!(&self.inner, c => match dispatch::last(&**c, restored) {
            Some((_, stages)) => PyArray1::from_iter(
                py,
                stages
                    .iter()
                    .map(|t| t.to_array().get(index).copied().unwrap_or(f64::NAN)),
            ),
            None => PyArray1::zeros(py, c.order(), false),
        })
    }

    /// The control `u` of the last output (0 before any step).
    pub(crate) fn last_u(&self) -> f64 {
        let restored = self.restored.as_ref();
        with_controller!(&self.inner, c => dispatch::last(&**c, restored).map_or(0.0, |(u, _)| u))
    }
}

#[pymethods]
impl PyController {
    #[doc = stub_doc!("Controller.__new__")]
    #[new]
    fn py_new(cfg: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_mapping(cfg, true)
    }

    #[doc = stub_doc!("Controller.from_config")]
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
        persist::restore(cfg, state, last)
    }

    #[doc = stub_doc!("Controller.step")]
    #[pyo3(signature = (x, xd, xd_dot, xd_ddot, dt, out = None))]
    #[allow(clippy::too_many_arguments)] // the Python signature
    fn step(
        slf: &Bound<'_, Self>,
        x: &Bound<'_, PyAny>,
        xd: &Bound<'_, PyAny>,
        xd_dot: &Bound<'_, PyAny>,
        xd_ddot: &Bound<'_, PyAny>,
        dt: &Bound<'_, PyAny>,
        out: Option<&Bound<'_, PyStepRecord>>,
    ) -> PyResult<f64> {
        let py = slf.py();
        let mut args = dispatch::StepArgs::new();
        if let Err(e) = dispatch::read_args([x, xd, xd_dot, xd_ddot, dt], &mut args) {
            return Err(dispatch::Failure::Arg(e).into_pyerr(py, slf));
        }
        let result = {
            let mut me = slf.try_borrow_mut()?;
            match out {
                None => with_controller!(&mut me.inner, c => dispatch::step(&mut **c, &args)),
                Some(rec) => match rec.try_borrow_mut() {
                    Err(e) => Err(dispatch::Failure::Py(e.into())),
                    Ok(mut rec) => rec.check_order(py, me.n()).and_then(|()| {
                        with_controller!(&mut me.inner, c => dispatch::step(&mut **c, &args)
                            .and_then(|u| rec.fill(py, &**c, u).map(|()| u)
                                .map_err(dispatch::Failure::Py)))
                    }),
                },
            }
        };
        result.map_err(|f| f.into_pyerr(py, slf))
    }

    #[doc = stub_doc!("Controller.update")]
    #[allow(clippy::too_many_arguments)] // the Python signature: a state and step()'s five
    fn update<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        xd_dot: &Bound<'py, PyAny>,
        xd_ddot: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>)> {
        persist::update(self, py, state, [x, xd, xd_dot, xd_ddot, dt])
    }

    #[doc = stub_doc!("Controller.step_batch")]
    fn step_batch<'py>(
        slf: &Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        xd_dot: &Bound<'py, PyAny>,
        xd_ddot: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        batch::step_batch(slf, [x, xd, xd_dot, xd_ddot, dt])
    }

    #[doc = stub_doc!("Controller.z")]
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term_array(py, 0)
    }

    #[doc = stub_doc!("Controller.varrho")]
    #[getter]
    fn varrho<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term_array(py, 1)
    }

    #[doc = stub_doc!("Controller.theta_hat")]
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        with_controller!(&self.inner, c => PyArray1::from_slice(
            py,
            c.state().theta_hat.get(..c.order()).unwrap_or(&[]),
        ))
    }

    #[doc = stub_doc!("Controller.filter_state")]
    #[getter]
    fn filter_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        with_controller!(&self.inner, c => PyArray1::from_slice(
            py,
            c.state().s.get(..c.order().saturating_sub(1)).unwrap_or(&[]),
        ))
    }

    #[doc = stub_doc!("Controller.order")]
    #[getter]
    fn order(&self) -> usize {
        self.n()
    }

    #[doc = stub_doc!("Controller.mode")]
    #[getter]
    fn mode(&self) -> &'static str {
        with_controller!(&self.inner, c => c.config().mode.name())
    }

    #[doc = stub_doc!("Controller.initialized")]
    #[getter]
    fn initialized(&self) -> bool {
        with_controller!(&self.inner, c => c.state().initialized)
    }

    #[doc = stub_doc!("Controller.nodes")]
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

    #[doc = stub_doc!("Controller.terms")]
    #[getter]
    fn terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        dispatch::terms_dict(py, |index| self.term_array(py, index), self.last_u())
    }

    #[doc = stub_doc!("Controller.reset")]
    fn reset(&mut self) {
        with_controller!(&mut self.inner, c => c.reset());
        self.restored = None;
    }

    #[doc = stub_doc!("Controller.to_config")]
    fn to_config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_controller!(&self.inner, c => config::to_dict(py, c.config()))
    }

    #[doc = stub_doc!("Controller.get_state")]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, persist::state_vec(self))
    }

    #[doc = stub_doc!("Controller.set_state")]
    fn set_state(slf: &Bound<'_, Self>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        persist::set_state(slf, state)
    }

    #[doc = stub_doc!("Controller.fixed_time_bound")]
    #[pyo3(
        signature = (nbar, theta = None, varsigma = None, vbar = None, *, eps = None, theta_ideal = None),
        text_signature = "($self, nbar, theta=0.5, varsigma=None, vbar=1.0, *, eps=0.0, theta_ideal=0.0)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn fixed_time_bound<'py>(
        &self,
        py: Python<'py>,
        nbar: &Bound<'py, PyAny>,
        theta: Option<&Bound<'py, PyAny>>,
        varsigma: Option<&Bound<'py, PyAny>>,
        vbar: Option<&Bound<'py, PyAny>>,
        eps: Option<&Bound<'py, PyAny>>,
        theta_ideal: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let optional = [theta, varsigma, vbar, eps, theta_ideal];
        let args = batch::BoundArgs::read(py, self.n(), nbar, optional)?;
        batch::fixed_time_bound(self, py, &args)
    }

    #[doc = stub_doc!("Controller.__copy__")]
    fn __copy__(&self) -> Self {
        self.clone()
    }

    #[doc = stub_doc!("Controller.__deepcopy__")]
    fn __deepcopy__(&self, memo: &Bound<'_, PyAny>) -> Self {
        let _ = memo;
        self.clone()
    }

    #[doc = stub_doc!("Controller.__reduce__")]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        persist::reduce(slf)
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
