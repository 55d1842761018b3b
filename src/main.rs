//! `fj`: generate, check and inspect position-only backstepping controllers
//! for flexible-joint arms. Thin: parses arguments and calls the libraries.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use std::io::IsTerminal;

use clap::{Parser, Subcommand};
use fj::plot::LineStyle;
use fj::sim::{Integrator, Mismatch, Mode, ObserverKind, SimConfig, SimModel, Summary, Trajectory};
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
        #[arg(long, default_value_t = fj::certify::CheckOptions::default().samples)]
        samples: usize,
        /// Seed of the sampler.
        #[arg(long, default_value_t = fj::certify::CheckOptions::default().seed)]
        seed: u64,
        /// Times along the reference at which the closed loop is linearised.
        #[arg(long, default_value_t = fj::certify::CheckOptions::default().times)]
        times: usize,
    },
    /// Graph sizes, operation counts per emitted function, emitted lines and times.
    Stats {
        /// A model name from `models/` or a path to a model file.
        model: String,
    },
    /// Simulate a model's scenario under its controller; print a summary, write CSV and plots.
    Simulate(SimulateArgs),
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
            let mut g = fj::certify::model_gains(&p);
            for spec in &gains {
                parse_gain(&mut g, spec)?;
            }
            let options = fj::certify::CheckOptions {
                samples,
                seed,
                times,
                ..fj::certify::CheckOptions::default()
            };
            let report = fj::certify::check(&p, &g, &options)?;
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
            let shared = p.emitted_control_outputs();
            outln!("control path (u, p1_dot, p2_dot): {control_cone} nodes");
            outln!(
                "  as built:                    {}",
                p.graph.op_counts(&control)
            );
            outln!(
                "  as emitted (shared sums, common pairs): {}",
                p.graph.op_counts(&shared)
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
        Command::Simulate(args) => simulate(args)?,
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
    let slot = match name.trim() {
        "lambda1" => &mut g.lambda1,
        "kd" => &mut g.kd,
        "l1" => &mut g.l1,
        "k1" => &mut g.k1,
        "k2" => &mut g.k2,
        "l2" => &mut g.l2,
        other => {
            return Err(format!(
                "--gain: unknown gain `{other}` (gains: lambda1, kd, l1, k1, k2, l2)"
            ));
        }
    };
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
    Ok(cfg)
}

/// Runs with a progress line on a terminal when the run takes more than a moment.
fn run_sim(model: &SimModel, mut cfg: SimConfig, what: &str) -> Result<Trajectory, String> {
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
    fj::sim::simulate(model, &mut cfg).map_err(|e| format!("{what}: {e}"))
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
        mismatch.set(name.trim(), f)?;
    }
    let model = sim_model(&args.model, args.interpret)?.with_mismatch(mismatch);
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
                Err(e) => outln!("  {e}"),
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
    let tr = run_sim(&model, cfg, "simulating")?;
    outln!(
        "{mode}, {} samples over {:.3} s",
        tr.len(),
        tr.t.last().copied().unwrap_or(0.0)
    );
    out!("{}", Summary::of(&tr).table());
    if let Some(dir) = &args.out {
        let csv = dir.join(format!("{}.csv", model.name));
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(&csv)
                .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?,
        );
        tr.write_csv(&mut f)
            .map_err(|e| format!("cannot write `{}`: {e}", csv.display()))?;
        outln!("wrote {}", csv.display());
        let note = model.interpreted.then_some("interpreted model");
        for p in fj::figures::write_run_figures(dir, &model.name, &tr, note)? {
            outln!("wrote {}", p.display());
        }
    }
    Ok(())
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
