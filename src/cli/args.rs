//! The command line's grammar: subcommands and their options, each option
//! read into its type by clap ([`super::values`]).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use fjsim::check::CheckOptions;
use fjsim::tune::TuneOptions;

use super::values::{
    self, CheckRate, DhArg, GainSetting, IntegratorKind, MismatchSetting, ObserverTorqueArg,
    TorqueLimits, VelocityArg,
};

#[derive(Parser)]
#[command(
    name = "fj",
    version,
    about = "Controllers for flexible-joint robot arms from a model file"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Print (or write) the Rust module generated for a model.
    Generate {
        /// A model name from `models/` (e.g. `two_link`) or a path to a model file.
        model: String,
        /// Write the module to this file instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Leave out the explicit n×n partials of α1 and α2.
        #[arg(long)]
        no_partials: bool,
    },
    /// Load a model and run every check (file, symmetry, positive definiteness, Christoffel form),
    /// then the paper's gain conditions (sampled bounds) and the linearised closed loop's eigenvalues.
    Check(CheckArgs),
    /// Graph sizes, operation counts per emitted function, emitted lines and times.
    Stats {
        /// A model name from `models/` or a path to a model file.
        model: String,
    },
    /// Print a shell completion script (e.g. `source <(fj completions bash)`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print fj's man page (roff), or write one page per command into a folder.
    Man {
        /// Write `fj.1` and `fj-COMMAND.1` into this folder instead.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Simulate a model's scenario under its controller; print a summary, write CSV and plots.
    Simulate(Box<SimulateArgs>),
    /// Monte-Carlo sweep of plant/model mismatch (K, J, B, D, g scaled), in parallel; summary table.
    Mismatch(MismatchArgs),
    /// Find gains that work at a controller rate: stable with margin (sampled and continuous),
    /// stable at the corners of ±S mismatch, within the torque limits, tracking; or say why none do.
    Tune(TuneArgs),
    /// Write a commented model file to start from: the chain and limits from a URDF
    /// (or a blank DH table), with K, J, B marked "TODO" to fill in.
    New(NewArgs),
    /// Write an excitation trajectory (CSV of waypoints) within the model's limits, rich enough
    /// for `fj identify` to separate K, J, B, friction and delay: run it on the arm and log it.
    Excite(super::identify::ExciteArgs),
    /// Estimate each joint's K, J, B, Coulomb and viscous friction and the actuation delay from
    /// a logged run (t, q1_i, x1_i, u_i), with standard errors; `--write` them into the model.
    Identify(super::identify::IdentifyArgs),
}

