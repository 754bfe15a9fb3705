//! Error types: all `Copy`, allocation-free, and printable through [`core::fmt::Display`].
//!
//! * [`ConfigError`]: an invalid configuration, found once at construction. It names the
//!   [`Field`] of the schema (see `docs/law.md` §15.1), the 0-based index in that field, and
//!   the value.
//! * [`StepError`]: a step that could not be computed (see `docs/law.md` §15.2). On every
//!   `StepError` the controller's state is exactly what it was before the call.
//! * [`BoundError`]: the fixed-time bound (see `docs/law.md` §7) does not exist for the given
//!   data.

use core::fmt;

use crate::repr::PyFloat;

/// A field of the configuration schema (see `docs/law.md` §15.1), spelled as in the schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Field {
    /// `order`, the system order `n`.
    Order,
    /// `mode`.
    Mode,
    /// `filter_init`, how the filters start.
    FilterInit,
    /// `discretisation`, how the law is sampled.
    Discretisation,
    /// `alpha`, the fractional fixed-time exponent in (0, 1).
    Alpha,
    /// `beta`, the high-order fixed-time exponent (> 1).
    Beta,
    /// `b`, the normalising constant of the minimal learning parameter.
    B,
    /// `kb`, the barrier bounds of the error surfaces.
    Kb,
    /// `c1`, gains of the `alpha` power terms.
    C1,
    /// `c2`, gains of the `beta` power terms.
    C2,
    /// `c3`, robust (approximation-error) gains.
    C3,
    /// `a`, the Young constants of the NN term.
    A,
    /// `gamma`, adaptation gains.
    Gamma,
    /// `r`, sigma-modification (leakage) rates.
    R,
    /// `tau`, filter time constants of `s_2..s_n`.
    Tau,
    /// `theta0`, initial adaptive estimates.
    Theta0,
    /// `rbf[i].centers`, the RBF centres of stage `i`.
    RbfCenters,
    /// `rbf[i].width`, the RBF width `eta_i`.
    RbfWidth,
    /// `rbf`, the list of networks itself.
    Rbf,
    /// `rbf[i].nodes`, the number of nodes of a diagonal grid (the compact form).
    RbfNodes,
    /// `rbf[i].low`, the first centre coordinate of a diagonal grid.
    RbfLow,
    /// `rbf[i].high`, the last centre coordinate of a diagonal grid.
    RbfHigh,
    /// `k`, the linear gains of a baseline controller (see [`crate::baseline`]).
    K,
    /// `c`, the barrier-term gains of the BLF baseline (see [`crate::baseline`]).
    C,
    /// `ki`, the integral gains of the integral baseline (see [`crate::baseline`]).
    Ki,
}

