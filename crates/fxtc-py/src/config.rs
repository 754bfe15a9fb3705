//! The configuration dict of `docs/law.md` §15.1: parsing (Python -> [`Parsed`]) and writing back
//! (`fxtc_core::Config` -> `dict`).
//!
//! The binding checks the *structure* (a mapping, known keys only, every required key present,
//! numbers where numbers belong, rows of `d_i` numbers in each centre matrix) and leaves every
//! *value* rule (finite, positive, lengths, capacities, derived constants) to the core's
//! validation, so the messages of value errors are the core's.
//!
//! A network is given either with explicit centres, `{"centers": rows, "width": w}`, or in
//! the compact form `{"nodes": l, "low": lo, "high": hi, "width": w}`: a diagonal grid of `l`
//! centres from `lo` to `hi` in every input dimension of the stage, built by the core's
//! `Rbf::diagonal`. `rbf` is a list of `n` networks, or one compact network for every stage.
//! Writing back ([`to_dict`]) always gives the explicit centres.

use fxtc_core::config::{list_len, Config, LIST_FIELDS, SCALAR_FIELDS};
use fxtc_core::{
    input_dim, ConfigError, Discretisation, Field, FilterInit, Mode, Problem, MAX_NODES, MAX_ORDER,
};
use numpy::{PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PySequence, PyString};

use crate::convert::{is_fatal, is_masked, is_text, real, type_name};
use crate::errors::{config_error, from_config_error, type_error};

/// The keys of the schema, in canonical order.
pub(crate) const KEYS: [&str; 17] = [
    "order",
    "mode",
    "filter_init",
    "discretisation",
    "alpha",
    "beta",
    "b",
    "kb",
    "c1",
    "c2",
    "c3",
    "a",
    "gamma",
    "r",
    "tau",
    "theta0",
    "rbf",
];

/// The centres of one RBF network as read from the dict.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Centers {
    /// `l_i * d_i` numbers, row by row (`{"centers": [[...], ...], "width": ...}`).
    Rows(Vec<f64>),
    /// The compact form `{"nodes": l, "low": lo, "high": hi, "width": ...}`: `l` centres
    /// `c_j [1, ..., 1]` with `c_j` evenly spaced in `[lo, hi]`, built by the core's
    /// `Rbf::diagonal`.
    Diagonal {
        /// Number of nodes (at most `MAX_NODES`, checked by the parser).
        nodes: usize,
        /// First centre coordinate.
        low: f64,
        /// Last centre coordinate.
        high: f64,
    },
}

/// One RBF network as read from the dict.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ParsedRbf {
    /// Input dimension `d_i` (every row has this many numbers).
    pub dim: usize,
    /// The centres, explicit or as a diagonal grid.
    pub centers: Centers,
    /// Width `eta_i`.
    pub width: f64,
}

/// The keys of a network in the explicit form.
const ROWS_KEYS: [&str; 2] = ["centers", "width"];
/// The keys of a network in the compact form.
const GRID_KEYS: [&str; 4] = ["nodes", "low", "high", "width"];
/// What a network must be, for messages.
const NETWORK: &str = "an object {centers, width} or {nodes, low, high, width}";

/// A configuration dict whose structure has been checked; values are checked by the core.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Parsed {
    /// System order `n` (`1..=MAX_ORDER`).
    pub order: usize,
    /// Law variant.
    pub mode: Mode,
    /// How the filters start.
    pub filter_init: FilterInit,
    /// How the law is sampled.
    pub discretisation: Discretisation,
    /// `alpha, beta, b`, in the order of [`SCALAR_FIELDS`].
    pub scalars: [f64; 3],
    /// `kb, c1, c2, c3, a, gamma, r, tau, theta0`, in the order of [`LIST_FIELDS`].
    pub lists: [Vec<f64>; 9],
    /// The networks.
    pub rbf: Vec<ParsedRbf>,
}

