//! The compiled closed loop: sampled data, zero-order hold, RK4 with substeps, exactly as
//! the Python loop of `fxtc.simulate`. One stepping routine ([`Sim::run`]) serves both users,
//! through a [`Sink`] that steps the controller and keeps what the user needs of a sample:
//!
//! * `_CompiledRuns`: many runs of a controller bank (`fxtc.simulate_many`), keeping the
//!   per-run figures and every `every`-th sample of `x`, `v`, `z`. The runs go four at a time
//!   ([`run4`]): their controllers step together (`Run::step_group`) and their plants
//!   advance together ([`Sim::advance_lanes`]), so the four runs' dependency chains overlap;
//!   each run's operations are those of one run alone (the same bits);
//! * [`PlantRun`]: the compiled plant of a `_Recorder`, one run of one controller
//!   (`fxtc.simulate`) keeping every signal of every sample in [`Rows`].

use fxtc_core::bank::{Lane, Run};
use fxtc_core::{Controller, StepError, MAX_ORDER};
use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rayon::prelude::*;

use crate::bank::{with_runs, PyBank, Runs, CHUNK};
use crate::cpu::wide;
use crate::dispatch::{with_controller, Inner};
use crate::errors::{from_step_error, input_error};
use crate::plant::{axpy, fault_tree, Fault, Held, Plant, SineRef};
use crate::recorder::{Row, Rows};

/// The plant side of a compiled closed loop: plant, fault, reference and sampling.
#[derive(Clone, Debug)]
struct Sim {
    plant: Plant,
    fault: Fault,
    reference: SineRef,
    dt: f64,
    substeps: usize,
    steps: u64,
    /// Measurement offsets: `3` values per sample `0 ..= steps` of every run, added to the
    /// physical state before `measure` (empty: none).
    noise: Vec<f64>,
}

/// The controller side of a compiled closed loop, and what it keeps of each sample.
trait Sink {
    /// Steps the controller on sample `k` at time `t` (measured state `xc`, of which the
    /// controller reads its order's leading entries); returns `u`, or `None` if the run is
    /// stopped or stops at this sample.
    fn control(&mut self, k: u64, t: f64, xc: &[f64], refs: [f64; 3], dt: f64) -> Option<f64>;

    /// Keeps sample `k` after a successful step: physical state `x`, measured state `xc`,
    /// reference, control `u` and physical input `v`.
    fn keep(&mut self, k: u64, x: &[f64], xc: &[f64], refs: [f64; 3], u: f64, v: f64);
}

/// The plant of one run of a compiled plant, besides its controller (one lane of
/// `_CompiledRuns`).
#[derive(Clone, Copy, Debug)]
struct PlantLane {
    x: [f64; 3],
    figures: Figures,
    /// Sample whose integration failed (a math domain error in the plant).
    failed_at: Option<u64>,
}

/// Per-run figures of `_CompiledRuns`: the range of `v`, the peaks of `|x|`, and the total
/// variation and sum of squares of `v` over the samples `k >= from`.
#[derive(Clone, Copy, Debug)]
struct Figures {
    vmin: f64,
    vmax: f64,
    peak: [f64; 3],
    /// First sample of the effort window.
    from: u64,
    /// `sum |v_k - v_{k-1}|` over consecutive samples of the window.
    tv: f64,
    /// `sum v_k^2` over the window.
    sumsq: f64,
    /// Samples in the window.
    count: u64,
    /// `v` of the previous sample of the window.
    last: f64,
}

impl Sim {
    /// The measured state of run `i` at sample `k`: `measure(x + offset)` with the run's
    /// measurement offset of that sample, if any (as `x + sigma * noise` in Python).
    #[inline]
    fn measured(&self, x: [f64; 3], i: usize, k: u64) -> [f64; 3] {
        let per_run = self.steps.saturating_add(1);
        let at = u64::try_from(i)
            .ok()
            .and_then(|i| i.checked_mul(per_run)?.checked_add(k)?.checked_mul(3))
            .and_then(|a| usize::try_from(a).ok());
        match at.and_then(|a| self.noise.get(a..a.checked_add(3)?)) {
            Some(&[a, b, c]) => self.plant.measure([x[0] + a, x[1] + b, x[2] + c]),
            _ => self.plant.measure(x),
        }
    }

