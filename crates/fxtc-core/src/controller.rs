//! The n-th order filtered backstepping controller (see `docs/law.md` §0, §3, §6, §8, §9 and §15.2).
//!
//! Notation (1-based stage `i` in the text, 0-based index `k = i - 1` in arrays):
//!
//! ```text
//! z_1 = x_1 - xd                    Z_1 = [x_1, xd, xd_dot]             ydot_1 = xd_dot
//! w_i = s_i - varrho_{i-1}          s_i_dot = -w_i / tau_i
//! z_i = x_i - s_i                   Z_i = [x_1..x_i, s_i, s_i_dot]      ydot_i = s_i_dot
//! varrho_i = - c_i1 sgn(z_i)|z_i|^alpha D_i^{(1-alpha)/2}
//!            - c_i2 sgn(z_i)|z_i|^{2beta-1} D_i^{1-beta}
//!            - [i>=2] (D_i/D_{i-1}) z_{i-1}
//!            - (b Theta_hat_i/(2 a_i^2)) xi_i P_i(Z_i)
//!            - b c_i3 xi_i
//!            [+ ydot_i - [i<n] xi_i/2     "compensated" mode only]
//! u = varrho_n
//! Theta_hat_i <- Theta_hat_i + dt ((gamma_i/(2 a_i^2)) xi_i^2 P_i - 2 r_i Theta_hat_i)
//! s_i <- varrho_{i-1} + (s_i - varrho_{i-1}) exp(-dt/tau_i)
//! ```
//!
//! The law is a pure function, [`Controller::update`]: `(config, state, inputs, dt) ->
//! (new state, output)`. [`Controller::step`] calls it on the controller's own state and
//! commits the new state only on success, so every error leaves the controller exactly as it
//! was (transactional by construction).

use nalgebra::SVector;

use crate::adaptive;
use crate::barrier::{fixed_time_powers, Barrier, Exponent};
use crate::config::{Config, Mode};
use crate::error::{ConfigError, Input, Quantity, StateError, StepError};
use crate::filter;
use crate::math;
use crate::rbf::Rbf;

/// The controller's evolving state: everything `update` reads besides the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize> {
    /// Whether the filters have been initialised (`s_i(0) = varrho_{i-1}(0)` at the first call).
    pub initialized: bool,
    /// `Theta_hat_1..Theta_hat_n`.
    pub theta_hat: [f64; N],
    /// Filter states `s_2..s_n` (index `j` is `s_{j+2}`; the last entry is unused).
    pub s: [f64; N],
}

/// The inputs of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs<const N: usize> {
    /// Measured state `x_1..x_n` (entries beyond the order are ignored).
    pub x: [f64; N],
    /// Reference `xd(t_k)`.
    pub xd: f64,
    /// Reference velocity `xd_dot(t_k)`.
    pub xd_dot: f64,
    /// Reference acceleration `xd_ddot(t_k)` (accepted, checked, unused by the law).
    pub xd_ddot: f64,
}

impl<const N: usize> Inputs<N> {
    /// Inputs from a slice `x` of exactly `order` entries.
    ///
    /// # Errors
    /// [`StepError::InputLength`] if `x.len() != order` or `order > N`.
    pub fn new(
        order: usize,
        x: &[f64],
        xd: f64,
        xd_dot: f64,
        xd_ddot: f64,
    ) -> Result<Self, StepError> {
        if x.len() != order || order > N {
            return Err(StepError::InputLength {
                expected: order,
                got: x.len(),
            });
        }
        Ok(Self::from_slice(x, xd, xd_dot, xd_ddot))
    }

    /// The first `n` entries of `x` (all of them if `n > N`).
    fn leading(&self, n: usize) -> &[f64] {
        self.x.get(..n).unwrap_or(&self.x)
    }