/// A short description of an object for messages: its `repr` up to 60 characters, or the
/// bit length of a large `int` (whose `repr` may have thousands of digits).
fn repr(obj: &Bound<'_, PyAny>) -> String {
    let py = obj.py();
    if obj.is_instance_of::<PyInt>() {
        let bits = obj
            .call_method0(pyo3::intern!(py, "bit_length"))
            .and_then(|b| b.extract::<u64>())
            .unwrap_or(0);
        if bits > 64 {
            return format!("<int of {bits} bits>");
        }
    }
    let text = obj
        .repr()
        .map_or_else(|_| type_name(obj), |r| r.to_string());
    if text.chars().count() > 60 {
        let head: String = text.chars().take(57).collect();
        format!("{head}...")
    } else {
        text
    }
}

/// A `ConfigError` for a value of the wrong type.
fn wrong_type(
    py: Python<'_>,
    location: &str,
    field: &str,
    index: Option<usize>,
    value: &Bound<'_, PyAny>,
    expected: &str,
) -> PyErr {
    config_error(
        py,
        &format!("{location} = {}: must be {expected}", repr(value)),
        Some(field),
        index,
        Some(value),
    )
}

/// A real number at `location` (the rules of [`crate::convert`]), or a `ConfigError`. An
/// exception raised by the conversion propagates if it is fatal, else it becomes the
/// `__cause__` of the `ConfigError`.
fn number(
    obj: &Bound<'_, PyAny>,
    location: &str,
    field: &str,
    index: Option<usize>,
) -> PyResult<f64> {
    let py = obj.py();
    match real(obj) {
        Ok(Some(v)) => Ok(v),
        Ok(None) => Err(wrong_type(py, location, field, index, obj, "a real number")),
        Err(e) if is_fatal(py, &e) => Err(e),
        Err(e) => {
            let err = wrong_type(py, location, field, index, obj, "a real number");
            err.set_cause(py, Some(e));
            Err(err)
        }
    }
}

/// The length of a list-like value (a sequence other than text or a mapping, or an array
/// with a dimension), measured without reading it, or `None`. Masked arrays are not
/// list-like.
fn length(obj: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    if is_text(obj) || obj.cast::<PyMapping>().is_ok() {
        return Ok(None);
    }
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() == 0 || is_masked(obj)? {
            return Ok(None);
        }
        return Ok(arr.shape().first().copied());
    }
    match obj.cast::<PySequence>() {
        Ok(seq) => Ok(Some(seq.len()?)),
        Err(_) => Ok(None),
    }
}

/// The first `len` items of a list-like value whose [`length`] is `len`.
fn take<'py>(obj: &Bound<'py, PyAny>, len: usize) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let mut out = Vec::with_capacity(len);
    for i in 0..len {
        out.push(obj.get_item(i)?);
    }
    Ok(out)
}

/// A list of `expected` numbers in field `field`; its length is checked before any entry is
/// read.
fn number_list(obj: &Bound<'_, PyAny>, field: Field, expected: usize) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let name = field.name();
    let Some(len) = length(obj)? else {
        return Err(wrong_type(py, name, name, None, obj, "a list of numbers"));
    };
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            return Err(wrong_type(py, name, name, None, obj, "a list of numbers"));
        }
    }
    if len != expected {
        return Err(from_config_error(
            py,
            &ConfigError::wrong_length(field, expected, len),
        ));
    }
    take(obj, len)?
        .iter()
        .enumerate()
        .map(|(i, v)| number(v, &format!("{name}[{i}]"), name, Some(i)))
        .collect()
}

