//! `fxtc.StepRecord`: a preallocated record of one step, filled in place by
//! `Controller.step(..., out=record)`.
//!
//! The record owns one `(20, n)` float64 array: rows 0 to 17 are the per-stage terms in the
//! order of [`TERM_NAMES`](crate::dispatch::TERM_NAMES), row 18 the estimates `theta_hat`
//! after the step, and row 19 the filter states `s_2 .. s_n` after the step (its last entry
//! unused). Each attribute is a view of one row, created once, so `record.z is record.z` and filling the record allocates
//! nothing: `20 n` stores into a staging buffer on the stack, one copy into the array through
//! a buffer view held for the record's lifetime, and the float `u`.

use fxtc_core::{Controller, MAX_ORDER};
use numpy::{PyArray1, PyArray2};
use pyo3::buffer::PyBuffer;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::controller::PyController;
use crate::dispatch::{self, TERM_COUNT};
use crate::errors;

/// Rows of the record's array: the terms, then `theta_hat` and `filter_state` after the step.
const ROWS: usize = TERM_COUNT + 2;

#[doc = stub_doc!("StepRecord")]
#[pyclass(module = "fxtc._fxtc", name = "StepRecord")]
pub struct PyStepRecord {
    /// The order `n`.
    order: usize,
    /// The control `u` of the recorded step.
    u: f64,
    /// Whether a step has been recorded.
    filled: bool,
    /// The `(ROWS, n)` array.
    block: Py<PyArray2<f64>>,
    /// A buffer view of `block`, held for the record's lifetime: each fill is one copy into
    /// it, without the per-call borrow bookkeeping of a NumPy array.
    buffer: PyBuffer<f64>,
    /// One view per row (the filter-state row cut to `n - 1`).
    views: Vec<Py<PyArray1<f64>>>,
}

impl PyStepRecord {
    /// An `InputError` unless the record was made for an order-`n` controller.
    pub(crate) fn check_order(&self, py: Python<'_>, n: usize) -> Result<(), dispatch::Failure> {
        if self.order == n {
            Ok(())
        } else {
            Err(dispatch::Failure::Py(errors::input_error(
                py,
                &format!(
                    "out: a StepRecord of order {} cannot record a controller of order {n}",
                    self.order
                ),
                "out",
            )))
        }
    }

    /// Copies the last output and the state of `c` (which has just stepped) into the record.
    pub(crate) fn fill<const N: usize, const L: usize, const D: usize>(
        &mut self,
        py: Python<'_>,
        c: &Controller<N, L, D>,
        u: f64,
    ) -> PyResult<()> {
        let Some(out) = c.last_output() else {
            return Ok(());
        };
        let n = self.order;
        let mut stage = [0.0; ROWS * MAX_ORDER];
        let slice = stage.get_mut(..ROWS * n).unwrap_or(&mut []);
        for (i, terms) in out.stages().iter().enumerate() {
            let values = terms.to_array();
            for (k, v) in values.iter().enumerate() {
                if let Some(slot) = slice.get_mut(k * n + i) {
                    *slot = *v;
                }
            }
        }
        let state = c.state();
        let tail = slice.get_mut(TERM_COUNT * n..).unwrap_or(&mut []);
        let (theta, filters) = tail.split_at_mut(n.min(tail.len()));
        for (slot, v) in theta.iter_mut().zip(&state.theta_hat) {
            *slot = *v;
        }
        for (slot, v) in filters
            .iter_mut()
            .zip(state.s.iter().take(n.saturating_sub(1)))
        {
            *slot = *v;
        }
        self.buffer.copy_from_slice(py, slice)?;
        self.u = u;
        self.filled = true;
        Ok(())
    }

    /// The view of row `k`.
    fn view<'py>(&self, py: Python<'py>, k: usize) -> Bound<'py, PyArray1<f64>> {
        match self.views.get(k) {
            Some(v) => v.bind(py).clone(),
            None => PyArray1::zeros(py, 0, false),
        }
    }
}

/// Declares one getter per per-stage term, returning the view of its row.
macro_rules! term_getters {
    ($($name:ident = $row:expr, $doc:literal;)*) => {
        #[pymethods]
        impl PyStepRecord {
            #[doc = stub_doc!("StepRecord.__new__")]
            #[new]
            fn py_new(py: Python<'_>, controller: &Bound<'_, PyController>) -> PyResult<Self> {
                let n = controller.try_borrow()?.n();
                let block = PyArray2::<f64>::zeros(py, [ROWS, n], false);
                let mut views = Vec::with_capacity(ROWS);
                for k in 0..ROWS {
                    let row = block.get_item(k)?;
                    let row = if k == ROWS - 1 {
                        row.get_item(pyo3::types::PySlice::new(py, 0, n.saturating_sub(1).try_into().unwrap_or(0), 1))?
                    } else {
                        row
                    };
                    views.push(row.cast_into::<PyArray1<f64>>().map_err(PyErr::from)?.unbind());
                }
                let buffer = PyBuffer::<f64>::get(block.as_any())?;
                Ok(Self {
                    order: n,
                    u: 0.0,
                    filled: false,
                    buffer,
                    block: block.unbind(),
                    views,
                })
            }

            #[doc = stub_doc!("StepRecord.u")]
            #[getter]
            fn u(&self) -> f64 {
                self.u
            }

            #[doc = stub_doc!("StepRecord.order")]
            #[getter]
            fn order(&self) -> usize {
                self.order
            }

            #[doc = stub_doc!("StepRecord.filled")]
            #[getter]
            fn filled(&self) -> bool {
                self.filled
            }

            #[doc = stub_doc!("StepRecord.array")]
            #[getter]
            fn array<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
                self.block.bind(py).clone()
            }

            #[doc = stub_doc!("StepRecord.terms")]
            #[getter]
            fn terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                dispatch::terms_dict(py, |k| self.view(py, k), self.u)
            }

            #[doc = stub_doc!("StepRecord.theta_hat")]
            #[getter]
            fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                self.view(py, TERM_COUNT)
            }

            #[doc = stub_doc!("StepRecord.filter_state")]
            #[getter]
            fn filter_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                self.view(py, TERM_COUNT + 1)
            }

            $(
                #[doc = stub_doc!($doc)]
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                    self.view(py, $row)
                }
            )*

            /// `StepRecord(order=2, filled=True, u=...)`.
            fn __repr__(&self) -> String {
                format!(
                    "StepRecord(order={}, filled={}, u={:?})",
                    self.order,
                    if self.filled { "True" } else { "False" },
                    self.u
                )
            }
        }
    };
}

term_getters! {
    z = 0, "StepRecord.z";
    varrho = 1, "StepRecord.varrho";
    xi = 2, "StepRecord.xi";
    d = 3, "StepRecord.d";
    p = 4, "StepRecord.p";
    w = 5, "StepRecord.w";
    s = 6, "StepRecord.s";
    s_dot = 7, "StepRecord.s_dot";
    ydot = 8, "StepRecord.ydot";
    barrier_margin = 9, "StepRecord.barrier_margin";
    theta_hat_used = 10, "StepRecord.theta_hat_used";
    theta_hat_dot = 11, "StepRecord.theta_hat_dot";
    fixed_time_alpha = 12, "StepRecord.fixed_time_alpha";
    fixed_time_beta = 13, "StepRecord.fixed_time_beta";
    coupling = 14, "StepRecord.coupling";
    nn = 15, "StepRecord.nn";
    robust = 16, "StepRecord.robust";
    compensation = 17, "StepRecord.compensation";
}
