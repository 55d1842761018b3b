//! Which way to move the gains: how the slowest mode of the linearised
//! continuous loop and the spectral radius of one sampled period change
//! when one gain is scaled on every joint, at the time where each is worst.
//!
//! Central differences in ln g: each gain multiplied by e^(±h), h = 0.05,
//! the others held. A negative value means raising that gain moves the
//! loop towards stability (a more negative slowest mode, a smaller
//! radius). Local and frozen-time, like the verdicts it explains: it says
//! which direction helps from here, not how far to go.

use fjcore::GAIN_NAMES;

use super::CheckError;
use super::linearise::{Linearisation, frozen_time};
use super::sampled::{SampledLinearisation, sampled_time};
use crate::{Gains, SimModel};

/// The step in ln g of the central differences.
pub const LOG_STEP: f64 = 0.05;

/// How the worst modes move with one gain.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GainSensitivity {
    /// The gain ([`GAIN_NAMES`]), scaled on every joint.
    pub gain: &'static str,
    /// d(max Re λ)/d(ln g) of the continuous loop at its worst time, 1/s.
    pub max_re: f64,
    /// d(spectral radius)/d(ln g) of one sampled period at its worst time.
    pub radius: Option<f64>,
}

/// The sensitivities of every gain, and the times they were taken at.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensitivities {
    /// The continuous loop's worst time.
    pub t: f64,
    /// The sampled loop's worst time, if one was analysed.
    pub t_sampled: Option<f64>,
    /// One entry per gain, in [`GAIN_NAMES`] order.
    pub gains: Vec<GainSensitivity>,
}

impl Sensitivities {
    /// The gains whose move helps the failing loop most, largest effect
    /// first: `(gain, raise)` with `raise` true when raising it helps.
    /// Ranked by the sampled radius when it is given, else by the slowest
    /// mode; gains with no measurable effect are left out.
    pub fn ranked(&self, by_radius: bool) -> Vec<(&'static str, bool, f64)> {
        let mut v: Vec<(&'static str, bool, f64)> = self
            .gains
            .iter()
            .filter_map(|g| {
                let d = if by_radius { g.radius? } else { g.max_re };
                (d.is_finite() && d.abs() > 1e-9).then_some((g.gain, d < 0.0, d))
            })
            .collect();
        v.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
        v
    }
}

/// One way forward: a gain to move, which way, and a value to try.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GainMove {
    /// The gain ([`GAIN_NAMES`]).
    pub gain: &'static str,
    /// True when raising it helps.
    pub raise: bool,
    /// Its sensitivity ([`Sensitivities::ranked`]).
    pub effect: f64,
    /// Its value now (the first joint's).
    pub now: f64,
    /// A value to try: twice `now` when raising, half when lowering.
    pub suggested: f64,
}

impl Sensitivities {
    /// [`Sensitivities::ranked`] as moves from `gains`: what `fj check`
    /// prints as its way forward.
    pub fn moves(&self, gains: &Gains, by_radius: bool) -> Vec<GainMove> {
        self.ranked(by_radius)
            .into_iter()
            .map(|(gain, raise, effect)| {
                let now = gains
                    .get(gain)
                    .and_then(|v| v.first())
                    .copied()
                    .unwrap_or(f64::NAN);
                let suggested = if raise { now * 2.0 } else { now / 2.0 };
                GainMove {
                    gain,
                    raise,
                    effect,
                    now,
                    suggested,
                }
            })
            .collect()
    }
}

fn scaled(gains: &Gains, gain: &str, factor: f64) -> Gains {
    let mut out = gains.clone();
    for g in out.get_mut(gain).into_iter().flatten() {
        *g *= factor;
    }
    out
}

/// The sensitivities of `gains` at the worst times of `continuous` and,
/// if given, `sampled` (with its rate and RK4 substeps).
///
/// # Errors
/// A linearisation that cannot be evaluated at a scaled gain.
pub fn sensitivities(
    model: &SimModel,
    gains: &Gains,
    continuous: &Linearisation,
    sampled: Option<&SampledLinearisation>,
) -> Result<Sensitivities, CheckError> {
    let t = continuous.worst().t;
    let t_sampled = sampled.map(|s| s.worst().t);
    let (up, down) = (LOG_STEP.exp(), (-LOG_STEP).exp());
    let mut out = Vec::with_capacity(GAIN_NAMES.len());
    for gain in GAIN_NAMES {
        let (hi, lo) = (scaled(gains, gain, up), scaled(gains, gain, down));
        let max_re = (frozen_time(model, &hi, t)?.max_re - frozen_time(model, &lo, t)?.max_re)
            / (2.0 * LOG_STEP);
        let radius = match sampled {
            Some(s) => {
                let period = 1.0 / s.rate_hz;
                let ts = s.worst().t;
                let r =
                    |g: &Gains| sampled_time(model, g, ts, period, s.substeps).map(|x| x.radius);
                Some((r(&hi)? - r(&lo)?) / (2.0 * LOG_STEP))
            }
            None => None,
        };
        out.push(GainSensitivity {
            gain,
            max_re,
            radius,
        });
    }
    Ok(Sensitivities {
        t,
        t_sampled,
        gains: out,
    })
}
