//! One gain set judged against every constraint of `fj tune`, cheapest
//! first, stopping at the first group that fails (a gain set whose loop is
//! unstable is not simulated).

use rayon::prelude::*;

use super::TuneOptions;
use crate::check::{CheckError, max_re_at, sampled_radius_with};
use crate::check::{JACOBIAN_STEP, SAMPLED_RK4_STEP};
use crate::sweep::{CORNERS, draw};
use crate::{Gains, Mismatch, Mode, SimConfig, SimModel, Summary, simulate};

/// Largest forward-Euler factor `max_i max(l1_i, l2_i + B_i/J_i) · dt` of
/// the observers accepted: 1 is where their own decay turns into an
/// oscillation of growing amplitude ([`fjctrl::step::max_dt`]); half of it
/// keeps the discrete observer's pole on the positive real axis, at 0.5.
pub const MAX_EULER_FACTOR: f64 = 0.5;

/// Largest fraction of the controller samples at which a torque limit may
/// clip: saturating "only briefly".
pub const MAX_SATURATED: f64 = 0.02;

/// A run tracks when its max |e1_i| over the last quarter stays below this
/// on every joint, rad (the bound `fj mismatch` uses for its second half).
pub const TRACKING_BOUND: f64 = 0.05;

/// The mismatch corners must be stable with this fraction of the nominal
/// margin.
pub const CORNER_MARGIN_FRACTION: f64 = 0.2;

/// Periods by which the plant's loop delay may exceed the one the
/// controller is told and a gain set tuned for a delayed drive still be
/// stable: its sampled loop is also linearised with the plant's delay this
/// much longer (a drive's delay varies within a period; gains tuned for a
/// told delay of one period, without this, were found unstable at 1.03).
pub const DELAY_SLACK: f64 = 0.25;

/// What a simulated run of the scenario showed.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCheck {
    /// Simulated seconds.
    pub duration: f64,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
    /// Controller samples taken.
    pub samples: usize,
    /// Samples at which a limit clipped some joint.
    pub saturated: usize,
    /// max_t |u_i| per joint, N·m (the torque applied).
    pub max_u_joint: Vec<f64>,
    /// max_t |e1_i| per joint, rad.
    pub max_e1_joint: Vec<f64>,
    /// max |e1_i| over the last quarter of the run per joint, rad.
    pub late_e1_joint: Vec<f64>,
    /// max |e1_i| over the second half of the run per joint, rad (the
    /// figure `fj simulate` reports).
    pub half_e1_joint: Vec<f64>,
    /// The run's summary, when it finished.
    pub summary: Option<Summary>,
}

impl RunCheck {
    /// Fraction of samples at which the torque was clipped.
    pub fn saturated_fraction(&self) -> f64 {
        self.saturated as f64 / self.samples.max(1) as f64
    }
    /// Largest max |e1_i| of the second half, rad.
    pub fn half_e1(&self) -> f64 {
        self.half_e1_joint.iter().fold(0.0, |a, &b| a.max(b))
    }
    /// Largest max |e1_i| of the last quarter, rad.
    pub fn late_e1(&self) -> f64 {
        self.late_e1_joint.iter().fold(0.0, |a, &b| a.max(b))
    }
    /// Finished, clipped briefly at most, and tracking at the end.
    pub fn holds(&self) -> bool {
        self.error.is_none()
            && self.saturated_fraction() <= MAX_SATURATED
            && self.late_e1() < TRACKING_BOUND
    }
}

