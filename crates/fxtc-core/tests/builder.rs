//! The configuration builder: named setters, `n - 1` filter constants, first error kept.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use fxtc_core::presets::{self, motor};
use fxtc_core::{Config, ConfigBuilder, Field, FilterInit, Mode, Problem, Rbf, Value};

type Em = Config<3, 11, 5>;

fn electromechanical(mode: Mode) -> ConfigBuilder<3, 11, 5> {
    Config::builder(3)
        .mode(mode)
        .alpha(0.6)
        .beta(2.0)
        .b(1.0)
        .kb(&[1.2, 5.0, motor::I_MAX / motor::DM])
        .c1(&[10.0, 45.0, 100.0])
        .c2(&[1.0, 1.0, 5.0])
        .c3(&[0.5, 0.3, 100.0])
        .a(&[0.3, 0.5, 0.1])
        .gamma(&[100.0, 30.0, 1.0])
        .r(&[0.01, 0.01, 0.01])
        .tau(&[0.01, 0.002])
        .rbf(0, Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap())
        .rbf(1, Rbf::diagonal(4, -5.0, 5.0, 11, 2.0).unwrap())
        .rbf(2, Rbf::diagonal(5, -50.0, 50.0, 11, 50.0).unwrap())
}

#[test]
fn builds_the_presets() {
    for mode in [Mode::Paper, Mode::Compensated] {
        let cfg: Em = electromechanical(mode).build().unwrap();
        assert_eq!(cfg, presets::electromechanical_config(mode).unwrap());
        assert_eq!(cfg.tau(), &[0.01, 0.002]);
        let cfg: Em = electromechanical(mode)
            .filter_init(FilterInit::State)
            .theta0(&[0.1, 0.2, 0.3])
            .build()
            .unwrap();
        assert_eq!(cfg.filter_init, FilterInit::State);
        assert_eq!(cfg.theta0, [0.1, 0.2, 0.3]);
    }
}

#[test]
fn tau_takes_n_minus_1_entries() {
    let e = electromechanical(Mode::Paper)
        .tau(&[0.01, 0.002, 0.5])
        .build()
        .unwrap_err();
    assert_eq!(
        (e.field, e.value, e.problem),
        (
            Field::Tau,
            Value::Count(3),
            Problem::WrongLength {
                expected: 2,
                got: 3
            }
        )
    );
    assert_eq!(e.to_string(), "tau: expected 2 entries, got 3");
    // Order 1 has no filter: tau may be omitted, or given empty.
    let one = || {
        Config::<1, 11, 3>::builder(1)
            .alpha(0.6)
            .beta(2.0)
            .b(1.0)
            .kb(&[1.0])
            .c1(&[1.0])
            .c2(&[1.0])
            .c3(&[1.0])
            .a(&[1.0])
            .gamma(&[1.0])
            .r(&[0.01])
            .rbf_diagonal(-1.0, 1.0, 5, 1.0)
    };
    assert!(one().build().is_ok());
    assert!(one().tau(&[]).build().is_ok());
    assert!(one().tau(&[0.1]).build().is_err());
}

#[test]
fn missing_fields_are_named() {
    let e = Em::builder(3).alpha(0.6).beta(2.0).build().unwrap_err();
    assert_eq!((e.field, e.problem), (Field::B, Problem::Missing));
    assert_eq!(e.to_string(), "b: missing");
    let e = Em::builder(3)
        .alpha(0.6)
        .beta(2.0)
        .b(1.0)
        .kb(&[1.0; 3])
        .build()
        .unwrap_err();
    assert_eq!(e.to_string(), "c1: missing");
    let mut b = electromechanical(Mode::Paper);
    b = b.rbf(1, Rbf::diagonal(4, -5.0, 5.0, 11, 2.0).unwrap());
    assert!(b.build().is_ok());
    let e = Em::builder(3)
        .alpha(0.6)
        .beta(2.0)
        .b(1.0)
        .kb(&[1.0; 3])
        .c1(&[1.0; 3])
        .c2(&[1.0; 3])
        .c3(&[1.0; 3])
        .a(&[1.0; 3])
        .gamma(&[1.0; 3])
        .r(&[0.0; 3])
        .tau(&[0.1; 2])
        .rbf(0, Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap())
        .build()
        .unwrap_err();
    assert_eq!(e.to_string(), "rbf[1]: missing");
}

#[test]
fn the_first_error_is_kept_and_values_are_validated() {
    let e = electromechanical(Mode::Paper)
        .kb(&[1.0])
        .c1(&[1.0])
        .build()
        .unwrap_err();
    assert_eq!(e.field, Field::Kb);
    let e = electromechanical(Mode::Paper)
        .rbf(3, Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap())
        .build()
        .unwrap_err();
    assert_eq!(e.to_string(), "rbf[3]: index out of range for order 3");
    let e = electromechanical(Mode::Paper)
        .gamma(&[1.0, -2.0, 1.0])
        .build()
        .unwrap_err();
    assert_eq!(e.to_string(), "gamma[1] = -2.0: must be > 0");
    let e = electromechanical(Mode::Paper)
        .rbf(1, Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap())
        .build()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "rbf[1].centers: expected input dimension 4, got 3"
    );
    let e = Em::builder(4).build().unwrap_err();
    assert_eq!(
        e.to_string(),
        "order = 4: exceeds this controller type's capacity 3"
    );
    let e = electromechanical(Mode::Paper)
        .rbf_diagonal(-5.0, 5.0, 12, 2.0)
        .build()
        .unwrap_err();
    assert_eq!(e.field, Field::RbfNodes);
    assert_eq!(e.index, Some(0));
    assert_eq!(
        e.to_string(),
        "rbf[0].nodes = 12: exceeds this controller type's capacity 11"
    );
}
