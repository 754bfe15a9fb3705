//! The controller bank: each run equals its own controller stepped alone, splitting the bank
//! into blocks changes no bit, a failing run stops alone, and the online metrics match their
//! definitions.

use fxtc_core::bank::{step_block, Lane, LawLane, Metrics, Refs, Run, Sample, Status, THRESHOLDS};
use fxtc_core::{presets, Controller, Mode, StepError};

type C = Controller<2, 11, 4>;
type R = Run<2, LawLane<2, 11, 4>>;

fn controller() -> C {
    let cfg = presets::example_a(Mode::Paper).unwrap_or_else(|e| unreachable!("{e}"));
    C::new(cfg).unwrap_or_else(|e| unreachable!("{e}"))
}

/// Closed-loop-like states for run `i` at sample `k` (a deterministic wobble).
fn state(i: usize, k: usize) -> [f64; 2] {
    let a = 0.001 * i as f64;
    let t = k as f64 * 1e-3;
    [0.2 + a - 0.01 * t, -0.3 + a * 0.5 + 0.05 * (3.0 * t).sin()]
}

fn inputs(m: usize, k: usize) -> Vec<f64> {
    (0..m).flat_map(|i| state(i, k)).collect()
}

fn sample(k: usize, xd: &[f64]) -> Sample<'_> {
    let t = k as f64 * 1e-3;
    let mut s = Sample::new(
        k as u64,
        t,
        1e-3,
        Refs::PerRun(xd),
        Refs::All(0.5 * t.cos()),
        Refs::All(0.0),
    );
    s.end = Refs::All(0.05);
    s
}

#[test]
fn each_run_equals_its_controller_alone_and_blocks_do_not_matter() {
    let m = 37;
    let steps = 120;
    let nets = controller().config().rbf;
    let mut whole: Vec<R> = (0..m)
        .map(|_| Run::new(LawLane::new(&controller())))
        .collect();
    let mut split = whole.clone();
    let mut alone: Vec<C> = (0..m).map(|_| controller()).collect();
    let (mut u_whole, mut u_split) = (vec![0.0; m], vec![0.0; m]);
    let (mut z_whole, mut z_split) = (vec![0.0; 2 * m], vec![0.0; 2 * m]);
    let mut done = vec![false; m];
    for k in 0..steps {
        let x = inputs(m, k);
        let xd: Vec<f64> = (0..m).map(|i| 0.01 * i as f64).collect();
        let s = sample(k, &xd);
        step_block(
            &nets,
            &mut whole,
            0,
            &s,
            &x,
            &mut u_whole,
            Some(&mut z_whole),
        );
        // Blocks of 1, 5 and the rest, each with its global offset.
        let mut lo = 0;
        for size in [1, 5, 13, m] {
            let hi = (lo + size).min(m);
            if lo >= hi {
                break;
            }
            step_block(
                &nets,
                &mut split[lo..hi],
                lo,
                &s,
                &x[2 * lo..2 * hi],
                &mut u_split[lo..hi],
                Some(&mut z_split[2 * lo..2 * hi]),
            );
            lo = hi;
        }
        for (i, c) in alone.iter_mut().enumerate() {
            if !done[i] {
                let xd_dot = 0.5 * (k as f64 * 1e-3).cos();
                match c.step(&x[2 * i..2 * i + 2], xd[i], xd_dot, 0.0, 1e-3) {
                    Ok(out) => {
                        assert_eq!(out.u.to_bits(), u_whole[i].to_bits(), "run {i}, sample {k}");
                        assert_eq!(out.terms[0].z.to_bits(), z_whole[2 * i].to_bits());
                    }
                    Err(error) => {
                        let expected = Status::Stopped { k: k as u64, error };
                        assert_eq!(whole[i].status, expected);
                        done[i] = true;
                    }
                }
            }
        }
        assert_eq!(u_whole, u_split);
        assert_eq!(z_whole, z_split);
    }
    for (a, b) in whole.iter().zip(&split) {
        assert_eq!(a.metrics, b.metrics);
        assert_eq!(a.status, b.status);
    }
    for (r, d) in whole.iter().zip(&done) {
        assert_eq!(r.status.is_running(), !d);
        if !d {
            assert_eq!(r.metrics.samples, steps as u64);
        }
    }
}