/// Every constraint's value for one gain set (`None`: not reached because
/// an earlier group failed).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// `max_i max(l1_i, l2_i + B_i/J_i) · dt`.
    pub euler: f64,
    /// Worst spectral radius of one sampled period over the search times,
    /// and its time.
    pub radius: Option<(f64, f64)>,
    /// Worst largest real part of the continuous loop's eigenvalues, 1/s,
    /// and its time.
    pub max_re: Option<(f64, f64)>,
    /// Worst radius over the mismatch corners checked, and which corner.
    pub corner: Option<(f64, usize)>,
    /// The simulated scenario at the rate under the torque limits.
    pub run: Option<RunCheck>,
    /// The same at the corners whose runs are checked, with the corner.
    pub corner_runs: Vec<(usize, RunCheck)>,
    /// With a delayed drive: the worst radius with the plant's loop delay
    /// [`DELAY_SLACK`] periods longer than told, and its time.
    pub slack_radius: Option<(f64, f64)>,
    /// Why the analysis failed for these gains, if it did.
    pub error: Option<String>,
    /// How far the constraints of the first group that fails are from
    /// being met (0: all met).
    pub violation: f64,
    /// The first group that fails: 0 the observers' Euler factor, 1 the
    /// nominal loops, 2 the mismatch corners' radius, 3 the runs.
    pub failed_group: Option<u8>,
    /// σ = min(−rate · ln radius, −max Re λ), 1/s: the slowest decay rate
    /// of the sampled and the continuous loop (0 when not reached).
    pub sigma: f64,
}

impl Evaluation {
    /// All constraints met.
    pub fn feasible(&self) -> bool {
        self.violation == 0.0 && self.error.is_none()
    }
    /// The peak applied torque over the limit, worst joint (0 without limits
    /// or a run).
    pub fn peak_ratio(&self, limits: Option<&[f64]>) -> f64 {
        match (&self.run, limits) {
            (Some(r), Some(l)) => r
                .max_u_joint
                .iter()
                .zip(l)
                .map(|(u, l)| u / l)
                .fold(0.0, f64::max),
            _ => 0.0,
        }
    }
    /// Marks group `group` failed by `violation` (> 0).
    pub fn fail(&mut self, group: u8, violation: f64) {
        self.violation = violation;
        self.failed_group = Some(group);
    }
    /// The number the search minimises. A failing gain set costs more than
    /// 1, and more the earlier its first failing group: `1 + (4 − group) +
    /// v / (1 + v)`, so passing a group always pays whatever the violation
    /// of the next. A feasible one costs `−σ / rate` (below 0), plus the
    /// peak torque ratio as a small tie-breaker.
    pub fn cost(&self, rate_hz: f64, limits: Option<&[f64]>) -> f64 {
        if self.error.is_some() {
            return 1e6;
        }
        if self.violation > 0.0 {
            let group = f64::from(self.failed_group.unwrap_or(0));
            return 1.0 + (4.0 - group) + self.violation / (1.0 + self.violation);
        }
        -self.sigma / rate_hz + 1e-4 * self.peak_ratio(limits).min(10.0)
    }
}

/// The models and settings gain sets are judged with.
pub struct Judge<'a> {
    /// The model, nominal.
    pub model: &'a SimModel,
    /// The 32 corners of ±S mismatch (empty when S = 0), with their factors.
    pub corners: Vec<(Mismatch, SimModel)>,
    /// Controller rate, Hz.
    pub rate_hz: f64,
    /// Times of the linearisations, s.
    pub times: Vec<f64>,
    /// RK4 steps of the plant per period.
    pub substeps: usize,
    /// Torque limits of the runs.
    pub torque_limits: Option<Vec<f64>>,
    /// Without limits, the largest peak torque per joint a nominal run may
    /// ask (the starting gains' own), N·m.
    pub torque_cap: Option<Vec<f64>>,
    /// Required decay rate of the nominal loops, 1/s.
    pub margin: f64,
    /// Simulated seconds per run.
    pub run_duration: f64,
    /// The drive designed for, and what the controller does about it.
    pub drive: Option<fjcore::Drive<Vec<f64>>>,
    /// What the controller does about the drive.
    pub compensation: fjctrl::drive::Compensation,
}

/// `a` is worse than `than` (larger, or not a number: a NaN radius or mode
/// must not hide behind a finite one).
fn worse(a: f64, than: f64) -> bool {
    a.is_nan() || a > than
}

