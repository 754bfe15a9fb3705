//! The `f32` law against the `f64` law on the host: Example A closed loop, both modes, 20 s
//! (the figures of `docs/law.md` §14 within 5 %), and the conformance vectors replayed in
//! `f32` within the single-precision tolerance of `docs/numerics.md`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;

#[path = "../examples/shared/example_a_loop.rs"]
mod example_a_loop;

use common::{nums, VECTORS};
use example_a_loop::{plain_step, run};
use fxtc_core::{Config, Controller, Discretisation, Gains, Mode, Rbf};
use serde_json::Value;

/// The single-precision tolerance of a replayed vector: `|f32 - f64| <= ABS + REL |f64|` for
/// every `u`, `z`, `varrho`, `Theta_hat` and `s` of every step (measured worst, with `std` and
/// without: 0.016 of it for Example A paper, 0.13 compensated; 0.31 and 0.70 of the
/// electromechanical tolerance below).
const REL: f64 = 5e-3;
const ABS: f64 = 5e-4;
/// The same for the electromechanical file, whose third stage amplifies rounding most.
const REL_EM: f64 = 1e-2;
const ABS_EM: f64 = 1e-3;

fn close(what: &str, got: f64, want: f64, rel: f64) {
    let err = (got - want).abs();
    assert!(
        err <= rel * want.abs(),
        "{what}: f32 {got:e}, f64 {want:e} ({:.3} %)",
        100.0 * err / want.abs()
    );
}

#[test]
fn example_a_figures_agree_within_5_percent() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let a = run::<f64>(mode, 20.0, plain_step).unwrap();
        let b = run::<f32>(mode, 20.0, plain_step).unwrap();
        let m = mode.name();
        println!("{m}: f64 {a:?}\n{m}: f32 {b:?}");
        assert_eq!((a.steps, b.steps), (20_001, 20_001));
        close(
            &format!("{m} max|z1| after T0"),
            b.max_abs_z1_after_fault,
            a.max_abs_z1_after_fault,
            0.05,
        );
        let (ta, tb) = (a.t_c.unwrap(), b.t_c.unwrap());
        close(&format!("{m} t_c(0.05)"), tb, ta, 0.05);
        close(&format!("{m} u_min"), b.u_min, a.u_min, 0.05);
        close(&format!("{m} u_max"), b.u_max, a.u_max, 0.05);
        // Measured: every figure within 0.05 %; the final error within 0.01 %.
        close(
            &format!("{m} final |z1|"),
            b.final_abs_z1,
            a.final_abs_z1,
            0.01,
        );
    }
}

fn nums32(v: &Value) -> Vec<f32> {
    nums(v).into_iter().map(|x| x as f32).collect()
}

/// The configuration of a vector file, every number rounded to `f32`.
fn config32<const N: usize, const L: usize, const D: usize>(c: &Value) -> Config<N, L, D, f32> {
    let rbf: Vec<Rbf<L, D, f32>> = c["rbf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|net| {
            let rows = net["centers"].as_array().unwrap();
            let d = rows[0].as_array().unwrap().len();
            let flat: Vec<f32> = rows.iter().flat_map(nums32).collect();
            Rbf::from_flat(d, &flat, net["width"].as_f64().unwrap() as f32).unwrap()
        })
        .collect();
    let lists: Vec<Vec<f32>> = ["kb", "c1", "c2", "c3", "a", "gamma", "r", "tau", "theta0"]
        .iter()
        .map(|k| nums32(&c[k]))
        .collect();
    let g = |i: usize| lists[i].as_slice();
    let gains = Gains::from_lists([g(0), g(1), g(2), g(3), g(4), g(5), g(6), g(7), g(8)]);
    let num = |k: &str| c[k].as_f64().unwrap() as f32;
    let mode = Mode::from_name(c["mode"].as_str().unwrap_or("paper")).unwrap();
    let order = c["order"].as_u64().unwrap() as usize;
    let mut cfg = Config::from_slices(
        order,
        mode,
        num("alpha"),
        num("beta"),
        num("b"),
        &gains,
        &rbf,
    )
    .unwrap();
    if let Some(name) = c.get("discretisation").and_then(Value::as_str) {
        cfg.discretisation = Discretisation::from_name(name).unwrap();
    }
    cfg
}

/// Replays a vector file open loop in `f32`; returns the worst error as a fraction of the
/// single-precision tolerance, and the steps replayed.
fn replay32<const N: usize, const L: usize, const D: usize>(name: &str, v: &Value) -> (f64, usize) {
    let mut ctrl: Controller<N, L, D, f32> = Controller::new(config32(&v["config"])).unwrap();
    let mut worst: f64 = 0.0;
    let (abs, rel) = if name.starts_with("electromechanical") {
        (ABS_EM, REL_EM)
    } else {
        (ABS, REL)
    };
    let mut check = |what: &str, k: usize, got: f32, want: f64| {
        let err = (f64::from(got) - want).abs() / (abs + rel * want.abs());
        assert!(
            err <= 1.0,
            "{name}: {what} at step {k}: f32 {got:e}, f64 {want:e}"
        );
        worst = worst.max(err);
    };
    let steps = v["steps"].as_array().unwrap();
    for (k, s) in steps.iter().enumerate() {
        let x = nums32(&s["x"]);
        let num = |key: &str| s[key].as_f64().unwrap() as f32;
        let out = *ctrl
            .step(&x, num("xd"), num("xd_dot"), num("xd_ddot"), num("dt"))
            .unwrap_or_else(|e| panic!("{name} step {k}: {e}"));
        check("u", k, out.u, s["u"].as_f64().unwrap());
        for (i, z) in nums(&s["z"]).iter().enumerate() {
            check(&format!("z[{i}]"), k, out.terms[i].z, *z);
        }
        for (i, r) in nums(&s["varrho"]).iter().enumerate() {
            check(&format!("varrho[{i}]"), k, out.terms[i].varrho, *r);
        }
        for (i, th) in nums(&s["theta_hat"]).iter().enumerate() {
            check(
                &format!("theta_hat[{i}]"),
                k,
                ctrl.state().theta_hat[i],
                *th,
            );
        }
        for (j, sv) in nums(&s["s"]).iter().enumerate() {
            check(&format!("s[{j}]"), k, ctrl.state().s[j], *sv);
        }
    }
    (worst, steps.len())
}

