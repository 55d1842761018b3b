//! [`LawController`] behind [`fjctrl::dynamic::ArmController`]: the
//! interface the C ABI and the Python module step every compiled arm
//! through, for a law with no compiled code (a model interpreted from its
//! file, [`crate::interpreted`]).
//!
//! Nothing here steps: [`ArmController::step`] and
//! [`ArmController::step_with`] check the slices' lengths and call
//! [`LawController::step_inputs`], which runs `fjctrl`'s one sampled-data
//! step ([`fjctrl::step::step`], [`fjctrl::drive::delayed_step`]) with the
//! law plugged in. Unlike the simulator's own use of it
//! ([`SampledController::step`]), a step here refuses a `dt` beyond
//! [`ArmController::max_dt`] unless its options allow long steps, as
//! `fjctrl::Controller::step` does. Every method either does all it says
//! or, refused, changes nothing.

use fjcore::{ControlOutput, Drive, Gains, ReferenceSample};
use fjctrl::drive::{Compensation, MAX_DELAY, loop_delay};
use fjctrl::dynamic::{ArmController, Error};
use fjctrl::step::{StepError, StepOptions};

use crate::controller::LawController;
use crate::{Sample, SampledController};

/// `s` when it has `n` entries, else the [`Error::Length`] naming `what`.
fn checked<'a>(what: &'static str, s: &'a [f64], n: usize) -> Result<&'a [f64], Error> {
    if s.len() == n {
        Ok(s)
    } else {
        Err(Error::Length {
            what,
            found: s.len(),
            expected: n,
        })
    }
}

/// The reference sample as vectors, each part checked for `n` entries.
fn reference(r: &ReferenceSample<&[f64]>, n: usize) -> Result<Sample, Error> {
    Ok(ReferenceSample {
        q1d: checked("reference.q1d", r.q1d, n)?.to_vec(),
        q1d_dot: checked("reference.q1d_dot", r.q1d_dot, n)?.to_vec(),
        q1d_ddot: checked("reference.q1d_ddot", r.q1d_ddot, n)?.to_vec(),
        q1d_d3: checked("reference.q1d_d3", r.q1d_d3, n)?.to_vec(),
        q1d_d4: checked("reference.q1d_d4", r.q1d_d4, n)?.to_vec(),
    })
}

/// Checks every part of `out` has `n` entries before anything is computed.
fn check_output(out: &ControlOutput<&mut [f64]>, n: usize) -> Result<(), Error> {
    for (what, v) in [
        ("out.u", &*out.u),
        ("out.p1_dot", &*out.p1_dot),
        ("out.p2_dot", &*out.p2_dot),
        ("out.v", &*out.v),
    ] {
        checked(what, v, n)?;
    }
    Ok(())
}

/// Writes `o` into `out` (lengths checked by [`check_output`]).
fn write_output(out: &mut ControlOutput<&mut [f64]>, o: &ControlOutput<Vec<f64>>) {
    for (dst, src) in [
        (&mut *out.u, &o.u),
        (&mut *out.p1_dot, &o.p1_dot),
        (&mut *out.p2_dot, &o.p2_dot),
        (&mut *out.v, &o.v),
    ] {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
    }
}

impl LawController {
    /// Checks `q1`, `x1` and `r` for N entries and writes the law's inputs
    /// from them.
    fn checked_inputs(
        &mut self,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
    ) -> Result<Sample, Error> {
        let n = self.law.n();
        let (q1, x1) = (checked("q1", q1, n)?, checked("x1", x1, n)?);
        let r = reference(r, n)?;
        self.set_inputs(q1, x1, &r);
        Ok(r)
    }
}