/// Network `i` of the `rbf` list, in the explicit or the compact form.
fn network(obj: &Bound<'_, PyAny>, i: usize) -> PyResult<ParsedRbf> {
    let py = obj.py();
    let Ok(map) = obj.cast::<PyMapping>() else {
        return Err(wrong_type(
            py,
            &format!("rbf[{i}]"),
            "rbf",
            Some(i),
            obj,
            NETWORK,
        ));
    };
    let mut keys: Vec<String> = Vec::new();
    for key in map.keys()?.iter() {
        keys.push(key.str().map_or_else(|_| repr(&key), |s| s.to_string()));
    }
    keys.sort();
    let compact = keys
        .iter()
        .any(|k| k == "nodes" || k == "low" || k == "high");
    if compact && keys.iter().any(|k| k == "centers") {
        return Err(config_error(
            py,
            &format!(
                "rbf[{i}]: 'centers' and 'nodes'/'low'/'high' exclude each other (give {NETWORK})"
            ),
            Some(&format!("rbf[{i}].centers")),
            Some(i),
            None,
        ));
    }
    let allowed: &[&str] = if compact { &GRID_KEYS } else { &ROWS_KEYS };
    if let Some(unknown) = keys.iter().find(|k| !allowed.contains(&k.as_str())) {
        return Err(config_error(
            py,
            &format!("rbf[{i}]: unknown key '{unknown}' (expected {NETWORK})"),
            Some(&format!("rbf[{i}].{unknown}")),
            Some(i),
            None,
        ));
    }
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        if map.contains(key)? {
            map.get_item(key)
        } else {
            Err(config_error(
                py,
                &format!("rbf[{i}].{key}: missing"),
                Some(&format!("rbf[{i}].{key}")),
                Some(i),
                None,
            ))
        }
    };
    let dim = input_dim(i);
    let member = |key: &str, obj: &Bound<'_, PyAny>| -> PyResult<f64> {
        let location = format!("rbf[{i}].{key}");
        number(obj, &location, &location, Some(i))
    };
    if compact {
        let (nodes_obj, low_obj, high_obj, width_obj) =
            (get("nodes")?, get("low")?, get("high")?, get("width")?);
        let nodes = node_count(&nodes_obj, i)?;
        let low = member("low", &low_obj)?;
        let high = member("high", &high_obj)?;
        let width = member("width", &width_obj)?;
        return Ok(ParsedRbf {
            dim,
            centers: Centers::Diagonal { nodes, low, high },
            width,
        });
    }
    let centers = get("centers")?;
    let width_obj = get("width")?;
    let field_c = format!("rbf[{i}].centers");
    let not_rows = |value: &Bound<'_, PyAny>| {
        wrong_type(
            py,
            &field_c,
            &field_c,
            Some(i),
            value,
            &format!("a list of rows of {dim} numbers"),
        )
    };
    let Some(count) = length(&centers)? else {
        return Err(not_rows(&centers));
    };
    if let Ok(arr) = centers.cast::<PyUntypedArray>() {
        if arr.ndim() != 2 {
            return Err(not_rows(&centers));
        }
    }
    if count > MAX_NODES {
        let err = ConfigError::count(
            Field::RbfCenters,
            Some(i),
            count,
            Problem::ExceedsCapacity {
                capacity: MAX_NODES,
            },
        );
        return Err(from_config_error(py, &err));
    }
    let rows = take(&centers, count)?;
    let mut flat = Vec::with_capacity(count * dim);
    for (j, row) in rows.iter().enumerate() {
        let Some(got) = length(row)? else {
            return Err(wrong_type(
                py,
                &format!("{field_c} row {j}"),
                &field_c,
                Some(i),
                row,
                &format!("a list of {dim} numbers"),
            ));
        };
        if got != dim {
            let value = got.into_pyobject(py)?.into_any();
            return Err(config_error(
                py,
                &format!("{field_c} row {j}: expected {dim} entries, got {got}"),
                Some(&field_c),
                Some(i),
                Some(&value),
            ));
        }
        for (k, v) in take(row, got)?.iter().enumerate() {
            flat.push(number(
                v,
                &format!("{field_c}[{}]", j * dim + k),
                &field_c,
                Some(i),
            )?);
        }
    }
    let width = member("width", &width_obj)?;
    Ok(ParsedRbf {
        dim,
        centers: Centers::Rows(flat),
        width,
    })
}

