//! The paper's two examples with the gains of `docs/law.md` §13.
//!
//! * [`example_a_config`]: the second-order example (74), `n = 2`, 11 nodes per network.
//! * [`electromechanical_config`]: the single-link DC-motor system (77) in controller
//!   coordinates `[x_1, x_2, x_3/Dm]` (see `docs/law.md` §10.2), `n = 3`; the motor voltage is
//!   `V = L Dm u`.
//!
//! Each returns a validated [`Config`], not a controller (the Python
//! `fxtc.presets.example_a_config` returns the same configuration as a dict, and
//! `fxtc.presets.example_a` a controller). Build the controller with
//! [`crate::Controller::new`]:
//!
//! ```
//! use fxtc_core::{presets, Controller, Mode};
//! let ctrl = Controller::new(presets::example_a_config(Mode::Paper)?)?;
//! assert_eq!(ctrl.order(), 2);
//! # Ok::<(), fxtc_core::ConfigError>(())
//! ```
//!
//! [`example_a`] and [`electromechanical`] are the same functions under their older names.
//!
//! **Precision.** These functions return `f64` configurations. The same presets in any
//! [`Real`] type are [`example_a_config_in`] and [`electromechanical_config_in`] (the `f64`
//! ones call them); the module [`single`] has the `f32` ones under the `f64` names:
//!
//! ```
//! use fxtc_core::{presets, Controller, Mode};
//! let mut ctrl: presets::ExampleA<f32> =
//!     Controller::new(presets::single::example_a_config(Mode::Compensated)?)?;
//! let out = ctrl.step(&[0.2_f32, -0.3], 0.0, 0.5, 0.0, 1e-3)?;
//! assert!((out.u - (-16.341_234)).abs() < 1e-3);
//! assert_eq!(
//!     presets::example_a_config_in::<f32>(Mode::Compensated)?,
//!     presets::single::example_a_config(Mode::Compensated)?
//! );
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::config::{input_dim, Config, Gains, Mode};
use crate::error::ConfigError;
use crate::rbf::Rbf;
use crate::real::Real;

/// The controller type of Example A: `n = 2`, 11 nodes, input dimension up to 4 (`f64`
/// unless `T` is given).
pub type ExampleA<T = f64> = crate::Controller<2, 11, 4, T>;
/// The controller type of the electromechanical example: `n = 3`, 11 nodes, dimension up to 5
/// (`f64` unless `T` is given).
pub type Electromechanical<T = f64> = crate::Controller<3, 11, 5, T>;

/// Physical constants of the Dawson-Carroll-Schneider link (see `docs/law.md` §10.2), SI units.
pub mod motor {
    /// Rotor inertia `J`, in kg m^2.
    pub const J: f64 = 1.625e-3;
    /// Link mass `m`, in kg.
    pub const M: f64 = 0.506;
    /// Load mass `M0`, in kg.
    pub const M0: f64 = 0.434;
    /// Link length `L0`, in m.
    pub const L0: f64 = 0.305;
    /// Load radius `R0`, in m.
    pub const R0: f64 = 0.023;
    /// Viscous friction `B0`, in N m s/rad.
    pub const B0: f64 = 16.25e-3;
    /// Armature inductance `L`, in H.
    pub const L: f64 = 25.0e-3;
    /// Armature resistance `R`, in Ohm.
    pub const R: f64 = 5.0;
    /// Torque constant `Kt`, in N m/A.
    pub const KT: f64 = 0.90;
    /// Back-emf constant `KB`, in N m/A.
    pub const KB: f64 = 0.90;
    /// Gravity `G`, in m/s^2.
    pub const G: f64 = 9.8;
    /// `Dm = J/Kt + m L0^2/(3 Kt) + M0 L0^2/Kt + 2 M0 R0^2/(5 Kt)` (about 0.0642).
    pub const DM: f64 =
        J / KT + M * L0 * L0 / (3.0 * KT) + M0 * L0 * L0 / KT + 2.0 * M0 * R0 * R0 / (5.0 * KT);
    /// `Bm = B0 / Kt`.
    pub const BM: f64 = B0 / KT;
    /// `Nm = m L0 G/(2 Kt) + M0 L0 G/Kt`.
    pub const NM: f64 = M * L0 * G / (2.0 * KT) + M0 * L0 * G / KT;
    /// Current bound of the third state, in A.
    pub const I_MAX: f64 = 20.0;
}

/// `alpha`, `beta` and `b` of both examples (`docs/law.md` §13).
const EXPONENTS: (f64, f64, f64) = (0.6, 2.0, 1.0);

/// The network of stage `k` (0-based): 11 nodes on the diagonal of `[-half, half]` in its
/// input space, of width `width`.
fn grid<const D: usize, T: Real>(
    k: usize,
    half: f64,
    width: f64,
) -> Result<Rbf<11, D, T>, ConfigError> {
    let (half, width) = (T::from_f64(half), T::from_f64(width));
    Rbf::diagonal(input_dim(k), -half, half, 11, width).map_err(|e| e.at(k))
}

/// The gains of `docs/law.md` §13 in the number type `T` (rounded to nearest).
fn gains_in<T: Real, const K: usize>(lists: [&[f64]; 9]) -> [[T; K]; 9] {
    lists.map(|list| core::array::from_fn(|j| list.get(j).map_or(T::ZERO, |&v| T::from_f64(v))))
}

