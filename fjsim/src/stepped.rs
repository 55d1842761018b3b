//! A plant advanced one sample period at a time by its caller, for loops
//! the simulator does not run itself (the C ABI's `fj_plant_step`): the
//! flexible-joint arm of `docs/control-law.md`, eqs 1–2,
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! with the [`Plant`](crate::Plant)'s D, C, g and K, J, B, the torque u held over the
//! period (zero-order hold) and the period cut into equal classical RK4
//! steps ([`rk4_step`]). The state is `[q1, q̇1, x1, x2]` (x2 = ẋ1), the
//! layout the sampled loop integrates.
//!
//! The right-hand side is the simulator's own (`crate::dynamics::Arm`,
//! what the sampled loop integrates), and a step allocates nothing, so it
//! can sit in a caller's 1 kHz loop next to a controller step that
//! allocates nothing either: the RK4 stages, D, C and g live in buffers
//! made with the plant, and D(q1) is factorised in place.

use std::sync::Arc;

use super::SimModel;
use super::dynamics::Arm;
use super::error::SimError;
use super::integrate::{Rk4Scratch, rk4_step, state_ok};

/// Why a [`SteppedPlant`] refused a call; its state is unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PlantError {
    /// A slice does not have the plant's n entries.
    #[error("`{what}` has {found} entries, need {expected}")]
    Length {
        /// The argument (`"u"`, `"q1"`, …).
        what: &'static str,
        /// Its entries.
        found: usize,
        /// The plant's joints.
        expected: usize,
    },
    /// dt is not a finite number > 0, or there are no substeps.
    #[error("dt must be a finite number > 0 and substeps at least 1")]
    BadTimeStep,
    /// A torque given to [`SteppedPlant::step`] is NaN or infinite.
    #[error("a torque u is NaN or infinite")]
    NonFiniteTorque,
    /// A state given to [`SteppedPlant::set_state`] is NaN or infinite.
    #[error("a state entry is NaN or infinite")]
    NonFiniteState,
    /// D(q1) is not positive definite at a state an RK4 stage reached.
    #[error("D(q1) is not positive definite at a state reached")]
    NotPositiveDefinite,
    /// The state left the finite numbers during the step.
    #[error("the plant's state is no longer finite")]
    Diverged,
}

/// An arm's plant state (q1, q̇1, x1, x2) and what advancing it over one
/// period takes, allocated once: [`SteppedPlant::step`] integrates eqs 1–2
/// by RK4 with u held and allocates nothing.
pub struct SteppedPlant {
    dynamics: Arm,
    /// `[q1, q̇1, x1, x2]`, 4n.
    state: Vec<f64>,
    /// The state being advanced; copied to `state` when the step succeeds.
    trial: Vec<f64>,
    scratch: Rk4Scratch,
}

impl SteppedPlant {
    /// `model`'s plant at its scenario's initial state (q1, q̇1, x1, x2).
    ///
    /// # Errors
    /// An initial state without n entries or not finite.
    pub fn at_scenario_start(model: &SimModel) -> Result<Self, PlantError> {
        let n = model.plant.n();
        let mut plant = SteppedPlant {
            dynamics: Arm::new(Arc::clone(&model.plant)),
            state: vec![0.0; 4 * n],
            trial: vec![0.0; 4 * n],
            scratch: Rk4Scratch::new(4 * n),
        };
        let s = &model.scenario;
        plant.set_state(&s.q1, &s.dq1, &s.x1, &s.x2)?;
        Ok(plant)
    }

    /// n, the joints.
    pub fn n(&self) -> usize {
        self.dynamics.n()
    }

    /// The state (q1, q̇1, x1, x2), n entries each.
    pub fn state(&self) -> (&[f64], &[f64], &[f64], &[f64]) {
        let n = self.n();
        let (q1, rest) = self.state.split_at(n);
        let (dq1, rest) = rest.split_at(n);
        let (x1, x2) = rest.split_at(n);
        (q1, dq1, x1, x2)
    }

    /// Replaces the state: link positions q1 and velocities q̇1, motor
    /// positions x1 and velocities x2.
    ///
    /// # Errors
    /// A slice without n entries, or an entry that is not finite.
    pub fn set_state(
        &mut self,
        q1: &[f64],
        dq1: &[f64],
        x1: &[f64],
        x2: &[f64],
    ) -> Result<(), PlantError> {
        let n = self.n();
        let parts = [("q1", q1), ("dq1", dq1), ("x1", x1), ("x2", x2)];
        for (what, v) in parts {
            check_len(what, v, n)?;
        }
        if !parts.iter().all(|(_, v)| v.iter().all(|x| x.is_finite())) {
            return Err(PlantError::NonFiniteState);
        }
        for (chunk, (_, v)) in self.state.chunks_exact_mut(n.max(1)).zip(parts) {
            chunk.copy_from_slice(v);
        }
        Ok(())
    }

