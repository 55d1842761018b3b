//! `fj`: generate, check and inspect position-only backstepping controllers
//! for flexible-joint arms. Thin: parses arguments and calls the libraries.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use std::io::IsTerminal;

use clap::{Parser, Subcommand};
use fj::plot::LineStyle;
use fj::sim::sweep::SweepConfig;
use fj::sim::{
    Integrator, Mismatch, Mode, ObserverKind, ObserverTorque, Sensors, SimConfig, SimModel,
    Summary, Trajectory, VelocitySource,
};
use fjctrl::Gains;
use fjgen::generate::{Options, Pipeline};

/// `println!` that ends the program quietly when standard output is closed
/// (e.g. `fj stats two_link | head`), instead of panicking.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

/// `print!` with the same behaviour as [`outln!`].
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

#[derive(Parser)]
#[command(
    name = "fj",
    version,
    about = "Controllers for flexible-joint robot arms from a model file"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
    Check {
        /// A model name from `models/` or a path to a model file.
        model: String,
        /// Check these gains instead of the model's, e.g. `--gain kd=15` (repeatable).
        #[arg(long = "gain", value_name = "NAME=VALUE")]
        gains: Vec<String>,
        /// Random samples per sampled bound (D_M, D_m, C_M, beta1, mu1).
        #[arg(long, default_value_t = fj::check::CheckOptions::default().samples)]
        samples: usize,
        /// Seed of the sampler.
        #[arg(long, default_value_t = fj::check::CheckOptions::default().seed)]
        seed: u64,
        /// Times along the reference at which the closed loop is linearised.
        #[arg(long, default_value_t = fj::check::CheckOptions::default().times)]
        times: usize,
        /// Controller rate (Hz) of the sampled-data linearisation, or `none`.
        #[arg(long, default_value = "1000")]
        rate: String,
    },
    /// Graph sizes, operation counts per emitted function, emitted lines and times.
    Stats {
        /// A model name from `models/` or a path to a model file.
        model: String,
    },
    /// Simulate a model's scenario under its controller; print a summary, write CSV and plots.
    Simulate(Box<SimulateArgs>),
    /// Monte-Carlo sweep of plant/model mismatch (K, J, B, D, g scaled), in parallel; summary table.
    Mismatch(MismatchArgs),
    /// Write a commented model file to start from: the chain and limits from a URDF
    /// (or a blank DH table), with K, J, B marked "TODO" to fill in.
    New(NewArgs),
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["urdf", "dh"])))]
struct NewArgs {
    /// The model's name (becomes `<name>.toml` and the Rust module `fjctrl::models::<name>`).
    name: String,
    /// The URDF to read the arm from.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// The chain's first link (default: the URDF's root link).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// The chain's last link (default: the last link reached through revolute joints).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// A blank Denavit–Hartenberg table instead of a URDF.
    #[arg(long, value_parser = ["standard", "modified"], requires = "joints")]
    dh: Option<String>,
    /// Number of links of the DH table.
    #[arg(long, requires = "dh")]
    joints: Option<usize>,
    /// The folder to write `<name>.toml` into.
    #[arg(long, value_name = "DIR", default_value = "models")]
    out: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// A model name compiled into fjctrl (`two_link`) or a path to a model file
    /// (a file that is not compiled in runs through the generator's graph evaluator).
    model: String,
    /// Write `<model>.csv` and the figures (PNG) into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated time in seconds (default: the model's scenario).
    #[arg(long)]
    duration: Option<f64>,
    /// Time between output samples, s.
    #[arg(long, default_value_t = 0.01)]
    output_step: f64,
    /// `dp` (adaptive Dormand–Prince 5(4)) or `rk4` (fixed step).
    #[arg(long, default_value = "dp")]
    integrator: String,
    /// Relative tolerance of `dp`.
    #[arg(long, default_value_t = 1e-8)]
    rtol: f64,
    /// Absolute tolerance of `dp`.
    #[arg(long, default_value_t = 1e-10)]
    atol: f64,
    /// Step of `rk4`, s.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Sampled-data control at this rate (Hz): zero-order hold on u, measurements sampled.
    #[arg(long)]
    rate: Option<f64>,
    /// Override a gain, e.g. `--gain kd=10` (repeatable).
    #[arg(long = "gain", value_name = "NAME=VALUE")]
    gains: Vec<String>,
    /// Fig. 4: run with kd = 10 under the linear and the paper's nonlinear observer and plot both e1.
    #[arg(long)]
    compare_observers: bool,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    interpret: bool,
    /// Model mismatch: scale a plant parameter against the controller's model, e.g.
    /// `--mismatch inertia=1.2` (inertia, gravity, stiffness, actuator_inertia, actuator_damping; repeatable).
    #[arg(long = "mismatch", value_name = "NAME=FACTOR")]
    mismatch: Vec<String>,
    /// Torque limits, N·m: one value for every joint or one per joint (`80,20`);
    /// `none` lifts the model file's `[limits] torque`.
    #[arg(long, value_name = "LIMITS")]
    torque_limit: Option<String>,
    /// What drives the actuator observer on a clipped joint: `applied` (the applied torque,
    /// v left out: what fjctrl does), `applied-keeping-v` or `commanded` (for comparison).
    #[arg(long, default_value = "applied")]
    observer_torque: String,
    /// Encoder resolution on both q1 and x1, counts per revolution (`131072` or `2^17`);
    /// needs --rate.
    #[arg(long, value_name = "COUNTS")]
    encoder_counts: Option<String>,
    /// Additive Gaussian noise on each position reading, standard deviation in rad; needs --rate.
    #[arg(long, default_value_t = 0.0, value_name = "STD")]
    noise: f64,
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Velocities for the law: `observers` (the paper) or `fd` (finite differences of the
    /// sampled positions fed to the same law: the naive full-state alternative); needs --rate.
    #[arg(long, default_value = "observers")]
    velocity: String,
    /// Run both velocity sources under the same sensors and print both summaries.
    #[arg(long)]
    compare_velocity: bool,
    /// The plant carries a payload of this many kg the controller does not know about
    /// (a point mass merged into the tip body; arms given as a DH table or URDF only).
    #[arg(long, value_name = "KG")]
    payload: Option<f64>,
    /// Where the payload sits, m, in the tip body's frame.
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,0")]
    payload_com: String,
}

#[derive(clap::Args)]
struct MismatchArgs {
    /// A model name compiled into fjctrl or a path to a model file.
    model: String,
    /// Random runs after the 32 corner runs.
    #[arg(long, default_value_t = 96)]
    runs: usize,
    /// Each factor in [1 − SPREAD, 1 + SPREAD].
    #[arg(long, default_value_t = 0.2)]
    spread: f64,
    /// Seed of the random draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sampled-data control at this rate (Hz) instead of continuous time.
    #[arg(long)]
    rate: Option<f64>,
    /// Simulated time, s (default: the model's scenario).
    #[arg(long)]
    duration: Option<f64>,
    /// A run tracks when its second-half max |e1| is at most this, rad.
    #[arg(long, default_value_t = 0.05)]
    bound: f64,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    interpret: bool,
}

/// A model name or path → the file: an existing path as given, else
/// `models/<name>.toml` in the current folder, else in this workspace.
fn resolve(model: &str) -> PathBuf {
    let p = Path::new(model);
    if p.exists() {
        return p.to_path_buf();
    }
    let local = Path::new("models").join(format!("{model}.toml"));
    if local.exists() {
        return local;
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{model}.toml"));
    if shipped.exists() {
        return shipped;
    }
    p.to_path_buf()
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Generate {
            model,
            output,
            no_partials,
        } => {
            let path = resolve(&model);
            let options = Options {
                explicit_partials: !no_partials,
                ..Options::default()
            };
            let g = fjgen::generate::generate_file(&path, &options).map_err(|e| e.to_string())?;
            match output {
                Some(out) => {
                    std::fs::write(&out, &g.code)
                        .map_err(|e| format!("cannot write `{}`: {e}", out.display()))?;
                    eprintln!("wrote {} ({} lines)", out.display(), g.code.lines().count());
                }
                None => out!("{}", g.code),
            }
        }
        Command::Check {
            model,
            gains,
            samples,
            seed,
            times,
            rate,
        } => {
            let path = resolve(&model);
            let p = Pipeline::from_file(&path).map_err(|e| e.to_string())?;
            outln!(
                "{}: {} joints, all checks passed (D symmetric and positive definite at {} sampled configurations, C {})",
                p.model.name,
                p.model.n,
                fjgen::dynamics::SAMPLES,
                match p.arm.coriolis_source {
                    fjgen::dynamics::CoriolisSource::Given => "given and of Christoffel form",
                    fjgen::dynamics::CoriolisSource::Christoffel =>
                        "derived by Christoffel symbols",
                }
            );
            // What fj did with a URDF: bodies merged with joints locked, limits taken.
            for line in p.model.urdf_report() {
                outln!("{line}");
            }
            let mut g = fj::check::model_gains(&p);
            for spec in &gains {
                parse_gain(&mut g, spec)?;
            }
            let rate_hz = match rate.trim() {
                "none" => None,
                r => Some(
                    r.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .ok_or_else(|| {
                            format!("--rate `{r}`: expected a rate > 0 in Hz or `none`")
                        })?,
                ),
            };
            let options = fj::check::CheckOptions {
                samples,
                seed,
                times,
                rate_hz,
                ..fj::check::CheckOptions::default()
            };
            let report = fj::check::check(&p, &g, &options).map_err(|e| e.to_string())?;
            out!("{report}");
        }
        Command::Stats { model } => {
            let path = resolve(&model);
            let t0 = Instant::now();
            let mut p = Pipeline::from_file(&path).map_err(|e| e.to_string())?;
            let t_law = t0.elapsed();
            let control = p.control_outputs();
            let law_nodes = p.graph.len();
            let control_cone = p.graph.cone(&control).len();
            let t1 = Instant::now();
            let g = p.emit(&Options::default()).map_err(|e| e.to_string())?;
            let t_emit = t1.elapsed();
            outln!("model {} ({} joints)", p.model.name, p.model.n);
            let source = match &p.model.chain {
                None => "D, g (and C) as written in the model file".to_string(),
                Some(c) => format!(
                    "D, g from the kinematic chain ({}, {} joints), C by Christoffel",
                    match &c.source {
                        fjgen::model::chain::ChainSource::Dh(
                            fjgen::model::chain::Convention::Standard,
                        ) => "standard DH".to_string(),
                        fjgen::model::chain::ChainSource::Dh(
                            fjgen::model::chain::Convention::Modified,
                        ) => "modified DH".to_string(),
                        fjgen::model::chain::ChainSource::Urdf { path } => format!("URDF {path}"),
                    },
                    c.joints.len()
                ),
            };
            outln!("arm: {source}");
            for line in p.model.urdf_report() {
                outln!("  {line}");
            }
            outln!(
                "law: alpha1's D a + C v1 + g {}",
                match p.model.options.formulation {
                    fjgen::model::Formulation::Lagrangian =>
                        "from the D, C, g matrices (lagrangian)",
                    fjgen::model::Formulation::Recursive =>
                        "by recursive Newton-Euler, Coriolis term polarised (recursive)",
                }
            );
            outln!(
                "graph: {law_nodes} nodes after the law, {} after emission (explicit partials {})",
                g.graph_nodes,
                if g.explicit_partials {
                    "emitted"
                } else {
                    "off"
                }
            );
            let (dag, shared) = p.emitted_control_path();
            outln!("control path (u, p1_dot, p2_dot): {control_cone} nodes");
            outln!(
                "  as built:                    {}",
                p.graph.op_counts(&control)
            );
            outln!(
                "  as emitted (shared sums, common pairs): {}",
                dag.op_counts(&shared)
            );
            outln!("emitted: {} lines", g.code.lines().count());
            outln!("{:<20} {:>6} {:>8}  operations", "function", "lets", "ops");
            for (name, lets, ops) in &g.functions {
                outln!("{name:<20} {lets:>6} {:>8}  {ops}", ops.total());
            }
            outln!(
                "time: load+check+law {:.1} ms, emit {:.1} ms",
                t_law.as_secs_f64() * 1e3,
                t_emit.as_secs_f64() * 1e3
            );
        }
        Command::Simulate(args) => simulate(*args)?,
        Command::Mismatch(args) => mismatch(args)?,
        Command::New(args) => {
            let source = match (args.urdf, args.dh) {
                (Some(file), _) => fj::scaffold::Source::Urdf {
                    file,
                    base: args.base,
                    tip: args.tip,
                },
                (None, Some(convention)) => fj::scaffold::Source::Dh {
                    convention,
                    joints: args.joints.unwrap_or(0),
                },
                (None, None) => {
                    return Err(
                        "fj new: give --urdf FILE or --dh standard|modified --joints N".into(),
                    );
                }
            };
            let path = fj::scaffold::write(&args.name, &source, &args.out, args.force)?;
            outln!("wrote {}", path.display());
            outln!(
                "next: replace every \"TODO\" (K, J, B{}), then `fj check {}`",
                if matches!(source, fj::scaffold::Source::Dh { .. }) {
                    ", the DH table"
                } else {
                    ""
                },
                path.display()
            );
        }
    }
    Ok(())
}

/// The model to simulate: compiled if MODEL names a compiled model (and
/// `--interpret` is not given), otherwise interpreted from the file.
fn sim_model(model: &str, interpret: bool) -> Result<SimModel, String> {
    if !interpret
        && !model.ends_with(".toml")
        && !Path::new(model).exists()
        && let Some(m) = fj::sim::compiled::model(model)
    {
        return Ok(m);
    }
    let path = resolve(model);
    if !path.exists() {
        return Err(format!(
            "no model `{model}`: not compiled in (compiled: {}) and no such file",
            fj::sim::compiled::names().join(", ")
        ));
    }
    fj::sim::interpreted::from_file(&path).map_err(|e| e.to_string())
}

fn parse_gain(g: &mut Gains, spec: &str) -> Result<(), String> {
    let (name, value) = spec
        .split_once('=')
        .ok_or_else(|| format!("--gain `{spec}`: expected NAME=VALUE, e.g. kd=10"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("--gain `{spec}`: `{value}` is not a number"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!(
            "--gain `{spec}`: gains must be finite and positive"
        ));
    }
    let name = name.trim();
    let slot = g.get_mut(name).ok_or_else(|| {
        format!(
            "--gain: unknown gain `{name}` (gains: {})",
            fjcore::GAIN_NAMES.join(", ")
        )
    })?;
    *slot = v;
    Ok(())
}

fn config(model: &SimModel, args: &SimulateArgs) -> Result<SimConfig, String> {
    let mut cfg = SimConfig::new(model);
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err("--duration must be a positive number of seconds".into());
        }
        cfg.duration = d;
    }
    if !(args.output_step.is_finite() && args.output_step > 0.0) {
        return Err("--output-step must be a positive number of seconds".into());
    }
    cfg.output_step = args.output_step;
    cfg.integrator = match args.integrator.as_str() {
        "dp" => Integrator::DormandPrince {
            rtol: args.rtol,
            atol: args.atol,
        },
        "rk4" => Integrator::Rk4 { dt: args.dt },
        other => return Err(format!("--integrator `{other}`: expected `dp` or `rk4`")),
    };
    if let Some(r) = args.rate {
        if !(r.is_finite() && r > 0.0) {
            return Err("--rate must be a positive number of Hz".into());
        }
        cfg.mode = Mode::Sampled { rate_hz: r };
    }
    for g in &args.gains {
        parse_gain(&mut cfg.gains, g)?;
    }
    if let Some(spec) = &args.torque_limit {
        cfg.torque_limits = parse_torque_limits(spec, model.plant.n())?;
    }
    cfg.observer_torque = match args.observer_torque.as_str() {
        "applied" => ObserverTorque::Applied,
        "commanded" => ObserverTorque::Commanded,
        "applied-keeping-v" => ObserverTorque::AppliedKeepingV,
        other => {
            return Err(format!(
                "--observer-torque `{other}`: expected `applied`, `applied-keeping-v` or `commanded`"
            ));
        }
    };
    cfg.sensors = Sensors {
        encoder_counts: args
            .encoder_counts
            .as_deref()
            .map(parse_counts)
            .transpose()?,
        noise_std: args.noise,
        seed: args.seed,
    };
    if !(args.noise.is_finite() && args.noise >= 0.0) {
        return Err("--noise must be a standard deviation ≥ 0 (rad)".into());
    }
    cfg.velocity = parse_velocity(&args.velocity)?;
    let sampled = matches!(cfg.mode, Mode::Sampled { .. });
    if !sampled && (!cfg.sensors.is_exact() || cfg.velocity != VelocitySource::Observers) {
        return Err(
            "--encoder-counts, --noise and --velocity fd model a sampled-data controller: give --rate too"
                .into(),
        );
    }
    Ok(cfg)
}

