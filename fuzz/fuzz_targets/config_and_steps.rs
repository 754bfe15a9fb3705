//! A configuration from bytes, then a random sequence of operations on the controller.
//!
//! Asserts, for any input:
//! * nothing panics (construction, every step, state import, the fixed-time bound);
//! * every error leaves the controller exactly as it was (configuration, state and last
//!   output compared bit for bit);
//! * a successful step returns a finite `u` and finite new state, equal bit for bit to what
//!   the pure `update` computed from the same state;
//! * every error message is under 200 characters.
#![no_main]

use arbitrary::{Arbitrary, Result, Unstructured};
use fxtc_core::{
    input_dim, AnalysisConstants, Config, Controller, Discretisation, FilterInit, FixedTimeBound,
    Inputs, Mode, Rbf, StageTerms, State, StepOutput,
};
use libfuzzer_sys::fuzz_target;

const N: usize = 4;
const L: usize = 8;
const D: usize = 6;
type Ctrl = Controller<N, L, D>;
const TERMS: usize = StageTerms::COUNT;

/// A number: mostly in a useful range (so that most configurations are valid and long runs
/// happen), now and then an edge case, a negation or any bit pattern.
fn number(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Result<f64> {
    // An exhausted input reads as zeros, which select the useful range at its low end: short
    // inputs still give valid configurations.
    Ok(match u.arbitrary::<u8>()? {
        255 => f64::from_bits(u.arbitrary()?),
        254 => *u.choose(&[
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            1e-160,
            1e-154,
            1e154,
            1e300,
        ])?,
        253 => -number(u, lo, hi)?,
        _ => {
            let t = f64::from(u.arbitrary::<u16>()?) / f64::from(u16::MAX);
            lo + (hi - lo) * t
        }
    })
}

/// True once in `k` draws; false on an exhausted input.
fn rare(u: &mut Unstructured<'_>, k: u8) -> Result<bool> {
    Ok(u.int_in_range(0..=k - 1)? == k - 1)
}

fn list(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Result<[f64; N]> {
    let mut out = [0.0; N];
    for v in &mut out {
        *v = number(u, lo, hi)?;
    }
    Ok(out)
}

fn network(u: &mut Unstructured<'_>, k: usize) -> Result<Option<Rbf<L, D>>> {
    let d = if rare(u, 16)? {
        u.int_in_range(0..=D + 1)?
    } else {
        input_dim(k)
    };
    let nodes = u.int_in_range(1..=L + 1)?;
    let width = number(u, 0.5, 20.0)?;
    if u.arbitrary()? {
        return Ok(Rbf::diagonal(
            d,
            number(u, -10.0, 0.0)?,
            number(u, 0.0, 10.0)?,
            nodes,
            width,
        )
        .ok());
    }
    let mut centers = [0.0; (L + 1) * (D + 1)];
    let len = (nodes * d).min(centers.len());
    for c in centers.iter_mut().take(len) {
        *c = number(u, -5.0, 5.0)?;
    }
    match Rbf::from_flat(d, &centers[..len], width) {
        Ok(net) => Ok(Some(net)),
        Err(e) => {
            assert!(e.to_string().len() < 200, "{e}");
            Ok(None)
        }
    }
}

fn config(u: &mut Unstructured<'_>) -> Result<Option<Config<N, L, D>>> {
    let order = if rare(u, 32)? {
        u.int_in_range(0..=N + 2)?
    } else {
        u.int_in_range(1..=N)?
    };
    let mut rbf = [Rbf::diagonal(3, -5.0, 5.0, 3, 2.0).unwrap_or_else(|_| unreachable!()); N];
    for (k, slot) in rbf.iter_mut().enumerate() {
        match network(u, k)? {
            Some(net) => *slot = net,
            None => return Ok(None),
        }
    }
    // The scalars, then one range per list.
    let alpha = number(u, 0.05, 0.95)?;
    let beta = number(u, 1.05, 4.0)?;
    let b = number(u, 0.1, 5.0)?;
    Ok(Some(Config {
        order,
        mode: if u.arbitrary()? {
            Mode::Paper
        } else {
            Mode::Compensated
        },
        filter_init: if u.arbitrary()? {
            FilterInit::Virtual
        } else {
            FilterInit::State
        },
        discretisation: if u.arbitrary()? {
            Discretisation::Explicit
        } else {
            Discretisation::Implicit
        },
        alpha,
        beta,
        b,
        kb: list(u, 0.05, 10.0)?,
        c1: list(u, 0.1, 50.0)?,
        c2: list(u, 0.1, 10.0)?,
        c3: list(u, 0.01, 1.0)?,
        a: list(u, 0.1, 2.0)?,
        gamma: list(u, 0.1, 200.0)?,
        r: list(u, 0.0, 0.1)?,
        tau: list(u, 0.001, 0.05)?,
        theta0: list(u, 0.0, 1.0)?,
        rbf,
    }))
}

#[derive(Arbitrary, Debug)]
enum Op {
    Step,
    StepInputs,
    SetState,
    Import,
    Reset,
}

/// The bits of an output.
fn output_bits(o: &StepOutput<N>) -> [u64; 2 + TERMS * N] {
    let mut out = [0; 2 + TERMS * N];
    out[0] = o.u.to_bits();
    out[1] = o.order as u64;
    for (k, t) in o.terms.iter().enumerate() {
        out[2 + TERMS * k..2 + TERMS * (k + 1)].copy_from_slice(&t.to_array().map(f64::to_bits));
    }
    out
}

/// The bits of a state.
fn state_bits(s: &State<N>) -> [u64; 1 + 2 * N] {
    let mut out = [0; 1 + 2 * N];
    out[0] = u64::from(s.initialized);
    for k in 0..N {
        out[1 + k] = s.theta_hat[k].to_bits();
        out[1 + N + k] = s.s[k].to_bits();
    }
    out
}

/// Everything that must not change on an error, bit for bit (the configuration cannot
/// change through the API; it is compared once at the end).
fn snapshot(c: &Ctrl) -> ([u64; 1 + 2 * N], Option<[u64; 2 + TERMS * N]>) {
    (state_bits(c.state()), c.last_output().map(output_bits))
}

fn sample(u: &mut Unstructured<'_>, x_prev: &mut [f64; N]) -> Result<(Inputs<N>, f64)> {
    // Small moves from the last state keep long runs inside the barriers.
    for x in x_prev.iter_mut() {
        *x = if rare(u, 8)? {
            number(u, -2.0, 2.0)?
        } else {
            *x + number(u, -0.05, 0.05)?
        };
    }
    let inputs = Inputs {
        x: *x_prev,
        xd: number(u, -1.0, 1.0)?,
        xd_dot: number(u, -1.0, 1.0)?,
        xd_ddot: number(u, -1.0, 1.0)?,
    };
    let dt = if rare(u, 8)? {
        number(u, 0.0, 1.0)?
    } else {
        number(u, 1e-4, 1e-2)?
    };
    Ok((inputs, dt))
}

fn run(u: &mut Unstructured<'_>) -> Result<()> {
    let Some(cfg) = config(u)? else {
        return Ok(());
    };
    let validated = cfg.validate();
    let mut ctrl = match Ctrl::new(cfg) {
        Ok(c) => c,
        Err(e) => {
            // `validate` and construction agree (compared as text: the value may be NaN).
            assert_eq!(format!("{validated:?}"), format!("{:?}", Err::<(), _>(e)));
            assert!(e.to_string().len() < 200, "{e}");
            return Ok(());
        }
    };
    assert!(validated.is_ok());
    let n = ctrl.order();
    let nbar = list(u, 0.0, 100.0)?;
    if let Err(e) = FixedTimeBound::new(&cfg, &AnalysisConstants::recipe(&cfg, nbar)) {
        assert!(e.to_string().len() < 200, "{e}");
    }
    let config_before = format!("{:?}", ctrl.config());
    let mut x = [0.0; N];
    for _ in 0..u.int_in_range(1u16..=400)? {
        let before = snapshot(&ctrl);
        match u.arbitrary::<Op>()? {
            op @ (Op::Step | Op::StepInputs) => {
                let (inputs, dt) = sample(u, &mut x)?;
                let pure = ctrl.update(ctrl.state(), &inputs, dt);
                let got = if matches!(op, Op::Step) {
                    let len = if rare(u, 32)? {
                        u.int_in_range(0..=N)?
                    } else {
                        n
                    };
                    ctrl.step(
                        &inputs.x[..len],
                        inputs.xd,
                        inputs.xd_dot,
                        inputs.xd_ddot,
                        dt,
                    )
                    .copied()
                } else {
                    ctrl.step_inputs(&inputs, dt).copied()
                };
                match got {
                    Ok(out) => {
                        let (next, want) = pure.unwrap_or_else(|e| panic!("update: {e}"));
                        assert_eq!(output_bits(&out), output_bits(&want));
                        assert_eq!(state_bits(ctrl.state()), state_bits(&next));
                        assert!(out.u.is_finite());
                        let st = ctrl.state();
                        assert!(st.theta_hat.iter().take(n).all(|v| v.is_finite()));
                        assert!(st.s.iter().take(n - 1).all(|v| v.is_finite()));
                    }
                    Err(e) => {
                        assert_eq!(snapshot(&ctrl), before, "{e}");
                        assert!(e.to_string().len() < 200, "{e}");
                    }
                }
            }
            Op::SetState => {
                let state = State {
                    initialized: u.arbitrary()?,
                    theta_hat: list(u, 0.0, 10.0)?,
                    s: list(u, -5.0, 5.0)?,
                };
                ctrl.set_state(state);
            }
            Op::Import => {
                let len = if rare(u, 8)? {
                    u.int_in_range(0..=2 * N)?
                } else {
                    2 * n
                };
                let mut data = [0.0; 2 * N];
                for v in data.iter_mut().take(len) {
                    *v = number(u, -5.0, 5.0)?;
                }
                if u.arbitrary()? {
                    data[0] = f64::from(u8::from(u.arbitrary::<bool>()?));
                }
                if let Err(e) = ctrl.import_state(&data[..len]) {
                    assert_eq!(snapshot(&ctrl), before, "{e}");
                    assert!(e.to_string().len() < 200, "{e}");
                }
                let mut out = [0.0; 2 * N];
                assert_eq!(ctrl.export_state(&mut out), Ok(2 * n));
            }
            Op::Reset => ctrl.reset(),
        }
    }
    assert_eq!(format!("{:?}", ctrl.config()), config_before);
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
