//! `_CompiledRuns`: many closed loops of a compiled plant (internal; used by
//! `fxtc.simulate_many`): sampled data, zero-order hold, RK4 with substeps, exactly as
//! `fxtc.simulate`.

use fxtc_core::bank::{Lane, Run};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::bank::{with_runs, PyBank, Runs, CHUNK};
use crate::errors::input_error;
use crate::plant::{axpy, fault_tree, Fault, Plant, SineRef};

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

/// Per-run state of the compiled loop besides the controller: the plant's.
#[derive(Clone, Copy, Debug)]
struct PlantLane {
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

    /// Samples `k0 .. k1` of run `i` (global index), recording into the run's rows; `refs`
    /// holds the reference of every sample of the range (the same for every run).
    #[allow(clippy::too_many_arguments)]
    fn run<const N: usize, C: Lane<N>>(
        &self,
        shared: &C::Shared,
        run: &mut Run<N, C>,
        lane: &mut PlantLane,
        i: usize,
        k0: u64,
        k1: u64,
        refs: &[[f64; 3]],
        rec_x: &mut [f64],
        rec_v: &mut [f64],
        rec_z: &mut [f64],
    ) {
        let nx = self.plant.dim();
        let n = run.lane.order();
        let end = self.end.get(i).copied().unwrap_or(f64::INFINITY);
        for (k, refs) in (k0..k1.min(self.steps + 1)).zip(refs.iter().copied()) {
            let t = k as f64 * self.dt;
            let xc = self.plant.measure(lane.x);
            let Some((u, z)) =
                run.step_sample(shared, k, t, end, xc.get(..n).unwrap_or(&xc), refs, self.dt)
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
    lanes: Vec<PlantLane>,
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
            .map(|i| PlantLane {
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
            runs: std::mem::replace(&mut bank.runs, Runs::Empty),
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
        let last = k1.min(sim.steps + 1);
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
        bank.runs = std::mem::replace(&mut self.runs, Runs::Empty);
        Ok(d)
    }
}

/// Samples per block of precomputed reference values.
const REF_BLOCK: u64 = 4096;

impl Sim {
    /// Samples `k0 .. k1` of every run, with the reference values `refs` of those samples.
    #[allow(clippy::too_many_arguments)]
    fn advance_all(
        &self,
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
                let work = |(i, (run, lane)): (usize, (&mut _, &mut PlantLane)), x: &mut [f64], v: &mut [f64], z: &mut [f64]| {
                    sim.run(shared, run, lane, i, k0, k1, refs, x, v, z);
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
            }, {});
        }
    }
}
