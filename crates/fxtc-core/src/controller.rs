//! The n-th order filtered backstepping controller (spec sections 0, 3, 6, 8, 9 and 15.2).
//!
//! Notation (1-based step `i` in the text, 0-based index `k = i - 1` in arrays):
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
        let mut arr = [0.0; N];
        for (d, s) in arr.iter_mut().zip(x) {
            *d = *s;
        }
        Ok(Self {
            x: arr,
            xd,
            xd_dot,
            xd_ddot,
        })
    }
}

/// Every term of step `i` of the law at the sampling instant `t_k` (for logging).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepTerms {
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

/// The result of one successful step: the control `u` and every term of every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<const N: usize> {
    /// The control `u = varrho_n`, to be held over `[t_k, t_k + dt)`.
    pub u: f64,
    /// The order `n` (how many entries of `terms` are meaningful).
    pub order: usize,
    /// Per-step terms, step `i` at index `i - 1`.
    pub terms: [StepTerms; N],
}

impl<const N: usize> StepOutput<N> {
    /// An output with every term zero.
    #[must_use]
    pub const fn empty(order: usize) -> Self {
        const ZERO: StepTerms = StepTerms {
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

    /// The `n` meaningful per-step terms.
    #[must_use]
    pub fn steps(&self) -> &[StepTerms] {
        self.terms.get(..self.order).unwrap_or(&self.terms)
    }
}

/// Constants of step `i` derived once from the configuration.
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
/// most `L` RBF nodes per step, NN input dimension at most `D` (`D >= max(3, n + 2)`).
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
/// assert_eq!(out.steps()[0].z, 0.2);
/// // A breach of a barrier is an error and changes nothing.
/// let before = *ctrl.state();
/// assert!(ctrl.step(&[0.9, 0.0], 0.0, 0.5, 0.0, 1e-3).is_err());
/// assert_eq!(*ctrl.state(), before);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Controller<const N: usize, const L: usize, const D: usize> {
    law: Law<N, L, D>,
    state: State<N>,
    /// Double buffer: a step writes into the slot that does not hold the last output and
    /// flips `last` only on success (no copy of the output, and transactional).
    outputs: [StepOutput<N>; 2],
    /// Slot of the last successful output, if any.
    last: Option<usize>,
}

/// Two controllers are equal when their configuration, state and last output are (the
/// scratch output slot does not count).
impl<const N: usize, const L: usize, const D: usize> PartialEq for Controller<N, L, D> {
    fn eq(&self, other: &Self) -> bool {
        self.law.config == other.law.config
            && self.state == other.state
            && self.last_output() == other.last_output()
    }
}

impl<const N: usize, const L: usize, const D: usize> Controller<N, L, D> {
    /// Validates `config` (every rule of spec 15.1, see [`Config::validate`]) and builds the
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
            state: Self::initial_state_of(&config),
            outputs: [StepOutput::empty(config.order); 2],
            last: None,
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
        &self.state
    }

    /// The state right after construction (uninitialised filters, `Theta_hat = theta0`).
    #[must_use]
    pub fn initial_state(&self) -> State<N> {
        Self::initial_state_of(&self.law.config)
    }

    /// Replaces the state (e.g. restoring a saved loop). Any values are accepted: a state
    /// that is not finite makes later steps return errors, never NaN.
    pub fn set_state(&mut self, state: State<N>) {
        self.state = state;
        self.last = None;
    }

    /// The output of the last successful step since construction or [`reset`](Self::reset).
    #[must_use]
    pub fn last_output(&self) -> Option<&StepOutput<N>> {
        self.last.and_then(|i| self.outputs.get(i))
    }

    /// Back to the state right after construction.
    pub fn reset(&mut self) {
        self.state = self.initial_state();
        self.last = None;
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
        let flag = [if self.state.initialized { 1.0 } else { 0.0 }];
        let src = flag
            .iter()
            .chain(self.state.theta_hat.iter().take(n))
            .chain(self.state.s.iter().take(n - 1));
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

    /// One sample of the law as a pure function of `state` (spec section 8): returns the new
    /// state and the output, or an error (spec 15.2) without touching anything.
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
        let next = self.law.update_into(state, inputs, dt, &mut out)?;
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
        let inputs = Inputs::new(self.law.config.order, x, xd, xd_dot, xd_ddot)?;
        self.step_inputs(&inputs, dt)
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
        let Self {
            law,
            state,
            outputs,
            last,
        } = self;
        // Write into the slot that does not hold the last output; flip only on success.
        let [first, second] = outputs;
        let (slot, scratch) = if *last == Some(0) {
            (1, second)
        } else {
            (0, first)
        };
        *state = law.update_into(state, inputs, dt, scratch)?;
        *last = Some(slot);
        Ok(scratch)
    }
}

impl<const N: usize, const L: usize, const D: usize> Law<N, L, D> {
    /// `Controller::update` writing the output into `out`. On error `out` holds partial
    /// results and must be discarded; the returned state is the only other effect.
    fn update_into(
        &self,
        state: &State<N>,
        inputs: &Inputs<N>,
        dt: f64,
        out: &mut StepOutput<N>,
    ) -> Result<State<N>, StepError> {
        // Two monomorphised copies: on the (usual) initialised path `z_i = x_i - s_i` does
        // not depend on `varrho_{i-1}`, so the barrier and power terms of every step can be
        // evaluated while the chain `P_1 -> varrho_1 -> s_2_dot -> P_2 -> ...` is in flight.
        if state.initialized {
            self.update_impl::<false>(state, inputs, dt, out)
        } else {
            self.update_impl::<true>(state, inputs, dt, out)
        }
    }

