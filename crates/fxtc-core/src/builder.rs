//! A configuration built field by field, with named setters.
//!
//! ```
//! use fxtc_core::{Config, Controller, Mode};
//!
//! // Example A of the paper (see `docs/law.md` §10.1 and §13).
//! let cfg: Config<2, 11, 4> = Config::builder(2)
//!     .mode(Mode::Compensated)
//!     .alpha(0.6)
//!     .beta(2.0)
//!     .b(1.0)
//!     .kb(&[0.6, 1.0])
//!     .c1(&[2.0, 40.0])
//!     .c2(&[3.0, 5.0])
//!     .c3(&[0.03, 0.2])
//!     .a(&[1.0, 1.0])
//!     .gamma(&[150.0, 20.0])
//!     .r(&[0.01, 0.01])
//!     .tau(&[0.01]) // n - 1 entries: tau_2..tau_n
//!     .rbf_diagonal(-5.0, 5.0, 11, 2.0) // every stage: 11 nodes on the diagonal
//!     .build()?;
//! assert_eq!(cfg, fxtc_core::presets::example_a_config(Mode::Compensated)?);
//! let mut ctrl = Controller::new(cfg)?;
//! assert!(ctrl.step(&[0.2, -0.3], 0.0, 0.5, 0.0, 1e-3)?.u.is_finite());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::config::{
    input_dim, list_len, Config, Discretisation, FilterInit, Gains, Mode, LIST_FIELDS,
    SCALAR_FIELDS,
};
use crate::error::{ConfigError, Field, Problem};
use crate::rbf::Rbf;
use crate::real::Real;

/// Builds a [`Config`]: start with [`Config::builder`], set every field by name, finish with
/// [`build`](Self::build), which reports the first problem (a missing field, a list of the
/// wrong length, then every rule of [`Config::validate`]).
///
/// Required: `alpha`, `beta`, `b`, `kb`, `c1`, `c2`, `c3`, `a`, `gamma`, `r`, `tau` (for
/// `n >= 2`) and a network per stage ([`rbf`](Self::rbf) or
/// [`rbf_diagonal`](Self::rbf_diagonal)). Optional: `mode` ([`Mode::Paper`]), `filter_init`
/// ([`FilterInit::Virtual`]), `discretisation` ([`Discretisation::Explicit`]), `theta0`
/// (zeros).
#[derive(Clone, Copy, Debug)]
pub struct ConfigBuilder<const N: usize, const L: usize, const D: usize, T: Real = f64> {
    order: usize,
    mode: Mode,
    filter_init: FilterInit,
    discretisation: Discretisation,
    /// `alpha`, `beta`, `b`, in the order of [`SCALAR_FIELDS`].
    scalars: [Option<T>; 3],
    /// The lists, in the order of [`LIST_FIELDS`].
    lists: [[T; N]; 9],
    given: [bool; 9],
    rbf: [Option<Rbf<L, D, T>>; N],
    error: Option<ConfigError>,
}