    /// One sampling period of RK4 (as `fxtc.simulation` computes it).
    #[inline]
    fn advance(&self, t: f64, x: [f64; 3], v: f64, i: usize) -> Result<[f64; 3], ()> {
        let [next] = self.advance_lanes(t, [Some(x)], [v], i);
        next.ok_or(())
    }

    /// [`Sim::advance`] of `W` runs (global indices `i0 ..`) in lockstep, each RK4 stage for
    /// every lane before the next stage, so that the lanes' chains overlap; the operations of
    /// each lane are those of one run (the same bits). A lane given `None` is skipped; a lane
    /// whose plant fails comes back `None`.
    #[inline(always)]
    fn advance_lanes<const W: usize>(
        &self,
        t: f64,
        xs: [Option<[f64; 3]>; W],
        vs: [f64; W],
        i0: usize,
    ) -> [Option<[f64; 3]>; W] {
        let h = self.dt / self.substeps as f64;
        let h2 = 0.5 * h;
        let h6 = h / 6.0;
        let (p, f) = (&self.plant, &self.fault);
        let held = vs.map(Held::new);
        let mut ok = xs.map(|x| x.is_some());
        let mut x = xs.map(|x| x.unwrap_or_default());
        // The derivatives of every lane still going, at time `ts` and at `x`, or at `x + s k`
        // for `step = Some((s, k))`.
        type Lanes<const W: usize> = [[f64; 3]; W];
        let rhs = |ts: f64, x: &Lanes<W>, step: Option<(f64, &Lanes<W>)>, ok: &mut [bool; W]| {
            let mut out = [[0.0; 3]; W];
            let lanes = out
                .iter_mut()
                .zip(x.iter())
                .zip(held.iter().zip(ok.iter_mut()));
            for (q, ((o, xq), (hq, okq))) in lanes.enumerate() {
                if *okq {
                    let y = match step {
                        None => *xq,
                        Some((s, k)) => axpy(*xq, s, k.get(q).copied().unwrap_or_default()),
                    };
                    match p.rhs(f, ts, y, hq, i0 + q) {
                        Ok(d) => *o = d,
                        Err(()) => *okq = false,
                    }
                }
            }
            out
        };
        for m in 0..self.substeps {
            let ts = t + m as f64 * h;
            let k1 = rhs(ts, &x, None, &mut ok);
            let k2 = rhs(ts + h2, &x, Some((h2, &k1)), &mut ok);
            let k3 = rhs(ts + h2, &x, Some((h2, &k2)), &mut ok);
            let k4 = rhs(ts + h, &x, Some((h, &k3)), &mut ok);
            for ((xq, (k1, k2)), (k3, k4)) in
                x.iter_mut().zip(k1.iter().zip(&k2)).zip(k3.iter().zip(&k4))
            {
                let ([a, b, c], [p1, q1, r1], [p2, q2, r2]) = (*xq, *k1, *k2);
                let ([p3, q3, r3], [p4, q4, r4]) = (*k3, *k4);
                *xq = [
                    a + h6 * (p1 + 2.0 * (p2 + p3) + p4),
                    b + h6 * (q1 + 2.0 * (q2 + q3) + q4),
                    c + h6 * (r1 + 2.0 * (r2 + r3) + r4),
                ];
            }
        }
        let mut out = [None; W];
        for ((o, xq), okq) in out.iter_mut().zip(x).zip(ok) {
            if okq {
                *o = Some(xq);
            }
        }
        out
    }

    /// Samples `k0 .. k1` of run `i` (global index; the samples past `steps` are ignored)
    /// from the plant state `x`, with `refs` the reference of every sample of the range:
    /// measure, step the controller, hold its input over one period of RK4, as
    /// `fxtc.simulate` does. Returns `Some(k)` if the integration of period `k` failed (a
    /// math domain error of the plant; the run stops there, `x` is that of sample `k`).
    #[inline]
    fn run<S: Sink>(
        &self,
        sink: &mut S,
        x: &mut [f64; 3],
        i: usize,
        k0: u64,
        k1: u64,
        refs: &[[f64; 3]],
    ) -> Option<u64> {
        let nx = self.plant.dim();
        for (k, refs) in (k0..k1.min(self.steps + 1)).zip(refs.iter().copied()) {
            let t = k as f64 * self.dt;
            let xc = self.measured(*x, i, k);
            let u = sink.control(k, t, &xc, refs, self.dt)?;
            let v = self.plant.actuate(u);
            sink.keep(k, x.get(..nx).unwrap_or(x), &xc, refs, u, v);
            if k == self.steps {
                return None;
            }
            match self.advance(t, *x, v, i) {
                Ok(next) => *x = next,
                Err(()) => return Some(k),
            }
        }
        None
    }
}

