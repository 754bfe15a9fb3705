//! Baseline controllers to compare the fixed-time law against, as bank lanes: classical
//! dynamic-surface backstepping (DSC), barrier backstepping without the fixed-time and neural
//! terms (BLF), and DSC with integral action.
//!
//! They drive the same strict-feedback plants in the same coordinates as the law, with the
//! same first-order command filters, and know nothing of the plant's `f_i` or of the fault.
//! Their arithmetic is that of the Python classes `fxtc.baselines.DSCBaseline`,
//! `fxtc.baselines.BLFBaseline` and `fxtc.claims.integral.IntegralBaseline` (and of the
//! vectorised `fxtc.claims.batch.BaselineBank`), operation by operation, so that results
//! agree to the last bit wherever `exp` does.
//!
//! Notation (1-based stage `i` in the text, 0-based index `i - 1` in arrays; `tau_i`, the
//! time constant of the filter producing `s_i`, is `tau[i - 2]`; `[ff]` is the
//! `feedforward` switch, `[i>=2]` and `[i<n]` are 1 when the condition holds, else 0):
//!
//! ```text
//! z_1 = x_1 - xd                         ydot_1 = xd_dot
//! z_i = x_i - s_i                        ydot_i = s_i_dot = (varrho_{i-1} - s_i) / tau_i
//!
//! Dsc:      varrho_i = -k_i z_i - [i>=2] z_{i-1} + [ff] ydot_i
//! Integral: varrho_i = -k_i z_i - ki_i I_i - [i>=2] z_{i-1} + [ff] ydot_i
//! Blf:      D_i = kb_i^2 - z_i^2,   xi_i = z_i / D_i        (defined for |z_i| < kb_i)
//!           varrho_i = -k_i z_i - c_i xi_i - [i>=2] (D_i/D_{i-1}) z_{i-1}
//!                      + [ff] (ydot_i - [i<n] xi_i/2)
//! u = varrho_n
//!
//! s_i <- varrho_{i-1} + (s_i - varrho_{i-1}) exp(-dt/tau_i),   s_i(0) = varrho_{i-1}(0)
//! I_i <- I_i + dt z_i,                                          I_i(0) = 0
//! ```
//!
//! The first step sets every filter to its input, `s_i(0) = varrho_{i-1}(0)`, before it is
//! used; the filters and the integrators then advance after the step. Only the BLF baseline
//! enforces its barriers `kb`; the others carry them for the barrier-margin metric only
//! (`+inf` where there is none). The integral of a stage with `ki_i = 0` still runs, as in
//! the Python class.
//!
//! A [`Baseline`] is `Copy`, allocation-free and validated once, by [`Baseline::new`]; a step
//! computes into a copy of the state and commits it only on success, so that every
//! [`StepError`] leaves the baseline as it was.
//!
//! ```
//! use fxtc_core::bank::Lane;
//! use fxtc_core::baseline::{Baseline, Gains, Kind};
//! use fxtc_core::StepError;
//!
//! // The BLF baseline of Example A.
//! let gains = Gains::new(&[5.0, 40.0], &[0.01]).kb(&[0.6, 1.0]).c(&[0.03, 0.2]);
//! let mut blf = Baseline::<2>::new(Kind::Blf, &gains)?;
//! let out = blf.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)?;
//! // The first step sets s_2 = varrho_1, so z_2 = x_2 - varrho_1.
//! assert_eq!(out.z(), &[0.2, -0.3 - out.varrho()[0]]);
//! assert_eq!(out.u, out.varrho()[1]);
//! assert!(blf.initialized());
//!
//! // A barrier breach is refused and changes nothing.
//! let before = blf;
//! let err = blf.step(&[0.7, 0.0], 0.0, 0.5, 0.0, 1e-3).unwrap_err();
//! assert_eq!(err, StepError::BarrierViolation { index: 1, z: 0.7, kb: 0.6 });
//! assert_eq!(blf, before);
//!
//! // As a bank lane (no shared data).
//! let mut z = [0.0; 2];
//! let u = blf.step_lane(&[0.2, -0.3], [0.0, 0.5, 0.0], 1e-3, &mut z)?;
//! assert!(u.is_finite() && z[0] == 0.2);
//! assert_eq!(Lane::<2>::barriers(&blf), [0.6, 1.0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod gains;
mod step;

