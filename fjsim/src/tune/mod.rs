//! `fj tune`: gains that work on the arm at a controller rate, or an
//! honest "none found, and why".
//!
//! A gain set works when ([`evaluate`], cheapest first):
//! 1. the forward-Euler observers are well inside their own bound:
//!    `max_i max(l1_i, l2_i + B_i/J_i) · dt ≤ 0.5`;
//! 2. the sampled-data loop at the rate — one `Controller::step` period,
//!    linearised along the scenario's reference as `fj check --rate` does —
//!    has spectral radius `≤ e^(−margin/rate)` at every search time, and
//!    the continuous loop's slowest mode is `≤ −margin`;
//! 3. the sampled loop stays stable (decay rate ≥ 0.2 · margin) at the 32
//!    corners of ±S mismatch of D/C, g, K, J, B;
//! 4. the scenario simulated at the rate under the torque limits finishes,
//!    clips the torque at no more than 2 % of the samples, and tracks
//!    (max |e1_i| over its last quarter below 0.05 rad); without torque
//!    limits, it asks no joint more peak torque than the starting gains do
//!    (so tuning never trades torque for speed where nothing bounds it).
//!
//! Among those it maximises σ = min(−rate · ln ρ, −max Re λ), the slowest
//! decay rate of the linearised loops, with the peak torque (against the
//! limits) as tie-breaker ([`search`]). The search starts from the better of
//! the given gains and a structured first guess ([`guess`]); when nothing
//! it finds at the requested rate works, each joint is tuned alone and the
//! whole arm searched again from the joints' gains together ([`joints`]),
//! and a faster rate's working gains are one more start. The gains it
//! prints are rounded to three significant digits and then checked again in
//! full ([`verify`]): 21 linearisation times, the corners at 5 times, the
//! whole scenario simulated nominally and at every corner. When nothing
//! works at the rate, it tries faster rates and names the cause.
//!
//! Deterministic for a seed and an evaluation budget; the optional
//! wall-clock budget (`--budget`) cuts the search wherever it is.

pub mod constraints;
pub mod evaluate;
pub mod guess;
pub mod joints;
mod json;
pub mod report;
pub mod search;
pub mod track;
pub mod write;

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::check::{CheckError, Linearisation, SampledLinearisation, Verdict};
use crate::check::{linearise, linearise_sampled_with};
use crate::{Gains, SimModel};
pub use evaluate::{DELAY_SLACK, Evaluation, Judge, RunCheck};
pub use guess::{TimeScales, first_guess};
pub use search::{Candidate, Progress};

/// What to tune for.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneOptions {
    /// Controller rate, Hz.
    pub rate_hz: f64,
    /// Per-joint torque limits of the simulated runs (default: the model's).
    pub torque_limits: Option<Vec<f64>>,
    /// Mismatch half-width S: corners at factors 1 ± S (0: none).
    pub mismatch: f64,
    /// Seed of the search's restarts.
    pub seed: u64,
    /// Gain sets the search may evaluate at the requested rate.
    pub evaluations: usize,
    /// Wall-clock budget of the whole run, if any.
    pub budget: Option<Duration>,
    /// Linearisation times during the search (the verification uses 21).
    pub times: usize,
    /// Required decay rate of the nominal loops, 1/s.
    pub margin: f64,
    /// Simulated seconds of each search run (the verification simulates
    /// the whole scenario).
    pub run_duration: f64,
    /// Try faster rates when none works at `rate_hz`.
    pub fallback: bool,
    /// The drive to design for ([`fjcore::Drive`]; default: the model
    /// file's `[drive]`, set by the caller): every sampled loop is
    /// linearised with its loop delay in the state, and every run has its
    /// delays and friction. `None`: an ideal drive.
    pub drive: Option<fjcore::Drive<Vec<f64>>>,
    /// What the controller does about the drive (it is told `drive`).
    pub compensation: fjctrl::drive::Compensation,
    /// The tracking stage after the decay search ([`track`]); `None`: off.
    pub track: Option<track::Track>,
}

impl TuneOptions {
    /// The loop the sampled linearisations run: the controller told
    /// `drive`, the plant delayed by it.
    pub fn loop_settings(&self, gains: &Gains) -> crate::LoopSettings {
        crate::LoopSettings::told(gains, self.drive.as_ref(), self.compensation)
    }
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            rate_hz: 1000.0,
            torque_limits: None,
            mismatch: 0.2,
            seed: 1,
            evaluations: 120,
            budget: None,
            times: 5,
            margin: 1.0,
            run_duration: 2.0,
            fallback: true,
            drive: None,
            compensation: fjctrl::drive::Compensation::default(),
            track: None,
        }
    }
}

