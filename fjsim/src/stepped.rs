//! A plant advanced one sample period at a time by its caller, for loops
//! the simulator does not run itself (the C ABI's `fj_plant_step`): the
//! flexible-joint arm of `docs/control-law.md`, eqs 1–2,
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! with the [`Plant`]'s D, C, g and K, J, B, the torque u held over the
//! period (zero-order hold) and the period cut into equal classical RK4
//! steps ([`rk4_step`]). The state is `[q1, q̇1, x1, x2]` (x2 = ẋ1), the
//! layout the sampled loop integrates.
//!
//! The right-hand side is the simulator's own (`crate::dynamics::Arm`,
//! what the sampled loop integrates), and a step allocates nothing, so it
//! can sit in a caller's 1 kHz loop next to a controller step that
//! allocates nothing either: the RK4 stages, D, C and g live in buffers
//! made with the plant, and D(q1) is factorised in place.
//!
//! A real drive ([`SteppedPlant::set_drive`], [`fjcore::Drive`]) adds its
//! friction to eqs 1–2 and its actuation delay to the torque: with a
//! delay of d periods, the torque given to the step that starts at t_k
//! acts from t_k + d·T, as in the simulator's sampled loop, and over each
//! step the torques given before act in turn (whole periods and a
//! fraction: over the first part of the step the older, then the newer,
//! [`fjctrl::drive::for_each_stretch`]), each stretch in its own RK4
//! steps. The torques given are kept in a queue made with the plant
//! ([`MAX_DELAY`] + 1 of them); before the first steps it holds zeros (the
//! drive applied nothing). The measurement delay is not the plant's: the
//! caller's loop decides which state it reads when.

use std::sync::Arc;

use fjcore::Drive;
use fjctrl::drive::{MAX_DELAY, for_each_stretch};

use super::Plant;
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
    /// A drive given to [`SteppedPlant::set_drive`] is out of range: a value
    /// that does not validate ([`Drive::validate`]), a delay beyond
    /// [`MAX_DELAY`] periods, or a measurement delay (the caller's loop's,
    /// not the plant's: it must be 0).
    #[error("drive {field} is out of range")]
    BadDrive {
        /// The field (`"delay"`, `"motor_coulomb"`, …).
        field: &'static str,
    },
}

/// An arm's plant state (q1, q̇1, x1, x2) and what advancing it over one
/// period takes, allocated once: [`SteppedPlant::step`] integrates eqs 1–2
/// by RK4 with u held and allocates nothing.
pub struct SteppedPlant {
    plant: Arc<dyn Plant>,
    dynamics: Arm,
    /// The drive, if any: its friction is in `dynamics`, its delay here.
    drive: Option<Drive<Vec<f64>>>,
    /// `[q1, q̇1, x1, x2]`, 4n.
    state: Vec<f64>,
    /// The state being advanced; copied to `state` when the step succeeds.
    trial: Vec<f64>,
    scratch: Rk4Scratch,
    /// The torques given to the last `MAX_DELAY + 1` steps, a ring of rows
    /// of n: row `(newest + m) % (MAX_DELAY + 1)` is u_{k−m}.
    torques: Vec<f64>,
    /// The row of the newest torque.
    newest: usize,
}

/// Rows of [`SteppedPlant`]'s torque queue: u_k and the `MAX_DELAY` before.
const QUEUE: usize = MAX_DELAY + 1;