/// [`Sim::run`] of four bank runs of `sim` (global indices `i0 .. i0 + 3`) in lockstep: their
/// controllers step together through `Run::step_group` (the same bits as one by one).
/// Returns, per run, the period whose integration failed, if one did.
/// The caller runs it through [`wide`] (`#[inline(always)]` puts it into each copy).
#[inline(always)]
fn run4<const N: usize, C: Lane<N>>(
    sim: &Sim,
    mut sinks: [&mut BankSink<'_, N, C>; 4],
    mut xs: [&mut [f64; 3]; 4],
    i0: usize,
    (k0, k1): (u64, u64),
    refs: &[[f64; 3]],
) -> [Option<u64>; 4] {
    let nx = sim.plant.dim();
    let mut failed = [None; 4];
    let mut live = sinks.each_ref().map(|s| s.run.status.is_running());
    for (k, r) in (k0..k1.min(sim.steps + 1)).zip(refs.iter().copied()) {
        if !live.iter().any(|&l| l) {
            break;
        }
        let t = k as f64 * sim.dt;
        let mut q = 0;
        let xc = xs.each_ref().map(|x| {
            let c = sim.measured(**x, i0 + q, k);
            q += 1;
            c
        });
        let [a, b, c, d] = &mut sinks;
        let n = a.run.lane.order();
        let out = Run::step_group(
            a.shared,
            [&mut *a.run, &mut *b.run, &mut *c.run, &mut *d.run],
            k,
            t,
            [a.end, b.end, c.end, d.end],
            xc.each_ref().map(|x| x.get(..n).unwrap_or(x)),
            [r; 4],
            sim.dt,
        );
        let mut go = [None; 4];
        let mut vs = [0.0; 4];
        for (((sink, (x, xcq)), o), ((l, g), vq)) in sinks
            .iter_mut()
            .zip(xs.iter().zip(xc.iter()))
            .zip(out)
            .zip(live.iter_mut().zip(go.iter_mut()).zip(vs.iter_mut()))
        {
            let Some((u, z)) = o else {
                *l = false;
                continue;
            };
            sink.z = z;
            let v = sim.plant.actuate(u);
            sink.keep(k, x.get(..nx).unwrap_or(&**x), xcq, r, u, v);
            if k == sim.steps {
                *l = false;
            } else {
                (*g, *vq) = (Some(**x), v);
            }
        }
        let next = sim.advance_lanes(t, go, vs, i0);
        for (((sink, x), (g, n)), (l, f)) in sinks
            .iter_mut()
            .zip(xs.iter_mut())
            .zip(go.iter().zip(next))
            .zip(live.iter_mut().zip(failed.iter_mut()))
        {
            match (g, n) {
                (Some(_), Some(n)) => **x = n,
                (Some(_), None) => {
                    (*f, *l) = (Some(k), false);
                    sink.run.halt(k + 1);
                }
                _ => {}
            }
        }
    }
    failed
}

/// The sink of one run of `_CompiledRuns`: a bank lane, its figures and its records.
struct BankSink<'a, const N: usize, C: Lane<N>> {
    shared: &'a C::Shared,
    run: &'a mut Run<N, C>,
    figures: &'a mut Figures,
    /// Settling-window end of the run's metrics.
    end: f64,
    /// Error surfaces of the last step.
    z: [f64; N],
    every: u64,
    rec_x: &'a mut [f64],
    rec_v: &'a mut [f64],
    rec_z: &'a mut [f64],
}