    /// Inputs from a slice of at most `N` entries (later entries are ignored, missing ones
    /// are 0); lengths are checked by the callers.
    #[inline]
    fn from_slice(x: &[f64], xd: f64, xd_dot: f64, xd_ddot: f64) -> Self {
        // Element by element: for small `N` this is a few moves, where a copy loop would
        // become a `memcpy` call.
        let arr = core::array::from_fn(|i| x.get(i).copied().unwrap_or(0.0));
        Self {
            x: arr,
            xd,
            xd_dot,
            xd_ddot,
        }
    }
}

/// Every term of stage `i` of the law at the sampling instant `t_k` (for logging).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StageTerms {
    /// Error surface `z_i`.
    pub z: f64,
    /// Virtual control `varrho_i` (for `i = n`, the control `u`).
    pub varrho: f64,
    /// `xi_i = z_i / D_i`.
    pub xi: f64,
    /// `D_i = kb_i^2 - z_i^2`.
    pub d: f64,
    /// `P_i = Phi_i(Z_i)^T Phi_i(Z_i)`.
    pub p: f64,
    /// Filter error `w_i = s_i - varrho_{i-1}` (0 for `i = 1`).
    pub w: f64,
    /// Filter state `s_i(t_k)` used in this step (0 for `i = 1`).
    pub s: f64,
    /// `s_i_dot(t_k)` (0 for `i = 1`).
    pub s_dot: f64,
    /// `ydot_i`: `xd_dot` for `i = 1`, `s_i_dot` otherwise.
    pub ydot: f64,
    /// Barrier margin `kb_i - |z_i|` (> 0).
    pub barrier_margin: f64,
    /// `Theta_hat_i(t_k)` used in this step (the state holds the updated value).
    pub theta_hat: f64,
    /// `Theta_hat_i_dot(t_k)`.
    pub theta_hat_dot: f64,
    /// `-c_i1 sgn(z)|z|^alpha D^{(1-alpha)/2}`.
    pub fixed_time_alpha: f64,
    /// `-c_i2 sgn(z)|z|^{2beta-1} D^{1-beta}`.
    pub fixed_time_beta: f64,
    /// `-(D_i/D_{i-1}) z_{i-1}` (0 for `i = 1`).
    pub coupling: f64,
    /// NN damping term `-(b Theta_hat_i/(2 a_i^2)) xi_i P_i`.
    pub nn: f64,
    /// Robust term `-b c_i3 xi_i`.
    pub robust: f64,
    /// Compensation `ydot_i - [i<n] xi_i/2` (0 in paper mode).
    pub compensation: f64,
}

/// The result of one successful step: the control `u` and every term of every stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<const N: usize> {
    /// The control `u = varrho_n`, to be held over `[t_k, t_k + dt)`.
    pub u: f64,
    /// The order `n` (how many entries of `terms` are meaningful).
    pub order: usize,
    /// Per-stage terms, stage `i` at index `i - 1`.
    pub terms: [StageTerms; N],
}

impl<const N: usize> StepOutput<N> {
    /// An output with every term zero.
    #[must_use]
    pub const fn empty(order: usize) -> Self {
        const ZERO: StageTerms = StageTerms {
            z: 0.0,
            varrho: 0.0,
            xi: 0.0,
            d: 0.0,
            p: 0.0,
            w: 0.0,
            s: 0.0,
            s_dot: 0.0,
            ydot: 0.0,
            barrier_margin: 0.0,
            theta_hat: 0.0,
            theta_hat_dot: 0.0,
            fixed_time_alpha: 0.0,
            fixed_time_beta: 0.0,
            coupling: 0.0,
            nn: 0.0,
            robust: 0.0,
            compensation: 0.0,
        };
        Self {
            u: 0.0,
            order,
            terms: [ZERO; N],
        }
    }

    /// The `n` meaningful per-stage terms.
    #[must_use]
    pub fn stages(&self) -> &[StageTerms] {
        self.terms.get(..self.order).unwrap_or(&self.terms)
    }
}

