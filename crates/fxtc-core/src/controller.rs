//! The controller: a validated law, its state in two slots, and persistence.
//!
//! [`Controller::update`] is the law as a pure function: `(config, state, inputs, dt) ->
//! (new state, output)`. [`Controller::step`] runs the same computation on the controller's
//! own state, writing into the second of two slots and making it current only on success, so
//! every error leaves the controller exactly as it was (transactional by construction). The
//! equations of one sample are in `docs/law.md` §8.

use crate::config::Config;
use crate::error::{ConfigError, StateError, StepError};
use crate::law::{Law, Tuning};
pub use crate::output::{StageTerms, StepOutput};
use crate::real::Real;
pub use crate::state::{Inputs, State};

/// The neuroadaptive fixed-time controller, sized at compile time: order capacity `N`, at
/// most `L` RBF nodes per stage, NN input dimension at most `D` (`D >= max(3, n + 2)`).
///
/// A controller is a plain value (`Copy`, `Send`, `Sync`, no heap): put it on the stack, in a
/// `static` cell, or in a struct of your own.
///
/// ```
/// use fxtc_core::{presets, Controller, Mode};
/// let mut ctrl = Controller::new(presets::example_a_config(Mode::Paper)?)?;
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
pub struct Controller<const N: usize, const L: usize, const D: usize, T: Real = f64> {
    law: Law<N, L, D, T>,
    /// Double buffer: `slots[cur]` holds the current state and the last output. A step
    /// reads that slot, writes the other one in place and flips `cur` only on success: no
    /// copy of state or output, and transactional. Entries a step never writes (those beyond
    /// the order) are kept equal in both slots.
    slots: [Slot<N, T>; 2],
    /// The slot holding the current state (0 or 1).
    cur: usize,
    /// Whether `slots[cur].out` is the output of a successful step.
    has_output: bool,
}

/// One buffer of a controller: a state and the output of the step that produced it.
#[derive(Clone, Copy, Debug)]
struct Slot<const N: usize, T: Real> {
    state: State<N, T>,
    out: StepOutput<N, T>,
}

/// Two controllers are equal when their configuration, state and last output are (the
/// scratch slot does not count).
impl<const N: usize, const L: usize, const D: usize, T: Real> PartialEq for Controller<N, L, D, T> {
    fn eq(&self, other: &Self) -> bool {
        self.law.config == other.law.config
            && self.state() == other.state()
            && self.last_output() == other.last_output()
    }
}

impl<const N: usize, const L: usize, const D: usize, T: Real> Controller<N, L, D, T> {
    /// Validates `config` (every rule of `docs/law.md` §15.1, see [`Config::validate`]) and builds the
    /// controller in its initial state. This is the only place the configuration is checked.
    ///
    /// # Errors
    /// The first broken rule, naming the field, the index and the value.
    pub fn new(config: Config<N, L, D, T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            law: Law::new(config),
            slots: [Slot {
                state: Self::initial_state_of(&config),
                out: StepOutput::empty(config.order),
            }; 2],
            cur: 0,
            has_output: false,
        })
    }

    fn initial_state_of(config: &Config<N, L, D, T>) -> State<N, T> {
        let mut theta_hat = [T::ZERO; N];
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
            s: [T::ZERO; N],
        }
    }

    /// The (validated) configuration.
    #[must_use]
    pub const fn config(&self) -> &Config<N, L, D, T> {
        &self.law.config
    }

    /// The constants of the step (for [`crate::bank::LawLane`]).
    pub(crate) const fn tuning(&self) -> Tuning<N, T> {
        self.law.tuning
    }

    /// The order `n`.
    #[must_use]
    pub const fn order(&self) -> usize {
        self.law.config.order
    }

    /// The current state.
    #[must_use]
    pub const fn state(&self) -> &State<N, T> {
        &self.current().state
    }

    /// The slot holding the current state.
    const fn current(&self) -> &Slot<N, T> {
        let [first, second] = &self.slots;
        if self.cur == 0 {
            first
        } else {
            second
        }
    }

    /// The state right after construction (uninitialised filters, `Theta_hat = theta0`).
    #[must_use]
    pub fn initial_state(&self) -> State<N, T> {
        Self::initial_state_of(&self.law.config)
    }

    /// Replaces the state (e.g. restoring a saved loop). Any values are accepted: a state
    /// that is not finite makes later steps return errors, never NaN.
    pub fn set_state(&mut self, state: State<N, T>) {
        for slot in &mut self.slots {
            slot.state = state;
        }
        self.has_output = false;
    }

    /// The output of the last successful step since construction or [`reset`](Self::reset).
    #[must_use]
    pub fn last_output(&self) -> Option<&StepOutput<N, T>> {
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
    pub fn export_state(&self, out: &mut [T]) -> Result<usize, StateError> {
        let n = self.law.config.order;
        let len = 2 * n;
        let Some(dst) = out.get_mut(..len) else {
            return Err(StateError::Length {
                expected: len,
                got: out.len(),
            });
        };
        let flag = [if self.state().initialized {
            T::ONE
        } else {
            T::ZERO
        }];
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
    pub fn import_state(&mut self, data: &[T]) -> Result<(), StateError> {
        let n = self.law.config.order;
        if data.len() != 2 * n {
            return Err(StateError::Length {
                expected: 2 * n,
                got: data.len(),
            });
        }
        if let Some((index, &value)) = data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StateError::NonFinite {
                index,
                value: value.to_f64(),
            });
        }
        let (flag, rest) = data.split_first().ok_or(StateError::Length {
            expected: 2 * n,
            got: 0,
        })?;
        let initialized = if *flag == T::ONE {
            true
        } else if *flag == T::ZERO {
            false
        } else {
            return Err(StateError::Flag {
                value: flag.to_f64(),
            });
        };
        let (theta, s) = rest.split_at(n.min(rest.len()));
        let mut state = State {
            initialized,
            theta_hat: [T::ZERO; N],
            s: [T::ZERO; N],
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
    /// * [`StepError::DtTooLarge`]: `2 r_i dt > 1`, which would take `Theta_hat_i` below 0;
    /// * [`StepError::BarrierViolation`]: `|z_i| >= kb_i` or `z_i` not finite;
    /// * [`StepError::NonFinite`]: overflow to a non-finite `varrho_i`, `Theta_hat_i`, `s_i`.
    pub fn update(
        &self,
        state: &State<N, T>,
        inputs: &Inputs<N, T>,
        dt: T,
    ) -> Result<(State<N, T>, StepOutput<N, T>), StepError> {
        let mut out = StepOutput::empty(self.law.config.order);
        let mut next = *state;
        self.law.tuning.update_into(
            &self.law.config.rbf,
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
        x: &[T],
        xd: T,
        xd_dot: T,
        xd_ddot: T,
        dt: T,
    ) -> Result<&StepOutput<N, T>, StepError> {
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
        law.tuning.update_into(
            &law.config.rbf,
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
        inputs: &Inputs<N, T>,
        dt: T,
    ) -> Result<&StepOutput<N, T>, StepError> {
        let x = inputs.leading(self.law.config.order);
        self.step(x, inputs.xd, inputs.xd_dot, inputs.xd_ddot, dt)
    }
}
