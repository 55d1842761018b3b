//! The run-time controller: observer states, reset, sampled-data step.
//!
//! Everything here is fixed-size (`[T; N]`), allocation-free and
//! panic-free; the generated model modules supply the law itself through
//! [`ArmModel`], and [`crate::step`] the observer start, saturation and
//! forward-Euler update the step is made of.

use crate::arm_model::ArmModel;
use crate::drive::{self, Compensation, DelayedSettings, DriveModel, MAX_DELAY, TorqueHistory};
use crate::reference::ReferenceSample;
use crate::step::{self, StepOptions, StepSettings, Stepped};

pub use crate::step::StepError;

/// The paper's gains, one value per joint: `gains.kd[i]` is kd of joint i
/// ([`fjcore::Gains`]). [`fjcore::Gains::per_joint`] makes the same value
/// for every joint from scalar gains.
pub type Gains<T, const N: usize> = fjcore::Gains<[T; N]>;

/// Everything the law reads at one instant, `[T; N]` per input
/// ([`fjcore::LawInputs`]).
pub type LawInputs<T, const N: usize> = fjcore::LawInputs<[T; N]>;

/// The law's outputs u, ṗ1, ṗ2 and v, `[T; N]` each
/// ([`fjcore::ControlOutput`]).
pub type ControlOutput<T, const N: usize> = fjcore::ControlOutput<[T; N]>;

/// A model file's default simulation scenario, fixed-size
/// ([`fjcore::Scenario`]).
pub type Scenario<const N: usize> = fjcore::Scenario<[f64; N], crate::reference::Reference<N>>;

/// `u` clamped to `[−limit_i, limit_i]` per joint (unchanged without limits).
pub fn saturate<const N: usize>(u: &[f64; N], limits: Option<&[f64; N]>) -> [f64; N] {
    let mut out = *u;
    step::saturate(&mut out, limits.map(|l| &l[..]));
    out
}

/// The paper's position-only controller for the arm `M`: observer states
/// p1 and p2 and run-time gains.
#[derive(Debug)]
pub struct Controller<M: ArmModel<N>, const N: usize> {
    /// Gains in use; may be changed between steps.
    pub gains: Gains<f64, N>,
    /// Link velocity observer state.
    pub p1: [f64; N],
    /// Actuator velocity observer state.
    pub p2: [f64; N],
    /// Per-joint torque limits: `step` applies `u_i` clamped to
    /// `[−limit_i, limit_i]` and drives the actuator observer (eq 24) with
    /// the torque applied. `None`: no limit. Starts as the model file's
    /// `[limits] torque` ([`ArmModel::TORQUE_LIMITS`]).
    pub torque_limits: Option<[f64; N]>,
    /// The drive the controller assumes between its torque and the arm
    /// ([`fjcore::Drive`]): with a loop delay (`delay +
    /// measurement_delay > 0` periods) a step feeds the observers the
    /// torque that acts on the measured interval and, as
    /// [`Controller::compensation`] says, predicts over the delay and adds
    /// friction feed-forward ([`crate::drive`]). Starts as the model
    /// file's `[drive]` ([`fjcore::Drive::IDEAL`] without one).
    pub drive: fjcore::Drive<[f64; N]>,
    /// What a step does about the drive.
    pub compensation: Compensation,
    /// The torques sent in the last [`MAX_DELAY`] steps, newest first.
    history: [[f64; N]; MAX_DELAY],
    model: core::marker::PhantomData<M>,
}

/// Eq 1 of the arm `M`, as a delayed step's prediction integrates it: D's
/// Cholesky factor and `h = C q̇1 + g` at the prediction's start.
struct ModelLink<M, const N: usize> {
    factor: [[f64; N]; N],
    h: [f64; N],
    model: core::marker::PhantomData<M>,
}

impl<M: ArmModel<N>, const N: usize> drive::LinkDynamics for ModelLink<M, N> {
    fn freeze(&mut self, q1: &[f64], dq1: &[f64], diag: &mut [f64]) -> bool {
        let (Ok(q), Ok(w)) = (<[f64; N]>::try_from(q1), <[f64; N]>::try_from(dq1)) else {
            return false;
        };
        self.factor = M::inertia(&q);
        let c = M::coriolis(&q, &w);
        let g = M::gravity(&q);
        for i in 0..N {
            self.h[i] = g[i] + (0..N).map(|j| c[i][j] * w[j]).sum::<f64>();
            if let Some(d) = diag.get_mut(i) {
                *d = self.factor[i][i];
            }
        }
        self.h.iter().all(|v| v.is_finite())
            && drive::cholesky_factor(self.factor.as_flattened_mut(), N)
    }
    fn frozen_accel(&self, f: &[f64], ddq1: &mut [f64]) {
        for ((a, f), h) in ddq1.iter_mut().zip(f).zip(&self.h) {
            *a = f - h;
        }
        drive::cholesky_apply(self.factor.as_flattened(), ddq1);
    }
}

