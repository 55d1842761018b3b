//! `fj.simulate`: a model's scenario under its controller (a compiled
//! model's `fjctrl::Controller`, or a loaded one's interpreted law), by the
//! root crate's simulator ([`fjsim::simulate_to_stop`]), returned as
//! numpy arrays.
//!
//! The arguments are read and checked while holding the GIL; the run
//! itself releases it (a Panda run takes seconds) and is wrapped in
//! `catch_unwind`, so that not even a bug in the simulator can unwind into
//! Python: it becomes a `RuntimeError`.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use fjsim::drive::{CompensationMode, DriveSetting, set_compensation, with_settings};
use fjsim::waypoints::WaypointReference;
use fjsim::{Integrator, Mode, SimConfig, SimError, SimModel, Summary, Trajectory};

use crate::errors::{InputError, SimulationError};
use crate::model::Source;
use crate::trajectory::PyTrajectory;
use crate::{convert, drive};

/// What a run needs, read from the Python arguments (all `Send`: the run
/// happens without the GIL).
struct Run {
    model: SimModel,
    rate: Option<f64>,
    duration: Option<f64>,
    output_step: f64,
    integrator: Integrator,
    gains: Option<fjcore::Gains<Vec<f64>>>,
    /// `None`: the model's limits; `Some(None)`: no limits.
    torque_limits: Option<Option<Vec<f64>>>,
    /// The changes to the model file's drive (`delay`, `friction`, …).
    drive: Vec<DriveSetting>,
    /// Start from an ideal drive instead of the model file's.
    ideal_drive: bool,
    compensation: CompensationMode,
    friction_feedforward: bool,
    /// The reference through waypoints that replaces the scenario's.
    waypoints: Option<WaypointReference>,
}

/// How a run ended, without the GIL.
enum Outcome {
    Done(Box<Trajectory>),
    Refused(String),
    Stopped(String),
}

fn run(r: Run) -> Outcome {
    let mut model = r.model;
    if let Some(w) = r.waypoints {
        model = match model.with_waypoints(w) {
            Ok(m) => m,
            Err(e) => return Outcome::Refused(format!("trajectory: {e}")),
        };
    }
    let mut cfg = SimConfig::new(&model);
    if let Some(d) = r.duration {
        cfg.duration = d;
    }
    cfg.output_step = r.output_step;
    cfg.integrator = r.integrator;
    if let Some(rate_hz) = r.rate {
        cfg.mode = Mode::Sampled { rate_hz };
    }
    if let Some(g) = r.gains {
        cfg.gains = g;
    }
    if let Some(l) = r.torque_limits {
        cfg.torque_limits = l;
    }
    // The drive as `fj simulate`'s options set it (src/cli/drive.rs).
    let n = model.plant.n();
    let base = if r.ideal_drive {
        None
    } else {
        model.drive.as_ref()
    };
    cfg.drive = match with_settings(base, n, &r.drive) {
        Ok(d) => d,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    set_compensation(&mut cfg, n, r.compensation, r.friction_feedforward);
    match fjsim::simulate_to_stop(&model, &mut cfg) {
        Ok(tr) => Outcome::Done(Box::new(tr)),
        Err(stop) => match stop.error {
            SimError::BadConfig(_) => Outcome::Refused(stop.error.to_string()),
            _ => Outcome::Stopped(stop.to_string()),
        },
    }
}

fn positive(x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(InputError::new_err(format!(
            "{what} = {x}: need a finite number > 0"
        )))
    }
}