impl SteppedPlant {
    /// `model`'s plant at its scenario's initial state (q1, q̇1, x1, x2).
    ///
    /// # Errors
    /// An initial state without n entries or not finite.
    pub fn at_scenario_start(model: &SimModel) -> Result<Self, PlantError> {
        let n = model.plant.n();
        let mut plant = SteppedPlant {
            plant: Arc::clone(&model.plant),
            dynamics: Arm::new(Arc::clone(&model.plant)),
            drive: None,
            state: vec![0.0; 4 * n],
            trial: vec![0.0; 4 * n],
            scratch: Rk4Scratch::new(4 * n),
            torques: vec![0.0; QUEUE * n],
            newest: 0,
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

    /// The drive: `None` for an ideal one (no delay, no friction).
    pub fn drive(&self) -> Option<&Drive<Vec<f64>>> {
        self.drive.as_ref()
    }

    /// Gives the plant a real drive (`None`: an ideal one): its friction
    /// joins eqs 1–2 and [`SteppedPlant::step`] applies each torque
    /// `delay` periods after it is given (module docs). The torques given
    /// before are kept, and so is the state.
    ///
    /// # Errors
    /// A friction field without n entries ([`PlantError::Length`]); a
    /// value that does not validate, a delay beyond [`MAX_DELAY`] periods
    /// or a measurement delay other than 0 ([`PlantError::BadDrive`]).
    /// The plant is then unchanged.
    pub fn set_drive(&mut self, drive: Option<&Drive<Vec<f64>>>) -> Result<(), PlantError> {
        if let Some(d) = drive {
            let n = self.n();
            d.validate(n).map_err(|e| match e {
                fjcore::DriveError::Length {
                    field,
                    found,
                    expected,
                } => PlantError::Length {
                    what: field,
                    found,
                    expected,
                },
                fjcore::DriveError::Value { field, .. } => PlantError::BadDrive { field },
            })?;
            if d.delay > MAX_DELAY as f64 {
                return Err(PlantError::BadDrive { field: "delay" });
            }
            if d.measurement_delay != 0.0 {
                return Err(PlantError::BadDrive {
                    field: "measurement_delay",
                });
            }
        }
        self.dynamics = Arm::new(Arc::clone(&self.plant)).with_friction(drive);
        self.drive = drive.cloned();
        Ok(())
    }

    /// Advances the state by `dt` s with the torque `u` given at its
    /// start, in `substeps` classical RK4 steps of dt/substeps. With an
    /// ideal drive u is held over the step; with a delayed one the torques
    /// given before act over it where the delay puts them (module docs),
    /// the step's RK4 steps shared among those stretches by length (at
    /// least one each).
    ///
    /// # Errors
    /// A bad dt or no substeps, a `u` without n entries or not finite, and
    /// a step that fails ([`PlantError::NotPositiveDefinite`],
    /// [`PlantError::Diverged`]); the state and the torques given are then
    /// as before the call.
    pub fn step(&mut self, dt: f64, substeps: usize, u: &[f64]) -> Result<(), PlantError> {
        if !(dt.is_finite() && dt > 0.0) || substeps == 0 {
            return Err(PlantError::BadTimeStep);
        }
        let n = self.n();
        check_len("u", u, n)?;
        if !u.iter().all(|v| v.is_finite()) {
            return Err(PlantError::NonFiniteTorque);
        }
        // u goes into the row after the oldest: the row of u_{k−1−MAX_DELAY},
        // which no delay reads, so a failed step loses nothing.
        let row = (self.newest + QUEUE - 1) % QUEUE;
        self.torques[row * n..(row + 1) * n].copy_from_slice(u);
        let delay = self.drive.as_ref().map_or(0.0, |d| d.delay);
        self.trial.copy_from_slice(&self.state);
        let mut result = Ok(());
        let h_max = dt / substeps as f64;
        for_each_stretch(delay, 0.0, 1.0, |a, b, m| {
            if result.is_ok() {
                result = self.advance(row, (a * dt, b * dt), h_max, m);
            }
        });
        result?;
        self.newest = row;
        self.state.copy_from_slice(&self.trial);
        Ok(())
    }

    /// `trial` from `from` to `to` s into the step under u_{k−m} (the
    /// step's own torque is in row `row`), in RK4 steps of at most `h_max`
    /// s, at least one.
    fn advance(
        &mut self,
        row: usize,
        (from, to): (f64, f64),
        h_max: f64,
        m: usize,
    ) -> Result<(), PlantError> {
        let n = self.n();
        let at = (row + m) % QUEUE;
        let u = &self.torques[at * n..(at + 1) * n];
        let span = to - from;
        let steps = (span / h_max - 1e-9).ceil().max(1.0);
        let h = span / steps;
        let dynamics = &mut self.dynamics;
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
            dynamics.rhs(t, x, u, dx).map_err(|e| match e {
                SimError::NotPositiveDefinite { .. } => PlantError::NotPositiveDefinite,
                _ => PlantError::Diverged,
            })
        };
        for k in 0..steps as usize {
            rk4_step(
                &mut f,
                from + k as f64 * h,
                &mut self.trial,
                h,
                &mut self.scratch,
            )?;
            if !state_ok(&self.trial, f64::INFINITY) {
                return Err(PlantError::Diverged);
            }
        }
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

    fn state_of(p: &SteppedPlant) -> Vec<f64> {
        let (a, b, c, d) = p.state();
        [a, b, c, d].concat()
    }

    fn delayed(n: usize, delay: f64) -> Drive<Vec<f64>> {
        Drive {
            delay,
            ..crate::drive::ideal(n)
        }
    }

    /// A delay of one period applies each torque one step late (zeros
    /// first); one of half a period applies the older torque over the
    /// first half of the step and the newer over the second: exactly an
    /// ideal plant stepped with the torques where the delay puts them.
    #[test]
    fn a_delayed_drive_applies_the_torques_given_before() {
        let model = two_link();
        let mut ideal = SteppedPlant::at_scenario_start(&model).expect("finite start");
        let mut late = SteppedPlant::at_scenario_start(&model).expect("finite start");
        let n = late.n();
        late.set_drive(Some(&delayed(n, 1.0)))
            .expect("a valid drive");
        let torques: Vec<Vec<f64>> = (0..4).map(|k| vec![0.3 * (k + 1) as f64; n]).collect();
        let zero = vec![0.0; n];
        for (k, u) in torques.iter().enumerate() {
            late.step(1e-3, 4, u).expect("a finite step");
            let held = if k == 0 { &zero } else { &torques[k - 1] };
            ideal.step(1e-3, 4, held).expect("a finite step");
            assert_eq!(state_of(&late), state_of(&ideal), "step {k}");
        }
        let mut half = SteppedPlant::at_scenario_start(&model).expect("finite start");
        let mut ideal = SteppedPlant::at_scenario_start(&model).expect("finite start");
        half.set_drive(Some(&delayed(n, 0.5)))
            .expect("a valid drive");
        for (k, u) in torques.iter().enumerate() {
            half.step(1e-3, 4, u).expect("a finite step");
            let older = if k == 0 { &zero } else { &torques[k - 1] };
            ideal.step(0.5e-3, 2, older).expect("a finite step");
            ideal.step(0.5e-3, 2, u).expect("a finite step");
            assert_eq!(state_of(&half), state_of(&ideal), "step {k}");
        }
    }

    /// The drive's friction is the simulator's (`Arm::with_friction`).
    #[test]
    fn a_drive_with_friction_integrates_the_simulators_right_hand_side() {
        let model = two_link();
        let mut p = SteppedPlant::at_scenario_start(&model).expect("finite start");
        let n = p.n();
        let drive = Drive {
            motor_coulomb: vec![0.5; n],
            link_viscous: vec![0.2; n],
            ..crate::drive::ideal(n)
        };
        p.set_drive(Some(&drive)).expect("a valid drive");
        assert_eq!(p.drive(), Some(&drive));
        let mut x = state_of(&p);
        let u = vec![0.5; n];
        p.step(1e-3, 10, &u).expect("a finite step");
        let mut arm = Arm::new(Arc::clone(&model.plant)).with_friction(Some(&drive));
        let mut scratch = Rk4Scratch::new(4 * n);
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| arm.rhs(t, x, &u, dx);
        for k in 0..10 {
            rk4_step(&mut f, k as f64 * 1e-4, &mut x, 1e-4, &mut scratch).expect("finite");
        }
        assert_eq!(state_of(&p), x);
    }

    #[test]
    fn a_bad_drive_is_refused_and_changes_nothing() {
        let mut p = SteppedPlant::at_scenario_start(&two_link()).expect("finite start");
        let n = p.n();
        let good = delayed(n, 1.0);
        p.set_drive(Some(&good)).expect("a valid drive");
        let mut bad = good.clone();
        bad.delay = (MAX_DELAY + 1) as f64;
        assert_eq!(
            p.set_drive(Some(&bad)),
            Err(PlantError::BadDrive { field: "delay" })
        );
        bad.delay = f64::NAN;
        assert_eq!(
            p.set_drive(Some(&bad)),
            Err(PlantError::BadDrive { field: "delay" })
        );
        let mut bad = good.clone();
        bad.measurement_delay = 1.0;
        assert_eq!(
            p.set_drive(Some(&bad)),
            Err(PlantError::BadDrive {
                field: "measurement_delay"
            })
        );
        let mut bad = good.clone();
        bad.link_coulomb[0] = -1.0;
        assert_eq!(
            p.set_drive(Some(&bad)),
            Err(PlantError::BadDrive {
                field: "link_coulomb"
            })
        );
        bad.link_coulomb = vec![0.0; n + 1];
        assert!(matches!(
            p.set_drive(Some(&bad)),
            Err(PlantError::Length {
                what: "link_coulomb",
                ..
            })
        ));
        assert_eq!(p.drive(), Some(&good));
        // A failed step keeps the state and the torques given: the torque
        // that made it fail is still the one the next step applies.
        let u = vec![0.7; n];
        p.step(1e-3, 1, &u).expect("a finite step");
        let before = state_of(&p);
        assert_eq!(p.step(f64::NAN, 1, &u), Err(PlantError::BadTimeStep));
        assert_eq!(state_of(&p), before);
        assert_eq!(p.step(1e-3, 1, &vec![1e300; n]), Ok(()));
        let applied = state_of(&p);
        assert_eq!(p.step(1e-3, 1, &u), Err(PlantError::Diverged));
        assert_eq!(state_of(&p), applied);
        assert_eq!(p.step(1e-3, 1, &u), Err(PlantError::Diverged));
        p.set_drive(None).expect("an ideal drive");
        assert_eq!(p.drive(), None);
        assert_eq!(p.step(1e-3, 1, &u), Ok(()));
    }
}
