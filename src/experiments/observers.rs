//! The paper's Fig. 4: the tracking error under the linear link velocity
//! observer (eq 11) against the nonlinear one, in both signs of its extra
//! term, at kd = 10.

use std::fmt;
use std::path::{Path, PathBuf};

use super::{Outcome, ProgressFor, config_like, run, write_outcome};
use crate::plot::{LineStyle, PlotError};
use fjsim::{ObserverKind, SimConfig, SimModel, Trajectory};

/// The kd of the paper's Fig. 4.
pub const FIG4_KD: f64 = 10.0;

/// Why the comparison can only be simulated.
pub const NOTE: &str = "note: the nonlinear observer's extra term uses r̃1 = r1 − r̂1, which needs the true link velocity: it can only be simulated.";

/// The observers compared, with their labels and line styles (the paper:
/// linear solid, nonlinear dotted).
pub const OBSERVERS: [(ObserverKind, &str, LineStyle); 3] = [
    (
        ObserverKind::Linear,
        "e1, linear observer (eq 11)",
        LineStyle::Solid,
    ),
    (
        ObserverKind::Nonlinear,
        "e1, nonlinear observer (contract's sign)",
        LineStyle::Dotted,
    ),
    (
        ObserverKind::NonlinearOppositeSign,
        "e1, nonlinear observer, opposite sign",
        LineStyle::Dashed,
    ),
];

/// One observer's run.
pub struct ObserverRun {
    /// Which observer.
    pub kind: ObserverKind,
    /// Its label (in the text and the figure's legend).
    pub label: &'static str,
    /// Its line in the figure.
    pub style: LineStyle,
    /// The run.
    pub outcome: Outcome,
}

/// Every observer of [`OBSERVERS`] run under the same configuration.
pub struct ObserverComparison {
    /// The kd all runs used.
    pub kd: f64,
    /// One run per observer, in [`OBSERVERS`] order.
    pub runs: Vec<ObserverRun>,
}

/// Runs `base` (its observer replaced) once per observer of [`OBSERVERS`],
/// with kd = `kd` (`None`: [`FIG4_KD`], the paper's).
pub fn compare_observers(
    model: &SimModel,
    base: &SimConfig,
    kd: Option<f64>,
    progress: ProgressFor,
) -> ObserverComparison {
    let kd = kd.unwrap_or(FIG4_KD);
    let runs = OBSERVERS
        .iter()
        .map(|&(kind, label, style)| {
            let mut cfg = config_like(base);
            cfg.gains.kd.fill(kd);
            cfg.observer = kind;
            ObserverRun {
                kind,
                label,
                style,
                outcome: run(model, cfg, label, progress),
            }
        })
        .collect();
    ObserverComparison { kd, runs }
}

impl ObserverComparison {
    /// Writes Fig. 4 (`<dir>/<model>_observers.png`) from the runs that
    /// finished ([`crate::figures::write_observer_comparison`]).
    pub fn write_figure(&self, dir: &Path, model: &str) -> Result<PathBuf, PlotError> {
        let finished: Vec<(&str, &Trajectory, LineStyle)> = self
            .runs
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok().map(|tr| (r.label, tr, r.style)))
            .collect();
        crate::figures::write_observer_comparison(dir, model, &finished, self.kd)
    }
}

/// Each run: a blank line, `label (kd = …):` and its summary table (or why
/// it stopped).
impl fmt::Display for ObserverComparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for r in &self.runs {
            writeln!(f, "\n{} (kd = {}):", r.label, self.kd)?;
            write_outcome(f, r.label, &r.outcome)?;
        }
        Ok(())
    }
}