impl Field {
    /// The field's name in the configuration schema.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Order => "order",
            Self::Mode => "mode",
            Self::FilterInit => "filter_init",
            Self::Discretisation => "discretisation",
            Self::Alpha => "alpha",
            Self::Beta => "beta",
            Self::B => "b",
            Self::Kb => "kb",
            Self::C1 => "c1",
            Self::C2 => "c2",
            Self::C3 => "c3",
            Self::A => "a",
            Self::Gamma => "gamma",
            Self::R => "r",
            Self::Tau => "tau",
            Self::Theta0 => "theta0",
            Self::RbfCenters => "centers",
            Self::RbfWidth => "width",
            Self::Rbf => "rbf",
            Self::RbfNodes => "nodes",
            Self::RbfLow => "low",
            Self::RbfHigh => "high",
            Self::K => "k",
            Self::C => "c",
            Self::Ki => "ki",
        }
    }

    /// Whether the field lives inside an element of `rbf` (printed as `rbf[i].name`).
    #[must_use]
    pub const fn is_rbf_member(self) -> bool {
        matches!(
            self,
            Self::RbfCenters | Self::RbfWidth | Self::RbfNodes | Self::RbfLow | Self::RbfHigh
        )
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What is wrong with a configuration value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Problem {
    /// NaN or infinite.
    NotFinite,
    /// Must be `> 0`.
    NotPositive,
    /// Must be `>= 0`.
    Negative,
    /// Must lie in the open interval `(lo, hi)`.
    OutsideOpen {
        /// Lower end (excluded).
        lo: f64,
        /// Upper end (excluded).
        hi: f64,
    },
    /// Must be `> min`.
    NotAbove {
        /// The strict lower bound.
        min: f64,
    },
    /// The list has the wrong number of entries.
    WrongLength {
        /// Entries required.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A network's input dimension is not the stage's `d_1 = 3`, `d_i = i + 2`.
    WrongDimension {
        /// The stage's dimension.
        expected: usize,
        /// The network's.
        got: usize,
    },
    /// The value exceeds the compile-time capacity of this controller type.
    ExceedsCapacity {
        /// The capacity.
        capacity: usize,
    },
    /// A constant the law derives from the value overflows (or underflows to 0 where it
    /// divides), so that no step could ever be computed.
    DerivedNotFinite {
        /// The derived constant, e.g. `"1/kb^2"`, `"gamma/(2 a^2)"`, `"2/width^2"`.
        derived: &'static str,
    },
    /// `mode` is not one of `"paper"`, `"compensated"`.
    UnknownMode,
    /// A required field was not given (see [`ConfigBuilder`](crate::ConfigBuilder)).
    Missing,
    /// The index (for example of `rbf(index, ..)`) is not below the order.
    OutOfRange {
        /// The order `n`.
        order: usize,
    },
    /// `filter_init` is not one of `"virtual"`, `"state"`.
    UnknownFilterInit,
    /// `discretisation` is not one of `"explicit"`, `"implicit"`.
    UnknownDiscretisation,
}

/// The value a [`ConfigError`] is about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A real number of the configuration.
    Real(f64),
    /// A count: an order, a list length, a number of nodes or a dimension.
    Count(usize),
    /// No value (for example an unknown mode name, which is not kept).
    Absent,
}

impl Value {
    /// The value as a real number (a count converted), `None` if absent.
    #[must_use]
    pub const fn as_f64(self) -> Option<f64> {
        match self {
            Self::Real(v) => Some(v),
            #[allow(clippy::cast_precision_loss)]
            Self::Count(n) => Some(n as f64),
            Self::Absent => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Real(v) => write!(f, "{}", PyFloat(v)),
            Self::Count(n) => write!(f, "{n}"),
            Self::Absent => f.write_str("?"),
        }
    }
}

/// An invalid configuration: which field, which entry, which value, and what is wrong.
///
/// ```
/// use fxtc_core::{ConfigError, Field, Problem};
/// let e = ConfigError::new(Field::Kb, Some(1), -1.0, Problem::NotPositive);
/// assert_eq!(e.to_string(), "kb[1] = -1.0: must be > 0");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigError {
    /// The offending field.
    pub field: Field,
    /// 0-based position in the field (for `rbf[i].*`, the network index `i`).
    pub index: Option<usize>,
    /// For `rbf[i].centers`: the flat position (row * d + column) of the bad number.
    pub element: Option<usize>,
    /// The offending value: a number, a count (an order, a length, a node count), or none.
    pub value: Value,
    /// What is wrong.
    pub problem: Problem,
}

impl ConfigError {
    /// A new error about the number `value`.
    #[must_use]
    pub const fn new(field: Field, index: Option<usize>, value: f64, problem: Problem) -> Self {
        Self {
            field,
            index,
            element: None,
            value: Value::Real(value),
            problem,
        }
    }

    /// A new error about a count (an order, a list length, a number of nodes).
    #[must_use]
    pub const fn count(field: Field, index: Option<usize>, count: usize, problem: Problem) -> Self {
        Self {
            field,
            index,
            element: None,
            value: Value::Count(count),
            problem,
        }
    }

    /// `Ok` if a count of `field` lies in `1..=capacity`, else the error of the bound it
    /// misses ([`Problem::NotPositive`] or [`Problem::ExceedsCapacity`], the count as the
    /// value).
    pub(crate) const fn check_count(
        field: Field,
        count: usize,
        capacity: usize,
    ) -> Result<(), Self> {
        let problem = if count == 0 {
            Problem::NotPositive
        } else if count > capacity {
            Problem::ExceedsCapacity { capacity }
        } else {
            return Ok(());
        };
        Err(Self::count(field, None, count, problem))
    }

    /// A list `field` of `got` entries where `expected` are required
    /// ([`Problem::WrongLength`], the count `got` as the value).
    #[must_use]
    pub const fn wrong_length(field: Field, expected: usize, got: usize) -> Self {
        Self::count(field, None, got, Problem::WrongLength { expected, got })
    }

    /// A new error with no value to show (for example an unknown mode name).
    #[must_use]
    pub const fn without_value(field: Field, index: Option<usize>, problem: Problem) -> Self {
        Self {
            field,
            index,
            element: None,
            value: Value::Absent,
            problem,
        }
    }

    /// The same error located in network/entry `index` (used when a nested builder fails).
    #[must_use]
    pub const fn at(mut self, index: usize) -> Self {
        self.index = Some(index);
        self
    }

