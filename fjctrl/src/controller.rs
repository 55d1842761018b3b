//! The run-time controller: observer states, reset, sampled-data step.
//!
//! Everything here is fixed-size (`[T; N]`), allocation-free and
//! panic-free; the generated model modules supply the law itself through
//! [`ArmModel`].

use crate::arm_model::ArmModel;
use crate::reference::ReferenceSample;

pub use fjcore::Gains;

/// Everything the law reads at one instant, `[T; N]` per input
/// ([`fjcore::LawInputs`]).
pub type LawInputs<T, const N: usize> = fjcore::LawInputs<[T; N]>;

/// The law's outputs u, ṗ1, ṗ2 and v, `[T; N]` each
/// ([`fjcore::ControlOutput`]).
pub type ControlOutput<T, const N: usize> = fjcore::ControlOutput<[T; N]>;

/// A model file's default simulation scenario, fixed-size
/// ([`fjcore::Scenario`]).
pub type Scenario<const N: usize> = fjcore::Scenario<[f64; N], crate::reference::Reference<N>>;

/// Why a [`Controller::step`] or [`Controller::reset`] was refused. The
/// controller's state is left unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// A measurement (q1 or x1) is NaN or infinite.
    NonFiniteMeasurement,
    /// A reference value is NaN or infinite.
    NonFiniteReference,
    /// `dt` is not a finite positive number.
    BadTimeStep,
    /// `dt` is larger than [`Controller::max_dt`]: one forward-Euler step
    /// that long would overshoot the observers' own decay (the state would
    /// be corrupted, not merely inaccurate). Re-[`Controller::reset`] after
    /// a stall instead.
    TimeStepTooLarge,
    /// A torque limit in [`Controller::torque_limits`] is not a finite
    /// positive number.
    BadTorqueLimit,
    /// The law produced a non-finite torque or state derivative.
    NonFiniteOutput,
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StepError::NonFiniteMeasurement => "a measurement is not finite",
            StepError::NonFiniteReference => "a reference value is not finite",
            StepError::BadTimeStep => "the time step is not a finite positive number",
            StepError::TimeStepTooLarge => {
                "the time step is longer than the observers allow (Controller::max_dt)"
            }
            StepError::BadTorqueLimit => "a torque limit is not a finite positive number",
            StepError::NonFiniteOutput => "the control law produced a non-finite value",
        })
    }
}

fn all_finite<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn reference_finite<const N: usize>(r: &ReferenceSample<N>) -> bool {
    all_finite(&r.q1d)
        && all_finite(&r.q1d_dot)
        && all_finite(&r.q1d_ddot)
        && all_finite(&r.q1d_d3)
        && all_finite(&r.q1d_d4)
}

/// `u` clamped to `[−limit_i, limit_i]` per joint (unchanged without limits).
pub fn saturate<const N: usize>(u: &[f64; N], limits: Option<&[f64; N]>) -> [f64; N] {
    let mut out = *u;
    if let Some(lim) = limits {
        for i in 0..N {
            if out[i] > lim[i] {
                out[i] = lim[i];
            } else if out[i] < -lim[i] {
                out[i] = -lim[i];
            }
        }
    }
    out
}

/// The paper's position-only controller for the arm `M`: observer states
/// p1 and p2 and run-time gains.
#[derive(Debug)]
pub struct Controller<M: ArmModel<N>, const N: usize> {
    /// Gains in use; may be changed between steps.
    pub gains: Gains<f64>,
    /// Link velocity observer state.
    pub p1: [f64; N],
    /// Actuator velocity observer state.
    pub p2: [f64; N],
    /// Per-joint torque limits: `step` applies `u_i` clamped to
    /// `[−limit_i, limit_i]` and drives the actuator observer (eq 24) with
    /// the torque applied. `None`: no limit. Starts as the model file's
    /// `[limits] torque` ([`ArmModel::TORQUE_LIMITS`]).
    pub torque_limits: Option<[f64; N]>,
    model: core::marker::PhantomData<M>,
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
    }
}

impl<M: ArmModel<N>, const N: usize> Controller<M, N> {
    /// A controller with the given gains and zero observer states; call
    /// [`Controller::reset`] with the first measurement before stepping.
    pub fn new(gains: Gains<f64>) -> Self {
        Controller {
            gains,
            p1: [0.0; N],
            p2: [0.0; N],
            torque_limits: M::TORQUE_LIMITS,
            model: core::marker::PhantomData,
        }
    }

