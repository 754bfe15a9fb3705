//! Barrier Lyapunov terms and the sign-preserving fractional powers (see `docs/law.md` §0, §4, §6).
//!
//! Notation, for one stage with error surface `z` and bound `kb`:
//!
//! ```text
//! D   = kb^2 - z^2        (> 0 strictly inside the barrier)
//! q   = z^2 / D
//! xi  = z / D             (= dV_z/dz with V_z = (1/2) ln(kb^2 / D))
//! r   = |z| / sqrt(D)     (so q = r^2)
//! ```
//!
//! The two fixed-time terms of the law, `q^{(alpha-1)/2} z` and `q^{beta-1} z`, are `0 * inf`
//! at `z = 0` if evaluated as printed. They are evaluated here through the identities
//!
//! ```text
//! q^{(alpha-1)/2} z = sgn(z) |z|^alpha D^{(1-alpha)/2}     = sgn(z) sqrt(D) r^alpha
//! q^{beta-1}      z = sgn(z) |z|^{2beta-1} D^{1-beta}      = sgn(z) sqrt(D) r^{2beta-1}
//! ```
//!
//! which are exact (`0`) at `z = 0`, odd in `z`, and cost one `sqrt`, one `ln` and one `exp`
//! (plus a second `exp`, or a few multiplications when `2beta - 1` is a whole number) instead
//! of four `pow` calls.

use crate::math;
use crate::real::Real;

/// Sign function with `sgn(0) = 0` (and `sgn(-0.0) = 0`); NaN maps to NaN.
#[inline]
#[must_use]
pub fn sgn<T: Real>(z: T) -> T {
    if z > T::ZERO {
        T::ONE
    } else if z < T::ZERO {
        -T::ONE
    } else {
        z * T::ZERO
    }
}

/// The sign-preserving power `sig^p(z) = sgn(z) |z|^p`: odd, `0` at `0`, finite for finite `z`
/// and `p > 0` (up to overflow of `|z|^p`).
///
/// ```
/// use fxtc_core::barrier::sig_pow;
/// assert_eq!(sig_pow(0.0, 0.6), 0.0);
/// assert_eq!(sig_pow(-8.0, 1.0 / 3.0), -2.0);
/// assert_eq!(sig_pow(-1e-300, 0.6), -sig_pow(1e-300, 0.6));
/// ```
#[inline]
#[must_use]
pub fn sig_pow<T: Real>(z: T, p: T) -> T {
    sgn(z) * z.abs().powf(p)
}

/// `x^e` for `x >= 0`, specialised at construction: a whole `e` uses multiplications only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exponent<T: Real = f64> {
    /// `e` is a whole number in `0..=64`.
    Whole(u32),
    /// Any other real `e`, evaluated as `exp(e ln x)` (exact `0` at `x = 0` for `e > 0`).
    Real(T),
}

impl<T: Real> Exponent<T> {
    /// Classifies `e`.
    #[must_use]
    pub fn new(e: T) -> Self {
        let whole = e.to_f64();
        if (0.0..=64.0).contains(&whole) && whole == libm::floor(whole) {
            // Exact: `e` is a whole number in 0..=64.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            Self::Whole(whole as u32)
        } else {
            Self::Real(e)
        }
    }

    /// `x^e` given `x >= 0` and `ln_x = ln(x)`.
    #[inline]
    #[must_use]
    pub fn eval(self, x: T, ln_x: T) -> T {
        match self {
            // The paper's beta = 2 (2 beta - 1 = 3) first, with a single test.
            Self::Whole(3) => x * (x * x),
            Self::Whole(m) => math::powu(x, m),
            Self::Real(e) => (e * ln_x).exp(),
        }
    }
}

/// Barrier quantities of one stage, defined only strictly inside the barrier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barrier<T: Real = f64> {
    /// `D = kb^2 - z^2 > 0`, computed as `(kb - |z|)(kb + |z|)` for accuracy near the barrier.
    pub d: T,
    /// `xi = z / D`.
    pub xi: T,
    /// `sqrt(D)`.
    pub sqrt_d: T,
    /// `r = |z| / sqrt(D)` (`q = r^2`).
    pub r: T,
}

