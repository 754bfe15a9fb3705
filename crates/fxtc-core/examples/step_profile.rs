//! A deterministic companion to `cargo bench --bench step`: the Example-A step and its floor
//! as plain loops, for instruction counting and for an interleaved timing that is robust on a
//! shared machine.
//!
//! ```text
//! cargo build --release -p fxtc-core --example step_profile
//! P=target/release/examples/step_profile
//! valgrind --tool=callgrind $P none 20000     # setup only
//! valgrind --tool=callgrind $P step 20000     # + 20,000 steps
//! valgrind --tool=callgrind $P floor 20000    # + 20,000 floors
//! $P time                                     # interleaved step/floor medians and ratio
//! valgrind --tool=callgrind $P bank 20        # + 20 samples of a 10,000-run bank
//! $P bank-time                                # bank cost per controller step (median)
//! ```
//!
//! Instructions per step = (`step` total - `none` total) / 20,000, and likewise for the floor.
//! The floor is the work the step cannot avoid: per stage `i` the RBF sum `P_i` (`l_i`
//! distances and `exp`), one `sqrt`, one `ln` and one `exp` (the `alpha` power), and one `exp`
//! per filter (as `floor/*` in `benches/step.rs`).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::hint::black_box;
use std::time::Instant;

use fxtc_core::bank::{step_block, LawLane, Refs, Run, Sample as BankSample};
use fxtc_core::presets::{self, ExampleA};
use fxtc_core::{math, Controller, Mode};
use nalgebra::SVector;

type Sample = ([f64; 2], f64, f64, f64);

/// 2000 closed-loop samples of Example A (forward Euler, 10 substeps per sample).
fn record(ctrl: &mut ExampleA, dt: f64) -> Vec<Sample> {
    let mut x = [0.2, -0.3];
    let mut data = Vec::with_capacity(2000);
    for k in 0..2000 {
        let t = f64::from(k) * dt;
        let r = (0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin());
        data.push((x, r.0, r.1, r.2));
        let u = ctrl.step(&x, r.0, r.1, r.2, dt).unwrap().u;
        for _ in 0..10 {
            let d = [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u];
            x = [x[0] + dt / 10.0 * d[0], x[1] + dt / 10.0 * d[1]];
        }
    }
    ctrl.reset();
    data
}

fn step(ctrl: &mut ExampleA, s: &Sample, dt: f64) -> f64 {
    let (x, xd, v, a) = s;
    let out = ctrl.step(
        black_box(&x[..]),
        black_box(*xd),
        black_box(*v),
        black_box(*a),
        black_box(dt),
    );
    out.map(|o| o.u).unwrap_or(f64::NAN)
}

fn floor(nets: &[fxtc_core::Rbf<11, 4>], s: &Sample) -> f64 {
    let (x, xd, _, _) = s;
    let mut acc = 0.0;
    let mut zin = SVector::<f64, 4>::zeros();
    for (j, net) in nets.iter().enumerate() {
        zin[j] = black_box(x[j]);
        zin[j + 1] = black_box(*xd);
        acc += net.p(&zin);
        let d = black_box(0.25 + 1e-3 * x[j].abs());
        acc += math::sqrt(d) + math::exp(0.6 * math::ln(d));
        if j > 0 {
            acc += math::exp(black_box(-0.1));
        }
    }
    acc
}

/// Runs of the bank figure.
const RUNS: usize = 10_000;

/// `samples` samples of a bank of [`RUNS`] Example-A runs (run `i` offset by `1e-6 i` from
/// the recorded closed loop); returns the median time per controller step over the samples.
fn bank(ctrl: &ExampleA, data: &[Sample], dt: f64, samples: usize) -> (f64, f64) {
    let nets = ctrl.config().rbf;
    let mut runs = vec![Run::new(LawLane::new(ctrl)); RUNS];
    let mut x = vec![0.0; 2 * RUNS];
    let mut u = vec![0.0; RUNS];
    let mut times = Vec::with_capacity(samples);
    for k in 0..samples {
        let (xs, xd, v, a) = data[k % data.len()];
        for (i, row) in x.chunks_exact_mut(2).enumerate() {
            row[0] = xs[0] + 1e-6 * i as f64;
            row[1] = xs[1];
        }
        let s = BankSample::new(
            k as u64,
            k as f64 * dt,
            dt,
            Refs::All(xd),
            Refs::All(v),
            Refs::All(a),
        );
        let t0 = Instant::now();
        step_block(&nets, &mut runs, 0, &s, &x, &mut u, None);
        times.push(t0.elapsed().as_secs_f64() * 1e9 / RUNS as f64);
    }
    (median(&mut times), u.iter().sum())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "time".into());
    let n: usize = std::env::args()
        .nth(2)
        .map_or(20_000, |s| s.parse().expect("a count"));
    let cfg = presets::example_a_config(Mode::Paper).unwrap();
    let mut ctrl = Controller::new(cfg).unwrap();
    let dt = 1e-3;
    let data = record(&mut ctrl, dt);
    let mut acc = 0.0;
    match mode.as_str() {
        "none" => {}
        "step" => {
            for i in 0..n {
                if i % data.len() == 0 {
                    ctrl.reset();
                }
                acc += step(&mut ctrl, &data[i % data.len()], dt);
            }
        }
        "floor" => {
            for i in 0..n {
                acc += floor(&cfg.rbf, &data[i % data.len()]);
            }
        }
        "time" => {
            // 31 rounds of 20,000 calls each, step and floor interleaved round by round.
            let (mut st, mut fl, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..31 {
                let t0 = Instant::now();
                for i in 0..20_000 {
                    if i % data.len() == 0 {
                        ctrl.reset();
                    }
                    acc += step(&mut ctrl, &data[i % data.len()], dt);
                }
                let s = t0.elapsed().as_secs_f64() * 1e9 / 20_000.0;
                let t0 = Instant::now();
                for i in 0..20_000 {
                    acc += floor(&cfg.rbf, &data[i % data.len()]);
                }
                let f = t0.elapsed().as_secs_f64() * 1e9 / 20_000.0;
                st.push(s);
                fl.push(f);
                ratio.push(s / f);
            }
            println!(
                "step {:.1} ns  floor {:.1} ns  median of per-round ratios {:.3}",
                median(&mut st),
                median(&mut fl),
                median(&mut ratio)
            );
        }
        "bank" => acc += bank(&ctrl, &data, dt, n).1,
        "bank-time" => {
            let (ns, sum) = bank(&ctrl, &data, dt, 500);
            acc += sum;
            println!("bank of {RUNS} runs: {ns:.1} ns per controller step (median of 500 samples)");
        }
        other => panic!("unknown mode {other}: use none, step, floor, time, bank or bank-time"),
    }
    black_box(acc);
}
