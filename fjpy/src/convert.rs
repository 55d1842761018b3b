//! Between Python values and the Rust side's vectors: every input is read
//! through `numpy.asarray(x, dtype=float64)` (so lists, tuples, numpy
//! arrays and scalars all work), its shape and finiteness checked, and
//! every failure becomes a `ValueError` that names the argument; every
//! output is a new numpy array.

use crate::errors::InputError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use fjcore::{GAIN_NAMES, Gains, JointReference, REFERENCE_NAMES, ReferenceSample};

/// A reference sample as the Python side passes it: q1d and its four
/// derivatives, one vector each.
pub type Reference = ReferenceSample<Vec<f64>>;

/// `numpy.asarray(obj, dtype="float64")`, or a `ValueError` naming `what`.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("asarray", (obj, "float64")).map_err(|e| {
        InputError::new_err(format!(
            "{what}: expected numbers (a float or a sequence of floats), got {}: {e}",
            type_name(obj)
        ))
    })
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
}

fn finite(v: &[f64], what: &str) -> PyResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(InputError::new_err(format!(
            "{what}[{i}] = {} is not finite",
            v[i]
        ))),
    }
}

/// A float: finite, or a `ValueError` naming `what`.
pub fn scalar(x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(InputError::new_err(format!("{what} = {x} is not finite")))
    }
}

/// A vector of exactly `n` finite floats (one per joint). With `broadcast`
/// a single number stands for `n` equal values.
pub fn vector(obj: &Bound<'_, PyAny>, n: usize, what: &str, broadcast: bool) -> PyResult<Vec<f64>> {
    let a = as_f64_array(obj, what)?;
    let ndim: usize = a.getattr("ndim")?.extract()?;
    let v: Vec<f64> = match ndim {
        0 if broadcast => vec![a.call_method0("item")?.extract()?; n],
        1 => a.call_method0("tolist")?.extract()?,
        _ => {
            let shape: Vec<usize> = a.getattr("shape")?.extract()?;
            return Err(InputError::new_err(format!(
                "{what}: expected {} {n} values (one per joint), got an array of shape {shape:?}",
                if broadcast {
                    "a number or"
                } else {
                    "a sequence of"
                }
            )));
        }
    };
    if v.len() != n {
        return Err(InputError::new_err(format!(
            "{what} has {} values; the model has {n} joints",
            v.len()
        )));
    }
    finite(&v, what)?;
    Ok(v)
}

/// A 1-D sequence of finite floats of any length (`sequence_of` says what
/// it holds, for the message: "one per waypoint").
pub fn sequence(obj: &Bound<'_, PyAny>, what: &str, sequence_of: &str) -> PyResult<Vec<f64>> {
    let a = as_f64_array(obj, what)?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape.len() != 1 {
        return Err(InputError::new_err(format!(
            "{what}: expected a 1-D sequence of numbers ({sequence_of}), got an array of \
             shape {shape:?}"
        )));
    }
    let v: Vec<f64> = a.call_method0("tolist")?.extract()?;
    finite(&v, what)?;
    Ok(v)
}

/// A 2-D array of `rows` rows of finite floats, row-major, and its column
/// count (`columns` when given, else any ≥ 1). `shape` names the
/// dimensions for the message, e.g. "(K, N): one row per waypoint time,
/// one column per joint".
pub fn table(
    obj: &Bound<'_, PyAny>,
    rows: usize,
    columns: Option<usize>,
    what: &str,
    shape_text: &str,
) -> PyResult<(Vec<f64>, usize)> {
    let a = as_f64_array(obj, what)?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    let expected = match columns {
        Some(c) => format!("({rows}, {c})"),
        None => format!("({rows}, N)"),
    };
    let fits = matches!(shape[..], [r, c] if r == rows && c >= 1 && columns.is_none_or(|n| n == c));
    if !fits {
        return Err(InputError::new_err(format!(
            "{what}: expected shape {expected} {shape_text}, got {shape:?}"
        )));
    }
    let cols = shape[1];
    let v: Vec<f64> = a.call_method0("ravel")?.call_method0("tolist")?.extract()?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(InputError::new_err(format!(
            "{what}[{}, {}] = {} is not finite",
            i / cols,
            i % cols,
            v[i]
        )));
    }
    Ok((v, cols))
}

