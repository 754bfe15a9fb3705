//! The implicit discretisation (`docs/law.md` §8.1): names, the `h -> 0` limit, the bounded
//! power part, single precision and the bank lanes.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::cast_precision_loss
)]

use fxtc_core::bank::{step_block, LawLane, Refs, Run, Sample, Status};
use fxtc_core::{presets, Config, Controller, Discretisation, Field, Mode, Problem};

fn example_a(mode: Mode, d: Discretisation) -> Config<2, 11, 4> {
    let mut cfg = presets::example_a_config(mode).unwrap();
    cfg.discretisation = d;
    cfg
}

#[test]
fn the_default_is_explicit_and_names_round_trip() {
    assert_eq!(Discretisation::default(), Discretisation::Explicit);
    assert_eq!(
        presets::example_a_config(Mode::Paper)
            .unwrap()
            .discretisation,
        Discretisation::Explicit
    );
    for d in [Discretisation::Explicit, Discretisation::Implicit] {
        assert_eq!(Discretisation::from_name(d.name()).unwrap(), d);
    }
    let e = Discretisation::from_name("trapezoidal").unwrap_err();
    assert_eq!(
        (e.field, e.problem),
        (Field::Discretisation, Problem::UnknownDiscretisation)
    );
    assert_eq!(
        e.to_string(),
        "discretisation: unknown discretisation, expected \"explicit\" or \"implicit\""
    );
    let built = Config::<2, 11, 4>::builder(2)
        .discretisation(Discretisation::Implicit)
        .alpha(0.6)
        .beta(2.0)
        .b(1.0)
        .kb(&[0.6, 1.0])
        .c1(&[5.0, 5.0])
        .c2(&[1.0, 1.0])
        .c3(&[0.1, 0.1])
        .a(&[1.0, 1.0])
        .gamma(&[1.0, 1.0])
        .r(&[0.1, 0.1])
        .tau(&[0.02])
        .rbf_diagonal(-5.0, 5.0, 11, 2.0)
        .build()
        .unwrap();
    assert_eq!(built.discretisation, Discretisation::Implicit);
}

/// `u` of one step from a fresh controller at `x` with sampling period `h`.
fn first_u(mode: Mode, d: Discretisation, x: [f64; 2], h: f64) -> f64 {
    let mut ctrl = Controller::new(example_a(mode, d)).unwrap();
    ctrl.step(&x, 0.0, 0.5, 0.0, h).unwrap().u
}

#[test]
fn implicit_tends_to_explicit_at_least_linearly_in_h() {
    for mode in [Mode::Paper, Mode::Compensated] {
        for x in [[0.2, -0.3], [-0.05, 0.4], [0.01, 0.0]] {
            let diffs: Vec<f64> = [1e-3, 1e-4, 1e-5, 1e-6]
                .iter()
                .map(|&h| {
                    (first_u(mode, Discretisation::Implicit, x, h)
                        - first_u(mode, Discretisation::Explicit, x, h))
                    .abs()
                })
                .collect();
            for w in diffs.windows(2) {
                // Ten times smaller h: the difference at least about ten times smaller.
                assert!(w[1] <= 0.12 * w[0], "{mode:?} {x:?}: {diffs:?}");
            }
            assert!(diffs[0] > 0.0);
        }
    }
}

#[test]
fn the_power_part_is_bounded_by_the_prediction() {
    // Near z_1 = 0 the explicit alpha term has the gain c1 |z|^(alpha - 1); the implicit one
    // cannot exceed 2 |c|/h <= 2 |z_1|/h, and keeps the sign of z_1.
    let h = 5e-3;
    for z1 in [1e-8, 1e-6, 1e-4, -1e-4] {
        let mut ctrl = Controller::new(example_a(Mode::Paper, Discretisation::Implicit)).unwrap();
        let out = *ctrl.step(&[z1, 0.0], 0.0, 0.0, 0.0, h).unwrap();
        let t = out.stages()[0];
        let power = t.fixed_time_alpha;
        assert!(
            power.abs() <= 2.0 * z1.abs() / h * (1.0 + 1e-12),
            "{z1}: {power}"
        );
        assert!(power * z1 <= 0.0);
        let mut explicit =
            Controller::new(example_a(Mode::Paper, Discretisation::Explicit)).unwrap();
        let e = explicit
            .step(&[z1, 0.0], 0.0, 0.0, 0.0, h)
            .unwrap()
            .stages()[0];
        assert!(e.fixed_time_alpha.abs() > t.fixed_time_alpha.abs());
    }
}

#[test]
fn single_precision_implicit_steps() {
    let mut cfg = presets::example_a_config_in::<f32>(Mode::Compensated).unwrap();
    cfg.discretisation = Discretisation::Implicit;
    let mut ctrl = Controller::new(cfg).unwrap();
    for k in 0..200 {
        let t = k as f32 * 1e-3;
        let u = ctrl
            .step(&[0.2 - 0.5 * t, -0.3 + t], 0.0, 0.5, 0.0, 1e-3)
            .unwrap()
            .u;
        assert!(u.is_finite());
    }
}

#[test]
fn implicit_bank_lanes_equal_their_controllers() {
    let cfg = example_a(Mode::Paper, Discretisation::Implicit);
    let nets = cfg.rbf;
    let m = 6;
    let mut runs: Vec<Run<2, LawLane<2, 11, 4>>> = (0..m)
        .map(|_| Run::new(LawLane::new(&Controller::new(cfg).unwrap())))
        .collect();
    let mut alone: Vec<Controller<2, 11, 4>> =
        (0..m).map(|_| Controller::new(cfg).unwrap()).collect();
    let mut u = vec![0.0; m];
    let mut done = vec![false; m];
    let mut checked = 0;
    for k in 0..100 {
        let t = k as f64 * 1e-3;
        let x: Vec<f64> = (0..m)
            .flat_map(|i| {
                let a = 0.001 * i as f64;
                [0.2 + a - 0.01 * t, -0.3 + 0.5 * a + 0.05 * (3.0 * t).sin()]
            })
            .collect();
        let s = Sample::new(
            k as u64,
            t,
            1e-3,
            Refs::All(0.0),
            Refs::All(0.5 * t.cos()),
            Refs::All(0.0),
        );
        step_block(&nets, &mut runs, 0, &s, &x, &mut u, None);
        for (i, c) in alone.iter_mut().enumerate() {
            if done[i] {
                continue;
            }
            match c.step(&x[2 * i..2 * i + 2], 0.0, 0.5 * t.cos(), 0.0, 1e-3) {
                Ok(out) => assert_eq!(out.u.to_bits(), u[i].to_bits(), "run {i}, sample {k}"),
                Err(error) => {
                    let expected = Status::Stopped { k: k as u64, error };
                    assert_eq!(runs[i].status, expected);
                    done[i] = true;
                }
            }
        }
        checked += done.iter().filter(|d| !**d).count();
    }
    assert!(checked >= 60, "only {checked} steps compared");
}
