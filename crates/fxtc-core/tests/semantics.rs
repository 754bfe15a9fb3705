//! Step semantics (`docs/law.md` §15.2) and validation (§15.1), table-driven.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use fxtc_core::presets::{self, ExampleA};
use fxtc_core::{
    AnalysisConstants, BoundError, Config, Controller, Field, FixedTimeBound, Input, Mode, Problem,
    Rbf, StateError, StepError, Value,
};

fn example(mode: Mode) -> ExampleA {
    Controller::new(presets::example_a_config(mode).unwrap()).unwrap()
}

/// The filter state s_2 the first call will use (varrho_1(0)), found by probing with a
/// controller that is then thrown away.
fn first_s2(mode: Mode, x1: f64, xd: f64, xd_dot: f64) -> f64 {
    let ctrl = example(mode);
    let inputs = fxtc_core::Inputs {
        x: [x1, 0.0],
        xd,
        xd_dot,
        xd_ddot: 0.0,
    };
    match ctrl.update(ctrl.state(), &inputs, 1e-3) {
        Ok((_, out)) => out.stages()[1].s,
        Err(StepError::BarrierViolation { index: 2, z, .. }) => -z,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn barrier_sweep_errors_exactly_at_kb_for_each_channel() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let (xd, xd_dot) = (0.1, 0.5);
        let mut worst_margin_ok: f64 = f64::INFINITY;
        for channel in 0..2 {
            let kb = [0.6, 1.0][channel];
            let mut checked = 0;
            for j in 0..=1500 {
                let frac = j as f64 / 1000.0; // 0 .. 1.5 kb
                for sign in [1.0, -1.0] {
                    let z = sign * frac * kb;
                    let mut ctrl = example(mode);
                    let mut s2 = 0.0;
                    let x = if channel == 0 {
                        // keep z_2 well inside: x2 = s2(0) given this x1
                        let x1 = xd + z;
                        if z.abs() >= kb {
                            [x1, 0.0]
                        } else {
                            [x1, first_s2(mode, x1, xd, xd_dot)]
                        }
                    } else {
                        let x1 = xd + 0.1;
                        s2 = first_s2(mode, x1, xd, xd_dot);
                        [x1, s2 + z]
                    };
                    let res = ctrl.step(&x, xd, xd_dot, 0.0, 1e-3);
                    // The z the controller sees (x2 - s2 rounds).
                    let z_actual = if channel == 0 { x[0] - xd } else { x[1] - s2 };
                    if z_actual.abs() < kb {
                        let out = res.unwrap();
                        assert!(out.u.is_finite());
                        worst_margin_ok = worst_margin_ok.min(out.stages()[channel].barrier_margin);
                    } else {
                        match res {
                            Err(StepError::BarrierViolation { index, kb: kbe, .. }) => {
                                assert_eq!(index, channel + 1);
                                assert_eq!(kbe, kb);
                            }
                            other => panic!("channel {channel}, z = {z}: {other:?}"),
                        }
                        assert!(!ctrl.state().initialized);
                    }
                    checked += 1;
                }
            }
            assert_eq!(checked, 3002);
        }
        assert!(worst_margin_ok > 0.0);
    }
}

#[test]
fn finite_right_next_to_the_barrier() {
    for mode in [Mode::Paper, Mode::Compensated] {
        for eps in [1e-3, 1e-6, 1e-9, 1e-12] {
            let mut ctrl = example(mode);
            let x1 = 0.6 * (1.0 - eps);
            let x2 = first_s2(mode, x1, 0.0, 0.0);
            match ctrl.step(&[x1, x2], 0.0, 0.0, 0.0, 1e-3) {
                Ok(out) => assert!(out.u.is_finite()),
                Err(StepError::NonFinite { .. }) => {}
                Err(e) => panic!("eps {eps}: {e}"),
            }
        }
    }
}

