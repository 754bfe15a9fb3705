//! # fxtc-core
//!
//! The neuroadaptive fixed-time barrier backstepping law for full-state-constrained
//! strict-feedback systems with actuator faults ("Neuroadaptive fixed-time control for
//! full-state constrained strict-feedback nonlinear systems with actuator faults",
//! Engineering Letters 32(3), 2024). The law, its notation, every parameter and the choices
//! made where the paper is ambiguous are written out in the project's [`docs/law.md`][law];
//! references below such as "`docs/law.md` §7" point to its sections, and numbers such as
//! (74) to the paper's equations.
//!
//! * `no_std` (disable the default `std` feature), no allocation, no `unsafe`, no panics on
//!   the step path;
//! * sizes fixed at compile time with const generics: order capacity `N`, RBF nodes per stage
//!   `L`, NN input dimension `D`; the order and node counts actually used are set at run time
//!   within those capacities (see `docs/design.md`);
//! * configuration built with named setters ([`Config::builder`]) and validated once, at
//!   construction ([`Controller::new`], [`Config::validate`]); every step error leaves the
//!   controller untouched ([`Controller::update`] is a pure function);
//! * every message names the field, the index and the value, with numbers printed as
//!   Python's `repr` prints them ([`repr::PyFloat`]).
//!
//! ## Tutorial
//!
//! Build the paper's Example A (74) with the gains of `docs/law.md` §13 and run it in a
//! sampled-data loop against the plant, integrated by one RK4 step per sample with the
//! control held (zero-order hold):
//!
//! ```
//! use fxtc_core::{presets, Controller, Mode};
//!
//! // Example A: x1' = x2 + 0.1 x1^2,  x2' = 0.1 x1 x2 - 0.2 x1 + u  (no fault here).
//! fn plant(x: [f64; 2], u: f64) -> [f64; 2] {
//!     [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u]
//! }
//! fn rk4(x: [f64; 2], u: f64, h: f64) -> [f64; 2] {
//!     let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
//!     let k1 = plant(x, u);
//!     let k2 = plant(add(x, k1, h / 2.0), u);
//!     let k3 = plant(add(x, k2, h / 2.0), u);
//!     let k4 = plant(add(x, k3, h), u);
//!     [0, 1].map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
//! }
//!
//! let mut ctrl = Controller::new(presets::example_a_config(Mode::Compensated)?)?;
//! let (dt, mut x) = (1e-3, [0.2, -0.3]);
//! let mut worst_after_1s: f64 = 0.0;
//! for k in 0..3000 {
//!     let t = k as f64 * dt;
//!     let (xd, xd_dot, xd_ddot) = (0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin());
//!     let out = ctrl.step(&x, xd, xd_dot, xd_ddot, dt)?;
//!     // Every term of the law is in the output: z, varrho, xi, P, w, s, Theta_hat, ...
//!     let z1 = out.stages()[0].z;
//!     if t >= 1.0 {
//!         worst_after_1s = worst_after_1s.max(z1.abs());
//!     }
//!     x = rk4(x, out.u, dt);
//! }
//! // The compensated mode tracks to about 1e-3 (see `docs/law.md` §14).
//! assert!(worst_after_1s < 2e-3, "{worst_after_1s}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Errors are values: a configuration error names the field, the index and the value, and
//! a step error never changes the state:
//!
//! ```
//! use fxtc_core::{presets, Controller, Field, Mode, StepError};
//!
//! let mut cfg = presets::example_a_config(Mode::Paper)?;
//! cfg.kb[1] = -1.0;
//! let err = Controller::new(cfg).unwrap_err();
//! assert_eq!(err.field, Field::Kb);
//! assert_eq!(err.to_string(), "kb[1] = -1.0: must be > 0");
//!
//! let mut ctrl = Controller::new(presets::example_a_config(Mode::Paper)?)?;
//! let err = ctrl.step(&[0.7, 0.0], 0.0, 0.5, 0.0, 1e-3).unwrap_err();
//! assert_eq!(err, StepError::BarrierViolation { index: 1, z: 0.7, kb: 0.6 });
//! assert_eq!(*ctrl.state(), ctrl.initial_state());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Embedded use
//!
//! The crate builds for bare-metal targets such as `thumbv7em-none-eabihf` (Cortex-M4F) with
//! `default-features = false`; the step allocates nothing, never panics and reports every
//! failure as a typed [`StepError`]. The project's firmware example (`crates/fxtc-fw`) runs
//! the Example A closed loop on an emulated Cortex-M4F; its cost and footprint are in
//! `docs/benchmarks.md`.
//!
//! * **Sizing.** A controller is a plain value of fixed size: the order capacity `N`, the
//!   nodes per network `L` and the input dimension `D` are const generics, and
//!   [`input_dim`]`(N - 1)` is the `D` an order-`N` law needs. Pick the smallest that fit
//!   ([`presets::ExampleA`] is `Controller<2, 11, 4>`) and check `core::mem::size_of` against
//!   your RAM: Example A takes 952 bytes in `f32` and 1,864 in `f64` on a Cortex-M4F, the
//!   electromechanical system 1,520 and 2,992. Keep it in a `static` (behind the critical
//!   section your interrupt handler uses) or on the stack of `main`, not in an interrupt's
//!   own frame.
//! * **Precision.** Every type is generic over [`Real`]: `Controller<N, L, D>` computes in
//!   `f64`, `Controller<N, L, D, f32>` in `f32`, with the same code. On a single-precision
//!   FPU (Cortex-M4F, most Cortex-M7 parts, many RISC-V MCUs) use `f32`: every operation of
//!   the law is then one FPU instruction, about 27 times fewer instructions per step than
//!   software `f64` on the M4F. Its accuracy (Example A's figures within 0.04 % of `f64`) and
//!   where it needs care (close to a barrier, the powers, the RBF sum) are in
//!   `docs/numerics.md`. The presets exist in both ([`presets::example_a_config_in`],
//!   [`presets::single`]), as does the builder (`Config::<N, L, D, f32>::builder`).
//! * **From an interrupt handler.** Build and validate the configuration once, at start-up
//!   ([`Controller::new`] returns a [`ConfigError`] naming the field); then each tick of the
//!   sample timer reads the sensors, calls [`Controller::step`] and writes `u`. A failed step
//!   changes nothing, so the handler can switch to its safe output and keep the controller
//!   for diagnosis:
//!
//! ```
//! use fxtc_core::{presets, Controller, Mode, StepError};
//!
//! /// What the sample-timer interrupt owns (on a target: a `static`, behind the critical
//! /// section of the handler, e.g. `cortex_m::interrupt::Mutex<RefCell<Option<Loop>>>`).
//! struct Loop {
//!     ctrl: presets::ExampleA<f32>,
//!     k: u32,
//!     fault: Option<StepError>,
//! }
//!
//! /// The body of the interrupt handler: `x` is what the sensors read, the result is what
//! /// the actuator gets. No allocation, no panic; an error selects the safe output 0.
//! fn on_tick(lp: &mut Loop, x: [f32; 2], dt: f32) -> f32 {
//!     if lp.fault.is_some() {
//!         return 0.0;
//!     }
//!     // The reference from the sample count (an `f32` time loses resolution as it grows).
//!     let t = (lp.k % 6283) as f32 * dt;
//!     lp.k = lp.k.wrapping_add(1);
//!     let (s, c) = (libm::sinf(t), libm::cosf(t));
//!     match lp.ctrl.step(&x, 0.5 * s, 0.5 * c, -0.5 * s, dt) {
//!         Ok(out) => out.u,
//!         Err(e) => {
//!             lp.fault = Some(e); // e.g. StepError::BarrierViolation { index, z, kb }
//!             0.0
//!         }
//!     }
//! }
//!
//! let cfg = presets::example_a_config_in::<f32>(Mode::Compensated)?;
//! let mut lp = Loop { ctrl: Controller::new(cfg)?, k: 0, fault: None };
//! assert!(core::mem::size_of::<presets::ExampleA<f32>>() < 1100);
//!
//! let u = on_tick(&mut lp, [0.2, -0.3], 1e-3);
//! assert!(u.is_finite() && lp.fault.is_none());
//! // A measurement outside the barrier |z1| < 0.6: the typed error, the state untouched.
//! let before = *lp.ctrl.state();
//! assert_eq!(on_tick(&mut lp, [5.0, 0.0], 1e-3), 0.0);
//! assert!(matches!(lp.fault, Some(StepError::BarrierViolation { index: 1, .. })));
//! assert_eq!(*lp.ctrl.state(), before);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Modules
//! * [`config`], [`builder`]: the configuration, its rules, and the builder;
//! * [`rbf`]: Gaussian RBF networks and `P = Phi^T Phi`;
//! * [`barrier`]: barrier terms `D`, `xi`, and the sign-preserving powers;
//! * [`filter`]: first-order command filters with the exact discrete update;
//! * [`adaptive`]: the sigma-modified adaptive laws;
//! * [`controller`]: the n-th order filtered backstepping controller (state, slots,
//!   persistence);
//! * [`state`], [`output`]: the state, the inputs of a sample, and the output of a step;
//! * [`bound`]: the fixed-time bound `T_max` of `docs/law.md` §7;
//! * [`presets`]: the paper's two examples, in `f64` and `f32`;
//! * [`real`]: the number types the law computes in ([`Real`]: `f64`, `f32`);
//! * [`error`], [`repr`]: the error values and the number format of their messages.
#![doc = concat!("\n\n[law]: ", env!("CARGO_PKG_REPOSITORY"), "/blob/main/docs/law.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod adaptive;
pub mod bank;
pub mod barrier;
pub mod baseline;
pub mod bound;
pub mod builder;
pub mod config;
pub mod controller;
pub mod error;
pub mod filter;
mod law;
pub mod math;
pub mod output;
pub mod presets;
pub mod rbf;
pub mod real;
pub mod repr;
pub mod state;