/// Constants of stage `i` derived once from the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct StepParams {
    kb: f64,
    c1: f64,
    c2: f64,
    /// `b c_i3`.
    robust_gain: f64,
    /// `b / (2 a_i^2)`.
    nn_gain: f64,
    /// `gamma_i / (2 a_i^2)`.
    adapt_gain: f64,
    /// `2 r_i`.
    leak: f64,
    /// `1 / tau_i` of the filter producing `s_i` (unused for `i = 1`).
    inv_tau: f64,
}

/// The immutable part of a controller: the validated configuration and the constants
/// derived from it.
#[derive(Clone, Copy, Debug)]
struct Law<const N: usize, const L: usize, const D: usize> {
    config: Config<N, L, D>,
    params: [StepParams; N],
    beta_exp: Exponent,
}

/// The neuroadaptive fixed-time controller, sized at compile time: order capacity `N`, at
/// most `L` RBF nodes per stage, NN input dimension at most `D` (`D >= max(3, n + 2)`).
///
/// A controller is a plain value (`Copy`, `Send`, `Sync`, no heap): put it on the stack, in a
/// `static` cell, or in a struct of your own.
///
/// ```
/// use fxtc_core::{presets, Controller, Mode};
/// let mut ctrl = Controller::new(presets::example_a(Mode::Paper)?)?;
/// // First sample of Example A: x(0) = [0.2, -0.3], xd = 0.5 sin t at t = 0.
/// let out = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)?;
/// assert!((out.u - (-23.29451550453554)).abs() < 1e-9);
/// assert_eq!(out.stages()[0].z, 0.2);
/// // A breach of a barrier is an error and changes nothing.
/// let before = *ctrl.state();
/// assert!(ctrl.step(&[0.9, 0.0], 0.0, 0.5, 0.0, 1e-3).is_err());
/// assert_eq!(*ctrl.state(), before);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Controller<const N: usize, const L: usize, const D: usize> {
    law: Law<N, L, D>,
    /// Double buffer: `slots[cur]` holds the current state and the last output. A step
    /// reads that slot, writes the other one in place and flips `cur` only on success: no
    /// copy of state or output, and transactional. Entries a step never writes (those beyond
    /// the order) are kept equal in both slots.
    slots: [Slot<N>; 2],
    /// The slot holding the current state (0 or 1).
    cur: usize,
    /// Whether `slots[cur].out` is the output of a successful step.
    has_output: bool,
}

/// One buffer of a controller: a state and the output of the step that produced it.
#[derive(Clone, Copy, Debug)]
struct Slot<const N: usize> {
    state: State<N>,
    out: StepOutput<N>,
}

/// Two controllers are equal when their configuration, state and last output are (the
/// scratch slot does not count).
impl<const N: usize, const L: usize, const D: usize> PartialEq for Controller<N, L, D> {
    fn eq(&self, other: &Self) -> bool {
        self.law.config == other.law.config
            && self.state() == other.state()
            && self.last_output() == other.last_output()
    }
}

impl<const N: usize, const L: usize, const D: usize> Controller<N, L, D> {
    /// Validates `config` (every rule of `docs/law.md` §15.1, see [`Config::validate`]) and builds the
    /// controller in its initial state. This is the only place the configuration is checked.
    ///
    /// # Errors
    /// The first broken rule, naming the field, the index and the value.
    pub fn new(config: Config<N, L, D>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut params = [StepParams::default(); N];
        for (k, p) in params.iter_mut().enumerate().take(config.order) {
            let get = |arr: &[f64; N], j: usize| arr.get(j).copied().unwrap_or(0.0);
            let a = get(&config.a, k);
            *p = StepParams {
                kb: get(&config.kb, k),
                c1: get(&config.c1, k),
                c2: get(&config.c2, k),
                robust_gain: config.b * get(&config.c3, k),
                nn_gain: config.b / (2.0 * a * a),
                adapt_gain: get(&config.gamma, k) / (2.0 * a * a),
                leak: 2.0 * get(&config.r, k),
                inv_tau: if k == 0 {
                    0.0
                } else {
                    1.0 / get(&config.tau, k - 1)
                },
            };
        }
        Ok(Self {
            law: Law {
                config,
                params,
                beta_exp: Exponent::new(2.0 * config.beta - 1.0),
            },
            slots: [Slot {
                state: Self::initial_state_of(&config),
                out: StepOutput::empty(config.order),
            }; 2],
            cur: 0,
            has_output: false,
        })
    }