// By hand: `M` is only a marker, so no `M: Clone`/`M: PartialEq` bound.
impl<M: ArmModel<N>, const N: usize> Clone for Controller<M, N> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M: ArmModel<N>, const N: usize> Copy for Controller<M, N> {}
impl<M: ArmModel<N>, const N: usize> PartialEq for Controller<M, N> {
    fn eq(&self, other: &Self) -> bool {
        self.gains == other.gains
            && self.p1 == other.p1
            && self.p2 == other.p2
            && self.torque_limits == other.torque_limits
            && self.drive == other.drive
            && self.compensation == other.compensation
            && self.history == other.history
    }
}

impl<M: ArmModel<N>, const N: usize> Controller<M, N> {
    /// A controller with the given gains and zero observer states; call
    /// [`Controller::reset`] with the first measurement before stepping.
    pub fn new(gains: Gains<f64, N>) -> Self {
        Controller {
            gains,
            p1: [0.0; N],
            p2: [0.0; N],
            torque_limits: M::TORQUE_LIMITS,
            drive: match M::DRIVE {
                Some(d) => d,
                None => fjcore::Drive::IDEAL,
            },
            compensation: Compensation::default(),
            history: [[0.0; N]; MAX_DELAY],
            model: core::marker::PhantomData,
        }
    }

    /// A controller with the model file's default gains.
    pub fn with_default_gains() -> Self {
        Self::new(M::DEFAULT_GAINS)
    }

    /// Starts the observers from the first measurement, assuming the arm is
    /// at rest ([`step::observer_start`]): `r̂1(0) = λ1 e1(0) − q̇1d(0)`,
    /// so `p1(0) = r̂1(0) − l1 e1(0)`; `x̂2(0) = 0`, so `p2(0) = −l2 x1(0)`.
    ///
    /// # Errors
    /// A non-finite measurement or reference value; the state is unchanged.
    pub fn reset(
        &mut self,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<[f64; N]>,
    ) -> Result<(), StepError> {
        step::check_inputs(&LawInputs::new(*q1, *x1, self.p1, self.p2, *r))?;
        step::observer_start(
            &self.gains,
            q1,
            x1,
            &r.q1d,
            &r.q1d_dot,
            &mut self.p1,
            &mut self.p2,
        );
        self.history = [[0.0; N]; MAX_DELAY];
        Ok(())
    }

    /// The continuous-time law at the current state: (u, ṗ1, ṗ2).
    pub fn derivative(
        &self,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<[f64; N]>,
    ) -> ControlOutput<f64, N> {
        M::control(&LawInputs::new(*q1, *x1, self.p1, self.p2, *r), &self.gains)
    }

    /// The torques sent in the last [`MAX_DELAY`] steps, newest first
    /// (row m − 1 is u_{k−m}; zero before the first steps).
    pub fn torque_history(&self) -> &[[f64; N]; MAX_DELAY] {
        &self.history
    }

    /// Sets the torques sent before (newest first), e.g. to linearise a
    /// delayed loop about a given state.
    pub fn set_torque_history(&mut self, history: [[f64; N]; MAX_DELAY]) {
        self.history = history;
    }

    /// The longest time step [`Controller::step`] accepts, s:
    /// `1 / max_i max(l1_i, l2_i + B_i/J_i)` ([`step::max_dt`]): beyond it the
    /// forward-Euler factor of the observers' own decay turns negative. A
    /// dt below this is not thereby stable: the closed loop needs a much
    /// faster rate (two_link: ≥ 331 Hz against this bound's 128 Hz;
    /// `fj simulate --rate`, `fj check --rate`).
    pub fn max_dt(&self) -> f64 {
        step::max_dt(&self.gains, &M::ACTUATOR_INERTIA, &M::ACTUATOR_DAMPING)
    }

