//! The one error every command returns: each library's error, and the
//! command line's own checks that need more than one option or the model.
//! `main` prints it on standard error and exits with 1.

use std::path::PathBuf;

use fj::experiments::payload::PayloadError;
use fj::lookup::LookupError;
use fj::plot::PlotError;
use fj::scaffold::ScaffoldError;
use fjsim::check::CheckError;
use fjsim::sweep::SweepError;
use fjsim::{SimError, Stopped};

use super::values::{TorqueLimitCount, ValueError};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model file is wrong (rendered like rustc's diagnostics, with
    /// file:line:col), or the generator failed.
    #[error(transparent)]
    Model(#[from] fjgen::generate::Error),
    /// No such model, or its file is wrong.
    #[error(transparent)]
    Lookup(#[from] LookupError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// `fj new` wrote nothing.
    #[error(transparent)]
    Scaffold(#[from] ScaffoldError),
    /// A `--gain` does not fit the arm.
    #[error(transparent)]
    GainFit(#[from] super::values::GainFitError),
    /// `--compare-observers` runs Fig. 4 at one kd.
    #[error(
        "--compare-observers: give one kd for every joint (Fig. 4 compares the observers at one kd)"
    )]
    CompareObserversKd,
    /// The simulator refused the run.
    #[error("simulating: {0}")]
    Sim(#[from] SimError),
    /// A run stopped early; for a divergence, `hint` says which `fj check`
    /// command analyses these gains.
    #[error("simulating: {stopped}{}", on_next_line(.hint))]
    Stopped {
        stopped: Box<Stopped>,
        hint: Option<String>,
    },
    /// `--plant` names an arm with another joint count.
    #[error(
        "--plant {plant}: its arm has {plant_joints} joints, the controller's model `{model}` has {joints}"
    )]
    PlantJoints {
        plant: String,
        plant_joints: usize,
        model: String,
        joints: usize,
    },
    /// The payload could not be attached to the plant.
    #[error("--payload: {0}")]
    Payload(fjgen::model::PayloadError),
    /// `fj check`'s gain analysis failed.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// `--gains NAME` names no preset of the model file.
    #[error("--gains {preset}: `{model}` has no preset `{preset}` ({})", if available.is_empty() { "its file has no [presets.NAME] table".to_owned() } else { format!("presets: {}", available.join(", ")) })]
    NoPreset {
        preset: String,
        model: String,
        available: Vec<String>,
    },
    /// `--retime` on a model without motion limits.
    #[error(
        "model `{model}` has no motion limits for --retime: add `velocity`, `acceleration` and `jerk` (one value per joint) to its [limits]"
    )]
    NoMotionLimits { model: String },
    /// Time scaling refused the limits or the path.
    #[error("--retime: {0}")]
    Retime(String),
    /// `fj tune` refused an option.
    #[error(transparent)]
    Tune(#[from] fjsim::tune::TuneError),
    /// `fj tune --write` could not update the model file.
    #[error(transparent)]
    TuneWrite(#[from] fjsim::tune::write::WriteError),
    /// `fj tune --write` on a model that is not a file.
    #[error("--write: no model file for `{0}` (give its path)")]
    TuneWriteNoFile(String),
    /// The mismatch sweep refused its configuration or model.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// The simulator refused a mismatch factor.
    #[error("--mismatch: {0}")]
    Mismatch(ValueError),
    /// `--torque-limit` does not have one value per joint of the model.
    #[error(transparent)]
    TorqueLimits(#[from] TorqueLimitCount),
    /// A `--trajectory` file is wrong (file:line:col).
    #[error(transparent)]
    Trajectory(#[from] fj::trajectory_file::TrajectoryFileError),
    /// `fj check --trajectory` could not evaluate the trajectory.
    #[error("--trajectory: {0}")]
    Feasibility(#[from] fjsim::feasibility::FeasibilityError),
    /// `fj check --trajectory`: the trajectory is over a limit (the
    /// report's last line says which and what would help).
    #[error("`{}` is infeasible for `{model}`: {why}", file.display())]
    Infeasible {
        file: PathBuf,
        model: String,
        why: String,
    },
    /// A sensor option, `--velocity fd` or `--log measured` without `--rate`.
    #[error(
        "--encoder-counts, --noise, --velocity fd and --log measured model a sampled-data controller: give --rate too"
    )]
    SensorsNeedRate,
    /// `--compare-velocity` without `--rate`.
    #[error("--compare-velocity compares sampled-data controllers: give --rate")]
    CompareVelocityNeedsRate,
    /// `fj new` without `--urdf` or `--dh` (clap's argument group refuses
    /// this first).
    #[error("fj new: give --urdf FILE or --dh standard|modified --joints N")]
    NewNeedsSource,
    /// `fj excite` or `fj identify` refused its input (the message names
    /// the file, line and column, or the joint).
    #[error("{0}")]
    Identify(String),
    /// A file or folder could not be created or written.
    #[error("cannot {action} `{}`: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    /// A `--json` document could not be written.
    #[error("--json: {0}")]
    Json(String),
}

fn on_next_line(hint: &Option<String>) -> String {
    hint.as_ref().map_or(String::new(), |h| format!("\n{h}"))
}

impl From<PayloadError> for Error {
    fn from(e: PayloadError) -> Self {
        match e {
            PayloadError::Model(e) => Error::Model(e),
            PayloadError::Placement(m) => Error::Payload(m),
        }
    }
}

impl Error {
    /// An [`Error::Io`] for `path`, to hand to `map_err`.
    pub fn io(
        action: &'static str,
        path: &std::path::Path,
    ) -> impl FnOnce(std::io::Error) -> Error {
        move |source| Error::Io {
            action,
            path: path.to_path_buf(),
            source,
        }
    }
}