fn parse_velocity(s: &str) -> Result<VelocitySource, String> {
    match s {
        "observers" | "observer" => Ok(VelocitySource::Observers),
        "fd" | "finite-difference" => Ok(VelocitySource::FiniteDifference),
        other => Err(format!(
            "--velocity `{other}`: expected `observers` or `fd`"
        )),
    }
}

/// `131072` or `2^17`.
fn parse_counts(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let v = match t.split_once('^') {
        Some((b, e)) => {
            let b: f64 = b
                .trim()
                .parse()
                .map_err(|_| format!("--encoder-counts `{s}`: `{b}` is not a number"))?;
            let e: f64 = e
                .trim()
                .parse()
                .map_err(|_| format!("--encoder-counts `{s}`: `{e}` is not a number"))?;
            b.powf(e)
        }
        None => t
            .parse()
            .map_err(|_| format!("--encoder-counts `{s}`: not a number (e.g. 131072 or 2^17)"))?,
    };
    if !(v.is_finite() && v >= 1.0) {
        return Err(format!("--encoder-counts `{s}`: need a finite count ≥ 1"));
    }
    Ok(v)
}

/// `none`, one value for all joints, or n comma-separated values.
fn parse_torque_limits(spec: &str, n: usize) -> Result<Option<Vec<f64>>, String> {
    if spec.trim() == "none" {
        return Ok(None);
    }
    let vals: Vec<f64> = spec
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| format!("--torque-limit `{spec}`: `{}` is not a number", v.trim()))
        })
        .collect::<Result<_, _>>()?;
    let vals = match vals.len() {
        1 => vec![vals[0]; n],
        k if k == n => vals,
        k => {
            return Err(format!(
                "--torque-limit `{spec}`: {k} values for {n} joints (give 1 or {n})"
            ));
        }
    };
    if !vals.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(format!(
            "--torque-limit `{spec}`: limits must be finite and > 0"
        ));
    }
    Ok(Some(vals))
}