#[test]
fn input_errors_name_the_input_and_change_nothing() {
    let mut ctrl = example(Mode::Paper);
    ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
    let before = ctrl;
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    for v in bad {
        let cases = [
            (
                ctrl.step(&[v, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap_err(),
                Input::X(0),
            ),
            (
                ctrl.step(&[0.2, v], 0.0, 0.5, 0.0, 1e-3).unwrap_err(),
                Input::X(1),
            ),
            (
                ctrl.step(&[0.2, -0.3], v, 0.5, 0.0, 1e-3).unwrap_err(),
                Input::Xd,
            ),
            (
                ctrl.step(&[0.2, -0.3], 0.0, v, 0.0, 1e-3).unwrap_err(),
                Input::XdDot,
            ),
            (
                ctrl.step(&[0.2, -0.3], 0.0, 0.5, v, 1e-3).unwrap_err(),
                Input::XdDdot,
            ),
        ];
        for (err, input) in cases {
            assert!(
                matches!(err, StepError::NonFiniteInput { input: i, .. } if i == input),
                "{err:?}"
            );
        }
    }
    // Huge but finite inputs are not "non-finite": they reach the barrier check.
    let err = ctrl
        .step(&[f64::MAX, 0.0], -f64::MAX, f64::MAX, f64::MAX, 1e-3) // z_1 overflows to inf
        .unwrap_err();
    assert!(
        matches!(err, StepError::BarrierViolation { index: 1, .. }),
        "{err:?}"
    );
    // (On a copy: this one may succeed, e.g. in paper mode P_1 just becomes 0.)
    let mut probe = ctrl;
    let res = probe
        .step(&[0.2, -0.3], 0.0, f64::MAX, -f64::MAX, 1e-3)
        .map(|o| o.u);
    assert!(
        !matches!(res, Err(StepError::NonFiniteInput { .. })),
        "{res:?}"
    );
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY, -0.0] {
        assert!(matches!(
            ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, dt).unwrap_err(),
            StepError::InvalidDt { .. }
        ));
    }
    assert_eq!(
        ctrl.step(&[0.2], 0.0, 0.5, 0.0, 1e-3).unwrap_err(),
        StepError::InputLength {
            expected: 2,
            got: 1
        }
    );
    assert_eq!(ctrl, before, "state, last output and config unchanged");
}

/// A `dt` with `2 r_i dt > 1` would make the explicit Euler step of the estimate negative,
/// which `import_state` (and `theta0`) forbid: the step is refused, naming `dt`, and the state
/// is untouched; at `dt = 1/(2 r)` exactly the estimates stay `>= 0` and the exported state
/// imports again.
#[test]
fn a_dt_that_would_drive_the_estimate_negative_is_refused() {
    let mut ctrl = example(Mode::Paper);
    // A few ordinary steps, so that Theta_hat > 0 (leakage then acts).
    for k in 0..20 {
        ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
    }
    assert!(ctrl.state().theta_hat[0] > 0.0);
    let before = ctrl;
    // r = [0.01, 0.01]: dt_max = 1/(2 * 0.01) = 50.
    for dt in [50.0 * (1.0 + 1e-15), 51.0, 1e3, 1e300, f64::MAX] {
        let err = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, dt).unwrap_err();
        assert_eq!(
            err,
            StepError::DtTooLarge {
                dt,
                index: 1,
                dt_max: 50.0
            },
            "dt = {dt}"
        );
        let msg = err.to_string();
        assert!(msg.starts_with("dt = "), "{msg}");
        assert!(msg.contains("r_1") && msg.contains("50.0"), "{msg}");
        assert!(msg.len() < 200, "{msg}");
        assert_eq!(ctrl, before, "dt = {dt}: state unchanged");
        // The pure form refuses it the same way.
        let inputs = fxtc_core::Inputs {
            x: [0.2, -0.3],
            xd: 0.0,
            xd_dot: 0.5,
            xd_ddot: 0.0,
        };
        assert_eq!(ctrl.update(ctrl.state(), &inputs, dt).unwrap_err(), err);
    }
    // The largest admitted step keeps every estimate >= 0, so its state can be imported.
    // (Far from the barrier with a small z the learning term is small; the estimate may
    // land anywhere in [0, ...) but never below 0.)
    let mut edge = ctrl;
    if edge.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 50.0).is_ok() {
        assert!(edge.state().theta_hat.iter().all(|&t| t >= 0.0));
        let mut buf = [0.0; 4];
        edge.export_state(&mut buf).unwrap();
        let mut other = example(Mode::Paper);
        other.import_state(&buf).unwrap();
    }
    // Without leakage every finite dt is admitted by this rule.
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.r = [0.0, 0.0];
    let mut no_leak = Controller::new(cfg).unwrap();
    let res = no_leak.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e3);
    assert!(!matches!(res, Err(StepError::DtTooLarge { .. })), "{res:?}");
    // The stage named is the one with the largest leakage.
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.r = [0.01, 0.25];
    let mut second = Controller::new(cfg).unwrap();
    assert_eq!(
        second.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 3.0).unwrap_err(),
        StepError::DtTooLarge {
            dt: 3.0,
            index: 2,
            dt_max: 2.0
        }
    );
}

