//! Controller banks: many independent closed-loop runs of one order, stepped together.
//!
//! A bank is caller-provided storage, a slice of [`Run`]s (one [`Lane`], its status and its
//! online metrics per run), plus the data its runs share (for the law, the RBF networks), and
//! [`step_block`] advances any contiguous block of it by one sample. Runs never interact, so
//! splitting a bank into blocks (for threads or machines) changes no bit of any run. Nothing
//! here allocates.
//!
//! * The law's lane, [`LawLane`], carries a run's gains and state only (about 0.2 KB for a
//!   second-order law against 5 KB for a whole [`Controller`] sized for 64 nodes): the
//!   networks are passed once per call, so a bank of thousands of runs stays in cache.
//! * A run whose step fails is stopped: its [`Status`] records the sample index and the
//!   error, and later samples skip it. The other runs go on.
//! * [`Metrics`] are latched as the run goes (peaks, last exit from a band, barrier margins),
//!   so no trajectory needs to be stored. Their definitions are those of the Python
//!   `SimulationResult.metrics` (see `docs/law.md` §14).
//!
//! ```
//! use fxtc_core::bank::{step_block, LawLane, Refs, Run, Sample};
//! use fxtc_core::{presets, Controller, Mode};
//!
//! let ctrl = Controller::<2, 11, 4>::new(presets::example_a_config(Mode::Paper)?)?;
//! let nets = &ctrl.config().rbf; // shared by every run of the bank
//! let mut runs = [Run::new(LawLane::new(&ctrl)), Run::new(LawLane::new(&ctrl))];
//! let x = [0.2, -0.3, 0.7, 0.0]; // run 1 starts outside the barrier |z_1| < 0.6
//! let mut u = [0.0; 2];
//! let sample = Sample::new(0, 0.0, 1e-3, Refs::All(0.0), Refs::All(0.5), Refs::All(0.0));
//! let stopped = step_block(nets, &mut runs, 0, &sample, &x, &mut u, None);
//! assert_eq!(stopped, 1);
//! assert!(runs[0].status.is_running());
//! assert!(!runs[1].status.is_running());
//! assert_eq!(runs[0].metrics.samples, 1);
//! // The lane steps exactly as the controller does.
//! let mut one = ctrl;
//! assert_eq!(one.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)?.u, u[0]);
//! assert_eq!(runs[0].lane.state(), one.state());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use core::marker::PhantomData;

use crate::controller::Controller;
use crate::error::StepError;
use crate::law::Tuning;
use crate::output::StepOutput;
use crate::rbf::Rbf;
use crate::state::State;

/// Number of convergence bands of [`Metrics`].
pub const BANDS: usize = 3;

/// The convergence bands `|z_1| < thr` of the metrics (see `docs/law.md` §11 item 25).
pub const THRESHOLDS: [f64; BANDS] = [0.05, 0.02, 0.01];

/// One run's controller in a bank: a law that steps transactionally, given data that every
/// run of the bank shares read-only.
///
/// The law of this crate shares its RBF networks ([`Lane::Shared`] holds them once for the
/// whole bank, so that a run carries only its gains and its state); a baseline without
/// networks shares nothing (`()`).
pub trait Lane<const N: usize> {
    /// Read-only data shared by every run of a bank.
    type Shared: ?Sized;

    /// The order `n` (`1 ..= N`).
    fn order(&self) -> usize;

    /// The barriers `kb_1 .. kb_n` of the barrier-margin metric (`+inf` where the law has
    /// none); entries from `n` on are ignored.
    fn barriers(&self) -> [f64; N];

    /// Steps on the measured state `x` (its first `n` entries), the reference
    /// `refs = [xd, xd_dot, xd_ddot]` and the sampling period `dt`. On success it returns
    /// `u` and writes `z_1 .. z_n` into `z` (the other entries are left as they are).
    ///
    /// # Errors
    /// Any [`StepError`]; on error the lane is exactly as it was.
    fn step(
        &mut self,
        shared: &Self::Shared,
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
        z: &mut [f64; N],
    ) -> Result<f64, StepError>;