    /// The same error pointing at one number of a centre matrix.
    #[must_use]
    pub const fn element(mut self, element: usize) -> Self {
        self.element = Some(element);
        self
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let value = self.value;
        match (self.field.is_rbf_member(), self.index) {
            (true, Some(i)) => write!(f, "rbf[{i}].{}", self.field)?,
            (true, None) => write!(f, "rbf[?].{}", self.field)?,
            (false, Some(i)) => write!(f, "{}[{i}]", self.field)?,
            (false, None) => write!(f, "{}", self.field)?,
        }
        if let Some(e) = self.element {
            write!(f, "[{e}]")?;
        }
        match self.problem {
            Problem::WrongLength { expected, got } => {
                write!(f, ": expected {expected} entries, got {got}")
            }
            Problem::WrongDimension { expected, got } => {
                write!(f, ": expected input dimension {expected}, got {got}")
            }
            Problem::ExceedsCapacity { capacity } => write!(
                f,
                " = {value}: exceeds this controller type's capacity {capacity}"
            ),
            Problem::UnknownMode => {
                f.write_str(": unknown mode, expected \"paper\" or \"compensated\"")
            }
            Problem::Missing => f.write_str(": missing"),
            Problem::OutOfRange { order } => {
                write!(f, ": index out of range for order {order}")
            }
            Problem::UnknownFilterInit => {
                f.write_str(": unknown filter initialisation, expected \"virtual\" or \"state\"")
            }
            Problem::UnknownDiscretisation => {
                f.write_str(": unknown discretisation, expected \"explicit\" or \"implicit\"")
            }
            p => {
                write!(f, " = {value}: ")?;
                match p {
                    Problem::NotFinite => f.write_str("must be finite"),
                    Problem::NotPositive => f.write_str("must be > 0"),
                    Problem::Negative => f.write_str("must be >= 0"),
                    Problem::OutsideOpen { lo, hi } => {
                        write!(f, "must lie in ({}, {})", PyFloat(lo), PyFloat(hi))
                    }
                    Problem::NotAbove { min } => write!(f, "must be > {}", PyFloat(min)),
                    Problem::DerivedNotFinite { derived } => {
                        write!(f, "{derived} overflows, no step could be computed")
                    }
                    Problem::WrongLength { .. }
                    | Problem::WrongDimension { .. }
                    | Problem::ExceedsCapacity { .. }
                    | Problem::UnknownMode
                    | Problem::Missing
                    | Problem::OutOfRange { .. }
                    | Problem::UnknownFilterInit
                    | Problem::UnknownDiscretisation => Ok(()),
                }
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// A step input, named as in `step(x, xd, xd_dot, xd_ddot, dt)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Input {
    /// `x[index]` (0-based).
    X(usize),
    /// The reference `xd`.
    Xd,
    /// The reference velocity `xd_dot`.
    XdDot,
    /// The reference acceleration `xd_ddot`.
    XdDdot,
}

impl fmt::Display for Input {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::X(i) => write!(f, "x[{i}]"),
            Self::Xd => f.write_str("xd"),
            Self::XdDot => f.write_str("xd_dot"),
            Self::XdDdot => f.write_str("xd_ddot"),
        }
    }
}

/// A computed quantity that came out non-finite (see [`StepError::NonFinite`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// The virtual control `varrho_i` (or `u = varrho_n`).
    Varrho,
    /// The updated estimate `Theta_hat_i`.
    ThetaHat,
    /// The updated filter state `s_i`.
    FilterState,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Varrho => "varrho",
            Self::ThetaHat => "theta_hat",
            Self::FilterState => "s",
        })
    }
}