impl<const N: usize, C: Lane<N>> Sink for BankSink<'_, N, C> {
    #[inline]
    fn control(&mut self, k: u64, t: f64, xc: &[f64], refs: [f64; 3], dt: f64) -> Option<f64> {
        let n = self.run.lane.order();
        let (u, z) = self.run.step_sample(
            self.shared,
            k,
            t,
            self.end,
            xc.get(..n).unwrap_or(xc),
            refs,
            dt,
        )?;
        self.z = z;
        Some(u)
    }

    #[inline]
    fn keep(&mut self, k: u64, x: &[f64], _xc: &[f64], _refs: [f64; 3], _u: f64, v: f64) {
        let nx = x.len();
        let n = self.run.lane.order();
        let f = &mut *self.figures;
        f.vmin = f.vmin.min(v);
        f.vmax = f.vmax.max(v);
        for (p, xv) in f.peak.iter_mut().zip(x.iter()) {
            *p = p.max(xv.abs());
        }
        if k >= f.from {
            if f.count > 0 {
                f.tv += (v - f.last).abs();
            }
            f.sumsq += v * v;
            f.count += 1;
            f.last = v;
        }
        if self.every > 0 && k % self.every == 0 {
            let j = usize::try_from(k / self.every).unwrap_or(usize::MAX);
            if let Some(dst) = self.rec_x.get_mut(j * nx..(j + 1) * nx) {
                dst.copy_from_slice(x);
            }
            if let Some(dst) = self.rec_v.get_mut(j) {
                *dst = v;
            }
            if let Some(dst) = self.rec_z.get_mut(j * n..(j + 1) * n) {
                dst.copy_from_slice(self.z.get(..n).unwrap_or(&self.z));
            }
        }
    }
}

/// The plant of a description tuple (see `_CompiledRuns`).
fn plant_of(plant: &Bound<'_, PyAny>) -> PyResult<Plant> {
    let kind: String = plant.get_item(0)?.extract()?;
    Ok(if kind == "example_a" {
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
            assumed: if plant.len()? > 9 {
                Some((g(9)?, g(10)?))
            } else {
                None
            },
        }
    })
}

/// The reference of `(amplitude, omega, phase, offset)`.
const fn sine_of((amplitude, omega, phase, offset): (f64, f64, f64, f64)) -> SineRef {
    SineRef {
        amplitude,
        omega,
        phase,
        offset,
    }
}

#[doc = stub_doc!("_CompiledRuns")]
#[pyclass(name = "_CompiledRuns", module = "fxtc._fxtc")]
pub(crate) struct PyCompiled {
    runs: Runs,
    lanes: Vec<PlantLane>,
    sim: Sim,
    rec: Recording,
    pool: Option<rayon::ThreadPool>,
    rec_x: Vec<f64>,
    rec_v: Vec<f64>,
    rec_z: Vec<f64>,
    order: usize,
    /// The next sample to run.
    next: u64,
}

/// What `_CompiledRuns` keeps besides the figures: settling-window ends and the stride of
/// the records.
#[derive(Clone, Debug)]
struct Recording {
    end: Vec<f64>,
    every: u64,
    /// Records per run.
    records: usize,
}

