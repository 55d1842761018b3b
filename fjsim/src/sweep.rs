//! A seeded Monte-Carlo sweep over model mismatch: the plant's parameters
//! scaled against the model the controller was generated from, one
//! simulation per draw, spread across cores with rayon.
//!
//! Each run scales the five [`Mismatch`] factors (link inertia D and C,
//! gravity g — the payload/link mass as gravity sees it — stiffness K,
//! actuator inertia J and damping B). The first [`CORNERS`] runs are the
//! corners of the box `[1 − spread, 1 + spread]⁵` (all five factors at an
//! end, the usual worst cases); the rest are drawn uniformly in the box. Draw
//! k comes from its own ChaCha8 stream (seed, k), so the sweep is the same
//! whatever the thread count or scheduling.
//!
//! Scaling D and g by one factor each is a simplification: a real payload
//! changes the distal link's mass, centre of mass and inertia, so D, C and g
//! change by configuration-dependent amounts, not uniform factors.

use std::fmt::Write as _;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rayon::prelude::*;

use super::{Mismatch, Mode, SimConfig, SimError, SimModel, Summary, simulate};

/// What builds the model of each run ([`mismatch_sweep`]'s `make`) may
/// fail with.
pub type ModelError = Box<dyn std::error::Error + Send + Sync>;

/// Why a sweep could not start.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spread is not in `[0, 1)`.
    #[error("spread = {0}: need 0 ≤ spread < 1 (factors in [1 − spread, 1 + spread])")]
    Spread(f64),
    /// The tracking bound is not a finite positive number.
    #[error("tracking bound = {0}: need > 0")]
    TrackingBound(f64),
    /// The model could not be built.
    #[error("{0}")]
    Model(ModelError),
}

/// Why one run of a sweep has no figures.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The model could not be built for this run (it was for the first).
    #[error("{0}")]
    Model(String),
    /// The simulation stopped: a divergence, an indefinite D, ….
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// Number of corner runs (2⁵: each factor at 1 − spread or 1 + spread).
pub const CORNERS: usize = 32;

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// Random runs after the corners.
    pub random_runs: usize,
    /// Half-width of each factor's range: factors in `[1 − spread, 1 + spread]`.
    pub spread: f64,
    /// Seed of the random draws.
    pub seed: u64,
    /// Continuous or sampled-data control.
    pub mode: Mode,
    /// Simulated time (default: the model's scenario).
    pub duration: Option<f64>,
    /// A run whose second-half max |e1| exceeds this (rad) counts as
    /// not tracking (it is still reported).
    pub tracking_bound: f64,
    /// The real drive of every run (`SimConfig::drive`; its delays need a
    /// sampled-data mode); `None`: the model's `[drive]`, if any.
    pub drive: Option<fjcore::Drive<Vec<f64>>>,
    /// What the controller does about the drive, which it is told.
    pub compensation: fjctrl::drive::Compensation,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            random_runs: 96,
            spread: 0.2,
            seed: 1,
            mode: Mode::Continuous,
            duration: None,
            tracking_bound: 0.05,
            drive: None,
            compensation: fjctrl::drive::Compensation::default(),
        }
    }
}

/// One run of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    /// Run index (corners first).
    pub index: usize,
    /// The plant's factors.
    pub mismatch: Mismatch,
    /// The run's figures, or why it stopped (divergence, an indefinite D).
    pub outcome: Result<Summary, RunError>,
}

/// All runs and their summary.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReport {
    /// Model name.
    pub model: String,
    /// The configuration.
    pub config: SweepConfig,
    /// The runs, by index.
    pub runs: Vec<SweepRun>,
}

/// The factors of run `k`.
pub fn draw(k: usize, spread: f64, seed: u64) -> Mismatch {
    let mut f = [1.0; 5];
    if k < CORNERS {
        for (bit, v) in f.iter_mut().enumerate() {
            *v = if k >> bit & 1 == 1 {
                1.0 + spread
            } else {
                1.0 - spread
            };
        }
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(k as u64);
        // Checked by `mismatch_sweep`: 0 ≤ spread < 1, so the range is valid.
        if let Ok(u) = Uniform::new_inclusive(1.0 - spread, 1.0 + spread) {
            for v in &mut f {
                *v = u.sample(&mut rng);
            }
        }
    }
    Mismatch {
        inertia: f[0],
        gravity: f[1],
        stiffness: f[2],
        actuator_inertia: f[3],
        actuator_damping: f[4],
    }
}