/// Fault injection: a NaN at sample k is refused, the state is bit-equal to before, and after
/// clean inputs resume the trajectory equals the un-faulted run exactly.
#[test]
fn nan_injection_recovers_to_the_unfaulted_trajectory() {
    let run = |inject: Option<usize>| {
        let mut ctrl = example(Mode::Compensated);
        let f =
            |x: [f64; 2], u: f64| [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u];
        let (dt, mut x) = (1e-3, [0.2, -0.3]);
        let mut us = Vec::new();
        let mut refused = 0;
        for k in 0..2000 {
            let t = k as f64 * dt;
            if Some(k) == inject {
                let before = *ctrl.state();
                assert!(ctrl
                    .step(&[f64::NAN, x[1]], 0.5 * t.sin(), 0.5 * t.cos(), 0.0, dt)
                    .is_err());
                assert_eq!(*ctrl.state(), before);
                refused += 1;
            }
            let u = ctrl
                .step(&x, 0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin(), dt)
                .unwrap()
                .u;
            us.push(u.to_bits());
            let d = f(x, u);
            x = [x[0] + dt * d[0], x[1] + dt * d[1]];
        }
        (us, refused)
    };
    let (clean, _) = run(None);
    for k in [0, 1, 500, 1999] {
        let (faulted, refused) = run(Some(k));
        assert_eq!(refused, 1);
        assert_eq!(faulted, clean, "injection at {k}");
    }
}

#[test]
fn varrho_is_the_sum_of_its_terms() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let mut ctrl = example(mode);
        ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
        let out = *ctrl.step(&[0.21, -0.35], 0.01, 0.49, 0.0, 1e-3).unwrap();
        for (k, t) in out.stages().iter().enumerate() {
            let sum = t.fixed_time_alpha
                + t.fixed_time_beta
                + t.coupling
                + t.nn
                + t.robust
                + t.compensation;
            assert!((sum - t.varrho).abs() <= 1e-12 * t.varrho.abs(), "step {k}");
            assert!((t.xi - t.z / t.d).abs() <= 1e-15 * t.xi.abs());
            assert_eq!(t.compensation == 0.0, mode == Mode::Paper);
        }
        assert_eq!(out.u, out.stages()[1].varrho);
        assert_eq!(out.stages()[0].ydot, 0.49);
        assert_eq!(out.stages()[1].ydot, out.stages()[1].s_dot);
        if mode == Mode::Compensated {
            let t = out.stages();
            assert!((t[0].compensation - (0.49 - 0.5 * t[0].xi)).abs() < 1e-15);
            assert_eq!(t[1].compensation, t[1].s_dot);
        }
    }
}