#[pymethods]
impl PyCompiled {
    #[new]
    #[pyo3(signature = (
        bank, plant, fault, reference, x0, steps, dt, substeps, end, every, effort_from = 0,
        noise = None
    ))]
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
        effort_from: u64,
        noise: Option<PyReadonlyArray3<'_, f64>>,
    ) -> PyResult<Self> {
        let m = bank.runs.len();
        let samples = usize::try_from(steps).ok().and_then(|s| s.checked_add(1));
        let noise = match noise {
            None => Vec::new(),
            Some(arr) if samples.is_some_and(|s| arr.shape() == [m, s, 3]) => {
                arr.as_array().iter().copied().collect()
            }
            Some(_) => {
                return Err(input_error(
                    py,
                    "noise: expected shape (M, steps + 1, 3)",
                    "noise",
                ))
            }
        };
        let plant = plant_of(plant)?;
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
            .map(|i| PlantLane {
                x: core::array::from_fn(|d| xs.get((i, d)).copied().unwrap_or(0.0)),
                figures: Figures {
                    vmin: f64::INFINITY,
                    vmax: f64::NEG_INFINITY,
                    peak: [0.0; 3],
                    from: effort_from,
                    tv: 0.0,
                    sumsq: 0.0,
                    count: 0,
                    last: 0.0,
                },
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
        Ok(Self {
            runs: std::mem::replace(&mut bank.runs, Runs::Empty),
            pool: bank.pool.take(),
            lanes,
            sim: Sim {
                plant,
                fault: fault_tree(fault, m)?,
                reference: sine_of(reference),
                dt,
                substeps: substeps.max(1),
                steps,
                noise,
            },
            rec: Recording {
                end: end.as_array().to_vec(),
                every,
                records,
            },
            rec_x,
            rec_v,
            rec_z,
            order,
            next: 0,
        })
    }

    #[doc = stub_doc!("_CompiledRuns.advance")]
    fn advance(&mut self, py: Python<'_>, k1: u64) {
        let k0 = self.next;
        let Self {
            runs,
            lanes,
            sim,
            rec,
            pool,
            rec_x,
            rec_v,
            rec_z,
            order,
            next,
        } = self;
        let (nx, n, k) = (sim.plant.dim(), *order, rec.records);
        let (sim, rec) = (&*sim, &*rec);
        let last = k1.min(sim.steps + 1);
        *next = (*next).max(last);
        py.detach(|| {
            // The reference is the same for every run: evaluated once per sample, in blocks
            // of at most REF_BLOCK samples (the same expression, so the same bits).
            let mut start = k0;
            let mut refs: Vec<[f64; 3]> = Vec::new();
            while start < last {
                let stop = last.min(start.saturating_add(REF_BLOCK));
                refs.clear();
                refs.extend((start..stop).map(|s| sim.reference.eval(s as f64 * sim.dt)));
                sim.advance_all(
                    rec,
                    runs,
                    lanes,
                    pool,
                    (rec_x, rec_v, rec_z),
                    (nx, n, k),
                    (start, stop),
                    &refs,
                );
                start = stop;
            }
        });
    }

    #[doc = stub_doc!("_CompiledRuns.finish")]
    fn finish<'py>(
        &mut self,
        py: Python<'py>,
        mut bank: PyRefMut<'_, PyBank>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let m = self.lanes.len();
        let nx = self.sim.plant.dim();
        let k = self.rec.records;
        let d = PyDict::new(py);
        d.set_item(
            "vmin",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.figures.vmin)),
        )?;
        d.set_item(
            "vmax",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.figures.vmax)),
        )?;
        let peak = PyArray1::from_iter(
            py,
            self.lanes
                .iter()
                .flat_map(|l| l.figures.peak.iter().take(nx).copied()),
        );
        d.set_item("peak", peak.reshape([m, nx])?)?;
        d.set_item(
            "tv",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.figures.tv)),
        )?;
        d.set_item(
            "sumsq",
            PyArray1::from_iter(py, self.lanes.iter().map(|l| l.figures.sumsq)),
        )?;
        d.set_item(
            "effort_samples",
            PyArray1::from_iter(
                py,
                self.lanes
                    .iter()
                    .map(|l| i64::try_from(l.figures.count).unwrap_or(i64::MAX)),
            ),
        )?;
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
        bank.runs = std::mem::replace(&mut self.runs, Runs::Empty);
        Ok(d)
    }
}

/// The record rows of the (at most) four runs of a group: `s` cut into pieces of `w` values
/// (empty pieces past its end, or if `w` is 0).
fn rows4(s: &mut [f64], w: usize) -> [&mut [f64]; 4] {
    if w == 0 {
        return [&mut [], &mut [], &mut [], &mut []];
    }
    let mut it = s.chunks_mut(w);
    [(); 4].map(|()| it.next().unwrap_or_default())
}

/// Samples per block of precomputed reference values.
const REF_BLOCK: u64 = 4096;

