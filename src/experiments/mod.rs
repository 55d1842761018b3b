//! The experiments `fj simulate` runs besides a plain run, each a function
//! returning what it found: the paper's Fig. 4 comparison of link velocity
//! observers ([`observers`]), the observers against finite-difference
//! velocities under the same sensors ([`velocity`]), and a plant carrying
//! a payload the controller does not know about ([`payload`]).

pub mod observers;
pub mod payload;
pub mod velocity;

use std::fmt;

use fjsim::{Mode, SimConfig, SimModel, Stopped, Summary, Trajectory, simulate_to_stop};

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
        gains: cfg.gains.clone(),
        observer: cfg.observer,
        torque_limits: cfg.torque_limits.clone(),
        observer_torque: cfg.observer_torque,
        sensors: cfg.sensors,
        velocity: cfg.velocity,
        drive: cfg.drive.clone(),
        controller_drive: cfg.controller_drive.clone(),
        compensation: cfg.compensation,
        log: cfg.log,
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

#[cfg(test)]
mod tests {
    use super::observers::{FIG4_KD, OBSERVERS, compare_observers};
    use super::payload::{Payload, PayloadError, with_payload};
    use super::velocity::{NeedsSampledData, compare_velocity};
    use super::*;
    use fjsim::{ObserverKind, compiled};

    fn short(model: &SimModel, rate_hz: Option<f64>) -> SimConfig {
        let mut cfg = SimConfig::new(model);
        cfg.duration = 0.2;
        if let Some(rate_hz) = rate_hz {
            cfg.mode = Mode::Sampled { rate_hz };
        }
        cfg
    }

    #[test]
    fn observer_comparison_runs_each_observer_at_the_papers_kd() {
        let m = compiled::model("one_link").unwrap();
        let c = compare_observers(&m, &short(&m, None), None, &no_progress);
        assert_eq!(c.kd, FIG4_KD);
        let kinds: Vec<ObserverKind> = c.runs.iter().map(|r| r.kind).collect();
        assert_eq!(kinds, OBSERVERS.map(|o| o.0));
        assert!(c.runs.iter().all(|r| r.outcome.is_ok()));
        let text = c.to_string();
        assert!(
            text.contains("e1, linear observer (eq 11) (kd = 10):"),
            "{text}"
        );
        assert!(text.contains("max |e1|"), "{text}");
        let c = compare_observers(&m, &short(&m, None), Some(4.0), &no_progress);
        assert!(c.to_string().contains("(kd = 4):"));
    }

    #[test]
    fn velocity_comparison_needs_a_rate_and_runs_both_sources() {
        let m = compiled::model("two_link").unwrap();
        assert!(matches!(
            compare_velocity(&m, &short(&m, None), &no_progress),
            Err(NeedsSampledData)
        ));
        let c = compare_velocity(&m, &short(&m, Some(1000.0)), &no_progress).unwrap();
        assert_eq!(c.runs.len(), 2);
        let text = c.to_string();
        assert!(
            text.contains("observers (the paper: positions only), sampled data at 1000 Hz:"),
            "{text}"
        );
        assert!(text.contains("finite-difference velocities"), "{text}");
    }

    #[test]
    fn a_payload_needs_a_chain() {
        let m = compiled::model("two_link").unwrap();
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/two_link.toml");
        let payload = Payload {
            mass: 1.0,
            com: [0.0; 3],
        };
        match with_payload(m, &file, payload) {
            Err(PayloadError::Placement(e @ fjgen::model::PayloadError::NotAChain { .. })) => {
                assert!(e.to_string().contains("kinematic chain"), "{e}")
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("two_link has no chain"),
        }
        assert_eq!(
            payload.to_string(),
            "a 1 kg payload at [0.0, 0.0, 0.0] m in the tip frame"
        );
    }
}
