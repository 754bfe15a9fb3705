//! Per-run overrides of a bank's configuration: reading them from the dict of arrays, the
//! configuration of run `i`, and errors that name the run and the field.

use fxtc_core::config::{LIST_FIELDS, SCALAR_FIELDS};
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::Parsed;
use crate::errors::{config_error, from_config_error, input_error};

/// One override: the field, and its values row by row (`width` per run).
pub(crate) struct Override {
    pub(crate) name: String,
    width: usize,
    values: Vec<f64>,
    /// Whether the field is a list (an index is printed in messages).
    list: bool,
}

fn repr_f64(v: f64) -> String {
    // Python's repr: the shortest form that round-trips.
    let s = format!("{v:?}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

/// Reads `overrides` (a dict of float64 arrays with leading dimension `m`): every scalar and
/// list field of the configuration may be overridden per run.
pub(crate) fn read_overrides(
    py: Python<'_>,
    parsed: &Parsed,
    overrides: Option<&Bound<'_, PyDict>>,
    m: usize,
) -> PyResult<Vec<Override>> {
    let scalars = SCALAR_FIELDS.iter().map(|field| (field.name(), 1, false));
    let lists = LIST_FIELDS
        .iter()
        .zip(&parsed.lists)
        .map(|(field, list)| (field.name(), list.len(), true));
    let fields: Vec<Field> = scalars.chain(lists).collect();
    read_fields(py, &fields, overrides, m)
}

/// An overridable field: its name, its width (values per run) and whether it is a list.
pub(crate) type Field = (&'static str, usize, bool);

/// Reads `overrides` for the fields `fields` (a dict of float64 arrays with leading
/// dimension `m`).
pub(crate) fn read_fields(
    py: Python<'_>,
    fields: &[Field],
    overrides: Option<&Bound<'_, PyDict>>,
    m: usize,
) -> PyResult<Vec<Override>> {
    let mut out = Vec::new();
    let Some(dict) = overrides else {
        return Ok(out);
    };
    for (key, value) in dict.iter() {
        let name: String = key.extract()?;
        let Some(&(_, width, list)) = fields.iter().find(|f| f.0 == name) else {
            let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
            return Err(config_error(
                py,
                &format!(
                    "overrides.{name}: not a numeric configuration field (expected one of {})",
                    names.join(", ")
                ),
                Some(&name),
                None,
                None,
            ));
        };
        let arr: PyReadonlyArray1<'_, f64> = value.extract().map_err(|_| {
            input_error(
                py,
                &format!("overrides.{name}: expected a float64 array of shape ({m}, ...)"),
                "overrides",
            )
        })?;
        let flat = arr.as_slice().map_err(|_| {
            input_error(
                py,
                &format!("overrides.{name}: expected a contiguous array"),
                "overrides",
            )
        })?;
        if flat.len() != m.saturating_mul(width) {
            return Err(input_error(
                py,
                &format!(
                    "overrides.{name}: expected {} values ({m} runs x {width}), got {}",
                    m.saturating_mul(width),
                    flat.len()
                ),
                "overrides",
            ));
        }
        out.push(Override {
            name,
            width,
            values: flat.to_vec(),
            list,
        });
    }
    Ok(out)
}

impl Override {
    /// The values of run `i` (`width` of them).
    pub(crate) fn row(&self, i: usize) -> &[f64] {
        self.values
            .get(i * self.width..(i + 1) * self.width)
            .unwrap_or(&[])
    }
}

/// The configuration of run `i`: `base` with the run's overrides.
pub(crate) fn run_config(base: &Parsed, overrides: &[Override], i: usize) -> Parsed {
    let mut p = base.clone();
    for o in overrides {
        let row = o.row(i);
        let named = |fields: &[fxtc_core::Field]| fields.iter().position(|f| f.name() == o.name);
        if let Some(slot) = named(&SCALAR_FIELDS).and_then(|k| p.scalars.get_mut(k)) {
            *slot = row.first().copied().unwrap_or(f64::NAN);
        } else if let Some(slot) = named(&LIST_FIELDS).and_then(|k| p.lists.get_mut(k)) {
            slot.clear();
            slot.extend_from_slice(row);
        }
    }
    p
}

/// A config error of run `i`, named after the override when the field is overridden.
pub(crate) fn override_error(
    py: Python<'_>,
    err: &fxtc_core::ConfigError,
    overrides: &[Override],
    i: usize,
) -> PyErr {
    let field = err.field.name();
    let Some(o) = overrides.iter().find(|o| o.name == field) else {
        // Not an overridden field: the base configuration is invalid.
        return from_config_error(py, err);
    };
    let text = err.to_string();
    let problem = text.split_once(": ").map_or(text.as_str(), |(_, p)| p);
    let position = match (o.list, err.index) {
        (true, Some(j)) => format!("[{i}, {j}]"),
        _ => format!("[{i}]"),
    };
    let value = o
        .values
        .get(i * o.width + err.index.unwrap_or(0))
        .copied()
        .unwrap_or(f64::NAN);
    let message = format!(
        "overrides.{field}{position} = {}: {problem}",
        repr_f64(value)
    );
    let obj = value.into_pyobject(py).ok().map(Bound::into_any);
    config_error(py, &message, Some(field), err.index, obj.as_ref())
}