impl Sim {
    /// Samples `k0 .. k1` of every run, with the reference values `refs` of those samples.
    #[allow(clippy::too_many_arguments)]
    fn advance_all(
        &self,
        rec: &Recording,
        runs: &mut Runs,
        lanes: &mut [PlantLane],
        pool: &Option<rayon::ThreadPool>,
        (rec_x, rec_v, rec_z): (&mut [f64], &mut [f64], &mut [f64]),
        (nx, n, k): (usize, usize, usize),
        (k0, k1): (u64, u64),
        refs: &[[f64; 3]],
    ) {
        let sim = self;
        {
            with_runs!(runs, g => {
                let shared = &*g.shared;
                let r = &mut g.runs;
                let end = |i: usize| rec.end.get(i).copied().unwrap_or(f64::INFINITY);
                let every = rec.every;
                // Runs `4 b ..` (at most four) with their plant lanes and record rows.
                let group = |b: usize, runs: &mut [_], lanes: &mut [PlantLane], rx: &mut [f64], rv: &mut [f64], rz: &mut [f64]| {
                    let i0 = 4 * b;
                    let ([r0, r1, r2, r3], [l0, l1, l2, l3]) = (&mut *runs, &mut *lanes) else {
                        // The tail of the bank: one run at a time.
                        let rows = runs.iter_mut().zip(lanes.iter_mut());
                        let recs = rows4(rx, k * nx).into_iter().zip(rows4(rv, k)).zip(rows4(rz, k * n));
                        for (q, ((run, lane), ((rec_x, rec_v), rec_z))) in rows.zip(recs).enumerate() {
                            let PlantLane { x, figures, failed_at } = lane;
                            let i = i0 + q;
                            let z = core::array::from_fn(|_| 0.0);
                            let mut sink = BankSink { shared, run, figures, end: end(i), z, every, rec_x, rec_v, rec_z };
                            if let Some(k) = sim.run(&mut sink, x, i, k0, k1, refs) {
                                *failed_at = Some(k);
                                sink.run.halt(k + 1);
                            }
                        }
                        return;
                    };
                    let [rx0, rx1, rx2, rx3] = rows4(rx, k * nx);
                    let [rv0, rv1, rv2, rv3] = rows4(rv, k);
                    let [rz0, rz1, rz2, rz3] = rows4(rz, k * n);
                    let sink = |q: usize, run, figures, rec_x, rec_v, rec_z| BankSink {
                        shared, run, figures, end: end(i0 + q), z: core::array::from_fn(|_| 0.0),
                        every, rec_x, rec_v, rec_z,
                    };
                    let mut s0 = sink(0, r0, &mut l0.figures, rx0, rv0, rz0);
                    let mut s1 = sink(1, r1, &mut l1.figures, rx1, rv1, rz1);
                    let mut s2 = sink(2, r2, &mut l2.figures, rx2, rv2, rz2);
                    let mut s3 = sink(3, r3, &mut l3.figures, rx3, rv3, rz3);
                    let xs = [&mut l0.x, &mut l1.x, &mut l2.x, &mut l3.x];
                    let failed = wide(#[inline(always)] || run4(sim, [&mut s0, &mut s1, &mut s2, &mut s3], xs, i0, (k0, k1), refs));
                    for (lane, f) in [l0, l1, l2, l3].into_iter().zip(failed) {
                        if f.is_some() {
                            lane.failed_at = f;
                        }
                    }
                };
                let (wx, wv, wz) = (4 * k * nx, 4 * k, 4 * k * n.max(1));
                if k == 0 {
                    let body = || {
                        r.par_chunks_mut(4)
                            .zip(lanes.par_chunks_mut(4))
                            .enumerate()
                            .with_min_len(CHUNK / 4)
                            .for_each(|(b, (rs, ls))| group(b, rs, ls, &mut [], &mut [], &mut []));
                    };
                    match pool {
                        Some(p) => p.install(body),
                        None => {
                            for (b, (rs, ls)) in r.chunks_mut(4).zip(lanes.chunks_mut(4)).enumerate() {
                                group(b, rs, ls, &mut [], &mut [], &mut []);
                            }
                        }
                    }
                } else {
                    let body = || {
                        r.par_chunks_mut(4)
                            .zip(lanes.par_chunks_mut(4))
                            .zip(rec_x.par_chunks_mut(wx))
                            .zip(rec_v.par_chunks_mut(wv))
                            .zip(rec_z.par_chunks_mut(wz))
                            .enumerate()
                            .with_min_len(CHUNK / 4)
                            .for_each(|(b, ((((rs, ls), x), v), z))| group(b, rs, ls, x, v, z));
                    };
                    match pool {
                        Some(p) => p.install(body),
                        None => {
                            let it = r
                                .chunks_mut(4)
                                .zip(lanes.chunks_mut(4))
                                .zip(rec_x.chunks_mut(wx))
                                .zip(rec_v.chunks_mut(wv))
                                .zip(rec_z.chunks_mut(wz))
                                .enumerate();
                            for (b, ((((rs, ls), x), v), z)) in it {
                                group(b, rs, ls, x, v, z);
                            }
                        }
                    }
                }
            }, {});
        }
    }
}

// ------------------------------------------------------------------------------ one run

/// Samples per block of [`PlantRun::advance`]: the GIL is released for a block, signals
/// are checked and progress reported between blocks.
const SIM_BLOCK: u64 = 4096;

/// Why a [`PlantRun`] stopped.
#[derive(Clone, Copy, Debug)]
enum Stop {
    /// The controller's step of sample `k` failed.
    Step { k: u64, error: StepError },
    /// The plant's integration over period `k` failed (a math domain error).
    Plant { k: u64 },
    /// The reference failed at sample `k` (`math.sin` of an infinite argument).
    Reference { k: u64 },
    /// No row was left for sample `k` (the rows hold every sample: not expected).
    Full { k: u64 },
}

/// The sink of a [`PlantRun`]: the controller, and every signal of every sample.
struct SimSink<'a, const N: usize, const L: usize, const D: usize> {
    ctrl: &'a mut Controller<N, L, D>,
    rows: &'a mut Rows,
    stop: &'a mut Option<Stop>,
    /// The state vector before the last step.
    before: [f64; 2 * MAX_ORDER],
    /// Error surfaces and virtual controls of the last step.
    z: [f64; N],
    varrho: [f64; N],
}

