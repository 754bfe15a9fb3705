//! Conformance: every reference vector file (in `tests/data/vectors`)
//! is replayed open loop, and u, z, varrho, Theta_hat and s must match within the file's
//! tolerance, for the compile-time-sized presets and for the run-time-sized controller.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;

use common::{config_from_json, replay, VECTORS};
use fxtc_core::{presets, Controller, DynController, Mode};
use serde_json::Value;

fn file(name: &str) -> Value {
    let text = VECTORS.iter().find(|(n, _)| *n == name).unwrap().1;
    serde_json::from_str(text).unwrap()
}

#[test]
fn every_vector_conforms_with_the_run_time_sized_controller() {
    for (name, text) in VECTORS {
        let v: Value = serde_json::from_str(text).unwrap();
        let mut ctrl = DynController::new(config_from_json(&v["config"])).unwrap();
        let (n, worst) = replay(&mut ctrl, &v);
        assert!(n >= 100, "{name}: only {n} steps");
        println!("{name}: {n} steps, worst error {worst:.3e} of the tolerance");
    }
}

#[test]
fn presets_equal_the_vector_configs_and_conform() {
    let a = file("example_a_paper");
    assert_eq!(
        presets::example_a_config(Mode::Paper).unwrap(),
        config_from_json(&a["config"])
    );
    let mut c = Controller::new(presets::example_a_config(Mode::Paper).unwrap()).unwrap();
    replay(&mut c, &a);

    let ac = file("example_a_compensated");
    assert_eq!(
        presets::example_a_config(Mode::Compensated).unwrap(),
        config_from_json(&ac["config"])
    );
    let mut c = Controller::new(presets::example_a_config(Mode::Compensated).unwrap()).unwrap();
    replay(&mut c, &ac);

    let em = file("electromechanical_paper");
    let cfg = presets::electromechanical_config(Mode::Paper).unwrap();
    assert_eq!(cfg, config_from_json(&em["config"]));
    let mut c = Controller::new(cfg).unwrap();
    replay(&mut c, &em);
}

#[test]
fn reset_replays_identically() {
    let v = file("example_a_compensated");
    let mut ctrl = DynController::new(config_from_json(&v["config"])).unwrap();
    replay(&mut ctrl, &v);
    ctrl.reset();
    assert_eq!(*ctrl.state(), ctrl.initial_state());
    assert!(ctrl.last_output().is_none());
    replay(&mut ctrl, &v);
}