/// Searches at one rate: the first, and at most two more with the corners
/// its verification found failing.
const ROUNDS: u64 = 3;

/// Linearisation times of the verification.
pub const VERIFY_TIMES: usize = 21;
/// Times at which the verification checks every corner.
pub const VERIFY_CORNER_TIMES: usize = 5;
/// Rates tried, as multiples of the requested one, when none works there.
pub const FALLBACK_FACTORS: [f64; 4] = [1.5, 2.0, 3.0, 4.0];

/// Why `fj tune` could not run.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// A bad option value.
    #[error("{0}")]
    Option(String),
    /// The analysis failed on the starting gains.
    #[error(transparent)]
    Check(#[from] CheckError),
}

/// The full check of one gain set.
#[derive(Clone, Debug, PartialEq)]
pub struct Verification {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// The sampled loop at [`VERIFY_TIMES`] times.
    pub sampled: SampledLinearisation,
    /// The continuous loop at [`VERIFY_TIMES`] times.
    pub continuous: Linearisation,
    /// Worst corner radius over [`VERIFY_CORNER_TIMES`] times, and which.
    pub corner: Option<(f64, usize)>,
    /// The whole scenario simulated at the rate, nominal plant.
    pub run: RunCheck,
    /// The same at every corner: (corner, run).
    pub corner_runs: Vec<(usize, RunCheck)>,
    /// Required decay rate of the nominal loops, 1/s.
    pub margin: f64,
    /// Observer Euler factor.
    pub euler: f64,
    /// Without torque limits, the peak torque per joint the nominal run may
    /// ask: the starting gains' own.
    pub torque_cap: Option<Vec<f64>>,
    /// With a delayed drive: the worst radius over [`VERIFY_TIMES`] times
    /// with the plant's loop delay [`evaluate::DELAY_SLACK`] periods longer
    /// than told, and its time; below 1 to work.
    pub delay_slack: Option<(f64, f64)>,
}

impl Verification {
    /// σ of the verified gains, 1/s.
    pub fn sigma(&self) -> f64 {
        let rho = self.sampled.worst().radius;
        let re = self.continuous.worst().max_re;
        (-self.rate_hz * rho.ln()).min(-re)
    }
    /// The corner runs that do not hold.
    pub fn failing_corner_runs(&self) -> Vec<usize> {
        self.corner_runs
            .iter()
            .filter(|(_, r)| !r.holds())
            .map(|(c, _)| *c)
            .collect()
    }
    /// A corner radius meets its margin.
    pub fn corner_radius_ok(&self, radius: f64) -> bool {
        radius <= (-evaluate::CORNER_MARGIN_FRACTION * self.margin / self.rate_hz).exp()
    }
    /// Every constraint met.
    pub fn works(&self) -> bool {
        let rho_max = (-self.margin / self.rate_hz).exp();
        self.euler <= evaluate::MAX_EULER_FACTOR
            && self.sampled.verdict() == Verdict::Stable
            && self.sampled.worst().radius <= rho_max
            && self.continuous.verdict() == Verdict::Stable
            && self.continuous.worst().max_re <= -self.margin
            && self.corner.is_none_or(|(r, _)| self.corner_radius_ok(r))
            && self.run.holds()
            && evaluate::cap_violation(&self.run, self.torque_cap.as_deref()) == 0.0
            && self.failing_corner_runs().is_empty()
            && self.delay_slack.is_none_or(|(r, _)| r < 1.0)
    }
}

/// The result at one rate.
#[derive(Clone, Debug, PartialEq)]
pub struct RateResult {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// The best gain set found (rounded), if any evaluation succeeded.
    pub best: Option<Candidate>,
    /// Its full check, when the search found it feasible.
    pub verification: Option<Verification>,
    /// Gain sets evaluated.
    pub evaluations: usize,
    /// The wall-clock budget cut the search.
    pub stopped_by_time: bool,
    /// The joint-by-joint stage, run when the search around the pattern
    /// found nothing that works ([`joints`]); its one-joint evaluations are
    /// not in `evaluations`.
    pub joints: Option<joints::JointStage>,
    /// Why the joint-by-joint stage could not run, if it could not.
    pub joints_error: Option<String>,
    /// The faster rate whose working gains this rate's search restarted
    /// from, when that restart is what worked.
    pub restarted_from_hz: Option<f64>,
    /// The tracking stage, when asked for and run at this rate.
    pub track: Option<track::TrackStage>,
}

