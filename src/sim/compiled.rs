//! Models compiled into `fjctrl` (one per `models/*.toml` at build time),
//! as [`SimModel`]s whose sampled-data runs step the model's own
//! [`fjctrl::Controller`].

use fjctrl::reference::{JointSample, ReferenceSample};
use fjctrl::{ArmModel, Controller, LawInputs, StepError, StepOptions};

use super::controller::{ControllerSettings, SampledController};
use super::{Gains, Inputs, Law, Output, Plant, Scenario, SimModel};

/// The plant functions of a compiled model with joint count `N`. The
/// marker is `fn() -> M`, which is `Send + Sync` whatever `M` is, so the
/// plant can be shared across the threads of a sweep or a tune.
struct CompiledPlant<M: ArmModel<N>, const N: usize>(std::marker::PhantomData<fn() -> M>);

fn arr<const N: usize>(v: &[f64]) -> [f64; N] {
    std::array::from_fn(|i| v.get(i).copied().unwrap_or(f64::NAN))
}

/// The gains as the controller's arrays (NaN for a missing joint).
fn gains<const N: usize>(g: &Gains) -> fjctrl::Gains<f64, N> {
    fjcore::Gains::from_array(g.as_ref::<[f64]>().to_array().map(arr::<N>))
}

impl<M: ArmModel<N>, const N: usize> Plant for CompiledPlant<M, N> {
    fn n(&self) -> usize {
        N
    }
    fn inertia(&self, q: &[f64], out: &mut [f64]) {
        let d = M::inertia(&arr::<N>(q));
        out.copy_from_slice(d.as_flattened());
    }
    fn coriolis(&self, q: &[f64], w: &[f64], out: &mut [f64]) {
        let c = M::coriolis(&arr::<N>(q), &arr::<N>(w));
        out.copy_from_slice(c.as_flattened());
    }
    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&M::gravity(&arr::<N>(q)));
    }
    fn stiffness(&self) -> &[f64] {
        &M::STIFFNESS
    }
    fn actuator_inertia(&self) -> &[f64] {
        &M::ACTUATOR_INERTIA
    }
    fn actuator_damping(&self) -> &[f64] {
        &M::ACTUATOR_DAMPING
    }
}

/// The fast control path of a compiled model.
struct CompiledLaw<M: ArmModel<N>, const N: usize> {
    actuator_inertia: Vec<f64>,
    model: std::marker::PhantomData<fn() -> M>,
}

impl<M: ArmModel<N> + 'static, const N: usize> Law for CompiledLaw<M, N> {
    fn n(&self) -> usize {
        N
    }
    fn control(&self, x: &Inputs, gains: &Gains) -> Output {
        let o = M::control(&law_inputs(x), &self::gains(gains));
        Output {
            u: o.u.to_vec(),
            p1_dot: o.p1_dot.to_vec(),
            p2_dot: o.p2_dot.to_vec(),
            v: o.v.to_vec(),
        }
    }
    fn actuator_inertia(&self) -> &[f64] {
        &self.actuator_inertia
    }
    fn controller(&self, settings: &ControllerSettings) -> Option<Box<dyn SampledController>> {
        let mut ctrl = Controller::<M, N>::new(gains(&settings.gains));
        ctrl.torque_limits = settings.torque_limits.as_deref().map(arr::<N>);
        Some(Box::new(Compiled {
            ctrl,
            options: StepOptions {
                observer_torque: settings.observer_torque,
                allow_long_steps: true,
            },
        }))
    }
}

/// A compiled model's [`Controller`] behind [`SampledController`], with
/// the options the simulator steps it with (any period, and the
/// comparison feeds of the actuator observer).
struct Compiled<M: ArmModel<N>, const N: usize> {
    ctrl: Controller<M, N>,
    options: StepOptions,
}

