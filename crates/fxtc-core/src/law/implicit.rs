//! The implicit point of one stage (`discretisation = "implicit"`, see `docs/law.md` §8.1).
//!
//! [`Part::solve`] finds the root `y`, `|y| < kb_i`, of
//!
//! ```text
//! y + h g(y) = c,   g(z) = c1 sgn(z)|z|^alpha D^{(1-alpha)/2} + c2 sgn(z)|z|^{2beta-1} D^{1-beta}
//!                          + k xi(z),   D = kb^2 - z^2,  xi = z/D
//! ```
//!
//! The law uses it with `c2 = k = 0` (the alpha term alone) and `c = z_i + h rho_i`, for
//! `|c| < kb_i`; the general `g` is kept for the tests. The iteration is a safeguarded Newton
//! on `t = |y|` in the bracket `[0, min(|c|, kb))`: `g` is odd with `g(t) >= 0` for `t > 0`,
//! so `F(t) = t + h g(t) - |c|` is `< 0` at 0 and `>= 0` at `|c| < kb` (with `c2 > 0` also
//! near `kb`). A Newton step that leaves the current bracket is replaced by a bisection, so
//! every iterate stays strictly inside the barrier.

use crate::barrier::{fixed_time_powers, Barrier, Exponent};
use crate::real::Real;

/// Most iterations of [`Part::solve`] (Newton typically needs 3 to 6).
pub(crate) const MAX_ITERATIONS: usize = 128;

/// The constants of `g_i` of one stage at one sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Part<T: Real> {
    /// `kb_i`.
    pub kb: T,
    /// `c_i1`.
    pub c1: T,
    /// `c_i2`.
    pub c2: T,
    /// `k_i >= 0`, the gain of `xi`.
    pub k: T,
    /// `alpha`.
    pub alpha: T,
    /// `2 beta - 1`, as evaluated by the law.
    pub beta_exp: Exponent<T>,
    /// `2 beta - 1`.
    pub e: T,
}

impl<T: Real> Part<T> {
    /// `g_i(t)` and `g_i'(t)` for `0 < t < kb_i`; `None` outside the barrier.
    fn eval(&self, t: T) -> Option<(T, T)> {
        let bar = Barrier::new_for_valid_kb(t, self.kb)?;
        let (pa, pb) = fixed_time_powers(t, &bar, self.alpha, self.beta_exp);
        let inv_d = T::ONE / bar.d;
        let inv_t = T::ONE / t;
        let g = self.c1 * pa + self.c2 * pb + self.k * bar.xi;
        // d/dt ln(t^a D^{(1-a)/2}) = a/t - (1-a) t/D; d/dt ln(t^e D^{1-beta}) = e/t + (e-1) t/D;
        // d/dt (t/D) = (kb^2 + t^2)/D^2.
        let dga = pa * (self.alpha * inv_t - (T::ONE - self.alpha) * t * inv_d);
        let dgb = pb * (self.e * inv_t + (self.e - T::ONE) * t * inv_d);
        let dxi = (self.kb * self.kb + t * t) * inv_d * inv_d;
        Some((g, self.c1 * dga + self.c2 * dgb + self.k * dxi))
    }