    fn initial_state_of(config: &Config<N, L, D>) -> State<N> {
        let mut theta_hat = [0.0; N];
        for (d, s) in theta_hat
            .iter_mut()
            .zip(config.theta0.iter())
            .take(config.order)
        {
            *d = *s;
        }
        State {
            initialized: false,
            theta_hat,
            s: [0.0; N],
        }
    }

    /// The (validated) configuration.
    #[must_use]
    pub const fn config(&self) -> &Config<N, L, D> {
        &self.law.config
    }

    /// The order `n`.
    #[must_use]
    pub const fn order(&self) -> usize {
        self.law.config.order
    }

    /// The current state.
    #[must_use]
    pub const fn state(&self) -> &State<N> {
        &self.current().state
    }

    /// The slot holding the current state.
    const fn current(&self) -> &Slot<N> {
        let [first, second] = &self.slots;
        if self.cur == 0 {
            first
        } else {
            second
        }
    }

    /// The state right after construction (uninitialised filters, `Theta_hat = theta0`).
    #[must_use]
    pub fn initial_state(&self) -> State<N> {
        Self::initial_state_of(&self.law.config)
    }

    /// Replaces the state (e.g. restoring a saved loop). Any values are accepted: a state
    /// that is not finite makes later steps return errors, never NaN.
    pub fn set_state(&mut self, state: State<N>) {
        for slot in &mut self.slots {
            slot.state = state;
        }
        self.has_output = false;
    }

    /// The output of the last successful step since construction or [`reset`](Self::reset).
    #[must_use]
    pub fn last_output(&self) -> Option<&StepOutput<N>> {
        self.has_output.then(|| &self.current().out)
    }

    /// Back to the state right after construction.
    pub fn reset(&mut self) {
        self.set_state(self.initial_state());
    }

    /// Length of the plain state vector: `2 n` (flag, `n` estimates, `n - 1` filter states).
    #[must_use]
    pub const fn state_len(&self) -> usize {
        2 * self.law.config.order
    }

    /// Writes the state as a plain vector `[initialised (0/1), Theta_hat_1..n, s_2..s_n]`
    /// into `out` (at least [`state_len`](Self::state_len) long) and returns the length used.
    ///
    /// # Errors
    /// [`StateError::Length`] if `out` is too short.
    pub fn export_state(&self, out: &mut [f64]) -> Result<usize, StateError> {
        let n = self.law.config.order;
        let len = 2 * n;
        let Some(dst) = out.get_mut(..len) else {
            return Err(StateError::Length {
                expected: len,
                got: out.len(),
            });
        };
        let flag = [if self.state().initialized { 1.0 } else { 0.0 }];
        let src = flag
            .iter()
            .chain(self.state().theta_hat.iter().take(n))
            .chain(self.state().s.iter().take(n - 1));
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
        Ok(len)
    }

