//! Construction refuses what could never step, and every message names the field, the index
//! and the value (in Python's `repr` form), in under 200 characters; a numerical error says
//! which quantity overflowed and why.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use fxtc_core::presets::{self, ExampleA};
use fxtc_core::repr::PyFloat;
use fxtc_core::{
    AnalysisConstants, BoundError, Cause, Config, Controller, Field, FixedTimeBound, Mode, Problem,
    Quantity, State, StepError, Value,
};

type Cfg = Config<2, 11, 4>;
/// A mutation of a configuration and the head of the message it must be refused with.
type Case = (fn(&mut Cfg), &'static str);
/// A setter of one field.
type Setter = (Field, fn(&mut Cfg, f64));

fn example(mode: Mode) -> ExampleA {
    Controller::new(presets::example_a_config(mode).unwrap()).unwrap()
}

/// Steps once on the reference (`xd = xd_dot = 0`, `x = 0`: every `z_i = 0`).
fn step_on_reference(cfg: Cfg) -> Result<f64, StepError> {
    let mut ctrl = Controller::new(cfg).unwrap();
    ctrl.step(&[0.0, 0.0], 0.0, 0.0, 0.0, 1e-3).map(|o| o.u)
}

#[test]
fn tiny_kb_that_could_never_step_is_refused_by_name() {
    for (k, v) in [(0, 1e-200), (0, 1e-160), (1, 1e-160), (1, 5e-324)] {
        let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
        cfg.kb[k] = v;
        let e = Controller::new(cfg).unwrap_err();
        assert_eq!(
            (e.field, e.index, e.value),
            (Field::Kb, Some(k), Value::Real(v))
        );
        assert!(matches!(e.problem, Problem::DerivedNotFinite { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("kb[{k}] = {}: ", PyFloat(v))),
            "{msg}"
        );
    }
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.kb[0] = 1e-160;
    assert_eq!(
        Controller::new(cfg).unwrap_err().to_string(),
        "kb[0] = 1e-160: 1/kb^2 overflows, no step could be computed"
    );
}

#[test]
fn the_smallest_accepted_kb_steps_on_the_reference() {
    // 1/kb^2 is finite just above sqrt(1/f64::MAX) ~ 7.5e-155.
    for mode in [Mode::Paper, Mode::Compensated] {
        for k in 0..2 {
            let mut kb = 7.4e-155;
            let mut cfg = presets::example_a_config(mode).unwrap();
            cfg.kb[k] = kb;
            assert!(Controller::new(cfg).is_err());
            while Controller::new(cfg).is_err() {
                kb *= 1.0001;
                cfg.kb[k] = kb;
            }
            let u = step_on_reference(cfg).unwrap_or_else(|e| panic!("kb[{k}] = {kb}: {e}"));
            assert!(u.is_finite());
        }
    }
}

/// Each case sets the field the message must blame (and, where needed, the other factor of
/// the product); the message is `"{field}[{index}] = {value}: {quantity}"` followed by
/// `OVERFLOWS`. `Display` builds the name from the error's `field` and `index`, so the exact
/// message pins both.
#[test]
fn an_overflowing_product_blames_the_field_written() {
    const OVERFLOWS: &str = " overflows, no step could be computed";
    let cases: [Case; 8] = [
        (
            |c| (c.gamma[0], c.a[0]) = (1e308, 0.5),
            "gamma[0] = 1e+308: gamma/(2 a^2)",
        ),
        (|c| c.a[1] = 1e-160, "a[1] = 1e-160: 1/(2 a^2)"),
        (|c| (c.b, c.a[0]) = (1e308, 0.5), "b = 1e+308: b/(2 a^2)"),
        (|c| (c.b, c.c3[1]) = (2.0, 1e308), "c3[1] = 1e+308: b c3"),
        (|c| c.r[0] = 1e308, "r[0] = 1e+308: 2 r"),
        (
            |c| (c.theta0[1], c.r[1]) = (1e308, 1.0),
            "theta0[1] = 1e+308: 2 r theta0",
        ),
        (
            |c| (c.theta0[1], c.a[1]) = (1e308, 0.1),
            "theta0[1] = 1e+308: b theta0/(2 a^2)",
        ),
        (|c| c.tau[0] = 5e-324, "tau[0] = 5e-324: 1/tau"),
    ];
    for (set, head) in cases {
        let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
        set(&mut cfg);
        let e = cfg.validate().unwrap_err();
        assert!(matches!(e.problem, Problem::DerivedNotFinite { .. }), "{e}");
        assert_eq!(e.to_string(), format!("{head}{OVERFLOWS}"));
    }
}

#[test]
fn counts_are_integers() {
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.order = 3;
    let e = Controller::new(cfg).unwrap_err();
    assert_eq!(e.value, Value::Count(3));
    assert_eq!(
        e.to_string(),
        "order = 3: exceeds this controller type's capacity 2"
    );
    cfg.order = 0;
    assert_eq!(Controller::new(cfg).unwrap_err().value, Value::Count(0));
    let e = Mode::from_name("fast").unwrap_err();
    assert_eq!(e.value, Value::Absent);
}

#[test]
fn every_config_message_is_short_and_names_field_index_and_value() {
    let extremes = [
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        f64::NAN,
        f64::INFINITY,
        -1.2345678901234567e-300,
        0.0,
    ];
    let setters: [Setter; 12] = [
        (Field::Alpha, |c, v| c.alpha = v),
        (Field::Beta, |c, v| c.beta = v),
        (Field::B, |c, v| c.b = v),
        (Field::Kb, |c, v| c.kb[1] = v),
        (Field::C1, |c, v| c.c1[1] = v),
        (Field::C2, |c, v| c.c2[1] = v),
        (Field::C3, |c, v| c.c3[1] = v),
        (Field::A, |c, v| c.a[1] = v),
        (Field::Gamma, |c, v| c.gamma[1] = v),
        (Field::R, |c, v| c.r[1] = v),
        (Field::Tau, |c, v| c.tau[0] = v),
        (Field::Theta0, |c, v| c.theta0[1] = v),
    ];
    let mut refused = 0;
    for (field, set) in setters {
        for v in extremes {
            let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
            set(&mut cfg, v);
            let Err(e) = cfg.validate() else { continue };
            refused += 1;
            let msg = e.to_string();
            assert!(msg.len() < 200, "{msg}");
            let name = match e.index {
                Some(i) => format!("{}[{i}]", e.field),
                None => e.field.to_string(),
            };
            assert!(msg.starts_with(&format!("{name} = ")), "{msg}");
            // The value shown is the one written, in Python's repr form.
            if e.field == field {
                assert!(msg.contains(&PyFloat(v).to_string()), "{msg}");
            }
        }
    }
    assert!(refused >= 60, "{refused}");
}

#[test]
fn step_messages_use_python_repr() {
    let mut ctrl = example(Mode::Paper);
    let e = ctrl.step(&[0.7, 0.0], 0.0, 0.5, 0.0, 1e-3).unwrap_err();
    assert_eq!(
        e.to_string(),
        "barrier violated at stage 1: |z_1| = 0.7 >= kb_1 = 0.6"
    );
    let e = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-320).unwrap();
    assert!(e.u.is_finite());
    let e = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, -1e-5).unwrap_err();
    assert_eq!(e.to_string(), "dt = -1e-05: must be finite and > 0");
}

