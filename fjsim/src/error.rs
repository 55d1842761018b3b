//! Why a simulation stops, and what diverged when it did.

use std::fmt;

use fjctrl::StepError;

use super::integrate::IntegrateError;
use super::trajectory::Trajectory;

/// A state component beyond this magnitude counts as divergence.
pub const DIVERGENCE_LIMIT: f64 = 1e12;

/// Why a simulation stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A state (or torque) became non-finite or exceeded 1e12 in magnitude,
    /// or the integrator ran out of steps (see [`MAX_STEPS_PER_SECOND`](super::MAX_STEPS_PER_SECOND))
    /// while the state grew 1000-fold or beyond 1e6.
    #[error("the simulation diverged at t ≈ {} s", round_time(*t))]
    Diverged {
        /// About when, s.
        t: f64,
    },
    /// D(q1) is not positive definite at a state reached.
    #[error("D(q1) is not positive definite at t = {t} s, q1 = {q1:?}")]
    NotPositiveDefinite {
        /// When, s.
        t: f64,
        /// The link positions.
        q1: Vec<f64>,
    },
    /// The adaptive step size underflowed.
    #[error("integrator step size underflow at t = {t} s (h = {h:e} s)")]
    StepSizeUnderflow {
        /// When, s.
        t: f64,
        /// The step size, s.
        h: f64,
    },
    /// The adaptive integrator used up its step budget
    /// ([`MAX_STEPS_PER_SECOND`](super::MAX_STEPS_PER_SECOND)) on a state that is not running away: a
    /// model too stiff for it (try RK4 with a small dt).
    #[error("integrator step limit reached at t = {t} s")]
    TooManySteps {
        /// When, s.
        t: f64,
    },
    /// The controller refused a sample for a reason other than a diverging
    /// state (which is [`SimError::Diverged`]).
    #[error("the controller refused its step at t = {} s: {error}", round_time(*t))]
    Refused {
        /// The sample time, s.
        t: f64,
        /// Why.
        error: StepError,
    },
    /// The configuration or the model cannot be run.
    #[error("cannot simulate: {0}")]
    BadConfig(String),
}

/// A time for a message: to the millisecond (the resolution of a sampled
/// run at 1 kHz, and finer than an output step), in scientific notation
/// below 1 ms.
pub fn round_time(t: f64) -> String {
    if t.abs() >= 1e-3 || t == 0.0 {
        format!("{t:.3}")
    } else {
        format!("{t:.1e}")
    }
}

/// A component of the simulated state, for saying what diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// q1, a link angle.
    LinkAngle,
    /// q̇1, a link velocity.
    LinkVelocity,
    /// x1, an actuator angle.
    ActuatorAngle,
    /// x2, an actuator velocity.
    ActuatorVelocity,
    /// p1, the link-velocity observer's state (r̂1 = p1 + l1 e1).
    ObserverP1,
    /// p2, the actuator-velocity observer's state (x̂2 = p2 + l2 x1).
    ObserverP2,
    /// u, the torque the law asks for.
    Torque,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::LinkAngle => "q1 (link angle, rad)",
            Quantity::LinkVelocity => "q̇1 (link velocity, rad/s)",
            Quantity::ActuatorAngle => "x1 (actuator angle, rad)",
            Quantity::ActuatorVelocity => "x2 (actuator velocity, rad/s)",
            Quantity::ObserverP1 => "p1 (state of the link-velocity observer, r̂1 = p1 + l1 e1)",
            Quantity::ObserverP2 => "p2 (state of the actuator-velocity observer, x̂2 = p2 + l2 x1)",
            Quantity::Torque => "u (torque, N·m)",
        })
    }
}

/// How the diverging component showed it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Passed {
    /// It became NaN or infinite.
    NotFinite,
    /// Its magnitude exceeded [`DIVERGENCE_LIMIT`].
    Limit,
    /// No component passed a bound, but the integrator could not go on
    /// (its step budget used up while the state ran away, or its next step
    /// not finite): the component is the largest one.
    Largest,
}

/// What diverged: which state of which joint passed which bound, and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Divergence {
    /// When, s (the time of the state examined).
    pub t: f64,
    /// Which state.
    pub quantity: Quantity,
    /// The joint, 0-based (joint `joint + 1` of the model file).
    pub joint: usize,
    /// Its value.
    pub value: f64,
    /// How it diverged.
    pub passed: Passed,
}