/// A configuration of one of the examples: [`EXPONENTS`], the gains, a network per stage.
/// `lists` in the order of [`crate::config::LIST_FIELDS`]; `tau` has `N - 1` numbers.
fn example<const N: usize, const D: usize, T: Real>(
    mode: Mode,
    lists: [&[f64]; 9],
    rbf: &[Rbf<11, D, T>],
) -> Result<Config<N, 11, D, T>, ConfigError> {
    let (alpha, beta, b) = EXPONENTS;
    let values: [[T; N]; 9] = gains_in(lists);
    let mut slices: [&[T]; 9] = [&[]; 9];
    for ((slot, list), given) in slices.iter_mut().zip(&values).zip(lists) {
        *slot = list.get(..given.len()).unwrap_or(list);
    }
    let gains = Gains::from_lists(slices);
    let (alpha, beta, b) = (T::from_f64(alpha), T::from_f64(beta), T::from_f64(b));
    Config::from_slices(rbf.len(), mode, alpha, beta, b, &gains, rbf)
}

/// The configuration of Example A (74) with the gains of `docs/law.md` §13.
///
/// # Errors
/// Never for these constants; the `Result` is kept so the construction path is the checked one.
pub fn example_a_config(mode: Mode) -> Result<Config<2, 11, 4>, ConfigError> {
    example_a_config_in(mode)
}

/// [`example_a_config`] in the number type `T` (every constant rounded to the nearest `T`).
///
/// # Errors
/// Never for these constants.
pub fn example_a_config_in<T: Real>(mode: Mode) -> Result<Config<2, 11, 4, T>, ConfigError> {
    let gains = Gains {
        kb: &[0.6, 1.0],
        c1: &[2.0, 40.0],
        c2: &[3.0, 5.0],
        c3: &[0.03, 0.2],
        a: &[1.0, 1.0],
        gamma: &[150.0, 20.0],
        r: &[0.01, 0.01],
        tau: &[0.01],
        theta0: &[0.0, 0.0],
    };
    example(
        mode,
        gains.lists(),
        &[grid(0, 5.0, 2.0)?, grid(1, 5.0, 2.0)?],
    )
}

/// The configuration of the electromechanical example (77) in controller coordinates, gains
/// of `docs/law.md` §13.
///
/// # Errors
/// Never for these constants.
pub fn electromechanical_config(mode: Mode) -> Result<Config<3, 11, 5>, ConfigError> {
    electromechanical_config_in(mode)
}

/// [`electromechanical_config`] in the number type `T` (every constant rounded to the nearest
/// `T`).
///
/// # Errors
/// Never for these constants.
pub fn electromechanical_config_in<T: Real>(
    mode: Mode,
) -> Result<Config<3, 11, 5, T>, ConfigError> {
    let gains = Gains {
        kb: &[1.2, 5.0, motor::I_MAX / motor::DM],
        c1: &[10.0, 45.0, 100.0],
        c2: &[1.0, 1.0, 5.0],
        c3: &[0.5, 0.3, 100.0],
        a: &[0.3, 0.5, 0.1],
        gamma: &[100.0, 30.0, 1.0],
        r: &[0.01, 0.01, 0.01],
        tau: &[0.01, 0.002],
        theta0: &[0.0, 0.0, 0.0],
    };
    let rbf = [grid(0, 5.0, 2.0)?, grid(1, 5.0, 2.0)?, grid(2, 50.0, 50.0)?];
    example(mode, gains.lists(), &rbf)
}

/// The configuration of Example A: the same as [`example_a_config`] (it returns a [`Config`],
/// not a controller), under its older name.
///
/// # Errors
/// Never for these constants.
#[inline]
pub fn example_a(mode: Mode) -> Result<Config<2, 11, 4>, ConfigError> {
    example_a_config(mode)
}

/// The configuration of the electromechanical example: the same as
/// [`electromechanical_config`] (it returns a [`Config`], not a controller), under its older
/// name.
///
/// # Errors
/// Never for these constants.
#[inline]
pub fn electromechanical(mode: Mode) -> Result<Config<3, 11, 5>, ConfigError> {
    electromechanical_config(mode)
}

/// The presets in single precision (`f32`), under the names of the `f64` ones.
pub mod single {
    use super::{electromechanical_config_in, example_a_config_in};
    use crate::config::{Config, Mode};
    use crate::error::ConfigError;

    /// [`super::example_a_config`] in `f32`.
    ///
    /// # Errors
    /// Never for these constants.
    pub fn example_a_config(mode: Mode) -> Result<Config<2, 11, 4, f32>, ConfigError> {
        example_a_config_in(mode)
    }

    /// [`super::electromechanical_config`] in `f32`.
    ///
    /// # Errors
    /// Never for these constants.
    pub fn electromechanical_config(mode: Mode) -> Result<Config<3, 11, 5, f32>, ConfigError> {
        electromechanical_config_in(mode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_constants() {
        assert!((motor::DM - 0.0642).abs() < 5e-5, "{}", motor::DM);
        assert!((motor::BM - 0.01806).abs() < 5e-6);
        assert!((motor::NM - 2.2816).abs() < 5e-5);
    }

    #[test]
    fn presets_validate() {
        assert!(example_a_config(Mode::Paper).is_ok());
        assert!(electromechanical_config(Mode::Compensated).is_ok());
        assert_eq!(
            example_a(Mode::Compensated),
            example_a_config(Mode::Compensated)
        );
        assert_eq!(
            electromechanical(Mode::Paper),
            electromechanical_config(Mode::Paper)
        );
    }
}
