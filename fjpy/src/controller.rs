//! `fj.Controller`: a compiled model's [`fjctrl::Controller`] from Python,
//! with the model's constants and dynamics.
//!
//! The controller keeps a clock `t`: [`PyController::reset`] sets it,
//! every [`PyController::step`] uses the model scenario's reference at `t`
//! (unless given another time or an explicit reference sample) and then
//! advances it by `dt`, which is what a loop sampled at a fixed rate does
//! (`fjsim`'s sampled loop reads the reference at t_k = k / rate).

use crate::errors::{InputError, StepRefused};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use fjcore::{GAIN_NAMES, Gains};
use fjctrl::StepError;
use fjctrl::drive::{Compensation, MAX_DELAY, loop_delay};
use fjctrl::dynamic::{self, ArmController, Error};
use fjsim::drive::{CompensationMode, with_settings};

use crate::convert::{self, Reference};
use crate::drive;
use crate::model::Source;

/// A refused call as the exception Python sees, saying which call refused
/// what: `fj.StepRefused` when the step refused inputs of the right form
/// (dt beyond max_dt, a law output that is not finite, a failed
/// prediction), `fj.InputError` for a bad argument (a length, a gain, a
/// NaN, dt ≤ 0, a torque limit or drive that does not validate).
fn refused(call: &str, e: Error, max_dt: f64) -> PyErr {
    let extra = match e {
        Error::Step(StepError::TimeStepTooLarge) => format!(" (max_dt = {max_dt:e} s)"),
        _ => String::new(),
    };
    let message = format!("{call} refused: {e}{extra}; the state is unchanged");
    match e {
        Error::Step(
            StepError::TimeStepTooLarge | StepError::NonFiniteOutput | StepError::PredictionFailed,
        ) => StepRefused::new_err(message),
        Error::Step(
            StepError::NonFiniteMeasurement
            | StepError::NonFiniteReference
            | StepError::BadTimeStep
            | StepError::BadTorqueLimit
            | StepError::BadDrive,
        )
        | Error::Length { .. }
        | Error::BadGain => InputError::new_err(message),
    }
}

/// The `ValueError` for a model name that is not compiled in.
pub fn unknown_model(name: &str) -> PyErr {
    InputError::new_err(format!(
        "unknown model {name:?}: the compiled models are {} (a model file added to models/ \
         is compiled in when the module is rebuilt)",
        dynamic::names().join(", ")
    ))
}

/// The paper's position-only backstepping controller of one compiled
/// model, stepped at a fixed rate (zero-order hold on the torque).
///
/// `Controller(model, gains=None, *, delay=0.0, measurement_delay=0.0,
/// friction=None, compensation="predict", friction_feedforward=True)`:
/// `model` is a name from `fj.models()`; `gains` a dict `{name: value}`
/// overriding some or all of the model file's gains (names lambda1, kd,
/// l1, k1, k2, l2; a number for every joint or one value per joint). The
/// torque limits start as the model file's `[limits] torque`
/// (`torque_limits` changes them; None removes them). The drive it assumes
/// between its torque and the arm starts as the model file's `[drive]`
/// (ideal without one); `delay`,
/// `measurement_delay` and `friction` set it as `set_drive` does, and
/// `compensation` and `friction_feedforward` what a step does about it.
/// Call `reset(q1, x1)` with the first measurement, then
/// `u = step(dt, q1, x1)` once per sample.
#[pyclass(name = "Controller", module = "fj")]
pub struct PyController {
    arm: Source,
    ctrl: Box<dyn ArmController>,
    /// The controller's clock, s: the time of the next sample.
    t: f64,
}

impl PyController {
    fn vector(&self, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
        convert::vector(obj, self.arm.joints(), what, false)
    }

