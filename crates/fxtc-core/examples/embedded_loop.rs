//! Template for embedding the controller in a fixed-rate loop.
//!
//! Runs the paper's Example A (74) with the incipient actuator fault (75)-(76)
//! (`nu = 8`, `T0 = 10 s`) for 20 s at 1 kHz: at each sample the controller reads the
//! measured state, computes `u`, and `u` is held while the plant advances by one RK4 step
//! (zero-order hold), exactly like a sampled-data implementation on hardware. Prints the
//! tracking error once per second and a summary.
//!
//! ```text
//! cargo run --release -p fxtc-core --example embedded_loop [-- compensated]
//! ```
//!
//! On a microcontroller, replace `plant_step` by "write u to the actuator, wait for the next
//! tick, read the sensors"; the controller itself needs no heap and no `std`.

use fxtc_core::{presets, Controller, Mode, StepError};

/// Example A with the fault `kappa(t - T0) chi(x, u)` of (75)-(76).
fn plant(t: f64, x: [f64; 2], u: f64) -> [f64; 2] {
    const T0: f64 = 10.0;
    const NU: f64 = 8.0;
    let kappa = if t < T0 {
        0.0
    } else {
        1.0 - (-NU * (t - T0)).exp()
    };
    let chi = 5.0 * (x[0] * x[1] + 0.3 * u.sin()) + 5.0;
    [
        x[1] + 0.1 * x[0] * x[0],
        0.1 * x[0] * x[1] - 0.2 * x[0] + u + kappa * chi,
    ]
}

/// One classical RK4 step of length `h` with `u` held.
fn plant_step(t: f64, x: [f64; 2], u: f64, h: f64) -> [f64; 2] {
    let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
    let k1 = plant(t, x, u);
    let k2 = plant(t + h / 2.0, add(x, k1, h / 2.0), u);
    let k3 = plant(t + h / 2.0, add(x, k2, h / 2.0), u);
    let k4 = plant(t + h, add(x, k3, h), u);
    let mut next = x;
    for ((((xn, a), b), c), d) in next.iter_mut().zip(k1).zip(k2).zip(k3).zip(k4) {
        *xn += h / 6.0 * (a + 2.0 * b + 2.0 * c + d);
    }
    next
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mode = match std::env::args().nth(1).as_deref() {
        Some("compensated") => Mode::Compensated,
        _ => Mode::Paper,
    };
    // Construction validates the configuration once; a `ConfigError` names the bad field.
    let mut ctrl = Controller::new(presets::example_a_config(mode)?)?;

    let dt = 1e-3; // 1 kHz
    let mut x = [0.2, -0.3];
    let (mut max_after_1s, mut u_min, mut u_max) = (0.0_f64, f64::INFINITY, f64::NEG_INFINITY);
    println!("mode = {}", mode.name());
    println!("{:>6} {:>12} {:>10} {:>10}", "t [s]", "z1", "u", "theta_1");
    for k in 0..=20_000u32 {
        let t = f64::from(k) * dt;
        let (xd, xd_dot, xd_ddot) = (0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin());
        let u = match ctrl.step(&x, xd, xd_dot, xd_ddot, dt) {
            Ok(out) => {
                let z1 = out.terms[0].z;
                if k % 1000 == 0 {
                    println!(
                        "{t:6.1} {z1:12.3e} {:10.3} {:10.4}",
                        out.u, out.terms[0].theta_hat
                    );
                }
                if t >= 1.0 {
                    max_after_1s = max_after_1s.max(z1.abs());
                }
                out.u
            }
            // A barrier breach is reported, never clamped: a real loop switches to its safe
            // mode here. The controller's state is unchanged by the failed call.
            Err(e @ StepError::BarrierViolation { .. }) => {
                eprintln!("t = {t}: {e}");
                return Err(e.into());
            }
            Err(e) => return Err(e.into()),
        };
        u_min = u_min.min(u);
        u_max = u_max.max(u);
        x = plant_step(t, x, u, dt);
    }
    println!("max |z1| on [1 s, 20 s] = {max_after_1s:.3e}, u in [{u_min:.2}, {u_max:.2}]");
    Ok(())
}