impl ArmController for LawController {
    fn joints(&self) -> usize {
        self.law.n()
    }
    fn gains(&self) -> Gains<&[f64]> {
        self.gains.as_ref()
    }
    fn set_gains(&mut self, gains: &Gains<&[f64]>) -> Result<(), Error> {
        let n = self.law.n();
        let g = Gains {
            lambda1: checked("gains.lambda1", gains.lambda1, n)?.to_vec(),
            kd: checked("gains.kd", gains.kd, n)?.to_vec(),
            l1: checked("gains.l1", gains.l1, n)?.to_vec(),
            k1: checked("gains.k1", gains.k1, n)?.to_vec(),
            k2: checked("gains.k2", gains.k2, n)?.to_vec(),
            l2: checked("gains.l2", gains.l2, n)?.to_vec(),
        };
        if !g.is_valid(n) {
            return Err(Error::BadGain);
        }
        self.gains = g;
        Ok(())
    }
    fn torque_limits(&self) -> Option<&[f64]> {
        self.torque_limits.as_deref()
    }
    fn set_torque_limits(&mut self, limits: Option<&[f64]>) -> Result<(), Error> {
        let limits = match limits {
            Some(l) => {
                let l = checked("torque_limits", l, self.law.n())?;
                if !l.iter().all(|v| v.is_finite() && *v > 0.0) {
                    return Err(Error::Step(StepError::BadTorqueLimit));
                }
                Some(l.to_vec())
            }
            None => None,
        };
        self.torque_limits = limits;
        Ok(())
    }
    fn observer_states(&self) -> (&[f64], &[f64]) {
        (&self.p1, &self.p2)
    }
    fn set_observer_states(&mut self, p1: &[f64], p2: &[f64]) -> Result<(), Error> {
        let n = self.law.n();
        let (p1, p2) = (checked("p1", p1, n)?, checked("p2", p2, n)?);
        self.p1.copy_from_slice(p1);
        self.p2.copy_from_slice(p2);
        Ok(())
    }
    fn drive(&self) -> Drive<&[f64]> {
        self.drive.as_ref()
    }
    fn set_drive(&mut self, drive: &Drive<&[f64]>) -> Result<(), Error> {
        let n = self.law.n();
        let d = Drive {
            delay: drive.delay,
            measurement_delay: drive.measurement_delay,
            motor_coulomb: checked("drive.motor_coulomb", drive.motor_coulomb, n)?.to_vec(),
            link_coulomb: checked("drive.link_coulomb", drive.link_coulomb, n)?.to_vec(),
            link_viscous: checked("drive.link_viscous", drive.link_viscous, n)?.to_vec(),
            friction_velocity: drive.friction_velocity,
        };
        if d.validate(n).is_err() || loop_delay(&d) > MAX_DELAY as f64 {
            return Err(Error::Step(StepError::BadDrive));
        }
        self.drive = d;
        Ok(())
    }
    fn torque_history(&self) -> &[f64] {
        &self.history.torques
    }
    fn set_torque_history(&mut self, torques: &[f64]) -> Result<(), Error> {
        let t = checked("torque_history", torques, MAX_DELAY * self.law.n())?;
        self.history.torques.copy_from_slice(t);
        Ok(())
    }
    fn compensation(&self) -> Compensation {
        self.compensation
    }
    fn set_compensation(&mut self, compensation: Compensation) {
        self.compensation = compensation;
    }
    fn max_dt(&self) -> f64 {
        LawController::max_dt(self)
    }
    fn reset(&mut self, q1: &[f64], x1: &[f64], r: &ReferenceSample<&[f64]>) -> Result<(), Error> {
        let n = self.law.n();
        let (q1, x1) = (checked("q1", q1, n)?, checked("x1", x1, n)?);
        let r = reference(r, n)?;
        Ok(SampledController::reset(self, q1, x1, &r)?)
    }
    fn step(
        &mut self,
        dt: f64,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        u: &mut [f64],
    ) -> Result<(), Error> {
        let n = self.law.n();
        checked("u", u, n)?;
        self.checked_inputs(q1, x1, r)?;
        let s = self.step_inputs(dt, StepOptions::default())?;
        for (u, a) in u.iter_mut().zip(&s.output.u) {
            *u = *a;
        }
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
        check_output(out, self.law.n())?;
        self.checked_inputs(q1, x1, r)?;
        let s = self.step_inputs(dt, options)?;
        write_output(out, &s.output);
        Ok(s.clipped)
    }
    fn derivative(
        &self,
        q1: &[f64],
        x1: &[f64],
        r: &ReferenceSample<&[f64]>,
        out: &mut ControlOutput<&mut [f64]>,
    ) -> Result<(), Error> {
        let n = self.law.n();
        check_output(out, n)?;
        let (q1, x1) = (checked("q1", q1, n)?, checked("x1", x1, n)?);
        let r = reference(r, n)?;
        write_output(out, &SampledController::output(self, q1, x1, &r));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::{ControllerSettings, compiled};

    /// two_link's law behind this interface steps as its compiled
    /// `fjctrl::dynamic` controller does, refuses what that one refuses
    /// (dt beyond max_dt, a wrong length) and then changes nothing.
    #[test]
    fn a_law_behind_arm_controller_steps_and_refuses_as_the_compiled_one() {
        let m = compiled::model("two_link").expect("two_link is compiled in");
        let arm = fjctrl::dynamic::arm("two_link").expect("two_link is compiled in");
        let mut a = arm.controller(None).expect("the file's gains are valid");
        let settings = ControllerSettings {
            torque_limits: m.torque_limits.clone(),
            ..ControllerSettings::new(m.gains.clone())
        };
        let mut b: Box<dyn ArmController> =
            Box::new(LawController::new(Arc::clone(&m.law), &settings));
        assert_eq!(a.max_dt(), b.max_dt());
        let r = m.reference(0.0);
        let r = r.as_ref::<[f64]>();
        let (q1, x1) = ([0.5, 0.5], [0.5, 0.52]);
        a.reset(&q1, &x1, &r).unwrap();
        b.reset(&q1, &x1, &r).unwrap();
        let (mut ua, mut ub) = ([0.0; 2], [0.0; 2]);
        for _ in 0..3 {
            a.step(1e-3, &q1, &x1, &r, &mut ua).unwrap();
            b.step(1e-3, &q1, &x1, &r, &mut ub).unwrap();
            assert_eq!(ua, ub);
            assert_eq!(a.observer_states(), b.observer_states());
        }
        let before = (
            b.observer_states().0.to_vec(),
            b.observer_states().1.to_vec(),
        );
        let long = 2.0 * b.max_dt();
        assert_eq!(
            b.step(long, &q1, &x1, &r, &mut ub),
            Err(Error::Step(StepError::TimeStepTooLarge))
        );
        assert_eq!(
            b.step(1e-3, &q1[..1], &x1, &r, &mut ub),
            Err(Error::Length {
                what: "q1",
                found: 1,
                expected: 2
            })
        );
        assert_eq!(
            (b.observer_states().0, b.observer_states().1),
            (&before.0[..], &before.1[..])
        );
    }
}