    /// The scenario's reference at `t`.
    fn scenario_reference(&self, t: f64) -> PyResult<Reference> {
        let mut r = Reference::default().map(|_: Vec<f64>| vec![0.0; self.arm.joints()]);
        self.arm
            .reference(t, &mut r.as_mut())
            .map_err(|e| refused("reference", e, self.ctrl.max_dt()))?;
        Ok(r)
    }

    /// The reference a call uses: the explicit sample, or the scenario's
    /// at `t`.
    fn reference_at(&self, t: f64, reference: Option<&Bound<'_, PyAny>>) -> PyResult<Reference> {
        match reference.filter(|r| !r.is_none()) {
            Some(r) => convert::reference(r, self.arm.joints()),
            None => self.scenario_reference(t),
        }
    }

    /// The gains in use, as vectors.
    fn current_gains(&self) -> Gains<Vec<f64>> {
        self.ctrl.gains().map(<[f64]>::to_vec)
    }

    /// Replaces the drive the controller assumes: an ideal one changed by
    /// the keyword arguments (`drive::settings`).
    fn replace_drive(
        &mut self,
        delay: f64,
        measurement_delay: f64,
        friction: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let n = self.arm.joints();
        let settings = drive::settings(Some(delay), Some(measurement_delay), friction, n)?;
        let d = with_settings(None, n, &settings)
            .map_err(|e| InputError::new_err(e.to_string()))?
            .unwrap_or_else(|| fjsim::drive::ideal(n));
        if loop_delay(&d) > MAX_DELAY as f64 {
            return Err(InputError::new_err(format!(
                "delay + measurement_delay = {} periods: the controller compensates at most \
                 {MAX_DELAY}",
                loop_delay(&d)
            )));
        }
        let max_dt = self.ctrl.max_dt();
        self.ctrl
            .set_drive(&d.as_ref())
            .map_err(|e| refused("set_drive", e, max_dt))
    }

