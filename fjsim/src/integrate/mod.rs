//! Fixed-step RK4 and adaptive Dormand–Prince 5(4) for `ẋ = f(t, x)`.
//!
//! The right-hand side is any `FnMut(t, x, dx) -> Result<(), E>`: it writes
//! ẋ into `dx` and may refuse a state with its own error `E` (the simulator
//! uses that for a D(q1) that is not positive definite), which is passed
//! back as [`IntegrateError::Rhs`].
//!
//! Both integrators advance a state from `t` to a requested `t_end` and land
//! on `t_end` exactly: [`Rk4::integrate`] takes equal substeps no longer
//! than its `dt`; [`Dp5::integrate`] integrates in segments, clipping the
//! last step of a segment to end on `t_end` (no dense output) while keeping
//! its own unclipped step-size proposal for the next segment. Call the
//! integrators once per output time to get samples at exact times.
//!
//! Failure is always an error, never a panic or an endless loop: a state
//! that is not finite or whose magnitude exceeds `max_abs` is
//! [`IntegrateError::Diverged`]; a step size that falls below what `f64`
//! time can resolve is [`IntegrateError::StepSizeUnderflow`]; more than
//! `max_steps` steps in one call is [`IntegrateError::TooManySteps`].
//!
//! [`Rk4`] is in [`rk4`], [`Dp5`] in [`dp5`].

pub mod dp5;
pub mod rk4;

pub use dp5::{Dp5, DpOptions};
pub use rk4::{Rk4, Rk4Scratch, rk4_step};

use core::fmt;

/// Counters of an integrator's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps (for RK4: all steps).
    pub accepted: usize,
    /// Rejected (retried) steps; always 0 for RK4.
    pub rejected: usize,
    /// Evaluations of the right-hand side.
    pub evaluations: usize,
}

impl core::ops::AddAssign for Stats {
    fn add_assign(&mut self, o: Stats) {
        self.accepted += o.accepted;
        self.rejected += o.rejected;
        self.evaluations += o.evaluations;
    }
}

/// Why an integration stopped. `E` is the right-hand side's own error.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrateError<E> {
    /// The right-hand side refused the state at time `t`.
    Rhs(E),
    /// The state became non-finite or larger than `max_abs` at about `t`.
    Diverged {
        /// Time of the last good state (or of the bad one, for RK4).
        t: f64,
    },
    /// The adaptive step size fell below what can be resolved at `t`.
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// More than `max_steps` steps (accepted plus rejected) in one call.
    TooManySteps {
        /// Time reached.
        t: f64,
    },
    /// A bad argument: a non-finite or backwards `t_end`, a bad step or tolerance.
    BadArgument(&'static str),
}

impl<E: fmt::Display> fmt::Display for IntegrateError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrateError::Rhs(e) => write!(f, "{e}"),
            IntegrateError::Diverged { t } => write!(f, "the state diverged at t = {t} s"),
            IntegrateError::StepSizeUnderflow { t, h } => {
                write!(f, "step size underflow at t = {t} s (h = {h:e} s)")
            }
            IntegrateError::TooManySteps { t } => {
                write!(f, "too many steps; stopped at t = {t} s")
            }
            IntegrateError::BadArgument(m) => write!(f, "bad integrator argument: {m}"),
        }
    }
}

impl<E: fmt::Debug + fmt::Display> std::error::Error for IntegrateError<E> {}

/// True when every component is finite and no larger than `max_abs` in magnitude.
pub(crate) fn state_ok(x: &[f64], max_abs: f64) -> bool {
    x.iter().all(|v| v.is_finite() && v.abs() <= max_abs)
}

/// Right-hand sides with known solutions, for the integrators' tests.
#[cfg(test)]
pub(crate) mod problems {
    use core::convert::Infallible;

    pub(crate) fn decay(_t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Infallible> {
        dx[0] = -2.0 * x[0];
        Ok(())
    }

    pub(crate) fn oscillator(_t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Infallible> {
        // ω = 3: x'' = −9 x.
        dx[0] = x[1];
        dx[1] = -9.0 * x[0];
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::problems::{decay, oscillator};
    use super::*;
    use core::convert::Infallible;

    #[test]
    fn failures_are_errors() {
        // Finite-time blow-up: x' = x², x(0) = 1 explodes at t = 1.
        let mut blow = |_t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), Infallible> {
            dx[0] = x[0] * x[0];
            Ok(())
        };
        let mut s = Dp5::new(
            1,
            DpOptions {
                max_abs: 1e12,
                ..DpOptions::default()
            },
        );
        let (mut t, mut x) = (0.0, [1.0]);
        let e = s.integrate(&mut blow, &mut t, &mut x, 2.0).unwrap_err();
        match e {
            IntegrateError::Diverged { t } | IntegrateError::StepSizeUnderflow { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "t = {t}")
            }
            other => panic!("{other:?}"),
        }
        // Without a magnitude limit it still stops (underflow or non-finite).
        let mut s = Dp5::new(1, DpOptions::default());
        let (mut t, mut x) = (0.0, [1.0]);
        assert!(s.integrate(&mut blow, &mut t, &mut x, 2.0).is_err());
        assert!(t < 1.0 + 1e-9);
        // RK4 on the same problem.
        let mut r = Rk4::new(1, 0.01);
        r.max_abs = 1e12;
        let (mut t, mut x) = (0.0, [1.0]);
        assert!(matches!(
            r.integrate(&mut blow, &mut t, &mut x, 2.0),
            Err(IntegrateError::Diverged { .. })
        ));
        // A step cap.
        let mut s = Dp5::new(
            2,
            DpOptions {
                max_steps: 10,
                rtol: 1e-12,
                atol: 1e-14,
                ..DpOptions::default()
            },
        );
        let (mut t, mut x) = (0.0, [1.0, 0.0]);
        assert!(matches!(
            s.integrate(&mut oscillator, &mut t, &mut x, 100.0),
            Err(IntegrateError::TooManySteps { .. })
        ));
        // The right-hand side's own error comes back.
        let mut refuse = |t: f64, _x: &[f64], dx: &mut [f64]| -> Result<(), f64> {
            if t > 0.5 {
                return Err(t);
            }
            dx[0] = 1.0;
            Ok(())
        };
        let mut s = Dp5::new(1, DpOptions::default());
        let (mut t, mut x) = (0.0, [0.0]);
        assert!(matches!(
            s.integrate(&mut refuse, &mut t, &mut x, 1.0),
            Err(IntegrateError::Rhs(tt)) if tt > 0.5
        ));
        // Bad arguments.
        let mut s = Dp5::new(1, DpOptions::default());
        let (mut t, mut x) = (1.0, [0.0]);
        assert!(matches!(
            s.integrate(&mut decay, &mut t, &mut x, 0.5),
            Err(IntegrateError::BadArgument(_))
        ));
        assert!(matches!(
            s.integrate(&mut decay, &mut t, &mut x, f64::NAN),
            Err(IntegrateError::BadArgument(_))
        ));
    }
}
