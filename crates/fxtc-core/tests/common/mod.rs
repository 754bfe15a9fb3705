//! Shared helpers of the integration tests: loading the conformance vectors.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use fxtc_core::{Config, Controller, Discretisation, FilterInit, Gains, Mode, Rbf};
use serde_json::Value;

/// The reference vector files, embedded at compile time.
pub const VECTORS: [(&str, &str); 4] = [
    (
        "example_a_paper",
        include_str!("../../../../tests/data/vectors/example_a_paper.json"),
    ),
    (
        "example_a_compensated",
        include_str!("../../../../tests/data/vectors/example_a_compensated.json"),
    ),
    (
        "electromechanical_paper",
        include_str!("../../../../tests/data/vectors/electromechanical_paper.json"),
    ),
    (
        "example_a_compensated_implicit",
        include_str!("../../../../tests/data/vectors/example_a_compensated_implicit.json"),
    ),
];

pub fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Builds a configuration of any capacity from the JSON `config` object of `docs/law.md` §15.1.
pub fn config_from_json<const N: usize, const L: usize, const D: usize>(
    c: &Value,
) -> Config<N, L, D> {
    let order = c["order"].as_u64().unwrap() as usize;
    let mode = Mode::from_name(c["mode"].as_str().unwrap_or("paper")).unwrap();
    let rbf: Vec<Rbf<L, D>> = c["rbf"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, net)| {
            let rows = net["centers"].as_array().unwrap();
            let d = rows[0].as_array().unwrap().len();
            let flat: Vec<f64> = rows.iter().flat_map(nums).collect();
            Rbf::from_flat(d, &flat, net["width"].as_f64().unwrap())
                .map_err(|e| e.at(i))
                .unwrap()
        })
        .collect();
    let (kb, c1, c2, c3, a, gamma, r, tau, theta0) = (
        nums(&c["kb"]),
        nums(&c["c1"]),
        nums(&c["c2"]),
        nums(&c["c3"]),
        nums(&c["a"]),
        nums(&c["gamma"]),
        nums(&c["r"]),
        nums(&c["tau"]),
        nums(&c["theta0"]),
    );
    let mut cfg = Config::from_slices(
        order,
        mode,
        c["alpha"].as_f64().unwrap(),
        c["beta"].as_f64().unwrap(),
        c["b"].as_f64().unwrap(),
        &Gains {
            kb: &kb,
            c1: &c1,
            c2: &c2,
            c3: &c3,
            a: &a,
            gamma: &gamma,
            r: &r,
            tau: &tau,
            theta0: &theta0,
        },
        &rbf,
    )
    .unwrap();
    if let Some(name) = c.get("discretisation").and_then(Value::as_str) {
        cfg.discretisation = Discretisation::from_name(name).unwrap();
    }
    if let Some(name) = c.get("filter_init").and_then(Value::as_str) {
        cfg.filter_init = FilterInit::from_name(name).unwrap();
    }
    cfg.validate().unwrap();
    cfg
}

pub struct Tol {
    pub rel: f64,
    pub abs: f64,
}

impl Tol {
    pub fn check(&self, what: &str, step: usize, got: f64, want: f64) -> f64 {
        let err = (got - want).abs();
        assert!(
            err <= self.abs + self.rel * want.abs(),
            "{what} at step {step}: got {got:e}, expected {want:e} (error {err:e})"
        );
        err / (self.abs + self.rel * want.abs())
    }
}

/// Replays one vector file open loop through `ctrl`; returns (steps checked, worst error as a
/// fraction of the tolerance).
pub fn replay<const N: usize, const L: usize, const D: usize>(
    ctrl: &mut Controller<N, L, D>,
    file: &Value,
) -> (usize, f64) {
    let tol = Tol {
        rel: file["tolerance"]["rel"].as_f64().unwrap(),
        abs: file["tolerance"]["abs"].as_f64().unwrap(),
    };
    let steps = file["steps"].as_array().unwrap();
    let mut worst: f64 = 0.0;
    for (k, s) in steps.iter().enumerate() {
        let x = nums(&s["x"]);
        let out = *ctrl
            .step(
                &x,
                s["xd"].as_f64().unwrap(),
                s["xd_dot"].as_f64().unwrap(),
                s["xd_ddot"].as_f64().unwrap(),
                s["dt"].as_f64().unwrap(),
            )
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
        worst = worst.max(tol.check("u", k, out.u, s["u"].as_f64().unwrap()));
        for (i, (t, (z, v))) in out
            .stages()
            .iter()
            .zip(nums(&s["z"]).iter().zip(nums(&s["varrho"])))
            .enumerate()
        {
            worst = worst.max(tol.check(&format!("z[{i}]"), k, t.z, *z));
            worst = worst.max(tol.check(&format!("varrho[{i}]"), k, t.varrho, v));
        }
        let st = ctrl.state();
        for (i, th) in nums(&s["theta_hat"]).iter().enumerate() {
            worst = worst.max(tol.check(&format!("theta_hat[{i}]"), k, st.theta_hat[i], *th));
        }
        for (j, sv) in nums(&s["s"]).iter().enumerate() {
            worst = worst.max(tol.check(&format!("s[{j}]"), k, st.s[j], *sv));
        }
    }
    (steps.len(), worst)
}
