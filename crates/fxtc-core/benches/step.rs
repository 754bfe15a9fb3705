//! Criterion benchmarks of the control step.
//!
//! * `step/*`: `Controller::step` over a recorded closed-loop trajectory (2000 samples of the
//!   example's plant, cycled; `reset()` at each wrap, amortised over 2000 steps);
//! * `floor/*`: only the transcendental functions and distances the step evaluates, on the
//!   same data: per stage one `exp` per RBF node plus its squared distance, one `sqrt`, one
//!   `ln` and one `exp` for the fixed-time powers (`2 beta - 1 = 3` is whole: no call), and
//!   one `exp` per filter. The ratio step/floor is the overhead of everything else.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fxtc_core::presets::{self, motor};
use fxtc_core::{Config, Controller, Discretisation, DynConfig, DynController, Mode, Rbf};
use nalgebra::SVector;

const SAMPLES: usize = 2000;

/// Closed-loop inputs `(x, xd, xd_dot, xd_ddot)` recorded from a forward-Euler run of `f`.
fn record<const N: usize, const L: usize, const D: usize>(
    mut ctrl: Controller<N, L, D>,
    x0: [f64; N],
    dt: f64,
    amp: f64,
    f: impl Fn([f64; N], f64) -> [f64; N],
) -> Vec<([f64; N], f64, f64, f64)> {
    let mut x = x0;
    let mut out = Vec::with_capacity(SAMPLES);
    for k in 0..SAMPLES {
        let t = k as f64 * dt;
        let r = (amp * t.sin(), amp * t.cos(), -amp * t.sin());
        out.push((x, r.0, r.1, r.2));
        let u = ctrl.step(&x, r.0, r.1, r.2, dt).unwrap().u;
        // 10 Euler substeps per sample: accurate enough for a benchmark trajectory.
        for _ in 0..10 {
            let d = f(x, u);
            for i in 0..N {
                x[i] += dt / 10.0 * d[i];
            }
        }
    }
    out
}

fn example_a_plant(x: [f64; 2], u: f64) -> [f64; 2] {
    [x[1] + 0.1 * x[0] * x[0], 0.1 * x[0] * x[1] - 0.2 * x[0] + u]
}

fn em_plant(x: [f64; 3], u: f64) -> [f64; 3] {
    // Controller coordinates [q, q_dot, I/Dm], input u = V/(L Dm), no disturbance.
    let i = x[2] * motor::DM;
    [
        x[1],
        x[2] - (motor::BM * x[1] + motor::NM * x[0].sin()) / motor::DM,
        u - (motor::KB * x[1] + motor::R * i) / (motor::L * motor::DM),
    ]
}

/// `data` rows may be longer than the controller's order (`DynController` has capacity 8):
/// only the first `order` entries of `x` are passed.
fn bench_steps<const N: usize, const M: usize, const L: usize, const D: usize>(
    c: &mut Criterion,
    name: &str,
    ctrl: Controller<N, L, D>,
    data: &[([f64; M], f64, f64, f64)],
    dt: f64,
) {
    let order = ctrl.order();
    let mut ctrl = ctrl;
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            if k == data.len() {
                k = 0;
                ctrl.reset();
            }
            let (x, xd, v, a) = &data[k];
            k += 1;
            let out = ctrl.step(
                black_box(&x[..order]),
                black_box(*xd),
                black_box(*v),
                black_box(*a),
                black_box(dt),
            );
            black_box(out.map(|o| o.u).unwrap_or(f64::NAN))
        });
    });
}

/// The floor: per stage `k`, `l` squared distances and exps, 1 sqrt, 1 ln, 1 exp; plus one exp
/// per filter, on inputs taken from the recorded data.
fn bench_floor<const N: usize, const D: usize>(
    c: &mut Criterion,
    name: &str,
    nets: &[Rbf<11, D>],
    data: &[([f64; N], f64, f64, f64)],
) {
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            if k == data.len() {
                k = 0;
            }
            let (x, xd, _, _) = &data[k];
            k += 1;
            let mut acc = 0.0;
            let mut zin = SVector::<f64, D>::zeros();
            for (i, net) in nets.iter().enumerate() {
                zin[i] = black_box(x[i]);
                zin[i + 1] = black_box(*xd);
                acc += net.p(&zin); // l distances + l exps
                let d = black_box(0.25 + 1e-3 * x[i].abs());
                acc +=
                    fxtc_core::math::sqrt(d) + fxtc_core::math::exp(0.6 * fxtc_core::math::ln(d));
                if i > 0 {
                    acc += fxtc_core::math::exp(black_box(-0.1));
                }
            }
            black_box(acc)
        });
    });
}