    /// Reads a state written by [`export_state`](Self::export_state). Checked: exact length,
    /// finite entries, flag 0 or 1. On error nothing changes.
    ///
    /// # Errors
    /// [`StateError`] naming the bad entry.
    pub fn import_state(&mut self, data: &[f64]) -> Result<(), StateError> {
        let n = self.law.config.order;
        if data.len() != 2 * n {
            return Err(StateError::Length {
                expected: 2 * n,
                got: data.len(),
            });
        }
        if let Some((index, &value)) = data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StateError::NonFinite { index, value });
        }
        let (flag, rest) = data.split_first().ok_or(StateError::Length {
            expected: 2 * n,
            got: 0,
        })?;
        let initialized = if *flag == 1.0 {
            true
        } else if *flag == 0.0 {
            false
        } else {
            return Err(StateError::Flag { value: *flag });
        };
        let (theta, s) = rest.split_at(n.min(rest.len()));
        let mut state = State {
            initialized,
            theta_hat: [0.0; N],
            s: [0.0; N],
        };
        for (d, v) in state.theta_hat.iter_mut().zip(theta) {
            *d = *v;
        }
        for (d, v) in state.s.iter_mut().zip(s) {
            *d = *v;
        }
        self.set_state(state);
        Ok(())
    }

    /// One sample of the law as a pure function of `state` (see `docs/law.md` §8): returns the new
    /// state and the output, or an error (see `docs/law.md` §15.2) without touching anything.
    ///
    /// # Errors
    /// * [`StepError::NonFiniteInput`], [`StepError::InvalidDt`]: bad inputs;
    /// * [`StepError::BarrierViolation`]: `|z_i| >= kb_i` or `z_i` not finite;
    /// * [`StepError::NonFinite`]: overflow to a non-finite `varrho_i`, `Theta_hat_i`, `s_i`.
    pub fn update(
        &self,
        state: &State<N>,
        inputs: &Inputs<N>,
        dt: f64,
    ) -> Result<(State<N>, StepOutput<N>), StepError> {
        let mut out = StepOutput::empty(self.law.config.order);
        let mut next = *state;
        self.law.update_into(
            state,
            inputs.leading(self.law.config.order),
            inputs.xd,
            inputs.xd_dot,
            inputs.xd_ddot,
            dt,
            &mut out,
            &mut next,
        )?;
        Ok((next, out))
    }

    /// One sample: [`update`](Self::update) on the controller's own state, committed only on
    /// success. `x` must have exactly `n` entries.
    ///
    /// # Errors
    /// [`StepError::InputLength`] and every error of [`update`](Self::update); the state is
    /// then unchanged.
    pub fn step(
        &mut self,
        x: &[f64],
        xd: f64,
        xd_dot: f64,
        xd_ddot: f64,
        dt: f64,
    ) -> Result<&StepOutput<N>, StepError> {
        let order = self.law.config.order;
        if x.len() != order {
            return Err(StepError::InputLength {
                expected: order,
                got: x.len(),
            });
        }
        // The inputs stay in registers and the caller's slice (no copy into an `Inputs`),
        // and the state is written in place into the scratch slot: nothing is stored by one
        // side of a call and reloaded by the other.
        let Self {
            law,
            slots,
            cur,
            has_output,
        } = self;
        // Read the current slot, write the other one; flip only on success.
        let [first, second] = slots;
        let (src, dst, other) = if *cur == 0 {
            (&*first, second, 1)
        } else {
            (&*second, first, 0)
        };
        law.update_into(
            &src.state,
            x,
            xd,
            xd_dot,
            xd_ddot,
            dt,
            &mut dst.out,
            &mut dst.state,
        )?;
        *cur = other;
        *has_output = true;
        Ok(&dst.out)
    }

    /// [`step`](Self::step) with prepared [`Inputs`].
    ///
    /// # Errors
    /// As [`update`](Self::update); the state is then unchanged.
    pub fn step_inputs(
        &mut self,
        inputs: &Inputs<N>,
        dt: f64,
    ) -> Result<&StepOutput<N>, StepError> {
        let x = inputs.leading(self.law.config.order);
        self.step(x, inputs.xd, inputs.xd_dot, inputs.xd_ddot, dt)
    }
}

