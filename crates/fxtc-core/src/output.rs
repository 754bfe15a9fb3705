//! The output of one step: the control and every term of every stage.

use crate::real::Real;

/// Defines [`StageTerms`] from its list of fields (of the number type `T`), with the constants and conversions
/// that follow that list: [`StageTerms::NAMES`], [`StageTerms::ZERO`],
/// [`StageTerms::to_array`] and [`StageTerms::from_array`] (one field list for all of them).
macro_rules! stage_terms {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$field_meta:meta])* pub $field:ident: T,)*
        }
    ) => {
        $(#[$meta])*
        pub struct $name<T: Real = f64> {
            $($(#[$field_meta])* pub $field: T,)*
        }

        /// The number of terms of [`StageTerms`].
        const TERM_COUNT: usize = [$(stringify!($field)),*].len();

        impl $name {
            /// The number of terms.
            pub const COUNT: usize = TERM_COUNT;

            /// The names of the terms, as the fields are named, in declaration order (the
            /// order of [`to_array`](Self::to_array)).
            pub const NAMES: [&'static str; TERM_COUNT] = [$(stringify!($field)),*];
        }

        impl<T: Real> $name<T> {
            /// Every term zero.
            pub const ZERO: Self = Self {
                $($field: T::ZERO,)*
            };

            /// The terms as numbers, in the order of [`NAMES`](StageTerms::NAMES).
            #[must_use]
            pub const fn to_array(&self) -> [T; TERM_COUNT] {
                [$(self.$field),*]
            }

            /// The inverse of [`to_array`](Self::to_array).
            #[must_use]
            pub const fn from_array(values: [T; TERM_COUNT]) -> Self {
                let [$($field),*] = values;
                Self { $($field),* }
            }
        }
    };
}

stage_terms! {
    /// Every term of stage `i` of the law at the sampling instant `t_k` (for logging).
    #[derive(Clone, Copy, Debug, PartialEq, Default)]
    pub struct StageTerms {
        /// Error surface `z_i`.
        pub z: T,
        /// Virtual control `varrho_i` (for `i = n`, the control `u`).
        pub varrho: T,
        /// `xi_i = z_i / D_i`.
        pub xi: T,
        /// `D_i = kb_i^2 - z_i^2`.
        pub d: T,
        /// `P_i = Phi_i(Z_i)^T Phi_i(Z_i)`.
        pub p: T,
        /// Filter error `w_i = s_i - varrho_{i-1}` (0 for `i = 1`).
        pub w: T,
        /// Filter state `s_i(t_k)` used in this step (0 for `i = 1`).
        pub s: T,
        /// `s_i_dot(t_k)` (0 for `i = 1`).
        pub s_dot: T,
        /// `ydot_i`: `xd_dot` for `i = 1`, `s_i_dot` otherwise.
        pub ydot: T,
        /// Barrier margin `kb_i - |z_i|` (> 0).
        pub barrier_margin: T,
        /// `Theta_hat_i(t_k)` used in this step (the state holds the updated value).
        pub theta_hat: T,
        /// `Theta_hat_i_dot(t_k)`.
        pub theta_hat_dot: T,
        /// `-c_i1 sgn(z)|z|^alpha D^{(1-alpha)/2}`.
        pub fixed_time_alpha: T,
        /// `-c_i2 sgn(z)|z|^{2beta-1} D^{1-beta}`.
        pub fixed_time_beta: T,
        /// `-(D_i/D_{i-1}) z_{i-1}` (0 for `i = 1`).
        pub coupling: T,
        /// NN damping term `-(b Theta_hat_i/(2 a_i^2)) xi_i P_i`.
        pub nn: T,
        /// Robust term `-b c_i3 xi_i`.
        pub robust: T,
        /// Compensation `ydot_i - [i<n] xi_i/2` (0 in paper mode).
        pub compensation: T,
    }
}

/// The result of one successful step: the control `u` and every term of every stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<const N: usize, T: Real = f64> {
    /// The control `u = varrho_n`, to be held over `[t_k, t_k + dt)`.
    pub u: T,
    /// The order `n` (how many entries of `terms` are meaningful).
    pub order: usize,
    /// Per-stage terms, stage `i` at index `i - 1`.
    pub terms: [StageTerms<T>; N],
}

impl<const N: usize, T: Real> StepOutput<N, T> {
    /// An output with every term zero.
    #[must_use]
    pub const fn empty(order: usize) -> Self {
        Self {
            u: T::ZERO,
            order,
            terms: [StageTerms::ZERO; N],
        }
    }

    /// The `n` meaningful per-stage terms.
    #[must_use]
    pub fn stages(&self) -> &[StageTerms<T>] {
        self.terms.get(..self.order).unwrap_or(&self.terms)
    }
}