/// `count` equally spaced times over `[0, duration]`, both ends included.
pub fn spaced(duration: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![0.0],
        c => (0..c)
            .map(|k| duration * k as f64 / (c - 1) as f64)
            .collect(),
    }
}

impl<'a> Judge<'a> {
    /// The judge of `model` under `options`, with `run_duration` simulated
    /// seconds per run and `times` linearisation times.
    pub fn new(
        model: &'a SimModel,
        options: &TuneOptions,
        times: usize,
        run_duration: f64,
    ) -> Self {
        let corners = if options.mismatch > 0.0 {
            (0..CORNERS)
                .map(|k| {
                    let m = draw(k, options.mismatch, 0);
                    (m, model.clone().with_mismatch(m))
                })
                .collect()
        } else {
            Vec::new()
        };
        let period = 1.0 / options.rate_hz;
        Judge {
            model,
            corners,
            rate_hz: options.rate_hz,
            times: spaced(model.scenario.duration, times),
            substeps: ((period / SAMPLED_RK4_STEP).ceil() as usize).clamp(1, 100_000),
            torque_limits: options.torque_limits.clone(),
            torque_cap: None,
            margin: options.margin,
            run_duration: run_duration.min(model.scenario.duration),
            drive: options.drive.clone(),
            compensation: options.compensation,
        }
    }

    fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The loop a sampled linearisation runs ([`super::TuneOptions::loop_settings`]).
    fn loop_settings(&self, gains: &Gains) -> crate::LoopSettings {
        crate::LoopSettings::told(gains, self.drive.as_ref(), self.compensation)
    }

    /// With a delayed drive, the same loop with the plant's delay
    /// [`DELAY_SLACK`] periods longer than the controller is told; `None`
    /// for a drive without delay.
    pub fn slack_settings(&self, gains: &Gains) -> Option<crate::LoopSettings> {
        let mut s = self.loop_settings(gains);
        (s.plant_delay > 0.0).then(|| {
            s.plant_delay += DELAY_SLACK;
            s
        })
    }

    /// Deficit of a radius against a required decay rate, in units of the
    /// margin: `max(0, required + rate · ln ρ) / margin`.
    fn deficit(&self, radius: f64, required: f64) -> f64 {
        (required + self.rate_hz * radius.ln()).max(0.0) / self.margin
    }

    /// The observers' forward-Euler factor of `gains`.
    pub fn euler_factor(&self, gains: &Gains) -> f64 {
        let p = &self.model.plant;
        let (j, b) = (p.actuator_inertia(), p.actuator_damping());
        (0..p.n())
            .map(|i| gains.l1[i].max(gains.l2[i] + b[i] / j[i]))
            .fold(0.0, f64::max)
            * self.period()
    }

    /// The worst sampled radius of `model` over `times` (in parallel), and
    /// its time.
    pub fn worst_radius(
        &self,
        model: &SimModel,
        gains: &Gains,
        times: &[f64],
    ) -> Result<(f64, f64), CheckError> {
        self.worst_radius_with(model, &self.loop_settings(gains), times)
    }

    /// [`Judge::worst_radius`] of the loop `settings`.
    pub fn worst_radius_with(
        &self,
        model: &SimModel,
        settings: &crate::LoopSettings,
        times: &[f64],
    ) -> Result<(f64, f64), CheckError> {
        let radii: Vec<Result<(f64, f64), CheckError>> = times
            .par_iter()
            .map(|&t| {
                sampled_radius_with(
                    model,
                    settings,
                    t,
                    self.period(),
                    self.substeps,
                    JACOBIAN_STEP,
                )
                .map(|r| (r, t))
            })
            .collect();
        let mut worst = (0.0, 0.0);
        for r in radii {
            let r = r?;
            if worse(r.0, worst.0) {
                worst = r;
            }
        }
        Ok(worst)
    }