impl<const N: usize, const L: usize, const D: usize> Law<N, L, D> {
    /// `Controller::update` writing the output into `out` and the new state into `next`,
    /// which must hold a copy of `state` on entry (only the entries of the order are
    /// written). On error both hold partial results and must be discarded.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn update_into(
        &self,
        state: &State<N>,
        x: &[f64],
        xd: f64,
        xd_dot: f64,
        xd_ddot: f64,
        dt: f64,
        out: &mut StepOutput<N>,
        next: &mut State<N>,
    ) -> Result<(), StepError> {
        let i = Sample {
            x,
            xd,
            xd_dot,
            xd_ddot,
        };
        // Eight monomorphised copies, so that no branch on these three facts is left inside
        // the law:
        // * initialised or first call: on the (usual) initialised path `z_i = x_i - s_i`
        //   does not depend on `varrho_{i-1}`, so the barrier and power terms of every stage
        //   can overlap with the chain `P_1 -> varrho_1 -> s_2_dot -> P_2 -> ...`;
        // * `order == N` (`Controller<2, ..>` for a second-order plant, and the binding's
        //   per-order types): the loop bound is a constant and the stages are unrolled;
        // * the mode.
        let comp = self.config.mode == Mode::Compensated;
        match (state.initialized, self.config.order == N, comp) {
            (true, true, false) => self.update_impl::<false, true, false>(state, i, dt, out, next),
            (true, false, false) => {
                self.update_impl::<false, false, false>(state, i, dt, out, next)
            }
            (false, true, false) => self.update_impl::<true, true, false>(state, i, dt, out, next),
            (false, false, false) => {
                self.update_impl::<true, false, false>(state, i, dt, out, next)
            }
            (true, true, true) => self.update_impl::<false, true, true>(state, i, dt, out, next),
            (true, false, true) => self.update_impl::<false, false, true>(state, i, dt, out, next),
            (false, true, true) => self.update_impl::<true, true, true>(state, i, dt, out, next),
            (false, false, true) => self.update_impl::<true, false, true>(state, i, dt, out, next),
        }
    }

    /// The law; `FIRST` selects the first call (`s_i := varrho_{i-1}`), `FULL` asserts
    /// `order == N`. Stage 1 is written out before the loop over stages `2..n`, so neither has
    /// a branch on the stage index.
    #[inline(always)]
    fn update_impl<const FIRST: bool, const FULL: bool, const COMP: bool>(
        &self,
        state: &State<N>,
        inputs: Sample<'_>,
        dt: f64,
        out: &mut StepOutput<N>,
        next: &mut State<N>,
    ) -> Result<(), StepError> {
        let cfg = &self.config;
        let n = if FULL { N } else { cfg.order };
        // A slice of exactly `n` entries (callers guarantee it; with `FULL` the compiler then
        // knows every index below is in bounds).
        let Some(x) = inputs.x.get(..n) else {
            return Err(StepError::InputLength {
                expected: n,
                got: inputs.x.len(),
            });
        };
        check_inputs(x, &inputs, dt)?;

        next.initialized = true;
        out.order = n;
        let mut zin = SVector::<f64, D>::zeros();

        // Stage 1: z_1 = x_1 - xd, Z_1 = [x_1, xd, xd_dot], ydot_1 = xd_dot.
        let (Some(sp), Some(net), Some(t), Some(&th), Some(th_next), Some(&x1)) = (
            self.params.first(),
            cfg.rbf.first(),
            out.terms.first_mut(),
            state.theta_hat.first(),
            next.theta_hat.first_mut(),
            x.first(),
        ) else {
            // Unreachable: a validated configuration has order >= 1.
            return Ok(());
        };
        let z = x1 - inputs.xd;
        for (dst, src) in zin.iter_mut().zip([x1, inputs.xd, inputs.xd_dot]) {
            *dst = src;
        }
        let pre = Surface {
            z,
            w: 0.0,
            s: 0.0,
            s_dot: 0.0,
            ydot: inputs.xd_dot,
            s_new: 0.0,
        };
        let (mut xi_prev, mut varrho_prev) =
            self.step_term::<false, COMP>(1, n, sp, net, &zin, &pre, 0.0, th, th_next, dt, t)?;

        // Stages i = 2..n (k = i - 1). Indexed, so that with `FULL` and a small `N` the loop
        // is unrolled with constant indices (no bounds checks remain: `k < N`).
        for k in 1..n {
            let index = k + 1;
            let (
                Some(sp),
                Some(net),
                Some(t),
                Some(&th),
                Some(th_next),
                Some(&x_k),
                Some(&s_old),
                Some(s_next),
            ) = (
                self.params.get(k),
                cfg.rbf.get(k),
                out.terms.get_mut(k),
                state.theta_hat.get(k),
                next.theta_hat.get_mut(k),
                x.get(k),
                state.s.get(k - 1),
                next.s.get_mut(k - 1),
            )
            else {
                break; // unreachable: n <= N
            };
            // s_i(0) = varrho_{i-1}(0) at the first call.
            let s = if FIRST { varrho_prev } else { s_old };
            let w = s - varrho_prev;
            let s_dot = filter::s_dot(s, varrho_prev, sp.inv_tau);
            let pre = Surface {
                z: x_k - s,
                w,
                s,
                s_dot,
                ydot: s_dot,
                s_new: filter::advance(s, varrho_prev, sp.inv_tau, dt),
            };
            let tail = [s, s_dot];
            let prefix = x.iter().take(k + 1).chain(tail.iter());
            for (dst, src) in zin.iter_mut().zip(prefix) {
                *dst = *src;
            }
            let (xi, varrho) = self.step_term::<true, COMP>(
                index, n, sp, net, &zin, &pre, xi_prev, th, th_next, dt, t,
            )?;
            *s_next = pre.s_new;
            xi_prev = xi;
            varrho_prev = varrho;
        }
        out.u = varrho_prev;
        Ok(())
    }

    /// Stage `index` of the law given its error surface and NN input: writes the terms to `t`
    /// and `Theta_hat_i(t_k + dt)` to `th_next`, and returns `(xi_i, varrho_i)`. `COUPLED` is
    /// `index >= 2` (the term `-(D_i/D_{i-1}) z_{i-1}`).
    ///
    /// Not inlined, on purpose: one copy of a stage's code serves every stage and every copy of
    /// `update_impl`. Inlined, the hot path was several times larger and ran 25-30 % slower in
    /// some binaries than in others for the same instructions (`docs/benchmarks.md`).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn step_term<const COUPLED: bool, const COMP: bool>(
        &self,
        index: usize,
        n: usize,
        sp: &StepParams,
        net: &Rbf<L, D>,
        zin: &SVector<f64, D>,
        pre: &Surface,
        xi_prev: f64,
        th: f64,
        th_next: &mut f64,
        dt: f64,
        t: &mut StageTerms,
    ) -> Result<(f64, f64), StepError> {
        let z = pre.z;
        let bar = Barrier::new_for_valid_kb(z, sp.kb).ok_or(StepError::BarrierViolation {
            index,
            z,
            kb: sp.kb,
        })?;
        // Every term that does not depend on P_i is computed, and stored, before the RBF sum:
        // the stores need not wait for (nor be kept alive across) its `exp` calls, and the
        // powers overlap with the chain P_1 -> varrho_1 -> s_2_dot -> P_2 (see update_into).
        // On error `t` holds partial results, which the callers discard.
        t.z = z;
        t.xi = bar.xi;
        t.d = bar.d;
        t.w = pre.w;
        t.s = pre.s;
        t.s_dot = pre.s_dot;
        t.ydot = pre.ydot;
        t.barrier_margin = sp.kb - z.abs();
        t.theta_hat = th;
        let p = net.p(zin);
        let (pa, pb) = fixed_time_powers(z, &bar, self.config.alpha, self.beta_exp);
        let fixed_time_alpha = -sp.c1 * pa;
        let fixed_time_beta = -sp.c2 * pb;
        // (D_i / D_{i-1}) z_{i-1} = D_i xi_{i-1}: no division.
        let coupling = if COUPLED { -bar.d * xi_prev } else { 0.0 };
        let robust = -sp.robust_gain * bar.xi;
        let compensation = if COMP {
            if index < n {
                pre.ydot - 0.5 * bar.xi
            } else {
                pre.ydot
            }
        } else {
            0.0
        };
        t.fixed_time_alpha = fixed_time_alpha;
        t.fixed_time_beta = fixed_time_beta;
        t.coupling = coupling;
        t.robust = robust;
        t.compensation = compensation;

        let nn = -sp.nn_gain * th * bar.xi * p;
        let varrho = fixed_time_alpha + fixed_time_beta + coupling + nn + robust + compensation;
        let theta_hat_dot = adaptive::theta_hat_dot(sp.adapt_gain, sp.leak, bar.xi, p, th);
        let th_new = adaptive::euler(th, theta_hat_dot, dt);
        // One test for the three results (`s_new` is 0 for stage 1); the culprit, in the
        // order varrho_i, Theta_hat_i, s_i, is found only on failure.
        if !math::all_finite([varrho, th_new, pre.s_new]) {
            let quantity = if !varrho.is_finite() {
                Quantity::Varrho
            } else if !th_new.is_finite() {
                Quantity::ThetaHat
            } else {
                Quantity::FilterState
            };
            return Err(StepError::NonFinite { quantity, index });
        }
        *th_next = th_new;
        t.p = p;
        t.nn = nn;
        t.varrho = varrho;
        t.theta_hat_dot = theta_hat_dot;
        Ok((bar.xi, varrho))
    }
}

