//! The command line: its grammar ([`args`]), the typed option values
//! ([`values`]), its error ([`error`]) and one function per command, each
//! calling the libraries and printing what they return.

pub mod args;
pub mod drive;
pub mod error;
mod identify;
mod json;
mod shell;
mod simulate;
pub mod values;

use std::time::Instant;

use fj::lookup::{model_path, sim_model};
use fj::report::ChecksPassed;
use fjgen::generate::{Options, Pipeline};
use fjsim::Mode;
use fjsim::sweep::SweepConfig;

pub use args::Cli;
use args::{CheckArgs, Command, MismatchArgs, NewArgs, TuneArgs};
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
        Command::Completions { shell } => shell::completions(shell),
        Command::Man { out } => shell::man(out.as_deref())?,
        Command::Simulate(args) => simulate::simulate(*args)?,
        Command::Mismatch(args) => mismatch(args)?,
        Command::Tune(args) => tune(args)?,
        Command::New(args) => new(args)?,
        Command::Excite(args) => identify::excite(args)?,
        Command::Identify(args) => identify::identify(args)?,
    }
    Ok(())
}

/// The gains to start from: the model file's preset `preset` if given,
/// else `default` (the file's `[gains]`).
pub(crate) fn base_gains(
    model: &str,
    preset: Option<&str>,
    default: fjsim::Gains,
) -> Result<fjsim::Gains, Error> {
    let Some(name) = preset else {
        return Ok(default);
    };
    let m = fjgen::model::load(&model_path(model)).map_err(fjgen::generate::Error::from)?;
    let names: Vec<String> = m.presets.iter().map(|(n, _)| n.clone()).collect();
    m.presets
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, g)| g)
        .ok_or_else(|| Error::NoPreset {
            preset: name.to_owned(),
            model: model.to_owned(),
            available: names,
        })
}

fn check(args: CheckArgs) -> Result<(), Error> {
    let p = Pipeline::from_file(&model_path(&args.model))?;
    let checks = ChecksPassed::of(&p);
    if !args.json {
        out!("{checks}");
    }
    // A wrong file is refused before the gain analysis runs.
    let trajectory = match &args.trajectory {
        Some(path) => Some((path, fj::trajectory_file::read(path, p.model.n)?)),
        None => None,
    };
    let base = base_gains(
        &args.model,
        args.preset.as_deref(),
        fjsim::check::model_gains(&p),
    )?;
    let gains = GainSetting::apply_all(&args.gains, base)?;
    let options = fjsim::check::CheckOptions {
        samples: args.samples,
        seed: args.seed,
        times: args.times,
        rate_hz: args.rate.0,
        delay_margin: !args.no_delay_margin,
        ..fjsim::check::CheckOptions::default()
    };
    let n = p.model.n;
    let delays = match args.delay {
        Some(d) => vec![
            fjsim::drive::DriveSetting::Delay(d),
            fjsim::drive::DriveSetting::MeasurementDelay(0.0),
        ],
        None => Vec::new(),
    };
    let drive = fjsim::drive::with_settings(p.model.drive.as_ref(), n, &delays)?;
    let compensation = fjctrl::drive::Compensation::default();
    let report =
        fjsim::check::check_with_drive(&p, &gains, &options, drive.as_ref(), compensation)?;
    if !args.json {
        out!("{report}");
    }
    let mut friction_cost = None;
    if let (Some(d), Some(rate_hz)) = (drive.as_ref(), options.rate_hz)
        && !d.is_frictionless()
    {
        let model = sim_model(&args.model, false)?;
        let cost = fjsim::drive::friction_cost(&model, &gains, d, rate_hz, compensation)?;
        if !args.json {
            outln!("\n{cost}");
        }
        friction_cost = Some(cost);
    }
    let trajectory = match trajectory {
        Some((path, w)) => Some((
            path,
            check_trajectory(&args.model, &p, &w, options.rate_hz)?,
        )),
        None => None,
    };
    if args.json {
        json::print(&json::CheckDocument {
            model_checks: json::ModelChecks::of(&checks),
            analysis: &report,
            friction_cost: friction_cost.as_ref(),
            trajectory: trajectory.as_ref().map(|(path, t)| json::TrajectoryPart {
                file: path.display().to_string(),
                feasible: t.verdict.is_feasible(),
                check: t,
            }),
        })?;
    } else if let Some((path, t)) = &trajectory {
        out!("\ntrajectory {}: {t}", path.display());
    }
    match trajectory {
        Some((path, t)) => infeasible(&p, path, &t),
        None => Ok(()),
    }
}

