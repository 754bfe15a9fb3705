//! The gains of a baseline and their validation, once, at construction.

use super::{Baseline, Kind, State};
use crate::error::{ConfigError, Field, Problem};

/// The gains of a baseline, as slices (`n` is the length of `k`).
///
/// A gain the kind does not use (`c` but for [`Kind::Blf`], `ki` but for
/// [`Kind::Integral`]) is ignored, as the Python `BaselineBank` ignores it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains<'a> {
    /// `k_1 .. k_n`, finite and `> 0`; their number sets the order `n`.
    pub k: &'a [f64],
    /// `tau_2 .. tau_n`, `n - 1` filter time constants, finite and `> 0` (s).
    pub tau: &'a [f64],
    /// `kb_1 .. kb_n`: the barriers of [`Kind::Blf`] (required, finite and `> 0`), or the
    /// reported bounds of the other kinds (optional, each `> 0` or `+inf`; `None` is all
    /// `+inf`).
    pub kb: Option<&'a [f64]>,
    /// `c_1 .. c_n` of [`Kind::Blf`], finite and `> 0`.
    pub c: Option<&'a [f64]>,
    /// `ki_1 .. ki_n` of [`Kind::Integral`], finite and `>= 0` (0 for a stage without
    /// integral action).
    pub ki: Option<&'a [f64]>,
    /// Whether the known signals `ydot_i` (and, for BLF, `-xi_i/2` at `i < n`) are fed
    /// forward: the counterpart of the law's `"compensated"` mode (on) or `"paper"` mode
    /// (off).
    pub feedforward: bool,
}

impl<'a> Gains<'a> {
    /// Gains `k` and `tau`, no `kb`, `c` or `ki`, with feedforward (the Python default).
    #[must_use]
    pub const fn new(k: &'a [f64], tau: &'a [f64]) -> Self {
        Self {
            k,
            tau,
            kb: None,
            c: None,
            ki: None,
            feedforward: true,
        }
    }

    /// The same gains with barriers (or reported bounds) `kb`.
    #[must_use]
    pub const fn kb(mut self, kb: &'a [f64]) -> Self {
        self.kb = Some(kb);
        self
    }

    /// The same gains with barrier-term gains `c`.
    #[must_use]
    pub const fn c(mut self, c: &'a [f64]) -> Self {
        self.c = Some(c);
        self
    }

    /// The same gains with integral gains `ki`.
    #[must_use]
    pub const fn ki(mut self, ki: &'a [f64]) -> Self {
        self.ki = Some(ki);
        self
    }

    /// The same gains with the feedforward switched on or off.
    #[must_use]
    pub const fn feedforward(mut self, on: bool) -> Self {
        self.feedforward = on;
        self
    }
}

/// What a gain must satisfy.
#[derive(Clone, Copy)]
enum Rule {
    /// Finite and `> 0`.
    Positive,
    /// Finite and `>= 0`.
    NonNegative,
    /// `> 0` or `+inf`.
    PositiveOrInf,
}

/// `src` (of `expected` entries, each obeying `rule`) copied into an array padded by `pad`.
fn checked<const N: usize>(
    field: Field,
    src: &[f64],
    expected: usize,
    rule: Rule,
    pad: f64,
) -> Result<[f64; N], ConfigError> {
    if src.len() != expected {
        return Err(ConfigError::count(
            field,
            None,
            src.len(),
            Problem::WrongLength {
                expected,
                got: src.len(),
            },
        ));
    }
    let mut out = [pad; N];
    for (i, (d, &v)) in out.iter_mut().zip(src).enumerate() {
        let problem = match rule {
            Rule::Positive | Rule::NonNegative if !v.is_finite() => Some(Problem::NotFinite),
            Rule::PositiveOrInf if v.is_nan() => Some(Problem::NotFinite),
            Rule::Positive | Rule::PositiveOrInf if !(v > 0.0) => Some(Problem::NotPositive),
            Rule::NonNegative if !(v >= 0.0) => Some(Problem::Negative),
            _ => None,
        };
        if let Some(problem) = problem {
            return Err(ConfigError::new(field, Some(i), v, problem));
        }
        *d = v;
    }
    Ok(out)
}