/// Simulates a model's scenario (`model`: a name from `fj.models()` or an
/// `fj.Model`, e.g. one from `fj.Model.load`) under its generated controller
/// with fj's own simulator (the plant of eqs 1–2) and returns a dict of
/// numpy arrays, one row per output sample (every `output_step` s, t = 0
/// included): `t` (rows,) and `q1`, `dq1`, `x1`, `x2`, `q1d`, `q1d_dot`,
/// `e1`, `u`, `p1`, `p2`, `r1_tilde`, `x2_tilde` (rows, n); `summary`,
/// the figures `fj simulate` prints (`fjsim::Summary`); `samples` and
/// `saturated`, the controller samples taken and those a limit clipped.
///
/// `rate` (Hz): sampled data — the model's `fjctrl::Controller` stepped at
/// that rate, zero-order hold on u; None: continuous time. `duration`
/// (s): default the scenario's. `gains`: a dict overriding some or all of
/// the model file's gains. `limit_torque`: clamp u to `torque_limits`
/// (default the model file's `[limits] torque`; a number or one value per
/// joint). `integrator`: "dp" (adaptive Dormand–Prince, `rtol`, `atol`) or
/// "rk4" (fixed steps of at most `dt` s).
///
/// A real drive between the controller and the arm, on top of the model
/// file's `[drive]` (`ideal_drive=True`: on top of an ideal one), as `fj
/// simulate`'s options set it: `delay` (control periods, whole plus a
/// fraction: the torque computed at t_k acts from t_k + delay/rate) and
/// `measurement_delay` (periods: the readings at t_k are the arm's at t_k
/// − measurement_delay/rate; both need a `rate`, and together at most 8
/// periods), `friction` a dict of `motor_coulomb`, `link_coulomb` (N·m),
/// `link_viscous` (N·m·s/rad) — a number for every joint or one value per
/// joint, each ≥ 0 — and `friction_velocity` (rad/s, > 0; default 1e-3),
/// over which the Coulomb terms `c·tanh(w / friction_velocity)` are
/// regularised. What the controller does about it, `compensation`:
/// "predict" (it knows the drive: observers fed the torque acting, the law
/// evaluated at the state predicted one loop delay ahead; the default),
/// "observer" (the same without prediction) or "none" (it assumes an ideal
/// drive); `friction_feedforward` (default True) adds the drive's motor
/// Coulomb friction at the motor-velocity estimate to u.
///
/// `trajectory`: an `fj.Trajectory` of the model's joint count, tracked
/// instead of the scenario's reference (as `fj simulate --trajectory`
/// does): the run starts at rest on its first waypoint, the springs
/// preloaded against gravity there, and `duration` defaults to 1 s past
/// the last waypoint.
///
/// Raises ValueError for an unknown model or a bad argument, and
/// fj.SimulationError (a RuntimeError) when the run diverges or the
/// integrator fails.
#[pyfunction]
#[pyo3(signature = (
    model, rate = None, duration = None, gains = None, limit_torque = true,
    torque_limits = None, output_step = 0.01, integrator = "dp", rtol = 1e-8,
    atol = 1e-10, dt = 1e-4, delay = None, measurement_delay = None, friction = None,
    ideal_drive = false, compensation = "predict", friction_feedforward = true,
    trajectory = None,
))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    rate: Option<f64>,
    duration: Option<f64>,
    gains: Option<&Bound<'py, PyAny>>,
    limit_torque: bool,
    torque_limits: Option<&Bound<'py, PyAny>>,
    output_step: f64,
    integrator: &str,
    rtol: f64,
    atol: f64,
    dt: f64,
    delay: Option<f64>,
    measurement_delay: Option<f64>,
    friction: Option<&Bound<'py, PyAny>>,
    ideal_drive: bool,
    compensation: &str,
    friction_feedforward: bool,
    trajectory: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let arm = Source::from_py(model)?;
    let n = arm.joints();
    let name = arm.name().to_owned();
    let sim_model = arm.sim_model().ok_or_else(|| {
        InputError::new_err(format!(
            "model {name:?}: compiled in, but not known to the simulator (a bug: please report it)"
        ))
    })?;
    let rate = rate.map(|r| positive(r, "rate")).transpose()?;
    let duration = duration.map(|d| positive(d, "duration")).transpose()?;
    let output_step = positive(output_step, "output_step")?;
    let integrator = match integrator {
        "dp" => Integrator::DormandPrince {
            rtol: positive(rtol, "rtol")?,
            atol: positive(atol, "atol")?,
        },
        "rk4" => Integrator::Rk4 {
            dt: positive(dt, "dt")?,
        },
        other => {
            return Err(InputError::new_err(format!(
                "integrator {other:?}: one of \"dp\" (Dormand–Prince) or \"rk4\""
            )));
        }
    };
    let gains = gains
        .filter(|g| !g.is_none())
        .map(|g| convert::gains(g, n, &arm.default_gains().map(<[f64]>::to_vec)))
        .transpose()?;
    let torque_limits = if limit_torque {
        convert::torque_limits(torque_limits, n)?.map(Some)
    } else {
        Some(None)
    };
    let drive = drive::settings(delay, measurement_delay, friction, n)?;
    let compensation = drive::compensation_mode(compensation)?;
    let waypoints = trajectory
        .filter(|t| !t.is_none())
        .map(|t| waypoints_of(t, &name, n))
        .transpose()?;
    let job = Run {
        model: sim_model,
        rate,
        duration,
        output_step,
        integrator,
        gains,
        torque_limits,
        drive,
        ideal_drive,
        compensation,
        friction_feedforward,
        waypoints,
    };
    let outcome = py
        .detach(|| catch_unwind(AssertUnwindSafe(|| run(job))))
        .map_err(|_| {
            PyRuntimeError::new_err("fj's simulator panicked (a bug: please report it)")
        })?;
    let tr = match outcome {
        Outcome::Done(tr) => tr,
        Outcome::Refused(m) => return Err(InputError::new_err(m)),
        Outcome::Stopped(m) => return Err(SimulationError::new_err(m)),
    };
    let d = PyDict::new(py);
    d.set_item("model", &name)?;
    d.set_item("rate", rate)?;
    d.set_item("t", convert::array1(py, &tr.t)?)?;
    let columns: [(&str, &Vec<Vec<f64>>); 12] = [
        ("q1", &tr.q1),
        ("dq1", &tr.dq1),
        ("x1", &tr.x1),
        ("x2", &tr.x2),
        ("q1d", &tr.q1d),
        ("q1d_dot", &tr.q1d_dot),
        ("e1", &tr.e1),
        ("u", &tr.u),
        ("p1", &tr.p1),
        ("p2", &tr.p2),
        ("r1_tilde", &tr.r1_tilde),
        ("x2_tilde", &tr.x2_tilde),
    ];
    for (name, rows) in columns {
        d.set_item(name, convert::array2(py, rows, n)?)?;
    }
    d.set_item("summary", summary(py, &Summary::of(&tr))?)?;
    d.set_item("samples", tr.stats.samples)?;
    d.set_item("saturated", tr.stats.saturated)?;
    Ok(d)
}