#[test]
fn first_order_controller() {
    let full = presets::example_a_config(Mode::Paper).unwrap();
    let rbf = [Rbf::<11, 4>::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap()];
    let cfg = Config::<1, 11, 4>::from_slices(
        1,
        Mode::Compensated,
        0.6,
        2.0,
        1.0,
        &fxtc_core::Gains {
            kb: &full.kb[..1],
            c1: &full.c1[..1],
            c2: &full.c2[..1],
            c3: &full.c3[..1],
            a: &full.a[..1],
            gamma: &full.gamma[..1],
            r: &full.r[..1],
            tau: &[],
            theta0: &[0.0],
        },
        &rbf,
    )
    .unwrap();
    let mut ctrl = Controller::new(cfg).unwrap();
    let out = ctrl.step(&[0.2], 0.0, 0.5, 0.0, 1e-3).unwrap();
    // i = n = 1: compensation is ydot only (no xi/2).
    assert_eq!(out.stages()[0].compensation, 0.5);
    assert_eq!(out.u, out.stages()[0].varrho);
    assert_eq!(ctrl.state_len(), 2);
}

#[test]
fn state_export_import_round_trip_and_errors() {
    let mut a = example(Mode::Paper);
    a.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
    let mut buf = [0.0; 4];
    assert_eq!(a.export_state(&mut buf).unwrap(), 4);
    assert_eq!(buf[0], 1.0);
    let mut b = example(Mode::Paper);
    b.import_state(&buf).unwrap();
    assert_eq!(a.state(), b.state());
    let ua = a.step(&[0.19, -0.31], 0.001, 0.5, 0.0, 1e-3).unwrap().u;
    let ub = b.step(&[0.19, -0.31], 0.001, 0.5, 0.0, 1e-3).unwrap().u;
    assert_eq!(ua.to_bits(), ub.to_bits());
    let before = *b.state();
    assert_eq!(
        b.import_state(&buf[..3]),
        Err(StateError::Length {
            expected: 4,
            got: 3
        })
    );
    assert!(matches!(
        b.import_state(&[1.0, f64::NAN, 0.0, 0.0]),
        Err(StateError::NonFinite { index: 1, .. })
    ));
    assert_eq!(
        b.import_state(&[0.5, 0.0, 0.0, 0.0]),
        Err(StateError::Flag { value: 0.5 })
    );
    assert_eq!(*b.state(), before);
    assert!(a.export_state(&mut [0.0; 3]).is_err());
}

