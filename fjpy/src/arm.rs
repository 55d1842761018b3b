//! One object-safe view of every model compiled into `fjctrl`: its
//! constants and dynamics, and its [`fjctrl::Controller`] over slices.
//!
//! The Python class needs one concrete type whatever the model's joint
//! count `N`, so [`Arm`] erases `N` behind slices and `Vec`s, and
//! [`by_name`] builds the controller of a model from its name with
//! `fjctrl::for_each_model!`: a model file added to `models/` is compiled
//! into `fjctrl` and found here without any list of names to edit.
//!
//! The slices a caller passes are checked for length by the Python layer
//! first; what reaches here has the model's `N` entries (a shorter slice
//! would be padded with NaN, which the controller refuses).

use fjcore::{Gains, JointReference, Scenario};
use fjctrl::reference::ReferenceSample;
use fjctrl::{ArmModel, Controller, StepError};

/// A reference sample as five per-joint vectors, in the law's order:
/// q1d, q̇1d, q̈1d, q1d⁽³⁾, q1d⁽⁴⁾.
pub type Reference = [Vec<f64>; 5];

/// A compiled model's constants, dynamics and controller, with the joint
/// count erased.
pub trait Arm: Send + Sync {
    /// The model's name.
    fn name(&self) -> &'static str;
    /// Number of joints.
    fn n(&self) -> usize;
    /// K, the joint stiffness diagonal.
    fn stiffness(&self) -> &'static [f64];
    /// J, the actuator inertia diagonal.
    fn actuator_inertia(&self) -> &'static [f64];
    /// B, the actuator damping diagonal.
    fn actuator_damping(&self) -> &'static [f64];
    /// The model file's position limits (lower, upper) per joint.
    fn position_limits(&self) -> Option<Vec<(f64, f64)>>;
    /// The model file's `[limits] torque`.
    fn model_torque_limits(&self) -> Option<Vec<f64>>;
    /// The model file's scenario.
    fn scenario(&self) -> Scenario<Vec<f64>, Vec<JointReference>>;
    /// The model file's gains.
    fn default_gains(&self) -> Gains<Vec<f64>>;
    /// The gains in use.
    fn gains(&self) -> Gains<Vec<f64>>;
    /// Replaces the gains (the caller has checked them).
    fn set_gains(&mut self, gains: &Gains<Vec<f64>>);
    /// The torque limits in use.
    fn torque_limits(&self) -> Option<Vec<f64>>;
    /// Replaces the torque limits (the caller has checked them).
    fn set_torque_limits(&mut self, limits: Option<&[f64]>);
    /// The observer states p1, p2.
    fn observer_states(&self) -> (Vec<f64>, Vec<f64>);
    /// [`Controller::max_dt`].
    fn max_dt(&self) -> f64;
    /// The scenario's reference at `t`.
    fn reference(&self, t: f64) -> Reference;
    /// [`Controller::reset`].
    ///
    /// # Errors
    /// As [`Controller::reset`].
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &Reference) -> Result<(), StepError>;
    /// [`Controller::step`]: the torque applied until the next sample.
    ///
    /// # Errors
    /// As [`Controller::step`].
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &Reference,
    ) -> Result<Vec<f64>, StepError>;
    /// D(q1), row-major.
    fn inertia(&self, q1: &[f64]) -> Vec<f64>;
    /// C(q1, q̇1), row-major (Christoffel form).
    fn coriolis(&self, q1: &[f64], dq1: &[f64]) -> Vec<f64>;
    /// g(q1).
    fn gravity(&self, q1: &[f64]) -> Vec<f64>;
}

/// `v` as `[f64; N]`, NaN where `v` is short.
fn arr<const N: usize>(v: &[f64]) -> [f64; N] {
    std::array::from_fn(|i| v.get(i).copied().unwrap_or(f64::NAN))
}

fn sample<const N: usize>(r: &Reference) -> ReferenceSample<[f64; N]> {
    ReferenceSample {
        q1d: arr(&r[0]),
        q1d_dot: arr(&r[1]),
        q1d_ddot: arr(&r[2]),
        q1d_d3: arr(&r[3]),
        q1d_d4: arr(&r[4]),
    }
}

/// The model `M`'s own [`Controller`].
struct Compiled<M: ArmModel<N>, const N: usize>(Controller<M, N>);

