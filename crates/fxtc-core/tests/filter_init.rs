//! The filter initialisation option: `Virtual` (the default, `s_i(0) = varrho_{i-1}(0)`) and
//! `State` (`s_i(0) = x_i(0)`).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use fxtc_core::presets;
use fxtc_core::{Controller, Field, FilterInit, Mode, Problem, StepError};

#[test]
fn the_default_is_virtual_and_names_round_trip() {
    assert_eq!(FilterInit::default(), FilterInit::Virtual);
    for mode in [Mode::Paper, Mode::Compensated] {
        assert_eq!(
            presets::example_a_config(mode).unwrap().filter_init,
            FilterInit::Virtual
        );
        assert_eq!(
            presets::electromechanical_config(mode).unwrap().filter_init,
            FilterInit::Virtual
        );
    }
    for init in [FilterInit::Virtual, FilterInit::State] {
        assert_eq!(FilterInit::from_name(init.name()).unwrap(), init);
    }
    let e = FilterInit::from_name("measured").unwrap_err();
    assert_eq!(
        (e.field, e.problem),
        (Field::FilterInit, Problem::UnknownFilterInit)
    );
    assert_eq!(
        e.to_string(),
        "filter_init: unknown filter initialisation, expected \"virtual\" or \"state\""
    );
}

#[test]
fn virtual_starts_the_filter_at_the_virtual_control() {
    let mut ctrl = Controller::new(presets::example_a_config(Mode::Paper).unwrap()).unwrap();
    let out = *ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
    let [t1, t2] = [out.stages()[0], out.stages()[1]];
    assert_eq!(t2.s, t1.varrho);
    assert_eq!(t2.w, 0.0);
    assert_eq!(t2.z, -0.3 - t1.varrho);
}

#[test]
fn state_starts_the_filter_at_the_measured_state() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let mut cfg = presets::electromechanical_config(mode).unwrap();
        cfg.filter_init = FilterInit::State;
        let mut ctrl = Controller::new(cfg).unwrap();
        let x = [0.2, 0.1, -0.4];
        let out = *ctrl.step(&x, 0.0, 1.0, 0.0, 1e-4).unwrap();
        let t = out.stages();
        for i in 1..3 {
            assert_eq!(t[i].s, x[i], "stage {}", i + 1);
            assert_eq!(t[i].z, 0.0, "stage {}", i + 1);
            assert_eq!(t[i].w, x[i] - t[i - 1].varrho);
            let s_dot = -t[i].w / cfg.tau[i - 1];
            assert!((t[i].s_dot - s_dot).abs() <= 1e-14 * s_dot.abs());
        }
        // The filters then follow the virtual controls as usual.
        let s_next = ctrl.state().s;
        for i in 0..2 {
            let (s, v) = (t[i + 1].s, t[i].varrho);
            let want = v + (s - v) * (-1e-4 / cfg.tau[i]).exp();
            assert!((s_next[i] - want).abs() <= 1e-12 * want.abs().max(1.0));
        }
        // After a reset the next step initialises again from the state.
        ctrl.reset();
        let again = *ctrl.step(&x, 0.0, 1.0, 0.0, 1e-4).unwrap();
        assert_eq!(again, out);
    }
}

#[test]
fn state_admits_a_start_that_virtual_refuses() {
    let x0 = [0.5, 0.0];
    let cfg = presets::example_a_config(Mode::Paper).unwrap();
    let mut virt = Controller::new(cfg).unwrap();
    let err = virt.step(&x0, 0.0, 0.5, 0.0, 1e-3).unwrap_err();
    assert!(
        matches!(err, StepError::BarrierViolation { index: 2, .. }),
        "{err}"
    );
    assert!(!virt.state().initialized);

    let mut cfg = cfg;
    cfg.filter_init = FilterInit::State;
    let mut state = Controller::new(cfg).unwrap();
    let out = state.step(&x0, 0.0, 0.5, 0.0, 1e-3).unwrap();
    assert_eq!(out.stages()[1].z, 0.0);
    assert!(out.u.is_finite());
}

#[test]
fn a_refused_first_step_leaves_the_filters_uninitialised() {
    let mut cfg = presets::example_a_config(Mode::Compensated).unwrap();
    cfg.filter_init = FilterInit::State;
    let mut ctrl = Controller::new(cfg).unwrap();
    let before = *ctrl.state();
    assert!(ctrl.step(&[0.7, 0.0], 0.0, 0.5, 0.0, 1e-3).is_err());
    assert_eq!(*ctrl.state(), before);
    assert!(ctrl.step(&[0.2, 3.0], 0.0, 0.5, 0.0, 1e-3).is_ok());
}
