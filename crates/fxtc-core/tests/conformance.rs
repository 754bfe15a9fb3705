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
use fxtc_core::{presets, Config, Controller, DynController, Mode};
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

/// The preset equals the configuration of vector file `name` and conforms to its steps.
fn preset_conforms<const N: usize, const L: usize, const D: usize>(
    name: &str,
    preset: Config<N, L, D>,
) {
    let v = file(name);
    assert_eq!(preset, config_from_json(&v["config"]), "{name}");
    replay(&mut Controller::new(preset).unwrap(), &v);
}

#[test]
fn presets_equal_the_vector_configs_and_conform() {
    let example_a = |mode| presets::example_a_config(mode).unwrap();
    preset_conforms("example_a_paper", example_a(Mode::Paper));
    preset_conforms("example_a_compensated", example_a(Mode::Compensated));
    let em = presets::electromechanical_config(Mode::Paper).unwrap();
    preset_conforms("electromechanical_paper", em);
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
