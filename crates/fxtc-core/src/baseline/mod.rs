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

mod step;

use crate::bank::Lane;
use crate::error::{ConfigError, Field, Problem, StepError};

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

/// The gains of a baseline, as slices (`n` is the length of `k`).
///
/// A gain the kind does not use (`c` but for [`Kind::Blf`], `ki` but for
/// [`Kind::Integral`]) is ignored, as `BaselineBank` ignores it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains<'a> {
    /// `k_1 .. k_n`, finite and `> 0`; their number sets the order `n`.
    pub k: &'a [f64],
    /// `tau_2 .. tau_n`, `n - 1` filter time constants, finite and `> 0` (s).
    pub tau: &'a [f64],
    /// `kb_1 .. kb_n`: the barriers of [`Kind::Blf`] (required, finite and `> 0`), or the
    /// reported bounds of the other kinds (optional, each `> 0` or `+inf`; `None` is all
    /// `+inf`).
    pub kb: Option<&'a [f64]>,
    /// `c_1 .. c_n` of [`Kind::Blf`], finite and `> 0`.
    pub c: Option<&'a [f64]>,
    /// `ki_1 .. ki_n` of [`Kind::Integral`], finite and `>= 0` (0 for a stage without
    /// integral action).
    pub ki: Option<&'a [f64]>,
    /// Whether the known signals `ydot_i` (and, for BLF, `-xi_i/2` at `i < n`) are fed
    /// forward: the counterpart of the law's `"compensated"` mode (on) or `"paper"` mode
    /// (off).
    pub feedforward: bool,
}

impl<'a> Gains<'a> {
    /// Gains `k` and `tau`, no `kb`, `c` or `ki`, with feedforward (the Python default).
    #[must_use]
    pub const fn new(k: &'a [f64], tau: &'a [f64]) -> Self {
        Self {
            k,
            tau,
            kb: None,
            c: None,
            ki: None,
            feedforward: true,
        }
    }

    /// The same gains with barriers (or reported bounds) `kb`.
    #[must_use]
    pub const fn kb(mut self, kb: &'a [f64]) -> Self {
        self.kb = Some(kb);
        self
    }

    /// The same gains with barrier-term gains `c`.
    #[must_use]
    pub const fn c(mut self, c: &'a [f64]) -> Self {
        self.c = Some(c);
        self
    }

    /// The same gains with integral gains `ki`.
    #[must_use]
    pub const fn ki(mut self, ki: &'a [f64]) -> Self {
        self.ki = Some(ki);
        self
    }