/// Every parameter x {NaN, +inf, -inf, 0, negative} (and the range rules of alpha/beta):
/// rejected, naming the right field and index.
#[test]
fn validation_table() {
    type Setter = fn(&mut Config<2, 11, 4>, f64);
    let per_step: [(Field, Setter, bool); 9] = [
        (Field::Kb, |c, v| c.kb[1] = v, false),
        (Field::C1, |c, v| c.c1[1] = v, false),
        (Field::C2, |c, v| c.c2[1] = v, false),
        (Field::C3, |c, v| c.c3[1] = v, false),
        (Field::A, |c, v| c.a[1] = v, false),
        (Field::Gamma, |c, v| c.gamma[1] = v, false),
        (Field::R, |c, v| c.r[1] = v, true),
        (Field::Theta0, |c, v| c.theta0[1] = v, true),
        (Field::Tau, |c, v| c.tau[0] = v, false),
    ];
    let bad = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -1.0,
        -1e-300,
    ];
    let (mut tried, mut rejected) = (0, 0);
    for (field, set, zero_ok) in per_step {
        for v in bad {
            let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
            set(&mut cfg, v);
            tried += 1;
            match Controller::new(cfg) {
                Err(e) => {
                    assert_eq!(e.field, field, "{v}");
                    let idx = if field == Field::Tau { 0 } else { 1 };
                    assert_eq!(e.index, Some(idx));
                    let Value::Real(got) = e.value else {
                        panic!("{field}: not a real value: {:?}", e.value)
                    };
                    assert!(got.to_bits() == v.to_bits() || (got.is_nan() && v.is_nan()));
                    let msg = e.to_string();
                    assert!(
                        msg.starts_with(&format!("{}[{idx}] = ", field.name())),
                        "{msg}"
                    );
                    rejected += 1;
                }
                Ok(_) => assert!(zero_ok && v == 0.0, "{field} = {v} accepted"),
            }
        }
    }
    type Scalar = fn(&mut Config<2, 11, 4>, f64);
    let scalars: [(Field, Scalar, &[f64]); 3] = [
        (
            Field::Alpha,
            |c, v| c.alpha = v,
            &[f64::NAN, f64::INFINITY, 0.0, 1.0, -0.5, 1.5],
        ),
        (
            Field::Beta,
            |c, v| c.beta = v,
            &[f64::NAN, f64::INFINITY, 1.0, 0.5, -2.0, f64::MAX],
        ),
        (
            Field::B,
            |c, v| c.b = v,
            &[f64::NAN, f64::NEG_INFINITY, 0.0, -1.0],
        ),
    ];
    for (field, set, values) in scalars {
        for &v in values {
            let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
            set(&mut cfg, v);
            tried += 1;
            let e = Controller::new(cfg).unwrap_err();
            assert_eq!(e.field, field, "{v}");
            rejected += 1;
        }
    }
    // Derived constants that overflow.
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.kb[0] = 1e200;
    assert_eq!(
        Controller::new(cfg).unwrap_err().problem,
        Problem::DerivedNotFinite { derived: "kb^2" }
    );
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.a[1] = 1e-200;
    assert_eq!(Controller::new(cfg).unwrap_err().field, Field::A);
    // Order and RBF shape.
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.order = 3;
    assert!(matches!(
        Controller::new(cfg).unwrap_err().problem,
        Problem::ExceedsCapacity { .. }
    ));
    cfg.order = 0;
    assert_eq!(Controller::new(cfg).unwrap_err().field, Field::Order);
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.rbf[1] = Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap();
    let e = Controller::new(cfg).unwrap_err();
    assert_eq!((e.field, e.index), (Field::RbfCenters, Some(1)));
    assert_eq!(
        e.to_string(),
        "rbf[1].centers: expected input dimension 4, got 3"
    );
    println!("validation: {rejected}/{tried} bad values rejected with the right field named");
    assert_eq!(rejected, tried - 2); // r = 0 and theta0 = 0 are valid
}

