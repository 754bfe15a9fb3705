//! The output of one step: the control and every term of every stage.

/// Defines [`StageTerms`] from its list of `f64` fields, with the constants and conversions
/// that follow that list: [`StageTerms::NAMES`], [`StageTerms::ZERO`],
/// [`StageTerms::to_array`] and [`StageTerms::from_array`] (one field list for all of them).
macro_rules! stage_terms {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$field_meta:meta])* pub $field:ident: f64,)*
        }
    ) => {
        $(#[$meta])*
        pub struct $name {
            $($(#[$field_meta])* pub $field: f64,)*
        }

        impl $name {
            /// The number of terms.
            pub const COUNT: usize = [$(stringify!($field)),*].len();

            /// The names of the terms, as the fields are named, in declaration order (the
            /// order of [`to_array`](Self::to_array)).
            pub const NAMES: [&'static str; Self::COUNT] = [$(stringify!($field)),*];

            /// Every term zero.
            pub const ZERO: Self = Self {
                $($field: 0.0,)*
            };

            /// The terms as numbers, in the order of [`NAMES`](Self::NAMES).
            #[must_use]
            pub const fn to_array(&self) -> [f64; Self::COUNT] {
                [$(self.$field),*]
            }

            /// The inverse of [`to_array`](Self::to_array).
            #[must_use]
            pub const fn from_array(values: [f64; Self::COUNT]) -> Self {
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
        pub z: f64,
        /// Virtual control `varrho_i` (for `i = n`, the control `u`).
        pub varrho: f64,
        /// `xi_i = z_i / D_i`.
        pub xi: f64,
        /// `D_i = kb_i^2 - z_i^2`.
        pub d: f64,
        /// `P_i = Phi_i(Z_i)^T Phi_i(Z_i)`.
        pub p: f64,
        /// Filter error `w_i = s_i - varrho_{i-1}` (0 for `i = 1`).
        pub w: f64,
        /// Filter state `s_i(t_k)` used in this step (0 for `i = 1`).
        pub s: f64,
        /// `s_i_dot(t_k)` (0 for `i = 1`).
        pub s_dot: f64,
        /// `ydot_i`: `xd_dot` for `i = 1`, `s_i_dot` otherwise.
        pub ydot: f64,
        /// Barrier margin `kb_i - |z_i|` (> 0).
        pub barrier_margin: f64,
        /// `Theta_hat_i(t_k)` used in this step (the state holds the updated value).
        pub theta_hat: f64,
        /// `Theta_hat_i_dot(t_k)`.
        pub theta_hat_dot: f64,
        /// `-c_i1 sgn(z)|z|^alpha D^{(1-alpha)/2}`.
        pub fixed_time_alpha: f64,
        /// `-c_i2 sgn(z)|z|^{2beta-1} D^{1-beta}`.
        pub fixed_time_beta: f64,
        /// `-(D_i/D_{i-1}) z_{i-1}` (0 for `i = 1`).
        pub coupling: f64,
        /// NN damping term `-(b Theta_hat_i/(2 a_i^2)) xi_i P_i`.
        pub nn: f64,
        /// Robust term `-b c_i3 xi_i`.
        pub robust: f64,
        /// Compensation `ydot_i - [i<n] xi_i/2` (0 in paper mode).
        pub compensation: f64,
    }
}

/// The result of one successful step: the control `u` and every term of every stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<const N: usize> {
    /// The control `u = varrho_n`, to be held over `[t_k, t_k + dt)`.
    pub u: f64,
    /// The order `n` (how many entries of `terms` are meaningful).
    pub order: usize,
    /// Per-stage terms, stage `i` at index `i - 1`.
    pub terms: [StageTerms; N],
}

impl<const N: usize> StepOutput<N> {
    /// An output with every term zero.
    #[must_use]
    pub const fn empty(order: usize) -> Self {
        Self {
            u: 0.0,
            order,
            terms: [StageTerms::ZERO; N],
        }
    }

    /// The `n` meaningful per-stage terms.
    #[must_use]
    pub fn stages(&self) -> &[StageTerms] {
        self.terms.get(..self.order).unwrap_or(&self.terms)
    }
}