#[derive(clap::Args)]
pub struct CheckArgs {
    /// A model name from `models/` or a path to a model file.
    pub model: String,
    /// Check these gains instead of the model's, e.g. `--gain kd=15` (repeatable).
    #[arg(long = "gain", value_name = "NAME=VALUE", value_parser = values::gain)]
    pub gains: Vec<GainSetting>,
    /// Start from the model file's gain preset `[presets.NAME]` instead of its `[gains]`
    /// (then `--gain` settings apply on top).
    #[arg(long = "gains", value_name = "PRESET")]
    pub preset: Option<String>,
    /// Random samples per sampled bound (D_M, D_m, C_M, beta1, mu1).
    #[arg(long, default_value_t = CheckOptions::default().samples)]
    pub samples: usize,
    /// Seed of the sampler.
    #[arg(long, default_value_t = CheckOptions::default().seed)]
    pub seed: u64,
    /// Times along the reference at which the closed loop is linearised.
    #[arg(long, default_value_t = CheckOptions::default().times)]
    pub times: usize,
    /// Controller rate (Hz) of the sampled-data linearisation, or `none`.
    #[arg(long, value_name = "HZ|none", default_value = "1000", value_parser = values::check_rate)]
    pub rate: CheckRate,
    /// The loop delay the controller is told, control periods (replaces the model
    /// file's `[drive]` delays): its delay margin is reported beside the one of a
    /// controller told nothing.
    #[arg(long, value_name = "PERIODS", value_parser = super::drive::periods)]
    pub delay: Option<f64>,
    /// Skip the delay margins (they linearise the sampled loop once per delay tried).
    #[arg(long)]
    pub no_delay_margin: bool,
    /// Then check a planner's trajectory (a CSV of waypoints, as `fj simulate --trajectory`
    /// reads): the motor torque that follows it exactly (inverse dynamics of eqs 1–2) at
    /// every period of --rate (1 kHz with `none`) and at each waypoint, against the model's
    /// torque and position limits, and how much slower it would have to run. Exits with 1
    /// when it is infeasible.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// Print one JSON document (docs/json.md) on standard output instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct TuneArgs {
    /// A model name from `models/` or a path to a model file.
    pub model: String,
    /// Controller rate, Hz.
    #[arg(long, default_value_t = TuneOptions::default().rate_hz, value_parser = values::hz)]
    pub rate: f64,
    /// Torque limits, N·m: one value for every joint or one per joint;
    /// `none` lifts the model file's `[limits] torque`.
    #[arg(long, value_name = "LIMITS", value_parser = values::torque_limits)]
    pub torque_limit: Option<TorqueLimits>,
    /// Mismatch half-width S: the gains must hold at the 32 corners of factors 1 ± S on
    /// D/C, g, K, J, B (0: no mismatch).
    #[arg(long, default_value_t = TuneOptions::default().mismatch, value_name = "S", value_parser = values::spread)]
    pub mismatch: f64,
    /// Seed of the search's restarts.
    #[arg(long, default_value_t = TuneOptions::default().seed)]
    pub seed: u64,
    /// Gain sets the search may evaluate at the requested rate (half as many at each faster
    /// rate tried); with the seed, this makes the result reproducible.
    #[arg(long, default_value_t = TuneOptions::default().evaluations)]
    pub evaluations: usize,
    /// Wall-clock cap, s: stops the search wherever it is (the result then depends on the
    /// machine's speed).
    #[arg(long, value_name = "SECONDS", value_parser = values::seconds)]
    pub budget: Option<f64>,
    /// Required decay rate of the nominal loops, 1/s.
    #[arg(long, value_name = "PER_SECOND", default_value_t = TuneOptions::default().margin, value_parser = values::decay_rate)]
    pub margin: f64,
    /// Start from these gains instead of the model file's, e.g. `--gain kd=15` (repeatable).
    #[arg(long = "gain", value_name = "NAME=VALUE", value_parser = values::gain)]
    pub gains: Vec<GainSetting>,
    /// Start from the model file's gain preset `[presets.NAME]` instead of its `[gains]`
    /// (then `--gain` settings apply on top).
    #[arg(long = "gains", value_name = "PRESET")]
    pub preset: Option<String>,
    /// Do not try faster rates when no gains work at `--rate`.
    #[arg(long)]
    pub no_fallback: bool,
    /// After the decay search, search this many more gain sets for the smallest second-half
    /// max |e1_i| of the scenario under the drive and the sensors below (the tracking stage;
    /// every constraint still holds). Off when not given.
    #[arg(long, value_name = "EVALUATIONS")]
    pub track: Option<usize>,
    /// The tracking stage's encoders on both q1 and x1, counts per revolution (`2^17`).
    #[arg(long, value_name = "COUNTS", value_parser = values::encoder_counts, requires = "track")]
    pub encoder_counts: Option<f64>,
    /// The tracking stage's motor encoders on x1, counts per revolution of x1 (`2^17*100`;
    /// default: --encoder-counts).
    #[arg(long, value_name = "COUNTS", value_parser = values::encoder_counts, requires = "track")]
    pub motor_encoder_counts: Option<f64>,
    /// The tracking stage's Gaussian noise on each position reading, rad (seeded by --seed).
    #[arg(long, default_value_t = 0.0, value_name = "STD", value_parser = values::std_dev, requires = "track")]
    pub noise: f64,
    /// Write the gains found into the model file's `[gains]` (comments kept).
    #[arg(long)]
    pub write: bool,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    pub interpret: bool,
    /// Print one JSON document (docs/json.md) on standard output instead of the text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub drive: super::drive::DriveArgs,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["urdf", "dh"])))]
pub struct NewArgs {
    /// The model's name (becomes `<name>.toml` and the Rust module `fjctrl::models::<name>`).
    pub name: String,
    /// The URDF to read the arm from.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// The chain's first link (default: the URDF's root link).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    pub base: Option<String>,
    /// The chain's last link (default: the last link reached through revolute joints).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    pub tip: Option<String>,
    /// A blank Denavit–Hartenberg table instead of a URDF.
    #[arg(long, requires = "joints")]
    pub dh: Option<DhArg>,
    /// Number of links of the DH table.
    #[arg(long, requires = "dh")]
    pub joints: Option<usize>,
    /// The folder to write `<name>.toml` into.
    #[arg(long, value_name = "DIR", default_value = "models")]
    pub out: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    pub force: bool,
}

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// A model name compiled into fjctrl (`two_link`) or a path to a model file
    /// (a file that is not compiled in runs through the generator's graph evaluator).
    pub model: String,
    /// Write `<model>.csv` and the figures (PNG) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulated time in seconds (default: the model's scenario, or with
    /// `--trajectory` until 1 s after its last waypoint).
    #[arg(long, value_parser = values::seconds)]
    pub duration: Option<f64>,
    /// Track a planner's trajectory instead of the scenario's reference: a
    /// ROS JointTrajectory as JSON (`FILE.json`: `points` with `positions`,
    /// optional `velocities`, `accelerations`, and `time_from_start`) or a
    /// CSV file of waypoints, `t,q_0,…,q_(n−1)` per row (a header line and
    /// `#` comments allowed), made continuous to the fourth derivative. The
    /// run starts at rest on the first waypoint.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// Pick the trajectory's waypoint times from the model's `[limits]
    /// velocity`, `acceleration` and `jerk` (near time-optimal for its C⁴
    /// segments), keeping its positions and first time.
    #[arg(long, requires = "trajectory")]
    pub retime: bool,
    /// Time between output samples, s.
    #[arg(long, default_value_t = 0.01, value_parser = values::seconds)]
    pub output_step: f64,
    /// `dp` (adaptive Dormand–Prince 5(4)) or `rk4` (fixed step).
    #[arg(long, value_enum, default_value_t = IntegratorKind::Dp)]
    pub integrator: IntegratorKind,
    /// Relative tolerance of `dp`.
    #[arg(long, default_value_t = 1e-8)]
    pub rtol: f64,
    /// Absolute tolerance of `dp`.
    #[arg(long, default_value_t = 1e-10)]
    pub atol: f64,
    /// Step of `rk4`, s.
    #[arg(long, default_value_t = 1e-4)]
    pub dt: f64,
    /// Sampled-data control at this rate (Hz): zero-order hold on u, measurements sampled.
    #[arg(long, value_name = "HZ", value_parser = values::hz)]
    pub rate: Option<f64>,
    /// Override a gain, e.g. `--gain kd=10` (repeatable).
    #[arg(long = "gain", value_name = "NAME=VALUE", value_parser = values::gain)]
    pub gains: Vec<GainSetting>,
    /// Start from the model file's gain preset `[presets.NAME]` instead of its `[gains]`
    /// (then `--gain` settings apply on top).
    #[arg(long = "gains", value_name = "PRESET")]
    pub preset: Option<String>,
    /// Fig. 4: run with kd = 10 under the linear and the paper's nonlinear observer and plot both e1.
    #[arg(long)]
    pub compare_observers: bool,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    pub interpret: bool,
    /// Model mismatch: scale a plant parameter against the controller's model, e.g.
    /// `--mismatch inertia=1.2` (inertia, gravity, stiffness, actuator_inertia, actuator_damping; repeatable).
    #[arg(long = "mismatch", value_name = "NAME=FACTOR", value_parser = values::mismatch)]
    pub mismatch: Vec<MismatchSetting>,
    /// Torque limits, N·m: one value for every joint or one per joint (`80,20`);
    /// `none` lifts the model file's `[limits] torque`.
    #[arg(long, value_name = "LIMITS", value_parser = values::torque_limits)]
    pub torque_limit: Option<TorqueLimits>,
    /// What drives the actuator observer on a clipped joint: `applied` (the applied torque,
    /// v left out: what fjctrl does), `applied-keeping-v` or `commanded` (for comparison).
    #[arg(long, value_enum, default_value_t = ObserverTorqueArg::Applied)]
    pub observer_torque: ObserverTorqueArg,
    /// Encoder resolution on both q1 and x1, counts per revolution (`131072` or `2^17`);
    /// needs --rate.
    #[arg(long, value_name = "COUNTS", value_parser = values::encoder_counts)]
    pub encoder_counts: Option<f64>,
    /// The motor encoders' resolution on x1, counts per revolution of x1: the motor's
    /// counts per revolution times the gear ratio, e.g. `2^17*100` (default: --encoder-counts).
    /// Needs --rate.
    #[arg(long, value_name = "COUNTS", value_parser = values::encoder_counts)]
    pub motor_encoder_counts: Option<f64>,
    /// Additive Gaussian noise on each position reading, standard deviation in rad; needs --rate.
    #[arg(long, default_value_t = 0.0, value_name = "STD", value_parser = values::std_dev)]
    pub noise: f64,
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Velocities for the law: `observers` (the paper) or `fd` (finite differences of the
    /// sampled positions fed to the same law: the naive full-state alternative); needs --rate.
    #[arg(long, value_enum, default_value_t = VelocityArg::Observers)]
    pub velocity: VelocityArg,
    /// Run both velocity sources under the same sensors and print both summaries.
    #[arg(long)]
    pub compare_velocity: bool,
    /// Run MODEL's controller on another model's arm: its D, C, g, K, J, B and `[drive]` are
    /// the plant's (same joint count); the scenario, gains and limits stay MODEL's. E.g. the
    /// controller of an identified model on the arm as it truly is.
    /// A `--payload` is carried by this arm.
    #[arg(long, value_name = "PLANT_MODEL")]
    pub plant: Option<String>,
    /// The plant carries a payload of this many kg the controller does not know about
    /// (a point mass merged into the tip body; arms given as a DH table or URDF only).
    #[arg(long, value_name = "KG", value_parser = values::mass)]
    pub payload: Option<f64>,
    /// Where the payload sits, m, in the tip body's frame.
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,0", value_parser = values::point)]
    pub payload_com: [f64; 3],
    /// What the CSV's q1_, x1_ and u_ columns hold: `plant` (the exact state and the torque
    /// acting) or `measured` (what a robot logs: the readings at each sample, quantised and
    /// noisy, and the torque sent before the drive's delay; what `fj identify` reads). Needs --rate.
    #[arg(long, value_enum, default_value_t = LogArg::Plant)]
    pub log: LogArg,
    /// Print one JSON document (docs/json.md) on standard output instead of the text
    /// (not with --compare-observers or --compare-velocity).
    #[arg(long, conflicts_with_all = ["compare_observers", "compare_velocity"])]
    pub json: bool,
    #[command(flatten)]
    pub drive: super::drive::DriveArgs,
}

/// `fj simulate --log` ([`fjsim::Log`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogArg {
    /// The plant's state and the torque acting.
    #[default]
    Plant,
    /// The readings and the torque sent.
    Measured,
}