/// Public setters, one per name: `$name(self, value: $ty)` stores `value` with
/// `self.$store($key, value)`.
macro_rules! setters {
    ($store:ident, $ty:ty: $($(#[$doc:meta])* $name:ident => $key:expr,)*) => {
        $(
            $(#[$doc])*
            #[must_use]
            pub fn $name(self, $name: $ty) -> Self {
                self.$store($key, $name)
            }
        )*
    };
}

impl<const N: usize, const L: usize, const D: usize, T: Real> Config<N, L, D, T> {
    /// A builder for a configuration of order `order` (see [`ConfigBuilder`]).
    #[must_use]
    pub fn builder(order: usize) -> ConfigBuilder<N, L, D, T> {
        ConfigBuilder {
            order,
            mode: Mode::Paper,
            filter_init: FilterInit::Virtual,
            discretisation: Discretisation::Explicit,
            scalars: [None; 3],
            lists: [[T::ZERO; N]; 9],
            given: [false; 9],
            rbf: [None; N],
            error: Self::check_order(order).err(),
        }
    }
}

impl<const N: usize, const L: usize, const D: usize, T: Real> ConfigBuilder<N, L, D, T> {
    /// Keeps the first error.
    fn fail(mut self, err: ConfigError) -> Self {
        if self.error.is_none() {
            self.error = Some(err);
        }
        self
    }

    fn scalar(mut self, slot: usize, value: T) -> Self {
        if let Some(s) = self.scalars.get_mut(slot) {
            *s = Some(value);
        }
        self
    }

    fn list(mut self, field: Field, values: &[T]) -> Self {
        let Some(slot) = LIST_FIELDS.iter().position(|f| *f == field) else {
            return self;
        };
        let expected = list_len(field, self.order);
        if values.len() != expected {
            return self.fail(ConfigError::wrong_length(field, expected, values.len()));
        }
        if let (Some(dst), Some(given)) = (self.lists.get_mut(slot), self.given.get_mut(slot)) {
            for (d, s) in dst.iter_mut().zip(values) {
                *d = *s;
            }
            *given = true;
        }
        self
    }

    /// The law variant (default [`Mode::Paper`]).
    #[must_use]
    pub const fn mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }

    /// How the filters start (default [`FilterInit::Virtual`]).
    #[must_use]
    pub const fn filter_init(mut self, init: FilterInit) -> Self {
        self.filter_init = init;
        self
    }

    /// How the law is sampled (default [`Discretisation::Explicit`]; `docs/law.md` §8.1).
    #[must_use]
    pub const fn discretisation(mut self, discretisation: Discretisation) -> Self {
        self.discretisation = discretisation;
        self
    }

    setters! { scalar, T:
        /// The fractional exponent `alpha` in (0, 1).
        alpha => 0,
        /// The high-order exponent `beta > 1`.
        beta => 1,
        /// The normalising constant `b > 0`.
        b => 2,
    }

    setters! { list, &[T]:
        /// The barrier bounds `kb_1..kb_n` (`n` entries).
        kb => Field::Kb,
        /// The gains `c_11..c_n1` of the `alpha` terms (`n` entries).
        c1 => Field::C1,
        /// The gains `c_12..c_n2` of the `beta` terms (`n` entries).
        c2 => Field::C2,
        /// The robust gains `c_13..c_n3` (`n` entries).
        c3 => Field::C3,
        /// The Young constants `a_1..a_n` (`n` entries).
        a => Field::A,
        /// The adaptation gains `gamma_1..gamma_n` (`n` entries).
        gamma => Field::Gamma,
        /// The leakage rates `r_1..r_n` (`n` entries).
        r => Field::R,
        /// The filter time constants `tau_2..tau_n` (`n - 1` entries; none for `n = 1`).
        tau => Field::Tau,
        /// The initial estimates `Theta_hat_i(0)` (`n` entries; default zeros).
        theta0 => Field::Theta0,
    }

    /// The network of stage `index + 1` (`index` 0-based, as `rbf[index]` in the schema).
    #[must_use]
    pub fn rbf(mut self, index: usize, net: Rbf<L, D, T>) -> Self {
        if index >= self.order {
            let order = self.order;
            return self.fail(ConfigError::without_value(
                Field::Rbf,
                Some(index),
                Problem::OutOfRange { order },
            ));
        }
        match self.rbf.get_mut(index) {
            Some(slot) => {
                *slot = Some(net);
                self
            }
            None => self.fail(ConfigError::without_value(
                Field::Rbf,
                Some(index),
                Problem::ExceedsCapacity { capacity: N },
            )),
        }
    }

    /// Every stage's network: `count` nodes on the diagonal of its input space (dimension
    /// `d_1 = 3`, `d_i = i + 2`), evenly spaced in `[low, high]`, of width `width` (see
    /// [`Rbf::diagonal`]).
    #[must_use]
    pub fn rbf_diagonal(mut self, low: T, high: T, count: usize, width: T) -> Self {
        for k in 0..self.order.min(N) {
            match Rbf::diagonal(input_dim(k), low, high, count, width) {
                Ok(net) => self = self.rbf(k, net),
                Err(e) => return self.fail(e.at(k)),
            }
        }
        self
    }

    /// The configuration, validated.
    ///
    /// # Errors
    /// The first problem met: an order out of range, a list of the wrong length or a network
    /// index out of range (in the order of the calls), a missing field, then every rule of
    /// [`Config::validate`].
    pub fn build(self) -> Result<Config<N, L, D, T>, ConfigError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        let n = self.order;
        let missing = |field| Err(ConfigError::without_value(field, None, Problem::Missing));
        let [Some(alpha), Some(beta), Some(b)] = self.scalars else {
            let k = self.scalars.iter().position(Option::is_none).unwrap_or(0);
            return missing(SCALAR_FIELDS.get(k).copied().unwrap_or(Field::Alpha));
        };
        for (field, &given) in LIST_FIELDS.into_iter().zip(&self.given) {
            let optional = field == Field::Theta0 || (field == Field::Tau && n < 2);
            if !given && !optional {
                return missing(field);
            }
        }
        let mut nets = [None; N];
        for (k, net) in self.rbf.iter().enumerate().take(n) {
            match net {
                Some(net) => {
                    if let Some(slot) = nets.get_mut(k) {
                        *slot = Some(*net);
                    }
                }
                None => {
                    return Err(ConfigError::without_value(
                        Field::Rbf,
                        Some(k),
                        Problem::Missing,
                    ))
                }
            }
        }
        let Some(Some(first)) = nets.first().copied() else {
            return missing(Field::Rbf);
        };
        let nets = nets.map(|net| net.unwrap_or(first));
        let mut lists: [&[T]; 9] = [&[]; 9];
        for ((slot, values), field) in lists.iter_mut().zip(&self.lists).zip(LIST_FIELDS) {
            *slot = values.get(..list_len(field, n)).unwrap_or(values);
        }
        let gains = Gains::from_lists(lists);
        let mut cfg = Config::from_slices(n, self.mode, alpha, beta, b, &gains, &nets)?;
        cfg.filter_init = self.filter_init;
        cfg.discretisation = self.discretisation;
        Ok(cfg)
    }
}