    /// Steps four lanes together, each exactly as [`Lane::step`] would (same bits), when
    /// that is faster: on success it returns the four controls and writes each lane's
    /// `z_1 .. z_n` into `z`.
    ///
    /// `None` (the default) leaves the lanes as they were, and the caller steps them one by
    /// one; an implementation returns it also whenever a lane is off its usual path (a first
    /// call, a bad input, a failing step), so that [`Lane::step`] reports the error.
    #[inline]
    fn step4(
        shared: &Self::Shared,
        lanes: [&mut Self; 4],
        x: [&[f64]; 4],
        refs: [[f64; 3]; 4],
        dt: f64,
        z: &mut [[f64; N]; 4],
    ) -> Option<[f64; 4]>
    where
        Self: Sized,
    {
        let _ = (shared, lanes, x, refs, dt, z);
        None
    }
}

/// A per-sample input of a bank: one value for every run, or one value per run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refs<'a> {
    /// The same value for every run.
    All(f64),
    /// One value per run of the whole bank, indexed by the run's global index.
    PerRun(&'a [f64]),
}

impl Refs<'_> {
    /// The value of run `i` (NaN if a per-run slice is too short, which the step refuses).
    #[inline]
    #[must_use]
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Self::All(v) => *v,
            Self::PerRun(s) => s.get(i).copied().unwrap_or(f64::NAN),
        }
    }
}

/// Whether a run is still going, and why it stopped if it did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// Every step so far succeeded.
    Running,
    /// The step of sample `k` failed with `error`; samples `0 .. k - 1` are in the metrics.
    Stopped {
        /// Sample index of the failed step.
        k: u64,
        /// The step's error (barrier violation, numerical error, bad input).
        error: StepError,
    },
    /// Stopped from outside (e.g. the plant failed) at sample `k`; samples `0 .. k - 1`
    /// are in the metrics.
    Halted {
        /// Sample index at which the run was halted.
        k: u64,
    },
}

impl Status {
    /// Whether the run is still going.
    #[must_use]
    pub const fn is_running(&self) -> bool {
        matches!(self, Self::Running)
    }
}

/// Online metrics of one run, updated at every recorded sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics<const N: usize> {
    /// Recorded (successful) samples.
    pub samples: u64,
    /// `max |z_1|` over every sample (`-inf` before the first one).
    pub max_abs_z1: f64,
    /// `max |z_1|` over `1 <= t < end`.
    pub max_abs_z1_window: f64,
    /// Samples in `1 <= t < end`.
    pub window_samples: u64,
    /// `max |z_1|` over `t >= end`.
    pub max_abs_z1_after: f64,
    /// Samples with `t >= end`.
    pub after_samples: u64,
    /// Samples with `t < end`.
    pub before_end: u64,
    /// Per band, the last sample with `t < end` and `|z_1| >= thr` (`None` if none).
    pub last_outside: [Option<u64>; BANDS],
    /// `min (kb_i - |z_i|)` per stage (`+inf` before the first sample).
    pub barrier_min: [f64; N],
}

impl<const N: usize> Default for Metrics<N> {
    fn default() -> Self {
        Self {
            samples: 0,
            max_abs_z1: f64::NEG_INFINITY,
            max_abs_z1_window: f64::NEG_INFINITY,
            window_samples: 0,
            max_abs_z1_after: f64::NEG_INFINITY,
            after_samples: 0,
            before_end: 0,
            last_outside: [None; BANDS],
            barrier_min: [f64::INFINITY; N],
        }
    }
}

impl<const N: usize> Metrics<N> {
    /// The convergence time of band `b` in sample units: `Some(j)` for `t_c = t_j`, `None`
    /// if the run is not settled in the band (or has no sample before `end`). `reached`
    /// says whether the run got to `end` (a run stopped earlier has no convergence time).
    #[must_use]
    pub fn settling_sample(&self, band: usize, reached: bool) -> Option<u64> {
        if !reached || self.before_end == 0 {
            return None;
        }
        match self.last_outside.get(band).copied().flatten() {
            None => Some(0),
            Some(last) if last + 1 == self.before_end => None,
            Some(last) => Some(last + 1),
        }
    }

