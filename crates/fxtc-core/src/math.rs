//! Scalar transcendental functions.
//!
//! With the `std` feature these are the platform's `libm` (through `f64` methods), which is
//! the fastest choice on a hosted target; without it they are the pure-Rust `libm` crate.
//! The two agree to within a few ulps, so results are bit-identical run after run within one
//! build, but not necessarily across the two feature sets. The `f32` counterparts are the
//! methods of [`Real`] for `f32`; [`all_finite`], [`all_finite_slice`] and [`powu`] take both.

use crate::real::Real;

/// `e^x`.
#[inline]
#[must_use]
pub fn exp(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.exp()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::exp(x)
    }
}

/// Natural logarithm (`-inf` at 0, NaN below 0).
#[inline]
#[must_use]
pub fn ln(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.ln()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::log(x)
    }
}

/// Square root.
#[inline]
#[must_use]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

/// `x^y` for real `y`.
#[inline]
#[must_use]
pub fn powf(x: f64, y: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.powf(y)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::pow(x, y)
    }
}

/// `true` if every entry is finite: `sum (v - v) == 0`, since `v - v` is `+0` for finite `v`
/// and NaN for infinities and NaN. Cheaper than one `is_finite` test per entry.
///
/// ```
/// use fxtc_core::math::all_finite;
/// assert!(all_finite([1.0, -0.0, f64::MAX]));
/// assert!(!all_finite([1.0, f64::INFINITY]));
/// assert!(!all_finite([f64::NAN, 1.0]));
/// ```
#[inline]
#[must_use]
pub fn all_finite<T: Real, const K: usize>(values: [T; K]) -> bool {
    all_finite_slice(&values)
}

/// [`all_finite`] for a slice.
///
/// ```
/// use fxtc_core::math::all_finite_slice;
/// assert!(all_finite_slice(&[0.5_f64, -2.0]));
/// assert!(!all_finite_slice(&[0.5, f64::NEG_INFINITY]));
/// assert!(all_finite_slice::<f64>(&[]));
/// ```
#[inline]
#[must_use]
// `v - v` is the point: it is `+0` exactly when `v` is finite.
#[allow(clippy::eq_op)]
pub fn all_finite_slice<T: Real>(values: &[T]) -> bool {
    values.iter().fold(T::ZERO, |acc, &v| acc + (v - v)) == T::ZERO
}

/// `x^m` for a small non-negative integer `m`, by binary exponentiation (exact for `m <= 2`).
#[inline]
#[must_use]
pub fn powu<T: Real>(x: T, mut m: u32) -> T {
    // The common small powers without a loop (same roundings as the loop below).
    match m {
        0 => return T::ONE,
        1 => return x,
        2 => return x * x,
        3 => return x * (x * x),
        _ => {}
    }
    let mut base = x;
    let mut acc = T::ONE;
    while m > 0 {
        if m & 1 == 1 {
            acc *= base;
        }
        base *= base;
        m >>= 1;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powu_matches_repeated_products() {
        assert_eq!(powu(3.0, 0), 1.0);
        assert_eq!(powu(3.0, 1), 3.0);
        assert_eq!(powu(3.0, 3), 27.0);
        assert_eq!(powu(-2.0, 5), -32.0);
        assert_eq!(powu(0.0, 3), 0.0);
    }

    #[test]
    fn shims_agree_with_known_values() {
        assert!((exp(1.0) - core::f64::consts::E).abs() < 1e-15);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(sqrt(4.0), 2.0);
        assert!((powf(2.0, 0.5) - core::f64::consts::SQRT_2).abs() < 1e-15);
    }
}
