//! `--json` of `fj check`, `fj tune`, `fj simulate` and `fj mismatch`: one
//! JSON document on standard output (every key, its type and unit:
//! docs/json.md). The reports serialise themselves (fjsim's
//! `serde::Serialize`); this adds the command line's own parts (the model
//! checks, the trajectory file, what was written) around them. Progress
//! and warnings stay on standard error; exit codes are the text's.

use fj::report::ChecksPassed;
use fjgen::dynamics::CoriolisSource;
use serde::Serialize;

use super::Error;

/// Prints `doc` as one pretty-printed JSON document and a newline.
pub fn print<T: Serialize>(doc: &T) -> Result<(), Error> {
    // serde_json fails only on a map with keys that are not strings or on a
    // custom error, neither of which the documents have; still, say so.
    let text = serde_json::to_string_pretty(doc).map_err(|e| Error::Json(e.to_string()))?;
    outln!("{text}");
    Ok(())
}

/// The model checks `fj check` prints first.
#[derive(Serialize)]
pub struct ModelChecks<'a> {
    /// Always true: a model that fails a check is an error, not a document.
    pub passed: bool,
    /// Configurations at which D was found symmetric and positive definite.
    pub d_samples: usize,
    /// `given` (and of Christoffel form) or `christoffel` (derived).
    pub coriolis: &'static str,
    /// For a URDF, what fj did with it (one line each).
    pub urdf: &'a [String],
}

impl<'a> ModelChecks<'a> {
    pub fn of(c: &'a ChecksPassed) -> Self {
        ModelChecks {
            passed: true,
            d_samples: c.samples,
            coriolis: match c.coriolis {
                CoriolisSource::Given => "given",
                CoriolisSource::Christoffel => "christoffel",
            },
            urdf: &c.urdf,
        }
    }
}

/// `fj check --trajectory FILE`: the file and its check.
#[derive(Serialize)]
pub struct TrajectoryPart<'a> {
    /// The file, as given.
    pub file: String,
    /// `verdict.kind == "feasible"`.
    pub feasible: bool,
    #[serde(flatten)]
    pub check: &'a fjsim::feasibility::TrajectoryCheck,
}

/// `fj check --json`.
#[derive(Serialize)]
pub struct CheckDocument<'a> {
    pub model_checks: ModelChecks<'a>,
    #[serde(flatten)]
    pub analysis: &'a fjsim::check::Report,
    pub friction_cost: Option<&'a fjsim::drive::FrictionCost>,
    pub trajectory: Option<TrajectoryPart<'a>>,
}

/// `fj tune --json`.
#[derive(Serialize)]
pub struct TuneDocument<'a> {
    #[serde(flatten)]
    pub report: &'a fjsim::tune::TuneReport,
    /// The model file `--write` wrote the gains into, if it did.
    pub written: Option<String>,
}

/// `fj mismatch --json`.
#[derive(Serialize)]
pub struct MismatchDocument<'a> {
    #[serde(flatten)]
    pub report: &'a fjsim::sweep::SweepReport,
    /// Threads of the pool the runs shared.
    pub threads: usize,
    /// Wall-clock time of the sweep, s.
    pub seconds: f64,
}

/// `fj simulate --json`: what the text says of the run, field by field.
#[derive(Serialize, Default)]
pub struct SimulateDocument {
    pub model: String,
    /// `--plant`: the model whose arm ran under `model`'s controller.
    pub plant: Option<String>,
    pub joints: usize,
    /// Interpreted from the model file (else compiled into fjctrl).
    pub interpreted: bool,
    /// `--payload`: the point mass the controller does not know.
    pub payload: Option<PayloadPart>,
    /// `--trajectory`: the reference's waypoints.
    pub reference: Option<ReferencePart>,
    /// `--mismatch` factors of the plant (`null`: none).
    pub mismatch: Option<fjsim::Mismatch>,
    pub mode: fjsim::Mode,
    /// Requested simulated time, s.
    pub duration: f64,
    /// The sensor model (`null`: exact positions).
    pub sensors: Option<SensorsPart>,
    /// The drive (`null`: ideal).
    pub drive: Option<DrivePart>,
    /// Torque limits, N·m (`null`: none).
    pub torque_limits: Option<Vec<f64>>,
    /// What drives the actuator observer on a clipped joint.
    pub observer_torque: &'static str,
    /// Output samples recorded.
    pub output_samples: usize,
    /// Time of the last output sample, s.
    pub t_end: f64,
    /// The run stopped early (then `error` says why and the exit code is 1).
    pub stopped: bool,
    pub error: Option<String>,
    /// The figures of merit (`null` when the run stopped early).
    pub summary: Option<fjsim::Summary>,
    /// Law evaluations at which a torque limit clipped, and of how many.
    pub torque_limited: Option<Clipped>,
    /// Files written with `--out`.
    pub written: Vec<String>,
}

#[derive(Serialize)]
pub struct PayloadPart {
    /// kg.
    pub mass: f64,
    /// m, in the tip body's frame.
    pub com: [f64; 3],
}

#[derive(Serialize)]
pub struct ReferencePart {
    pub file: String,
    pub waypoints: usize,
    /// First and last waypoint time, s.
    pub start: f64,
    pub end: f64,
    /// The last waypoint is held this long, s.
    pub hold_after: f64,
    /// The file's timing against the model's motion limits (above 1: too
    /// fast), when the model has them and `--retime` is off.
    pub limit_ratio: Option<f64>,
    /// `--retime`: the spans before and after and the file's limit ratio.
    pub retimed: Option<Retimed>,
}

#[derive(Serialize)]
pub struct Retimed {
    /// s.
    pub span_before: f64,
    /// s.
    pub span_after: f64,
    pub limit_ratio_before: f64,
}

#[derive(Serialize)]
pub struct SensorsPart {
    pub encoder_counts: Option<f64>,
    pub motor_encoder_counts: Option<f64>,
    /// rad.
    pub noise_std: f64,
    pub seed: u64,
}

#[derive(Serialize)]
pub struct DrivePart {
    pub description: String,
    /// `predicts` (told a drive, predicts over the delay), `knows` (told,
    /// no prediction) or `ideal` (assumes an ideal drive). The drive it is
    /// told is the plant's, except under `--plant`, where it is its own
    /// model file's.
    pub controller: &'static str,
    pub friction_feedforward: bool,
}

#[derive(Serialize)]
pub struct Clipped {
    pub clipped: usize,
    pub of: usize,
}