/// Run `i`'s controller: gains, exponents, filter and mode vary from run to run (the
/// networks, which the bank shares, do not).
fn varied(i: usize) -> C {
    let mode = if i % 3 == 1 {
        Mode::Compensated
    } else {
        Mode::Paper
    };
    let mut cfg = presets::example_a(mode).unwrap_or_else(|e| unreachable!("{e}"));
    let f = 1.0 + 0.07 * (i % 11) as f64;
    cfg.c1[0] *= f;
    cfg.c2[1] /= f;
    cfg.c3[0] *= f;
    cfg.kb[0] = 0.6 + 0.01 * (i % 5) as f64;
    cfg.gamma[1] *= f;
    cfg.a[0] *= f;
    cfg.r[1] *= f;
    cfg.tau[0] *= f;
    cfg.alpha = match i % 3 {
        0 => 0.6,
        1 => 0.55,
        _ => 0.7,
    };
    // 2 beta - 1 whole (a product) or not (an `exp`).
    cfg.beta = match i % 4 {
        0 => 2.0,
        1 => 1.75,
        2 => 2.5,
        _ => 3.0,
    };
    C::new(cfg).unwrap_or_else(|e| unreachable!("{e}"))
}

#[test]
fn grouped_runs_with_their_own_gains_equal_their_controllers_to_the_bit() {
    // 4 groups of four and a tail of three; runs 5 and 14 fail at samples 40 and 75, run 9
    // gets a NaN at sample 60, so groups fall back to one-by-one stepping and back.
    let m = 19;
    let nets = controller().config().rbf;
    let mut alone: Vec<C> = (0..m).map(varied).collect();
    let mut runs: Vec<R> = alone.iter().map(|c| Run::new(LawLane::new(c))).collect();
    let mut u = vec![0.0; m];
    let mut z = vec![0.0; 2 * m];
    let mut failed = vec![None; m];
    for k in 0..150 {
        let mut x = inputs(m, k);
        if k >= 40 {
            x[2 * 5] = 0.95;
        }
        if k >= 75 {
            x[2 * 14 + 1] = 1e3;
        }
        if k == 60 {
            x[2 * 9] = f64::NAN;
        }
        let xd: Vec<f64> = (0..m).map(|i| 0.005 * i as f64).collect();
        let s = sample(k, &xd);
        step_block(&nets, &mut runs, 0, &s, &x, &mut u, Some(&mut z));
        for (i, c) in alone.iter_mut().enumerate() {
            if failed[i].is_some() {
                continue;
            }
            let xd_dot = 0.5 * (k as f64 * 1e-3).cos();
            match c.step(&x[2 * i..2 * i + 2], xd[i], xd_dot, 0.0, 1e-3) {
                Ok(out) => {
                    assert_eq!(out.u.to_bits(), u[i].to_bits(), "run {i}, sample {k}");
                    for q in 0..2 {
                        assert_eq!(out.terms[q].z.to_bits(), z[2 * i + q].to_bits());
                    }
                    assert_eq!(runs[i].lane.state(), c.state(), "run {i}, sample {k}");
                }
                Err(error) => {
                    // Debug text: a NaN in the error compares unequal to itself.
                    let expected = Status::Stopped { k: k as u64, error };
                    assert_eq!(format!("{:?}", runs[i].status), format!("{expected:?}"));
                    failed[i] = Some(k);
                }
            }
        }
    }
    assert_eq!(failed[5], Some(40));
    assert_eq!(failed[9], Some(60));
    assert!(failed[14].is_some());
    // The others fail on their own (these inputs are no closed loop) or run to the end.
    assert!(failed.iter().filter(|f| f.is_none()).count() >= 10);
    for (i, r) in runs.iter().enumerate() {
        let samples = failed[i].unwrap_or(150) as u64;
        assert_eq!(r.metrics.samples, samples, "run {i}");
    }
}