impl<M: ArmModel<N> + Send + Sync, const N: usize> Arm for Compiled<M, N> {
    fn name(&self) -> &'static str {
        M::NAME
    }
    fn n(&self) -> usize {
        N
    }
    fn stiffness(&self) -> &'static [f64] {
        &M::STIFFNESS
    }
    fn actuator_inertia(&self) -> &'static [f64] {
        &M::ACTUATOR_INERTIA
    }
    fn actuator_damping(&self) -> &'static [f64] {
        &M::ACTUATOR_DAMPING
    }
    fn position_limits(&self) -> Option<Vec<(f64, f64)>> {
        M::LIMITS.map(|l| l.to_vec())
    }
    fn model_torque_limits(&self) -> Option<Vec<f64>> {
        M::TORQUE_LIMITS.map(|l| l.to_vec())
    }
    fn scenario(&self) -> Scenario<Vec<f64>, Vec<JointReference>> {
        let s = M::SCENARIO;
        Scenario {
            duration: s.duration,
            q1: s.q1.to_vec(),
            dq1: s.dq1.to_vec(),
            x1: s.x1.to_vec(),
            x2: s.x2.to_vec(),
            reference: s.reference.joints.to_vec(),
        }
    }
    fn default_gains(&self) -> Gains<Vec<f64>> {
        M::DEFAULT_GAINS.map(|g| g.to_vec())
    }
    fn gains(&self) -> Gains<Vec<f64>> {
        self.0.gains.map(|g| g.to_vec())
    }
    fn set_gains(&mut self, gains: &Gains<Vec<f64>>) {
        self.0.gains = gains.clone().map(|g| arr(&g));
    }
    fn torque_limits(&self) -> Option<Vec<f64>> {
        self.0.torque_limits.map(|l| l.to_vec())
    }
    fn set_torque_limits(&mut self, limits: Option<&[f64]>) {
        self.0.torque_limits = limits.map(arr);
    }
    fn observer_states(&self) -> (Vec<f64>, Vec<f64>) {
        (self.0.p1.to_vec(), self.0.p2.to_vec())
    }
    fn max_dt(&self) -> f64 {
        self.0.max_dt()
    }
    fn reference(&self, t: f64) -> Reference {
        let s = M::SCENARIO.reference.sample(t);
        [s.q1d, s.q1d_dot, s.q1d_ddot, s.q1d_d3, s.q1d_d4].map(|v| v.to_vec())
    }
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &Reference) -> Result<(), StepError> {
        self.0.reset(&arr(q1), &arr(x1), &sample(r))
    }
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &Reference,
    ) -> Result<Vec<f64>, StepError> {
        self.0
            .step(dt, &arr(q1), &arr(x1), &sample(r))
            .map(|u| u.to_vec())
    }
    fn inertia(&self, q1: &[f64]) -> Vec<f64> {
        M::inertia(&arr::<N>(q1)).as_flattened().to_vec()
    }
    fn coriolis(&self, q1: &[f64], dq1: &[f64]) -> Vec<f64> {
        M::coriolis(&arr::<N>(q1), &arr::<N>(dq1))
            .as_flattened()
            .to_vec()
    }
    fn gravity(&self, q1: &[f64]) -> Vec<f64> {
        M::gravity(&arr::<N>(q1)).to_vec()
    }
}

/// The controller of the compiled model `name` with the model file's
/// gains and torque limits, or `None` when no model of that name is
/// compiled in.
pub fn by_name(name: &str) -> Option<Box<dyn Arm>> {
    macro_rules! each {
        ($m:ident) => {
            if name == stringify!($m) {
                use fjctrl::models::$m as m;
                return Some(Box::new(Compiled(
                    Controller::<m::Model, { m::N }>::with_default_gains(),
                )));
            }
        };
    }
    fjctrl::for_each_model!(each);
    None
}

/// The names of the compiled models, in `fjctrl`'s order.
pub fn names() -> &'static [&'static str] {
    fjctrl::models::MODEL_NAMES
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_compiled_model_is_found_by_its_name() {
        assert!(!names().is_empty());
        for name in names() {
            let arm = by_name(name).expect("a compiled model");
            assert_eq!(arm.name(), *name);
            assert_eq!(arm.stiffness().len(), arm.n());
        }
        assert!(by_name("no_such_model").is_none());
    }

    #[test]
    fn a_step_equals_the_controller_stepped_directly() {
        use fjctrl::models::two_link as m;
        let mut direct = Controller::<m::Model, { m::N }>::with_default_gains();
        let mut arm = by_name("two_link").expect("two_link is compiled in");
        let (q1, x1) = ([0.5, 0.5], [0.5, 0.5]);
        let r0 = m::SCENARIO.reference.sample(0.0);
        direct.reset(&q1, &x1, &r0).expect("finite start");
        arm.reset(&q1, &x1, &arm.reference(0.0))
            .expect("finite start");
        let r = m::SCENARIO.reference.sample(0.001);
        let u = direct.step(1e-3, &q1, &x1, &r).expect("a valid step");
        let v = arm
            .step(1e-3, &q1, &x1, &arm.reference(0.001))
            .expect("a valid step");
        assert_eq!(u.to_vec(), v);
        assert_eq!(
            arm.observer_states(),
            (direct.p1.to_vec(), direct.p2.to_vec())
        );
    }
}
