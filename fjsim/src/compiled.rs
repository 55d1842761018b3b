//! Models compiled into `fjctrl` (one per `models/*.toml` at build time),
//! reached through [`fjctrl::dynamic`], as [`SimModel`]s whose sampled-data
//! runs step the model's own `fjctrl::Controller`.

use fjctrl::dynamic::{self, Arm, ArmController};
use fjctrl::{StepError, StepOptions};

use super::controller::{ControllerSettings, SampledController};
use super::{Gains, Inputs, Law, Output, Plant, Sample, Scenario, SimModel};

/// A refusal of [`fjctrl::dynamic`] as the simulator reports it. The
/// simulator hands over slices of the model's joint count, so a length
/// error cannot happen; were it to, it reads as a measurement the
/// controller refuses.
fn step_error(e: dynamic::Error) -> StepError {
    match e {
        dynamic::Error::Step(e) => e,
        dynamic::Error::Length { .. } | dynamic::Error::BadGain => StepError::NonFiniteMeasurement,
    }
}

/// Law outputs of n joints, all NaN (what a refused evaluation gives).
fn nan_output(n: usize) -> Output {
    Output::default().map(|_: Vec<f64>| vec![f64::NAN; n])
}

/// The plant functions of a compiled model: its D, C, g and K, J, B.
struct CompiledPlant(&'static dyn Arm);

impl Plant for CompiledPlant {
    fn n(&self) -> usize {
        self.0.joints()
    }
    fn inertia(&self, q: &[f64], out: &mut [f64]) {
        if self.0.inertia(q, out).is_err() {
            out.fill(f64::NAN);
        }
    }
    fn coriolis(&self, q: &[f64], w: &[f64], out: &mut [f64]) {
        if self.0.coriolis(q, w, out).is_err() {
            out.fill(f64::NAN);
        }
    }
    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        if self.0.gravity(q, out).is_err() {
            out.fill(f64::NAN);
        }
    }
    fn stiffness(&self) -> &[f64] {
        self.0.stiffness()
    }
    fn actuator_inertia(&self) -> &[f64] {
        self.0.actuator_inertia()
    }
    fn actuator_damping(&self) -> &[f64] {
        self.0.actuator_damping()
    }
}

/// The fast control path of a compiled model.
struct CompiledLaw(&'static dyn Arm);

impl Law for CompiledLaw {
    fn n(&self) -> usize {
        self.0.joints()
    }
    fn control(&self, x: &Inputs, gains: &Gains) -> Output {
        let mut out = nan_output(self.n());
        if self
            .0
            .control(&x.as_ref(), &gains.as_ref(), &mut out.as_mut())
            .is_err()
        {
            return nan_output(self.n());
        }
        out
    }
    fn actuator_inertia(&self) -> &[f64] {
        self.0.actuator_inertia()
    }
    fn model_plant(&self) -> Option<std::sync::Arc<dyn Plant>> {
        Some(std::sync::Arc::new(CompiledPlant(self.0)))
    }
    /// The model's own controller; `None` (the law stepped by a
    /// `LawController`, to the same numbers) for gains or limits it
    /// refuses, so that the step reports them as it would.
    fn controller(&self, settings: &ControllerSettings) -> Option<Box<dyn SampledController>> {
        let mut ctrl = self.0.controller(Some(&settings.gains.as_ref())).ok()?;
        ctrl.set_torque_limits(settings.torque_limits.as_deref())
            .ok()?;
        if let Some(d) = &settings.drive {
            ctrl.set_drive(&d.as_ref()).ok()?;
        }
        ctrl.set_compensation(settings.compensation);
        let n = self.n();
        Some(Box::new(Compiled {
            ctrl,
            options: StepOptions {
                observer_torque: settings.observer_torque,
                allow_long_steps: true,
            },
            out: nan_output(n),
        }))
    }
}

/// A compiled model's controller behind [`SampledController`], with the
/// options the simulator steps it with (any period, and the comparison
/// feeds of the actuator observer) and the outputs of its last step.
struct Compiled {
    ctrl: Box<dyn ArmController>,
    options: StepOptions,
    out: Output,
}

impl SampledController for Compiled {
    fn n(&self) -> usize {
        self.ctrl.joints()
    }
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &Sample) -> Result<(), StepError> {
        self.ctrl.reset(q1, x1, &r.as_ref()).map_err(step_error)
    }
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &Sample,
        u: &mut [f64],
    ) -> Result<bool, StepError> {
        let clipped = self
            .ctrl
            .step_with(
                dt,
                q1,
                x1,
                &r.as_ref(),
                self.options,
                &mut self.out.as_mut(),
            )
            .map_err(step_error)?;
        for (u, a) in u.iter_mut().zip(&self.out.u) {
            *u = *a;
        }
        Ok(clipped)
    }
    fn observer_states(&self) -> (&[f64], &[f64]) {
        self.ctrl.observer_states()
    }
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) {
        // The simulator passes states of the model's joint count; any
        // other length leaves the states as they are.
        let _ = self.ctrl.set_observer_states(p1, p2);
    }
    fn torque_history(&self) -> &[f64] {
        self.ctrl.torque_history()
    }
    fn set_torque_history(&mut self, torques: &[f64]) {
        // As set_observer_states: another length changes nothing.
        let _ = self.ctrl.set_torque_history(torques);
    }
    fn output(&self, q1: &[f64], x1: &[f64], r: &Sample) -> Output {
        let mut out = nan_output(self.n());
        if self
            .ctrl
            .derivative(q1, x1, &r.as_ref(), &mut out.as_mut())
            .is_err()
        {
            return nan_output(self.n());
        }
        out
    }
}

/// The compiled model of that name, if `fjctrl` was built with it.
pub fn model(name: &str) -> Option<SimModel> {
    let arm = dynamic::arm(name)?;
    let s = arm.scenario();
    Some(SimModel {
        name: arm.name().to_string(),
        plant: std::sync::Arc::new(CompiledPlant(arm)),
        law: std::sync::Arc::new(CompiledLaw(arm)),
        gains: arm.default_gains().map(<[f64]>::to_vec),
        scenario: Scenario {
            duration: s.duration,
            q1: s.q1.to_vec(),
            dq1: s.dq1.to_vec(),
            x1: s.x1.to_vec(),
            x2: s.x2.to_vec(),
            reference: s.reference.to_vec(),
        },
        torque_limits: arm.torque_limits().map(<[f64]>::to_vec),
        drive: arm.drive().map(|d| d.map(<[f64]>::to_vec)),
        waypoints: crate::waypoints::WaypointReference::of_scenario(
            arm.joints(),
            arm.waypoints().map(|w| w.map(<[f64]>::to_vec)),
        ),
        set_points: None,
        interpreted: false,
    })
}

/// Names of the compiled models.
pub fn names() -> &'static [&'static str] {
    dynamic::names()
}
