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
//! * [`presets`]: the paper's two examples;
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
pub use config::{input_dim, Config, FilterInit, Gains, Mode};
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
