//! The controller a sampled-data run steps, behind an object-safe trait
//! with run-time joint counts ([`SampledController`]):
//!
//! - for a model compiled into `fjctrl`, the real
//!   [`fjctrl::Controller`] (its `reset` and `step_with`; slices become
//!   arrays at the boundary, [`super::compiled`]);
//! - for any other [`Law`] (a model interpreted from its file, a test's
//!   law), [`LawController`]: the same step, [`fjctrl::step::step`], over
//!   vectors.
//!
//! The simulator adds no observer start, saturation, ṗ2 correction or
//! Euler update of its own: what it runs is what `fjctrl` ships.

use std::sync::Arc;

use crate::Gains;
use fjcore::Drive;
use fjctrl::drive::{self, Compensation, DelayedSettings, DriveModel, TorqueHistory};
use fjctrl::step::{self, StepOptions, StepSettings, Stepped};
use fjctrl::{ObserverTorque, StepError};

use super::{Inputs, Law, Output, Plant, Sample, SimModel};

/// How the simulator sets a controller up.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// The law's gains.
    pub gains: Gains,
    /// Per-joint torque limits (|u_i| ≤ limit_i), if any.
    pub torque_limits: Option<Vec<f64>>,
    /// What drives the actuator observer on a clipped joint
    /// ([`ObserverTorque::Applied`] is what the controller ships with; the
    /// others are comparisons).
    pub observer_torque: ObserverTorque,
    /// The drive the controller assumes ([`fjctrl::Controller::drive`]);
    /// `None`: an ideal one (no delay, no friction).
    pub drive: Option<Drive<Vec<f64>>>,
    /// What a step does about the drive.
    pub compensation: Compensation,
}

impl ControllerSettings {
    /// `gains` with no torque limit, the shipped observer feed, an ideal
    /// drive and the default compensation.
    pub fn new(gains: Gains) -> Self {
        ControllerSettings {
            gains,
            torque_limits: None,
            observer_torque: ObserverTorque::Applied,
            drive: None,
            compensation: Compensation::default(),
        }
    }
}

/// A sampled-data controller with run-time joint count: observer states
/// p1, p2, started from a first measurement and stepped at each sample.
///
/// The simulator steps it with any period, also beyond the observers'
/// forward-Euler bound (`fjctrl::Controller::max_dt`, which the real-time
/// `step` refuses), to show how a loop sampled too slowly diverges.
pub trait SampledController {
    /// Number of joints.
    fn n(&self) -> usize;
    /// Starts the observers from the first measurement
    /// ([`fjctrl::step::observer_start`]).
    ///
    /// # Errors
    /// A non-finite measurement or reference.
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &Sample) -> Result<(), StepError>;
    /// One sample: the torque to hold over the next `dt` s into `u`, and
    /// the observers advanced; true when a torque limit clipped.
    ///
    /// # Errors
    /// As [`fjctrl::step::step`]; the state is then unchanged.
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &Sample,
        u: &mut [f64],
    ) -> Result<bool, StepError>;
    /// The observer states (p1, p2).
    fn observer_states(&self) -> (&[f64], &[f64]);
    /// Sets the observer states (finite-difference velocities are fed to
    /// the law this way; linearisations start from a given state).
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]);
    /// The torques sent in the last `fjctrl::drive::MAX_DELAY` steps,
    /// newest first (`MAX_DELAY · n` values).
    fn torque_history(&self) -> &[f64];
    /// Sets the torques sent before (linearisations of a delayed loop); a
    /// slice of another length is ignored.
    fn set_torque_history(&mut self, torques: &[f64]);
    /// The law's outputs at the current observer states, before any limit
    /// and without stepping (to say which output of a refused step was not
    /// finite).
    fn output(&self, q1: &[f64], x1: &[f64], r: &Sample) -> Output;
}

/// The controller of `model`: its compiled `fjctrl::Controller` when the
/// law is compiled in, else a [`LawController`] on its law.
pub fn for_model<'a>(
    model: &'a SimModel,
    settings: &ControllerSettings,
) -> Box<dyn SampledController + 'a> {
    match model.law.controller(settings) {
        Some(c) => c,
        None => Box::new(LawController::new(Arc::clone(&model.law), settings)),
    }
}