pub use bound::{AnalysisConstants, FixedTimeBound};
pub use builder::ConfigBuilder;
pub use config::{input_dim, Config, Discretisation, FilterInit, Gains, Mode};
pub use controller::Controller;
pub use error::{
    BoundError, Cause, ConfigError, Field, Input, Problem, Quantity, StateError, StepError, Value,
};
pub use output::{StageTerms, StepOutput};
pub use rbf::Rbf;
pub use real::Real;
pub use state::{Inputs, State};

/// Order capacity of [`DynController`]: the largest order a run-time-sized controller takes.
pub const MAX_ORDER: usize = 8;
/// Node capacity per network of [`DynController`].
pub const MAX_NODES: usize = 64;
/// NN input dimension capacity of [`DynController`] (`MAX_ORDER + 2`).
pub const MAX_DIM: usize = MAX_ORDER + 2;

/// A controller whose order (1 to [`MAX_ORDER`]) and node counts (up to [`MAX_NODES`] per
/// stage) are chosen at run time, still without allocation. (A binding can also pick, per
/// order `K`, the tighter `Controller<K, MAX_NODES, K + 2>`, as the Python binding does.)
pub type DynController = Controller<MAX_ORDER, MAX_NODES, MAX_DIM>;
/// The configuration of a [`DynController`].
pub type DynConfig = Config<MAX_ORDER, MAX_NODES, MAX_DIM>;

#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
