//! Zero allocations on the step path, measured with a counting global allocator, for the
//! compile-time-sized and the run-time-sized controller.
//!
//! The allocator counts every thread, so this test runs without the test harness
//! (`harness = false`): the harness's own threads would otherwise allocate during the
//! measured region now and then.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;

use std::alloc::System;

use common::{config_from_json, VECTORS};
use fxtc_core::{presets, Controller, DynController, Mode};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

const STEPS: usize = 100_000;

/// Closed loop of Example A (74) without fault, plant by one RK4 step per sample, inside the
/// measured region (the plant allocates nothing either).
fn run<const N: usize, const L: usize, const D: usize>(ctrl: &mut Controller<N, L, D>) -> f64 {
    let f = |x: [f64; 2], u: f64| [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u];
    let dt = 1e-3;
    let mut x = [0.2, -0.3];
    let mut acc = 0.0;
    for k in 0..STEPS {
        let t = k as f64 * dt;
        let out = ctrl
            .step(&x, 0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin(), dt)
            .unwrap();
        let u = out.u;
        acc += out.stages()[0].z.abs();
        let k1 = f(x, u);
        let k2 = f([x[0] + 0.5 * dt * k1[0], x[1] + 0.5 * dt * k1[1]], u);
        let k3 = f([x[0] + 0.5 * dt * k2[0], x[1] + 0.5 * dt * k2[1]], u);
        let k4 = f([x[0] + dt * k3[0], x[1] + dt * k3[1]], u);
        for i in 0..2 {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    acc
}

fn main() {
    // Build outside the region (construction does not allocate either, but it is not the
    // property under test).
    let mut fixed = Controller::new(presets::example_a_config(Mode::Paper).unwrap()).unwrap();
    let v: serde_json::Value = serde_json::from_str(VECTORS[1].1).unwrap();
    let mut dynamic = Box::new(DynController::new(config_from_json(&v["config"])).unwrap());

    let region = Region::new(GLOBAL);
    let a = run(&mut fixed);
    let b = run(&mut *dynamic);
    fixed.reset();
    dynamic.reset();
    let stats = region.change();

    println!(
        "{} steps x 2 controllers: allocations {}, deallocations {}, reallocations {}, bytes {}",
        STEPS, stats.allocations, stats.deallocations, stats.reallocations, stats.bytes_allocated
    );
    assert!(a.is_finite() && b.is_finite());
    assert_eq!(stats.allocations, 0);
    assert_eq!(stats.deallocations, 0);
    assert_eq!(stats.reallocations, 0);
    assert_eq!(stats.bytes_allocated, 0);
    println!("test no_allocation_in_100k_steps ... ok");
}