    /// Adds sample `k` at time `t` with error surfaces `z` and barriers `kb`.
    #[inline]
    fn record(&mut self, k: u64, t: f64, end: f64, z: &[f64], kb: &[f64]) {
        let z1 = z.first().copied().unwrap_or(0.0).abs();
        self.samples += 1;
        self.max_abs_z1 = self.max_abs_z1.max(z1);
        if t < end {
            self.before_end += 1;
            if t >= 1.0 {
                self.window_samples += 1;
                self.max_abs_z1_window = self.max_abs_z1_window.max(z1);
            }
            for (band, thr) in self.last_outside.iter_mut().zip(THRESHOLDS) {
                if !(z1 < thr) {
                    *band = Some(k);
                }
            }
        } else {
            self.after_samples += 1;
            self.max_abs_z1_after = self.max_abs_z1_after.max(z1);
        }
        for ((m, zi), kbi) in self.barrier_min.iter_mut().zip(z).zip(kb) {
            *m = m.min(kbi - zi.abs());
        }
    }
}

/// The law of this crate as a bank lane: one run's gains (the constants of its step) and its
/// state. The RBF networks are the bank's ([`Lane::Shared`]), passed to every step.
///
/// Every lane of a bank must come from a controller with the bank's networks: a lane keeps
/// its controller's gains and state, not its networks.
///
/// Two lanes are equal when their gains and states are: a lane's cache of filter factors is
/// not part of its value (`Debug` shows it, so two equal lanes can print differently).
#[derive(Clone, Copy, Debug)]
pub struct LawLane<const N: usize, const L: usize, const D: usize> {
    tuning: Tuning<N>,
    state: State<N>,
    /// The filter factors of the last four-lane step and its `dt` (NaN before the first).
    decay: (f64, [f64; N]),
    nets: PhantomData<fn() -> [Rbf<L, D>; N]>,
}

impl<const N: usize, const L: usize, const D: usize> PartialEq for LawLane<N, L, D> {
    fn eq(&self, other: &Self) -> bool {
        self.tuning == other.tuning && self.state == other.state
    }
}

impl<const N: usize, const L: usize, const D: usize> LawLane<N, L, D> {
    /// A lane with the gains and the current state of `controller`.
    #[must_use]
    pub fn new(controller: &Controller<N, L, D>) -> Self {
        Self {
            tuning: controller.tuning(),
            state: *controller.state(),
            decay: (f64::NAN, [1.0; N]),
            nets: PhantomData,
        }
    }

    /// The current state.
    #[must_use]
    pub const fn state(&self) -> &State<N> {
        &self.state
    }
}

impl<const N: usize, const L: usize, const D: usize> Lane<N> for LawLane<N, L, D> {
    type Shared = [Rbf<L, D>; N];

    #[inline]
    fn order(&self) -> usize {
        self.tuning.order()
    }

    fn barriers(&self) -> [f64; N] {
        self.tuning.barriers()
    }

    #[inline]
    fn step(
        &mut self,
        shared: &Self::Shared,
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
        z: &mut [f64; N],
    ) -> Result<f64, StepError> {
        let n = self.tuning.order();
        let [xd, xd_dot, xd_ddot] = refs;
        let mut out = StepOutput::empty(n);
        let mut next = self.state;
        self.tuning.update_into(
            shared,
            &self.state,
            x,
            xd,
            xd_dot,
            xd_ddot,
            dt,
            &mut out,
            &mut next,
        )?;
        self.state = next;
        for (d, term) in z.iter_mut().zip(out.terms.iter()).take(n) {
            *d = term.z;
        }
        Ok(out.u)
    }

    #[inline(always)]
    fn step4(
        shared: &Self::Shared,
        lanes: [&mut Self; 4],
        x: [&[f64]; 4],
        refs: [[f64; 3]; 4],
        dt: f64,
        z: &mut [[f64; N]; 4],
    ) -> Option<[f64; 4]> {
        let mut next = lanes.each_ref().map(|l| l.state);
        // A bank steps with one `dt`: each lane's `exp(-dt/tau_i)` is computed once and
        // kept (the same bits as computing it at every step).
        let decays = lanes.each_ref().map(|l| {
            if l.decay.0.to_bits() == dt.to_bits() {
                l.decay.1
            } else {
                l.tuning.decays(dt)
            }
        });
        let u = crate::law::quad::update4(
            shared,
            lanes.each_ref().map(|l| &l.tuning),
            decays.each_ref(),
            lanes.each_ref().map(|l| &l.state),
            x,
            refs,
            dt,
            &mut next,
            z,
        )?;
        for ((lane, state), decay) in lanes.into_iter().zip(next).zip(decays) {
            lane.state = state;
            lane.decay = (dt, decay);
        }
        Some(u)
    }
}