    /// The root `y` of `y + h g_i(y) = c` with `|y| < kb_i` and the sign of `c`, for `h > 0`
    /// and a finite `c`.
    ///
    /// # Errors
    /// The number of iterations made, if the iteration did not converge within
    /// [`MAX_ITERATIONS`] (or `c` is not finite).
    pub(crate) fn solve(&self, c: T, h: T) -> Result<T, usize> {
        let a = c.abs();
        if !(a > T::ZERO) {
            // y = 0 solves y + h g(y) = 0 exactly (g is odd); NaN has no root.
            return if a == T::ZERO { Ok(c) } else { Err(0) };
        }
        if !a.is_finite() {
            return Err(0);
        }
        let tol = T::TWO * T::EPSILON;
        // Below this |y| the power terms are under the rounding of varrho_i (a root there is
        // returned as the middle of its bracket).
        let floor = T::EPSILON * T::EPSILON * self.kb;
        let (mut lo, mut hi) = (T::ZERO, a.min(self.kb));
        // At |c| < kb_i the first iterate is |c| itself (F(|c|) = h g(|c|) >= 0); otherwise the
        // bracket's upper end is the barrier, where F is +inf, and the first iterate its middle.
        let mut t = if a < self.kb { a } else { T::HALF * hi };
        for it in 1..=MAX_ITERATIONS {
            let Some((g, dg)) = self.eval(t) else {
                return Err(it);
            };
            let f = t + h * g - a;
            if f == T::ZERO {
                return Ok(t.copysign(c));
            }
            if f < T::ZERO {
                lo = t;
            } else {
                hi = t;
            }
            let slope = T::ONE + h * dg;
            let step = f / slope;
            let newton = t - step;
            let next = if slope.is_finite() && step.is_finite() && newton > lo && newton < hi {
                if step.abs() <= tol * t {
                    return Ok(newton.copysign(c));
                }
                newton
            } else {
                T::HALF * (lo + hi)
            };
            if hi - lo <= tol * hi || hi <= floor {
                return Ok(next.copysign(c));
            }
            t = next;
        }
        Err(MAX_ITERATIONS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(k: f64) -> Part<f64> {
        Part {
            kb: 0.6,
            c1: 5.0,
            c2: 3.0,
            k,
            alpha: 0.6,
            beta_exp: Exponent::new(3.0),
            e: 3.0,
        }
    }

    fn g(p: &Part<f64>, y: f64) -> f64 {
        let s = y.signum();
        let t = y.abs();
        let d = p.kb * p.kb - t * t;
        s * (p.c1 * t.powf(p.alpha) * d.powf((1.0 - p.alpha) / 2.0)
            + p.c2 * t.powf(p.e) * d.powf((1.0 - p.e) / 2.0))
            + p.k * y / d
    }

    #[test]
    fn root_is_bracketed_and_solves_the_equation() {
        for &k in &[0.0, 0.5, 40.0] {
            let p = part(k);
            for &h in &[1e-5, 1e-3, 1e-2, 1.0] {
                for &c in &[
                    -5.0, -0.59, -0.3, -1e-3, -1e-12, 0.0, 1e-300, 1e-8, 0.2, 0.599, 3.0,
                ] {
                    let y = p.solve(c, h).unwrap();
                    assert!(y.abs() < p.kb, "c {c} h {h} y {y}");
                    assert!(y.abs() <= c.abs());
                    assert!(y == 0.0 || y.signum() == c.signum());
                    // Either the residual is at rounding level, or the root is pinned to
                    // within 1e-14 relative (near the barrier F is steep).
                    let f = |t: f64| t + h * g(&p, t) - c.abs();
                    let res = f(y.abs());
                    let t = y.abs();
                    assert!(
                        t <= f64::EPSILON * f64::EPSILON * p.kb
                            || res.abs() <= 1e-12 * c.abs().max(h * g(&p, t))
                            || (f(t * (1.0 - 1e-14)) < 0.0 && f(t * (1.0 + 1e-14)) > 0.0),
                        "c {c} h {h} y {y} res {res}"
                    );
                }
            }
        }
    }

    #[test]
    fn root_is_increasing_in_c_and_converges_fast() {
        let p = part(2.0);
        let mut prev = -p.kb;
        for j in -200..=200 {
            let c = f64::from(j) * 0.01;
            let y = p.solve(c, 1e-3).unwrap();
            assert!(y >= prev, "c {c}: {y} < {prev}");
            prev = y;
        }
        // The map t -> t + h g(t) is strictly increasing on (0, kb) for these gains.
        let mut last = 0.0;
        for j in 1..600 {
            let t = f64::from(j) * 1e-3;
            let f = t + 1e-3 * g(&p, t);
            assert!(f > last);
            last = f;
        }
    }

    #[test]
    fn root_tends_to_c_linearly_in_h() {
        let p = part(1.0);
        let c = 0.1;
        let errs: [f64; 4] = [1e-2, 1e-3, 1e-4, 1e-5].map(|h| (p.solve(c, h).unwrap() - c).abs());
        for w in errs.windows(2) {
            // Ten times smaller h: at least about ten times closer.
            assert!(w[1] <= 0.11 * w[0], "{errs:?}");
        }
    }

    #[test]
    fn nan_and_infinite_c_are_refused() {
        let p = part(1.0);
        assert_eq!(p.solve(f64::NAN, 1e-3), Err(0));
        assert_eq!(p.solve(f64::INFINITY, 1e-3), Err(0));
    }

    #[test]
    fn single_precision_root() {
        let p = Part::<f32> {
            kb: 0.6,
            c1: 5.0,
            c2: 3.0,
            k: 1.0,
            alpha: 0.6,
            beta_exp: Exponent::new(3.0),
            e: 3.0,
        };
        let y = p.solve(0.01, 1e-3).unwrap();
        assert!(y > 0.0 && y < 0.01);
    }
}