/// `trajectory=`: an `fj.Trajectory` of `n` joints, its waypoints copied
/// for the run (which happens without the GIL).
fn waypoints_of(obj: &Bound<'_, PyAny>, model: &str, n: usize) -> PyResult<WaypointReference> {
    let t = obj.cast::<PyTrajectory>().map_err(|_| {
        InputError::new_err(format!(
            "trajectory: expected an fj.Trajectory, got {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
        ))
    })?;
    let w = t.get().waypoints();
    if w.joints() != n {
        return Err(InputError::new_err(format!(
            "trajectory: it has {} joints, the model {model:?} has {n}",
            w.joints()
        )));
    }
    Ok(w.clone())
}

/// [`Summary`] as a dict: the norms over joints as floats, the per-joint
/// peaks as arrays, `decay_rate` None when no decay was fitted.
fn summary<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("max_e1", s.max_e1)?;
    d.set_item("max_e1_second_half", s.max_e1_second_half)?;
    d.set_item("rms_e1_second_half", s.rms_e1_second_half)?;
    d.set_item("max_u", s.max_u)?;
    d.set_item("final_r1_tilde", s.final_r1_tilde)?;
    d.set_item("final_x2_tilde", s.final_x2_tilde)?;
    d.set_item("decay_rate", s.rate)?;
    d.set_item("max_e1_joint", convert::array1(py, &s.max_e1_joint)?)?;
    d.set_item(
        "max_e1_second_half_joint",
        convert::array1(py, &s.max_e1_second_half_joint)?,
    )?;
    d.set_item("max_u_joint", convert::array1(py, &s.max_u_joint)?)?;
    Ok(d)
}