#[test]
fn a_failing_run_stops_alone() {
    let m = 4;
    let nets = controller().config().rbf;
    let mut runs: Vec<R> = (0..m)
        .map(|_| Run::new(LawLane::new(&controller())))
        .collect();
    let mut u = vec![0.0; m];
    for k in 0..10 {
        let mut x = inputs(m, k);
        if k == 3 {
            x[2 * 2] = 0.9; // run 2 leaves the barrier |z_1| < 0.6 at sample 3
        }
        let xd = vec![0.0; m];
        let stopped = step_block(&nets, &mut runs, 0, &sample(k, &xd), &x, &mut u, None);
        assert_eq!(stopped, usize::from(k == 3));
    }
    for (i, r) in runs.iter().enumerate() {
        if i == 2 {
            assert_eq!(r.metrics.samples, 3);
            match r.status {
                Status::Stopped {
                    k,
                    error: StepError::BarrierViolation { index, kb, .. },
                } => {
                    assert_eq!((k, index), (3, 1));
                    assert_eq!(kb, 0.6);
                }
                other => panic!("run 2: {other:?}"),
            }
        } else {
            assert!(r.status.is_running());
            assert_eq!(r.metrics.samples, 10);
        }
    }
    // A halt from outside keeps the first status.
    let mut r = runs[2];
    r.halt(7);
    assert!(matches!(r.status, Status::Stopped { k: 3, .. }));
    let mut r = runs[0];
    r.halt(7);
    assert_eq!(r.status, Status::Halted { k: 7 });
}

#[test]
fn metrics_follow_their_definitions() {
    // One run fed |z_1| = 0.3, 0.04, 0.015, 0.005, 0.005 (xd = 0) with end = 0.004 s.
    let seq = [0.3, 0.04, 0.015, 0.005, 0.005, 0.2];
    let nets = controller().config().rbf;
    let mut run = Run::new(LawLane::new(&controller()));
    for (k, &x1) in seq.iter().enumerate() {
        let t = k as f64 * 1e-3;
        assert!(run
            .step_sample(
                &nets,
                k as u64,
                t,
                0.0045,
                &[x1, -0.3],
                [0.0, 0.0, 0.0],
                1e-3
            )
            .is_some());
    }
    let mt: Metrics<2> = run.metrics;
    assert_eq!(mt.samples, 6);
    assert_eq!(mt.max_abs_z1, 0.3);
    assert_eq!(mt.before_end, 5);
    assert_eq!(mt.after_samples, 1);
    assert_eq!(mt.max_abs_z1_after, 0.2);
    assert_eq!(mt.window_samples, 0); // no sample with t >= 1 s
    assert_eq!(THRESHOLDS, [0.05, 0.02, 0.01]);
    // Last sample outside each band before the end: 0.05 -> k = 0, 0.02 -> 1, 0.01 -> 2.
    assert_eq!(mt.last_outside, [Some(0), Some(1), Some(2)]);
    assert_eq!(mt.settling_sample(0, true), Some(1));
    assert_eq!(mt.settling_sample(2, true), Some(3));
    assert_eq!(mt.settling_sample(2, false), None);
    assert!((mt.barrier_min[0] - (0.6 - 0.3)).abs() < 1e-15);
}

#[test]
fn four_lanes_step_together_only_on_the_usual_path() {
    let nets = controller().config().rbf;
    let mut alone: Vec<C> = (0..4).map(varied).collect();
    let mut lanes: Vec<LawLane<2, 11, 4>> = alone.iter().map(LawLane::new).collect();
    let rows: Vec<[f64; 2]> = (0..4).map(|i| state(i, 3)).collect();
    let refs = [[0.01, 0.5, 0.0]; 4];
    let x = [&rows[0][..], &rows[1][..], &rows[2][..], &rows[3][..]];
    let mut z = [[0.0; 2]; 4];
    let step4 = |lanes: &mut [LawLane<2, 11, 4>], x: [&[f64]; 4], z: &mut [[f64; 2]; 4]| {
        let [a, b, c, d] = lanes else { unreachable!() };
        <LawLane<2, 11, 4> as Lane<2>>::step4(&nets, [a, b, c, d], x, refs, 1e-3, z)
    };
    // The first call initialises the filters: one lane at a time.
    assert_eq!(step4(&mut lanes, x, &mut z), None);
    assert_eq!(lanes[0].state(), LawLane::new(&alone[0]).state());
    for (lane, c) in lanes.iter_mut().zip(alone.iter_mut()) {
        let mut zs = [0.0; 2];
        let u = lane.step(&nets, &rows[0], refs[0], 1e-3, &mut zs).unwrap();
        assert_eq!(u, c.step(&rows[0], 0.01, 0.5, 0.0, 1e-3).unwrap().u);
    }
    for k in 0..20 {
        let u = step4(&mut lanes, x, &mut z).expect("the usual path");
        for (j, c) in alone.iter_mut().enumerate() {
            let out = c.step(x[j], 0.01, 0.5, 0.0, 1e-3).unwrap();
            assert_eq!(out.u.to_bits(), u[j].to_bits(), "lane {j}, sample {k}");
            assert_eq!([out.terms[0].z, out.terms[1].z], z[j]);
            assert_eq!(lanes[j].state(), c.state());
        }
    }
    // A bad input in one lane, or a short row: nothing changes, the caller steps one by one.
    let before = lanes.clone();
    let bad = [f64::INFINITY, 0.0];
    assert_eq!(step4(&mut lanes, [x[0], x[1], &bad, x[3]], &mut z), None);
    assert_eq!(
        step4(&mut lanes, [x[0], &bad[..1], x[2], x[3]], &mut z),
        None
    );
    let outside = [0.95, 0.0];
    assert_eq!(
        step4(&mut lanes, [&outside, x[1], x[2], x[3]], &mut z),
        None
    );
    assert_eq!(lanes, before);
}