/// One run of a bank: a lane (its controller), its status and its metrics.
#[derive(Clone, Copy, Debug)]
pub struct Run<const N: usize, C> {
    /// The run's controller.
    pub lane: C,
    /// Whether the run goes on.
    pub status: Status,
    /// Online metrics of the recorded samples.
    pub metrics: Metrics<N>,
    /// `kb_1 .. kb_n` of the barrier-margin metric.
    kb: [f64; N],
}

impl<const N: usize, C: Lane<N>> Run<N, C> {
    /// A running run with empty metrics.
    #[must_use]
    pub fn new(lane: C) -> Self {
        Self {
            kb: lane.barriers(),
            lane,
            status: Status::Running,
            metrics: Metrics::default(),
        }
    }

    /// Steps the run by sample `k` at time `t` (settling-window end `end`) on the measured
    /// state `x` and records the sample in the metrics. Returns `u` and the error surfaces
    /// (entries beyond the order are 0), or `None` if the run is stopped or stops now.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn step_sample(
        &mut self,
        shared: &C::Shared,
        k: u64,
        t: f64,
        end: f64,
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
    ) -> Option<(f64, [f64; N])> {
        if !self.status.is_running() {
            return None;
        }
        let mut zs = [0.0; N];
        match self.lane.step(shared, x, refs, dt, &mut zs) {
            Ok(u) => {
                self.record(k, t, end, &zs);
                Some((u, zs))
            }
            Err(error) => {
                self.status = Status::Stopped { k, error };
                None
            }
        }
    }

    /// Steps four runs by sample `k` at time `t` (settling-window ends `end`) on the measured
    /// states `x`, as four [`Run::step_sample`] calls would: the same results, statuses and
    /// metrics to the bit. When the four are running it goes through [`Lane::step4`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn step_group(
        shared: &C::Shared,
        runs: [&mut Self; 4],
        k: u64,
        t: f64,
        end: [f64; 4],
        x: [&[f64]; 4],
        refs: [[f64; 3]; 4],
        dt: f64,
    ) -> [Option<(f64, [f64; N])>; 4] {
        let [a, b, c, d] = runs;
        if a.status.is_running()
            && b.status.is_running()
            && c.status.is_running()
            && d.status.is_running()
        {
            let mut z = [[0.0; N]; 4];
            let lanes = [&mut a.lane, &mut b.lane, &mut c.lane, &mut d.lane];
            if let Some(u) = C::step4(shared, lanes, x, refs, dt, &mut z) {
                let mut out = [None; 4];
                for ((o, run), ((uq, zq), e)) in out
                    .iter_mut()
                    .zip([a, b, c, d])
                    .zip(u.into_iter().zip(z).zip(end))
                {
                    run.record(k, t, e, &zq);
                    *o = Some((uq, zq));
                }
                return out;
            }
        }
        let mut out = [None; 4];
        for ((o, run), ((xq, rq), e)) in out
            .iter_mut()
            .zip([a, b, c, d])
            .zip(x.into_iter().zip(refs).zip(end))
        {
            *o = run.step_sample(shared, k, t, e, xq, rq, dt);
        }
        out
    }

    /// Records a successful sample `k` with the error surfaces `zs` in the metrics.
    #[inline]
    fn record(&mut self, k: u64, t: f64, end: f64, zs: &[f64; N]) {
        let n = self.lane.order();
        let kb = self.kb.get(..n).unwrap_or(&self.kb);
        self.metrics
            .record(k, t, end, zs.get(..n).unwrap_or(zs), kb);
    }

    /// Stops the run at sample `k` from outside (for example a plant failure); a stopped
    /// run keeps its first status.
    pub fn halt(&mut self, k: u64) {
        if self.status.is_running() {
            self.status = Status::Halted { k };
        }
    }
}

