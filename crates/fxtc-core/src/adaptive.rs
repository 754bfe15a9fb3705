//! Adaptive laws with sigma-modification (see `docs/law.md` §6, (23)/(43)/(63)).
//!
//! ```text
//! Theta_hat_i_dot = (gamma_i / (2 a_i^2)) xi_i^2 P_i - 2 r_i Theta_hat_i,   Theta_hat_i(0) >= 0
//! ```
//!
//! `Theta_hat_i` estimates `Theta_i = ||W_i||^2 / b` (minimal learning parameter, Remark 2).
//! The step integrates it by explicit Euler, `Theta_hat <- Theta_hat + dt Theta_hat_dot`.
//! In continuous time the estimate stays `>= 0`; with explicit Euler this also holds as long
//! as `2 r_i dt <= 1` (the learning term is never negative), so the step refuses a longer `dt`
//! with [`crate::StepError::DtTooLarge`], and `Theta_hat_i >= 0` holds after every step as it
//! does for `theta0` and an imported state.

use crate::real::Real;

/// `Theta_hat_dot` given `adapt_gain = gamma/(2 a^2)` and `leak = 2 r`.
///
/// ```
/// use fxtc_core::adaptive::theta_hat_dot;
/// // gamma = 150, a = 1 -> gain 75; r = 0.01 -> leak 0.02.
/// let d = theta_hat_dot(75.0_f64, 0.02, 2.0, 0.5, 0.1);
/// assert!((d - (75.0 * 4.0 * 0.5 - 0.02 * 0.1)).abs() < 1e-12);
/// ```
#[inline]
#[must_use]
pub fn theta_hat_dot<T: Real>(adapt_gain: T, leak: T, xi: T, p: T, theta_hat: T) -> T {
    adapt_gain * xi * xi * p - leak * theta_hat
}

/// One explicit Euler step of the estimate.
#[inline]
#[must_use]
pub fn euler<T: Real>(theta_hat: T, theta_hat_dot: T, dt: T) -> T {
    theta_hat + dt * theta_hat_dot
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leakage_decays_estimate_without_excitation() {
        let mut th = 1.0;
        for _ in 0..1000 {
            th = euler(th, theta_hat_dot(10.0, 0.02, 0.0, 1.0, th), 1e-3);
        }
        assert!((th - (1.0f64 - 0.02e-3).powi(1000)).abs() < 1e-12);
        assert!(th > 0.0);
    }
}