/// `fj check --trajectory`: the trajectory's report.
fn check_trajectory(
    model: &str,
    p: &Pipeline,
    w: &fjsim::waypoints::WaypointReference,
    rate_hz: Option<f64>,
) -> Result<fjsim::feasibility::TrajectoryCheck, Error> {
    use fjsim::feasibility;
    let plant = fj::lookup::compiled_model(model)
        .map_or_else(|| fjsim::interpreted::plant_from_pipeline(p), |m| m.plant);
    let options = feasibility::CheckOptions {
        rate_hz: rate_hz.unwrap_or(feasibility::DEFAULT_RATE_HZ),
        ..feasibility::CheckOptions::default()
    };
    let limits = feasibility::Limits::of_model(&p.model);
    let names: Vec<String> = p
        .model
        .chain
        .as_ref()
        .and_then(|c| c.urdf.as_ref())
        .map(|u| u.joints.iter().map(|j| j.name.clone()).collect())
        .unwrap_or_default();
    Ok(feasibility::check_trajectory(&*plant, w, &limits, &options)?.with_names(&names))
}

/// The error `fj check --trajectory` exits with when the trajectory is
/// infeasible (after its report is printed).
fn infeasible(
    p: &Pipeline,
    path: &std::path::Path,
    report: &fjsim::feasibility::TrajectoryCheck,
) -> Result<(), Error> {
    use fjsim::feasibility::Verdict;
    let why = match report.verdict {
        Verdict::Feasible => return Ok(()),
        Verdict::SlowDown { factor } => {
            format!("over a torque or motion limit; {factor:.3} times slower it is within them")
        }
        Verdict::MotionBeyondCap { ratio, .. } => {
            format!("{ratio:.3} times too fast for its motion limits")
        }
        Verdict::PositionLimit { .. } => "outside a position limit, at any speed".to_string(),
        Verdict::Gravity { .. } => "over a torque limit even at rest".to_string(),
        Verdict::BeyondCap { cap, .. } => format!("over a torque limit even {cap} times slower"),
    };
    Err(Error::Infeasible {
        file: path.to_path_buf(),
        model: p.model.name.clone(),
        why,
    })
}

fn mismatch(args: MismatchArgs) -> Result<(), Error> {
    // Fail early, with the model's own error, before starting the pool.
    let model = sim_model(&args.model, args.interpret)?;
    let base = base_gains(&args.model, args.preset.as_deref(), model.gains)?;
    let gains = GainSetting::apply_all(&args.gains, base)?;
    let cfg = SweepConfig {
        random_runs: args.runs,
        spread: args.spread,
        seed: args.seed,
        mode: args
            .rate
            .map_or(Mode::Continuous, |rate_hz| Mode::Sampled { rate_hz }),
        duration: args.duration,
        tracking_bound: args.bound,
        drive: args.drive.drive(&sim_model(&args.model, args.interpret)?)?,
        compensation: args.drive.compensation(),
    };
    let start = Instant::now();
    let make = || {
        let mut m = sim_model(&args.model, args.interpret)?;
        m.gains = gains.clone();
        Ok(m)
    };
    let report = fjsim::sweep::mismatch_sweep(make, cfg)?;
    let seconds = start.elapsed().as_secs_f64();
    if args.json {
        return json::print(&json::MismatchDocument {
            report: &report,
            threads: rayon::current_num_threads(),
            seconds,
        });
    }
    out!("{}", report.table());
    outln!(
        "{} runs on {} threads in {seconds:.1} s",
        report.runs.len(),
        rayon::current_num_threads(),
    );
    Ok(())
}

