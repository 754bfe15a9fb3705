//! The controller's state and the inputs of one sample.

use crate::error::StepError;
use crate::real::Real;

/// The controller's evolving state: everything `update` reads besides the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize, T: Real = f64> {
    /// Whether the filters have been initialised (at the first call, by
    /// [`Config::filter_init`](crate::Config::filter_init)).
    pub initialized: bool,
    /// `Theta_hat_1..Theta_hat_n`.
    pub theta_hat: [T; N],
    /// Filter states `s_2..s_n` (index `j` is `s_{j+2}`; the last entry is unused).
    pub s: [T; N],
}

/// The inputs of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs<const N: usize, T: Real = f64> {
    /// Measured state `x_1..x_n` (entries beyond the order are ignored).
    pub x: [T; N],
    /// Reference `xd(t_k)`.
    pub xd: T,
    /// Reference velocity `xd_dot(t_k)`.
    pub xd_dot: T,
    /// Reference acceleration `xd_ddot(t_k)` (accepted, checked, unused by the law).
    pub xd_ddot: T,
}

impl<const N: usize, T: Real> Inputs<N, T> {
    /// Inputs from a slice `x` of exactly `order` entries.
    ///
    /// # Errors
    /// [`StepError::InputLength`] if `x.len() != order` or `order > N`.
    pub fn new(order: usize, x: &[T], xd: T, xd_dot: T, xd_ddot: T) -> Result<Self, StepError> {
        if x.len() != order || order > N {
            return Err(StepError::InputLength {
                expected: order,
                got: x.len(),
            });
        }
        Ok(Self::from_slice(x, xd, xd_dot, xd_ddot))
    }

    /// The first `n` entries of `x` (all of them if `n > N`).
    pub(crate) fn leading(&self, n: usize) -> &[T] {
        self.x.get(..n).unwrap_or(&self.x)
    }

    /// Inputs from a slice of at most `N` entries (later entries are ignored, missing ones
    /// are 0); lengths are checked by the callers.
    #[inline]
    fn from_slice(x: &[T], xd: T, xd_dot: T, xd_ddot: T) -> Self {
        // Element by element: for small `N` this is a few moves, where a copy loop would
        // become a `memcpy` call.
        let arr = core::array::from_fn(|i| x.get(i).copied().unwrap_or(T::ZERO));
        Self {
            x: arr,
            xd,
            xd_dot,
            xd_ddot,
        }
    }
}
