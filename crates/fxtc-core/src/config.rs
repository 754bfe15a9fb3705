//! Controller configuration (see `docs/law.md` §15.1) and its validation.
//!
//! Sizes: a [`Config<N, L, D>`] holds up to `N` stages (the order capacity), up to `L` RBF
//! nodes per stage, and NN inputs of dimension up to `D`. Stage `i` (1-based) has NN input
//! dimension `d_1 = 3`, `d_i = i + 2` (see `docs/law.md` §4), so `D >= max(3, n + 2)`. The run-time
//! order `n = order <= N` selects how many entries are used: a Rust user fixes `N = n` at
//! compile time, a binding picks a capacity and a run-time `n`.
//!
//! Units: `kb_i`, `c_i*` and `a_i` are in the units of the error surface `z_i`; `tau_i` and
//! `1/r_i` are in seconds (the units of `dt`).

use crate::error::{ConfigError, Field, Problem};
use crate::rbf::Rbf;
use crate::real::Real;

/// Which version of the law (see `docs/law.md` §6 and §9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    /// The paper's law verbatim: the known terms `ydot_i` and `xi_i/2` are left to the NN.
    #[default]
    Paper,
    /// Adds `ydot_i - [i<n] xi_i/2` to every `varrho_i` (see `docs/law.md` §9).
    Compensated,
}

impl Mode {
    /// The schema name: `"paper"` or `"compensated"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Compensated => "compensated",
        }
    }

    /// Parses a schema name.
    ///
    /// # Errors
    /// [`Field::Mode`] / [`Problem::UnknownMode`] for anything but `"paper"`, `"compensated"`.
    pub fn from_name(name: &str) -> Result<Self, ConfigError> {
        match name {
            "paper" => Ok(Self::Paper),
            "compensated" => Ok(Self::Compensated),
            _ => Err(ConfigError::without_value(
                Field::Mode,
                None,
                Problem::UnknownMode,
            )),
        }
    }
}

/// How the command filters `s_2..s_n` start, at the first step after construction or
/// [`reset`](crate::Controller::reset) (see `docs/law.md` §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum FilterInit {
    /// `s_i(0) = varrho_{i-1}(0)`: no initial filter error (`w_i(0) = 0`), so
    /// `z_i(0) = x_i(0) - varrho_{i-1}(0)`, which must lie inside its barrier: this restricts
    /// the admissible `x(0)`.
    #[default]
    Virtual,
    /// `s_i(0) = x_i(0)`: every `z_i(0) = 0` for `i >= 2`, so any `x(0)` with `|z_1(0)| < kb_1`
    /// can start; the filter error `w_i(0) = x_i(0) - varrho_{i-1}(0)` then decays with the
    /// time constant `tau_i`.
    State,
}

impl FilterInit {
    /// The schema name: `"virtual"` or `"state"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Virtual => "virtual",
            Self::State => "state",
        }
    }

    /// Parses a schema name.
    ///
    /// # Errors
    /// [`Field::FilterInit`] / [`Problem::UnknownFilterInit`] for anything but `"virtual"`,
    /// `"state"`.
    pub fn from_name(name: &str) -> Result<Self, ConfigError> {
        match name {
            "virtual" => Ok(Self::Virtual),
            "state" => Ok(Self::State),
            _ => Err(ConfigError::without_value(
                Field::FilterInit,
                None,
                Problem::UnknownFilterInit,
            )),
        }
    }
}

/// How the law is sampled (see `docs/law.md` §8 and §8.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Discretisation {
    /// Every term of `varrho_i` at the sampled `z_i(t_k)` (the paper's law, sampled).
    #[default]
    Explicit,
    /// The power and barrier part of `varrho_i` at the implicit point `y_i`, the root of
    /// `y = z_i + dt (phi_i(y) + rho_i)` in `(-kb_i, kb_i)` (see `docs/law.md` §8.1).
    Implicit,
}

impl Discretisation {
    /// The schema name: `"explicit"` or `"implicit"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Explicit => "explicit",
            Self::Implicit => "implicit",
        }
    }

    /// Parses a schema name.
    ///
    /// # Errors
    /// [`Field::Discretisation`] / [`Problem::UnknownDiscretisation`] for anything but
    /// `"explicit"`, `"implicit"`.
    pub fn from_name(name: &str) -> Result<Self, ConfigError> {
        match name {
            "explicit" => Ok(Self::Explicit),
            "implicit" => Ok(Self::Implicit),
            _ => Err(ConfigError::without_value(
                Field::Discretisation,
                None,
                Problem::UnknownDiscretisation,
            )),
        }
    }
}

