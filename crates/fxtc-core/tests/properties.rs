//! Properties (proptest): finiteness inside the barriers, no panic on any f64 input, state
//! unchanged after every error, odd and continuous signed powers; plus `Send + Sync` and
//! bit-identical determinism.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use fxtc_core::barrier::sig_pow;
use fxtc_core::presets::{self, ExampleA};
use fxtc_core::{Controller, DynController, Inputs, Mode, State, StepError};
use proptest::prelude::*;

fn example(mode: Mode) -> ExampleA {
    Controller::new(presets::example_a_config(mode).unwrap()).unwrap()
}

fn mode_strategy() -> impl Strategy<Value = Mode> {
    prop_oneof![Just(Mode::Paper), Just(Mode::Compensated)]
}

/// A fraction of the barrier strictly inside (-1, 1), down to 1e-12 from the edge.
fn inside() -> impl Strategy<Value = f64> {
    prop_oneof![
        -0.999_999_999_999..0.999_999_999_999f64,
        Just(0.0),
        Just(1e-300)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any finite input that puts every z_i strictly inside its barrier gives Ok and a finite u,
    /// from an arbitrary (finite, non-negative-estimate) initialised state.
    #[test]
    fn finite_inside_barriers(
        mode in mode_strategy(),
        f1 in inside(), f2 in inside(),
        xd in -10.0..10.0f64, xd_dot in -10.0..10.0f64, xd_ddot in -10.0..10.0f64,
        th1 in 0.0..1e3f64, th2 in 0.0..1e3f64, s2 in -100.0..100.0f64,
        dt in prop_oneof![1e-6..1e-1f64, Just(1e-3)],
    ) {
        let mut ctrl = example(mode);
        ctrl.set_state(State { initialized: true, theta_hat: [th1, th2], s: [s2, 0.0] });
        let x = [xd + f1 * 0.6, s2 + f2 * 1.0];
        let out = ctrl.step(&x, xd, xd_dot, xd_ddot, dt);
        let out = out.map_err(|e| TestCaseError::fail(format!("{e} for x = {x:?}")))?;
        prop_assert!(out.u.is_finite());
        for t in out.stages() {
            prop_assert!(t.barrier_margin > 0.0);
            prop_assert!(t.varrho.is_finite() && t.xi.is_finite() && t.p.is_finite());
        }
        prop_assert!(ctrl.state().theta_hat.iter().all(|v| v.is_finite()));
    }

    /// Any f64 at all, over sequences of 1 to 200 steps (10,000 cases, about 10^6 steps): Ok
    /// with a finite u, or an Err that leaves the
    /// state bit-for-bit unchanged. Never a panic, never a NaN.
    #[test]
    fn any_input_is_ok_finite_or_err_unchanged(
        mode in mode_strategy(),
        seq in proptest::collection::vec(
            (any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(),
             prop_oneof![Just(1e-3), any::<f64>()]),
            1..200),
    ) {
        let mut ctrl = example(mode);
        for (x1, x2, xd, xd_dot, xd_ddot, dt) in seq {
            let before = *ctrl.state();
            let last_before = ctrl.last_output().copied();
            match ctrl.step(&[x1, x2], xd, xd_dot, xd_ddot, dt) {
                Ok(out) => prop_assert!(out.u.is_finite()),
                Err(_) => {
                    prop_assert_eq!(ctrl.state().theta_hat.map(f64::to_bits), before.theta_hat.map(f64::to_bits));
                    prop_assert_eq!(ctrl.state().s.map(f64::to_bits), before.s.map(f64::to_bits));
                    prop_assert_eq!(ctrl.state().initialized, before.initialized);
                    prop_assert_eq!(ctrl.last_output().copied(), last_before);
                }
            }
        }
    }

    /// The same for the order-8 run-time-sized controller with a random state.
    #[test]
    fn order_8_any_input(
        x in proptest::array::uniform8(any::<f64>()),
        xd in any::<f64>(), dt in any::<f64>(),
    ) {
        let mut ctrl = Box::new(DynController::new(order_n_config(8)).unwrap());
        let before = *ctrl.state();
        match ctrl.step(&x, xd, 0.0, 0.0, dt) {
            Ok(out) => prop_assert!(out.u.is_finite()),
            Err(_) => prop_assert_eq!(*ctrl.state(), before),
        }
    }

    /// sig_pow is odd, exact at 0 and continuous there.
    #[test]
    fn signed_power_is_odd_and_continuous(z in any::<f64>(), p in 0.01..5.0f64) {
        let a = sig_pow(z, p);
        let b = sig_pow(-z, p);
        if z.is_nan() {
            prop_assert!(a.is_nan());
        } else {
            prop_assert_eq!(a.to_bits() ^ (1 << 63) == b.to_bits() || (a == 0.0 && b == 0.0), true);
            if z.abs() < 1e-12 {
                prop_assert!(a.abs() <= 10.0 * z.abs().powf(p) + f64::MIN_POSITIVE);
            }
        }
    }
}

/// A valid configuration of any order 1..=8 with the Example-A-like gains.
pub fn order_n_config(n: usize) -> fxtc_core::DynConfig {
    use fxtc_core::{input_dim, Config, Gains, Rbf};
    let rbf: Vec<Rbf<64, 10>> = (0..n)
        .map(|k| Rbf::diagonal(input_dim(k), -5.0, 5.0, 11, 2.0).unwrap())
        .collect();
    let ones = vec![1.0; n];
    let kb = vec![100.0; n];
    let tau = vec![0.01; n.saturating_sub(1)];
    let r = vec![0.01; n];
    let z = vec![0.0; n];
    Config::from_slices(
        n,
        Mode::Paper,
        0.6,
        2.0,
        1.0,
        &Gains {
            kb: &kb,
            c1: &ones,
            c2: &ones,
            c3: &ones,
            a: &ones,
            gamma: &ones,
            r: &r,
            tau: &tau,
            theta0: &z,
        },
        &rbf,
    )
    .unwrap()
}

#[test]
fn every_order_from_1_to_8_steps() {
    for n in 1..=8 {
        let mut ctrl = Box::new(DynController::new(order_n_config(n)).unwrap());
        // First sample on the reference (every z_i = 0), then a small error on x_1: the
        // filters started at varrho_{i-1}(0) = 0, so only z_1 is non-zero.
        let mut x = vec![0.0; n];
        assert_eq!(ctrl.step(&x, 0.0, 0.0, 0.0, 1e-3).unwrap().u, 0.0);
        // The error reaches u through the filters within a few samples.
        x[0] = 1e-3;
        for _ in 0..n {
            assert!(
                ctrl.step(&x, 0.0, 0.0, 0.0, 1e-3).unwrap().u.is_finite(),
                "order {n}"
            );
        }
        let out = *ctrl.last_output().unwrap();
        assert!(out.u != 0.0, "order {n}");
        assert_eq!(out.stages().len(), n);
        assert_eq!(ctrl.state_len(), 2 * n);
        assert!(ctrl.step(&x[..n - 1], 0.0, 0.0, 0.0, 1e-3).is_err());
    }
}

#[test]
fn controller_types_are_send_sync_copy() {
    fn assert_traits<T: Send + Sync + Copy + 'static>() {}
    assert_traits::<ExampleA>();
    assert_traits::<DynController>();
    assert_traits::<StepError>();
    assert_traits::<fxtc_core::ConfigError>();
}

/// FNV-1a over 64-bit words: a checksum that does not depend on the standard library's
/// hasher, so its value can be pinned.
struct Fnv(u64);

impl Fnv {
    fn write_u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// Checksum of 20,000 closed-loop samples of Example A (u, z_i and Theta_hat_i bit by bit).
fn trajectory_hash(mode: Mode) -> u64 {
    let mut ctrl = example(mode);
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let f = |x: [f64; 2], u: f64| [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u];
    let (dt, mut x) = (1e-3, [0.2, -0.3]);
    for k in 0..20_000 {
        let t = k as f64 * dt;
        let inputs = Inputs {
            x,
            xd: 0.5 * t.sin(),
            xd_dot: 0.5 * t.cos(),
            xd_ddot: -0.5 * t.sin(),
        };
        let out = *ctrl.step_inputs(&inputs, dt).unwrap();
        h.write_u64(out.u.to_bits());
        for t in out.stages() {
            h.write_u64(t.z.to_bits());
            h.write_u64(t.theta_hat.to_bits());
        }
        let d = f(x, out.u);
        x = [x[0] + dt * d[0], x[1] + dt * d[1]];
    }
    h.finish()
}

#[test]
fn bit_identical_run_after_run() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let a = trajectory_hash(mode);
        let b = trajectory_hash(mode);
        println!("{mode:?}: trajectory hash {a:016x} twice");
        assert_eq!(a, b);
    }
    assert_ne!(
        trajectory_hash(Mode::Paper),
        trajectory_hash(Mode::Compensated)
    );
}

/// The closed-loop trajectory is pinned bit for bit: a refactoring of the law that changes
/// any rounding changes these values (a deliberate change of the numerics updates them).
/// The platform's `libm` (feature `std`) and the `libm` crate (`no_std`) round differently,
/// so each has its own values.
#[test]
fn closed_loop_checksum_is_pinned() {
    let (paper, compensated) = if cfg!(feature = "std") {
        (0x9c35_94a7_4731_3c83, 0xcc80_f3f8_aa6a_dedd)
    } else {
        (0x8906_ee26_b824_1754, 0x2cae_6329_e79e_9449)
    };
    let got = (
        trajectory_hash(Mode::Paper),
        trajectory_hash(Mode::Compensated),
    );
    assert_eq!(got, (paper, compensated), "{:#018x} {:#018x}", got.0, got.1);
}
