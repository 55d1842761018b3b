//! The tracking stage of `fj tune` (`--track N`): the decay search's
//! objective σ is flat over gain sets whose tracking differs by several
//! times (two seeds of the Panda's search reach the same σ at gains whose
//! second-half error differs 2.5×), and it does not see the encoders at all.
//! So, from the verified gains of the decay search, a second search of the
//! same six multipliers minimises the scenario's **second-half max |e1_i|**
//! simulated at the rate with the drive designed for and the controller
//! reading the given sensors (encoder counts, noise), over the gain sets
//! that still meet every constraint of the decay search (its margin
//! included) and keep [`SIGMA_FRACTION`] of its σ. The gains it ends at
//! are verified in full like the decay search's; they are adopted only when
//! they work and track better than the decay search's gains under the same
//! sensors, with noise also on [`VALIDATION_SEEDS`] noise seeds the search
//! did not see.

use super::evaluate::{Judge, RunCheck};
use super::search::{self, Candidate, Progress};
use super::{RateResult, TuneOptions, Verification, rounded, verify};
use crate::{Gains, Sensors, SimModel};

/// The fraction of the decay search's σ the stage's gains must keep: it
/// trades decay for tracking, but not the recovery from what the scenario
/// does not show (a disturbance, a start off the path) down to the bare
/// `--margin`.
pub const SIGMA_FRACTION: f64 = 0.5;

/// Noise seeds, after the search's own, on which gains the stage found
/// with noisy sensors must also track better: a single noise realisation
/// moves the Panda's figure by ±10 %, and a search scored on one alone
/// fits it.
pub const VALIDATION_SEEDS: u64 = 3;

/// What the tracking stage is asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Track {
    /// Gain sets the stage may evaluate.
    pub evaluations: usize,
    /// What the controller reads in the scored runs.
    pub sensors: Sensors,
}

/// What the tracking stage did.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackStage {
    /// The decay search's verified gains, where the stage started.
    pub from: Gains,
    /// Their scored run: the whole scenario under the drive and sensors.
    pub from_run: RunCheck,
    /// Their verified σ, 1/s; the stage's gains keep [`SIGMA_FRACTION`] of it.
    pub from_sigma: f64,
    /// The stage's best gains (rounded), if it found any that meet the
    /// decay search's constraints.
    pub best: Option<Candidate>,
    /// Their scored run.
    pub best_run: Option<RunCheck>,
    /// Their full check.
    pub verification: Option<Verification>,
    /// Gain sets evaluated.
    pub evaluations: usize,
    /// With noisy sensors: the mean score of the decay search's gains and
    /// of the stage's best over [`VALIDATION_SEEDS`] other noise seeds.
    pub validation: Option<(f64, f64)>,
    /// The stage's gains replaced the decay search's: they work, keep the
    /// σ floor and track better, on the search's noise seed and on the
    /// validation seeds.
    pub adopted: bool,
}

/// The figure the stage minimises: second-half max |e1_i| over the joints,
/// rad (infinite for a run that stopped).
pub fn score(run: &RunCheck) -> f64 {
    if run.error.is_some() || run.half_e1_joint.is_empty() {
        f64::INFINITY
    } else {
        run.half_e1()
    }
}

/// Runs the tracking stage from `at`'s verified gains, and adopts what it
/// finds into `at` when that works and tracks better. Does nothing when
/// `at` has no working gains.
pub fn track(
    model: &SimModel,
    judge: &Judge<'_>,
    at: &mut RateResult,
    options: &TuneOptions,
    track: &Track,
    deadline: Option<std::time::Instant>,
    progress: &(dyn Fn(Progress) + Sync),
) {
    let (Some(from), Some(from_sigma)) = (
        at.works().then(|| at.best.clone()).flatten(),
        at.verification.as_ref().map(Verification::sigma),
    ) else {
        return;
    };
    let sigma_floor = SIGMA_FRACTION * from_sigma;
    let duration = model.scenario.duration;
    let scored = |g: &Gains| judge.run_sensed(model, g, duration, track.sensors);
    let mut stage = TrackStage {
        from: from.gains.clone(),
        from_run: scored(&from.gains),
        from_sigma,
        best: None,
        best_run: None,
        verification: None,
        evaluations: 0,
        validation: None,
        adopted: false,
    };
    let reference = score(&stage.from_run);
    if !reference.is_finite() || reference <= 0.0 {
        at.track = Some(stage);
        return;
    }
    // ln(score / reference): 0 at the start, below it when tracking better,
    // and at most the search's ceiling (below every infeasible cost).
    let objective = |g: &Gains| (score(&scored(g)) / reference).ln();
    // Like the decay search: a verification that fails at a corner the
    // search did not check sends it back with that corner, up to twice.
    let (mut active, mut run_corners) = (Vec::new(), Vec::new());
    for round in 0..super::ROUNDS {
        let budget = match round {
            0 => track.evaluations,
            _ => (track.evaluations / 2).max(2 * search::DIMENSIONS),
        };
        let corners = (active.clone(), run_corners.clone());
        let second = search::Second {
            objective: &objective,
            sigma_floor,
        };
        let s = search::Search::new(
            judge,
            from.gains.clone(),
            budget,
            deadline,
            corners,
            progress,
        )
        .with_objective(second);
        let outcome = s.run(&[0.0; search::DIMENSIONS], options.seed + round);
        stage.evaluations += outcome.evaluations;
        let Some(mut b) = outcome.best.filter(|b| b.evaluation.feasible()) else {
            break;
        };
        b.gains = rounded(&b.gains);
        if b.gains == from.gains {
            break;
        }
        let run = scored(&b.gains);
        let v = verify(model, judge, &b.gains, options);
        let (radius_failing, runs_failing) =
            super::newly_failing(v.as_ref(), &outcome.active_corners, &outcome.run_corners);
        stage.adopted = v
            .as_ref()
            .is_some_and(|v| v.works() && v.sigma() >= sigma_floor)
            && score(&run) < reference;
        if stage.adopted && track.sensors.noise_std > 0.0 {
            let mean = |g: &Gains| {
                (1..=VALIDATION_SEEDS)
                    .map(|k| {
                        let mut sensors = track.sensors;
                        sensors.seed = track.sensors.seed.wrapping_add(k);
                        score(&judge.run_sensed(model, g, duration, sensors))
                    })
                    .sum::<f64>()
                    / VALIDATION_SEEDS as f64
            };
            let pair = (mean(&from.gains), mean(&b.gains));
            stage.adopted = pair.1 < pair.0;
            stage.validation = Some(pair);
        }
        stage.best = Some(b);
        stage.best_run = Some(run);
        stage.verification = v;
        if stage.adopted || (radius_failing.is_empty() && runs_failing.is_empty()) {
            break;
        }
        active = outcome.active_corners;
        run_corners = outcome.run_corners;
        active.extend(radius_failing);
        run_corners.extend(runs_failing);
    }
    if let (true, Some(b)) = (stage.adopted, &stage.best) {
        at.best = Some(b.clone());
        at.verification.clone_from(&stage.verification);
    }
    at.track = Some(stage);
}