/// NN input dimension of stage `k` (0-based): `d_1 = 3`, `d_i = i + 2`.
#[must_use]
pub const fn input_dim(k: usize) -> usize {
    if k == 0 {
        3
    } else {
        k + 3
    }
}

/// The design parameters of the law (see `docs/law.md` §15.1), for up to `N` stages.
///
/// Per-stage arrays hold stage `i` at index `i - 1`; only the first `order` entries are used.
/// `tau[j]` is the time constant of the filter of `s_{j+2}`: `tau` takes `n - 1` numbers
/// everywhere they are given ([`Config::builder`], [`Config::from_slices`]), and
/// [`Config::tau()`](Config::tau()) reads them back. Build a configuration with the builder
/// (named setters, lengths checked) or fill the fields directly; either way
/// [`Config::validate`] runs when a [`Controller`](crate::Controller) is constructed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize, const L: usize, const D: usize, T: Real = f64> {
    /// System order `n` (`1 <= n <= N`).
    pub order: usize,
    /// Law variant.
    pub mode: Mode,
    /// How the filters start (default [`FilterInit::Virtual`]).
    pub filter_init: FilterInit,
    /// How the law is sampled (default [`Discretisation::Explicit`]).
    pub discretisation: Discretisation,
    /// Fractional exponent `alpha` in (0, 1).
    pub alpha: T,
    /// High-order exponent `beta > 1`.
    pub beta: T,
    /// MLP normalising constant `b > 0` (see `docs/law.md` §11 item 2).
    pub b: T,
    /// Barrier bounds `kb_i > 0` of `|z_i|`.
    pub kb: [T; N],
    /// Gains `c_i1 > 0` of the `alpha` terms.
    pub c1: [T; N],
    /// Gains `c_i2 > 0` of the `beta` terms.
    pub c2: [T; N],
    /// Robust gains `c_i3 > 0`.
    pub c3: [T; N],
    /// Young constants `a_i > 0`.
    pub a: [T; N],
    /// Adaptation gains `gamma_i > 0`.
    pub gamma: [T; N],
    /// Leakage rates `r_i >= 0`.
    pub r: [T; N],
    /// Filter time constants `tau_2..tau_n > 0` (index `j` is `tau_{j+2}`): `order - 1`
    /// entries are used, as [`Config::tau()`](Config::tau()) returns them; the rest of the array is
    /// storage and ignored (the builder and [`Config::from_slices`] take `n - 1` entries).
    pub tau: [T; N],
    /// Initial estimates `Theta_hat_i(0) >= 0`.
    pub theta0: [T; N],
    /// One RBF network per stage.
    pub rbf: [Rbf<L, D, T>; N],
}

/// The per-stage number lists of a configuration, as slices (lengths checked by
/// [`Config::from_slices`]).
#[derive(Clone, Copy, Debug)]
pub struct Gains<'a, T: Real = f64> {
    /// `kb`, `n` numbers.
    pub kb: &'a [T],
    /// `c1`, `n` numbers.
    pub c1: &'a [T],
    /// `c2`, `n` numbers.
    pub c2: &'a [T],
    /// `c3`, `n` numbers.
    pub c3: &'a [T],
    /// `a`, `n` numbers.
    pub a: &'a [T],
    /// `gamma`, `n` numbers.
    pub gamma: &'a [T],
    /// `r`, `n` numbers.
    pub r: &'a [T],
    /// `tau`, `n - 1` numbers.
    pub tau: &'a [T],
    /// `theta0`, `n` numbers.
    pub theta0: &'a [T],
}

/// The scalar number fields, in the schema's order (`alpha`, `beta`, `b`).
pub const SCALAR_FIELDS: [Field; 3] = [Field::Alpha, Field::Beta, Field::B];

/// The fields of the per-stage lists, in the schema's order (the order of [`Gains`] and of
/// [`Gains::from_lists`]).
pub const LIST_FIELDS: [Field; 9] = [
    Field::Kb,
    Field::C1,
    Field::C2,
    Field::C3,
    Field::A,
    Field::Gamma,
    Field::R,
    Field::Tau,
    Field::Theta0,
];

/// The number of entries the list `field` takes at order `order`: `order - 1` for `tau`
/// (none for `order = 0`), `order` for every other list.
#[must_use]
pub fn list_len(field: Field, order: usize) -> usize {
    if field == Field::Tau {
        order.saturating_sub(1)
    } else {
        order
    }
}