impl<const N: usize, const L: usize, const D: usize> Sink for SimSink<'_, N, L, D> {
    #[inline]
    fn control(&mut self, k: u64, _t: f64, xc: &[f64], refs: [f64; 3], dt: f64) -> Option<f64> {
        if self.stop.is_some() {
            return None;
        }
        let n = self.ctrl.order();
        let before = self.before.get_mut(..2 * n).unwrap_or(&mut []);
        let _ = self.ctrl.export_state(before);
        let [xd, xd_dot, xd_ddot] = refs;
        match self
            .ctrl
            .step(xc.get(..n).unwrap_or(xc), xd, xd_dot, xd_ddot, dt)
        {
            Ok(out) => {
                let terms = out.terms.iter();
                for ((t, z), v) in terms.zip(self.z.iter_mut()).zip(self.varrho.iter_mut()) {
                    *z = t.z;
                    *v = t.varrho;
                }
                Some(out.u)
            }
            Err(error) => {
                *self.stop = Some(Stop::Step { k, error });
                None
            }
        }
    }

    #[inline]
    fn keep(&mut self, k: u64, x: &[f64], xc: &[f64], refs: [f64; 3], u: f64, v: f64) {
        let n = self.ctrl.order();
        let st = self.ctrl.state();
        let row = Row {
            x,
            xc: xc.get(..n).unwrap_or(xc),
            refs,
            u,
            v,
            z: self.z.get(..n).unwrap_or(&[]),
            varrho: self.varrho.get(..n).unwrap_or(&[]),
            theta: st.theta_hat.get(..n).unwrap_or(&[]),
            s: st.s.get(..n.saturating_sub(1)).unwrap_or(&[]),
            before: self.before.get(..2 * n).unwrap_or(&[]),
        };
        if !self.rows.push(&row) && self.stop.is_none() {
            *self.stop = Some(Stop::Full { k });
        }
    }
}

/// The compiled plant of a `_Recorder` (`fxtc.simulate` of a `Controller` on a plant the
/// binding knows): the plant side, its state, the next sample and why the run stopped.
#[derive(Debug)]
pub(crate) struct PlantRun {
    sim: Sim,
    x: [f64; 3],
    /// The next sample to run.
    next: u64,
    stop: Option<Stop>,
    /// The reference values of the current block.
    refs: Vec<[f64; 3]>,
}

