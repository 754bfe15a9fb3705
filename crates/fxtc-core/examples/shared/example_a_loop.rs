//! The Example A closed loop of `docs/law.md` §14 in any precision, `no_std` and
//! allocation-free: the controller, the plant (74) with the incipient actuator fault (75)-(76)
//! (`nu = 8`, `T0 = 10 s`), integrated by one RK4 step per sample with `u` held, from
//! `x(0) = (0.2, -0.3)`, tracking `xd = 0.5 sin t` at `dt = 1 ms`.
//!
//! Every number of the loop (the plant, the time, the reference) is of the controller's type
//! `T`, so the `f32` loop is what a single-precision target runs. The plant's `sin`, `cos` and
//! `exp` come from the `libm` crate in both precisions, so the plant computes the same on
//! every target. This file is shared by the host example `single_precision`, the host test
//! `tests/single_precision.rs` and the firmware crate `fxtc-fw`.
#![allow(dead_code)]

use fxtc_core::{presets, ConfigError, Controller, Mode, Real, StepError};

/// Why a run stopped early (neither is expected for these constants).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopError {
    /// The preset did not validate.
    Config(ConfigError),
    /// A step failed at sample `k`.
    Step(u32, StepError),
}

/// Fault onset `T0` [s].
pub const T0: f64 = 10.0;
/// Fault rate `nu` [1/s].
pub const NU: f64 = 8.0;
/// Sample period [s].
pub const DT: f64 = 1e-3;
/// The band of the convergence time `t_c`.
pub const BAND: f64 = 0.05;

/// The plant's functions, from `libm` in both precisions.
pub trait PlantMath: Real {
    /// Sine.
    fn sin_(self) -> Self;
    /// Cosine.
    fn cos_(self) -> Self;
    /// `e^self`.
    fn exp_(self) -> Self;
}

impl PlantMath for f64 {
    fn sin_(self) -> Self {
        libm::sin(self)
    }
    fn cos_(self) -> Self {
        libm::cos(self)
    }
    fn exp_(self) -> Self {
        libm::exp(self)
    }
}

impl PlantMath for f32 {
    fn sin_(self) -> Self {
        libm::sinf(self)
    }
    fn cos_(self) -> Self {
        libm::cosf(self)
    }
    fn exp_(self) -> Self {
        libm::expf(self)
    }
}

/// The figures of one run (`docs/law.md` §14), as `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// Controller steps taken.
    pub steps: u32,
    /// `|z1|` at the last step.
    pub final_abs_z1: f64,
    /// `max |z1|` on `[T0, t_end]`.
    pub max_abs_z1_after_fault: f64,
    /// `max |z1|` on `[1 s, T0)`.
    pub max_abs_z1_1s_to_fault: f64,
    /// The first sample time after which `|z1| < BAND` holds until `T0` (`None`: never).
    pub t_c: Option<f64>,
    /// Smallest `u`.
    pub u_min: f64,
    /// Largest `u`.
    pub u_max: f64,
}

/// The right-hand side of (74) with the fault `kappa(t - T0) chi(x, u)`.
fn plant<T: PlantMath>(t: T, x: [T; 2], u: T) -> [T; 2] {
    let c = T::from_f64;
    let kappa = if t < c(T0) {
        T::ZERO
    } else {
        T::ONE - (-c(NU) * (t - c(T0))).exp_()
    };
    let chi = c(5.0) * (x[0] * x[1] + c(0.3) * u.sin_()) + c(5.0);
    [
        x[1] + c(0.1) * x[0] * x[0],
        c(0.1) * x[0] * x[1] - c(0.2) * x[0] + u + kappa * chi,
    ]
}

/// One classical RK4 step of length `h` with `u` held.
pub fn plant_step<T: PlantMath>(t: T, x: [T; 2], u: T, h: T) -> [T; 2] {
    let half = h * T::HALF;
    let add = |a: [T; 2], b: [T; 2], s: T| [a[0] + s * b[0], a[1] + s * b[1]];
    let k1 = plant(t, x, u);
    let k2 = plant(t + half, add(x, k1, half), u);
    let k3 = plant(t + half, add(x, k2, half), u);
    let k4 = plant(t + h, add(x, k3, h), u);
    let sixth = h / T::from_f64(6.0);
    let two = T::TWO;
    [
        x[0] + sixth * (k1[0] + two * k2[0] + two * k3[0] + k4[0]),
        x[1] + sixth * (k1[1] + two * k2[1] + two * k3[1] + k4[1]),
    ]
}

/// Runs Example A for `seconds` (samples `0..=seconds/DT`) in mode `mode`; `on_step` sees each
/// controller step (for timing it on a target) and returns what it computed.
///
/// # Errors
/// A [`LoopError`] (none is expected for these constants).
pub fn run<T: PlantMath>(
    mode: Mode,
    seconds: f64,
    mut on_step: impl FnMut(&mut presets::ExampleA<T>, &[T; 2], [T; 3], T) -> Result<(T, T), StepError>,
) -> Result<Figures, LoopError> {
    let cfg = presets::example_a_config_in::<T>(mode).map_err(LoopError::Config)?;
    let mut ctrl: presets::ExampleA<T> = Controller::new(cfg).map_err(LoopError::Config)?;
    let dt = T::from_f64(DT);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let samples = libm::round(seconds / DT) as u32;
    let half = T::from_f64(0.5);
    let mut x = [T::from_f64(0.2), T::from_f64(-0.3)];
    let mut fig = Figures {
        steps: 0,
        final_abs_z1: 0.0,
        max_abs_z1_after_fault: 0.0,
        max_abs_z1_1s_to_fault: 0.0,
        t_c: None,
        u_min: f64::INFINITY,
        u_max: f64::NEG_INFINITY,
    };
    // The last sample before T0 with |z1| >= BAND (t_c is the next sample's time).
    let mut last_outside: Option<u32> = None;
    let mut reached_t0 = false;
    for k in 0..=samples {
        let t = T::from_f64(f64::from(k)) * dt;
        let (st, ct) = (t.sin_(), t.cos_());
        let reference = [half * st, half * ct, -half * st];
        let (u, z1) = on_step(&mut ctrl, &x, reference, dt).map_err(|e| LoopError::Step(k, e))?;
        let (az, tf) = (z1.abs().to_f64(), f64::from(k) * DT);
        fig.steps += 1;
        fig.final_abs_z1 = az;
        if tf < T0 {
            if !(az < BAND) {
                last_outside = Some(k);
            }
            if tf >= 1.0 {
                fig.max_abs_z1_1s_to_fault = fig.max_abs_z1_1s_to_fault.max(az);
            }
        } else {
            reached_t0 = true;
            fig.max_abs_z1_after_fault = fig.max_abs_z1_after_fault.max(az);
        }
        let uf = u.to_f64();
        fig.u_min = fig.u_min.min(uf);
        fig.u_max = fig.u_max.max(uf);
        x = plant_step(t, x, u, dt);
    }
    let first_inside = last_outside.map_or(0, |k| k + 1);
    if reached_t0 && f64::from(first_inside) * DT < T0 {
        fig.t_c = Some(f64::from(first_inside) * DT);
    }
    Ok(fig)
}

/// The plain step of [`run`]: `u` and `z1`.
///
/// # Errors
/// The controller's step error.
pub fn plain_step<T: PlantMath>(
    ctrl: &mut presets::ExampleA<T>,
    x: &[T; 2],
    r: [T; 3],
    dt: T,
) -> Result<(T, T), StepError> {
    let out = ctrl.step(x, r[0], r[1], r[2], dt)?;
    Ok((out.u, out.terms[0].z))
}