    /// A controller with the model file's default gains.
    pub fn with_default_gains() -> Self {
        Self::new(M::DEFAULT_GAINS)
    }

    /// Starts the observers from the first measurement, assuming the arm is
    /// at rest (`docs/control-law.md`, "Observer start"): `r̂1(0) = λ1 e1(0) − q̇1d(0)`,
    /// so `p1(0) = r̂1(0) − l1 e1(0)`; `x̂2(0) = 0`, so `p2(0) = −l2 x1(0)`.
    pub fn reset(
        &mut self,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<N>,
    ) -> Result<(), StepError> {
        if !all_finite(q1) || !all_finite(x1) {
            return Err(StepError::NonFiniteMeasurement);
        }
        if !reference_finite(r) {
            return Err(StepError::NonFiniteReference);
        }
        let g = &self.gains;
        for i in 0..N {
            let e1 = q1[i] - r.q1d[i];
            let r1_hat = g.lambda1 * e1 - r.q1d_dot[i];
            self.p1[i] = r1_hat - g.l1 * e1;
            self.p2[i] = -g.l2 * x1[i];
        }
        Ok(())
    }

    /// The continuous-time law at the current state: (u, ṗ1, ṗ2).
    pub fn derivative(
        &self,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<N>,
    ) -> ControlOutput<f64, N> {
        M::control(&r.law_inputs(*q1, *x1, self.p1, self.p2), &self.gains)
    }

    /// The longest time step [`Controller::step`] accepts, s:
    /// `1 / max(l1, l2 + max_i B_i/J_i)`. p1's own dynamics are
    /// `ṗ1 = −l1 p1 + …` (eq 11 with r̂1 = p1 + l1 e1) and p2's
    /// `ṗ2 = −(l2 + J⁻¹B) p2 + …` (eq 24 with x̂2 = p2 + l2 x1), so a forward
    /// Euler step multiplies their own mode by `1 − dt·l`: beyond this dt
    /// the factor turns negative (the estimate overshoots every step) and
    /// at twice it the observer diverges whatever the arm does. A dt below
    /// this is not thereby stable: the closed loop needs a much faster rate
    /// (two_link: ≥ 331 Hz against this bound's 128 Hz; `fj simulate --rate`).
    pub fn max_dt(&self) -> f64 {
        let g = &self.gains;
        let mut fastest = g.l1;
        for i in 0..N {
            let own = g.l2 + M::ACTUATOR_DAMPING[i] / M::ACTUATOR_INERTIA[i];
            if own > fastest {
                fastest = own;
            }
        }
        if fastest > 0.0 { 1.0 / fastest } else { 0.0 }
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
    pub fn step(
        &mut self,
        dt: f64,
        q1: &[f64; N],
        x1: &[f64; N],
        r: &ReferenceSample<N>,
    ) -> Result<[f64; N], StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::BadTimeStep);
        }
        // A NaN max_dt (NaN gains) refuses the step too.
        let max_dt = self.max_dt();
        if dt > max_dt || max_dt.is_nan() {
            return Err(StepError::TimeStepTooLarge);
        }
        if let Some(lim) = &self.torque_limits
            && !lim.iter().all(|l| l.is_finite() && *l > 0.0)
        {
            return Err(StepError::BadTorqueLimit);
        }
        if !all_finite(q1) || !all_finite(x1) {
            return Err(StepError::NonFiniteMeasurement);
        }
        if !reference_finite(r) {
            return Err(StepError::NonFiniteReference);
        }
        let out = self.derivative(q1, x1, r);
        if !all_finite(&out.u) || !all_finite(&out.p1_dot) || !all_finite(&out.p2_dot) {
            return Err(StepError::NonFiniteOutput);
        }
        let applied = saturate(&out.u, self.torque_limits.as_ref());
        let mut p2_dot = out.p2_dot;
        if applied != out.u {
            // Saturated: eq 24 with the applied torque and, on a clipped
            // joint, without v (see the method docs).
            for i in 0..N {
                if applied[i] != out.u[i] {
                    p2_dot[i] += (applied[i] - out.u[i]) / M::ACTUATOR_INERTIA[i] - out.v[i];
                }
            }
            if !all_finite(&p2_dot) {
                return Err(StepError::NonFiniteOutput);
            }
        }
        for (p, d) in self.p1.iter_mut().zip(&out.p1_dot) {
            *p += dt * d;
        }
        for (p, d) in self.p2.iter_mut().zip(&p2_dot) {
            *p += dt * d;
        }
        Ok(applied)
    }
}