impl From<LogArg> for fjsim::Log {
    fn from(l: LogArg) -> Self {
        match l {
            LogArg::Plant => fjsim::Log::Plant,
            LogArg::Measured => fjsim::Log::Measured,
        }
    }
}

#[derive(clap::Args)]
pub struct MismatchArgs {
    /// A model name compiled into fjctrl or a path to a model file.
    pub model: String,
    /// Random runs after the 32 corner runs.
    #[arg(long, default_value_t = 96)]
    pub runs: usize,
    /// Each factor in [1 − SPREAD, 1 + SPREAD].
    #[arg(long, default_value_t = 0.2, value_parser = values::spread)]
    pub spread: f64,
    /// Seed of the random draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sampled-data control at this rate (Hz) instead of continuous time.
    #[arg(long, value_name = "HZ", value_parser = values::hz)]
    pub rate: Option<f64>,
    /// Simulated time, s (default: the model's scenario).
    #[arg(long, value_parser = values::seconds)]
    pub duration: Option<f64>,
    /// A run tracks when its second-half max |e1| is at most this, rad.
    #[arg(long, default_value_t = 0.05, value_parser = values::bound)]
    pub bound: f64,
    /// Run with these gains instead of the model's, e.g. `--gain kd=15` (repeatable).
    #[arg(long = "gain", value_name = "NAME=VALUE", value_parser = values::gain)]
    pub gains: Vec<GainSetting>,
    /// Start from the model file's gain preset `[presets.NAME]` instead of its `[gains]`
    /// (then `--gain` settings apply on top).
    #[arg(long = "gains", value_name = "PRESET")]
    pub preset: Option<String>,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    pub interpret: bool,
    /// Print one JSON document (docs/json.md) on standard output instead of the text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub drive: super::drive::DriveArgs,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_grammar_is_consistent() {
        Cli::command().debug_assert();
    }
}
