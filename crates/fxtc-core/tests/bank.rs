//! The controller bank: each run equals its own controller stepped alone, splitting the bank
//! into blocks changes no bit, a failing run stops alone, and the online metrics match their
//! definitions.

use fxtc_core::bank::{step_block, LawLane, Metrics, Refs, Run, Sample, Status, THRESHOLDS};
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