pub use gains::Gains;

use crate::bank::Lane;
use crate::error::StepError;

/// The family of a [`Baseline`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Dynamic-surface backstepping with linear gains `k` (no barrier).
    Dsc,
    /// Barrier backstepping with linear gains `k`, barrier-term gains `c` and barriers `kb`.
    Blf,
    /// Dynamic-surface backstepping plus an integrator per stage with gains `ki`.
    Integral,
}

impl Kind {
    /// Every kind: DSC, BLF, integral.
    pub const ALL: [Self; 3] = [Self::Dsc, Self::Blf, Self::Integral];

    /// The kind's name in the Python package: `"dsc"`, `"blf"` or `"integral"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Dsc => "dsc",
            Self::Blf => "blf",
            Self::Integral => "integral",
        }
    }

    /// The kind named `name` (as [`Kind::name`] spells it), `None` for any other string.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// The state of a [`Baseline`]: the filters and the integrators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize> {
    /// Whether a first step has set the filters (`s_i(0) = varrho_{i-1}(0)`).
    pub initialized: bool,
    /// `s_2 .. s_n` in entries `0 .. n - 2` (the rest are 0).
    pub s: [f64; N],
    /// `I_1 .. I_n` in entries `0 .. n - 1` (all 0 but for [`Kind::Integral`]).
    pub integral: [f64; N],
}

impl<const N: usize> Default for State<N> {
    fn default() -> Self {
        Self {
            initialized: false,
            s: [0.0; N],
            integral: [0.0; N],
        }
    }
}

/// The result of one step of a [`Baseline`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output<const N: usize> {
    /// The control `u = varrho_n`.
    pub u: f64,
    /// `z_1 .. z_n` in entries `0 .. n - 1` (the rest are 0).
    pub z: [f64; N],
    /// `varrho_1 .. varrho_n` in entries `0 .. n - 1` (the rest are 0).
    pub varrho: [f64; N],
    /// The order `n`.
    pub order: usize,
}

impl<const N: usize> Output<N> {
    /// The error surfaces `z_1 .. z_n`.
    #[must_use]
    pub fn z(&self) -> &[f64] {
        self.z.get(..self.order).unwrap_or(&self.z)
    }

    /// The virtual controls `varrho_1 .. varrho_n` (`varrho_n = u`).
    #[must_use]
    pub fn varrho(&self) -> &[f64] {
        self.varrho.get(..self.order).unwrap_or(&self.varrho)
    }
}

/// A baseline controller of order `n <= N`: its kind, its validated gains and its state.
///
/// See the [module documentation](self) for the equations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baseline<const N: usize> {
    kind: Kind,
    order: usize,
    feedforward: bool,
    k: [f64; N],
    /// `tau_2 .. tau_n` in entries `0 .. n - 2`.
    tau: [f64; N],
    /// `+inf` beyond the order and where there is no bound.
    kb: [f64; N],
    /// 0 but for [`Kind::Blf`].
    c: [f64; N],
    /// 0 but for [`Kind::Integral`].
    ki: [f64; N],
    state: State<N>,
}

impl<const N: usize> Baseline<N> {
    /// The kind.
    #[must_use]
    pub const fn kind(&self) -> Kind {
        self.kind
    }

    /// The order `n`.
    #[must_use]
    pub const fn order(&self) -> usize {
        self.order
    }

    /// Whether the known signals are fed forward.
    #[must_use]
    pub const fn feedforward(&self) -> bool {
        self.feedforward
    }

