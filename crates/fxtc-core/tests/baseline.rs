//! The baselines of `fxtc_core::baseline`: golden values of the Python classes, the
//! validation messages, the step errors (each leaving the state unchanged) and the bank-lane
//! interface.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use fxtc_core::bank::Lane;
use fxtc_core::baseline::{Baseline, Gains, Kind, State};
use fxtc_core::{Cause, Field, Input, Problem, Quantity, StepError};
use proptest::prelude::*;

// ---------------------------------------------------------------- golden values

/// Gains of the golden cases; order `n` takes the first `n` (`n - 1` for `tau`).
const K: [f64; 3] = [3.0, 8.0, 15.0];
const TAU: [f64; 2] = [0.02, 0.01];
const C: [f64; 3] = [0.05, 0.2, 0.4];
const KB: [f64; 3] = [1.5, 6.0, 40.0];
const KI: [f64; 3] = [0.5, 20.0, 0.0];
const DT: f64 = 2e-3;
const STEPS: usize = 20;
/// The steps whose `u` is recorded.
const REC: [usize; 5] = [0, 1, 2, 9, 19];

/// The open-loop inputs of step `k` (exact binary arithmetic, the same bits in Python):
/// `(x_1 .. x_3, xd, xd_dot, xd_ddot)`; order `n` takes `x_1 .. x_n`.
fn inputs(k: usize) -> ([f64; 3], f64, f64, f64) {
    let t = k as f64 * DT;
    let x = [0.2 - 0.5 * t, -0.3 + 2.0 * t, 0.1 + 0.25 * t * t];
    (x, 0.1 * t, 0.1, 0.0)
}

/// One golden case: `u` at the steps [`REC`], and `z`, the filters `s` and the integrators
/// after step `STEPS - 1`.
struct Golden {
    kind: Kind,
    feedforward: bool,
    order: usize,
    u: Vec<f64>,
    z: Vec<f64>,
    s: Vec<f64>,
    integral: Vec<f64>,
}

/// The golden cases of `data/baseline_golden.txt`, one a line. Computed once by the Python
/// classes `fxtc.baselines.DSCBaseline(K, TAU, kb=KB, feedforward=ff)`,
/// `fxtc.baselines.BLFBaseline(K, C, KB, TAU, feedforward=ff)` and
/// `fxtc.claims.integral.IntegralBaseline(K, KI, TAU, feedforward=ff)` (the gains truncated
/// to the order), stepped `STEPS` times with `step(x[:n], xd, xd_dot, xd_ddot, DT)` on the
/// inputs of [`inputs`]; `u` at the steps [`REC`], then `z`, `filter_state` and `integral`
/// (zeros for DSC and BLF). Printed with `repr` (the shortest digits that round-trip, at most
/// 17 significant; `str::parse` gives back the same bits). `fxtc.claims.batch.BaselineBank`
/// gives the same bits on these inputs.
fn golden() -> Vec<Golden> {
    let nums = |field: &str| -> Vec<f64> {
        field
            .split_whitespace()
            .map(|v| v.parse().unwrap_or_else(|e| panic!("{v:?}: {e}")))
            .collect()
    };
    include_str!("data/baseline_golden.txt")
        .lines()
        .filter(|line| !line.starts_with('#'))
        .map(|line| {
            let fields: Vec<&str> = line.split('|').collect();
            let [case, u, z, s, integral] = fields[..] else {
                panic!("not five fields: {line}");
            };
            let case: Vec<&str> = case.split_whitespace().collect();
            let g = Golden {
                kind: Kind::from_name(case[0]).unwrap(),
                feedforward: case[1].parse().unwrap(),
                order: case[2].parse().unwrap(),
                u: nums(u),
                z: nums(z),
                s: nums(s),
                integral: nums(integral),
            };
            let lens = [g.u.len(), g.z.len(), g.s.len(), g.integral.len()];
            assert_eq!(lens, [REC.len(), g.order, g.order - 1, g.order], "{line}");
            g
        })
        .collect()
}