/// The reference samples as the controller's arrays (NaN for a missing
/// joint, which the controller refuses).
fn reference<const N: usize>(r: &[JointSample]) -> ReferenceSample<N> {
    let at = |i: usize, f: fn(&JointSample) -> f64| r.get(i).map_or(f64::NAN, f);
    ReferenceSample {
        q1d: std::array::from_fn(|i| at(i, |s| s.q)),
        q1d_dot: std::array::from_fn(|i| at(i, |s| s.dq)),
        q1d_ddot: std::array::from_fn(|i| at(i, |s| s.ddq)),
        q1d_d3: std::array::from_fn(|i| at(i, |s| s.d3q)),
        q1d_d4: std::array::from_fn(|i| at(i, |s| s.d4q)),
    }
}

impl<M: ArmModel<N>, const N: usize> SampledController for Compiled<M, N> {
    fn n(&self) -> usize {
        N
    }
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &[JointSample]) -> Result<(), StepError> {
        self.ctrl.reset(&arr(q1), &arr(x1), &reference(r))
    }
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &[JointSample],
        u: &mut [f64],
    ) -> Result<bool, StepError> {
        let s = self
            .ctrl
            .step_with(dt, &arr(q1), &arr(x1), &reference(r), self.options)?;
        for (u, a) in u.iter_mut().zip(&s.output.u) {
            *u = *a;
        }
        Ok(s.clipped)
    }
    fn observer_states(&self) -> (&[f64], &[f64]) {
        (&self.ctrl.p1, &self.ctrl.p2)
    }
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) {
        for (p, v) in self.ctrl.p1.iter_mut().zip(p1) {
            *p = *v;
        }
        for (p, v) in self.ctrl.p2.iter_mut().zip(p2) {
            *p = *v;
        }
    }
    fn output(&self, q1: &[f64], x1: &[f64], r: &[JointSample]) -> Output {
        let o = self.ctrl.derivative(&arr(q1), &arr(x1), &reference(r));
        Output {
            u: o.u.to_vec(),
            p1_dot: o.p1_dot.to_vec(),
            p2_dot: o.p2_dot.to_vec(),
            v: o.v.to_vec(),
        }
    }
}

fn law_inputs<const N: usize>(x: &Inputs) -> LawInputs<f64, N> {
    LawInputs {
        q1: arr(&x.q1),
        x1: arr(&x.x1),
        p1: arr(&x.p1),
        p2: arr(&x.p2),
        q1d: arr(&x.q1d),
        q1d_dot: arr(&x.q1d_dot),
        q1d_ddot: arr(&x.q1d_ddot),
        q1d_d3: arr(&x.q1d_d3),
        q1d_d4: arr(&x.q1d_d4),
    }
}

macro_rules! compiled_model {
    ($name:ident, $wanted:expr, $found:ident) => {
        if $wanted == stringify!($name) {
            use fjctrl::models::$name as m;
            let s = m::SCENARIO;
            $found = Some(SimModel {
                name: m::NAME.to_string(),
                plant: std::sync::Arc::new(CompiledPlant::<m::Model, { m::N }>(
                    std::marker::PhantomData,
                )),
                law: std::sync::Arc::new(CompiledLaw::<m::Model, { m::N }> {
                    actuator_inertia: m::ACTUATOR_INERTIA.to_vec(),
                    model: std::marker::PhantomData,
                }),
                gains: m::DEFAULT_GAINS.map(|g| g.to_vec()),
                scenario: Scenario {
                    duration: s.duration,
                    q1: s.q1.to_vec(),
                    dq1: s.dq1.to_vec(),
                    x1: s.x1.to_vec(),
                    x2: s.x2.to_vec(),
                    reference: s.reference.joints.to_vec(),
                },
                torque_limits: m::TORQUE_LIMITS.map(|t| t.to_vec()),
                interpreted: false,
            });
        }
    };
}

/// The compiled model of that name, if `fjctrl` was built with it.
pub fn model(name: &str) -> Option<SimModel> {
    let mut found: Option<SimModel> = None;
    macro_rules! each {
        ($m:ident) => {
            compiled_model!($m, name, found);
        };
    }
    fjctrl::for_each_model!(each);
    found
}

/// Names of the compiled models.
pub fn names() -> &'static [&'static str] {
    fjctrl::models::MODEL_NAMES
}