    /// Advances the state by `dt` s with the torque `u` held, in
    /// `substeps` classical RK4 steps of dt/substeps.
    ///
    /// # Errors
    /// A bad dt or no substeps, a `u` without n entries or not finite, and
    /// a step that fails ([`PlantError::NotPositiveDefinite`],
    /// [`PlantError::Diverged`]); the state is then as before the call.
    pub fn step(&mut self, dt: f64, substeps: usize, u: &[f64]) -> Result<(), PlantError> {
        if !(dt.is_finite() && dt > 0.0) || substeps == 0 {
            return Err(PlantError::BadTimeStep);
        }
        check_len("u", u, self.n())?;
        if !u.iter().all(|v| v.is_finite()) {
            return Err(PlantError::NonFiniteTorque);
        }
        let h = dt / substeps as f64;
        self.trial.copy_from_slice(&self.state);
        let dynamics = &mut self.dynamics;
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
            dynamics.rhs(t, x, u, dx).map_err(|e| match e {
                SimError::NotPositiveDefinite { .. } => PlantError::NotPositiveDefinite,
                _ => PlantError::Diverged,
            })
        };
        for k in 0..substeps {
            rk4_step(&mut f, k as f64 * h, &mut self.trial, h, &mut self.scratch)?;
            if !state_ok(&self.trial, f64::INFINITY) {
                return Err(PlantError::Diverged);
            }
        }
        self.state.copy_from_slice(&self.trial);
        Ok(())
    }
}

fn check_len(what: &'static str, v: &[f64], n: usize) -> Result<(), PlantError> {
    if v.len() == n {
        Ok(())
    } else {
        Err(PlantError::Length {
            what,
            found: v.len(),
            expected: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_link() -> SimModel {
        crate::compiled::model("two_link").expect("two_link is compiled in")
    }

    /// One step from the scenario start under a held torque moves the
    /// state and equals RK4 over the simulator's right-hand side of eqs
    /// 1–2 (what the sampled loop integrates) exactly.
    #[test]
    fn a_step_agrees_with_the_simulators_plant() {
        let model = two_link();
        let mut p = SteppedPlant::at_scenario_start(&model).expect("finite start");
        let n = p.n();
        let start: Vec<f64> = {
            let (a, b, c, d) = p.state();
            [a, b, c, d].concat()
        };
        let u = vec![0.5; n];
        p.step(1e-3, 10, &u).expect("a finite step");
        let mut arm = Arm::new(Arc::clone(&model.plant));
        let mut x = start.clone();
        let mut scratch = Rk4Scratch::new(4 * n);
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| arm.rhs(t, x, &u, dx);
        for k in 0..10 {
            rk4_step(&mut f, k as f64 * 1e-4, &mut x, 1e-4, &mut scratch).expect("finite");
        }
        let (a, b, c, d) = p.state();
        let stepped = [a, b, c, d].concat();
        assert_ne!(stepped, start);
        assert_eq!(stepped, x);
    }

    #[test]
    fn refusals_leave_the_state() {
        let mut p = SteppedPlant::at_scenario_start(&two_link()).expect("finite start");
        let n = p.n();
        let before: Vec<f64> = p.state.clone();
        assert_eq!(
            p.step(f64::NAN, 1, &vec![0.0; n]),
            Err(PlantError::BadTimeStep)
        );
        assert_eq!(p.step(1e-3, 0, &vec![0.0; n]), Err(PlantError::BadTimeStep));
        assert_eq!(
            p.step(1e-3, 1, &vec![f64::NAN; n]),
            Err(PlantError::NonFiniteTorque)
        );
        assert!(matches!(
            p.step(1e-3, 1, &vec![0.0; n + 1]),
            Err(PlantError::Length { what: "u", .. })
        ));
        let z = vec![0.0; n];
        assert_eq!(
            p.set_state(&vec![f64::INFINITY; n], &z, &z, &z),
            Err(PlantError::NonFiniteState)
        );
        assert_eq!(p.step(1e-3, 1, &vec![1e300; n]), Err(PlantError::Diverged));
        assert_eq!(p.state, before);
    }
}