/// Fills the reference part of `x` from the sample `r`, without
/// allocating (NaN where `r` is short, which the step refuses).
pub(crate) fn set_reference(x: &mut Inputs, r: &Sample) {
    let parts = [
        &mut x.q1d,
        &mut x.q1d_dot,
        &mut x.q1d_ddot,
        &mut x.q1d_d3,
        &mut x.q1d_d4,
    ];
    for (dst, src) in parts.into_iter().zip(r.as_ref::<[f64]>().to_array()) {
        copy_padded(dst, src);
    }
}

/// Law inputs of n joints, all zero.
pub(crate) fn zero_inputs(n: usize) -> Inputs {
    Inputs::default().map(|_: Vec<f64>| vec![0.0; n])
}

/// Any [`Law`] stepped by [`fjctrl::step::step`]: the sampled-data
/// controller of a model that is not compiled in. It is also an
/// [`fjctrl::dynamic::ArmController`] (`crate::law_arm`), so the C ABI and
/// the Python module can step a model interpreted from its file through
/// the same interface as a compiled one.
pub struct LawController {
    pub(crate) law: Arc<dyn Law>,
    pub(crate) gains: Gains,
    pub(crate) torque_limits: Option<Vec<f64>>,
    pub(crate) observer_torque: ObserverTorque,
    pub(crate) drive: Drive<Vec<f64>>,
    pub(crate) compensation: Compensation,
    pub(crate) history: TorqueHistory<Vec<f64>>,
    scratch: Vec<f64>,
    link: PlantLink,
    /// B of the law's own plant (0 without one), for [`Self::max_dt`].
    actuator_damping: Vec<f64>,
    pub(crate) p1: Vec<f64>,
    pub(crate) p2: Vec<f64>,
    inputs: Inputs,
}

/// Eq 1 of a [`Plant`] as a delayed step's prediction integrates it: D's
/// factor (in `d`) and `h = C q̇1 + g` (in `g`) at the prediction's start;
/// without a plant (a law that gives none) every prediction fails.
struct PlantLink {
    plant: Option<Arc<dyn Plant>>,
    d: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
}

impl drive::LinkDynamics for PlantLink {
    fn freeze(&mut self, q1: &[f64], dq1: &[f64], diag: &mut [f64]) -> bool {
        let Some(p) = &self.plant else {
            return false;
        };
        let n = q1.len();
        p.inertia(q1, &mut self.d);
        p.coriolis(q1, dq1, &mut self.c);
        p.gravity(q1, &mut self.g);
        for i in 0..n {
            self.g[i] += (0..n).map(|j| self.c[i * n + j] * dq1[j]).sum::<f64>();
            if let Some(d) = diag.get_mut(i) {
                *d = self.d[i * n + i];
            }
        }
        self.g.iter().all(|v| v.is_finite()) && drive::cholesky_factor(&mut self.d, n)
    }
    fn frozen_accel(&self, f: &[f64], ddq1: &mut [f64]) {
        for ((a, f), h) in ddq1.iter_mut().zip(f).zip(&self.g) {
            *a = f - h;
        }
        drive::cholesky_apply(&self.d, ddq1);
    }
}

impl LawController {
    /// `law` with `settings`, observer states zero.
    pub fn new(law: Arc<dyn Law>, settings: &ControllerSettings) -> Self {
        let n = law.n();
        let plant = law.model_plant();
        let actuator_damping = plant
            .as_ref()
            .map_or_else(|| vec![0.0; n], |p| p.actuator_damping().to_vec());
        LawController {
            actuator_damping,
            law,
            gains: settings.gains.clone(),
            torque_limits: settings.torque_limits.clone(),
            observer_torque: settings.observer_torque,
            drive: settings
                .drive
                .clone()
                .unwrap_or_else(|| super::drive::ideal(n)),
            compensation: settings.compensation,
            history: TorqueHistory {
                torques: vec![0.0; drive::MAX_DELAY * n],
            },
            scratch: vec![0.0; drive::SCRATCH_PER_JOINT * n],
            link: PlantLink {
                plant,
                d: vec![0.0; n * n],
                c: vec![0.0; n * n],
                g: vec![0.0; n],
            },
            p1: vec![0.0; n],
            p2: vec![0.0; n],
            inputs: zero_inputs(n),
        }
    }