#[test]
fn conformance_vectors_replay_in_f32_within_the_stated_tolerance() {
    for (name, text) in VECTORS {
        let v: Value = serde_json::from_str(text).unwrap();
        let (worst, n) = match name {
            "electromechanical_paper" => replay32::<3, 11, 5>(name, &v),
            _ => replay32::<2, 11, 4>(name, &v),
        };
        println!("{name}: {n} steps in f32, worst error {worst:.3} of the f32 tolerance");
        assert!(n >= 100);
    }
}

#[test]
fn the_builder_in_f32_gives_the_f32_preset() {
    let cfg: Config<2, 11, 4, f32> = Config::builder(2)
        .mode(Mode::Compensated)
        .alpha(0.6)
        .beta(2.0)
        .b(1.0)
        .kb(&[0.6, 1.0])
        .c1(&[2.0, 40.0])
        .c2(&[3.0, 5.0])
        .c3(&[0.03, 0.2])
        .a(&[1.0, 1.0])
        .gamma(&[150.0, 20.0])
        .r(&[0.01, 0.01])
        .tau(&[0.01])
        .rbf_diagonal(-5.0, 5.0, 11, 2.0)
        .build()
        .unwrap();
    assert_eq!(
        cfg,
        fxtc_core::presets::single::example_a_config(Mode::Compensated).unwrap()
    );
    let em = fxtc_core::presets::electromechanical_config_in::<f32>(Mode::Paper).unwrap();
    assert_eq!(
        em,
        fxtc_core::presets::single::electromechanical_config(Mode::Paper).unwrap()
    );
}

#[test]
fn f32_errors_name_the_field_and_leave_the_state_untouched() {
    use fxtc_core::{Field, StepError};
    // A derived constant that overflows f32 but not f64: validation runs in f32.
    let mut cfg = fxtc_core::presets::single::example_a_config(Mode::Paper).unwrap();
    cfg.kb[0] = 1e-20;
    let err = Controller::new(cfg).unwrap_err();
    assert_eq!((err.field, err.index), (Field::Kb, Some(0)));
    assert!(err.to_string().starts_with("kb[0] = "), "{err}");
    let mut cfg64 = fxtc_core::presets::example_a_config(Mode::Paper).unwrap();
    cfg64.kb[0] = 1e-20;
    assert!(Controller::new(cfg64).is_ok());

    let cfg = fxtc_core::presets::single::example_a_config(Mode::Paper).unwrap();
    let mut ctrl = Controller::new(cfg).unwrap();
    ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
    let before = *ctrl.state();
    let err = ctrl.step(&[0.7, 0.0], 0.0, 0.5, 0.0, 1e-3).unwrap_err();
    assert!(
        matches!(err, StepError::BarrierViolation { index: 1, .. }),
        "{err}"
    );
    assert_eq!(*ctrl.state(), before);
    let err = ctrl
        .step(&[f32::NAN, 0.0], 0.0, 0.5, 0.0, 1e-3)
        .unwrap_err();
    assert!(matches!(err, StepError::NonFiniteInput { .. }), "{err}");
    assert_eq!(*ctrl.state(), before);
}

#[test]
fn the_f32_barrier_is_accurate_up_to_the_last_representable_z() {
    use fxtc_core::barrier::Barrier;
    let kb = 0.6_f32;
    // From 0.99 kb to one ulp below kb: D to a few ulps of the exact kb^2 - z^2 of the f32 values.
    let mut z = kb * 0.99;
    while z < kb {
        let b = Barrier::new(z, kb).unwrap();
        let exact = f64::from(kb).powi(2) - f64::from(z).powi(2);
        let rel = (f64::from(b.d) - exact).abs() / exact;
        assert!(
            rel < 4.0 * f64::from(f32::EPSILON),
            "z = {z:e}: D = {:e}, {exact:e}",
            b.d
        );
        assert!(b.xi.is_finite() && b.r.is_finite());
        let next = f32::from_bits(z.to_bits() + 1);
        z = if kb - next < 1e-6 {
            next
        } else {
            z + (kb - z) * 0.5
        };
    }
    // |z| = kb (and NaN): no barrier terms, the step reports BarrierViolation.
    assert!(Barrier::new(kb, kb).is_none());
    assert!(Barrier::new(-kb, kb).is_none());
    assert!(Barrier::new(f32::NAN, kb).is_none());
}