    /// The worst continuous max Re λ over the judge's times, and its time.
    fn worst_max_re(&self, gains: &Gains) -> Result<(f64, f64), CheckError> {
        let values: Vec<Result<(f64, f64), CheckError>> = self
            .times
            .par_iter()
            .map(|&t| max_re_at(self.model, gains, t).map(|m| (m, t)))
            .collect();
        let mut worst = (f64::NEG_INFINITY, 0.0);
        for v in values {
            let v = v?;
            if worse(v.0, worst.0) {
                worst = v;
            }
        }
        Ok(worst)
    }

    /// The worst radius over the corners `which` at `times`, and the corner.
    pub fn worst_corner(
        &self,
        gains: &Gains,
        which: &[usize],
        times: &[f64],
    ) -> Result<Option<(f64, usize)>, CheckError> {
        let jobs: Vec<(usize, f64)> = which
            .iter()
            .flat_map(|&c| times.iter().map(move |&t| (c, t)))
            .collect();
        let radii: Vec<Result<(f64, usize), CheckError>> = jobs
            .par_iter()
            .map(|&(c, t)| {
                let m = &self.corners[c].1;
                let settings = self.loop_settings(gains);
                sampled_radius_with(m, &settings, t, self.period(), self.substeps, JACOBIAN_STEP)
                    .map(|r| (r, c))
            })
            .collect();
        let mut worst: Option<(f64, usize)> = None;
        for r in radii {
            let r = r?;
            if worst.is_none_or(|w| worse(r.0, w.0)) {
                worst = Some(r);
            }
        }
        Ok(worst)
    }

    /// Simulates `model`'s scenario for `duration` s at the rate, torque
    /// limited, with `gains`, reading exact positions.
    pub fn run(&self, model: &SimModel, gains: &Gains, duration: f64) -> RunCheck {
        self.run_sensed(model, gains, duration, crate::Sensors::default())
    }

    /// [`Judge::run`] with the controller reading `sensors`.
    pub fn run_sensed(
        &self,
        model: &SimModel,
        gains: &Gains,
        duration: f64,
        sensors: crate::Sensors,
    ) -> RunCheck {
        let n = model.plant.n();
        let mut cfg = SimConfig::new(model);
        cfg.mode = Mode::Sampled {
            rate_hz: self.rate_hz,
        };
        cfg.gains = gains.clone();
        cfg.duration = duration;
        cfg.torque_limits = self.torque_limits.clone();
        cfg.drive = self.drive.clone();
        cfg.controller_drive = None;
        cfg.compensation = self.compensation;
        cfg.sensors = sensors;
        match simulate(model, &mut cfg) {
            Ok(tr) => {
                let late_from = tr.t.last().copied().unwrap_or(0.0) * 0.75;
                let mut late = vec![0.0f64; n];
                for (t, e) in tr.t.iter().zip(&tr.e1) {
                    if *t >= late_from {
                        for (l, e) in late.iter_mut().zip(e) {
                            *l = l.max(e.abs());
                        }
                    }
                }
                let summary = Summary::of(&tr);
                RunCheck {
                    duration,
                    error: None,
                    samples: tr.stats.samples,
                    saturated: tr.stats.saturated,
                    max_u_joint: summary.max_u_joint.clone(),
                    max_e1_joint: summary.max_e1_joint.clone(),
                    late_e1_joint: late,
                    half_e1_joint: summary.max_e1_second_half_joint.clone(),
                    summary: Some(summary),
                }
            }
            Err(e) => RunCheck {
                duration,
                error: Some(e.to_string()),
                samples: 0,
                saturated: 0,
                max_u_joint: Vec::new(),
                max_e1_joint: Vec::new(),
                late_e1_joint: Vec::new(),
                half_e1_joint: Vec::new(),
                summary: None,
            },
        }
    }