fn tune(args: TuneArgs) -> Result<(), Error> {
    let model = sim_model(&args.model, args.interpret)?;
    let n = model.plant.n();
    let base = base_gains(&args.model, args.preset.as_deref(), model.gains.clone())?;
    let start = GainSetting::apply_all(&args.gains, base)?;
    let torque_limits = match &args.torque_limit {
        Some(l) => l.per_joint(n)?,
        None => model.torque_limits.clone(),
    };
    let options = fjsim::tune::TuneOptions {
        rate_hz: args.rate,
        torque_limits,
        mismatch: args.mismatch,
        seed: args.seed,
        evaluations: args.evaluations,
        budget: args.budget.map(std::time::Duration::from_secs_f64),
        margin: args.margin,
        fallback: !args.no_fallback,
        drive: args.drive.drive(&model)?,
        compensation: args.drive.compensation(),
        track: args.track.map(|evaluations| fjsim::tune::track::Track {
            evaluations,
            sensors: fjsim::Sensors {
                encoder_counts: args.encoder_counts,
                motor_encoder_counts: args.motor_encoder_counts,
                noise_std: args.noise,
                seed: args.seed,
            },
        }),
        ..fjsim::tune::TuneOptions::default()
    };
    let delay = options
        .drive
        .as_ref()
        .map_or(0.0, fjctrl::drive::loop_delay);
    let bar = indicatif::ProgressBar::new(options.evaluations as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed:>4} [{bar:30}] {pos}/{len} gain sets {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let progress = |p: fjsim::tune::Progress| {
        bar.set_length(p.budget as u64);
        bar.set_position(p.done as u64);
        if let Some(s) = p.sigma {
            bar.set_message(format!("(best σ {s:.3} 1/s)"));
        }
    };
    let report = fjsim::tune::tune(&model, &start, &options, &progress)?;
    bar.finish_and_clear();
    if !args.json {
        out!("{report}");
    }
    let mut written = None;
    if args.write {
        let path = model_path(&args.model);
        if !path.exists() {
            return Err(Error::TuneWriteNoFile(args.model));
        }
        match report.working() {
            Some(r) => {
                if let (Some(b), Some(v)) = (&r.best, &r.verification) {
                    let mut comment = format!(
                        "fj tune --rate {} --delay {delay} --mismatch {} --seed {} --evaluations {}: tuned for a loop delay of {delay} periods; sampled radius {:.6}, σ = {:.3} 1/s",
                        r.rate_hz,
                        options.mismatch,
                        options.seed,
                        options.evaluations,
                        v.sampled.worst().radius,
                        v.sigma()
                    );
                    if let (Some(t), Some(stage)) = (&options.track, &r.track) {
                        let run = stage.best_run.as_ref().filter(|_| stage.adopted);
                        comment.push_str(&format!(
                            "; --track {} reading {}: second-half max |e1_i| {:.3e} rad{}",
                            t.evaluations,
                            fjsim::tune::report::describe_sensors(&t.sensors),
                            fjsim::tune::track::score(run.unwrap_or(&stage.from_run)),
                            if run.is_some() {
                                ""
                            } else {
                                " (the decay search's gains: no better found)"
                            }
                        ));
                    }
                    fjsim::tune::write::write_gains(&path, &b.gains, &comment)?;
                    if args.json {
                        eprintln!("wrote the gains into {}", path.display());
                    } else {
                        outln!("wrote the gains into {}", path.display());
                    }
                    written = Some(path.display().to_string());
                }
            }
            None if args.json => eprintln!("--write: nothing written (no gains work)"),
            None => outln!("--write: nothing written (no gains work)"),
        }
    }
    if args.json {
        json::print(&json::TuneDocument {
            report: &report,
            written,
        })?;
    }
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
