//! First-order command filters of the dynamic surface design (see `docs/law.md` §3, (30)/(51)).
//!
//! ```text
//! tau_i s_i_dot + s_i = varrho_{i-1},     s_i(0) = varrho_{i-1}(0),     i = 2..n
//! w_i     = s_i - varrho_{i-1}            (filter error)
//! s_i_dot = -w_i / tau_i
//! ```
//!
//! With `varrho_{i-1}` held constant over a sample of length `dt` (zero-order hold), the filter
//! ODE has the exact solution used by [`advance`]:
//! `s(t + dt) = varrho + (s(t) - varrho) exp(-dt/tau)`. It is stable for every `dt > 0`
//! (no `dt < 2 tau` condition as with forward Euler).

use crate::real::Real;

/// `s_i_dot = -(s_i - varrho_{i-1}) / tau_i`, given `inv_tau = 1/tau_i`.
#[inline]
#[must_use]
pub fn s_dot<T: Real>(s: T, varrho_prev: T, inv_tau: T) -> T {
    -(s - varrho_prev) * inv_tau
}

/// Exact zero-order-hold update of the filter over `dt`: `varrho + (s - varrho) exp(-dt/tau)`.
///
/// ```
/// use fxtc_core::filter::advance;
/// // One time constant later the error has decayed by e.
/// let s = advance(0.0, 1.0, 1.0 / 0.01, 0.01);
/// assert!((s - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
/// // Already at the input: stays there exactly.
/// assert_eq!(advance(2.5, 2.5, 100.0, 1e-3), 2.5);
/// ```
#[inline]
#[must_use]
pub fn advance<T: Real>(s: T, varrho_prev: T, inv_tau: T, dt: T) -> T {
    advance_by(s, varrho_prev, decay(inv_tau, dt))
}

/// The factor `exp(-dt/tau)` by which a sample of length `dt` shrinks the filter error,
/// given `inv_tau = 1/tau`. A caller that steps with one `dt` can keep it.
///
/// ```
/// use fxtc_core::filter::{advance, advance_by, decay};
/// let f = decay(1.0 / 0.02, 1e-3);
/// assert_eq!(advance_by(0.3, -1.0, f), advance(0.3, -1.0, 1.0 / 0.02, 1e-3));
/// ```
#[inline]
#[must_use]
pub fn decay<T: Real>(inv_tau: T, dt: T) -> T {
    (-dt * inv_tau).exp()
}

/// [`advance`] with its factor [`decay`] given: `varrho + (s - varrho) decay` (the same bits).
#[inline]
#[must_use]
pub fn advance_by<T: Real>(s: T, varrho_prev: T, decay: T) -> T {
    varrho_prev + (s - varrho_prev) * decay
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_update_equals_many_small_euler_steps() {
        let (tau, v, s0, dt) = (0.02, -1.5, 0.7, 0.013);
        let exact = advance(s0, v, 1.0 / tau, dt);
        let mut s = s0;
        let n = 200_000;
        let h = dt / f64::from(n);
        for _ in 0..n {
            s += h * s_dot(s, v, 1.0 / tau);
        }
        assert!((s - exact).abs() < 1e-5, "{s} vs {exact}");
    }

    #[test]
    fn stable_for_any_dt() {
        let s = advance(10.0, 0.0, 1.0 / 1e-3, 1.0);
        assert!(s.abs() < 1e-300);
    }
}
