//! `fj identify --write`: the identified K, J, B into the model file's
//! `[dynamics]` and the friction and delay into its `[drive]`, every
//! other line, comment and blank kept as it was (toml_edit, as
//! [`crate::tune::write`] does for the gains).

use std::path::Path;

use toml_edit::{Array, Item, Table, Value};

use super::Identification;
pub use crate::tune::write::WriteError;
use crate::tune::write::{mark, parse, rewrite, set};

/// Significant digits kept in the file: the estimates are good to a few
/// tenths of a percent at best.
fn rounded(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let f = 10f64.powi(5 - e);
    (v * f).round() / f
}

/// `values` rounded: one number when every joint has the same, else an
/// array (the `[drive]` forms).
fn value(values: &[f64]) -> Value {
    let values: Vec<f64> = values.iter().map(|v| rounded(*v)).collect();
    match values.split_first() {
        Some((first, rest)) if rest.iter().all(|v| v == first) => Value::from(*first),
        _ => array(&values),
    }
}

/// `values` rounded as an array, one entry per joint: what `[dynamics]`
/// takes (one number for every joint is a `[drive]` form only).
fn array(values: &[f64]) -> Value {
    Value::Array(values.iter().map(|v| rounded(*v)).collect::<Array>())
}

/// The numbers an item holds, one per joint (a number for every joint,
/// or an array of `n` numbers); `None` for anything else (an expression,
/// `"TODO"`).
fn numbers(item: Option<&Item>, n: usize) -> Option<Vec<f64>> {
    let num = |v: &Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let v = item?.as_value()?;
    if let Some(x) = num(v) {
        return Some(vec![x; n]);
    }
    let a = v.as_array()?;
    let out: Option<Vec<f64>> = a.iter().map(num).collect();
    out.filter(|o| o.len() == n)
}

/// A friction estimate as written: 0 unless it is positive and at least
/// twice its standard error (noise written as friction would be
/// compensated by the controller's feed-forward).
fn significant(e: super::Estimate) -> f64 {
    if e.value > 2.0 * e.std_error {
        e.value
    } else {
        0.0
    }
}

/// `source` (a model file's text) with `[dynamics] stiffness`,
/// `actuator_inertia`, `actuator_damping` (each joint's estimate where the
/// data determines it, [`super::JointIdentification::resolved`], else the
/// file's number; K as [`super::JointIdentification::written_stiffness`])
/// and `[drive] delay`, `motor_coulomb`, `link_coulomb`, `link_viscous` set
/// from `id` (a friction not above twice its standard error written as 0),
/// and `comment` (one line, without `#`) above `[drive]`.
///
/// # Errors
/// Text that is not TOML, or `dynamics` / `drive` not tables.
pub fn with_identified(
    source: &str,
    id: &Identification,
    comment: &str,
    path: &str,
) -> Result<String, WriteError> {
    let mut doc = parse(source, path)?;
    let per = |f: &dyn Fn(&super::JointIdentification) -> f64| -> Vec<f64> {
        id.joints.iter().map(f).collect()
    };
    let dynamics = doc
        .get_mut("dynamics")
        .and_then(Item::as_table_mut)
        .ok_or_else(|| WriteError::NotATable(format!("{path}: `dynamics`")))?;
    let estimates = [
        per(&|j| j.written_stiffness().map_or(f64::NAN, |(k, _)| k.value)),
        per(&|j| j.actuator_inertia.value),
        per(&|j| j.actuator_damping.value),
    ];
    for (p, (key, mut new)) in ["stiffness", "actuator_inertia", "actuator_damping"]
        .into_iter()
        .zip(estimates)
        .enumerate()
    {
        // A value the data does not determine keeps the file's number.
        if let Some(old) = numbers(dynamics.get(key), new.len()) {
            for (i, j) in id.joints.iter().enumerate() {
                if !j.resolved()[p] {
                    new[i] = old[i];
                }
            }
        }
        set(dynamics, key, array(&new));
    }
    if !doc.contains_key("drive") {
        doc.insert("drive", Item::Table(Table::new()));
    }
    let drive = doc
        .get_mut("drive")
        .and_then(Item::as_table_mut)
        .ok_or_else(|| WriteError::NotATable(format!("{path}: `drive`")))?;
    set(drive, "delay", Value::from(rounded(id.delay)));
    set(
        drive,
        "motor_coulomb",
        value(&per(&|j| significant(j.motor_coulomb))),
    );
    set(
        drive,
        "link_coulomb",
        value(&per(&|j| significant(j.link_coulomb))),
    );
    set(
        drive,
        "link_viscous",
        value(&per(&|j| significant(j.link_viscous))),
    );
    mark(drive, "# fj identify", comment);
    Ok(doc.to_string())
}

/// Writes `id` into the model file at `path` ([`with_identified`]).
///
/// # Errors
/// The file cannot be read, parsed or written.
pub fn write_identified(path: &Path, id: &Identification, comment: &str) -> Result<(), WriteError> {
    rewrite(path, |source, shown| {
        with_identified(source, id, comment, shown)
    })
}
