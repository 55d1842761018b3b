//! The command line: its grammar ([`args`]), the typed option values
//! ([`values`]), its error ([`error`]) and one function per command, each
//! calling the libraries and printing what they return.

pub mod args;
pub mod error;
mod simulate;
pub mod values;

use std::time::Instant;

use fj::lookup::{model_path, sim_model};
use fj::report::ChecksPassed;
use fj::sim::Mode;
use fj::sim::sweep::SweepConfig;
use fjgen::generate::{Options, Pipeline};

pub use args::Cli;
use args::{CheckArgs, Command, MismatchArgs, NewArgs};
pub use error::Error;
use values::GainSetting;

/// Runs one command.
pub fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Generate {
            model,
            output,
            no_partials,
        } => {
            let options = Options {
                explicit_partials: !no_partials,
                ..Options::default()
            };
            let g = fjgen::generate::generate_file(&model_path(&model), &options)?;
            match output {
                Some(out) => {
                    std::fs::write(&out, &g.code).map_err(Error::io("write", &out))?;
                    eprintln!("wrote {} ({} lines)", out.display(), g.code.lines().count());
                }
                None => out!("{}", g.code),
            }
        }
        Command::Check(args) => check(args)?,
        Command::Stats { model } => out!("{}", fj::report::stats(&model_path(&model))?),
        Command::Simulate(args) => simulate::simulate(*args)?,
        Command::Mismatch(args) => mismatch(args)?,
        Command::New(args) => new(args)?,
    }
    Ok(())
}

fn check(args: CheckArgs) -> Result<(), Error> {
    let p = Pipeline::from_file(&model_path(&args.model))?;
    out!("{}", ChecksPassed::of(&p));
    let gains = GainSetting::apply_all(&args.gains, fj::check::model_gains(&p))?;
    let options = fj::check::CheckOptions {
        samples: args.samples,
        seed: args.seed,
        times: args.times,
        rate_hz: args.rate.0,
        ..fj::check::CheckOptions::default()
    };
    let report = fj::check::check(&p, &gains, &options)?;
    out!("{report}");
    Ok(())
}

fn mismatch(args: MismatchArgs) -> Result<(), Error> {
    // Fail early, with the model's own error, before starting the pool.
    sim_model(&args.model, args.interpret)?;
    let cfg = SweepConfig {
        random_runs: args.runs,
        spread: args.spread,
        seed: args.seed,
        mode: args
            .rate
            .map_or(Mode::Continuous, |rate_hz| Mode::Sampled { rate_hz }),
        duration: args.duration,
        tracking_bound: args.bound,
    };
    let start = Instant::now();
    let make = || sim_model(&args.model, args.interpret).map_err(Into::into);
    let report = fj::sim::sweep::mismatch_sweep(make, cfg)?;
    out!("{}", report.table());
    outln!(
        "{} runs on {} threads in {:.1} s",
        report.runs.len(),
        rayon::current_num_threads(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn new(args: NewArgs) -> Result<(), Error> {
    let source = match (args.urdf, args.dh) {
        (Some(file), _) => fj::scaffold::Source::Urdf {
            file,
            base: args.base,
            tip: args.tip,
        },
        (None, Some(convention)) => fj::scaffold::Source::Dh {
            convention: convention.into(),
            joints: args.joints.unwrap_or(0),
        },
        (None, None) => return Err(Error::NewNeedsSource),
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
    Ok(())
}
