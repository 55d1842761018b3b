//! The paper's observers against the naive alternative, finite-difference
//! velocities fed to the same law, under the same sampled-data controller
//! and sensors.

use std::fmt;

use super::{Outcome, ProgressFor, config_like, describe_mode, run, write_outcome};
use fjsim::{Mode, SimConfig, SimModel, VelocitySource};

/// The velocity sources compared, with their labels.
pub const SOURCES: [(VelocitySource, &str); 2] = [
    (
        VelocitySource::Observers,
        "observers (the paper: positions only)",
    ),
    (
        VelocitySource::FiniteDifference,
        "finite-difference velocities, full-state law",
    ),
];

/// The comparison needs a controller rate: finite differences are taken
/// between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the velocity sources are compared under a sampled-data controller: the run needs a rate")]
pub struct NeedsSampledData;

/// One velocity source's run.
pub struct VelocityRun {
    /// Where the law's velocities came from.
    pub source: VelocitySource,
    /// Its label.
    pub label: &'static str,
    /// The run.
    pub outcome: Outcome,
}

/// Both sources of [`SOURCES`] run under the same configuration.
pub struct VelocityComparison {
    /// The controller's mode (sampled).
    pub mode: Mode,
    /// One run per source, in [`SOURCES`] order.
    pub runs: Vec<VelocityRun>,
}

/// Runs `base` (its velocity source replaced) once per source of
/// [`SOURCES`]; `base` must be sampled-data.
pub fn compare_velocity(
    model: &SimModel,
    base: &SimConfig,
    progress: ProgressFor,
) -> Result<VelocityComparison, NeedsSampledData> {
    if !matches!(base.mode, Mode::Sampled { .. }) {
        return Err(NeedsSampledData);
    }
    let runs = SOURCES
        .iter()
        .map(|&(source, label)| {
            let mut cfg = config_like(base);
            cfg.velocity = source;
            VelocityRun {
                source,
                label,
                outcome: run(model, cfg, label, progress),
            }
        })
        .collect();
    Ok(VelocityComparison {
        mode: base.mode,
        runs,
    })
}

/// Each run: a blank line, `label, mode:` and its summary table (or why it
/// stopped).
impl fmt::Display for VelocityComparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mode = describe_mode(self.mode);
        for r in &self.runs {
            writeln!(f, "\n{}, {mode}:", r.label)?;
            write_outcome(f, r.label, &r.outcome)?;
        }
        Ok(())
    }
}