/// `rbf[i].nodes` of the compact form: an `int` (not `bool`) in `1..=MAX_NODES`. A larger
/// value is refused from the integer itself, whatever its size, before anything is built.
fn node_count(obj: &Bound<'_, PyAny>, i: usize) -> PyResult<usize> {
    let py = obj.py();
    let location = format!("rbf[{i}].nodes");
    let not_int = || wrong_type(py, &location, &location, Some(i), obj, "an integer");
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyFloat>() || is_text(obj) {
        return Err(not_int());
    }
    let count = ConfigError::count;
    match obj.extract::<i64>() {
        Ok(n) if n <= 0 => Err(config_error(
            py,
            &format!("{location} = {n}: must be > 0"),
            Some(&location),
            Some(i),
            Some(obj),
        )),
        Ok(n) => match usize::try_from(n) {
            Ok(n) if n <= MAX_NODES => Ok(n),
            Ok(n) => Err(from_config_error(
                py,
                &count(
                    Field::RbfNodes,
                    Some(i),
                    n,
                    Problem::ExceedsCapacity {
                        capacity: MAX_NODES,
                    },
                ),
            )),
            Err(_) => Err(too_many_nodes(py, &location, i, obj)),
        },
        Err(e) if e.is_instance_of::<PyOverflowError>(py) => {
            if obj.lt(0).unwrap_or(false) {
                Err(config_error(
                    py,
                    &format!("{location} = {}: must be > 0", repr(obj)),
                    Some(&location),
                    Some(i),
                    Some(obj),
                ))
            } else {
                Err(too_many_nodes(py, &location, i, obj))
            }
        }
        Err(e) if is_fatal(py, &e) => Err(e),
        Err(e) if e.is_instance_of::<PyTypeError>(py) => Err(not_int()),
        Err(e) => {
            let err = not_int();
            err.set_cause(py, Some(e));
            Err(err)
        }
    }
}

/// The capacity error for a node count too large for a machine integer.
fn too_many_nodes(py: Python<'_>, location: &str, i: usize, obj: &Bound<'_, PyAny>) -> PyErr {
    config_error(
        py,
        &format!(
            "{location} = {}: exceeds this controller type's capacity {MAX_NODES}",
            repr(obj)
        ),
        Some(location),
        Some(i),
        Some(obj),
    )
}

/// The order: an `int` (not `bool`) in `1..=MAX_ORDER`.
fn order(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let py = obj.py();
    let not_int = || wrong_type(py, "order", "order", None, obj, "an integer");
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyFloat>() {
        return Err(not_int());
    }
    let value: i128 = match obj.extract::<i64>() {
        Ok(v) => i128::from(v),
        Err(e) if e.is_instance_of::<PyOverflowError>(py) => {
            let negative = obj.lt(0).unwrap_or(false);
            if negative {
                i128::from(i64::MIN)
            } else {
                i128::from(i64::MAX)
            }
        }
        Err(e) if is_fatal(py, &e) => return Err(e),
        Err(e) if e.is_instance_of::<PyTypeError>(py) => return Err(not_int()),
        Err(e) => {
            let err = not_int();
            err.set_cause(py, Some(e));
            return Err(err);
        }
    };
    match usize::try_from(value) {
        Ok(n) if (1..=MAX_ORDER).contains(&n) => Ok(n),
        Ok(0) => Err(from_config_error(
            py,
            &ConfigError::count(Field::Order, None, 0, Problem::NotPositive),
        )),
        // A negative order: the core's rule and wording, with the integer the user wrote.
        Err(_) => Err(config_error(
            py,
            &format!("order = {}: must be > 0", repr(obj)),
            Some("order"),
            None,
            Some(obj),
        )),
        Ok(n) => Err(from_config_error(
            py,
            &ConfigError::count(
                Field::Order,
                None,
                n,
                Problem::ExceedsCapacity {
                    capacity: MAX_ORDER,
                },
            ),
        )),
    }
}

