//! Every compiled-in arm chosen by name at run time, with slices in and
//! out: its constants, its dynamics D, C, g (eq 1), the law's fast path,
//! and its [`Controller`] with reset and step.
//!
//! The C ABI, the Python module and the simulator know the joint count N
//! only at run time; this module is the one place where their slices
//! become the `[f64; N]` arrays of the generated code. [`arm`] finds a
//! model's descriptor by name (a `'static` [`Arm`], one per
//! `fjctrl::models::<name>`, listed by `for_each_model!`, so a model file
//! added to `models/` is here without any edit), and
//! [`Arm::controller`] makes its controller behind [`ArmController`].
//!
//! Making a controller allocates (one `Box`); nothing on the step path
//! does, and nothing here panics: every slice's length is checked and a
//! wrong one is an [`Error::Length`] that names it.

use core::ffi::CStr;
use core::fmt;
use core::marker::PhantomData;
use std::sync::OnceLock;

use fjcore::{ControlOutput, Drive, Gains, JointReference, LawInputs, ReferenceSample, Scenario};

use crate::arm_model::ArmModel;
use crate::controller::Controller;
use crate::drive::Compensation;
use crate::step::{StepError, StepOptions};

mod slices;
use slices::{
    array, check_output, gains_array, inputs_array, reference_array, write, write_output,
};

/// Why a call on an [`Arm`] or an [`ArmController`] was refused; nothing
/// changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// A slice does not have the entries the arm needs.
    Length {
        /// The argument (`"q1"`, `"gains.kd"`, `"out.u"`, …).
        what: &'static str,
        /// Its entries.
        found: usize,
        /// The entries needed (N, or N² for a matrix).
        expected: usize,
    },
    /// A gain is not a finite number > 0.
    BadGain,
    /// The step or reset was refused ([`StepError`]).
    Step(StepError),
}

