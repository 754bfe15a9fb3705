//! # fxtc-py
//!
//! The Python extension module `fxtc._fxtc`: a thin PyO3 binding of `fxtc-core`. It exposes
//! the classes `Controller` (see `docs/law.md` §15.3) and `StepRecord`, the function
//! `validate_config` (the core's validation of a configuration dict), the presets of the core
//! (`preset_config`, `ELECTROMECHANICAL`), the capacities `MAX_ORDER` and `MAX_NODES`, the
//! names of the stage terms `TERM_NAMES`, the crate version as `__version__`, and `_noop`, an empty function with the argument list of
//! `Controller.step` that benchmarks use as the floor of a Python-to-Rust call.
//!
//! Layout, one role per module:
//! * `controller`: the `Controller` class (construction, `step`, the views of the last output);
//! * `batch`: batch replay (`step_batch`) and the fixed-time bound;
//! * `persist`: the state vector, the pure `update`, pickling;
//! * `record`: the `StepRecord` class;
//! * `dispatch`: one compile-time-sized core controller per order (1 to `MAX_ORDER`);
//! * `config`: the configuration dict of `docs/law.md` §15.1, both ways;
//! * `convert`: the type rules for numbers and vectors, sizes before contents;
//! * `errors`: core errors mapped to the exception classes of `fxtc.errors`.
//!
//! The Python docstrings have one source, the stub `python/fxtc/_fxtc.pyi`: the build script
//! extracts them and every Python-facing item takes its text with `stub_doc!`.
//!
//! The binding never panics (no `unwrap`, `expect`, indexing or slicing that could) and holds
//! no `unsafe` code of its own.

/// The docstring of the stub item `$name` (`"Controller.step"`), extracted by the build script.
macro_rules! stub_doc {
    ($name:literal) => {
        include_str!(concat!(env!("OUT_DIR"), "/doc/", $name, ".txt"))
    };
}

mod bank;
mod baseline;
mod batch;
mod compiled;
mod config;
mod controller;
mod convert;
mod cpu;
mod dispatch;
mod errors;
mod overrides;
mod persist;
mod plant;
mod record;
mod recorder;

use fxtc_core::presets::{self, motor};
use fxtc_core::Mode;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

#[doc = stub_doc!("_noop")]
#[pyfunction]
#[pyo3(name = "_noop")]
fn noop(
    x: &Bound<'_, PyAny>,
    xd: &Bound<'_, PyAny>,
    xd_dot: &Bound<'_, PyAny>,
    xd_ddot: &Bound<'_, PyAny>,
    dt: &Bound<'_, PyAny>,
) -> f64 {
    let _ = (x, xd, xd_dot, xd_ddot, dt);
    0.0
}

#[doc = stub_doc!("_baseline_cpu_only")]
#[pyfunction]
#[pyo3(name = "_baseline_cpu_only")]
fn baseline_cpu_only(on: bool) -> bool {
    cpu::set_baseline_only(on)
}

#[doc = stub_doc!("validate_config")]
#[pyfunction]
fn validate_config<'py>(cfg: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let py = cfg.py();
    let parsed = config::parse(cfg)?;
    let inner = dispatch::Inner::new(&parsed).map_err(|e| errors::from_config_error(py, &e))?;
    dispatch::with_controller!(&inner, c => config::to_dict(py, c.config()))
}

#[doc = stub_doc!("preset_config")]
#[pyfunction]
#[pyo3(signature = (name, mode = "paper"))]
fn preset_config<'py>(py: Python<'py>, name: &str, mode: &str) -> PyResult<Bound<'py, PyDict>> {
    let mode = Mode::from_name(mode).map_err(|e| errors::from_config_error(py, &e))?;
    match name {
        "example_a" => {
            let cfg =
                presets::example_a_config(mode).map_err(|e| errors::from_config_error(py, &e))?;
            config::to_dict(py, &cfg)
        }
        "electromechanical" => {
            let cfg = presets::electromechanical_config(mode)
                .map_err(|e| errors::from_config_error(py, &e))?;
            config::to_dict(py, &cfg)
        }
        other => Err(errors::config_error(
            py,
            &format!(
                "preset {other:?}: unknown preset, expected \"example_a\" or \"electromechanical\""
            ),
            Some("preset"),
            None,
            None,
        )),
    }
}

/// The constants of the electromechanical plant, as a dict of floats.
fn electromechanical_constants(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let items: [(&str, f64); 15] = [
        ("J", motor::J),
        ("m", motor::M),
        ("M0", motor::M0),
        ("L0", motor::L0),
        ("R0", motor::R0),
        ("B0", motor::B0),
        ("L", motor::L),
        ("R", motor::R),
        ("Kt", motor::KT),
        ("KB", motor::KB),
        ("G", motor::G),
        ("Dm", motor::DM),
        ("Bm", motor::BM),
        ("Nm", motor::NM),
        ("I_max", motor::I_MAX),
    ];
    for (key, value) in items {
        d.set_item(key, value)?;
    }
    Ok(d)
}

#[doc = stub_doc!("module")]
#[pymodule(gil_used = false)]
fn _fxtc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<controller::PyController>()?;
    m.add_class::<record::PyStepRecord>()?;
    m.add_class::<bank::PyBank>()?;
    m.add_class::<recorder::PyRecorder>()?;
    m.add_class::<compiled::PyCompiled>()?;
    m.add_function(wrap_pyfunction!(plant::libm_exp, m)?)?;
    m.add_function(wrap_pyfunction!(noop, m)?)?;
    m.add_function(wrap_pyfunction!(baseline_cpu_only, m)?)?;
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    m.add_function(wrap_pyfunction!(preset_config, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ORDER", fxtc_core::MAX_ORDER)?;
    m.add("MAX_NODES", fxtc_core::MAX_NODES)?;
    m.add("TERM_NAMES", PyTuple::new(py, dispatch::TERM_NAMES)?)?;
    m.add("ELECTROMECHANICAL", electromechanical_constants(py)?)?;
    // No first call pays for imports: NumPy's C API, the helpers of the slow paths and the
    // exception classes are loaded here.
    convert::warm_up(py)?;
    errors::warm_up(py)?;
    Ok(())
}