impl<T: Real> Barrier<T> {
    /// The barrier terms of `z` for the bound `kb > 0`; `None` unless `|z| < kb` (so also for
    /// NaN `z`) or if `D` underflows to 0.
    ///
    /// ```
    /// use fxtc_core::barrier::Barrier;
    /// let b = Barrier::new(0.3_f64, 0.5).unwrap();
    /// assert!((b.d - 0.16).abs() < 1e-15);
    /// assert!((b.xi - 0.3 / 0.16).abs() < 1e-12);
    /// assert!(Barrier::new(0.5_f64, 0.5).is_none());
    /// assert!(Barrier::new(f64::NAN, 0.5).is_none());
    /// ```
    #[inline]
    #[must_use]
    pub fn new(z: T, kb: T) -> Option<Self> {
        if !(z.abs() < kb) {
            return None;
        }
        Self::new_for_valid_kb(z, kb)
    }

    /// [`Barrier::new`] for a `kb` known to be finite and `> 0` (a validated configuration):
    /// one test then covers all three failures, since `|z| >= kb` gives `D <= 0` (as
    /// `kb + |z| > 0`), a NaN `z` a NaN `D`, and an underflow `D = 0`.
    #[inline]
    pub(crate) fn new_for_valid_kb(z: T, kb: T) -> Option<Self> {
        let az = z.abs();
        let d = (kb - az) * (kb + az);
        if !(d > T::ZERO) {
            return None;
        }
        // One division: xi = z/D and r = |z|/sqrt(D) = |z| sqrt(D) / D share 1/D.
        let sqrt_d = d.sqrt();
        let inv_d = T::ONE / d;
        Some(Self {
            d,
            xi: z * inv_d,
            sqrt_d,
            r: az * sqrt_d * inv_d,
        })
    }

    /// `q = z^2 / D`.
    #[must_use]
    pub fn q(&self) -> T {
        self.r * self.r
    }

    /// The barrier Lyapunov function `V_z = (1/2) ln(kb^2 / D) = (1/2) ln(1 + q)`.
    #[must_use]
    pub fn lyapunov(&self) -> T {
        T::HALF * self.q().ln_1p()
    }
}