impl From<StepError> for Error {
    fn from(e: StepError) -> Self {
        Error::Step(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Length {
                what,
                found,
                expected,
            } => write!(f, "`{what}` has {found} entries, need {expected}"),
            Error::BadGain => f.write_str("every gain of every joint must be a finite number > 0"),
            Error::Step(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for Error {}

/// One compiled-in arm with its joint count erased: what
/// [`ArmModel`] gives, over slices. Found with [`arm`] or [`arms`].
pub trait Arm: Sync + Send {
    /// The model's name (its file's stem, `fjctrl::models::<name>`).
    fn name(&self) -> &'static str;
    /// The name as a NUL-terminated string, for C callers.
    fn c_name(&self) -> &'static CStr;
    /// N, the joints.
    fn joints(&self) -> usize;
    /// K, the joint stiffness diagonal.
    fn stiffness(&self) -> &'static [f64];
    /// J, the actuator inertia diagonal.
    fn actuator_inertia(&self) -> &'static [f64];
    /// B, the actuator damping diagonal.
    fn actuator_damping(&self) -> &'static [f64];
    /// Joint position limits (lower, upper), if the model file gives them.
    fn position_limits(&self) -> Option<&'static [(f64, f64)]>;
    /// The model file's `[limits] torque`, if any.
    fn torque_limits(&self) -> Option<&'static [f64]>;
    /// The model file's `[drive]` ([`ArmModel::DRIVE`]), if any.
    fn drive(&self) -> Option<Drive<&'static [f64]>>;
    /// The model file's gains.
    fn default_gains(&self) -> Gains<&'static [f64]>;
    /// The model file's scenario.
    fn scenario(&self) -> Scenario<&'static [f64], &'static [JointReference]>;
    /// The model file's `[scenario] waypoints` ([`ArmModel::WAYPOINTS`]), if
    /// the scenario's reference is a planner's trajectory.
    fn waypoints(&self) -> Option<fjcore::WaypointData<&'static [f64]>>;
    /// Whether the model emits the explicit partials of α1 and α2.
    fn explicit_partials(&self) -> bool;
    /// The scenario's reference and its four derivatives at `t` into
    /// `out`: the waypoint reference through [`Arm::waypoints`] when the
    /// model file gives them ([`crate::waypoints::WaypointSlices`]), else
    /// the per-joint shapes (`fjctrl::reference::Reference::sample`).
    ///
    /// # Errors
    /// A part of `out` without N entries.
    fn reference(&self, t: f64, out: &mut ReferenceSample<&mut [f64]>) -> Result<(), Error>;
    /// D(q1), row-major N×N, into `out` (eq 1).
    ///
    /// # Errors
    /// `q1` without N entries, `out` without N².
    fn inertia(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error>;
    /// C(q1, q̇1), row-major N×N, Christoffel form (eq 1), into `out`.
    ///
    /// # Errors
    /// As [`Arm::inertia`].
    fn coriolis(&self, q1: &[f64], dq1: &[f64], out: &mut [f64]) -> Result<(), Error>;
    /// g(q1) into `out` (eq 1).
    ///
    /// # Errors
    /// A slice without N entries.
    fn gravity(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error>;
    /// u, ṗ1, ṗ2 and v by the law's fast path ([`ArmModel::control`]).
    ///
    /// # Errors
    /// A slice without N entries.
    fn control(
        &self,
        x: &LawInputs<&[f64]>,
        gains: &Gains<&[f64]>,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<(), Error>;
    /// The [`Controller`] of this arm, with `gains` (the model file's when
    /// `None`) and the model file's torque limits, observers zero. Allocates
    /// its one `Box`.
    ///
    /// # Errors
    /// Gains of the wrong length or not finite > 0.
    fn controller(&self, gains: Option<&Gains<&[f64]>>) -> Result<Box<dyn ArmController>, Error>;
}

impl fmt::Debug for dyn Arm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Arm({:?}, {} joints)", self.name(), self.joints())
    }
}

/// A compiled-in arm's [`Controller`] with its joint count erased: the
/// observer states p1, p2, the gains, the torque limits, reset and step,
/// over slices. Every method either does all it says or, refused, changes
/// nothing.
pub trait ArmController: Send + Sync {
    /// N, the joints.
    fn joints(&self) -> usize;
    /// The gains in use.
    fn gains(&self) -> Gains<&[f64]>;
    /// Replaces the gains.
    ///
    /// # Errors
    /// A gain without N entries, or one not finite > 0.
    fn set_gains(&mut self, gains: &Gains<&[f64]>) -> Result<(), Error>;
    /// The torque limits in use ([`Controller::torque_limits`]).
    fn torque_limits(&self) -> Option<&[f64]>;
    /// Replaces the torque limits (`None`: no limits).
    ///
    /// # Errors
    /// Limits without N entries, or one not finite > 0.
    fn set_torque_limits(&mut self, limits: Option<&[f64]>) -> Result<(), Error>;
    /// The observer states (p1, p2).
    fn observer_states(&self) -> (&[f64], &[f64]);
    /// Sets the observer states (a linearisation starting from a given
    /// state, finite-difference velocities fed to the law).
    ///
    /// # Errors
    /// A slice without N entries.
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) -> Result<(), Error>;
    /// The drive the controller assumes ([`Controller::drive`]).
    fn drive(&self) -> Drive<&[f64]>;
    /// Replaces the drive the controller assumes; the torques it has sent
    /// are kept.
    ///
    /// # Errors
    /// A friction field without N entries; a value out of range or a loop
    /// delay beyond [`crate::drive::MAX_DELAY`] periods
    /// ([`StepError::BadDrive`]).
    fn set_drive(&mut self, drive: &Drive<&[f64]>) -> Result<(), Error>;
    /// The torques sent in the last [`crate::drive::MAX_DELAY`] steps,
    /// newest first (`MAX_DELAY · N` values, [`Controller::torque_history`]).
    fn torque_history(&self) -> &[f64];
    /// Sets the torques sent before (a linearisation over a delayed loop).
    ///
    /// # Errors
    /// A slice without `MAX_DELAY · N` entries.
    fn set_torque_history(&mut self, torques: &[f64]) -> Result<(), Error>;
    /// What a step does about the drive ([`Controller::compensation`]).
    fn compensation(&self) -> Compensation;
    /// Sets what a step does about the drive.
    fn set_compensation(&mut self, compensation: Compensation);
    /// [`Controller::max_dt`].
    fn max_dt(&self) -> f64;
    /// [`Controller::reset`]: starts the observers from the first
    /// measurement.
    ///
    /// # Errors
    /// A slice without N entries; a non-finite value.
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &ReferenceSample<&[f64]>) -> Result<(), Error>;
    /// [`Controller::step`]: the torque to apply until the next sample,
    /// into `u`.
    ///
    /// # Errors
    /// A slice without N entries; as [`Controller::step`].
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        u: &mut [f64],
    ) -> Result<(), Error>;
    /// [`Controller::step_with`]: everything the step computed into `out`;
    /// true when a torque limit clipped.
    ///
    /// # Errors
    /// As [`ArmController::step`].
    fn step_with(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        options: StepOptions,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<bool, Error>;
    /// [`Controller::derivative`]: the law's outputs at the current state,
    /// before any limit, without stepping.
    ///
    /// # Errors
    /// A slice without N entries.
    fn derivative(
        &self,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<(), Error>;
}

/// The descriptor of model `M` (`fn() -> M` keeps it `Sync` whatever `M`
/// is).
struct Ops<M, const N: usize> {
    c_name: &'static CStr,
    model: PhantomData<fn() -> M>,
}

impl<M: ArmModel<N> + Send + Sync + 'static, const N: usize> Arm for Ops<M, N> {
    fn name(&self) -> &'static str {
        M::NAME
    }
    fn c_name(&self) -> &'static CStr {
        self.c_name
    }
    fn joints(&self) -> usize {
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
    fn position_limits(&self) -> Option<&'static [(f64, f64)]> {
        match &M::LIMITS {
            Some(l) => Some(l),
            None => None,
        }
    }
    fn torque_limits(&self) -> Option<&'static [f64]> {
        match &M::TORQUE_LIMITS {
            Some(l) => Some(l),
            None => None,
        }
    }
    fn drive(&self) -> Option<Drive<&'static [f64]>> {
        let d: &'static Option<Drive<[f64; N]>> = &M::DRIVE;
        d.as_ref().map(|d| d.as_ref())
    }
    fn default_gains(&self) -> Gains<&'static [f64]> {
        let g: &'static Gains<[f64; N]> = &M::DEFAULT_GAINS;
        g.as_ref()
    }
    fn scenario(&self) -> Scenario<&'static [f64], &'static [JointReference]> {
        let s: &'static crate::Scenario<N> = &M::SCENARIO;
        Scenario {
            duration: s.duration,
            q1: &s.q1,
            dq1: &s.dq1,
            x1: &s.x1,
            x2: &s.x2,
            reference: &s.reference.joints,
        }
    }
    fn waypoints(&self) -> Option<fjcore::WaypointData<&'static [f64]>> {
        M::WAYPOINTS
    }
    fn explicit_partials(&self) -> bool {
        M::EXPLICIT_PARTIALS
    }
    fn reference(&self, t: f64, out: &mut ReferenceSample<&mut [f64]>) -> Result<(), Error> {
        for (what, part) in [
            ("out.q1d", &out.q1d),
            ("out.q1d_dot", &out.q1d_dot),
            ("out.q1d_ddot", &out.q1d_ddot),
            ("out.q1d_d3", &out.q1d_d3),
            ("out.q1d_d4", &out.q1d_d4),
        ] {
            if part.len() != N {
                return Err(Error::Length {
                    what,
                    found: part.len(),
                    expected: N,
                });
            }
        }
        let r = M::scenario_reference(t);
        for i in 0..N {
            out.set_joint(
                i,
                ReferenceSample::from_array(r.as_ref().to_array().map(|part| part[i])),
            );
        }
        Ok(())
    }
    fn inertia(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        let d = M::inertia(&array::<N>("q1", q1)?);
        write("out", out, d.as_flattened())
    }
    fn coriolis(&self, q1: &[f64], dq1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        let c = M::coriolis(&array::<N>("q1", q1)?, &array::<N>("dq1", dq1)?);
        write("out", out, c.as_flattened())
    }
    fn gravity(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        let g = M::gravity(&array::<N>("q1", q1)?);
        write("out", out, &g)
    }
    fn control(
        &self,
        x: &LawInputs<&[f64]>,
        gains: &Gains<&[f64]>,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<(), Error> {
        let (x, gains) = (inputs_array::<N>(x)?, gains_array::<N>(gains)?);
        check_output::<N>(out)?;
        write_output(out, &M::control(&x, &gains))
    }
    fn controller(&self, gains: Option<&Gains<&[f64]>>) -> Result<Box<dyn ArmController>, Error> {
        let gains = match gains {
            Some(g) => valid_gains::<N>(g)?,
            None => M::DEFAULT_GAINS,
        };
        Ok(Box::new(Handle(Controller::<M, N>::new(gains))))
    }
}

