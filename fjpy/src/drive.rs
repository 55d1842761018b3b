//! A real drive from Python (`fjcore::Drive`): the keyword arguments
//! `delay`, `measurement_delay` and `friction` of `fj.simulate` and
//! `fj.Controller`, read as the command line's `--delay`,
//! `--measurement-delay` and `--friction` are (`fjsim::drive`), and a
//! drive back as a dict.

use crate::errors::InputError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use fjcore::{DRIVE_FRICTION_NAMES, Drive};
use fjsim::drive::{CompensationMode, DriveSetting};

use crate::convert;

/// A delay in control periods: finite and ≥ 0, or a `ValueError` naming
/// `what`.
pub fn periods(x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(InputError::new_err(format!(
            "{what} = {x}: need a finite number of control periods ≥ 0"
        )))
    }
}

/// The changes to a drive the keyword arguments make, in the command
/// line's order: the delays, then each entry of `friction` — a dict with
/// keys among `motor_coulomb`, `link_coulomb`, `link_viscous` (a number for
/// every joint or one value per joint) and `friction_velocity` (a number).
pub fn settings(
    delay: Option<f64>,
    measurement_delay: Option<f64>,
    friction: Option<&Bound<'_, PyAny>>,
    n: usize,
) -> PyResult<Vec<DriveSetting>> {
    let mut s = Vec::new();
    if let Some(d) = delay {
        s.push(DriveSetting::Delay(periods(d, "delay")?));
    }
    if let Some(d) = measurement_delay {
        s.push(DriveSetting::MeasurementDelay(periods(
            d,
            "measurement_delay",
        )?));
    }
    let Some(friction) = friction.filter(|f| !f.is_none()) else {
        return Ok(s);
    };
    let known = || format!("{}, friction_velocity", DRIVE_FRICTION_NAMES.join(", "));
    let dict = friction.cast::<PyDict>().map_err(|_| {
        InputError::new_err(format!(
            "friction: expected a dict {{name: value}} with names among {}",
            known()
        ))
    })?;
    for (key, value) in dict.iter() {
        let name: String = key.extract().map_err(|_| {
            InputError::new_err(format!(
                "friction: every key must be a name (str) among {}",
                known()
            ))
        })?;
        let what = format!("friction[{name:?}]");
        if name == "friction_velocity" {
            let v: f64 = value
                .extract()
                .map_err(|_| InputError::new_err(format!("{what}: expected a number (rad/s)")))?;
            if !(v.is_finite() && v > 0.0) {
                return Err(InputError::new_err(format!(
                    "{what} = {v}: need a finite number > 0 (rad/s)"
                )));
            }
            s.push(DriveSetting::FrictionVelocity(v));
            continue;
        }
        if !DRIVE_FRICTION_NAMES.contains(&name.as_str()) {
            return Err(InputError::new_err(format!(
                "friction: unknown name {name:?}; the names are {}",
                known()
            )));
        }
        let values = convert::vector(&value, n, &what, true)?;
        if let Some(i) = values.iter().position(|x| *x < 0.0) {
            return Err(InputError::new_err(format!(
                "{what}[{i}] = {}: friction must be ≥ 0",
                values[i]
            )));
        }
        s.push(DriveSetting::Friction { name, values });
    }
    Ok(s)
}

/// `compensation=`: "predict", "observer" or "none".
pub fn compensation_mode(s: &str) -> PyResult<CompensationMode> {
    match s {
        "predict" => Ok(CompensationMode::Predict),
        "observer" => Ok(CompensationMode::Observer),
        "none" => Ok(CompensationMode::None),
        other => Err(InputError::new_err(format!(
            "compensation {other:?}: one of \"predict\" (the law evaluated at the state \
             predicted one loop delay ahead), \"observer\" (observers fed the torque acting, \
             no prediction) or \"none\" (the controller assumes an ideal drive)"
        ))),
    }
}

/// A drive as a dict: `delay`, `measurement_delay`, `friction_velocity`
/// (floats) and the friction per joint (`motor_coulomb`, `link_coulomb`,
/// `link_viscous`: numpy arrays).
pub fn dict<'py>(py: Python<'py>, d: &Drive<&[f64]>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("delay", d.delay)?;
    out.set_item("measurement_delay", d.measurement_delay)?;
    for (name, v) in d.friction_fields() {
        out.set_item(name, convert::array1(py, v)?)?;
    }
    out.set_item("friction_velocity", d.friction_velocity)?;
    Ok(out)
}
