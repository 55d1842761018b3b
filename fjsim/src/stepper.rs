//! The integrator a run uses, one interval (output or sample time to the
//! next) at a time, with the step budget that tells a diverging run from a
//! stiff one.

use super::config::Integrator;
use super::error::{DIVERGENCE_LIMIT, SimError};
use super::integrate::{Dp5, DpOptions, IntegrateError, Rk4, Stats};

/// Step budget of the adaptive integrator between two consecutive
/// output/sample times: this many steps per simulated second, and at least
/// [`MIN_STEPS_PER_INTERVAL`]. The paper's models need about 5 000 per
/// second; a run that exhausts the budget is almost always one diverging
/// into ever faster motion (link velocities of 1e6 rad/s make the Coriolis
/// term demand ever shorter steps long before any state reaches 1e12).
pub const MAX_STEPS_PER_SECOND: f64 = 1e6;
/// Smallest step budget of one interval.
pub const MIN_STEPS_PER_INTERVAL: usize = 10_000;

/// The chosen integrator, stepping one interval at a time.
pub(crate) enum Stepper {
    Dp(Dp5),
    Rk(Rk4),
}

impl Stepper {
    pub(crate) fn new(len: usize, integrator: Integrator) -> Result<Self, SimError> {
        match integrator {
            Integrator::DormandPrince { rtol, atol } => {
                if !(rtol.is_finite() && atol.is_finite() && rtol >= 0.0 && atol >= 0.0)
                    || rtol + atol == 0.0
                {
                    return Err(SimError::BadConfig(format!(
                        "Dormand–Prince tolerances rtol = {rtol}, atol = {atol}: need finite, ≥ 0, not both 0"
                    )));
                }
                Ok(Stepper::Dp(Dp5::new(
                    len,
                    DpOptions {
                        rtol,
                        atol,
                        max_abs: DIVERGENCE_LIMIT,
                        ..DpOptions::default()
                    },
                )))
            }
            Integrator::Rk4 { dt } => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(SimError::BadConfig(format!("RK4 dt = {dt}: need > 0")));
                }
                let mut r = Rk4::new(len, dt);
                r.max_abs = DIVERGENCE_LIMIT;
                Ok(Stepper::Rk(r))
            }
        }
    }

    pub(crate) fn integrate<F>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut [f64],
        t_end: f64,
    ) -> Result<(), SimError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), SimError>,
    {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        match self {
            Stepper::Dp(s) => {
                let budget = ((t_end - *t) * MAX_STEPS_PER_SECOND).ceil();
                s.opts.max_steps = MIN_STEPS_PER_INTERVAL.max(budget.min(1e12) as usize);
                s.integrate(f, t, x, t_end)
            }
            Stepper::Rk(s) => s.integrate(f, t, x, t_end),
        }
        .map_err(|e| match e {
            // Out of steps with a state 1000× larger than at the interval's
            // start (or beyond 1e6): a run diverging into ever faster
            // motion, not a merely stiff one.
            IntegrateError::TooManySteps { t }
                if x.iter()
                    .any(|v| v.abs() > 1e3 * (1.0 + scale) || v.abs() > 1e6) =>
            {
                SimError::Diverged { t }
            }
            e => SimError::from(e),
        })
    }

    /// The right-hand side changes discontinuously here (new held u).
    pub(crate) fn restart(&mut self) {
        if let Stepper::Dp(s) = self {
            s.restart();
        }
    }

    pub(crate) fn stats(&self) -> Stats {
        match self {
            Stepper::Dp(s) => s.stats,
            Stepper::Rk(s) => s.stats,
        }
    }
}