    /// Replaces the gains (checked by `convert::gains` already).
    fn replace_gains(&mut self, g: &Gains<Vec<f64>>) -> PyResult<()> {
        let max_dt = self.ctrl.max_dt();
        self.ctrl
            .set_gains(&g.as_ref())
            .map_err(|e| refused("setting the gains", e, max_dt))
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (
        model, gains = None, *, delay = 0.0, measurement_delay = 0.0, friction = None,
        compensation = "predict", friction_feedforward = true,
    ))]
    fn new(
        model: &Bound<'_, PyAny>,
        gains: Option<&Bound<'_, PyAny>>,
        delay: f64,
        measurement_delay: f64,
        friction: Option<&Bound<'_, PyAny>>,
        compensation: &str,
        friction_feedforward: bool,
    ) -> PyResult<Self> {
        let arm = Source::from_py(model)?;
        let ctrl = arm
            .controller()
            .map_err(|e| refused("Controller", e, 0.0))?;
        let defaults = arm.default_gains().map(<[f64]>::to_vec);
        let n = arm.joints();
        let mut c = PyController { arm, ctrl, t: 0.0 };
        if let Some(g) = gains.filter(|g| !g.is_none()) {
            let g = convert::gains(g, n, &defaults)?;
            c.replace_gains(&g)?;
        }
        c.set_compensation(compensation)?;
        c.set_friction_feedforward(friction_feedforward);
        if delay != 0.0 || measurement_delay != 0.0 || friction.is_some_and(|f| !f.is_none()) {
            c.replace_drive(delay, measurement_delay, friction)?;
        }
        Ok(c)
    }

    /// Tells the controller the drive between its torque and the arm,
    /// replacing the one it had: `delay` (control periods, whole plus a
    /// fraction: the torque computed at a sample acts `delay` periods
    /// later), `measurement_delay` (periods: the readings at a sample are
    /// the arm's that many periods before; with `delay` at most 8 in all)
    /// and `friction`, a dict of `motor_coulomb`, `link_coulomb` (N·m),
    /// `link_viscous` (N·m·s/rad) — a number for every joint or one value
    /// per joint, each ≥ 0; absent ones are 0 — and `friction_velocity`
    /// (rad/s, > 0; default 1e-3), over which the Coulomb terms are
    /// regularised. With a loop delay each `step` feeds the observers the
    /// torque acting on the measured interval and, with
    /// `compensation == "predict"`, evaluates the law at the state
    /// predicted one loop delay ahead; the delays count periods of the
    /// `dt` given to `step`. The observers and the torques sent are kept.
    /// Raises ValueError naming a bad argument (nothing changes).
    #[pyo3(signature = (delay = 0.0, measurement_delay = 0.0, friction = None))]
    fn set_drive(
        &mut self,
        delay: f64,
        measurement_delay: f64,
        friction: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        self.replace_drive(delay, measurement_delay, friction)
    }

    /// The drive the controller assumes (`set_drive`): a dict with
    /// `delay`, `measurement_delay` (periods), `motor_coulomb`,
    /// `link_coulomb`, `link_viscous` (arrays, one value per joint) and
    /// `friction_velocity` (rad/s).
    #[getter]
    fn drive<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        drive::dict(py, &self.ctrl.drive())
    }

    /// What a step does about a delayed drive: "predict" (the law
    /// evaluated at the state predicted one loop delay ahead; the default)
    /// or "observer" (observers fed the torque acting, no prediction). A
    /// controller that knows nothing of its drive ("none" in
    /// `fj.simulate`) is one whose drive is ideal: `set_drive()`.
    #[getter]
    fn get_compensation(&self) -> &'static str {
        if self.ctrl.compensation().predict {
            "predict"
        } else {
            "observer"
        }
    }

    #[setter]
    fn set_compensation(&mut self, value: &str) -> PyResult<()> {
        let predict = match drive::compensation_mode(value)? {
            CompensationMode::Predict => true,
            CompensationMode::Observer => false,
            CompensationMode::None => {
                return Err(InputError::new_err(
                    "compensation \"none\": a controller that assumes an ideal drive is one \
                     told none: call set_drive() (no delay, no friction) instead",
                ));
            }
        };
        let k = self.ctrl.compensation();
        self.ctrl.set_compensation(Compensation { predict, ..k });
        Ok(())
    }

    /// Whether a step adds the drive's motor Coulomb friction at the
    /// motor-velocity estimate to u (default False).
    #[getter]
    fn get_friction_feedforward(&self) -> bool {
        self.ctrl.compensation().friction_feedforward
    }

    #[setter]
    fn set_friction_feedforward(&mut self, value: bool) {
        let k = self.ctrl.compensation();
        self.ctrl.set_compensation(Compensation {
            friction_feedforward: value,
            ..k
        });
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        self.arm.name()
    }

    /// Number of joints.
    #[getter]
    fn n(&self) -> usize {
        self.arm.joints()
    }

    /// K, the joint stiffness diagonal (N·m/rad, link side).
    #[getter]
    fn stiffness<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.arm.stiffness())
    }

    /// J, the actuator inertia diagonal (kg·m², link side).
    #[getter]
    fn actuator_inertia<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.arm.actuator_inertia())
    }

    /// B, the actuator damping diagonal (N·m·s/rad, link side).
    #[getter]
    fn actuator_damping<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.arm.actuator_damping())
    }

    /// The model file's position limits as `(lower, upper)` arrays (rad),
    /// or None.
    #[getter]
    fn position_limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(l) = self.arm.position_limits() else {
            return Ok(None);
        };
        let lower: Vec<f64> = l.iter().map(|p| p.0).collect();
        let upper: Vec<f64> = l.iter().map(|p| p.1).collect();
        let pair = (convert::array1(py, &lower)?, convert::array1(py, &upper)?);
        Ok(Some(pair.into_pyobject(py)?.into_any()))
    }

    /// The model file's `[limits] torque` (N·m), or None.
    #[getter]
    fn model_torque_limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.arm
            .torque_limits()
            .map(|l| convert::array1(py, l))
            .transpose()
    }

    /// The torque limits `step` clamps to (N·m), or None for none. Set a
    /// number, one value per joint (each > 0), or None.
    #[getter]
    fn get_torque_limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.ctrl
            .torque_limits()
            .map(|l| convert::array1(py, l))
            .transpose()
    }

    #[setter]
    fn set_torque_limits(&mut self, value: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let l = convert::torque_limits(value, self.arm.joints())?;
        let max_dt = self.ctrl.max_dt();
        self.ctrl
            .set_torque_limits(l.as_deref())
            .map_err(|e| refused("setting the torque limits", e, max_dt))
    }

    /// The model file's scenario: a dict with `duration` (s), `q1`, `dq1`,
    /// `x1`, `x2` (initial state) and `reference` (one dict per joint:
    /// `kind` and its parameters).
    #[getter]
    fn scenario<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.arm.scenario();
        let d = PyDict::new(py);
        d.set_item("duration", s.duration)?;
        d.set_item("q1", convert::array1(py, s.q1)?)?;
        d.set_item("dq1", convert::array1(py, s.dq1)?)?;
        d.set_item("x1", convert::array1(py, s.x1)?)?;
        d.set_item("x2", convert::array1(py, s.x2)?)?;
        let refs = s
            .reference
            .iter()
            .map(|r| convert::reference_dict(py, r))
            .collect::<PyResult<Vec<_>>>()?;
        d.set_item("reference", PyList::new(py, refs)?)?;
        Ok(d)
    }

    /// The gains in use: a dict `{name: array of one value per joint}`.
    /// Setting it takes a dict of some or all gains (a number or one value
    /// per joint, each > 0); the others keep their values.
    #[getter]
    fn get_gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        convert::gains_dict(py, &self.current_gains())
    }

    #[setter]
    fn set_gains(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let g = convert::gains(value, self.arm.joints(), &self.current_gains())?;
        self.replace_gains(&g)
    }

    /// The model file's gains, as `gains`.
    #[getter]
    fn default_gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        convert::gains_dict(py, &self.arm.default_gains().map(<[f64]>::to_vec))
    }

    /// One gain's values per joint (`name` one of lambda1, kd, l1, k1, k2, l2).
    fn gain<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let g = self.ctrl.gains();
        let v = g.get(name).ok_or_else(|| {
            InputError::new_err(format!(
                "unknown gain {name:?}: the gains are {}",
                GAIN_NAMES.join(", ")
            ))
        })?;
        convert::array1(py, v)
    }

    /// Sets one gain: a number for every joint or one value per joint (> 0).
    fn set_gain(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = convert::gain_values(name, value, self.arm.joints())?;
        let mut g = self.current_gains();
        if let Some(slot) = g.get_mut(name) {
            *slot = v;
        }
        self.replace_gains(&g)
    }

    /// The longest `dt` `step` accepts with the current gains, s:
    /// `1 / max_i max(l1_i, l2_i + B_i/J_i)` (the observers' forward-Euler
    /// bound; a stable loop needs a much shorter period).
    #[getter]
    fn max_dt(&self) -> f64 {
        self.ctrl.max_dt()
    }

    /// The clock, s: the time at which the next `step` samples the
    /// scenario's reference.
    #[getter]
    fn get_t(&self) -> f64 {
        self.t
    }

    /// The link-velocity observer state p1 (eq 11).
    #[getter]
    fn p1<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.ctrl.observer_states().0)
    }

    /// The actuator-velocity observer state p2 (eq 24).
    #[getter]
    fn p2<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.ctrl.observer_states().1)
    }

    /// The scenario's reference at `t` as a (5, n) array: rows q1d, q̇1d,
    /// q̈1d, q1d⁽³⁾, q1d⁽⁴⁾ (the form `reference=` takes).
    fn reference<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        let t = convert::scalar(t, "t")?;
        convert::array2(
            py,
            &self.scenario_reference(t)?.to_array(),
            self.arm.joints(),
        )
    }

    /// Starts the observers from the first measurement (link positions
    /// `q1`, actuator positions `x1`, rad), the arm assumed at rest, and
    /// sets the clock to `t`. The reference is the scenario's at `t`, or
    /// the (5, n) sample `reference`. Raises ValueError on a NaN or
    /// infinite value or a wrong length (the state is then unchanged).
    #[pyo3(signature = (q1, x1, t = 0.0, reference = None))]
    fn reset(
        &mut self,
        q1: &Bound<'_, PyAny>,
        x1: &Bound<'_, PyAny>,
        t: f64,
        reference: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let t = convert::scalar(t, "t")?;
        let (q1, x1) = (self.vector(q1, "q1")?, self.vector(x1, "x1")?);
        let r = self.reference_at(t, reference)?;
        let max_dt = self.ctrl.max_dt();
        self.ctrl
            .reset(&q1, &x1, &r.as_ref())
            .map_err(|e| refused("reset", e, max_dt))?;
        self.t = t;
        Ok(())
    }

    /// One sample: reads `q1`, `x1` (rad), returns the torque u (N·m, a
    /// numpy array, clamped to `torque_limits`) to hold for the next `dt`
    /// seconds, and advances the observers over `dt`. The reference is the
    /// scenario's at `t` (default: the clock), or the (5, n) sample
    /// `reference`; the clock becomes that time + `dt`. Raises ValueError
    /// on dt ≤ 0 or beyond `max_dt`, a NaN or infinite input, a wrong
    /// length, or a non-finite result (the state is then unchanged).
    #[pyo3(signature = (dt, q1, x1, t = None, reference = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        q1: &Bound<'py, PyAny>,
        x1: &Bound<'py, PyAny>,
        t: Option<f64>,
        reference: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = convert::scalar(t.unwrap_or(self.t), "t")?;
        let (q1, x1) = (self.vector(q1, "q1")?, self.vector(x1, "x1")?);
        let r = self.reference_at(t, reference)?;
        let mut u = vec![0.0; self.arm.joints()];
        let max_dt = self.ctrl.max_dt();
        self.ctrl
            .step(dt, &q1, &x1, &r.as_ref(), &mut u)
            .map_err(|e| refused("step", e, max_dt))?;
        self.t = t + dt;
        convert::array1(py, &u)
    }

    /// D(q1), the link inertia matrix (n×n, kg·m²).
    fn inertia<'py>(&self, py: Python<'py>, q1: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let q1 = self.vector(q1, "q1")?;
        let n = self.arm.joints();
        let mut d = vec![0.0; n * n];
        self.arm
            .inertia(&q1, &mut d)
            .map_err(|e| refused("inertia", e, 0.0))?;
        convert::matrix(py, &d, n)
    }

    /// C(q1, dq1), the Christoffel-form Coriolis matrix (n×n): the link
    /// equation's velocity term is `C(q1, dq1) @ dq1`.
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q1: &Bound<'py, PyAny>,
        dq1: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q1, dq1) = (self.vector(q1, "q1")?, self.vector(dq1, "dq1")?);
        let n = self.arm.joints();
        let mut c = vec![0.0; n * n];
        self.arm
            .coriolis(&q1, &dq1, &mut c)
            .map_err(|e| refused("coriolis", e, 0.0))?;
        convert::matrix(py, &c, n)
    }

    /// g(q1), the gravity torques (N·m).
    fn gravity<'py>(&self, py: Python<'py>, q1: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let q1 = self.vector(q1, "q1")?;
        let mut g = vec![0.0; self.arm.joints()];
        self.arm
            .gravity(&q1, &mut g)
            .map_err(|e| refused("gravity", e, 0.0))?;
        convert::array1(py, &g)
    }

    fn __repr__(&self) -> String {
        format!(
            "fj.Controller({:?}, n={}, t={})",
            self.arm.name(),
            self.arm.joints(),
            self.t
        )
    }
}
