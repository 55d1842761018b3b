//! The experiments `fj simulate` runs besides a plain run, each a function
//! returning what it found: the paper's Fig. 4 comparison of link velocity
//! observers ([`observers`]), the observers against finite-difference
//! velocities under the same sensors ([`velocity`]), and a plant carrying
//! a payload the controller does not know about ([`payload`]).

pub mod observers;
pub mod payload;
pub mod velocity;

use std::fmt;

use crate::sim::{Mode, SimConfig, SimModel, Stopped, Summary, Trajectory, simulate_to_stop};

/// A progress callback for one run ([`SimConfig::progress`]).
pub type Progress = Box<dyn FnMut(f64)>;

/// Makes the progress callback of each run of an experiment from the run's
/// label (`None`: no progress shown).
pub type ProgressFor<'a> = &'a dyn Fn(&str) -> Option<Progress>;

/// No progress for any run.
pub fn no_progress(_: &str) -> Option<Progress> {
    None
}

/// `cfg` without its progress callback: the base every run of an
/// experiment starts from.
pub fn config_like(cfg: &SimConfig) -> SimConfig {
    SimConfig {
        duration: cfg.duration,
        output_step: cfg.output_step,
        integrator: cfg.integrator,
        mode: cfg.mode,
        gains: cfg.gains,
        observer: cfg.observer,
        torque_limits: cfg.torque_limits.clone(),
        observer_torque: cfg.observer_torque,
        sensors: cfg.sensors,
        velocity: cfg.velocity,
        progress: None,
    }
}

/// "continuous time" or "sampled data at R Hz".
pub fn describe_mode(mode: Mode) -> String {
    match mode {
        Mode::Continuous => "continuous time".to_string(),
        Mode::Sampled { rate_hz } => format!("sampled data at {rate_hz} Hz"),
    }
}

/// One labelled run of an experiment: its trajectory, or why it stopped
/// (with what it recorded).
pub type Outcome = Result<Trajectory, Box<Stopped>>;

/// Runs `cfg` on `model` with the progress callback for `label`.
fn run(model: &SimModel, mut cfg: SimConfig, label: &str, progress: ProgressFor) -> Outcome {
    cfg.progress = progress(label);
    simulate_to_stop(model, &mut cfg)
}

/// The summary table of a finished run, or `  label: why it stopped`.
fn write_outcome(f: &mut fmt::Formatter<'_>, label: &str, outcome: &Outcome) -> fmt::Result {
    match outcome {
        Ok(tr) => write!(f, "{}", Summary::of(tr).table()),
        Err(e) => writeln!(f, "  {label}: {e}"),
    }
}