/// The gains as arrays, checked for length and to be finite > 0.
fn valid_gains<const N: usize>(g: &Gains<&[f64]>) -> Result<Gains<[f64; N]>, Error> {
    let gains = gains_array::<N>(g)?;
    if gains.is_valid(N) {
        Ok(gains)
    } else {
        Err(Error::BadGain)
    }
}

/// A model's [`Controller`] behind [`ArmController`].
struct Handle<M: ArmModel<N>, const N: usize>(Controller<M, N>);

impl<M: ArmModel<N> + Send + Sync, const N: usize> ArmController for Handle<M, N> {
    fn joints(&self) -> usize {
        N
    }
    fn gains(&self) -> Gains<&[f64]> {
        self.0.gains.as_ref()
    }
    fn set_gains(&mut self, gains: &Gains<&[f64]>) -> Result<(), Error> {
        self.0.gains = valid_gains::<N>(gains)?;
        Ok(())
    }
    fn torque_limits(&self) -> Option<&[f64]> {
        self.0.torque_limits.as_ref().map(|l| &l[..])
    }
    fn set_torque_limits(&mut self, limits: Option<&[f64]>) -> Result<(), Error> {
        let limits = match limits {
            Some(l) => {
                let l = array::<N>("torque_limits", l)?;
                if !l.iter().all(|v| v.is_finite() && *v > 0.0) {
                    return Err(Error::Step(StepError::BadTorqueLimit));
                }
                Some(l)
            }
            None => None,
        };
        self.0.torque_limits = limits;
        Ok(())
    }
    fn observer_states(&self) -> (&[f64], &[f64]) {
        (&self.0.p1, &self.0.p2)
    }
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) -> Result<(), Error> {
        let (p1, p2) = (array::<N>("p1", p1)?, array::<N>("p2", p2)?);
        (self.0.p1, self.0.p2) = (p1, p2);
        Ok(())
    }
    fn drive(&self) -> Drive<&[f64]> {
        self.0.drive.as_ref()
    }
    fn set_drive(&mut self, drive: &Drive<&[f64]>) -> Result<(), Error> {
        let d = Drive {
            delay: drive.delay,
            measurement_delay: drive.measurement_delay,
            motor_coulomb: array::<N>("drive.motor_coulomb", drive.motor_coulomb)?,
            link_coulomb: array::<N>("drive.link_coulomb", drive.link_coulomb)?,
            link_viscous: array::<N>("drive.link_viscous", drive.link_viscous)?,
            friction_velocity: drive.friction_velocity,
        };
        if d.validate(N).is_err() || crate::drive::loop_delay(&d) > crate::drive::MAX_DELAY as f64 {
            return Err(Error::Step(StepError::BadDrive));
        }
        self.0.drive = d;
        Ok(())
    }
    fn torque_history(&self) -> &[f64] {
        self.0.torque_history().as_flattened()
    }
    fn set_torque_history(&mut self, torques: &[f64]) -> Result<(), Error> {
        let expected = crate::drive::MAX_DELAY * N;
        if torques.len() != expected {
            return Err(Error::Length {
                what: "torque_history",
                found: torques.len(),
                expected,
            });
        }
        let mut h = [[0.0; N]; crate::drive::MAX_DELAY];
        h.as_flattened_mut().copy_from_slice(torques);
        self.0.set_torque_history(h);
        Ok(())
    }
    fn compensation(&self) -> Compensation {
        self.0.compensation
    }
    fn set_compensation(&mut self, compensation: Compensation) {
        self.0.compensation = compensation;
    }
    fn max_dt(&self) -> f64 {
        self.0.max_dt()
    }
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &ReferenceSample<&[f64]>) -> Result<(), Error> {
        let (q1, x1) = (array::<N>("q1", q1)?, array::<N>("x1", x1)?);
        let r = reference_array::<N>(r)?;
        Ok(self.0.reset(&q1, &x1, &r)?)
    }
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        u: &mut [f64],
    ) -> Result<(), Error> {
        let (q1, x1) = (array::<N>("q1", q1)?, array::<N>("x1", x1)?);
        let r = reference_array::<N>(r)?;
        if u.len() != N {
            return Err(Error::Length {
                what: "u",
                found: u.len(),
                expected: N,
            });
        }
        let torque = self.0.step(dt, &q1, &x1, &r)?;
        u.copy_from_slice(&torque);
        Ok(())
    }
    fn step_with(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        options: StepOptions,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<bool, Error> {
        let (q1, x1) = (array::<N>("q1", q1)?, array::<N>("x1", x1)?);
        let r = reference_array::<N>(r)?;
        check_output::<N>(out)?;
        let s = self.0.step_with(dt, &q1, &x1, &r, options)?;
        write_output(out, &s.output)?;
        Ok(s.clipped)
    }
    fn derivative(
        &self,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<(), Error> {
        let (q1, x1) = (array::<N>("q1", q1)?, array::<N>("x1", x1)?);
        let r = reference_array::<N>(r)?;
        check_output::<N>(out)?;
        write_output(out, &self.0.derivative(&q1, &x1, &r))
    }
}

/// Every compiled-in arm, in `fjctrl::models::MODEL_NAMES` order (sorted
/// by name). Built on first use.
pub fn arms() -> &'static [&'static dyn Arm] {
    static ARMS: OnceLock<Vec<&'static dyn Arm>> = OnceLock::new();
    ARMS.get_or_init(|| {
        let mut arms: Vec<&'static dyn Arm> = Vec::new();
        macro_rules! push {
            ($m:ident) => {{
                static OPS: Ops<crate::models::$m::Model, { crate::models::$m::N }> = Ops {
                    c_name: match CStr::from_bytes_with_nul(
                        concat!(stringify!($m), "\0").as_bytes(),
                    ) {
                        Ok(name) => name,
                        Err(_) => c"",
                    },
                    model: PhantomData,
                };
                arms.push(&OPS);
            }};
        }
        for_each_model!(push);
        arms
    })
}