/// The golden gains of `kind` at order `n` (reported bounds `KB` for DSC, none for the
/// integral baseline, as in the Python calls above).
fn gains(kind: Kind, n: usize, ff: bool) -> Gains<'static> {
    let g = Gains::new(&K[..n], &TAU[..n - 1]).feedforward(ff);
    match kind {
        Kind::Dsc => g.kb(&KB[..n]),
        Kind::Blf => g.kb(&KB[..n]).c(&C[..n]),
        Kind::Integral => g.ki(&KI[..n]),
    }
}

/// `a` within a relative 1e-12 of `b` (exactly, for `b = 0`).
fn close(a: f64, b: f64) -> bool {
    if b == 0.0 {
        a == 0.0
    } else {
        (a - b).abs() <= 1e-12 * b.abs()
    }
}

fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!(close(*a, *b), "{what}[{i}]: {a:e} vs {b:e}");
    }
}

/// Runs golden case `g` on a `Baseline<N>` and checks it; returns every `u`.
fn run_golden<const N: usize>(g: &Golden) -> Vec<f64> {
    let name = format!("{} ff={} n={} N={N}", g.kind.name(), g.feedforward, g.order);
    let mut b = Baseline::<N>::new(g.kind, &gains(g.kind, g.order, g.feedforward)).unwrap();
    let mut us = Vec::new();
    let mut last = None;
    for k in 0..STEPS {
        let (x, xd, xd_dot, xd_ddot) = inputs(k);
        let out = b.step(&x[..g.order], xd, xd_dot, xd_ddot, DT).unwrap();
        assert_eq!(out.u, out.varrho()[g.order - 1]);
        us.push(out.u);
        last = Some(out);
    }
    let rec: Vec<f64> = REC.iter().map(|&k| us[k]).collect();
    assert_close(&format!("{name} u"), &rec, &g.u);
    // The first step involves no exp: the same bits as Python.
    assert_eq!(us[0].to_bits(), g.u[0].to_bits(), "{name} u at step 0");
    assert_close(&format!("{name} z"), last.unwrap().z(), &g.z);
    assert_close(&format!("{name} s"), b.filter_state(), &g.s);
    assert_close(&format!("{name} integral"), b.integral(), &g.integral);
    us
}

