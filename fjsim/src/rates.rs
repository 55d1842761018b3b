//! The lowest controller rate at which a model's sampled-data loop is
//! stable, by bisection over simulated runs.

use super::config::{Integrator, Mode, SimConfig};
use super::run::simulate;
use super::{SimModel, Summary};

/// True when a sampled-data run of the model's scenario at `rate_hz`
/// finishes without an error and its max |e1| over the second half stays
/// below `bound` rad.
pub fn stable_at(model: &SimModel, rate_hz: f64, bound: f64, integrator: Integrator) -> bool {
    let mut cfg = SimConfig::new(model);
    cfg.mode = Mode::Sampled { rate_hz };
    cfg.integrator = integrator;
    match simulate(model, &mut cfg) {
        Ok(tr) => Summary::of(&tr).max_e1_second_half < bound,
        Err(_) => false,
    }
}

/// The lowest controller rate (Hz) at which the sampled-data loop of the
/// model's scenario is stable — no error (divergence) and second-half
/// max |e1| < 0.05 rad — found by bisection on log(rate) in [1, 1000] Hz to
/// 1 % (default integrator). Assumes stability is monotone in the rate over
/// that range; returns `f64::INFINITY` when 1 kHz itself is unstable and 1.0
/// when 1 Hz is stable.
pub fn lowest_stable_rate(model: &SimModel) -> f64 {
    lowest_stable_rate_in(model, 1.0, 1000.0, 0.01, 0.05, Integrator::default())
}

/// [`lowest_stable_rate`] with its range `[lo, hi]` Hz, relative
/// resolution `rel`, |e1| bound (rad) and integrator given.
pub fn lowest_stable_rate_in(
    model: &SimModel,
    lo: f64,
    hi: f64,
    rel: f64,
    bound: f64,
    integrator: Integrator,
) -> f64 {
    let stable = |r: f64| stable_at(model, r, bound, integrator);
    if !stable(hi) {
        return f64::INFINITY;
    }
    if stable(lo) {
        return lo;
    }
    let (mut lo, mut hi) = (lo, hi);
    while hi / lo > 1.0 + rel {
        let mid = (lo * hi).sqrt();
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}