/// The compiled-in arm called `name`, if there is one.
pub fn arm(name: &str) -> Option<&'static dyn Arm> {
    arms().iter().copied().find(|a| a.name() == name)
}

/// The names of the compiled-in arms, in [`arms`] order.
pub fn names() -> &'static [&'static str] {
    crate::models::MODEL_NAMES
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::two_link as m;

    #[test]
    fn every_model_is_found_by_its_name_in_order() {
        let found: Vec<&str> = arms().iter().map(|a| a.name()).collect();
        assert_eq!(found, names());
        for a in arms() {
            assert_eq!(a.c_name().to_str(), Ok(a.name()));
            assert_eq!(a.stiffness().len(), a.joints());
        }
        assert!(arm("no_such_model").is_none());
    }

    #[test]
    fn a_step_equals_the_controller_stepped_directly() {
        let arm = arm("two_link").expect("two_link is compiled in");
        let mut direct = Controller::<m::Model, { m::N }>::with_default_gains();
        let mut dynamic = arm.controller(None).expect("default gains");
        let (q1, x1) = ([0.5, 0.5], [0.5, 0.4]);
        let mut r = ReferenceSample::<f64>::default().map(|_| vec![0.0; 2]);
        for (k, t) in [0.0, 1e-3, 2e-3].into_iter().enumerate() {
            arm.reference(t, &mut r.as_mut()).expect("two entries");
            let ra = m::SCENARIO.reference.sample(t);
            assert_eq!(r.q1d_d4, ra.q1d_d4);
            if k == 0 {
                direct.reset(&q1, &x1, &ra).expect("finite start");
                dynamic.reset(&q1, &x1, &r.as_ref()).expect("finite start");
                continue;
            }
            let u = direct.step(1e-3, &q1, &x1, &ra).expect("a valid step");
            let mut v = [0.0; 2];
            dynamic
                .step(1e-3, &q1, &x1, &r.as_ref(), &mut v)
                .expect("a valid step");
            assert_eq!(u, v);
            assert_eq!(dynamic.observer_states(), (&direct.p1[..], &direct.p2[..]));
        }
    }

    #[test]
    fn wrong_lengths_are_named_and_change_nothing() {
        let arm = arm("two_link").expect("two_link is compiled in");
        let mut c = arm.controller(None).expect("default gains");
        let r = ReferenceSample::<f64>::default().map(|_| vec![0.0; 2]);
        c.reset(&[0.0; 2], &[0.0; 2], &r.as_ref()).expect("reset");
        let before = c.observer_states().0.to_vec();
        let mut u = [0.0; 3];
        assert_eq!(
            c.step(1e-3, &[0.1; 2], &[0.0; 2], &r.as_ref(), &mut u),
            Err(Error::Length {
                what: "u",
                found: 3,
                expected: 2
            })
        );
        assert_eq!(c.observer_states().0, &before[..]);
        let short = ReferenceSample {
            q1d_d3: &[0.0][..],
            ..r.as_ref()
        };
        let err = c.reset(&[0.0; 2], &[0.0; 2], &short).unwrap_err();
        assert_eq!(err.to_string(), "`reference.q1d_d3` has 1 entries, need 2");
        let mut d = [0.0; 3];
        assert!(matches!(
            arm.inertia(&[0.0; 2], &mut d),
            Err(Error::Length { expected: 4, .. })
        ));
        let bad = arm.default_gains();
        let neg = [-1.0, 1.0];
        assert_eq!(c.set_gains(&Gains { kd: &neg, ..bad }), Err(Error::BadGain));
        assert_eq!(
            c.set_torque_limits(Some(&[1.0, f64::NAN])),
            Err(Error::Step(StepError::BadTorqueLimit))
        );
    }
}