impl RateResult {
    /// Gains found and verified.
    pub fn works(&self) -> bool {
        self.verification.as_ref().is_some_and(Verification::works)
    }
}

/// What `fj tune` found.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneReport {
    /// Model name.
    pub model: String,
    /// Options used.
    pub options: TuneOptions,
    /// The arm's time scales.
    pub scales: TimeScales,
    /// The gains the search started from, and the structured guess.
    pub start: Gains,
    /// The structured first guess at the requested rate.
    pub guess: Gains,
    /// Without torque limits: the starting gains' peak torque per joint
    /// over a search run at the requested rate, which the tuned gains may
    /// not exceed (`None` with limits, or when the starting gains' run
    /// stops).
    pub torque_cap: Option<Vec<f64>>,
    /// At the requested rate.
    pub requested: RateResult,
    /// At faster rates, tried when none worked at the requested one; the
    /// last is the first that worked, if any did.
    pub fallbacks: Vec<RateResult>,
    /// Wall-clock time, s.
    pub seconds: f64,
}

impl TuneReport {
    /// The gains to use: the requested rate's when they work, else the
    /// first faster rate's that work.
    pub fn working(&self) -> Option<&RateResult> {
        std::iter::once(&self.requested)
            .chain(&self.fallbacks)
            .find(|r| r.works())
    }
}

