//! `_Recorder`: one controller that writes every recorded signal of a sample into
//! preallocated [`Rows`] (internal). `fxtc.simulate` either steps it once per sample on a
//! plant written in Python, or lets it advance on a compiled plant (`compiled::PlantRun`).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::compiled::PlantRun;
use crate::config::parse;
use crate::dispatch::{with_controller, Inner};
use crate::errors::{from_config_error, from_step_error, input_error};

/// The recorded signals of one closed-loop run, one row per sample, in storage reserved
/// once for `capacity` rows (a row is pushed without allocating), and the inputs of the last
/// recorded step (to leave the Python controller in the run's final state).
#[derive(Debug)]
pub(crate) struct Rows {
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
    /// State before the last recorded step, and that step's inputs.
    prev_state: Vec<f64>,
    last_x: Vec<f64>,
    last_refs: [f64; 3],
}

/// The signals of one sample (widths `nx`, `n`, `n - 1` and `2 n` for `before`).
pub(crate) struct Row<'a> {
    /// Physical state.
    pub(crate) x: &'a [f64],
    /// State in controller coordinates.
    pub(crate) xc: &'a [f64],
    /// `(xd, xd_dot, xd_ddot)`.
    pub(crate) refs: [f64; 3],
    /// Controller output.
    pub(crate) u: f64,
    /// Physical input.
    pub(crate) v: f64,
    /// Error surfaces.
    pub(crate) z: &'a [f64],
    /// Virtual controls.
    pub(crate) varrho: &'a [f64],
    /// Adaptive estimates after the step.
    pub(crate) theta: &'a [f64],
    /// Filter states after the step.
    pub(crate) s: &'a [f64],
    /// The controller's state vector before the step.
    pub(crate) before: &'a [f64],
}

impl Rows {
    /// Empty rows for `capacity` samples of an order-`n` controller (start state `state`)
    /// on a plant of dimension `nx`.
    pub(crate) fn new(
        py: Python<'_>,
        capacity: usize,
        n: usize,
        nx: usize,
        state: &[f64],
    ) -> PyResult<Self> {
        let rows = |w: usize| -> PyResult<Vec<f64>> {
            let len = capacity
                .checked_mul(w)
                .ok_or_else(|| input_error(py, "capacity: too large", "capacity"))?;
            let mut v = Vec::new();
            v.try_reserve_exact(len)
                .map_err(|_| pyo3::exceptions::PyMemoryError::new_err("result arrays"))?;
            Ok(v)
        };
        let mut prev_state = Vec::with_capacity(2 * n);
        prev_state.extend_from_slice(state);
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
            s: rows(n.saturating_sub(1))?,
            prev_state,
            last_x: vec![0.0; n],
            last_refs: [0.0; 3],
        })
    }

    /// Appends `row`; `false` (and nothing appended) if the rows are full or a signal has
    /// the wrong width.
    #[inline]
    pub(crate) fn push(&mut self, row: &Row<'_>) -> bool {
        let n = self.n;
        if self.rows >= self.capacity
            || row.x.len() != self.nx
            || row.xc.len() != n
            || row.z.len() != n
            || row.varrho.len() != n
            || row.theta.len() != n
            || row.s.len() != n.saturating_sub(1)
            || row.before.len() != 2 * n
        {
            return false;
        }
        self.x.extend_from_slice(row.x);
        self.xc.extend_from_slice(row.xc);
        self.xd.extend_from_slice(&row.refs);
        self.u.push(row.u);
        self.v.push(row.v);
        self.z.extend_from_slice(row.z);
        self.varrho.extend_from_slice(row.varrho);
        self.theta.extend_from_slice(row.theta);
        self.s.extend_from_slice(row.s);
        self.prev_state.clear();
        self.prev_state.extend_from_slice(row.before);
        self.last_x.clear();
        self.last_x.extend_from_slice(row.xc);
        self.last_refs = row.refs;
        self.rows += 1;
        true
    }

    /// Number of rows recorded.
    pub(crate) const fn len(&self) -> usize {
        self.rows
    }

    /// Whether every reserved row is recorded.
    pub(crate) const fn is_full(&self) -> bool {
        self.rows >= self.capacity
    }

    /// `(state_before, x_ctrl, (xd, xd_dot, xd_ddot))` of the last recorded step, `None`
    /// before any.
    pub(crate) fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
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

    /// Hands over the rows as arrays (the rows are empty afterwards).
    pub(crate) fn take<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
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
        put(
            "s",
            std::mem::take(&mut self.s),
            Some(self.n.saturating_sub(1)),
        )?;
        self.rows = 0;
        Ok(d)
    }
}

#[doc = stub_doc!("_Recorder")]
#[pyclass(name = "_Recorder", module = "fxtc._fxtc")]
pub(crate) struct PyRecorder {
    ctrl: Inner,
    n: usize,
    nx: usize,
    rows: Rows,
    scratch: Vec<f64>,
    /// The compiled plant it advances on, if it has one (else Python steps it).
    plant: Option<Box<PlantRun>>,
}

