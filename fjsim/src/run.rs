//! Running a [`SimModel`]'s scenario under a [`SimConfig`]: the output
//! grid, progress reports, and a stop that keeps what was recorded.

use super::config::{Mode, SimConfig, validate};
use super::error::{SimError, Stop, Stopped};
use super::trajectory::Trajectory;
use super::{SimModel, continuous, sampled};

/// Reports progress at most about 100 times.
pub(crate) struct Progress<'a> {
    cb: Option<&'a mut Box<dyn FnMut(f64)>>,
    end: f64,
    next: f64,
}

impl Progress<'_> {
    pub(crate) fn at(&mut self, t: f64) {
        if let Some(cb) = self.cb.as_mut() {
            let frac = if self.end > 0.0 {
                (t / self.end).min(1.0)
            } else {
                1.0
            };
            if frac >= self.next || frac >= 1.0 {
                cb(frac);
                self.next = frac + 0.01;
            }
        }
    }
}

/// Runs the model's scenario under `cfg`. Output rows at `k · output_step`
/// for k = 0 ..= ⌊duration / output_step⌋ (with a 1e-9 relative slack).
/// [`simulate_to_stop`] also returns what a stopped run recorded.
///
/// # Errors
/// A configuration that cannot run, a divergence, an indefinite D, an
/// integrator failure.
pub fn simulate(model: &SimModel, cfg: &mut SimConfig) -> Result<Trajectory, SimError> {
    simulate_to_stop(model, cfg).map_err(|s| s.error)
}

/// [`simulate`], but a run that stops early (a divergence, an indefinite
/// D, an integrator failure) returns what it recorded up to its last
/// output sample, and for a divergence which state passed which bound.
///
/// # Errors
/// As [`simulate`], with the samples recorded before the stop.
pub fn simulate_to_stop(model: &SimModel, cfg: &mut SimConfig) -> Result<Trajectory, Box<Stopped>> {
    let mut tr = Trajectory::with_capacity(model.plant.n(), 0, model.interpreted);
    match run_into(model, cfg, &mut tr) {
        Ok(()) => Ok(tr),
        Err((error, divergence)) => Err(Box::new(Stopped {
            error,
            divergence,
            trajectory: tr,
        })),
    }
}

/// The run itself, recording into `tr`.
fn run_into(model: &SimModel, cfg: &mut SimConfig, tr: &mut Trajectory) -> Result<(), Stop> {
    validate(model, cfg).map_err(|e| (e, None))?;
    let n = model.plant.n();
    let rows = (cfg.duration / cfg.output_step * (1.0 + 1e-9) + 1e-9).floor() as usize + 1;
    let t_last = (rows - 1) as f64 * cfg.output_step;
    *tr = Trajectory::with_capacity(n, rows, model.interpreted);
    // The callback is taken for the run (the loops read the rest of the
    // configuration) and put back after it.
    let mut callback = cfg.progress.take();
    let mut progress = Progress {
        cb: callback.as_mut(),
        end: t_last,
        next: 0.0,
    };
    let cfg_ref: &SimConfig = cfg;
    let result = match cfg_ref.mode {
        Mode::Continuous => continuous::run(model, cfg_ref, rows, tr, &mut progress),
        Mode::Sampled { rate_hz } => sampled::run(model, cfg_ref, rate_hz, rows, tr, &mut progress),
    };
    cfg.progress = callback;
    result
}