fn mismatch(args: MismatchArgs) -> Result<(), String> {
    let mode = match args.rate {
        Some(r) if r.is_finite() && r > 0.0 => Mode::Sampled { rate_hz: r },
        Some(_) => return Err("--rate must be a positive number of Hz".into()),
        None => Mode::Continuous,
    };
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err("--duration must be a positive number of seconds".into());
    }
    // Fail early, with the model's own error, before starting the pool.
    sim_model(&args.model, args.interpret)?;
    let cfg = SweepConfig {
        random_runs: args.runs,
        spread: args.spread,
        seed: args.seed,
        mode,
        duration: args.duration,
        tracking_bound: args.bound,
    };
    let start = Instant::now();
    let report =
        fj::sim::sweep::mismatch_sweep(|| Ok(sim_model(&args.model, args.interpret)?), cfg)
            .map_err(|e| e.to_string())?;
    out!("{}", report.table());
    outln!(
        "{} runs on {} threads in {:.1} s",
        report.runs.len(),
        rayon::current_num_threads(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Runs with a progress line on a terminal when the run takes more than a
/// moment. A run that stops early returns what it recorded and why
/// (`Display`: what diverged, when).
fn run_sim(
    model: &SimModel,
    mut cfg: SimConfig,
    what: &str,
) -> Result<Trajectory, Box<fj::sim::Stopped>> {
    if std::io::stderr().is_terminal() {
        let start = Instant::now();
        let what = what.to_string();
        cfg.progress = Some(Box::new(move |f: f64| {
            if start.elapsed().as_secs_f64() > 0.5 {
                eprint!("\r{what}: {:3.0} %", 100.0 * f);
                if f >= 1.0 {
                    eprintln!();
                }
            }
        }));
    }
    fj::sim::simulate_to_stop(model, &mut cfg)
}

fn simulate(args: SimulateArgs) -> Result<(), String> {
    let mut mismatch = Mismatch::default();
    for m in &args.mismatch {
        let (name, value) = m
            .split_once('=')
            .ok_or_else(|| format!("--mismatch `{m}`: expected NAME=FACTOR, e.g. inertia=1.2"))?;
        let f: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("--mismatch `{m}`: `{value}` is not a number"))?;
        mismatch.set(name.trim(), f).map_err(|e| e.to_string())?;
    }
    let mut model = sim_model(&args.model, args.interpret)?;
    if let Some(kg) = args.payload {
        let com: Vec<f64> = args
            .payload_com
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("--payload-com `{}`: expected X,Y,Z in m", args.payload_com))?;
        let com: [f64; 3] = com.try_into().map_err(|_| {
            format!(
                "--payload-com `{}`: expected three numbers",
                args.payload_com
            )
        })?;
        let p = Pipeline::from_file(&resolve(&args.model)).map_err(|e| e.to_string())?;
        let heavy = p
            .model
            .with_payload(kg, com)
            .map_err(|e| format!("--payload: {e}"))?;
        let heavy = Pipeline::from_model(heavy).map_err(|e| e.to_string())?;
        model.plant = fj::sim::interpreted::plant_from_pipeline(&heavy);
        outln!(
            "plant carries a {kg} kg payload at {com:?} m in the tip frame; the controller does not know"
        );
    }
    let model = model.with_mismatch(mismatch);
    let how = if model.interpreted {
        "interpreted from the model file through the generator's graph (slower than compiled code)"
    } else {
        "compiled into fjctrl"
    };
    outln!("model {} ({} joints), {how}", model.name, model.plant.n());
    if mismatch != Mismatch::default() {
        outln!("plant mismatch against the controller's model: {mismatch:?}");
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    }
    if args.compare_observers {
        let kinds = [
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
        let mut runs = Vec::new();
        let mut kd = 10.0;
        for (kind, label, style) in kinds {
            let mut cfg = config(&model, &args)?;
            if !args.gains.iter().any(|g| g.trim_start().starts_with("kd")) {
                cfg.gains.kd = 10.0;
            }
            kd = cfg.gains.kd;
            cfg.observer = kind;
            outln!("\n{label} (kd = {kd}):");
            match run_sim(&model, cfg, label) {
                Ok(tr) => {
                    out!("{}", Summary::of(&tr).table());
                    runs.push((label, tr, style));
                }
                Err(e) => outln!("  {label}: {e}"),
            }
        }
        if let Some(dir) = &args.out {
            let list: Vec<(&str, &Trajectory, LineStyle)> =
                runs.iter().map(|(l, t, s)| (*l, t, *s)).collect();
            let p = fj::figures::write_observer_comparison(dir, &model.name, &list, kd)?;
            outln!("\nwrote {}", p.display());
        }
        outln!(
            "\nnote: the nonlinear observer's extra term uses r̃1 = r1 − r̂1, which needs the true link velocity: it can only be simulated."
        );
        return Ok(());
    }
    let cfg = config(&model, &args)?;
    let mode = match cfg.mode {
        Mode::Continuous => "continuous time".to_string(),
        Mode::Sampled { rate_hz } => format!("sampled data at {rate_hz} Hz"),
    };
    let se = cfg.sensors;
    if !se.is_exact() {
        outln!(
            "sensors: {}, noise σ = {} rad (seed {})",
            se.encoder_counts
                .map_or("exact positions".to_string(), |c| format!(
                    "{c} counts/rev encoders on q1 and x1 (step {:.3e} rad)",
                    std::f64::consts::TAU / c
                )),
            se.noise_std,
            se.seed
        );
    }
    if let Some(lim) = &cfg.torque_limits {
        outln!(
            "torque limits {lim:?} N·m, actuator observer fed the {} torque",
            match cfg.observer_torque {
                ObserverTorque::Applied => "applied (v left out while clipped)",
                ObserverTorque::Commanded => "commanded",
                ObserverTorque::AppliedKeepingV => "applied, v kept (diverges)",
            }
        );
    }
    if args.compare_velocity {
        if !matches!(cfg.mode, Mode::Sampled { .. }) {
            return Err("--compare-velocity compares sampled-data controllers: give --rate".into());
        }
        for (v, label) in [
            (
                VelocitySource::Observers,
                "observers (the paper: positions only)",
            ),
            (
                VelocitySource::FiniteDifference,
                "finite-difference velocities, full-state law",
            ),
        ] {
            let mut c = config(&model, &args)?;
            c.velocity = v;
            outln!("\n{label}, {mode}:");
            match run_sim(&model, c, label) {
                Ok(tr) => out!("{}", Summary::of(&tr).table()),
                Err(e) => outln!("  {label}: {e}"),
            }
        }
        return Ok(());
    }
    let hint = check_hint(&args, &cfg, mismatch != Mismatch::default());
    let (tr, stopped) = match run_sim(&model, cfg, "simulating") {
        Ok(tr) => (tr, None),
        Err(s) if s.trajectory.is_empty() => return Err(format!("simulating: {s}")),
        Err(s) => {
            let s = *s;
            let message = s.to_string();
            let diverged = s.divergence.is_some();
            (s.trajectory, Some((message, diverged)))
        }
    };
    let t_end = tr.t.last().copied().unwrap_or(0.0);
    if stopped.is_some() {
        outln!(
            "{mode}: stopped early; {} samples recorded over {t_end:.3} s",
            tr.len()
        );
    } else {
        outln!("{mode}, {} samples over {t_end:.3} s", tr.len());
        out!("{}", Summary::of(&tr).table());
    }
    if tr.stats.saturated > 0 {
        outln!(
            "torque limited at {} of {} law evaluations",
            tr.stats.saturated,
            if tr.stats.samples > 0 {
                tr.stats.samples
            } else {
                tr.len()
            }
        );
    }
    if let Some(dir) = &args.out {
        let csv = dir.join(format!("{}.csv", model.name));
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(&csv)
                .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?,
        );
        tr.write_csv(&mut f)
            .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?;
        outln!("wrote {}", csv.display());
        let note = match (&stopped, model.interpreted) {
            (Some(_), true) => Some(format!(
                "interpreted model; stopped at t = {t_end:.3} s (see the message)"
            )),
            (Some(_), false) => Some(format!("stopped at t = {t_end:.3} s (see the message)")),
            (None, true) => Some("interpreted model".to_owned()),
            (None, false) => None,
        };
        for p in fj::figures::write_run_figures(dir, &model.name, &tr, note.as_deref())? {
            outln!("wrote {}", p.display());
        }
        if stopped.is_some() {
            outln!(
                "(the CSV and figures end at t = {t_end:.3} s, the last output sample before the stop)"
            );
        }
    }
    if let Some((message, diverged)) = stopped {
        let mut m = format!("simulating: {message}");
        if diverged {
            m.push_str(&format!("\n{hint}"));
        }
        return Err(m);
    }
    Ok(())
}