    /// The first `len` entries of `arr` (all of it if `len > N`, which never happens).
    fn head(arr: &[f64; N], len: usize) -> &[f64] {
        arr.get(..len).unwrap_or(arr)
    }

    /// `k_1 .. k_n`.
    #[must_use]
    pub fn k(&self) -> &[f64] {
        Self::head(&self.k, self.order)
    }

    /// `tau_2 .. tau_n`.
    #[must_use]
    pub fn tau(&self) -> &[f64] {
        Self::head(&self.tau, self.order - 1)
    }

    /// `kb_1 .. kb_n`: the barriers of [`Kind::Blf`], the reported bounds of the other kinds
    /// (`+inf` where there is none).
    #[must_use]
    pub fn kb(&self) -> &[f64] {
        Self::head(&self.kb, self.order)
    }

    /// `c_1 .. c_n` (all 0 but for [`Kind::Blf`]).
    #[must_use]
    pub fn c(&self) -> &[f64] {
        Self::head(&self.c, self.order)
    }

    /// `ki_1 .. ki_n` (all 0 but for [`Kind::Integral`]).
    #[must_use]
    pub fn ki(&self) -> &[f64] {
        Self::head(&self.ki, self.order)
    }

    /// The current state.
    #[must_use]
    pub const fn state(&self) -> &State<N> {
        &self.state
    }

    /// Whether a first step has set the filters.
    #[must_use]
    pub const fn initialized(&self) -> bool {
        self.state.initialized
    }

    /// The filter states `s_2 .. s_n` after the last step (0 before the first one).
    #[must_use]
    pub fn filter_state(&self) -> &[f64] {
        Self::head(&self.state.s, self.order - 1)
    }

    /// The integrators `I_1 .. I_n` after the last step (all 0 but for
    /// [`Kind::Integral`]).
    #[must_use]
    pub fn integral(&self) -> &[f64] {
        Self::head(&self.state.integral, self.order)
    }

    /// Returns to the state right after construction (filters not set, integrators at 0).
    pub fn reset(&mut self) {
        self.state = State::default();
    }

    /// One sample: [`update`](Self::update) on the baseline's own state, committed only on
    /// success. `x` must have exactly `n` entries; `xd_ddot` is checked, then unused.
    ///
    /// # Errors
    /// Every error of [`update`](Self::update); the state is then unchanged.
    pub fn step(
        &mut self,
        x: &[f64],
        xd: f64,
        xd_dot: f64,
        xd_ddot: f64,
        dt: f64,
    ) -> Result<Output<N>, StepError> {
        let (out, next) = self.update(x, [xd, xd_dot, xd_ddot], dt)?;
        self.state = next;
        Ok(out)
    }

    /// [`Lane::step`] without the shared data: steps on `x`, `refs = [xd, xd_dot, xd_ddot]`
    /// and `dt`, returns `u` and writes `z_1 .. z_n` into `z` (the other entries are left as
    /// they are). (Method-call syntax `b.step(..)` picks the inherent [`step`](Self::step);
    /// the trait's is `Lane::step(&mut b, &(), ..)`, which calls this.)
    ///
    /// # Errors
    /// Every error of [`update`](Self::update); the state and `z` are then unchanged.
    pub fn step_lane(
        &mut self,
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
        z: &mut [f64; N],
    ) -> Result<f64, StepError> {
        let (out, next) = self.update(x, refs, dt)?;
        self.state = next;
        for (d, s) in z.iter_mut().zip(out.z).take(self.order) {
            *d = s;
        }
        Ok(out.u)
    }
}

impl<const N: usize> Lane<N> for Baseline<N> {
    type Shared = ();

    fn order(&self) -> usize {
        self.order
    }

    fn barriers(&self) -> [f64; N] {
        self.kb
    }

    #[inline]
    fn step(
        &mut self,
        _shared: &(),
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
        z: &mut [f64; N],
    ) -> Result<f64, StepError> {
        self.step_lane(x, refs, dt, z)
    }
}