    /// Judges `gains`: the observers' Euler factor, then the nominal loops
    /// at the judge's times, then the corners `active` at those times, then
    /// a run of the scenario, nominal and at the corners `run_corners`;
    /// each group only when the ones before it pass.
    pub fn evaluate(&self, gains: &Gains, active: &[usize], run_corners: &[usize]) -> Evaluation {
        let mut e = Evaluation {
            euler: self.euler_factor(gains),
            radius: None,
            max_re: None,
            corner: None,
            run: None,
            corner_runs: Vec::new(),
            slack_radius: None,
            error: None,
            violation: 0.0,
            failed_group: None,
            sigma: 0.0,
        };
        if e.euler > MAX_EULER_FACTOR {
            e.fail(0, e.euler - MAX_EULER_FACTOR);
            return e;
        }
        if let Err(err) = self.nominal(gains, &mut e) {
            e.error = Some(err.to_string());
            return e;
        }
        if e.violation > 0.0 {
            return e;
        }
        match self.worst_corner(gains, active, &self.times) {
            Ok(c) => e.corner = c,
            Err(err) => {
                e.error = Some(err.to_string());
                return e;
            }
        }
        if let Some((r, _)) = e.corner {
            let deficit = self.deficit(r, CORNER_MARGIN_FRACTION * self.margin);
            if deficit > 0.0 {
                e.fail(2, deficit);
                return e;
            }
        }
        let mut runs: Vec<(Option<usize>, RunCheck)> = std::iter::once(None)
            .chain(run_corners.iter().map(|&c| Some(c)))
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|c| {
                let model = c.map_or(self.model, |c| &self.corners[c].1);
                (c, self.run(model, gains, self.run_duration))
            })
            .collect();
        let violation: f64 = runs.iter().map(|(_, run)| run_violation(run)).sum::<f64>()
            + runs.first().map_or(0.0, |(_, run)| {
                cap_violation(run, self.torque_cap.as_deref())
            });
        if violation > 0.0 {
            e.fail(3, violation);
        }
        let nominal = runs.remove(0).1;
        e.run = Some(nominal);
        e.corner_runs = runs
            .into_iter()
            .filter_map(|(c, r)| Some((c?, r)))
            .collect();
        e
    }

    /// The nominal radius and max Re λ into `e`, with their deficits and σ.
    fn nominal(&self, gains: &Gains, e: &mut Evaluation) -> Result<(), CheckError> {
        let radius = self.worst_radius(self.model, gains, &self.times)?;
        let max_re = self.worst_max_re(gains)?;
        let slack = match self.slack_settings(gains) {
            Some(s) => Some(self.worst_radius_with(self.model, &s, &self.times)?),
            None => None,
        };
        // Past the told delay, stable is enough: deficit against rate 0.
        let violation = self.deficit(radius.0, self.margin)
            + (max_re.0 + self.margin).max(0.0) / self.margin
            + slack.map_or(0.0, |r| self.deficit(r.0, 0.0));
        e.slack_radius = slack;
        if violation > 0.0 {
            e.fail(1, violation);
        }
        e.sigma = (-self.rate_hz * radius.0.ln()).min(-max_re.0).max(0.0);
        e.radius = Some(radius);
        e.max_re = Some(max_re);
        Ok(())
    }
}

/// How far a run's peak torques are above `cap`: `Σ_i max(0, max|u_i| / cap_i − 1)`.
pub fn cap_violation(run: &RunCheck, cap: Option<&[f64]>) -> f64 {
    match cap {
        Some(cap) => run
            .max_u_joint
            .iter()
            .zip(cap)
            .map(|(u, c)| (u / c - 1.0).max(0.0))
            .sum(),
        None => 0.0,
    }
}

/// How far a run is from holding: a stop, clipping beyond
/// [`MAX_SATURATED`], an error beyond [`TRACKING_BOUND`] at the end.
pub fn run_violation(run: &RunCheck) -> f64 {
    if run.error.is_some() {
        return 5.0;
    }
    let mut v = 50.0 * (run.saturated_fraction() - MAX_SATURATED).max(0.0);
    if run.late_e1() >= TRACKING_BOUND {
        v += run.late_e1() / TRACKING_BOUND;
    }
    v
}
