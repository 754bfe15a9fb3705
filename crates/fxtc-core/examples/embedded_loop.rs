//! Template for embedding the controller in a fixed-rate loop.
//!
//! Runs the paper's Example A (74) with the incipient actuator fault (75)-(76)
//! (`nu = 8`, `T0 = 10 s`) at 1 kHz, paced in real time: every sample has a deadline
//! `start + k dt` on the monotonic clock (`std::time::Instant`); the loop sleeps until shortly
//! before it and spins the rest of the way, then the controller reads the measured state,
//! computes `u`, and `u` is held while the plant advances by one RK4 step (zero-order hold),
//! as a sampled-data implementation on hardware does. It prints the tracking error once per
//! second, then the timing of the loop: the wake-up lateness against each deadline (the
//! jitter), the time of each controller step, and the count of missed deadlines.
//!
//! ```text
//! cargo run --release -p fxtc-core --example embedded_loop [-- [compensated] [--seconds S] [--unpaced]]
//! ```
//!
//! `--seconds` sets the horizon (default 20 s of real time); `--unpaced` runs the same loop
//! as fast as possible (simulated time only).
//!
//! On a microcontroller, replace `plant_step` by "write u to the actuator, wait for the next
//! tick, read the sensors"; the controller itself needs no heap and no `std` (the timing
//! statistics here use `std` and a `Vec`, outside the controller).

use std::time::{Duration, Instant};

use fxtc_core::{presets, Controller, Mode, StepError};

/// How long before a deadline the loop stops sleeping and starts spinning: the OS wakes a
/// sleeping thread late by tens of microseconds, so the last stretch is spun.
const SPIN: Duration = Duration::from_micros(200);

/// Waits until `deadline` (sleep, then spin) and returns the lateness of the wake-up.
fn wait_until(deadline: Instant) -> Duration {
    let now = Instant::now();
    if deadline > now + SPIN {
        std::thread::sleep(deadline - now - SPIN);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
    Instant::now().saturating_duration_since(deadline)
}

/// Median, 99th percentile and maximum of `samples` (sorted in place), in microseconds.
fn summary(samples: &mut [Duration]) -> (f64, f64, f64) {
    samples.sort_unstable();
    let at = |q: f64| {
        let last = samples.len().saturating_sub(1);
        // Nearest-rank quantile; the index is within bounds by construction.
        let i = ((q * last as f64).round() as usize).min(last);
        samples.get(i).map_or(f64::NAN, |d| d.as_secs_f64() * 1e6)
    };
    (at(0.5), at(0.99), at(1.0))
}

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
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = if args.iter().any(|a| a == "compensated") {
        Mode::Compensated
    } else {
        Mode::Paper
    };
    let paced = !args.iter().any(|a| a == "--unpaced");
    let seconds: f64 = match args.iter().position(|a| a == "--seconds") {
        Some(i) => args.get(i + 1).ok_or("--seconds needs a value")?.parse()?,
        None => 20.0,
    };
    if !(seconds > 0.0 && seconds <= 3600.0) {
        return Err(format!("--seconds = {seconds}: must be in (0, 3600]").into());
    }
    // Construction validates the configuration once; a `ConfigError` names the bad field.
    let mut ctrl = Controller::new(presets::example_a_config(mode)?)?;

    let dt = 1e-3; // 1 kHz
    let period = Duration::from_secs_f64(dt);
    let samples = (seconds / dt).round() as u32;
    let mut lateness = Vec::with_capacity(samples as usize + 1);
    let mut step_time = Vec::with_capacity(samples as usize + 1);
    let mut missed = 0_u32;
    let mut x = [0.2, -0.3];
    let (mut max_after_1s, mut u_min, mut u_max) = (0.0_f64, f64::INFINITY, f64::NEG_INFINITY);
    println!(
        "mode = {}, {} s, {}",
        mode.name(),
        seconds,
        if paced {
            "paced in real time"
        } else {
            "unpaced"
        }
    );
    println!("{:>6} {:>12} {:>10} {:>10}", "t [s]", "z1", "u", "theta_1");
    let start = Instant::now();
    for k in 0..=samples {
        let t = f64::from(k) * dt;
        let deadline = start + period * k;
        if paced {
            lateness.push(wait_until(deadline));
        }
        let (xd, xd_dot, xd_ddot) = (0.5 * t.sin(), 0.5 * t.cos(), -0.5 * t.sin());
        let began = Instant::now();
        let result = ctrl.step(&x, xd, xd_dot, xd_ddot, dt);
        let done = Instant::now();
        step_time.push(done - began);
        if paced && done > deadline + period {
            missed += 1;
        }
        let u = match result {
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
    println!("max |z1| on [1 s, {seconds} s] = {max_after_1s:.3e}, u in [{u_min:.2}, {u_max:.2}]");
    let (med, p99, max) = summary(&mut step_time);
    println!("controller step [us]: median {med:.3}, p99 {p99:.3}, max {max:.3}");
    if paced {
        let (med, p99, max) = summary(&mut lateness);
        println!("wake-up lateness (jitter) [us]: median {med:.3}, p99 {p99:.3}, max {max:.3}");
        println!("missed deadlines: {missed} of {}", samples + 1);
    }
    Ok(())
}