    /// The same gains with the feedforward switched on or off.
    #[must_use]
    pub const fn feedforward(mut self, on: bool) -> Self {
        self.feedforward = on;
        self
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

/// What a gain must satisfy.
#[derive(Clone, Copy)]
enum Rule {
    /// Finite and `> 0`.
    Positive,
    /// Finite and `>= 0`.
    NonNegative,
    /// `> 0` or `+inf`.
    PositiveOrInf,
}

/// `src` (of `expected` entries, each obeying `rule`) copied into an array padded by `pad`.
fn gains<const N: usize>(
    field: Field,
    src: &[f64],
    expected: usize,
    rule: Rule,
    pad: f64,
) -> Result<[f64; N], ConfigError> {
    if src.len() != expected {
        return Err(ConfigError::count(
            field,
            None,
            src.len(),
            Problem::WrongLength {
                expected,
                got: src.len(),
            },
        ));
    }
    let mut out = [pad; N];
    for (i, (d, &v)) in out.iter_mut().zip(src).enumerate() {
        let problem = match rule {
            Rule::Positive | Rule::NonNegative if !v.is_finite() => Some(Problem::NotFinite),
            Rule::PositiveOrInf if v.is_nan() => Some(Problem::NotFinite),
            Rule::Positive | Rule::PositiveOrInf if !(v > 0.0) => Some(Problem::NotPositive),
            Rule::NonNegative if !(v >= 0.0) => Some(Problem::Negative),
            _ => None,
        };
        if let Some(problem) = problem {
            return Err(ConfigError::new(field, Some(i), v, problem));
        }
        *d = v;
    }
    Ok(out)
}

/// A required gain of `kind`.
fn required(field: Field, v: Option<&[f64]>) -> Result<&[f64], ConfigError> {
    v.ok_or(ConfigError::without_value(field, None, Problem::Missing))
}

/// Fails on the first entry of `values` (the first `n`) whose derived constant `f(v)` is not
/// finite and `> 0`.
fn derived(
    field: Field,
    values: &[f64],
    n: usize,
    name: &'static str,
    f: impl Fn(f64) -> f64,
) -> Result<(), ConfigError> {
    for (i, &v) in values.iter().take(n).enumerate() {
        let d = f(v);
        if !(d.is_finite() && d > 0.0) {
            return Err(ConfigError::new(
                field,
                Some(i),
                v,
                Problem::DerivedNotFinite { derived: name },
            ));
        }
    }
    Ok(())
}

impl<const N: usize> Baseline<N> {
    /// A baseline of `kind` with `gains`, in its initial state (filters not yet set,
    /// integrators at 0).
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field, the index and the value, checked in the order
    /// `order`, `k`, `tau`, `kb`, `c`, `ki`:
    /// * `order` (the length of `k`) 0 ([`Problem::NotPositive`]) or above `N`
    ///   ([`Problem::ExceedsCapacity`]);
    /// * a list of the wrong length ([`Problem::WrongLength`]) or a required one missing
    ///   ([`Problem::Missing`]: `kb` and `c` for [`Kind::Blf`], `ki` for
    ///   [`Kind::Integral`]);
    /// * a value out of range: `k`, `tau`, `c` and the barriers of [`Kind::Blf`] finite and
    ///   `> 0`, `ki` finite and `>= 0`, the reported `kb` of the other kinds `> 0` or `+inf`;
    /// * a derived constant that overflows ([`Problem::DerivedNotFinite`]): `1/tau` (the
    ///   filter derivative) or, for [`Kind::Blf`], `kb^2` (which must also stay `> 0`).
    pub fn new(kind: Kind, gains: &Gains<'_>) -> Result<Self, ConfigError> {
        let n = gains.k.len();
        if n == 0 {
            return Err(ConfigError::count(
                Field::Order,
                None,
                0,
                Problem::NotPositive,
            ));
        }
        if n > N {
            return Err(ConfigError::count(
                Field::Order,
                None,
                n,
                Problem::ExceedsCapacity { capacity: N },
            ));
        }
        let k = self::gains(Field::K, gains.k, n, Rule::Positive, 0.0)?;
        let tau = self::gains(Field::Tau, gains.tau, n - 1, Rule::Positive, 0.0)?;
        derived(Field::Tau, &tau, n - 1, "1/tau", |t| 1.0 / t)?;
        let kb = match (kind, gains.kb) {
            (Kind::Blf, kb) => {
                let kb = self::gains(
                    Field::Kb,
                    required(Field::Kb, kb)?,
                    n,
                    Rule::Positive,
                    f64::INFINITY,
                )?;
                derived(Field::Kb, &kb, n, "kb^2", |v| v * v)?;
                kb
            }
            (_, Some(kb)) => self::gains(Field::Kb, kb, n, Rule::PositiveOrInf, f64::INFINITY)?,
            (_, None) => [f64::INFINITY; N],
        };
        let c = match kind {
            Kind::Blf => self::gains(
                Field::C,
                required(Field::C, gains.c)?,
                n,
                Rule::Positive,
                0.0,
            )?,
            Kind::Dsc | Kind::Integral => [0.0; N],
        };
        let ki = match kind {
            Kind::Integral => self::gains(
                Field::Ki,
                required(Field::Ki, gains.ki)?,
                n,
                Rule::NonNegative,
                0.0,
            )?,
            Kind::Dsc | Kind::Blf => [0.0; N],
        };
        Ok(Self {
            kind,
            order: n,
            feedforward: gains.feedforward,
            k,
            tau,
            kb,
            c,
            ki,
            state: State::default(),
        })
    }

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
    /// they are).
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
