//! The sampled-data loop linearised along the reference: one controller
//! period (the controller on exact samples, u held, plant by RK4, p1, p2 by
//! forward Euler — [`crate::sampled_map`], the model's
//! `Controller::step`) differentiated at the operating point.

use crate::Gains;
use nalgebra::DMatrix;

use super::CheckError;
use super::eigen::spectral_radius;
use super::linearise::{JACOBIAN_STEP, Verdict, central_differences, operating_point};
use crate::{SimModel, sampled_map};

/// The frozen-time linearisation of one period of the sampled-data loop.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledTime {
    /// Sample time, s.
    pub t: f64,
    /// Spectral radius of ∂Φ/∂s (Φ: the state one period later).
    pub radius: f64,
    /// `|radius(h) − radius(h/10)|`: the finite-difference error.
    pub step_change_abs: f64,
}

/// The sampled-data loop linearised along the reference: at each time the
/// map Φ of one period (law on exact samples, u held, plant by RK4, p1, p2
/// by forward Euler — `crate::sampled_map`, what `Controller::step` does)
/// is differentiated at the operating point; spectral radius > 1 means a
/// small error grows from one sample to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledLinearisation {
    /// Controller rate, Hz.
    pub rate_hz: f64,
    /// RK4 steps per period.
    pub substeps: usize,
    /// One per time.
    pub times: Vec<SampledTime>,
}

impl SampledLinearisation {
    /// The time with the largest spectral radius.
    pub fn worst(&self) -> &SampledTime {
        self.times
            .iter()
            .max_by(|a, b| a.radius.total_cmp(&b.radius))
            .expect("at least one time")
    }
    /// Times whose spectral radius exceeds 1 beyond 10× its step change.
    pub fn unstable_times(&self) -> usize {
        self.times
            .iter()
            .filter(|f| f.radius > 1.0 + 10.0 * f.step_change_abs)
            .count()
    }
    /// Unstable when any radius > 1, stable when all < 1 (beyond 10× the
    /// step change), otherwise undecided.
    pub fn verdict(&self) -> Verdict {
        let tol = |f: &SampledTime| 10.0 * f.step_change_abs;
        if self.unstable_times() > 0 {
            Verdict::Unstable
        } else if self.times.iter().all(|f| f.radius < 1.0 - tol(f)) {
            Verdict::Stable
        } else {
            Verdict::Undecided
        }
    }
}

/// Largest RK4 step inside one sampling period, s.
pub const SAMPLED_RK4_STEP: f64 = 1e-4;

/// `∂Φ/∂s` of one sampled period at (t, s) by central differences.
fn sampled_jacobian(
    model: &SimModel,
    gains: &Gains,
    t: f64,
    period: f64,
    substeps: usize,
    s: &[f64],
    rel: f64,
) -> Result<DMatrix<f64>, CheckError> {
    let m = s.len();
    let map = |y: &[f64]| -> Result<Vec<f64>, CheckError> {
        let mut out = vec![0.0; m];
        sampled_map(model, gains.clone(), t, period, substeps, y, &mut out)
            .map_err(|error| CheckError::SampledMap { t, error })?;
        if out.iter().any(|x: &f64| !x.is_finite()) {
            return Err(CheckError::SampledMapNotFinite(t));
        }
        Ok(out)
    };
    central_differences(s, rel, map)
}

/// The sampled-data loop at `rate_hz` linearised at `times` equally spaced
/// sample times over the scenario (see [`SampledLinearisation`]).
pub fn linearise_sampled(
    model: &SimModel,
    gains: &Gains,
    rate_hz: f64,
    times: usize,
) -> Result<SampledLinearisation, CheckError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(CheckError::Rate(rate_hz));
    }
    if times == 0 {
        return Err(CheckError::NoTimes);
    }
    let period = 1.0 / rate_hz;
    let substeps = ((period / SAMPLED_RK4_STEP).ceil() as usize).clamp(1, 100_000);
    let duration = model.scenario.duration;
    let mut out = Vec::with_capacity(times);
    for k in 0..times {
        let t = if times == 1 {
            0.0
        } else {
            duration * k as f64 / (times - 1) as f64
        };
        out.push(sampled_time(model, gains, t, period, substeps)?);
    }
    Ok(SampledLinearisation {
        rate_hz,
        substeps,
        times: out,
    })
}

/// One sampled period linearised at the reference's operating point at
/// time `t` (one row of [`SampledLinearisation`]), `substeps` RK4 steps
/// of the plant per period.
///
/// # Errors
/// A period that cannot be simulated or a Jacobian without eigenvalues.
pub fn sampled_time(
    model: &SimModel,
    gains: &Gains,
    t: f64,
    period: f64,
    substeps: usize,
) -> Result<SampledTime, CheckError> {
    let radius = sampled_radius(model, gains, t, period, substeps, JACOBIAN_STEP)?;
    let fine = sampled_radius(model, gains, t, period, substeps, JACOBIAN_STEP / 10.0)?;
    Ok(SampledTime {
        t,
        radius,
        step_change_abs: (radius - fine).abs(),
    })
}

/// The spectral radius of one sampled period at the reference's operating
/// point at time `t`, from one Jacobian with central-difference step `rel`
/// (relative to `max(|s_j|, 1)`): [`sampled_time`] without its step check,
/// for searches that evaluate many gain sets.
///
/// # Errors
/// A period that cannot be simulated or a Jacobian without eigenvalues.
pub fn sampled_radius(
    model: &SimModel,
    gains: &Gains,
    t: f64,
    period: f64,
    substeps: usize,
    rel: f64,
) -> Result<f64, CheckError> {
    let (s, _) = operating_point(model, gains, t);
    spectral_radius(sampled_jacobian(
        model, gains, t, period, substeps, &s, rel,
    )?)
}