#[test]
fn golden_values_of_the_python_classes() {
    let mut seen = std::collections::HashSet::new();
    for g in &golden() {
        seen.insert((g.kind.name(), g.feedforward, g.order));
        let wide = run_golden::<3>(g);
        // The capacity does not change a bit.
        let tight = match g.order {
            1 => run_golden::<1>(g),
            2 => run_golden::<2>(g),
            _ => run_golden::<3>(g),
        };
        assert_eq!(
            wide.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            tight.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    // Every kind, with and without feedforward, at orders 1, 2 and 3.
    assert_eq!(seen.len(), 18);
}

#[test]
fn feedforward_and_integral_action_change_the_control() {
    // A test of the golden table itself: the cases differ where the law says they must.
    let cases = golden();
    let find = |kind, ff, n| {
        cases
            .iter()
            .find(|g| g.kind == kind && g.feedforward == ff && g.order == n)
            .unwrap()
    };
    for n in 1..=3 {
        for kind in Kind::ALL {
            assert_ne!(find(kind, false, n).u, find(kind, true, n).u);
        }
        assert_ne!(find(Kind::Dsc, true, n).u, find(Kind::Integral, true, n).u);
        assert_ne!(find(Kind::Dsc, true, n).u, find(Kind::Blf, true, n).u);
        // The first step of DSC and the integral baseline agree (I_i(0) = 0).
        assert_eq!(
            find(Kind::Dsc, true, n).u[0],
            find(Kind::Integral, true, n).u[0]
        );
    }
}

#[test]
fn first_step_sets_the_filters_to_their_inputs() {
    for kind in Kind::ALL {
        let mut b = Baseline::<3>::new(kind, &gains(kind, 3, true)).unwrap();
        assert!(!b.initialized());
        assert_eq!(b.filter_state(), &[0.0, 0.0]);
        let (x, xd, xd_dot, xd_ddot) = inputs(0);
        let out = b.step(&x, xd, xd_dot, xd_ddot, DT).unwrap();
        assert!(b.initialized());
        // s_i(0) = varrho_{i-1}(0): z_i = x_i - varrho_{i-1}, and the filters stay there.
        assert_eq!(out.z()[1], x[1] - out.varrho()[0]);
        assert_eq!(out.z()[2], x[2] - out.varrho()[1]);
        assert_eq!(b.filter_state(), &out.varrho()[..2]);
        // The integrators advance by dt z after the step.
        let want: Vec<f64> = if kind == Kind::Integral {
            out.z().iter().map(|z| 0.0 + DT * z).collect()
        } else {
            vec![0.0; 3]
        };
        assert_eq!(b.integral(), &want[..]);
        b.reset();
        assert_eq!(*b.state(), State::default());
        assert_eq!(b, Baseline::<3>::new(kind, &gains(kind, 3, true)).unwrap());
    }
}

#[test]
fn integral_of_a_stage_without_gain_still_runs() {
    let mut b = Baseline::<2>::new(
        Kind::Integral,
        &Gains::new(&[1.0, 2.0], &[0.1]).ki(&[0.0, 0.0]),
    )
    .unwrap();
    let dsc = Baseline::<2>::new(Kind::Dsc, &Gains::new(&[1.0, 2.0], &[0.1])).unwrap();
    let mut d = dsc;
    for k in 0..5 {
        let (x, xd, xd_dot, xd_ddot) = inputs(k);
        let u = b.step(&x[..2], xd, xd_dot, xd_ddot, DT).unwrap().u;
        let v = d.step(&x[..2], xd, xd_dot, xd_ddot, DT).unwrap().u;
        assert_eq!(u.to_bits(), v.to_bits(), "ki = 0 is DSC, step {k}");
    }
    assert!(b.integral().iter().all(|v| *v != 0.0));
    assert_eq!(d.integral(), &[0.0, 0.0]);
}

// ---------------------------------------------------------------- accessors and the lane

#[test]
fn accessors_return_the_gains() {
    let b = Baseline::<4>::new(Kind::Blf, &gains(Kind::Blf, 3, false)).unwrap();
    assert_eq!(b.kind(), Kind::Blf);
    assert_eq!(b.order(), 3);
    assert!(!b.feedforward());
    assert_eq!(b.k(), &K);
    assert_eq!(b.tau(), &TAU);
    assert_eq!(b.kb(), &KB);
    assert_eq!(b.c(), &C);
    assert_eq!(b.ki(), &[0.0; 3]);
    let i = Baseline::<3>::new(Kind::Integral, &gains(Kind::Integral, 3, true).c(&C)).unwrap();
    assert_eq!(i.kb(), &[f64::INFINITY; 3]);
    assert_eq!(i.c(), &[0.0; 3], "c is ignored by the integral baseline");
    assert_eq!(i.ki(), &KI);
    for kind in Kind::ALL {
        assert_eq!(Kind::from_name(kind.name()), Some(kind));
    }
    assert_eq!(Kind::from_name("DSC"), None);
}

/// Steps any lane without shared data, as a bank does.
fn lane_step<const N: usize, T: Lane<N, Shared = ()>>(
    lane: &mut T,
    x: &[f64],
    z: &mut [f64; N],
) -> Result<f64, StepError> {
    lane.step(&(), x, [0.0, 0.5, 0.0], 1e-3, z)
}

#[test]
fn lane_interface() {
    let mut b = Baseline::<4>::new(
        Kind::Dsc,
        &Gains::new(&[7.0, 40.0], &[0.01]).kb(&[0.6, f64::INFINITY]),
    )
    .unwrap();
    assert_eq!(Lane::<4>::order(&b), 2);
    assert_eq!(
        b.barriers(),
        [0.6, f64::INFINITY, f64::INFINITY, f64::INFINITY]
    );
    let mut alone = b;
    let mut z = [9.0; 4];
    let u = lane_step(&mut b, &[0.2, -0.3], &mut z).unwrap();
    let out = alone.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3).unwrap();
    assert_eq!(u.to_bits(), out.u.to_bits());
    assert_eq!(
        z,
        [out.z[0], out.z[1], 9.0, 9.0],
        "entries beyond the order are left alone"
    );
    assert_eq!(b, alone);
    // An error leaves the lane and z untouched.
    let before = b;
    let err = lane_step(&mut b, &[0.2], &mut z).unwrap_err();
    assert_eq!(
        err,
        StepError::InputLength {
            expected: 2,
            got: 1
        }
    );
    assert_eq!(b, before);
    assert_eq!(z, [out.z[0], out.z[1], 9.0, 9.0]);
    // A DSC lane with bounds never enforces them.
    assert!(lane_step(&mut b, &[5.0, 50.0], &mut z).is_ok());
}

// ---------------------------------------------------------------- validation

fn err(kind: Kind, g: &Gains<'_>) -> fxtc_core::ConfigError {
    Baseline::<3>::new(kind, g).unwrap_err()
}

#[test]
fn validation_names_field_index_and_value() {
    let k2 = [1.0, 2.0];
    let t1 = [0.01];
    let base = Gains::new(&k2, &t1);
    let cases: Vec<(Kind, Gains<'_>, Field, Option<usize>, &str)> = vec![
        (
            Kind::Dsc,
            Gains::new(&[], &[]),
            Field::Order,
            None,
            "order = 0: must be > 0",
        ),
        (
            Kind::Dsc,
            Gains::new(&[1.0; 4], &[1.0; 3]),
            Field::Order,
            None,
            "order = 4: exceeds this controller type's capacity 3",
        ),
        (
            Kind::Dsc,
            Gains::new(&[1.0, 0.0], &t1),
            Field::K,
            Some(1),
            "k[1] = 0.0: must be > 0",
        ),
        (
            Kind::Blf,
            Gains::new(&[f64::NAN, 1.0], &t1),
            Field::K,
            Some(0),
            "k[0] = nan: must be finite",
        ),
        (
            Kind::Dsc,
            Gains::new(&k2, &[0.1, 0.2]),
            Field::Tau,
            None,
            "tau: expected 1 entries, got 2",
        ),
        (
            Kind::Integral,
            Gains::new(&k2, &[-1.0]),
            Field::Tau,
            Some(0),
            "tau[0] = -1.0: must be > 0",
        ),
        (
            Kind::Dsc,
            Gains::new(&k2, &[1e-320]),
            Field::Tau,
            Some(0),
            "tau[0] = 1e-320: 1/tau overflows, no step could be computed",
        ),
        (Kind::Blf, base.c(&k2), Field::Kb, None, "kb: missing"),
        (Kind::Blf, base.kb(&k2), Field::C, None, "c: missing"),
        (Kind::Integral, base.kb(&k2), Field::Ki, None, "ki: missing"),
        (
            Kind::Blf,
            base.kb(&[1.0, f64::INFINITY]).c(&k2),
            Field::Kb,
            Some(1),
            "kb[1] = inf: must be finite",
        ),
        (
            Kind::Blf,
            base.kb(&[1e200, 1.0]).c(&k2),
            Field::Kb,
            Some(0),
            "kb[0] = 1e+200: kb^2 overflows, no step could be computed",
        ),
        (
            Kind::Blf,
            base.kb(&[1.0, 1e-200]).c(&k2),
            Field::Kb,
            Some(1),
            "kb[1] = 1e-200: kb^2 overflows, no step could be computed",
        ),
        (
            Kind::Blf,
            base.kb(&k2).c(&[0.0, 1.0]),
            Field::C,
            Some(0),
            "c[0] = 0.0: must be > 0",
        ),
        (
            Kind::Dsc,
            base.kb(&[f64::NEG_INFINITY, 1.0]),
            Field::Kb,
            Some(0),
            "kb[0] = -inf: must be > 0",
        ),
        (
            Kind::Integral,
            base.kb(&[1.0, f64::NAN]).ki(&k2),
            Field::Kb,
            Some(1),
            "kb[1] = nan: must be finite",
        ),
        (
            Kind::Dsc,
            base.kb(&[1.0]),
            Field::Kb,
            None,
            "kb: expected 2 entries, got 1",
        ),
        (
            Kind::Integral,
            base.ki(&[0.0, -0.5]),
            Field::Ki,
            Some(1),
            "ki[1] = -0.5: must be >= 0",
        ),
        (
            Kind::Integral,
            base.ki(&[f64::INFINITY, 0.5]),
            Field::Ki,
            Some(0),
            "ki[0] = inf: must be finite",
        ),
        (
            Kind::Integral,
            base.ki(&[1.0, 2.0, 3.0]),
            Field::Ki,
            None,
            "ki: expected 2 entries, got 3",
        ),
    ];
    for (kind, g, field, index, msg) in cases {
        let e = err(kind, &g);
        assert_eq!(e.to_string(), msg, "{kind:?} {g:?}");
        assert_eq!((e.field, e.index), (field, index), "{msg}");
        assert!(msg.len() < 200);
    }
    // Accepted edge values: ki = 0, reported bounds +inf, unused gains of any value.
    assert!(Baseline::<3>::new(Kind::Integral, &base.ki(&[0.0, 0.0])).is_ok());
    assert!(Baseline::<3>::new(Kind::Dsc, &base.kb(&[f64::INFINITY, 2.0])).is_ok());
    assert!(Baseline::<3>::new(Kind::Dsc, &base.c(&[f64::NAN]).ki(&[-1.0])).is_ok());
    assert!(Baseline::<1>::new(Kind::Blf, &Gains::new(&[1.0], &[]).kb(&[1.0]).c(&[1.0])).is_ok());
    assert_eq!(
        err(Kind::Blf, &base.kb(&k2).c(&[1.0, -2.0])).problem,
        Problem::NotPositive
    );
}

// ---------------------------------------------------------------- step errors

/// `b.step(..)` fails with `want` and leaves `b` exactly as it was.
fn refused<const N: usize>(
    b: &mut Baseline<N>,
    x: &[f64],
    refs: [f64; 3],
    dt: f64,
    want: StepError,
) {
    let before = *b;
    let got = b.step(x, refs[0], refs[1], refs[2], dt).unwrap_err();
    assert_eq!(got, want);
    assert_eq!(*b, before);
    assert!(got.to_string().len() < 200);
}

#[test]
fn input_errors() {
    for kind in Kind::ALL {
        let mut b = Baseline::<3>::new(kind, &gains(kind, 2, true)).unwrap();
        b.step(&[0.1, 0.0], 0.0, 0.5, 0.0, 1e-3).unwrap();
        let ok = [0.0, 0.5, 0.0];
        refused(
            &mut b,
            &[0.1],
            ok,
            1e-3,
            StepError::InputLength {
                expected: 2,
                got: 1,
            },
        );
        refused(
            &mut b,
            &[0.1, 0.0, 0.0],
            ok,
            1e-3,
            StepError::InputLength {
                expected: 2,
                got: 3,
            },
        );
        let inf = f64::NEG_INFINITY;
        refused(
            &mut b,
            &[0.1, inf],
            ok,
            1e-3,
            StepError::NonFiniteInput {
                input: Input::X(1),
                value: inf,
            },
        );
        // The first bad input is reported.
        refused(
            &mut b,
            &[inf, inf],
            [inf, 0.5, 0.0],
            -1.0,
            StepError::NonFiniteInput {
                input: Input::X(0),
                value: inf,
            },
        );
        let nan = f64::NAN;
        for (j, input) in [Input::Xd, Input::XdDot, Input::XdDdot]
            .into_iter()
            .enumerate()
        {
            let mut refs = ok;
            refs[j] = f64::INFINITY;
            refused(
                &mut b,
                &[0.1, 0.0],
                refs,
                1e-3,
                StepError::NonFiniteInput {
                    input,
                    value: f64::INFINITY,
                },
            );
        }
        for dt in [0.0, -1e-3, f64::INFINITY] {
            refused(&mut b, &[0.1, 0.0], ok, dt, StepError::InvalidDt { dt });
        }
        // NaN compares unequal: check the variant.
        let before = b;
        assert!(
            matches!(b.step(&[0.1, 0.0], 0.0, 0.5, 0.0, nan), Err(StepError::InvalidDt { dt }) if dt.is_nan())
        );
        assert_eq!(b, before);
    }
}

#[test]
fn blf_barrier_violation_names_the_stage() {
    let mut b = Baseline::<3>::new(Kind::Blf, &gains(Kind::Blf, 3, true)).unwrap();
    refused(
        &mut b,
        &[1.5, 0.0, 0.0],
        [0.0, 0.1, 0.0],
        1e-3,
        StepError::BarrierViolation {
            index: 1,
            z: 1.5,
            kb: 1.5,
        },
    );
    let out = b.step(&[0.2, -0.3, 0.1], 0.0, 0.1, 0.0, 1e-3).unwrap();
    // z_2 = x_2 - s_2 with s_2 = varrho_1 of the first step (the filter moved by dt since).
    let s2 = b.filter_state()[0];
    let x2 = s2 - 6.0;
    refused(
        &mut b,
        &[0.2, x2, 0.1],
        [0.0, 0.1, 0.0],
        1e-3,
        StepError::BarrierViolation {
            index: 2,
            z: x2 - s2,
            kb: 6.0,
        },
    );
    assert!(out.u.is_finite());
}

#[test]
fn non_finite_results_name_quantity_stage_and_cause() {
    // DSC: z_1 = 1e308 - (-1e308) overflows, and with it -k_1 z_1.
    let mut d = Baseline::<2>::new(Kind::Dsc, &Gains::new(&[1.0, 1.0], &[0.01])).unwrap();
    refused(
        &mut d,
        &[1e308, 0.0],
        [-1e308, 0.0, 0.0],
        1e-3,
        StepError::NonFinite {
            quantity: Quantity::Varrho,
            index: 1,
            cause: Cause::LargeTerm {
                term: "proportional",
            },
        },
    );
    // DSC without feedforward: varrho_1 = 1.5e308 sets s_2; then varrho_1 = -1.5e308 and
    // s_2 - varrho_1 overflows in the filter update.
    let mut d = Baseline::<2>::new(
        Kind::Dsc,
        &Gains::new(&[1.0, 1.0], &[0.01]).feedforward(false),
    )
    .unwrap();
    d.step(&[-1e308, 1.5e308], 0.5e308, 0.0, 0.0, 1e-3).unwrap();
    assert_eq!(d.filter_state(), &[1.5e308]);
    refused(
        &mut d,
        &[1e308, 1.5e308],
        [-0.5e308, 0.0, 0.0],
        1e-3,
        StepError::NonFinite {
            quantity: Quantity::FilterState,
            index: 2,
            cause: Cause::LargeFilterError { w: f64::INFINITY },
        },
    );
    // BLF: a huge c_1 times xi_1 near the barrier.
    let mut b =
        Baseline::<1>::new(Kind::Blf, &Gains::new(&[1.0], &[]).kb(&[1.0]).c(&[1e300])).unwrap();
    let z = 1.0 - 1e-12;
    refused(
        &mut b,
        &[z],
        [0.0, 0.0, 0.0],
        1e-3,
        StepError::NonFinite {
            quantity: Quantity::Varrho,
            index: 1,
            cause: Cause::Barrier { margin: 1.0 - z },
        },
    );
    // BLF: the same away from the barrier is the gain's doing.
    let mut b = Baseline::<1>::new(
        Kind::Blf,
        &Gains::new(&[1.0], &[]).kb(&[0.1]).c(&[f64::MAX]),
    )
    .unwrap();
    refused(
        &mut b,
        &[0.04],
        [0.0, 0.0, 0.0],
        1e-3,
        StepError::NonFinite {
            quantity: Quantity::Varrho,
            index: 1,
            cause: Cause::LargeTerm { term: "robust" },
        },
    );
    // Integral: a finite sum of finite terms that overflows.
    let mut i =
        Baseline::<1>::new(Kind::Integral, &Gains::new(&[f64::MAX], &[]).ki(&[0.0])).unwrap();
    refused(
        &mut i,
        &[-1.0],
        [0.0, f64::MAX, 0.0],
        1e-3,
        StepError::NonFinite {
            quantity: Quantity::Varrho,
            index: 1,
            cause: Cause::LargeTerm { term: "sum" },
        },
    );
    let e = StepError::NonFinite {
        quantity: Quantity::Varrho,
        index: 1,
        cause: Cause::LargeTerm {
            term: "proportional",
        },
    };
    assert_eq!(
        e.to_string(),
        "numerical overflow at stage 1: varrho_1 is not finite (the term proportional overflows: \
         a gain or a signal is too large)"
    );
}

// ---------------------------------------------------------------- properties

fn kind_strategy() -> impl Strategy<Value = Kind> {
    prop_oneof![Just(Kind::Dsc), Just(Kind::Blf), Just(Kind::Integral)]
}

/// An input: mostly ordinary, sometimes any f64 at all.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![4 => -2.0..2.0f64, 1 => any::<f64>()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random gains and sequences of up to 40 steps with any inputs: every step gives a
    /// finite `u` and finite filters, or an error of the expected kind that leaves the
    /// baseline bit-for-bit unchanged.
    #[test]
    fn every_error_leaves_the_state_unchanged(
        kind in kind_strategy(),
        n in 1usize..=3,
        ff in any::<bool>(),
        k in proptest::array::uniform3(0.1..50.0f64),
        tau in proptest::array::uniform2(1e-3..0.1f64),
        kb in proptest::array::uniform3(0.5..5.0f64),
        c in proptest::array::uniform3(1e-3..1.0f64),
        ki in proptest::array::uniform3(0.0..10.0f64),
        seq in proptest::collection::vec(
            (proptest::array::uniform3(value()), proptest::array::uniform3(value()),
             prop_oneof![3 => Just(1e-3), 1 => any::<f64>()], 0usize..4),
            1..40),
    ) {
        let g = Gains::new(&k[..n], &tau[..n - 1]).kb(&kb[..n]).c(&c[..n]).ki(&ki[..n]).feedforward(ff);
        let mut b = Baseline::<3>::new(kind, &g).unwrap();
        for (x, refs, dt, len) in seq {
            // Mostly the right length.
            let len = if len == 0 { (n + 1) % 4 } else { n };
            let before = b;
            let bits = |s: &State<3>| (s.initialized, s.s.map(f64::to_bits), s.integral.map(f64::to_bits));
            let mut z = [7.0; 3];
            match Lane::<3>::step(&mut b, &(), &x[..len], refs, dt, &mut z) {
                Ok(u) => {
                    prop_assert!(u.is_finite());
                    prop_assert!(b.initialized());
                    prop_assert!(b.filter_state().iter().all(|v| v.is_finite()));
                    prop_assert!(z.iter().take(n).all(|v| v.is_finite()));
                    prop_assert!(z.iter().skip(n).all(|v| *v == 7.0));
                    if kind == Kind::Blf {
                        for (zi, kbi) in z.iter().zip(b.kb()) {
                            prop_assert!(zi.abs() < *kbi);
                        }
                    }
                }
                Err(e) => {
                    prop_assert_eq!(bits(b.state()), bits(before.state()));
                    prop_assert_eq!(z, [7.0; 3]);
                    let bad_input = !x[..len].iter().chain(&refs).all(|v| v.is_finite());
                    let bad_dt = !(dt.is_finite() && dt > 0.0);
                    match e {
                        StepError::InputLength { expected, got } => {
                            prop_assert_eq!((expected, got), (n, len));
                        }
                        StepError::NonFiniteInput { .. } => prop_assert!(bad_input),
                        StepError::InvalidDt { .. } => prop_assert!(bad_dt && !bad_input),
                        StepError::BarrierViolation { index, kb: kbi, .. } => {
                            prop_assert_eq!(kind, Kind::Blf);
                            prop_assert!(!bad_input && !bad_dt && index >= 1 && index <= n);
                            prop_assert_eq!(kbi, kb[index - 1]);
                        }
                        StepError::NonFinite { index, .. } => {
                            prop_assert!(!bad_input && !bad_dt && index >= 1 && index <= n);
                        }
                        StepError::DtTooLarge { .. } => prop_assert!(false, "no leakage here"),
                    }
                }
            }
        }
    }
}