impl<'a, T: Real> Gains<'a, T> {
    /// The lists in the order of [`LIST_FIELDS`] (the inverse of [`Gains::from_lists`]).
    #[must_use]
    pub const fn lists(&self) -> [&'a [T]; 9] {
        [
            self.kb,
            self.c1,
            self.c2,
            self.c3,
            self.a,
            self.gamma,
            self.r,
            self.tau,
            self.theta0,
        ]
    }

    /// The lists given in the order of [`LIST_FIELDS`].
    #[must_use]
    pub const fn from_lists(lists: [&'a [T]; 9]) -> Self {
        let [kb, c1, c2, c3, a, gamma, r, tau, theta0] = lists;
        Self {
            kb,
            c1,
            c2,
            c3,
            a,
            gamma,
            r,
            tau,
            theta0,
        }
    }
}

fn copy_into<const N: usize, T: Real>(
    field: Field,
    dst: &mut [T; N],
    src: &[T],
    expected: usize,
) -> Result<(), ConfigError> {
    if src.len() != expected {
        return Err(ConfigError::wrong_length(field, expected, src.len()));
    }
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
    Ok(())
}

impl<const N: usize, const L: usize, const D: usize, T: Real> Config<N, L, D, T> {
    /// Assembles and validates a configuration from slices; `rbf` must hold at least `order`
    /// networks (extra ones are ignored).
    ///
    /// # Errors
    /// A list of the wrong length ([`Problem::WrongLength`]), an order above the capacity `N`,
    /// and every rule of [`Config::validate`].
    pub fn from_slices(
        order: usize,
        mode: Mode,
        alpha: T,
        beta: T,
        b: T,
        gains: &Gains<'_, T>,
        rbf: &[Rbf<L, D, T>],
    ) -> Result<Self, ConfigError> {
        Self::check_order(order)?;
        let first = rbf
            .first()
            .copied()
            .ok_or(ConfigError::wrong_length(Field::Rbf, order, 0))?;
        if rbf.len() < order {
            return Err(ConfigError::wrong_length(Field::Rbf, order, rbf.len()));
        }
        let mut cfg = Self {
            order,
            mode,
            filter_init: FilterInit::Virtual,
            discretisation: Discretisation::Explicit,
            alpha,
            beta,
            b,
            kb: [T::ZERO; N],
            c1: [T::ZERO; N],
            c2: [T::ZERO; N],
            c3: [T::ZERO; N],
            a: [T::ZERO; N],
            gamma: [T::ZERO; N],
            r: [T::ZERO; N],
            tau: [T::ZERO; N],
            theta0: [T::ZERO; N],
            rbf: [first; N],
        };
        copy_into(Field::Kb, &mut cfg.kb, gains.kb, order)?;
        copy_into(Field::C1, &mut cfg.c1, gains.c1, order)?;
        copy_into(Field::C2, &mut cfg.c2, gains.c2, order)?;
        copy_into(Field::C3, &mut cfg.c3, gains.c3, order)?;
        copy_into(Field::A, &mut cfg.a, gains.a, order)?;
        copy_into(Field::Gamma, &mut cfg.gamma, gains.gamma, order)?;
        copy_into(Field::R, &mut cfg.r, gains.r, order)?;
        copy_into(Field::Tau, &mut cfg.tau, gains.tau, order - 1)?;
        copy_into(Field::Theta0, &mut cfg.theta0, gains.theta0, order)?;
        for (d, s) in cfg.rbf.iter_mut().zip(rbf) {
            *d = *s;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    pub(crate) fn check_order(order: usize) -> Result<(), ConfigError> {
        let problem = if order == 0 {
            Problem::NotPositive
        } else if order > N {
            Problem::ExceedsCapacity { capacity: N }
        } else if input_dim(order - 1) > D {
            Problem::ExceedsCapacity {
                capacity: D.saturating_sub(2),
            }
        } else {
            return Ok(());
        };
        Err(ConfigError::count(Field::Order, None, order, problem))
    }

    /// Checks every rule of `docs/law.md` §15.1: `1 <= order <= N` (and `order + 2 <= D`), `alpha` in
    /// (0, 1), `beta > 1`, `b > 0`; `kb, c1, c2, c3, a, gamma > 0`, `r >= 0`, `tau > 0`,
    /// `theta0 >= 0` entry by entry; every network has input dimension `d_i` and a width
    /// `> 0`; every number finite; and the constants the law derives from them finite, so
    /// that a state on the reference (every `z_i = 0`) can always be stepped: `kb^2` and
    /// `1/kb^2`, `1/(2 a^2)`, `b c3`, `b/(2 a^2)`, `gamma/(2 a^2)`, `2 r`, `2 r theta0`,
    /// `b theta0/(2 a^2)`, `1/tau`, `2 beta - 1` (and `2/width^2`, checked by [`Rbf`]).
    ///
    /// This is the single source of the value rules: the binding and every file format go
    /// through it.
    ///
    /// # Errors
    /// The first rule broken, naming the field the user wrote (for an overflowing product,
    /// the factor of larger magnitude), its index and its value.
    ///
    /// ```
    /// use fxtc_core::{presets, Mode};
    /// let mut cfg = presets::example_a_config(Mode::Paper)?;
    /// cfg.kb[0] = 1e-160; // 1/kb^2 overflows: the controller could never step
    /// let err = cfg.validate().unwrap_err();
    /// assert_eq!(err.to_string(), "kb[0] = 1e-160: 1/kb^2 overflows, no step could be computed");
    /// let mut cfg = presets::example_a_config(Mode::Paper)?;
    /// (cfg.gamma[0], cfg.a[0]) = (1e308, 0.5); // gamma/(2 a^2) = 2e308 overflows
    /// assert_eq!(
    ///     cfg.validate().unwrap_err().to_string(),
    ///     "gamma[0] = 1e+308: gamma/(2 a^2) overflows, no step could be computed"
    /// );
    /// # Ok::<(), fxtc_core::ConfigError>(())
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        Self::check_order(self.order)?;
        let n = self.order;
        scalar(
            Field::Alpha,
            self.alpha,
            |v| v > T::ZERO && v < T::ONE,
            Problem::OutsideOpen { lo: 0.0, hi: 1.0 },
        )?;
        scalar(
            Field::Beta,
            self.beta,
            |v| v > T::ONE,
            Problem::NotAbove { min: 1.0 },
        )?;
        scalar(Field::B, self.b, |v| v > T::ZERO, Problem::NotPositive)?;
        positive(Field::Kb, &self.kb, n)?;
        positive(Field::C1, &self.c1, n)?;
        positive(Field::C2, &self.c2, n)?;
        positive(Field::C3, &self.c3, n)?;
        positive(Field::A, &self.a, n)?;
        positive(Field::Gamma, &self.gamma, n)?;
        non_negative(Field::R, &self.r, n)?;
        positive(Field::Tau, &self.tau, n - 1)?;
        non_negative(Field::Theta0, &self.theta0, n)?;
        for (k, net) in self.rbf.iter().take(n).enumerate() {
            let expected = input_dim(k);
            if net.dim() != expected {
                return Err(ConfigError::count(
                    Field::RbfCenters,
                    Some(k),
                    net.dim(),
                    Problem::WrongDimension {
                        expected,
                        got: net.dim(),
                    },
                ));
            }
            // Rbf constructors already guarantee finite centres and a valid width; re-check
            // the width here because the fields of a Config are public.
            if !(net.width() > T::ZERO && net.width().is_finite()) {
                return Err(ConfigError::new(
                    Field::RbfWidth,
                    Some(k),
                    net.width().to_f64(),
                    Problem::NotPositive,
                ));
            }
        }
        // Derived constants of the step must be finite (no overflow hidden in the hot path),
        // and so must their products with theta0 that the first step on the reference forms.
        let b = Factor::new(Field::B, None, self.b);
        for k in 0..n {
            let get = |arr: &[T; N]| arr.get(k).copied().unwrap_or(T::NAN);
            let i = Some(k);
            let kb = get(&self.kb);
            derived(Field::Kb, i, kb, kb * kb, "kb^2")?;
            derived(Field::Kb, i, kb, T::ONE / (kb * kb), "1/kb^2")?;
            let a = get(&self.a);
            let inv_2a2 = T::ONE / (T::TWO * a * a);
            derived(Field::A, i, a, inv_2a2, "1/(2 a^2)")?;
            let a = Factor::with_magnitude(Field::A, i, a, inv_2a2);
            let c3 = Factor::new(Field::C3, i, get(&self.c3));
            let gamma = Factor::new(Field::Gamma, i, get(&self.gamma));
            let r = get(&self.r);
            derived(Field::R, i, r, T::TWO * r, "2 r")?;
            let r = Factor::with_magnitude(Field::R, i, r, T::TWO * r);
            let theta0 = Factor::new(Field::Theta0, i, get(&self.theta0));
            let nn_gain = product(b, a, "b/(2 a^2)")?;
            product(b, c3, "b c3")?;
            product(gamma, a, "gamma/(2 a^2)")?;
            product(theta0, r, "2 r theta0")?;
            product(theta0, nn_gain, "b theta0/(2 a^2)")?;
            if k + 1 < n {
                let tau = get(&self.tau);
                derived(Field::Tau, i, tau, T::ONE / tau, "1/tau")?;
            }
        }
        derived(
            Field::Beta,
            None,
            self.beta,
            T::TWO * self.beta - T::ONE,
            "2 beta - 1",
        )?;
        Ok(())
    }

    /// The `n - 1` filter time constants `tau_2..tau_n` in use (the array [`Config::tau`]
    /// has room for `N`; entries from `order - 1` on are ignored).
    #[must_use]
    pub fn tau(&self) -> &[T] {
        let filters = self.order.saturating_sub(1);
        self.tau.get(..filters).unwrap_or(&self.tau)
    }

    /// `true` if `alpha < 0.6`, outside the range of the paper's Remark 4 (allowed, but a
    /// binding should warn).
    #[must_use]
    pub fn alpha_below_remark_4(&self) -> bool {
        self.alpha < T::from_f64(0.6)
    }
}

fn scalar<T: Real>(
    field: Field,
    v: T,
    ok: impl Fn(T) -> bool,
    problem: Problem,
) -> Result<(), ConfigError> {
    if !v.is_finite() {
        return Err(ConfigError::new(
            field,
            None,
            v.to_f64(),
            Problem::NotFinite,
        ));
    }
    if !ok(v) {
        return Err(ConfigError::new(field, None, v.to_f64(), problem));
    }
    Ok(())
}

fn positive<T: Real>(field: Field, arr: &[T], n: usize) -> Result<(), ConfigError> {
    for (i, &v) in arr.iter().take(n).enumerate() {
        if !v.is_finite() {
            return Err(ConfigError::new(
                field,
                Some(i),
                v.to_f64(),
                Problem::NotFinite,
            ));
        }
        if !(v > T::ZERO) {
            return Err(ConfigError::new(
                field,
                Some(i),
                v.to_f64(),
                Problem::NotPositive,
            ));
        }
    }
    Ok(())
}

fn non_negative<T: Real>(field: Field, arr: &[T], n: usize) -> Result<(), ConfigError> {
    for (i, &v) in arr.iter().take(n).enumerate() {
        if !v.is_finite() {
            return Err(ConfigError::new(
                field,
                Some(i),
                v.to_f64(),
                Problem::NotFinite,
            ));
        }
        if !(v >= T::ZERO) {
            return Err(ConfigError::new(
                field,
                Some(i),
                v.to_f64(),
                Problem::Negative,
            ));
        }
    }
    Ok(())
}

fn derived<T: Real>(
    field: Field,
    index: Option<usize>,
    value: T,
    derived: T,
    name: &'static str,
) -> Result<(), ConfigError> {
    if derived.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            index,
            value.to_f64(),
            Problem::DerivedNotFinite { derived: name },
        ))
    }
}