/// Why a quantity of the law overflowed (see [`StepError::NonFinite`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cause {
    /// `z_i` is so close to its barrier that the terms in `1/D_i` overflow.
    Barrier {
        /// The margin `kb_i - |z_i|` left.
        margin: f64,
    },
    /// `dt` is so large that the Euler update `dt Theta_hat_i_dot` overflows.
    LargeDt {
        /// The `dt` given.
        dt: f64,
    },
    /// The estimate `Theta_hat_i` is so large that its terms overflow.
    LargeEstimate {
        /// The estimate at `t_k`.
        theta_hat: f64,
    },
    /// The filter error `w_i = s_i - varrho_{i-1}` (a huge virtual control or filter state)
    /// overflows.
    LargeFilterError {
        /// `w_i` (possibly infinite).
        w: f64,
    },
    /// One term of `varrho_i` (or their sum) overflows: a gain or a signal is too large.
    LargeTerm {
        /// The term, named as in [`StageTerms`](crate::StageTerms) (`"sum"` for the sum).
        term: &'static str,
    },
    /// The implicit solve of the stage (`discretisation = "implicit"`, `docs/law.md` §8.1)
    /// did not converge within its iteration bound.
    ImplicitSolve {
        /// The iterations made.
        iterations: usize,
    },
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Barrier { margin } => write!(
                f,
                "too close to the barrier, kb - |z| = {}",
                PyFloat(margin)
            ),
            Self::LargeDt { dt } => write!(f, "dt = {} is too large", PyFloat(dt)),
            Self::LargeEstimate { theta_hat } => {
                write!(f, "the estimate {} is too large", PyFloat(theta_hat))
            }
            Self::LargeFilterError { w } => write!(
                f,
                "the filter error s - varrho = {} is too large",
                PyFloat(w)
            ),
            Self::LargeTerm { term } => {
                write!(
                    f,
                    "the term {term} overflows: a gain or a signal is too large"
                )
            }
            Self::ImplicitSolve { iterations } => write!(
                f,
                "the implicit solve did not converge in {iterations} iterations"
            ),
        }
    }
}

/// Why a step was refused. The controller state is unchanged after every variant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// `x` has the wrong number of entries.
    InputLength {
        /// The order `n`.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// An input is NaN or infinite.
    NonFiniteInput {
        /// Which input.
        input: Input,
        /// Its value.
        value: f64,
    },
    /// `dt` is not finite and `> 0`.
    InvalidDt {
        /// The value given.
        dt: f64,
    },
    /// `2 r_i dt > 1`: the explicit Euler step of the estimate (see `docs/law.md` §8) would
    /// take `Theta_hat_i` below 0, the invariant `Theta_hat_i >= 0` that `theta0` and
    /// `import_state` enforce. The largest admissible step is `dt_max = 1/(2 max_i r_i)`.
    DtTooLarge {
        /// The value given.
        dt: f64,
        /// 1-based index `i` of the stage with the largest leakage `r_i`.
        index: usize,
        /// `1/(2 r_i)`, the largest `dt` the estimate of that stage admits.
        dt_max: f64,
    },
    /// `|z_i| >= kb_i` or `z_i` is not finite: the barrier Lyapunov function is undefined.
    BarrierViolation {
        /// 1-based stage index `i`, as in the paper.
        index: usize,
        /// The error surface `z_i` that was rejected.
        z: f64,
        /// The bound `kb_i`.
        kb: f64,
    },
    /// The law overflowed to a non-finite value.
    NonFinite {
        /// Which quantity.
        quantity: Quantity,
        /// 1-based stage index `i`.
        index: usize,
        /// Why.
        cause: Cause,
    },
}

/// `"{name}: expected shape ({expected},), got ({got},)"`, the message of a vector argument of
/// the wrong length.
fn wrong_shape(f: &mut fmt::Formatter<'_>, name: &str, expected: usize, got: usize) -> fmt::Result {
    write!(f, "{name}: expected shape ({expected},), got ({got},)")
}

/// `"{location} = {value}: {rule}"`, the message of one number that breaks a rule.
fn entry(
    f: &mut fmt::Formatter<'_>,
    location: impl fmt::Display,
    value: f64,
    rule: &str,
) -> fmt::Result {
    write!(f, "{location} = {}: {rule}", PyFloat(value))
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InputLength { expected, got } => wrong_shape(f, "x", expected, got),
            Self::NonFiniteInput { input, value } => {
                entry(f, input, value, "inputs must be finite")
            }
            Self::InvalidDt { dt } => entry(f, "dt", dt, "must be finite and > 0"),
            Self::DtTooLarge { dt, index, dt_max } => write!(
                f,
                "dt = {}: too large for the leakage r_{index}, must be <= 1/(2 r_{index}) = {} \
                 (a larger step drives theta_hat_{index} negative)",
                PyFloat(dt),
                PyFloat(dt_max)
            ),
            Self::BarrierViolation { index, z, kb } => write!(
                f,
                "barrier violated at stage {index}: |z_{index}| = {} >= kb_{index} = {}",
                PyFloat(z.abs()),
                PyFloat(kb)
            ),
            Self::NonFinite {
                quantity,
                index,
                cause: cause @ Cause::ImplicitSolve { .. },
            } => write!(
                f,
                "numerical failure at stage {index}: no implicit {quantity}_{index} ({cause})"
            ),
            Self::NonFinite {
                quantity,
                index,
                cause,
            } => write!(
                f,
                "numerical overflow at stage {index}: {quantity}_{index} is not finite ({cause})"
            ),
        }
    }
}