    /// One sampled-data step: computes u from the measurements, clamps it
    /// to the torque limits, then advances p1 and p2 over `dt` seconds by
    /// forward Euler with the applied u held (zero-order hold). Returns the
    /// torque to apply until the next sample. On error nothing changes.
    ///
    /// On a joint whose torque is clipped, ṗ2 (eq 24) is taken with the
    /// applied torque and without the auxiliary signal v:
    /// `ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u_applied`, the plain
    /// observer whose error obeys `x̃̇2 = −(l2 + J⁻¹B) x̃2` whatever the
    /// torque. Both parts matter (tests/robustness.rs): fed the commanded
    /// torque, x̂2 follows an actuator that does not exist; fed the applied
    /// torque but keeping v = z1 + (k1 + l2) z2 — which eq 28 cancels
    /// inside u, and a frozen u no longer does — x̂2 has positive feedback
    /// at rate ≈ k1 − J⁻¹B and the loop diverges within a fraction of a
    /// second of the first clip.
    ///
    /// # Errors
    /// See [`step::step`]; a `dt` beyond [`Controller::max_dt`] is refused.
    pub fn step(
        &mut self,
        dt: f64,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<[f64; N]>,
    ) -> Result<[f64; N], StepError> {
        self.step_with(dt, q1, x1, r, StepOptions::default())
            .map(|s| s.output.u)
    }

    /// [`Controller::step`] with its options spelled out, returning
    /// everything the step computed (u applied, ṗ1, ṗ2 as integrated, v)
    /// and whether a limit clipped. `StepOptions::default()` is
    /// [`Controller::step`]; the other options are for comparisons in
    /// simulation (a real-time loop has no use for them).
    ///
    /// # Errors
    /// See [`step::step`].
    pub fn step_with(
        &mut self,
        dt: f64,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<[f64; N]>,
        options: StepOptions,
    ) -> Result<Stepped<[f64; N]>, StepError> {
        let gains = self.gains;
        let feedforward = self.compensation.friction_feedforward;
        if drive::loop_delay(&self.drive) == 0.0 {
            let settings = StepSettings {
                dt,
                max_dt: (!options.allow_long_steps).then(|| self.max_dt()),
                torque_limits: self.torque_limits.as_ref().map(|l| &l[..]),
                actuator_inertia: &M::ACTUATOR_INERTIA,
                observer_torque: options.observer_torque,
            };
            let x = LawInputs::new(*q1, *x1, self.p1, self.p2, *r);
            let drive = &self.drive;
            return step::step(&settings, &x, &mut self.p1, &mut self.p2, |x| {
                let mut out = M::control(x, &gains);
                if feedforward {
                    for i in 0..N {
                        let x2_hat = x.p2[i] + gains.l2[i] * x.x1[i];
                        out.u[i] +=
                            drive::coulomb(drive.motor_coulomb[i], x2_hat, drive.friction_velocity);
                    }
                }
                out
            });
        }
        let drive_ref = self.drive.as_ref::<[f64]>();
        let settings = DelayedSettings {
            dt,
            max_dt: (!options.allow_long_steps).then(|| self.max_dt()),
            torque_limits: self.torque_limits.as_ref().map(|l| &l[..]),
            model: DriveModel {
                stiffness: &M::STIFFNESS,
                actuator_inertia: &M::ACTUATOR_INERTIA,
                actuator_damping: &M::ACTUATOR_DAMPING,
                drive: &drive_ref,
            },
            compensation: self.compensation,
        };
        let x = fjcore::LawInputs {
            q1: &q1[..],
            x1: &x1[..],
            p1: &self.p1[..],
            p2: &self.p2[..],
            q1d: &r.q1d[..],
            q1d_dot: &r.q1d_dot[..],
            q1d_ddot: &r.q1d_ddot[..],
            q1d_d3: &r.q1d_d3[..],
            q1d_d4: &r.q1d_d4[..],
        };
        let (mut p1, mut p2, mut history) = (self.p1, self.p2, self.history);
        let mut scratch = [[0.0; N]; drive::SCRATCH_PER_JOINT];
        let stepped = drive::delayed_step(
            &settings,
            &gains,
            &x,
            &mut p1,
            &mut p2,
            &mut TorqueHistory {
                torques: history.as_flattened_mut(),
            },
            scratch.as_flattened_mut(),
            &mut ModelLink::<M, N> {
                factor: [[0.0; N]; N],
                h: [0.0; N],
                model: core::marker::PhantomData,
            },
            |x| {
                // Every part has N entries: they are this step's arrays or
                // the scratch cut into N.
                let a = x.map(|v| <[f64; N]>::try_from(v).unwrap_or([f64::NAN; N]));
                M::control(&a, &gains)
            },
        )?;
        (self.p1, self.p2, self.history) = (p1, p2, history);
        Ok(stepped)
    }
}