/// Runs the sweep: `make` builds a fresh model (the controller's) for each
/// run; its plant is then scaled. Runs in parallel on rayon's pool.
///
/// # Errors
/// A spread outside `[0, 1)`, a tracking bound that is not positive, or a
/// model that cannot be built.
pub fn mismatch_sweep<F>(make: F, config: SweepConfig) -> Result<SweepReport, SweepError>
where
    F: Fn() -> Result<SimModel, ModelError> + Sync,
{
    if !(config.spread.is_finite() && (0.0..1.0).contains(&config.spread)) {
        return Err(SweepError::Spread(config.spread));
    }
    if !(config.tracking_bound.is_finite() && config.tracking_bound > 0.0) {
        return Err(SweepError::TrackingBound(config.tracking_bound));
    }
    let name = make().map_err(SweepError::Model)?.name;
    let total = CORNERS + config.random_runs;
    let runs: Vec<SweepRun> = (0..total)
        .into_par_iter()
        .map(|k| {
            let mismatch = draw(k, config.spread, config.seed);
            let outcome = make()
                .map_err(|e| RunError::Model(e.to_string()))
                .and_then(|m| {
                    let m = m.with_mismatch(mismatch);
                    let mut cfg = SimConfig::new(&m);
                    cfg.mode = config.mode;
                    if config.drive.is_some() {
                        cfg.drive.clone_from(&config.drive);
                    }
                    cfg.compensation = config.compensation;
                    if let Some(d) = config.duration {
                        cfg.duration = d;
                    }
                    simulate(&m, &mut cfg)
                        .map(|tr| Summary::of(&tr))
                        .map_err(RunError::from)
                });
            SweepRun {
                index: k,
                mismatch,
                outcome,
            }
        })
        .collect();
    Ok(SweepReport {
        model: name,
        config,
        runs,
    })
}

/// `q`-quantile (0..=1) of sorted `v` by nearest rank.
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