#[test]
fn a_huge_dt_far_from_the_barrier_is_blamed_on_dt() {
    // With leakage, the rule `2 r_i dt <= 1` refuses it before the law runs.
    let mut ctrl = example(Mode::Paper);
    let e = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e308).unwrap_err();
    assert_eq!(
        e.to_string(),
        "dt = 1e+308: too large for the leakage r_1, must be <= 1/(2 r_1) = 50.0 \
         (a larger step drives theta_hat_1 negative)"
    );
    // Without leakage the estimate overflows, and the overflow is blamed on dt.
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.r = [0.0, 0.0];
    let mut ctrl: ExampleA = Controller::new(cfg).unwrap();
    let before = *ctrl.state();
    let e = ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e308).unwrap_err();
    assert_eq!(
        e,
        StepError::NonFinite {
            quantity: Quantity::ThetaHat,
            index: 1,
            cause: Cause::LargeDt { dt: 1e308 }
        }
    );
    let msg = e.to_string();
    assert!(msg.contains("dt = 1e+308 is too large"), "{msg}");
    assert!(!msg.contains("barrier"), "{msg}");
    assert_eq!(*ctrl.state(), before);
}

#[test]
fn a_huge_estimate_is_blamed_on_the_estimate() {
    let mut ctrl = example(Mode::Paper);
    ctrl.set_state(State {
        initialized: false,
        theta_hat: [1e308, 0.0],
        s: [0.0; 2],
    });
    let e = ctrl.step(&[0.5, 0.0], 0.0, 0.0, 0.0, 1e-3).unwrap_err();
    assert_eq!(
        e,
        StepError::NonFinite {
            quantity: Quantity::Varrho,
            index: 1,
            cause: Cause::LargeEstimate { theta_hat: 1e308 }
        }
    );
    assert!(
        e.to_string().contains("the estimate 1e+308 is too large"),
        "{e}"
    );
}

#[test]
fn an_overflow_next_to_a_tiny_barrier_is_blamed_on_the_barrier() {
    let mut cfg = presets::example_a_config(Mode::Paper).unwrap();
    cfg.kb[0] = 1e-150;
    let mut ctrl = Controller::new(cfg).unwrap();
    let x1 = 1e-150 * (1.0 - 1e-15);
    let e = ctrl.step(&[x1, 0.0], 0.0, 0.0, 0.0, 1e-3).unwrap_err();
    let StepError::NonFinite {
        quantity,
        index,
        cause: Cause::Barrier { margin },
    } = e
    else {
        panic!("{e:?}")
    };
    assert_eq!((quantity, index), (Quantity::Varrho, 1));
    assert!(margin > 0.0 && margin < 1e-160, "{margin}");
    assert!(e.to_string().contains("too close to the barrier"), "{e}");
    assert!(e.to_string().len() < 200);
}

#[test]
fn fixed_time_bound_blames_an_infinite_nbar() {
    let cfg = presets::example_a_config(Mode::Paper).unwrap();
    let consts = AnalysisConstants::recipe(&cfg, [f64::INFINITY, 0.0]);
    let e = FixedTimeBound::new(&cfg, &consts).unwrap_err();
    assert_eq!(
        e,
        BoundError::InvalidConstant {
            name: "nbar",
            index: Some(0),
            value: f64::INFINITY
        }
    );
    assert_eq!(
        e.to_string(),
        "nbar[0] = inf: must be finite and >= 0 for the fixed-time bound"
    );
}