/// A required gain of `kind`.
fn required(field: Field, v: Option<&[f64]>) -> Result<&[f64], ConfigError> {
    v.ok_or(ConfigError::without_value(field, None, Problem::Missing))
}

/// The gain `field` of `n` entries obeying `rule` where the kind uses it (then it is required),
/// zeros where it does not.
fn used_by<const N: usize>(
    used: bool,
    field: Field,
    src: Option<&[f64]>,
    n: usize,
    rule: Rule,
) -> Result<[f64; N], ConfigError> {
    if used {
        checked(field, required(field, src)?, n, rule, 0.0)
    } else {
        Ok([0.0; N])
    }
}

/// Fails on the first entry of `values` (the first `n`) whose derived constant `f(v)` is not
/// finite and `> 0`.
fn derived(
    field: Field,
    values: &[f64],
    n: usize,
    name: &'static str,
    f: impl Fn(f64) -> f64,
) -> Result<(), ConfigError> {
    for (i, &v) in values.iter().take(n).enumerate() {
        let d = f(v);
        if !(d.is_finite() && d > 0.0) {
            return Err(ConfigError::new(
                field,
                Some(i),
                v,
                Problem::DerivedNotFinite { derived: name },
            ));
        }
    }
    Ok(())
}

impl<const N: usize> Baseline<N> {
    /// A baseline of `kind` with `gains`, in its initial state (filters not yet set,
    /// integrators at 0).
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field, the index and the value, checked in the order
    /// `order`, `k`, `tau`, `kb`, `c`, `ki`:
    /// * `order` (the length of `k`) 0 ([`Problem::NotPositive`]) or above `N`
    ///   ([`Problem::ExceedsCapacity`]);
    /// * a list of the wrong length ([`Problem::WrongLength`]) or a required one missing
    ///   ([`Problem::Missing`]: `kb` and `c` for [`Kind::Blf`], `ki` for
    ///   [`Kind::Integral`]);
    /// * a value out of range: `k`, `tau`, `c` and the barriers of [`Kind::Blf`] finite and
    ///   `> 0`, `ki` finite and `>= 0`, the reported `kb` of the other kinds `> 0` or `+inf`;
    /// * a derived constant that overflows ([`Problem::DerivedNotFinite`]): `1/tau` (the
    ///   filter derivative) or, for [`Kind::Blf`], `kb^2` (which must also stay `> 0`).
    pub fn new(kind: Kind, gains: &Gains<'_>) -> Result<Self, ConfigError> {
        let n = gains.k.len();
        ConfigError::check_count(Field::Order, n, N)?;
        let k = checked(Field::K, gains.k, n, Rule::Positive, 0.0)?;
        let tau = checked(Field::Tau, gains.tau, n - 1, Rule::Positive, 0.0)?;
        derived(Field::Tau, &tau, n - 1, "1/tau", |t| 1.0 / t)?;
        let kb = match (kind, gains.kb) {
            (Kind::Blf, kb) => {
                let kb = checked(
                    Field::Kb,
                    required(Field::Kb, kb)?,
                    n,
                    Rule::Positive,
                    f64::INFINITY,
                )?;
                derived(Field::Kb, &kb, n, "kb^2", |v| v * v)?;
                kb
            }
            (_, Some(kb)) => checked(Field::Kb, kb, n, Rule::PositiveOrInf, f64::INFINITY)?,
            (_, None) => [f64::INFINITY; N],
        };
        let c = used_by(kind == Kind::Blf, Field::C, gains.c, n, Rule::Positive)?;
        let ki = used_by(
            kind == Kind::Integral,
            Field::Ki,
            gains.ki,
            n,
            Rule::NonNegative,
        )?;
        Ok(Self {
            kind,
            order: n,
            feedforward: gains.feedforward,
            k,
            tau,
            kb,
            c,
            ki,
            state: State::default(),
        })
    }
}