impl PyRecorder {
    /// The controller of `cfg` in `state`, with `capacity` empty rows for a plant of
    /// dimension `nx`.
    fn build(
        py: Python<'_>,
        cfg: &Bound<'_, PyAny>,
        state: &PyReadonlyArray1<'_, f64>,
        capacity: usize,
        nx: usize,
        plant: Option<Box<PlantRun>>,
    ) -> PyResult<Self> {
        let parsed = parse(cfg)?;
        let n = parsed.order;
        let mut one = Inner::new(&parsed).map_err(|e| from_config_error(py, &e))?;
        let st = state.as_slice()?;
        with_controller!(&mut one, c => c.import_state(st))
            .map_err(|e| crate::errors::from_state_error(py, &e))?;
        Ok(Self {
            n,
            nx,
            rows: Rows::new(py, capacity, n, nx, st)?,
            scratch: vec![0.0; nx],
            ctrl: one,
            plant,
        })
    }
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
        Self::build(py, cfg, &state, capacity, nx, None)
    }

    #[doc = stub_doc!("_Recorder.compiled")]
    #[staticmethod]
    #[allow(clippy::too_many_arguments)] // the Python signature
    fn compiled(
        py: Python<'_>,
        cfg: &Bound<'_, PyAny>,
        state: PyReadonlyArray1<'_, f64>,
        plant: &Bound<'_, PyAny>,
        fault: &Bound<'_, PyAny>,
        reference: (f64, f64, f64, f64),
        x0: Vec<f64>,
        steps: u64,
        dt: f64,
        substeps: usize,
    ) -> PyResult<Self> {
        let (run, nx) = PlantRun::new(py, plant, fault, reference, &x0, steps, dt, substeps)?;
        let capacity = steps
            .checked_add(1)
            .and_then(|c| usize::try_from(c).ok())
            .ok_or_else(|| input_error(py, &format!("steps = {steps}: too many"), "steps"))?;
        Self::build(py, cfg, &state, capacity, nx, Some(Box::new(run)))
    }

    #[doc = stub_doc!("_Recorder.step")]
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
        if self.plant.is_some() {
            return Err(input_error(
                py,
                "step: this recorder advances on its plant",
                "step",
            ));
        }
        if self.rows.is_full() {
            return Err(input_error(py, "recorder is full", "capacity"));
        }
        const M: usize = fxtc_core::MAX_ORDER;
        let n = self.n;
        let mut xc = [0.0_f64; M];
        let xc = xc.get_mut(..n).unwrap_or(&mut []);
        read_row(x_ctrl, xc, "x_ctrl")?;
        let mut r = [0.0_f64; 3];
        read_row(refs, &mut r, "reference")?;
        let [xd, xd_dot, xd_ddot] = r;
        let mut before = [0.0_f64; 2 * M];
        let before = before.get_mut(..2 * n).unwrap_or(&mut []);
        let (mut z, mut varrho, mut theta, mut s) = ([0.0; M], [0.0; M], [0.0; M], [0.0; M]);
        let out = with_controller!(&mut self.ctrl, c => {
            let _ = c.export_state(before);
            match c.step(xc, xd, xd_dot, xd_ddot, dt) {
                Ok(out) => {
                    for ((t, zi), vi) in out.terms.iter().zip(z.iter_mut()).zip(varrho.iter_mut()) {
                        *zi = t.z;
                        *vi = t.varrho;
                    }
                    let u = out.u;
                    let st = c.state();
                    for (d, v) in theta.iter_mut().zip(st.theta_hat.iter()) {
                        *d = *v;
                    }
                    for (d, v) in s.iter_mut().zip(st.s.iter()) {
                        *d = *v;
                    }
                    Ok(u)
                }
                Err(e) => Err(e),
            }
        });
        let u = out.map_err(|e| from_step_error(py, &e))?;
        // On a failure of `actuate` or of `x` the controller has stepped, nothing is
        // recorded (the caller records the failure and stops).
        let v = match actuate {
            Some(f) => f.call1((u,))?.extract::<f64>()?,
            None => u,
        };
        let scratch = self.scratch.get_mut(..self.nx).unwrap_or(&mut []);
        read_row(x, scratch, "x")?;
        fn w(a: &[f64; M], len: usize) -> &[f64] {
            a.get(..len).unwrap_or(&[])
        }
        let row = Row {
            x: scratch,
            xc,
            refs: r,
            u,
            v,
            z: w(&z, n),
            varrho: w(&varrho, n),
            theta: w(&theta, n),
            s: w(&s, n.saturating_sub(1)),
            before,
        };
        if !self.rows.push(&row) {
            return Err(input_error(py, "recorder is full", "capacity"));
        }
        Ok(v)
    }

    #[doc = stub_doc!("_Recorder.advance")]
    #[pyo3(signature = (k1, tick=None))]
    fn advance(
        &mut self,
        py: Python<'_>,
        k1: u64,
        tick: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let Self {
            ctrl, rows, plant, ..
        } = self;
        match plant {
            Some(run) => run.advance(py, ctrl, rows, k1, tick),
            None => Err(input_error(
                py,
                "advance: this recorder has no plant",
                "plant",
            )),
        }
    }

    #[doc = stub_doc!("_Recorder.rows")]
    #[getter]
    fn rows(&self) -> usize {
        self.rows.len()
    }

    #[doc = stub_doc!("_Recorder.stopped")]
    fn stopped<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        match &self.plant {
            Some(run) => run.stopped(py),
            None => Ok(None),
        }
    }

    #[doc = stub_doc!("_Recorder.last_step")]
    fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        self.rows.last_step(py)
    }

    #[doc = stub_doc!("_Recorder.take")]
    fn take<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.rows.take(py)
    }
}
