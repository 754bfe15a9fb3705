//! The number types the law computes in: [`f64`] (the default everywhere) and [`f32`].
//!
//! [`Real`] is sealed: it is implemented for `f64` and `f32` only. The law, the
//! configuration, the builder, the presets and the controller are generic over it, with
//! `T = f64` as the default type parameter, so `Controller<2, 11, 4>` is the `f64`
//! controller and `Controller<2, 11, 4, f32>` the single-precision one. There is one copy of
//! the law: both precisions run the same code.
//!
//! Function choices:
//!
//! * `f64`: exactly those of [`crate::math`] (`exp`, `ln`, `sqrt`, `powf` from the platform with
//!   the `std` feature, the `libm` crate without it) and the `libm` crate for `copysign`,
//!   `floor` and `log1p`;
//! * `f32`: the `f32` methods of `std` with the `std` feature, the single-precision routines
//!   of the `libm` crate (`expf`, `logf`, `sqrtf`, `powf`) without it; `libm` for
//!   `copysignf`, `floorf` and `log1pf`. On a single-precision FPU (Cortex-M4F) every
//!   arithmetic operation of the `f32` law is one instruction.
//!
//! ```
//! use fxtc_core::Real;
//! assert_eq!(f32::from_f64(0.6), 0.6_f32);
//! assert_eq!(0.5_f32.to_f64(), 0.5);
//! assert_eq!(<f64 as Real>::HALF, 0.5);
//! ```

use core::fmt::Debug;
use core::iter::Sum;

use nalgebra::SimdComplexField;

mod sealed {
    /// Only this crate implements [`super::Real`].
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for f32 {}
}

/// A floating-point type the law computes in: `f64` or `f32` (sealed).
///
/// The arithmetic comes from the supertraits (`+ - * /`, comparisons, and what the `nalgebra`
/// vectors of the RBF networks need); the methods below are the few functions the law calls,
/// and the conversions of constants.
pub trait Real:
    sealed::Sealed
    + SimdComplexField<SimdRealField = Self>
    + Copy
    + Default
    + PartialOrd
    + Debug
    + Send
    + Sync
    + 'static
    + for<'a> Sum<&'a Self>
{
    /// `0`.
    const ZERO: Self;
    /// `1`.
    const ONE: Self;
    /// `1/2`.
    const HALF: Self;
    /// `2`.
    const TWO: Self;
    /// Not a number.
    const NAN: Self;
    /// The type's name, `"f64"` or `"f32"`.
    const NAME: &'static str;
    /// The machine epsilon (`f64::EPSILON`, `f32::EPSILON`).
    const EPSILON: Self;

    /// The nearest value to `v` (exact for `f64`; `v as f32` for `f32`).
    fn from_f64(v: f64) -> Self;
    /// The value as an `f64` (exact for both types).
    fn to_f64(self) -> f64;
    /// `n` as a number (`n as f64`, `n as f32`).
    fn from_usize(n: usize) -> Self;
    /// `self as i64` (saturating, NaN to 0).
    fn to_i64(self) -> i64;
    /// `e^self`.
    #[must_use]
    fn exp(self) -> Self;
    /// Natural logarithm.
    #[must_use]
    fn ln(self) -> Self;
    /// Square root.
    #[must_use]
    fn sqrt(self) -> Self;
    /// `self^y`.
    #[must_use]
    fn powf(self, y: Self) -> Self;
    /// `|self|`.
    #[must_use]
    fn abs(self) -> Self;
    /// The magnitude of `self` with the sign of `sign`.
    #[must_use]
    fn copysign(self, sign: Self) -> Self;
    /// The largest whole number `<= self`.
    #[must_use]
    fn floor(self) -> Self;
    /// `ln(1 + self)`.
    #[must_use]
    fn ln_1p(self) -> Self;
    /// The larger of the two (the other one if one is NaN).
    #[must_use]
    fn max(self, other: Self) -> Self;
    /// The smaller of the two (the other one if one is NaN).
    #[must_use]
    fn min(self, other: Self) -> Self;
    /// Neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// Neither zero, subnormal, infinite nor NaN.
    fn is_normal(self) -> bool;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const HALF: Self = 0.5;
    const TWO: Self = 2.0;
    const NAN: Self = f64::NAN;
    const NAME: &'static str = "f64";
    const EPSILON: Self = f64::EPSILON;

    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    #[allow(clippy::cast_precision_loss)]
    fn from_usize(n: usize) -> Self {
        n as f64
    }
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn to_i64(self) -> i64 {
        self as i64
    }
    #[inline(always)]
    fn exp(self) -> Self {
        crate::math::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        crate::math::ln(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::math::sqrt(self)
    }
    #[inline(always)]
    fn powf(self, y: Self) -> Self {
        crate::math::powf(self, y)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        libm::copysign(self, sign)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        libm::floor(self)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        libm::log1p(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn is_normal(self) -> bool {
        f64::is_normal(self)
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const HALF: Self = 0.5;
    const TWO: Self = 2.0;
    const NAN: Self = f32::NAN;
    const NAME: &'static str = "f32";
    const EPSILON: Self = f32::EPSILON;

    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    #[allow(clippy::cast_precision_loss)]
    fn from_usize(n: usize) -> Self {
        n as f32
    }
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn to_i64(self) -> i64 {
        self as i64
    }
    #[inline(always)]
    fn exp(self) -> Self {
        #[cfg(feature = "std")]
        {
            f32::exp(self)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::expf(self)
        }
    }
    #[inline(always)]
    fn ln(self) -> Self {
        #[cfg(feature = "std")]
        {
            f32::ln(self)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::logf(self)
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        #[cfg(feature = "std")]
        {
            f32::sqrt(self)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::sqrtf(self)
        }
    }
    #[inline(always)]
    fn powf(self, y: Self) -> Self {
        #[cfg(feature = "std")]
        {
            f32::powf(self, y)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::powf(self, y)
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        libm::copysignf(self, sign)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        libm::floorf(self)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        libm::log1pf(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f32::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f32::min(self, other)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn is_normal(self) -> bool {
        f32::is_normal(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<T: Real>() {
        let two = T::from_f64(2.0);
        assert_eq!(T::ONE + T::ONE, two);
        assert_eq!(T::HALF * two, T::ONE);
        assert!((two.sqrt() * two.sqrt() - two).abs() < T::from_f64(1e-6));
        assert_eq!(T::ZERO.exp(), T::ONE);
        assert_eq!(T::ONE.ln(), T::ZERO);
        assert_eq!(two.powf(T::from_f64(3.0)), T::from_f64(8.0));
        assert_eq!(T::from_f64(-1.5).abs(), T::from_f64(1.5));
        assert_eq!(T::from_f64(1.5).copysign(-T::ONE), T::from_f64(-1.5));
        assert_eq!(T::from_f64(-1.5).floor(), -two);
        assert_eq!(T::ZERO.ln_1p(), T::ZERO);
        assert_eq!(T::from_usize(7).to_f64(), 7.0);
        assert_eq!(T::from_f64(-3.7).to_i64(), -3);
        assert!(!T::NAN.is_finite() && !T::ZERO.is_normal() && T::ONE.is_normal());
        assert_eq!(T::ONE.max(T::NAN), T::ONE);
        assert_eq!(T::ONE.min(two), T::ONE);
    }

    #[test]
    fn both_types_implement_the_functions() {
        check::<f64>();
        check::<f32>();
        assert_eq!(<f32 as Real>::NAME, "f32");
        assert_eq!(<f64 as Real>::NAME, "f64");
    }
}