/// The optional schema name at `key` (`mode`, `filter_init`, `discretisation`), read by the core's `from_name`
/// (whose message, after the key, is the error's), or `default` when the key is absent.
fn named<T>(
    map: &Bound<'_, PyMapping>,
    key: &str,
    from_name: fn(&str) -> Result<T, ConfigError>,
    default: T,
) -> PyResult<T> {
    let py = map.py();
    if !map.contains(key)? {
        return Ok(default);
    }
    let obj = map.get_item(key)?;
    let name = obj.cast::<PyString>().ok().map(|s| s.to_string());
    match name.as_deref().map(from_name) {
        Some(Ok(value)) => Ok(value),
        Some(Err(err)) => {
            let text = err.to_string();
            let problem = text.strip_prefix(key).unwrap_or(&text);
            Err(config_error(
                py,
                &format!("{key} = {}{problem}", repr(&obj)),
                Some(key),
                None,
                Some(&obj),
            ))
        }
        None => Err(wrong_type(py, key, key, None, &obj, "a string")),
    }
}

/// Parses and structurally checks a configuration mapping (see `docs/law.md` §15.1).
///
/// # Errors
/// `TypeError` if `cfg` is not a mapping; `ConfigError` for an unknown or missing key, a value
/// of the wrong type, an order outside `1..=MAX_ORDER`, an unknown mode, a wrong number of
/// networks or a centre row of the wrong length.
pub(crate) fn parse(cfg: &Bound<'_, PyAny>) -> PyResult<Parsed> {
    let py = cfg.py();
    let Ok(map) = cfg.cast::<PyMapping>() else {
        return Err(type_error(format!(
            "cfg: expected a dict in the configuration schema, got {}",
            type_name(cfg)
        )));
    };
    let mut unknown: Vec<(String, Bound<'_, PyAny>)> = Vec::new();
    for key in map.keys()?.iter() {
        let name = key.cast::<PyString>().ok().map(|s| s.to_string());
        match name {
            Some(n) if KEYS.contains(&n.as_str()) => {}
            Some(n) => unknown.push((n, key)),
            None => unknown.push((repr(&key), key)),
        }
    }
    unknown.sort_by(|a, b| a.0.cmp(&b.0));
    if let Some((name, key)) = unknown.first() {
        return Err(config_error(
            py,
            &format!(
                "{name}: unknown configuration key (expected one of {})",
                KEYS.join(", ")
            ),
            Some(name),
            None,
            Some(key),
        ));
    }
    for key in KEYS {
        let optional = matches!(key, "mode" | "filter_init" | "discretisation");
        if !optional && !map.contains(key)? {
            return Err(config_error(
                py,
                &format!("{key}: missing"),
                Some(key),
                None,
                None,
            ));
        }
    }

    let order = order(&map.get_item("order")?)?;

    let mode = named(map, "mode", Mode::from_name, Mode::default())?;
    let filter_init = named(
        map,
        "filter_init",
        FilterInit::from_name,
        FilterInit::default(),
    )?;
    let discretisation = named(
        map,
        "discretisation",
        Discretisation::from_name,
        Discretisation::default(),
    )?;

    let mut scalars = [0.0; 3];
    for (slot, field) in scalars.iter_mut().zip(SCALAR_FIELDS) {
        let key = field.name();
        *slot = number(&map.get_item(key)?, key, key, None)?;
    }

    // `rbf` is a list of `order` networks, or one compact network for every stage.
    let rbf_obj = map.get_item("rbf")?;
    let shared = rbf_obj.cast::<PyMapping>().is_ok();
    let count = if shared {
        let has_centers = rbf_obj
            .cast::<PyMapping>()
            .map_or(Ok(false), |m| m.contains("centers"))?;
        if has_centers {
            return Err(config_error(
                py,
                "rbf: a single object for every stage must be the compact form \
                 {nodes, low, high, width} (give a list of n objects for explicit centres)",
                Some("rbf"),
                None,
                None,
            ));
        }
        order
    } else {
        let Some(count) = length(&rbf_obj)? else {
            return Err(wrong_type(
                py,
                "rbf",
                "rbf",
                None,
                &rbf_obj,
                "a list of n network objects or one {nodes, low, high, width}",
            ));
        };
        if count != order {
            return Err(from_config_error(
                py,
                &ConfigError::wrong_length(Field::Rbf, order, count),
            ));
        }
        count
    };
    let mut lists: [Vec<f64>; 9] = Default::default();
    for (slot, field) in lists.iter_mut().zip(LIST_FIELDS) {
        *slot = number_list(&map.get_item(field.name())?, field, list_len(field, order))?;
    }

    let rbf = if shared {
        // The same grid for every stage, each in the stage's input dimension.
        (0..count)
            .map(|i| network(&rbf_obj, i))
            .collect::<PyResult<Vec<_>>>()?
    } else {
        take(&rbf_obj, count)?
            .iter()
            .enumerate()
            .map(|(i, net)| network(net, i))
            .collect::<PyResult<Vec<_>>>()?
    };

    Ok(Parsed {
        order,
        mode,
        filter_init,
        discretisation,
        scalars,
        lists,
        rbf,
    })
}

/// A list of the first `len` numbers of `values`.
fn float_list<'py>(py: Python<'py>, values: &[f64], len: usize) -> PyResult<Bound<'py, PyList>> {
    PyList::new(py, values.iter().take(len))
}