/// What to run to see whether these gains can work: `fj check` with the
/// run's model, gains and (sampled) rate, and what it leaves out.
fn check_hint(args: &SimulateArgs, cfg: &SimConfig, mismatched: bool) -> String {
    // A path with spaces or quotes is shown quoted, ready to paste.
    let model = if args
        .model
        .chars()
        .any(|c| c.is_whitespace() || "'\"$`\\".contains(c))
    {
        format!("'{}'", args.model.replace('\'', "'\\''"))
    } else {
        args.model.clone()
    };
    let mut cmd = format!("fj check {model}");
    for g in &args.gains {
        cmd.push_str(&format!(" --gain {}", g.trim()));
    }
    let what = match cfg.mode {
        Mode::Sampled { rate_hz } => {
            cmd.push_str(&format!(" --rate {rate_hz}"));
            format!(
                "whether this loop sampled at {rate_hz} Hz is stable along the reference (the spectral radius of one controller period), and in continuous time"
            )
        }
        Mode::Continuous => "whether the closed loop is stable along the reference (the eigenvalues of its linearisation; a positive real part means these gains cannot work)".to_owned(),
    };
    let mut left_out = Vec::new();
    if mismatched {
        left_out.push("--mismatch");
    }
    if args.payload.is_some() {
        left_out.push("--payload");
    }
    if cfg.torque_limits.is_some() {
        left_out.push("the torque limits");
    }
    if !cfg.sensors.is_exact() {
        left_out.push("the sensor model");
    }
    if cfg.velocity != VelocitySource::Observers {
        left_out.push("--velocity fd");
    }
    let mut hint = format!("`{cmd}` computes {what}");
    if !left_out.is_empty() {
        hint.push_str(&format!(
            "; it analyses the law as designed, without {} of this run",
            left_out.join(", ")
        ));
    }
    hint.push('.');
    hint
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
