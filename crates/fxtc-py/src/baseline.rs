//! Baseline configurations of a bank: the dict of the Python baselines' `to_config()`
//! (`{"kind": "dsc" | "blf" | "integral", "k": [...], "tau": [...], ...}`), read once, and
//! its runs with per-run gains (`fxtc_core::baseline`).

use fxtc_core::baseline::{Baseline, Gains, Kind};
use fxtc_core::{ConfigError, MAX_ORDER};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::bank::{Group, Runs};
use crate::errors::config_error;
use crate::overrides::{override_error, read_fields, Field, Override};

/// The keys of a baseline configuration.
const KEYS: [&str; 9] = [
    "kind",
    "mode",
    "order",
    "k",
    "tau",
    "kb",
    "c",
    "ki",
    "feedforward",
];

/// The gain lists of a baseline configuration, in the order of [`KEYS`] from `"k"`.
const LISTS: [&str; 5] = ["k", "tau", "kb", "c", "ki"];

/// A baseline configuration as read from its dict.
struct Spec {
    kind: Kind,
    /// `k, tau, kb, c, ki` (`None` where absent).
    lists: [Option<Vec<f64>>; 5],
    feedforward: bool,
}

/// The baseline kind of `cfg`, if it is a baseline configuration (a dict whose `"kind"` is
/// `"dsc"`, `"blf"` or `"integral"`).
pub(crate) fn kind_of(cfg: &Bound<'_, PyAny>) -> PyResult<Option<Kind>> {
    let Ok(dict) = cfg.cast::<PyDict>() else {
        return Ok(None);
    };
    let Some(kind) = dict.get_item("kind")? else {
        return Ok(None);
    };
    let Ok(name) = kind.cast::<PyString>() else {
        return Ok(None);
    };
    Ok(Kind::from_name(&name.to_cow()?))
}

fn bad(py: Python<'_>, field: &str, message: &str) -> PyErr {
    config_error(py, &format!("{field}: {message}"), Some(field), None, None)
}

/// A list of at most `MAX_ORDER` numbers (its length is checked before it is read).
fn numbers(py: Python<'_>, field: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let len = obj
        .len()
        .map_err(|_| bad(py, field, "must be a list of numbers"))?;
    if len > MAX_ORDER {
        return Err(bad(
            py,
            field,
            &format!("{len} values: at most {MAX_ORDER} (the largest order)"),
        ));
    }
    obj.extract::<Vec<f64>>()
        .map_err(|_| bad(py, field, "must be a list of numbers"))
}

fn read(py: Python<'_>, dict: &Bound<'_, PyDict>, kind: Kind) -> PyResult<Spec> {
    for key in dict.keys() {
        let name: String = key.extract()?;
        if !KEYS.contains(&name.as_str()) {
            return Err(bad(
                py,
                &name,
                &format!("unknown key of a {} baseline", kind.name()),
            ));
        }
    }
    let mut lists: [Option<Vec<f64>>; 5] = Default::default();
    for (slot, name) in lists.iter_mut().zip(LISTS) {
        if let Some(v) = dict.get_item(name)? {
            if !v.is_none() {
                *slot = Some(numbers(py, name, &v)?);
            }
        }
    }
    let feedforward = match dict.get_item("feedforward")? {
        None => true,
        Some(v) => v
            .extract::<bool>()
            .map_err(|_| bad(py, "feedforward", "must be a bool"))?,
    };
    if let Some(order) = dict.get_item("order")? {
        let n = lists[0].as_ref().map_or(0, Vec::len);
        if order.extract::<usize>().ok() != Some(n) {
            return Err(bad(
                py,
                "order",
                &format!("must equal the number of gains k ({n})"),
            ));
        }
    }
    Ok(Spec {
        kind,
        lists,
        feedforward,
    })
}

/// The gains of run `i`: the spec's lists with the run's overrides.
fn run_lists(spec: &Spec, overrides: &[Override], i: usize) -> [Option<Vec<f64>>; 5] {
    let mut lists = spec.lists.clone();
    for o in overrides {
        if let Some(slot) = LISTS
            .iter()
            .position(|k| *k == o.name)
            .and_then(|p| lists.get_mut(p))
        {
            *slot = Some(o.row(i).to_vec());
        }
    }
    lists
}

fn baseline<const N: usize>(
    spec: &Spec,
    lists: &[Option<Vec<f64>>; 5],
) -> Result<Baseline<N>, ConfigError> {
    let [k, tau, kb, c, ki] = lists;
    let empty: &[f64] = &[];
    let gains = Gains {
        k: k.as_deref().unwrap_or(empty),
        tau: tau.as_deref().unwrap_or(empty),
        kb: kb.as_deref(),
        c: c.as_deref(),
        ki: ki.as_deref(),
        feedforward: spec.feedforward,
    };
    Baseline::new(spec.kind, &gains)
}

fn group<const N: usize>(
    py: Python<'_>,
    spec: &Spec,
    overrides: &[Override],
    m: usize,
) -> PyResult<Group<N, Baseline<N>>> {
    let mut runs = Vec::with_capacity(m);
    for i in 0..m {
        let lists = run_lists(spec, overrides, i);
        let lane = baseline::<N>(spec, &lists).map_err(|e| override_error(py, &e, overrides, i))?;
        runs.push(fxtc_core::bank::Run::new(lane));
    }
    Ok(Group {
        shared: Box::new(()),
        runs,
    })
}

/// The runs of the baseline configuration `cfg` of kind `kind`, each with its overrides.
///
/// # Errors
/// A `ConfigError` naming the key (and the run, for an override).
pub(crate) fn runs(
    py: Python<'_>,
    cfg: &Bound<'_, PyAny>,
    kind: Kind,
    overrides: Option<&Bound<'_, PyDict>>,
    m: usize,
) -> PyResult<Runs> {
    let dict = cfg.cast::<PyDict>()?;
    let spec = read(py, dict, kind)?;
    let n = spec.lists[0].as_ref().map_or(0, Vec::len);
    let widths = [n, n.saturating_sub(1), n, n, n];
    let fields: Vec<Field> = LISTS
        .iter()
        .zip(widths)
        .map(|(name, w)| (*name, w, true))
        .collect();
    let ovr = read_fields(py, &fields, overrides, m)?;
    // The core refuses an order of 0 or above N; an order above MAX_ORDER is refused above.
    Ok(match n {
        1 => group::<1>(py, &spec, &ovr, m)?.into(),
        2 => group::<2>(py, &spec, &ovr, m)?.into(),
        3 => group::<3>(py, &spec, &ovr, m)?.into(),
        4 => group::<4>(py, &spec, &ovr, m)?.into(),
        5 => group::<5>(py, &spec, &ovr, m)?.into(),
        6 => group::<6>(py, &spec, &ovr, m)?.into(),
        7 => group::<7>(py, &spec, &ovr, m)?.into(),
        _ => group::<8>(py, &spec, &ovr, m)?.into(),
    })
}
