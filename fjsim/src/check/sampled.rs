//! The sampled-data loop linearised along the reference: one controller
//! period (the controller on exact samples, u held, plant by RK4, p1, p2 by
//! forward Euler — [`crate::sampled_map`], the model's
//! `Controller::step`) differentiated at the operating point.

use crate::Gains;
use nalgebra::DMatrix;

use super::CheckError;
use super::eigen::spectral_radius;
use super::linearise::{JACOBIAN_STEP, Verdict, central_differences, operating_point};
use crate::{ControllerSettings, LoopSettings, SimModel, sampled_map_with};

/// The frozen-time linearisation of one period of the sampled-data loop.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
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
    settings: &LoopSettings,
    t: f64,
    period: f64,
    substeps: usize,
    s: &[f64],
    rel: f64,
) -> Result<DMatrix<f64>, CheckError> {
    let m = s.len();
    let map = |y: &[f64]| -> Result<Vec<f64>, CheckError> {
        let mut out = vec![0.0; m];
        sampled_map_with(model, settings, t, period, substeps, y, &mut out)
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
    linearise_sampled_with(model, &LoopSettings::ideal(gains.clone()), rate_hz, times)
}

/// [`linearise_sampled`] of a delayed loop ([`LoopSettings`]).
///
/// # Errors
/// As [`linearise_sampled`].
pub fn linearise_sampled_with(
    model: &SimModel,
    settings: &LoopSettings,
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
        out.push(sampled_time_with(model, settings, t, period, substeps)?);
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
    sampled_time_with(
        model,
        &LoopSettings::ideal(gains.clone()),
        t,
        period,
        substeps,
    )
}

/// [`sampled_time`] of a delayed loop ([`LoopSettings`]).
///
/// # Errors
/// As [`sampled_time`].
pub fn sampled_time_with(
    model: &SimModel,
    settings: &LoopSettings,
    t: f64,
    period: f64,
    substeps: usize,
) -> Result<SampledTime, CheckError> {
    let radius = sampled_radius_with(model, settings, t, period, substeps, JACOBIAN_STEP)?;
    let fine = sampled_radius_with(model, settings, t, period, substeps, JACOBIAN_STEP / 10.0)?;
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
    sampled_radius_with(
        model,
        &LoopSettings::ideal(gains.clone()),
        t,
        period,
        substeps,
        rel,
    )
}

/// [`sampled_radius`] of a delayed loop ([`LoopSettings`]): the operating
/// point holds the torques sent along the reference before t.
///
/// # Errors
/// As [`sampled_radius`].
pub fn sampled_radius_with(
    model: &SimModel,
    settings: &LoopSettings,
    t: f64,
    period: f64,
    substeps: usize,
    rel: f64,
) -> Result<f64, CheckError> {
    let gains = &settings.controller.gains;
    let (mut s, _) = operating_point(model, gains, t);
    for m in 1..=settings.held_torques() {
        s.extend(torque_star(model, gains, t - m as f64 * period));
    }
    spectral_radius(sampled_jacobian(
        model, settings, t, period, substeps, &s, rel,
    )?)
}

/// The torque along the reference at t: `u* = J ẍ1* + B ẋ1* + K (x1* − q1d)`
/// (eq 2 at the operating point).
fn torque_star(model: &SimModel, gains: &Gains, t: f64) -> Vec<f64> {
    let n = model.plant.n();
    let (s, ds) = operating_point(model, gains, t);
    let p = &*model.plant;
    let (k, j, b) = (p.stiffness(), p.actuator_inertia(), p.actuator_damping());
    (0..n)
        .map(|i| j[i] * ds[3 * n + i] + b[i] * s[3 * n + i] + k[i] * (s[2 * n + i] - s[i]))
        .collect()
}

/// The delay a gain set survives in the sampled-data loop: the largest
/// loop delay of the plant at which the frozen-time linearisation stays
/// stable (spectral radius < 1 at every time), with the controller
/// compensating `compensated` periods of it (0: a controller that knows
/// nothing of its drive).
#[derive(Clone, Debug, PartialEq)]
pub struct DelayMargin {
    /// Controller rate, Hz.
    pub rate_hz: f64,
    /// The loop delay the controller was told and compensates, periods.
    pub compensated: f64,
    /// The largest stable loop delay, periods (to 0.01); `None` when the
    /// loop is not stable even at `compensated`.
    pub periods: Option<f64>,
    /// True when the loop was still stable at the end of the scan
    /// (`fjctrl::drive::MAX_DELAY` periods): `periods` is a lower bound.
    pub beyond_scan: bool,
    /// The largest spectral radius at the delays scanned: (delay, radius).
    pub scan: Vec<(f64, f64)>,
}

impl DelayMargin {
    /// [`DelayMargin::periods`] in seconds.
    pub fn seconds(&self) -> Option<f64> {
        self.periods.map(|p| p / self.rate_hz)
    }
}

/// The [`DelayMargin`] of `gains` at `rate_hz`, linearised at `times`
/// equally spaced times; the controller assumes `drive` (its loop delay
/// compensated as a step does, [`fjctrl::drive`]) or an ideal drive.
///
/// # Errors
/// As [`linearise_sampled`].
pub fn delay_margin(
    model: &SimModel,
    gains: &Gains,
    drive: Option<&fjcore::Drive<Vec<f64>>>,
    compensation: fjctrl::drive::Compensation,
    rate_hz: f64,
    times: usize,
) -> Result<DelayMargin, CheckError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(CheckError::Rate(rate_hz));
    }
    if times == 0 {
        return Err(CheckError::NoTimes);
    }
    let period = 1.0 / rate_hz;
    let substeps = ((period / SAMPLED_RK4_STEP).ceil() as usize).clamp(1, 100_000);
    let compensated = drive.map_or(0.0, fjctrl::drive::loop_delay);
    let controller = ControllerSettings {
        drive: drive.cloned(),
        compensation,
        ..ControllerSettings::new(gains.clone())
    };
    let duration = model.scenario.duration;
    let mut scan = Vec::new();
    let mut radius = |delay: f64| -> Result<f64, CheckError> {
        let settings = LoopSettings {
            controller: controller.clone(),
            plant_delay: delay,
        };
        let mut worst = 0.0f64;
        for k in 0..times {
            let t = if times == 1 {
                0.0
            } else {
                duration * k as f64 / (times - 1) as f64
            };
            let r = sampled_radius_with(model, &settings, t, period, substeps, JACOBIAN_STEP)?;
            worst = worst.max(r);
        }
        scan.push((delay, worst));
        Ok(worst)
    };
    let max = fjctrl::drive::MAX_DELAY as f64;
    let mut margin = DelayMargin {
        rate_hz,
        compensated,
        periods: None,
        beyond_scan: false,
        scan: Vec::new(),
    };
    if radius(compensated)? >= 1.0 {
        margin.scan = scan;
        return Ok(margin);
    }
    // Up in quarter periods to the first unstable delay, then bisection.
    let (mut lo, mut hi) = (compensated, None);
    let mut d = compensated;
    while d < max {
        d = (d + 0.25).min(max);
        if radius(d)? >= 1.0 {
            hi = Some(d);
            break;
        }
        lo = d;
    }
    match hi {
        None => margin.beyond_scan = true,
        Some(mut hi) => {
            while hi - lo > 0.01 {
                let mid = 0.5 * (lo + hi);
                if radius(mid)? >= 1.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
        }
    }
    margin.periods = Some(lo);
    margin.scan = scan;
    Ok(margin)
}