/// A factor of a derived product: the field the user wrote, its value, and the magnitude it
/// enters the product with (`1/(2 a^2)` for `a`).
#[derive(Clone, Copy)]
struct Factor<T: Real> {
    field: Field,
    index: Option<usize>,
    value: T,
    magnitude: T,
}

impl<T: Real> Factor<T> {
    const fn new(field: Field, index: Option<usize>, value: T) -> Self {
        Self::with_magnitude(field, index, value, value)
    }

    const fn with_magnitude(field: Field, index: Option<usize>, value: T, magnitude: T) -> Self {
        Self {
            field,
            index,
            value,
            magnitude,
        }
    }
}

/// The product of two factors, which must be finite; otherwise the factor of larger
/// magnitude (in decades) is the one reported. The result is a factor attributed the same
/// way, for a further product.
fn product<T: Real>(
    x: Factor<T>,
    y: Factor<T>,
    name: &'static str,
) -> Result<Factor<T>, ConfigError> {
    let value = x.magnitude * y.magnitude;
    let decades = |f: &Factor<T>| libm::fabs(libm::log10(libm::fabs(f.magnitude.to_f64())));
    let culprit = if decades(&x) >= decades(&y) { x } else { y };
    if !value.is_finite() {
        return Err(ConfigError::new(
            culprit.field,
            culprit.index,
            culprit.value.to_f64(),
            Problem::DerivedNotFinite { derived: name },
        ));
    }
    Ok(Factor::with_magnitude(
        culprit.field,
        culprit.index,
        culprit.value,
        value,
    ))
}