/// The two fixed-time power terms `(q^{(alpha-1)/2} z, q^{beta-1} z)` of one stage, evaluated
/// as `sgn(z) sqrt(D) r^alpha` and `sgn(z) sqrt(D) r^{2beta-1}`, for exponents `alpha > 0`
/// and `2 beta - 1 > 0` (as validated configurations have): both terms are then `0` at
/// `z = 0`.
///
/// ```
/// use fxtc_core::barrier::{fixed_time_powers, Barrier, Exponent};
/// let (z, kb, alpha, beta) = (0.2_f64, 0.6_f64, 0.6_f64, 2.0_f64);
/// let b = Barrier::new(z, kb).unwrap();
/// let (ta, tb) = fixed_time_powers(z, &b, alpha, Exponent::new(2.0 * beta - 1.0));
/// let d = kb * kb - z * z;
/// assert!((ta - z.abs().powf(alpha) * d.powf((1.0 - alpha) / 2.0)).abs() < 1e-14);
/// assert!((tb - z.abs().powf(2.0 * beta - 1.0) * d.powf(1.0 - beta)).abs() < 1e-14);
/// ```
#[inline]
#[must_use]
pub fn fixed_time_powers<T: Real>(z: T, b: &Barrier<T>, alpha: T, beta_exp: Exponent<T>) -> (T, T) {
    let ln_r = b.r.ln();
    // sgn(z) sqrt(D) without branches: at z = +-0 the powers of r = 0 are 0, so the sign of
    // the zero does not matter (and -0.0 gives -0.0 exactly as sgn(z) * sqrt(D) * 0 does).
    let s = b.sqrt_d.copysign(z);
    let ra = (alpha * ln_r).exp();
    let rb = beta_exp.eval(b.r, ln_r);
    (s * ra, s * rb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_match_printed_form_and_are_odd_and_zero_at_zero() {
        let kb = 1.3;
        for &z in &[-1.2, -0.7, -1e-9, 1e-9, 0.31, 1.29] {
            let b = Barrier::new(z, kb).unwrap();
            let d: f64 = kb * kb - z * z;
            let q = z * z / d;
            for &(alpha, beta) in &[(0.6, 2.0), (0.75, 1.5), (0.3, 3.25)] {
                let (ta, tb) = fixed_time_powers(z, &b, alpha, Exponent::new(2.0 * beta - 1.0));
                let ea = q.powf((alpha - 1.0) / 2.0) * z;
                let eb = q.powf(beta - 1.0) * z;
                assert!(
                    (ta - ea).abs() <= 1e-12 * ea.abs().max(1e-300),
                    "{z} {alpha}"
                );
                assert!(
                    (tb - eb).abs() <= 1e-12 * eb.abs().max(1e-300),
                    "{z} {beta}"
                );
                let bm = Barrier::new(-z, kb).unwrap();
                let (tam, tbm) = fixed_time_powers(-z, &bm, alpha, Exponent::new(2.0 * beta - 1.0));
                assert_eq!((tam, tbm), (-ta, -tb));
            }
        }
        let b0 = Barrier::new(0.0, kb).unwrap();
        assert_eq!(
            fixed_time_powers(0.0, &b0, 0.6, Exponent::new(3.0)),
            (0.0, 0.0)
        );
        assert_eq!(
            fixed_time_powers(0.0, &b0, 0.6, Exponent::new(2.5)),
            (0.0, 0.0)
        );
    }

    #[test]
    fn extreme_arguments_stay_finite() {
        for z in [1e-300, -1e-300, 5e-324] {
            let b = Barrier::new(z, 1.0).unwrap();
            let (ta, tb) = fixed_time_powers(z, &b, 0.6, Exponent::new(3.0));
            assert!(ta.is_finite() && tb.is_finite());
            assert!(sig_pow(z, 0.6).is_finite());
        }
        assert!(sig_pow(1e300, 0.6).is_finite());
        assert_eq!(sig_pow(f64::INFINITY, 0.6), f64::INFINITY);
        // Close to the barrier everything is still finite.
        let kb = 0.6;
        let z = kb * (1.0 - 1e-12);
        let b = Barrier::new(z, kb).unwrap();
        let (ta, tb) = fixed_time_powers(z, &b, 0.6, Exponent::new(3.0));
        assert!(ta.is_finite() && tb.is_finite() && b.xi.is_finite());
    }

    #[test]
    fn xi_is_the_derivative_of_the_lyapunov_function() {
        let kb = 0.8;
        for &z in &[-0.7, -0.1, 0.0, 0.25, 0.79] {
            let h = 1e-7;
            let vp = Barrier::new(z + h, kb).unwrap().lyapunov();
            let vm = Barrier::new(z - h, kb).unwrap().lyapunov();
            let num = (vp - vm) / (2.0 * h);
            let xi = Barrier::new(z, kb).unwrap().xi;
            assert!((num - xi).abs() < 1e-5 * xi.abs().max(1.0), "z = {z}");
        }
    }

    #[test]
    fn sgn_cases() {
        assert_eq!(sgn(2.0), 1.0);
        assert_eq!(sgn(-2.0), -1.0);
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-0.0), 0.0);
        assert!(sgn(f64::NAN).is_nan());
        assert_eq!(Exponent::new(3.0), Exponent::Whole(3));
        assert_eq!(Exponent::new(2.5), Exponent::Real(2.5));
        assert_eq!(Exponent::new(65.0), Exponent::Real(65.0));
    }
}