impl Divergence {
    /// The first component of `parts` (in order) that is not finite, else
    /// the first beyond [`DIVERGENCE_LIMIT`], else the largest in magnitude;
    /// `None` when there are no components.
    pub fn locate(t: f64, parts: &[(Quantity, &[f64])]) -> Option<Divergence> {
        let at = |passed, q: Quantity, i: usize, v: f64| Divergence {
            t,
            quantity: q,
            joint: i,
            value: v,
            passed,
        };
        let all = || {
            parts
                .iter()
                .flat_map(|(q, v)| v.iter().enumerate().map(move |(i, x)| (*q, i, *x)))
        };
        if let Some((q, i, v)) = all().find(|(_, _, v)| !v.is_finite()) {
            return Some(at(Passed::NotFinite, q, i, v));
        }
        if let Some((q, i, v)) = all().find(|(_, _, v)| v.abs() > DIVERGENCE_LIMIT) {
            return Some(at(Passed::Limit, q, i, v));
        }
        all()
            .fold(None, |best: Option<(Quantity, usize, f64)>, c| match best {
                Some(b) if b.2.abs() >= c.2.abs() => Some(b),
                _ => Some(c),
            })
            .map(|(q, i, v)| at(Passed::Largest, q, i, v))
    }

    /// What diverged and how, without the time: `p2 (…) of joint 1
    /// reached -1.03e12, beyond the divergence bound ±1e12`.
    pub fn what(&self) -> String {
        let what = format!("{} of joint {}", self.quantity, self.joint + 1);
        match self.passed {
            Passed::NotFinite => format!("{what} became {}", self.value),
            Passed::Limit => format!(
                "{what} reached {:.2e}, beyond the divergence bound ±{DIVERGENCE_LIMIT:.0e}",
                self.value
            ),
            Passed::Largest => format!(
                "the integrator could not go on (ever shorter steps: a state running away); the largest state was {what} = {:.2e}",
                self.value
            ),
        }
    }
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at t ≈ {} s", self.what(), round_time(self.t))
    }
}

/// A run that stopped early: why, what diverged (for a divergence), and
/// the trajectory up to the last output sample before the stop.
#[derive(Clone, Debug, PartialEq)]
pub struct Stopped {
    /// Why it stopped.
    pub error: SimError,
    /// For [`SimError::Diverged`]: which state passed which bound.
    pub divergence: Option<Divergence>,
    /// The output samples recorded before the stop (empty when the
    /// configuration was refused).
    pub trajectory: Trajectory,
}

impl fmt::Display for Stopped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.error)?;
        if let Some(d) = &self.divergence {
            write!(f, ": {}", d.what())?;
        }
        Ok(())
    }
}

impl std::error::Error for Stopped {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

impl From<IntegrateError<SimError>> for SimError {
    fn from(e: IntegrateError<SimError>) -> Self {
        match e {
            IntegrateError::Rhs(e) => e,
            IntegrateError::Diverged { t } => SimError::Diverged { t },
            IntegrateError::StepSizeUnderflow { t, h } => SimError::StepSizeUnderflow { t, h },
            IntegrateError::TooManySteps { t } => SimError::TooManySteps { t },
            IntegrateError::BadArgument(m) => SimError::BadConfig(m.to_string()),
        }
    }
}

/// A run that stopped, with what diverged when it did.
pub(crate) type Stop = (SimError, Option<Divergence>);

/// A stop for `e`; a divergence is located among `parts`.
pub(crate) fn stop(e: SimError, parts: &[(Quantity, &[f64])]) -> Stop {
    match e {
        SimError::Diverged { t } => (e, Divergence::locate(t, parts)),
        e => (e, None),
    }
}

/// `Ok` when every entry is finite and within [`DIVERGENCE_LIMIT`], else
/// [`SimError::Diverged`] at `t`.
pub(crate) fn check_finite(t: f64, v: &[f64]) -> Result<(), SimError> {
    if v.iter()
        .all(|x| x.is_finite() && x.abs() <= DIVERGENCE_LIMIT)
    {
        Ok(())
    } else {
        Err(SimError::Diverged { t })
    }
}

/// The named parts of a plant state `[q1, q̇1, x1, x2]` and, if given,
/// the observer states.
pub(crate) fn parts<'a>(
    n: usize,
    plant: &'a [f64],
    p: Option<(&'a [f64], &'a [f64])>,
) -> Vec<(Quantity, &'a [f64])> {
    let part = |k: usize| plant.get(k * n..(k + 1) * n).unwrap_or(&[]);
    let mut out = vec![
        (Quantity::LinkAngle, part(0)),
        (Quantity::LinkVelocity, part(1)),
        (Quantity::ActuatorAngle, part(2)),
        (Quantity::ActuatorVelocity, part(3)),
    ];
    if let Some((p1, p2)) = p {
        out.push((Quantity::ObserverP1, p1));
        out.push((Quantity::ObserverP2, p2));
    }
    out
}