/// The common inputs of one sample of a bank.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<'a> {
    /// Sample index `k`.
    pub k: u64,
    /// Sample time `t_k` (s).
    pub t: f64,
    /// Time to the next sample (s).
    pub dt: f64,
    /// Reference `xd(t_k)`.
    pub xd: Refs<'a>,
    /// Reference velocity.
    pub xd_dot: Refs<'a>,
    /// Reference acceleration.
    pub xd_ddot: Refs<'a>,
    /// End of the settling window per run (the fault onset `T0`, `+inf` for none).
    pub end: Refs<'a>,
}

impl<'a> Sample<'a> {
    /// A sample without a settling-window end (`end = +inf` for every run).
    #[must_use]
    pub const fn new(
        k: u64,
        t: f64,
        dt: f64,
        xd: Refs<'a>,
        xd_dot: Refs<'a>,
        xd_ddot: Refs<'a>,
    ) -> Self {
        Self {
            k,
            t,
            dt,
            xd,
            xd_dot,
            xd_ddot,
            end: Refs::All(f64::INFINITY),
        }
    }
}

/// Steps the block `runs` (global run indices `first ..`) by one sample, with the data
/// `shared` of their bank.
///
/// `x` holds the block's measured states row by row (`runs.len() * n` values), `u` receives
/// one control per run, and `z`, when given, the error surfaces row by row. A stopped run
/// is skipped (its `u` and `z` entries are left as they are). A run whose row of `x` is
/// missing is stopped with [`StepError::InputLength`].
///
/// Returns the number of runs stopped by this sample.
///
/// It is `#[inline(always)]`, as is the four-lane path below it, so that a caller compiled
/// for more CPU features (a run-time dispatched copy, for example for AVX2) compiles the
/// whole step for them; the bits do not depend on the features.
#[inline(always)]
pub fn step_block<const N: usize, C: Lane<N>>(
    shared: &C::Shared,
    runs: &mut [Run<N, C>],
    first: usize,
    sample: &Sample<'_>,
    x: &[f64],
    u: &mut [f64],
    mut z: Option<&mut [f64]>,
) -> usize {
    let n = runs.first().map_or(0, |r| r.lane.order());
    let row = |j: usize| x.get(j * n..(j + 1) * n).unwrap_or(&[]);
    let refs = |i: usize| {
        [
            sample.xd.get(i),
            sample.xd_dot.get(i),
            sample.xd_ddot.get(i),
        ]
    };
    let mut stopped = 0;
    let mut put = |j: usize, uj: f64, zs: &[f64; N]| {
        if let Some(slot) = u.get_mut(j) {
            *slot = uj;
        }
        if let Some(dst) = z
            .as_deref_mut()
            .and_then(|zz| zz.get_mut(j * n..(j + 1) * n))
        {
            for (d, v) in dst.iter_mut().zip(zs.iter()) {
                *d = *v;
            }
        }
    };
    let (k, t, dt) = (sample.k, sample.t, sample.dt);
    // Groups of four go through `Run::step_group` (the same bits as one by one).
    let tail = runs.len() - runs.len() % 4;
    let mut groups = runs.chunks_exact_mut(4);
    for (g, group) in groups.by_ref().enumerate() {
        let (j0, i0) = (4 * g, first + 4 * g);
        if let [a, b, c, d] = group {
            let running = [&*a, &*b, &*c, &*d].map(|r| r.status.is_running());
            let out = Run::step_group(
                shared,
                [a, b, c, d],
                k,
                t,
                [0, 1, 2, 3].map(|q| sample.end.get(i0 + q)),
                [0, 1, 2, 3].map(|q| row(j0 + q)),
                [0, 1, 2, 3].map(|q| refs(i0 + q)),
                dt,
            );
            for (q, (o, was)) in out.iter().zip(running).enumerate() {
                match o {
                    Some((uq, zq)) => put(j0 + q, *uq, zq),
                    None => stopped += usize::from(was),
                }
            }
        }
    }
    for (q, run) in groups.into_remainder().iter_mut().enumerate() {
        let (j, i) = (tail + q, first + tail + q);
        let was = run.status.is_running();
        match run.step_sample(shared, k, t, sample.end.get(i), row(j), refs(i), dt) {
            Some((uj, zs)) => put(j, uj, &zs),
            None => stopped += usize::from(was),
        }
    }
    stopped
}