impl core::error::Error for StepError {}

/// Why the fixed-time bound (see `docs/law.md` §7) does not exist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoundError {
    /// An analysis constant is out of its range (`theta` in (0,1), `varsigma > 0`, `Vbar > 0`,
    /// `Nbar_j >= 0`, all finite).
    InvalidConstant {
        /// Its name (`"theta"`, `"varsigma"`, `"vbar"`, `"nbar"`).
        name: &'static str,
        /// 0-based position for `nbar` (`nbar[j - 2]` is `Nbar_j`), `None` for the scalars.
        index: Option<usize>,
        /// Its value.
        value: f64,
    },
    /// `r_i = 0` (no leakage): `lambda_1 = lambda_2 = 0`, no fixed-time bound.
    NoLeakage {
        /// 1-based stage index.
        index: usize,
    },
    /// `mu_j = 1/tau_j - 1/2 - Nbar_j^2/(2 varsigma) <= 0`: filter `j` is too slow for the bound.
    FilterTooSlow {
        /// 1-based filter index `j` (2..n).
        index: usize,
        /// The value of `mu_j`.
        mu: f64,
    },
}

impl fmt::Display for BoundError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidConstant { name, index, value } => {
                f.write_str(name)?;
                if let Some(i) = index {
                    write!(f, "[{i}]")?;
                }
                let rule = match name {
                    "theta" => "must lie in (0.0, 1.0)",
                    "nbar" => "must be finite and >= 0",
                    _ => "must be finite and > 0",
                };
                write!(f, " = {}: {rule} for the fixed-time bound", PyFloat(value))
            }
            Self::NoLeakage { index } => {
                write!(
                    f,
                    "r_{index} = 0: no leakage, the fixed-time bound does not exist"
                )
            }
            Self::FilterTooSlow { index, mu } => write!(
                f,
                "mu_{index} = {} <= 0: tau_{index} too large for the given nbar and varsigma",
                PyFloat(mu)
            ),
        }
    }
}

impl core::error::Error for BoundError {}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    #[test]
    fn config_error_display_names_field_index_value() {
        let e = ConfigError::new(Field::RbfWidth, Some(2), 0.0, Problem::NotPositive);
        assert_eq!(e.to_string(), "rbf[2].width = 0.0: must be > 0");
        let e = ConfigError::new(
            Field::Alpha,
            None,
            1.5,
            Problem::OutsideOpen { lo: 0.0, hi: 1.0 },
        );
        assert_eq!(e.to_string(), "alpha = 1.5: must lie in (0.0, 1.0)");
        let e = ConfigError::new(
            Field::Tau,
            None,
            3.0,
            Problem::WrongLength {
                expected: 1,
                got: 3,
            },
        );
        assert_eq!(e.to_string(), "tau: expected 1 entries, got 3");
        let e =
            ConfigError::new(Field::RbfCenters, Some(0), f64::NAN, Problem::NotFinite).element(4);
        assert_eq!(e.to_string(), "rbf[0].centers[4] = nan: must be finite");
    }

    #[test]
    fn step_error_display() {
        let e = StepError::BarrierViolation {
            index: 2,
            z: -1.5,
            kb: 1.0,
        };
        assert_eq!(
            e.to_string(),
            "barrier violated at stage 2: |z_2| = 1.5 >= kb_2 = 1.0"
        );
        let e = StepError::NonFiniteInput {
            input: Input::X(1),
            value: f64::INFINITY,
        };
        assert_eq!(e.to_string(), "x[1] = inf: inputs must be finite");
    }
}

/// Why a plain state vector could not be imported (see
/// [`Controller::import_state`](crate::Controller::import_state)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateError {
    /// The vector has the wrong length (`2 n`: flag, `n` estimates, `n - 1` filter states).
    Length {
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// Entry `index` is not finite.
    NonFinite {
        /// 0-based position in the vector.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The first entry (the "initialised" flag) is neither 0 nor 1.
    Flag {
        /// The value.
        value: f64,
    },
}

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Length { expected, got } => wrong_shape(f, "state", expected, got),
            Self::NonFinite { index, value } => {
                entry(f, format_args!("state[{index}]"), value, "must be finite")
            }
            Self::Flag { value } => {
                entry(f, "state[0]", value, "the initialised flag must be 0 or 1")
            }
        }
    }
}

impl core::error::Error for StateError {}