/// `v` rounded to three significant digits.
pub fn round3(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(2 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

pub(crate) fn rounded(g: &Gains) -> Gains {
    g.clone().map(|v| v.into_iter().map(round3).collect())
}

/// Tunes `model`'s gains from `start` (`progress` is told how the search
/// goes).
///
/// # Errors
/// A bad option ([`TuneError::Option`]).
pub fn tune(
    model: &SimModel,
    start: &Gains,
    options: &TuneOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<TuneReport, TuneError> {
    let bad = |m: String| Err(TuneError::Option(m));
    if !(options.rate_hz.is_finite() && options.rate_hz > 0.0) {
        return bad(format!("--rate {}: need a rate > 0 Hz", options.rate_hz));
    }
    if !(options.mismatch.is_finite() && (0.0..1.0).contains(&options.mismatch)) {
        return bad(format!(
            "--mismatch {}: need 0 ≤ S < 1 (factors 1 ± S)",
            options.mismatch
        ));
    }
    if !(options.margin.is_finite() && options.margin > 0.0) {
        return bad(format!(
            "--margin {}: need a decay rate > 0",
            options.margin
        ));
    }
    if options.evaluations < 2 * search::DIMENSIONS {
        return bad(format!(
            "--evaluations {}: need at least {}",
            options.evaluations,
            2 * search::DIMENSIONS
        ));
    }
    if options.times == 0 {
        return bad("need at least one linearisation time".into());
    }
    if let Some(t) = &options.track {
        if t.evaluations < 2 * search::DIMENSIONS {
            return bad(format!(
                "--track {}: need at least {} gain sets",
                t.evaluations,
                2 * search::DIMENSIONS
            ));
        }
        if let Err(e) = t.sensors.validate() {
            return bad(format!("the tracking stage's sensors: {e}"));
        }
    }
    let n = model.plant.n();
    if !start.is_valid(n) {
        return bad(format!(
            "the starting gains need one finite positive value per joint ({n})"
        ));
    }
    if let Some(l) = &options.torque_limits
        && (l.len() != n || l.iter().any(|v| !(v.is_finite() && *v > 0.0)))
    {
        return bad(format!("torque limits: need {n} finite positive values"));
    }
    let began = Instant::now();
    let deadline = options.budget.map(|b| began + b);
    let scales = TimeScales::of(model);
    let guess = first_guess(&scales, options.rate_hz);
    let torque_cap = match options.torque_limits {
        Some(_) => None,
        None => {
            let judge = Judge::new(model, options, 1, options.run_duration);
            let run = judge.run(model, start, judge.run_duration);
            run.error.is_none().then_some(run.max_u_joint)
        }
    };
    let caps = torque_cap.as_deref();
    let mut requested = at_rate(
        model, start, &guess, &scales, options, caps, deadline, progress, true,
    );
    let mut fallbacks = Vec::new();
    if !requested.works() && options.fallback {
        for f in FALLBACK_FACTORS {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
            let mut o = options.clone();
            o.rate_hz = options.rate_hz * f;
            o.evaluations = (options.evaluations / 2).max(2 * search::DIMENSIONS);
            let g = first_guess(&scales, o.rate_hz);
            // Start from the requested rate's best pattern and the guess.
            let from = requested.best.as_ref().map_or(start, |b| &b.gains);
            let r = at_rate(
                model, from, &g, &scales, &o, caps, deadline, progress, false,
            );
            let works = r.works();
            fallbacks.push(r);
            if works {
                break;
            }
        }
        // A faster rate's working gains are one more start at the requested
        // rate: the search around them may reach what it did not reach
        // from the pattern.
        let faster = fallbacks.last().filter(|r| r.works());
        if let Some((hz, gains)) =
            faster.and_then(|r| Some((r.rate_hz, r.best.as_ref()?.gains.clone())))
            && deadline.is_none_or(|d| Instant::now() < d)
        {
            let judge = judge_at(model, options, caps);
            let again = search_from(model, &judge, gains, options, deadline, progress);
            if again.works() {
                let (evaluations, joints) = (requested.evaluations, requested.joints.take());
                requested = RateResult {
                    evaluations: evaluations + again.evaluations,
                    joints,
                    restarted_from_hz: Some(hz),
                    ..again
                };
            } else {
                requested.evaluations += again.evaluations;
            }
        }
    }
    if let Some(t) = &options.track
        && deadline.is_none_or(|d| Instant::now() < d)
    {
        let working = if requested.works() {
            Some(&mut requested)
        } else {
            fallbacks.iter_mut().find(|r| r.works())
        };
        if let Some(at) = working {
            let mut o = options.clone();
            o.rate_hz = at.rate_hz;
            // The corner runs the stage checks cover the whole scenario,
            // as the verification's do: the stage moves towards gains that
            // hold a 2 s run at a corner but not the whole one.
            let mut judge = judge_at(model, &o, caps);
            judge.run_duration = model.scenario.duration;
            track::track(model, &judge, at, &o, t, deadline, progress);
        }
    }
    Ok(TuneReport {
        model: model.name.clone(),
        options: options.clone(),
        scales,
        start: start.clone(),
        guess,
        torque_cap,
        requested,
        fallbacks,
        seconds: began.elapsed().as_secs_f64(),
    })
}

/// The judge of the search at `options.rate_hz`.
fn judge_at<'a>(
    model: &'a SimModel,
    options: &TuneOptions,
    torque_cap: Option<&[f64]>,
) -> Judge<'a> {
    let mut judge = Judge::new(model, options, options.times, options.run_duration);
    judge.torque_cap = torque_cap.map(<[f64]>::to_vec);
    judge
}

/// The search and verification at one rate, from the better of `start`
/// and `guess`; when nothing found there works, the joint-by-joint stage
/// ([`joints`]) and a second search from the gains it assembles, when
/// `joint_stage` (at the requested rate, not at the faster ones).
#[allow(clippy::too_many_arguments)]
fn at_rate(
    model: &SimModel,
    start: &Gains,
    guess: &Gains,
    scales: &TimeScales,
    options: &TuneOptions,
    torque_cap: Option<&[f64]>,
    deadline: Option<Instant>,
    progress: &(dyn Fn(Progress) + Sync),
    joint_stage: bool,
) -> RateResult {
    let judge = judge_at(model, options, torque_cap);
    let limits = options.torque_limits.as_deref();
    let cost = |g: &Gains| judge.evaluate(g, &[], &[]).cost(options.rate_hz, limits);
    let base = if cost(guess) <= cost(start) {
        guess.clone()
    } else {
        start.clone()
    };
    let first = search_from(model, &judge, base, options, deadline, progress);
    if first.works() || !joint_stage || deadline.is_some_and(|d| Instant::now() >= d) {
        return first;
    }
    let stage = match joints::tune_joints(model, scales, options, torque_cap, deadline) {
        Ok(stage) => stage,
        Err(e) => {
            return RateResult {
                joints_error: Some(e),
                ..first
            };
        }
    };
    let Some(assembled) = stage.assembled.clone() else {
        return RateResult {
            joints: Some(stage),
            ..first
        };
    };
    let second = search_from(model, &judge, assembled, options, deadline, progress);
    let best_cost = |r: &RateResult| r.best.as_ref().map_or(f64::INFINITY, |b| b.cost);
    let evaluations = first.evaluations + second.evaluations;
    let stopped_by_time = first.stopped_by_time || second.stopped_by_time;
    let better = if second.works() || (!first.works() && best_cost(&second) < best_cost(&first)) {
        second
    } else {
        first
    };
    RateResult {
        evaluations,
        stopped_by_time,
        joints: Some(stage),
        ..better
    }
}

/// The search from `base` and the verification of what it finds: a
/// verification that fails at a corner the search did not look at sends
/// the search back with that corner checked, up to twice.
fn search_from(
    model: &SimModel,
    judge: &Judge<'_>,
    base: Gains,
    options: &TuneOptions,
    deadline: Option<Instant>,
    progress: &(dyn Fn(Progress) + Sync),
) -> RateResult {
    let mut active = Vec::new();
    let mut run_corners: Vec<usize> = Vec::new();
    let mut evaluations = 0;
    let mut stopped_by_time = false;
    let mut best: Option<Candidate> = None;
    let mut verification = None;
    for round in 0..ROUNDS {
        let budget = match round {
            0 => options.evaluations,
            _ => (options.evaluations / 2).max(2 * search::DIMENSIONS),
        };
        let from = best.as_ref().map_or(&base, |b| &b.gains).clone();
        let corners = (active.clone(), run_corners.clone());
        let s = search::Search::new(judge, from, budget, deadline, corners, progress);
        let outcome = s.run(&[0.0; search::DIMENSIONS], options.seed + round);
        evaluations += outcome.evaluations;
        stopped_by_time |= outcome.stopped_by_time;
        active = outcome.active_corners;
        run_corners = outcome.run_corners;
        let Some(mut b) = outcome.best else { break };
        b.gains = rounded(&b.gains);
        if !b.evaluation.feasible() {
            // Keep the last verified gain set, if any, with its check.
            if verification.is_none() {
                best = Some(b);
            }
            break;
        }
        let v = verify(model, judge, &b.gains, options);
        let (radius_failing, runs_failing) = newly_failing(v.as_ref(), &active, &run_corners);
        best = Some(b);
        verification = v;
        if radius_failing.is_empty() && runs_failing.is_empty() {
            break;
        }
        active.extend(radius_failing);
        run_corners.extend(runs_failing);
    }
    RateResult {
        rate_hz: options.rate_hz,
        best,
        verification,
        evaluations,
        stopped_by_time,
        joints: None,
        joints_error: None,
        restarted_from_hz: None,
        track: None,
    }
}

/// The corners at which the verification `v` fails that the search did not
/// check: (radius, runs), each not yet in `active` / `run_corners`.
pub(crate) fn newly_failing(
    v: Option<&Verification>,
    active: &[usize],
    run_corners: &[usize],
) -> (Vec<usize>, Vec<usize>) {
    match v {
        Some(v) if !v.works() => (
            v.corner
                .filter(|(r, _)| !v.corner_radius_ok(*r))
                .map(|c| c.1)
                .into_iter()
                .filter(|c| !active.contains(c))
                .collect(),
            v.failing_corner_runs()
                .into_iter()
                .filter(|c| !run_corners.contains(c))
                .collect(),
        ),
        _ => (Vec::new(), Vec::new()),
    }
}

/// The full check of `gains` ([`Verification`]); `None` when the analysis
/// cannot be evaluated for them.
pub fn verify(
    model: &SimModel,
    judge: &Judge<'_>,
    gains: &Gains,
    options: &TuneOptions,
) -> Option<Verification> {
    let sampled = linearise_sampled_with(
        model,
        &options.loop_settings(gains),
        options.rate_hz,
        VERIFY_TIMES,
    )
    .ok()?;
    let continuous = linearise(model, gains, VERIFY_TIMES).ok()?;
    let all: Vec<usize> = (0..judge.corners.len()).collect();
    let times = evaluate::spaced(model.scenario.duration, VERIFY_CORNER_TIMES);
    let corner = judge.worst_corner(gains, &all, &times).ok()?;
    let delay_slack = match judge.slack_settings(gains) {
        Some(s) => {
            let times = evaluate::spaced(model.scenario.duration, VERIFY_TIMES);
            Some(judge.worst_radius_with(model, &s, &times).ok()?)
        }
        None => None,
    };
    let duration = model.scenario.duration;
    let run = judge.run(model, gains, duration);
    let corner_runs: Vec<(usize, RunCheck)> = judge
        .corners
        .par_iter()
        .enumerate()
        .map(|(c, (_, m))| (c, judge.run(m, gains, duration)))
        .collect();
    Some(Verification {
        rate_hz: options.rate_hz,
        sampled,
        continuous,
        corner,
        run,
        corner_runs,
        margin: options.margin,
        euler: judge.euler_factor(gains),
        torque_cap: judge.torque_cap.clone(),
        delay_slack,
    })
}