    /// The law's inputs from the measurements, the observer states and the
    /// reference (an entry missing for some joint reads NaN, which the
    /// step refuses).
    pub(crate) fn set_inputs(&mut self, q1: &[f64], x1: &[f64], r: &Sample) {
        let x = &mut self.inputs;
        copy_padded(&mut x.q1, q1);
        copy_padded(&mut x.x1, x1);
        x.p1.clone_from(&self.p1);
        x.p2.clone_from(&self.p2);
        set_reference(x, r);
    }

    /// The longest `dt` a real-time step accepts with the current gains
    /// ([`step::max_dt`]; B from the law's own plant, 0 without one).
    pub(crate) fn max_dt(&self) -> f64 {
        step::max_dt(
            &self.gains,
            self.law.actuator_inertia(),
            &self.actuator_damping,
        )
    }

    /// One step from the inputs [`LawController::set_inputs`] wrote: the
    /// one sampled-data step of `fjctrl` ([`step::step`], or
    /// [`drive::delayed_step`] with a loop delay) with this law plugged
    /// in, as `fjctrl::Controller::step_with` runs it for compiled code.
    /// On error nothing changes.
    pub(crate) fn step_inputs(
        &mut self,
        dt: f64,
        options: StepOptions,
    ) -> Result<Stepped<Vec<f64>>, StepError> {
        let max_dt = (!options.allow_long_steps).then(|| self.max_dt());
        let (law, gains) = (&*self.law, &self.gains);
        let s = if drive::loop_delay(&self.drive) == 0.0 {
            let settings = StepSettings {
                dt,
                max_dt,
                torque_limits: self.torque_limits.as_deref(),
                actuator_inertia: law.actuator_inertia(),
                observer_torque: options.observer_torque,
            };
            let (d, feedforward) = (&self.drive, self.compensation.friction_feedforward);
            step::step(&settings, &self.inputs, &mut self.p1, &mut self.p2, |x| {
                let mut out = law.control(x, gains);
                if feedforward {
                    for (i, u) in out.u.iter_mut().enumerate() {
                        let x2_hat = x.p2[i] + gains.l2[i] * x.x1[i];
                        *u += drive::coulomb(d.motor_coulomb[i], x2_hat, d.friction_velocity);
                    }
                }
                out
            })?
        } else {
            let Some(plant) = law.model_plant() else {
                return Err(StepError::PredictionFailed);
            };
            let drive_ref = self.drive.as_ref::<[f64]>();
            let settings = DelayedSettings {
                dt,
                max_dt,
                torque_limits: self.torque_limits.as_deref(),
                model: DriveModel {
                    stiffness: plant.stiffness(),
                    actuator_inertia: law.actuator_inertia(),
                    actuator_damping: plant.actuator_damping(),
                    drive: &drive_ref,
                },
                compensation: self.compensation,
            };
            let x = self.inputs.as_ref::<[f64]>();
            let mut inputs = zero_inputs(law.n());
            let (mut p1, mut p2, mut history) =
                (self.p1.clone(), self.p2.clone(), self.history.clone());
            let s = drive::delayed_step(
                &settings,
                gains,
                &x,
                &mut p1,
                &mut p2,
                &mut history,
                &mut self.scratch,
                &mut self.link,
                |x| {
                    for (dst, src) in inputs_parts(&mut inputs).into_iter().zip(x.fields()) {
                        dst.copy_from_slice(src.1);
                    }
                    law.control(&inputs, gains)
                },
            )?;
            (self.p1, self.p2, self.history) = (p1, p2, history);
            s
        };
        Ok(s)
    }
}

/// Every part of `x`, in [`fjcore::INPUT_NAMES`] order, to write.
fn inputs_parts(x: &mut Inputs) -> [&mut Vec<f64>; 9] {
    [
        &mut x.q1,
        &mut x.x1,
        &mut x.p1,
        &mut x.p2,
        &mut x.q1d,
        &mut x.q1d_dot,
        &mut x.q1d_ddot,
        &mut x.q1d_d3,
        &mut x.q1d_d4,
    ]
}