    /// The law; `FIRST` selects the first call (`s_i := varrho_{i-1}`).
    #[inline(always)]
    fn update_impl<const FIRST: bool>(
        &self,
        state: &State<N>,
        inputs: &Inputs<N>,
        dt: f64,
        out: &mut StepOutput<N>,
    ) -> Result<State<N>, StepError> {
        let cfg = &self.config;
        let n = cfg.order;
        for (i, &v) in inputs.x.iter().enumerate().take(n) {
            if !v.is_finite() {
                return Err(StepError::NonFiniteInput {
                    input: Input::X(i),
                    value: v,
                });
            }
        }
        for (input, v) in [
            (Input::Xd, inputs.xd),
            (Input::XdDot, inputs.xd_dot),
            (Input::XdDdot, inputs.xd_ddot),
        ] {
            if !v.is_finite() {
                return Err(StepError::NonFiniteInput { input, value: v });
            }
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidDt { dt });
        }

        let compensated = cfg.mode == Mode::Compensated;
        let mut next = State {
            initialized: true,
            theta_hat: state.theta_hat,
            s: state.s,
        };
        out.order = n;
        let mut zin = SVector::<f64, D>::zeros();
        // Quantities of step i-1 used by step i.
        let (mut xi_prev, mut varrho_prev) = (0.0, 0.0);

        let steps = self
            .params
            .iter()
            .zip(cfg.rbf.iter())
            .zip(out.terms.iter_mut())
            .zip(state.theta_hat.iter().zip(next.theta_hat.iter_mut()))
            .zip(inputs.x.iter())
            .take(n)
            .enumerate();
        for (k, ((((sp, net), t), (&th, th_next)), &x_k)) in steps {
            let index = k + 1;
            // Error surface, filter quantities and NN input of step i.
            let (z, w, s, s_dot) = if k == 0 {
                (x_k - inputs.xd, 0.0, 0.0, 0.0)
            } else {
                let s = match state.s.get(k - 1) {
                    Some(&s) if !FIRST => s,
                    _ => varrho_prev, // s_i(0) = varrho_{i-1}(0)
                };
                let w = s - varrho_prev;
                let s_dot = filter::s_dot(s, varrho_prev, sp.inv_tau);
                (x_k - s, w, s, s_dot)
            };
            let ydot = if k == 0 { inputs.xd_dot } else { s_dot };
            let bar = Barrier::new(z, sp.kb).ok_or(StepError::BarrierViolation {
                index,
                z,
                kb: sp.kb,
            })?;
            // Independent of P_i: issued before the RBF sum (see update_into).
            let (pa, pb) = fixed_time_powers(z, &bar, cfg.alpha, self.beta_exp);

            if k == 0 {
                for (dst, src) in zin.iter_mut().zip([x_k, inputs.xd, inputs.xd_dot]) {
                    *dst = src;
                }
            } else {
                let tail = [s, s_dot];
                let prefix = inputs.x.iter().take(k + 1).chain(tail.iter());
                for (dst, src) in zin.iter_mut().zip(prefix) {
                    *dst = *src;
                }
            }
            let p = net.p(&zin);

            let fixed_time_alpha = -sp.c1 * pa;
            let fixed_time_beta = -sp.c2 * pb;
            // (D_i / D_{i-1}) z_{i-1} = D_i xi_{i-1}: no division.
            let coupling = if k == 0 { 0.0 } else { -bar.d * xi_prev };
            let nn = -sp.nn_gain * th * bar.xi * p;
            let robust = -sp.robust_gain * bar.xi;
            let compensation = if compensated {
                if index < n {
                    ydot - 0.5 * bar.xi
                } else {
                    ydot
                }
            } else {
                0.0
            };
            let varrho = fixed_time_alpha + fixed_time_beta + coupling + nn + robust + compensation;
            if !varrho.is_finite() {
                return Err(StepError::NonFinite {
                    quantity: Quantity::Varrho,
                    index,
                });
            }

            let theta_hat_dot = adaptive::theta_hat_dot(sp.adapt_gain, sp.leak, bar.xi, p, th);
            let th_new = adaptive::euler(th, theta_hat_dot, dt);
            if !th_new.is_finite() {
                return Err(StepError::NonFinite {
                    quantity: Quantity::ThetaHat,
                    index,
                });
            }
            *th_next = th_new;
            if k > 0 {
                let s_new = filter::advance(s, varrho_prev, sp.inv_tau, dt);
                if !s_new.is_finite() {
                    return Err(StepError::NonFinite {
                        quantity: Quantity::FilterState,
                        index,
                    });
                }
                if let Some(slot) = next.s.get_mut(k - 1) {
                    *slot = s_new;
                }
            }

            *t = StepTerms {
                z,
                varrho,
                xi: bar.xi,
                d: bar.d,
                p,
                w,
                s,
                s_dot,
                ydot,
                barrier_margin: sp.kb - z.abs(),
                theta_hat: th,
                theta_hat_dot,
                fixed_time_alpha,
                fixed_time_beta,
                coupling,
                nn,
                robust,
                compensation,
            };
            xi_prev = bar.xi;
            varrho_prev = varrho;
        }
        out.u = varrho_prev;
        Ok(next)
    }
}