/// Writes a validated core configuration back as a dict in the schema of `docs/law.md` §15.1 (keys in
/// canonical order, numbers as `float`, lists as `list`).
pub(crate) fn to_dict<'py, const N: usize, const L: usize, const D: usize>(
    py: Python<'py>,
    cfg: &Config<N, L, D>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = cfg.order;
    let d = PyDict::new(py);
    d.set_item("order", n)?;
    d.set_item("mode", cfg.mode.name())?;
    if cfg.filter_init != FilterInit::default() {
        // Written only when it is not the default, so that the dicts of every existing
        // configuration stay as they are.
        d.set_item("filter_init", cfg.filter_init.name())?;
    }
    if cfg.discretisation != Discretisation::default() {
        // Likewise.
        d.set_item("discretisation", cfg.discretisation.name())?;
    }
    d.set_item("alpha", cfg.alpha)?;
    d.set_item("beta", cfg.beta)?;
    d.set_item("b", cfg.b)?;
    let lists: [(&str, &[f64; N], usize); 9] = [
        ("kb", &cfg.kb, n),
        ("c1", &cfg.c1, n),
        ("c2", &cfg.c2, n),
        ("c3", &cfg.c3, n),
        ("a", &cfg.a, n),
        ("gamma", &cfg.gamma, n),
        ("r", &cfg.r, n),
        ("tau", &cfg.tau, n.saturating_sub(1)),
        ("theta0", &cfg.theta0, n),
    ];
    for (key, values, len) in lists {
        d.set_item(key, float_list(py, values, len)?)?;
    }
    let nets = PyList::empty(py);
    for net in cfg.rbf.iter().take(n) {
        let rows = PyList::empty(py);
        for c in net.centers() {
            rows.append(float_list(py, c.as_slice(), net.dim())?)?;
        }
        let item = PyDict::new(py);
        item.set_item("centers", rows)?;
        item.set_item("width", net.width())?;
        nets.append(item)?;
    }
    d.set_item("rbf", nets)?;
    Ok(d)
}