#[test]
fn fixed_time_bound_matches_the_reference_figures() {
    let cfg = presets::example_a_config(Mode::Paper).unwrap();
    let consts = AnalysisConstants::recipe(&cfg, [30.0, 0.0]);
    assert_eq!(consts.varsigma, 30.0 * 30.0 * 0.01);
    let b = FixedTimeBound::new(&cfg, &consts).unwrap();
    assert_eq!(b.k, 5);
    assert!((b.p - 0.8).abs() < 1e-15);
    assert!((b.lambda1 - 0.01).abs() < 1e-15 && (b.lambda2 - 0.01).abs() < 1e-15);
    // mu_2 = 1/tau - 1/2 - Nbar^2/(2 varsigma) = 100 - 0.5 - 50 = 49.5
    assert!((b.mu[0] - 49.5).abs() < 1e-12);
    assert!((b.t_max - 2000.0).abs() < 1e-9);
    // Paper's printed form: 2/(0.01*0.5*0.4) + 2/(0.01*0.5*1) = 1000 + 400.
    assert!((b.t_max_paper - 1400.0).abs() < 1e-9);
    // Delta at eps = Theta = 0: sum a_i^2/2 = 1, varsigma/2 = 4.5 and the conversion term
    // (2n - 1) lambda_1 (1 - p) p^(p/(1-p)) = 3 * 0.01 * 0.2 * 0.8^4 (docs/law.md section 7).
    let conversion = 3.0 * 0.01 * 0.2 * 0.8f64.powi(4);
    let floor = b.delta(&cfg, &consts, &[0.0, 0.0], &[0.0, 0.0]);
    assert!((floor - (1.0 + 4.5 + conversion)).abs() < 1e-12, "{floor}");
    let delta = b.delta(&cfg, &consts, &[0.1, 0.1], &[1.0, 1.0]);
    let assumed: f64 = (0..2)
        .map(|i| 0.01 / (4.0 * cfg.b * cfg.c3[i]) + cfg.b * cfg.r[i] / cfg.gamma[i])
        .sum();
    assert!((delta - (floor + assumed)).abs() < 1e-12, "{delta}");
    let v_inf = b.v_inf(delta);
    // With a_i^2/2 = 0.5 in Delta and lambda = 0.01, V_inf is large and the residual bound
    // (72) is vacuous (= kb_1 to rounding): the bound is a guarantee, not a prediction.
    assert!(
        (v_inf - (5.0 * delta / (0.5 * 0.01)).sqrt()).abs() < 1e-9,
        "{v_inf}"
    );
    assert!(FixedTimeBound::<2>::z1_bound(0.6, v_inf) <= 0.6);
    let z1 = FixedTimeBound::<2>::z1_bound(0.6, 0.01);
    assert!((z1 - 0.6 * (1.0 - (-0.02f64).exp()).sqrt()).abs() < 1e-15);

    let mut no_leak = cfg;
    no_leak.r[1] = 0.0;
    assert_eq!(
        FixedTimeBound::new(&no_leak, &consts),
        Err(BoundError::NoLeakage { index: 2 })
    );
    let slow = AnalysisConstants {
        varsigma: 1.0,
        ..consts
    };
    assert!(matches!(
        FixedTimeBound::new(&cfg, &slow),
        Err(BoundError::FilterTooSlow { index: 2, .. })
    ));
    let bad = AnalysisConstants {
        theta: 1.0,
        ..consts
    };
    assert!(matches!(
        FixedTimeBound::new(&cfg, &bad),
        Err(BoundError::InvalidConstant { name: "theta", .. })
    ));
}

/// The controller double-buffers its state: a step writes the scratch slot in place and
/// flips. Entries a step never writes (here the unused last filter slot of an order-2
/// controller) must still read back as set, after any number of steps and failed steps, and
/// the pure `update` must agree with `step` at every sample.
#[test]
fn double_buffer_keeps_unwritten_entries_and_matches_update() {
    let mut ctrl = example(Mode::Paper);
    let mut st = ctrl.initial_state();
    st.s[1] = 42.0; // unused for n = 2
    ctrl.set_state(st);
    let mut pure_state = *ctrl.state();
    for k in 0..7 {
        let t = f64::from(k) * 1e-3;
        let x = [0.2 - 0.01 * t, -0.3];
        let inputs = fxtc_core::Inputs::new(2, &x, 0.5 * t.sin(), 0.5 * t.cos(), 0.0).unwrap();
        let (next, out) = ctrl.update(&pure_state, &inputs, 1e-3).unwrap();
        let got = *ctrl
            .step(&x, 0.5 * t.sin(), 0.5 * t.cos(), 0.0, 1e-3)
            .unwrap();
        assert_eq!(got, out, "sample {k}");
        assert_eq!(*ctrl.state(), next, "sample {k}");
        assert_eq!(ctrl.state().s[1], 42.0, "sample {k}");
        pure_state = next;
        // A failed step in between changes nothing, whichever slot is current.
        assert!(ctrl.step(&[9.0, 0.0], 0.0, 0.0, 0.0, 1e-3).is_err());
        assert_eq!(*ctrl.state(), next);
        assert_eq!(ctrl.last_output(), Some(&out));
    }
}