#[test]
fn four_lanes_keep_their_filter_factors_only_for_the_same_dt() {
    // Four lanes of the paper's beta = 2 (the cube path), and four of mixed exponents.
    filter_factors_follow_dt(|i| varied(4 * i));
    filter_factors_follow_dt(|i| varied(i + 4));
}

/// Each lane keeps exp(-dt/tau_i) between four-lane steps; a new dt (or a lane stepped
/// alone in between) must give what a controller computing it afresh gives.
// The body of a test, in a helper: a panic is a failure, as in the tests themselves.
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]
fn filter_factors_follow_dt(make: impl Fn(usize) -> C) {
    let nets = controller().config().rbf;
    let mut alone: Vec<C> = (0..4).map(make).collect();
    let mut lanes: Vec<LawLane<2, 11, 4>> = alone.iter().map(LawLane::new).collect();
    let refs = [[0.01, 0.5, 0.0]; 4];
    let dts = [1e-3, 1e-3, 2e-3, 2e-3, 5e-4, 1e-3, 1e-3, 2.5e-3];
    for (k, &dt) in dts.iter().enumerate() {
        let rows: Vec<[f64; 2]> = (0..4).map(|i| state(i, k)).collect();
        let x = [&rows[0][..], &rows[1][..], &rows[2][..], &rows[3][..]];
        let mut z = [[0.0; 2]; 4];
        let together = {
            let [a, b, c, d] = &mut lanes[..] else {
                unreachable!()
            };
            <LawLane<2, 11, 4> as Lane<2>>::step4(&nets, [a, b, c, d], x, refs, dt, &mut z)
        };
        match together {
            // The first sample initialises the filters lane by lane.
            None => assert!(k == 0, "sample {k} left the usual path"),
            Some(u) => {
                for (j, c) in alone.iter_mut().enumerate() {
                    let out = c.step(x[j], 0.01, 0.5, 0.0, dt).unwrap();
                    assert_eq!(out.u.to_bits(), u[j].to_bits(), "lane {j}, sample {k}");
                    assert_eq!(lanes[j].state(), c.state(), "lane {j}, sample {k}");
                }
                continue;
            }
        }
        for ((lane, c), row) in lanes.iter_mut().zip(alone.iter_mut()).zip(&rows) {
            let mut zs = [0.0; 2];
            let u = lane.step(&nets, row, refs[0], dt, &mut zs).unwrap();
            assert_eq!(u, c.step(row, 0.01, 0.5, 0.0, dt).unwrap().u);
        }
    }
    // One lane stepped alone with another dt in between, then four together again.
    let row = state(0, 99);
    let mut zs = [0.0; 2];
    let u = lanes[0].step(&nets, &row, refs[0], 3e-3, &mut zs).unwrap();
    assert_eq!(u, alone[0].step(&row, 0.01, 0.5, 0.0, 3e-3).unwrap().u);
    let rows: Vec<[f64; 2]> = (0..4).map(|i| state(i, 100)).collect();
    let x = [&rows[0][..], &rows[1][..], &rows[2][..], &rows[3][..]];
    let mut z = [[0.0; 2]; 4];
    let u = {
        let [a, b, c, d] = &mut lanes[..] else {
            unreachable!()
        };
        <LawLane<2, 11, 4> as Lane<2>>::step4(&nets, [a, b, c, d], x, refs, 3e-3, &mut z)
    }
    .expect("the usual path");
    for (j, c) in alone.iter_mut().enumerate() {
        let out = c.step(x[j], 0.01, 0.5, 0.0, 3e-3).unwrap();
        assert_eq!(out.u.to_bits(), u[j].to_bits(), "lane {j}");
    }
}