/// `src` copied into `dst` (same length), NaN where `src` is short.
fn copy_padded(dst: &mut [f64], src: &[f64]) {
    for (i, d) in dst.iter_mut().enumerate() {
        *d = src.get(i).copied().unwrap_or(f64::NAN);
    }
}

impl SampledController for LawController {
    fn n(&self) -> usize {
        self.law.n()
    }

    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &Sample) -> Result<(), StepError> {
        self.set_inputs(q1, x1, r);
        step::check_inputs(&self.inputs)?;
        let x = &self.inputs;
        step::observer_start(
            &self.gains,
            &x.q1,
            &x.x1,
            &x.q1d,
            &x.q1d_dot,
            &mut self.p1,
            &mut self.p2,
        );
        self.history.clear();
        Ok(())
    }

    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &Sample,
        u: &mut [f64],
    ) -> Result<bool, StepError> {
        self.set_inputs(q1, x1, r);
        let options = StepOptions {
            observer_torque: self.observer_torque,
            allow_long_steps: true,
        };
        let s = self.step_inputs(dt, options)?;
        for (u, a) in u.iter_mut().zip(&s.output.u) {
            *u = *a;
        }
        Ok(s.clipped)
    }

    fn observer_states(&self) -> (&[f64], &[f64]) {
        (&self.p1, &self.p2)
    }

    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) {
        for (p, v) in self.p1.iter_mut().zip(p1) {
            *p = *v;
        }
        for (p, v) in self.p2.iter_mut().zip(p2) {
            *p = *v;
        }
    }

    fn torque_history(&self) -> &[f64] {
        &self.history.torques
    }

    fn set_torque_history(&mut self, torques: &[f64]) {
        if torques.len() == self.history.torques.len() {
            self.history.torques.copy_from_slice(torques);
        }
    }

    fn output(&self, q1: &[f64], x1: &[f64], r: &Sample) -> Output {
        let mut x = Inputs {
            q1: q1.to_vec(),
            x1: x1.to_vec(),
            p1: self.p1.clone(),
            p2: self.p2.clone(),
            ..zero_inputs(self.law.n())
        };
        set_reference(&mut x, r);
        self.law.control(&x, &self.gains)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compiled;

    /// The run-time-n step over a law gives the compiled controller's
    /// numbers exactly: two_link clipped on both joints, with each feed of
    /// the actuator observer, also for a period beyond the Euler bound.
    #[test]
    fn a_law_steps_exactly_like_its_compiled_controller() {
        let m = compiled::model("two_link").expect("two_link is compiled in");
        for observer_torque in [
            ObserverTorque::Applied,
            ObserverTorque::AppliedKeepingV,
            ObserverTorque::Commanded,
        ] {
            let settings = ControllerSettings {
                torque_limits: Some(vec![100.0, 50.0]),
                observer_torque,
                ..ControllerSettings::new(m.gains.clone())
            };
            assert!(m.law.controller(&settings).is_some());
            let mut a = for_model(&m, &settings);
            let mut b = LawController::new(Arc::clone(&m.law), &settings);
            let r0 = m.reference(0.0);
            a.reset(&m.scenario.q1, &m.scenario.x1, &r0).unwrap();
            b.reset(&m.scenario.q1, &m.scenario.x1, &r0).unwrap();
            assert_eq!(a.observer_states(), b.observer_states());
            let (mut ua, mut ub) = (vec![0.0; 2], vec![0.0; 2]);
            for (k, dt) in [1e-3, 1e-3, 1e-3, 0.02].into_iter().enumerate() {
                let r = m.reference(k as f64 * 1e-3);
                let q1 = [0.5 + 0.01 * k as f64, 0.5];
                let x1 = [0.5, 0.5 - 0.01 * k as f64];
                let clipped_a = a.step(dt, &q1, &x1, &r, &mut ua).unwrap();
                let clipped_b = b.step(dt, &q1, &x1, &r, &mut ub).unwrap();
                assert!(clipped_a, "{observer_torque:?}, sample {k}");
                assert_eq!((clipped_a, &ua), (clipped_b, &ub));
                assert_eq!(a.observer_states(), b.observer_states());
            }
            assert_eq!(
                a.output(&[0.5; 2], &[0.5; 2], &r0),
                b.output(&[0.5; 2], &[0.5; 2], &r0)
            );
        }
    }
}