/// A reference sample: 5 rows of `n` finite floats (q1d, q̇1d, q̈1d,
/// q1d⁽³⁾, q1d⁽⁴⁾), as a 5×n array or a sequence of 5 sequences.
pub fn reference(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Reference> {
    let a = as_f64_array(obj, "reference")?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape != [5, n] {
        return Err(InputError::new_err(format!(
            "reference: expected shape (5, {n}) (rows q1d, q1d_dot, q1d_ddot, q1d_d3, q1d_d4; \
             one column per joint), got {shape:?}"
        )));
    }
    let rows: Vec<Vec<f64>> = a.call_method0("tolist")?.extract()?;
    let mut out = Reference::default();
    let parts = [
        &mut out.q1d,
        &mut out.q1d_dot,
        &mut out.q1d_ddot,
        &mut out.q1d_d3,
        &mut out.q1d_d4,
    ];
    for ((o, row), name) in parts.into_iter().zip(rows).zip(REFERENCE_NAMES) {
        finite(&row, &format!("reference {name}"))?;
        *o = row;
    }
    Ok(out)
}

/// Gains from a dict `{name: number or n values}`, each gain not named
/// taken from `base`; every value finite and > 0.
pub fn gains(
    obj: &Bound<'_, PyAny>,
    n: usize,
    base: &Gains<Vec<f64>>,
) -> PyResult<Gains<Vec<f64>>> {
    let dict = obj.cast::<PyDict>().map_err(|_| {
        InputError::new_err(format!(
            "gains: expected a dict {{name: value}} with names among {}, got {}",
            GAIN_NAMES.join(", "),
            type_name(obj)
        ))
    })?;
    let mut g = base.clone();
    for (key, value) in dict.iter() {
        let name: String = key
            .extract()
            .map_err(|_| InputError::new_err("gains: every key must be a gain name (str)"))?;
        let v = gain_values(&name, &value, n)?;
        if let Some(slot) = g.get_mut(&name) {
            *slot = v;
        }
    }
    Ok(g)
}

/// One gain's values: `name` one of [`GAIN_NAMES`], a number or `n`
/// values, each finite and > 0.
pub fn gain_values(name: &str, value: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    if !GAIN_NAMES.contains(&name) {
        return Err(InputError::new_err(format!(
            "unknown gain {name:?}: the gains are {}",
            GAIN_NAMES.join(", ")
        )));
    }
    let what = format!("gain {name}");
    let v = vector(value, n, &what, true)?;
    if let Some(i) = v.iter().position(|x| *x <= 0.0) {
        return Err(InputError::new_err(format!(
            "{what}[{i}] = {}: gains must be > 0",
            v[i]
        )));
    }
    Ok(v)
}

/// Torque limits: `None`, or `n` finite values > 0 (a number for all).
pub fn torque_limits(obj: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Option<Vec<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let v = vector(obj, n, "torque_limits", true)?;
    if let Some(i) = v.iter().position(|x| *x <= 0.0) {
        return Err(InputError::new_err(format!(
            "torque_limits[{i}] = {}: limits must be > 0 (None for no limit)",
            v[i]
        )));
    }
    Ok(Some(v))
}

/// A new 1-D numpy float64 array.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    np.call_method1("array", (PyList::new(py, v)?, "float64"))
}

/// A new 2-D numpy float64 array of `rows` (each of `cols` values; shape
/// `(0, cols)` when there are none).
pub fn array2<'py>(py: Python<'py>, rows: &[Vec<f64>], cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let list = PyList::new(
        py,
        rows.iter()
            .map(|r| PyList::new(py, r))
            .collect::<PyResult<Vec<_>>>()?,
    )?;
    let a = np.call_method1("array", (list, "float64"))?;
    a.call_method1("reshape", (rows.len(), cols))
}

/// A row-major n×n matrix as a numpy array.
pub fn matrix<'py>(py: Python<'py>, m: &[f64], n: usize) -> PyResult<Bound<'py, PyAny>> {
    array1(py, m)?.call_method1("reshape", (n, n))
}

/// The gains as a dict `{name: numpy array}` in [`GAIN_NAMES`] order.
pub fn gains_dict<'py>(py: Python<'py>, g: &Gains<Vec<f64>>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in GAIN_NAMES.iter().zip(g.clone().to_array()) {
        d.set_item(name, array1(py, &v)?)?;
    }
    Ok(d)
}

/// One joint's reference as a dict: its `kind` and its parameters, as in a
/// model file's `[scenario] reference`.
pub fn reference_dict<'py>(py: Python<'py>, r: &JointReference) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", r.kind())?;
    match *r {
        JointReference::Sinusoid {
            amplitude,
            omega,
            phase,
            offset,
        } => {
            d.set_item("amplitude", amplitude)?;
            d.set_item("omega", omega)?;
            d.set_item("phase", phase)?;
            d.set_item("offset", offset)?;
        }
        JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        } => {
            d.set_item("from", from)?;
            d.set_item("to", to)?;
            d.set_item("start", start)?;
            d.set_item("duration", duration)?;
        }
        JointReference::Constant { value } => d.set_item("value", value)?,
    }
    Ok(d)
}