/// Records the closed loop of `cfg` with `plant` from `x0` and benchmarks `step` over it as
/// `step/{example}/{mode}`; returns the recorded data.
#[allow(clippy::too_many_arguments)]
fn bench_example<const N: usize, const L: usize, const D: usize>(
    c: &mut Criterion,
    example: &str,
    cfg: Config<N, L, D>,
    x0: [f64; N],
    dt: f64,
    amp: f64,
    plant: impl Fn([f64; N], f64) -> [f64; N],
) -> Vec<([f64; N], f64, f64, f64)> {
    let data = record(Controller::new(cfg).unwrap(), x0, dt, amp, plant);
    let name = format!("step/{example}/{}", cfg.mode.name());
    bench_steps(c, &name, Controller::new(cfg).unwrap(), &data, dt);
    data
}

fn benches(c: &mut Criterion) {
    for mode in [Mode::Paper, Mode::Compensated] {
        let cfg = presets::example_a_config(mode).unwrap();
        let data = bench_example(c, "example_a", cfg, [0.2, -0.3], 1e-3, 0.5, example_a_plant);
        // The implicit discretisation (`docs/law.md` §8.1) on the same inputs.
        let mut implicit = cfg;
        implicit.discretisation = Discretisation::Implicit;
        let name = format!("step/example_a_implicit/{}", mode.name());
        bench_steps(c, &name, Controller::new(implicit).unwrap(), &data, 1e-3);
        if mode == Mode::Paper {
            // Same law through the run-time-sized type the Python binding uses.
            let dyn_cfg: DynConfig = dyn_config_of(&cfg);
            let ctrl = DynController::new(dyn_cfg).unwrap();
            let data8: Vec<([f64; 8], f64, f64, f64)> = data
                .iter()
                .map(|(x, a, b, c)| {
                    let mut x8 = [0.0; 8];
                    x8[..2].copy_from_slice(x);
                    (x8, *a, *b, *c)
                })
                .collect();
            bench_steps(c, "step/example_a_dyn/paper", ctrl, &data8, 1e-3);
            bench_floor(c, "floor/example_a", &cfg.rbf, &data);
        }
    }
    for mode in [Mode::Paper, Mode::Compensated] {
        let cfg = presets::electromechanical_config(mode).unwrap();
        let x0 = [0.2, 0.0, 0.0];
        let data = bench_example(c, "electromechanical", cfg, x0, 1e-4, 1.0, em_plant);
        if mode == Mode::Paper {
            bench_floor(c, "floor/electromechanical", &cfg.rbf, &data);
        }
    }
    c.bench_function("construct/example_a", |b| {
        b.iter_batched(
            || presets::example_a_config(Mode::Paper).unwrap(),
            |cfg| Controller::new(black_box(cfg)).map(|c| c.order()),
            BatchSize::SmallInput,
        );
    });
}

fn dyn_config_of(cfg: &fxtc_core::Config<2, 11, 4>) -> DynConfig {
    let rbf: Vec<Rbf<64, 10>> = cfg
        .rbf
        .iter()
        .map(|net| {
            let flat: Vec<f64> = net
                .centers()
                .iter()
                .flat_map(|c| c.iter().take(net.dim()).copied())
                .collect();
            Rbf::from_flat(net.dim(), &flat, net.width()).unwrap()
        })
        .collect();
    DynConfig::from_slices(
        2,
        cfg.mode,
        cfg.alpha,
        cfg.beta,
        cfg.b,
        &fxtc_core::Gains {
            kb: &cfg.kb,
            c1: &cfg.c1,
            c2: &cfg.c2,
            c3: &cfg.c3,
            a: &cfg.a,
            gamma: &cfg.gamma,
            r: &cfg.r,
            tau: &cfg.tau[..1],
            theta0: &cfg.theta0,
        },
        &rbf,
    )
    .unwrap()
}

criterion_group! {
    name = step;
    config = Criterion::default().sample_size(60).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(step);