impl SweepReport {
    /// Second-half max |e1| of the runs that finished, sorted.
    fn finished_e1(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self
            .runs
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .map(|s| s.max_e1_second_half)
            .collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// Runs that stopped with an error (diverged, D indefinite, …).
    pub fn failed(&self) -> usize {
        self.runs.iter().filter(|r| r.outcome.is_err()).count()
    }

    /// The tracking bound measured: the largest second-half max |e1| over
    /// all runs (∞ when a run failed).
    pub fn worst_e1_second_half(&self) -> f64 {
        if self.failed() > 0 {
            return f64::INFINITY;
        }
        self.finished_e1().last().copied().unwrap_or(f64::NAN)
    }

    /// Runs whose second-half max |e1| is within the tracking bound.
    pub fn tracking(&self) -> usize {
        self.runs
            .iter()
            .filter(|r| {
                r.outcome
                    .as_ref()
                    .is_ok_and(|s| s.max_e1_second_half <= self.config.tracking_bound)
            })
            .count()
    }

    /// The run with the largest second-half max |e1| (a failed run first).
    pub fn worst(&self) -> Option<&SweepRun> {
        self.runs.iter().max_by(|a, b| {
            let key = |r: &SweepRun| match &r.outcome {
                Ok(s) => s.max_e1_second_half,
                Err(_) => f64::INFINITY,
            };
            key(a).total_cmp(&key(b))
        })
    }

    /// The figures of [`SweepReport::table`], computed once for the text
    /// and the JSON.
    pub fn stats(&self) -> SweepStats {
        let e1 = self.finished_e1();
        let mut rms: Vec<f64> = self
            .runs
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .map(|s| s.rms_e1_second_half)
            .collect();
        rms.sort_by(f64::total_cmp);
        let max_u = self
            .runs
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .map(|s| s.max_u)
            .fold(f64::NAN, f64::max);
        SweepStats {
            runs: self.runs.len(),
            max_e1_second_half: Quantiles::of(&e1),
            rms_e1_second_half: Quantiles::of(&rms),
            max_u,
            tracking: self.tracking(),
            failed: self.failed(),
            worst_e1_second_half: self.worst_e1_second_half(),
            worst_run: self.worst().map(|w| w.index),
        }
    }

    /// A summary table.
    pub fn table(&self) -> String {
        let c = &self.config;
        let st = self.stats();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "mismatch sweep of {}: {} runs ({CORNERS} corners of [1 − {sp}, 1 + {sp}]⁵ + {} uniform draws, seed {}), {}",
            self.model,
            st.runs,
            c.random_runs,
            c.seed,
            match c.mode {
                Mode::Continuous => "continuous time".to_string(),
                Mode::Sampled { rate_hz } => format!("sampled at {rate_hz} Hz"),
            },
            sp = c.spread,
        );
        let _ = writeln!(
            s,
            "factors on: link inertia (D, C), gravity (g), stiffness (K), actuator inertia (J), actuator damping (B)"
        );
        let _ = writeln!(
            s,
            "{:<34}{:>11}{:>11}{:>11}{:>11}",
            "", "min", "median", "p90", "max"
        );
        for (name, q) in [
            ("max |e1|, second half (rad)", &st.max_e1_second_half),
            ("rms |e1|, second half (rad)", &st.rms_e1_second_half),
        ] {
            let _ = writeln!(
                s,
                "{:<34}{:>11.3e}{:>11.3e}{:>11.3e}{:>11.3e}",
                name, q.min, q.median, q.p90, q.max
            );
        }
        let _ = writeln!(
            s,
            "{:<34}{:>11.3e}",
            "max |u| over all runs (N·m)", st.max_u
        );
        let _ = writeln!(
            s,
            "tracking (second-half max |e1| ≤ {} rad): {} of {}; stopped with an error: {}",
            c.tracking_bound, st.tracking, st.runs, st.failed
        );
        if let Some(w) = self.worst() {
            let m = &w.mismatch;
            let what = match &w.outcome {
                Ok(sm) => format!("second-half max |e1| {:.3e} rad", sm.max_e1_second_half),
                Err(e) => e.to_string(),
            };
            let _ = writeln!(
                s,
                "worst run #{}: D×{:.3} g×{:.3} K×{:.3} J×{:.3} B×{:.3}: {what}",
                w.index, m.inertia, m.gravity, m.stiffness, m.actuator_inertia, m.actuator_damping
            );
        }
        s
    }
}

/// Nearest-rank quantiles of the runs that finished (NaN when none did).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Quantiles {
    /// Smallest.
    pub min: f64,
    /// 50 %.
    pub median: f64,
    /// 90 %.
    pub p90: f64,
    /// Largest.
    pub max: f64,
}

impl Quantiles {
    /// Of `v`, sorted.
    fn of(v: &[f64]) -> Quantiles {
        Quantiles {
            min: quantile(v, 0.0),
            median: quantile(v, 0.5),
            p90: quantile(v, 0.9),
            max: quantile(v, 1.0),
        }
    }
}

/// What [`SweepReport::table`] says of the runs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SweepStats {
    /// Runs.
    pub runs: usize,
    /// Second-half max |e1| of the finished runs, rad.
    pub max_e1_second_half: Quantiles,
    /// Second-half rms |e1| of the finished runs, rad.
    pub rms_e1_second_half: Quantiles,
    /// max |u| over the finished runs, N·m.
    pub max_u: f64,
    /// Runs within the tracking bound.
    pub tracking: usize,
    /// Runs that stopped with an error.
    pub failed: usize,
    /// [`SweepReport::worst_e1_second_half`], rad (∞ when a run failed).
    pub worst_e1_second_half: f64,
    /// Index of [`SweepReport::worst`].
    pub worst_run: Option<usize>,
}