impl PlantRun {
    /// The run of `steps` periods from the physical state `x0` (its plant's `n_x` values) on
    /// the plant, fault and reference tuples of `fxtc.ensemble_loop.compiled_spec`; the plant's
    /// dimension comes with it.
    #[allow(clippy::too_many_arguments)] // the Python signature of `_Recorder.compiled`
    pub(crate) fn new(
        py: Python<'_>,
        plant: &Bound<'_, PyAny>,
        fault: &Bound<'_, PyAny>,
        reference: (f64, f64, f64, f64),
        x0: &[f64],
        steps: u64,
        dt: f64,
        substeps: usize,
    ) -> PyResult<(Self, usize)> {
        let plant = plant_of(plant)?;
        let nx = plant.dim();
        if x0.len() != nx {
            return Err(input_error(
                py,
                &format!("x0: expected {nx} numbers, got {}", x0.len()),
                "x0",
            ));
        }
        let mut refs = Vec::new();
        refs.try_reserve_exact(usize::try_from(SIM_BLOCK).unwrap_or(4096))
            .map_err(|_| pyo3::exceptions::PyMemoryError::new_err("reference block"))?;
        let run = Self {
            sim: Sim {
                plant,
                fault: fault_tree(fault, 1)?,
                reference: sine_of(reference),
                dt,
                substeps: substeps.max(1),
                steps,
                noise: Vec::new(),
            },
            x: core::array::from_fn(|d| x0.get(d).copied().unwrap_or(0.0)),
            next: 0,
            stop: None,
            refs,
        };
        Ok((run, nx))
    }

    /// Runs the samples up to `k1 - 1` with the controller `ctrl` into `rows`, in blocks
    /// (GIL released for each; signals checked and `tick(samples)` called between blocks);
    /// whether the run goes on.
    pub(crate) fn advance(
        &mut self,
        py: Python<'_>,
        ctrl: &mut Inner,
        rows: &mut Rows,
        k1: u64,
        tick: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let last = k1.min(self.sim.steps.saturating_add(1));
        while self.next < last && self.stop.is_none() {
            let k0 = self.next;
            let stop = last.min(k0.saturating_add(SIM_BLOCK));
            py.detach(|| self.block(ctrl, rows, k0, stop));
            self.next = stop;
            py.check_signals()?;
            if let Some(f) = tick {
                f.call1((stop - k0,))?;
            }
        }
        Ok(self.stop.is_none() && self.next <= self.sim.steps)
    }

    /// Samples `k0 .. k1` (GIL released by the caller).
    fn block(&mut self, ctrl: &mut Inner, rows: &mut Rows, k0: u64, k1: u64) {
        let Self {
            sim, x, stop, refs, ..
        } = self;
        refs.clear();
        let mut end = k1;
        for k in k0..k1 {
            if let Some(r) = sim.reference.try_eval(k as f64 * sim.dt) {
                refs.push(r);
            } else {
                end = k;
                break;
            }
        }
        let failed = with_controller!(ctrl, c => run_one(sim, c, rows, stop, x, k0, end, refs));
        if stop.is_none() {
            if let Some(k) = failed {
                *stop = Some(Stop::Plant { k });
            } else if end < k1 {
                *stop = Some(Stop::Reference { k: end });
            }
        }
    }

    /// Why the run stopped: `None`, or `(kind, k, error)` as `_Recorder.stopped` documents.
    pub(crate) fn stopped<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        let Some(stop) = self.stop else {
            return Ok(None);
        };
        let (kind, k, err) = match stop {
            Stop::Step { k, error } => (
                "step",
                k,
                from_step_error(py, &error).into_value(py).into_any(),
            ),
            Stop::Plant { k } => ("plant", k, py.None()),
            Stop::Reference { k } => ("reference", k, py.None()),
            Stop::Full { k } => (
                "full",
                k,
                input_error(py, "recorder is full", "capacity")
                    .into_value(py)
                    .into_any(),
            ),
        };
        Ok(Some(PyTuple::new(
            py,
            [
                kind.into_pyobject(py)?.into_any(),
                k.into_pyobject(py)?.into_any(),
                err.into_bound(py),
            ],
        )?))
    }
}

/// Samples `k0 .. k1` of a [`PlantRun`] with the controller `c`.
#[allow(clippy::too_many_arguments)]
fn run_one<const N: usize, const L: usize, const D: usize>(
    sim: &Sim,
    c: &mut Controller<N, L, D>,
    rows: &mut Rows,
    stop: &mut Option<Stop>,
    x: &mut [f64; 3],
    k0: u64,
    k1: u64,
    refs: &[[f64; 3]],
) -> Option<u64> {
    let mut sink = SimSink {
        ctrl: c,
        rows,
        stop,
        before: [0.0; 2 * MAX_ORDER],
        z: [0.0; N],
        varrho: [0.0; N],
    };
    sim.run(&mut sink, x, 0, k0, k1, refs)
}