/// The inputs of one sample inside the law: `x` has exactly `n` entries.
#[derive(Clone, Copy)]
struct Sample<'a> {
    x: &'a [f64],
    xd: f64,
    xd_dot: f64,
    xd_ddot: f64,
}

/// Error surface and filter quantities of one stage at `t_k`.
#[derive(Clone, Copy)]
struct Surface {
    z: f64,
    w: f64,
    s: f64,
    s_dot: f64,
    ydot: f64,
    /// `s_i(t_k + dt)` (0 for stage 1, which has no filter).
    s_new: f64,
}

/// The `docs/law.md` §15.2 input checks: finite `x_1..x_n`, `xd`, `xd_dot`, `xd_ddot`; `dt` finite and `> 0`.
/// One combined test on the usual path; the offending input is located only on failure.
#[inline(always)]
fn check_inputs(x: &[f64], inputs: &Sample<'_>, dt: f64) -> Result<(), StepError> {
    if math::all_finite_slice(x)
        & math::all_finite([inputs.xd, inputs.xd_dot, inputs.xd_ddot, dt])
        & (dt > 0.0)
    {
        return Ok(());
    }
    locate_input_error(x, [inputs.xd, inputs.xd_dot, inputs.xd_ddot], dt)
}

/// The first bad input, in the order `x_1..x_n, xd, xd_dot, xd_ddot, dt`.
#[cold]
#[inline(never)]
fn locate_input_error(x: &[f64], reference: [f64; 3], dt: f64) -> Result<(), StepError> {
    for (i, &v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(StepError::NonFiniteInput {
                input: Input::X(i),
                value: v,
            });
        }
    }
    for (input, v) in [Input::Xd, Input::XdDot, Input::XdDdot]
        .into_iter()
        .zip(reference)
    {
        if !v.is_finite() {
            return Err(StepError::NonFiniteInput { input, value: v });
        }
    }
    Err(StepError::InvalidDt { dt })
}
