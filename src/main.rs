//! `fj`: generate, check and inspect position-only backstepping controllers
//! for flexible-joint arms. Thin: parses arguments and calls the libraries.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use fjgen::generate::{Options, Pipeline};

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
    /// Load a model and run every check (file, symmetry, positive definiteness, Christoffel form).
    Check {
        /// A model name from `models/` or a path to a model file.
        model: String,
    },
    /// Graph sizes, operation counts per emitted function, emitted lines and times.
    Stats {
        /// A model name from `models/` or a path to a model file.
        model: String,
    },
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
            };
            let g = fjgen::generate::generate_file(&path, &options).map_err(|e| e.to_string())?;
            match output {
                Some(out) => {
                    std::fs::write(&out, &g.code)
                        .map_err(|e| format!("cannot write `{}`: {e}", out.display()))?;
                    eprintln!("wrote {} ({} lines)", out.display(), g.code.lines().count());
                }
                None => print!("{}", g.code),
            }
        }
        Command::Check { model } => {
            let path = resolve(&model);
            let p = Pipeline::from_file(&path).map_err(|e| e.to_string())?;
            println!(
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
            println!("model {} ({} joints)", p.model.name, p.model.n);
            println!(
                "graph: {law_nodes} nodes after the law, {} after the explicit partials",
                g.graph_nodes
            );
            println!(
                "control path (u, p1_dot, p2_dot): {control_cone} nodes, {}",
                p.graph.op_counts(&control)
            );
            println!("emitted: {} lines", g.code.lines().count());
            println!("{:<20} {:>6} {:>8}  operations", "function", "lets", "ops");
            for (name, lets, ops) in &g.functions {
                println!("{name:<20} {lets:>6} {:>8}  {ops}", ops.total());
            }
            println!(
                "time: load+check+law {:.1} ms, emit {:.1} ms",
                t_law.as_secs_f64() * 1e3,
                t_emit.as_secs_f64() * 1e3
            );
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
