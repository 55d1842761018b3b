//! `fj simulate`: one run (summary, CSV, figures; for a run that diverges,
//! what it recorded and the `fj check` command for its gains), or one of
//! the comparisons of [`fj::experiments`].

use std::io::IsTerminal;
use std::time::Instant;

use fj::experiments::observers::{self, compare_observers};
use fj::experiments::payload::{Payload, with_payload};
use fj::experiments::velocity::compare_velocity;
use fj::experiments::{Progress, describe_mode};
use fj::lookup::{model_path, sim_model};
use fjsim::{
    Mismatch, Mode, ObserverTorque, Sensors, SimConfig, SimModel, Summary, VelocitySource,
};

use super::Error;
use super::args::SimulateArgs;
use super::json::{
    Clipped, DrivePart, PayloadPart, ReferencePart, Retimed, SensorsPart, SimulateDocument,
};
use super::values::{GainSetting, MismatchSetting};

/// A progress line on standard error when it is a terminal and the run
/// takes more than a moment.
fn progress(label: &str) -> Option<Progress> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let start = Instant::now();
    let label = label.to_string();
    Some(Box::new(move |f: f64| {
        if start.elapsed().as_secs_f64() > 0.5 {
            eprint!("\r{label}: {:3.0} %", 100.0 * f);
            if f >= 1.0 {
                eprintln!();
            }
        }
    }))
}

/// `fj simulate --plant`: the other model, whose arm must have the
/// controller's joint count.
fn plant_model(model: &SimModel, plant: &str, interpret: bool) -> Result<SimModel, Error> {
    let p = sim_model(plant, interpret)?;
    if p.plant.n() != model.plant.n() {
        return Err(Error::PlantJoints {
            plant: plant.to_string(),
            plant_joints: p.plant.n(),
            model: model.name.clone(),
            joints: model.plant.n(),
        });
    }
    Ok(p)
}

/// The run's configuration from the model's defaults and the options.
fn config(
    model: &SimModel,
    plant: Option<&SimModel>,
    args: &SimulateArgs,
) -> Result<SimConfig, Error> {
    let mut cfg = SimConfig::new(model);
    if let Some(d) = args.duration {
        cfg.duration = d;
    }
    cfg.output_step = args.output_step;
    cfg.integrator = args.integrator.with(args.rtol, args.atol, args.dt);
    if let Some(rate_hz) = args.rate {
        cfg.mode = Mode::Sampled { rate_hz };
    }
    let base = super::base_gains(
        &args.model,
        args.preset.as_deref(),
        std::mem::take(&mut cfg.gains),
    )?;
    cfg.gains = GainSetting::apply_all(&args.gains, base)?;
    if let Some(limits) = &args.torque_limit {
        cfg.torque_limits = limits.per_joint(model.plant.n())?;
    }
    cfg.observer_torque = args.observer_torque.into();
    cfg.sensors = Sensors {
        encoder_counts: args.encoder_counts,
        motor_encoder_counts: args.motor_encoder_counts,
        noise_std: args.noise,
        seed: args.seed,
    };
    cfg.velocity = args.velocity.into();
    cfg.log = args.log.into();
    args.drive.apply(model, plant, &mut cfg)?;
    let sampled = matches!(cfg.mode, Mode::Sampled { .. });
    if !sampled
        && (!cfg.sensors.is_exact()
            || cfg.velocity != VelocitySource::Observers
            || cfg.log != fjsim::Log::Plant)
    {
        return Err(Error::SensorsNeedRate);
    }
    Ok(cfg)
}

pub fn simulate(args: SimulateArgs) -> Result<(), Error> {
    let json = args.json;
    let mut doc = SimulateDocument::default();
    let mismatch = MismatchSetting::combine(&args.mismatch).map_err(Error::Mismatch)?;
    let mut model = sim_model(&args.model, args.interpret)?;
    let mut plant = match &args.plant {
        None => None,
        Some(p) => Some(plant_model(&model, p, args.interpret)?),
    };
    if let Some(mass) = args.payload {
        let payload = Payload {
            mass,
            com: args.payload_com,
        };
        match (&args.plant, plant.take()) {
            (Some(p), Some(m)) => plant = Some(with_payload(m, &model_path(p), payload)?),
            _ => model = with_payload(model, &model_path(&args.model), payload)?,
        }
        if !json {
            outln!("plant carries {payload}; the controller does not know");
        }
        doc.payload = Some(PayloadPart {
            mass,
            com: args.payload_com,
        });
    }
    if let Some(path) = &args.trajectory {
        let mut w = fj::trajectory_file::read(path, model.plant.n())?;
        let mut limit_ratio = None;
        let mut retimed_doc = None;
        if args.retime {
            let (r, figures) = retimed(&args.model, w)?;
            w = r;
            if !json {
                outln!(
                    "retimed to the model's velocity, acceleration and jerk limits: {:.3} s instead of {:.3} s \
                     (the file's timing has limit ratio {:.3}; above 1 it is faster than the limits allow)",
                    figures.span_after,
                    figures.span_before,
                    figures.limit_ratio_before,
                );
            }
            retimed_doc = Some(figures);
        } else if let Ok(Some(limits)) = motion_limits(&args.model)
            && let Some(r) = w.slices().map(|s| s.limit_ratio(&limits))
        {
            limit_ratio = Some(r);
            if r > 1.0 && !json {
                outln!(
                    "note: the trajectory is {r:.3} times too fast for the model's velocity, acceleration \
                     and jerk limits (`--retime` times it to them)"
                );
            }
        }
        let (count, start, end) = (
            w.times().len(),
            w.times()[0],
            w.times()[w.times().len() - 1],
        );
        model = model.with_waypoints(w).map_err(|message| {
            fj::trajectory_file::TrajectoryFileError::File {
                file: path.display().to_string(),
                message,
            }
        })?;
        if !json {
            outln!(
                "reference: {count} waypoints from {} ({start} s to {end} s), continuous to q1d⁽⁴⁾; \
                 the run starts at rest on the first and holds the last for {} s",
                path.display(),
                fjsim::waypoints::HOLD_AFTER
            );
        }
        doc.reference = Some(ReferencePart {
            file: path.display().to_string(),
            waypoints: count,
            start,
            end,
            hold_after: fjsim::waypoints::HOLD_AFTER,
            limit_ratio,
            retimed: retimed_doc,
        });
    }
    if let Some(p) = &plant {
        model.plant = p.plant.clone();
    }
    let model = model.with_mismatch(mismatch);
    let how = if model.interpreted {
        "interpreted from the model file through the generator's graph (slower than compiled code)"
    } else {
        "compiled into fjctrl"
    };
    if !json {
        outln!("model {} ({} joints), {how}", model.name, model.plant.n());
        if let (Some(file), Some(p)) = (&args.plant, &plant) {
            let how = if p.interpreted {
                "interpreted"
            } else {
                "compiled"
            };
            outln!(
                "plant: the arm of {file} ({how}: its D, C, g, K, J, B and [drive]) under the \
                 controller of {}",
                args.model
            );
        }
    }
    doc.model.clone_from(&model.name);
    doc.plant.clone_from(&args.plant);
    doc.joints = model.plant.n();
    doc.interpreted = model.interpreted;
    if mismatch != Mismatch::default() {
        if !json {
            outln!("plant mismatch against the controller's model: {mismatch:?}");
        }
        doc.mismatch = Some(mismatch);
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    }
    let cfg = config(&model, plant.as_ref(), &args)?;
    if args.compare_observers {
        // Fig. 4 is at one kd for every joint: the paper's, or the user's.
        let kd = match args.gains.iter().any(|g| g.name() == "kd") {
            false => None,
            true => Some(cfg.gains.uniform().ok_or(Error::CompareObserversKd)?.kd),
        };
        let comparison = compare_observers(&model, &cfg, kd, &progress);
        out!("{comparison}");
        if let Some(dir) = &args.out {
            outln!(
                "\nwrote {}",
                comparison.write_figure(dir, &model.name)?.display()
            );
        }
        outln!("\n{}", observers::NOTE);
        return Ok(());
    }
    let mode = describe_mode(cfg.mode);
    doc.mode = cfg.mode;
    doc.duration = cfg.duration;
    let se = cfg.sensors;
    if !se.is_exact() {
        if !json {
            outln!(
                "sensors: {}, noise σ = {} rad (seed {})",
                match (se.encoder_counts, se.motor_encoder_counts) {
                    (None, None) => "exact positions".to_string(),
                    (Some(c), None) => format!(
                        "{c} counts/rev encoders on q1 and x1 (step {:.3e} rad)",
                        std::f64::consts::TAU / c
                    ),
                    (c, Some(m)) => format!(
                        "{} on q1, {m} counts/rev of x1 on the motor (step {:.3e} rad)",
                        c.map_or("exact".to_string(), |c| format!("{c} counts/rev")),
                        std::f64::consts::TAU / m
                    ),
                },
                se.noise_std,
                se.seed
            );
        }
        doc.sensors = Some(SensorsPart {
            encoder_counts: se.encoder_counts,
            motor_encoder_counts: se.motor_encoder_counts,
            noise_std: se.noise_std,
            seed: se.seed,
        });
    }
    if let Some(d) = &cfg.drive {
        let ideal = fjsim::drive::ideal(model.plant.n());
        let (told, controller) = match cfg.controller_drive() {
            Some(c) if c != &ideal => {
                let told = match c == d {
                    true => "knows it".to_string(),
                    false => format!("is told {}", fjsim::drive::describe(c)),
                };
                match cfg.compensation.predict {
                    true => (format!("{told} and predicts over the delay"), "predicts"),
                    false => (format!("{told}, no prediction"), "knows"),
                }
            }
            _ => ("assumes an ideal drive".to_string(), "ideal"),
        };
        let feedforward = cfg.compensation.friction_feedforward && !d.is_frictionless();
        let ff = if feedforward {
            ", friction feed-forward"
        } else {
            ""
        };
        if !json {
            outln!(
                "drive: {}; the controller {told}{ff}",
                fjsim::drive::describe(d)
            );
        }
        doc.drive = Some(DrivePart {
            description: fjsim::drive::describe(d),
            controller,
            friction_feedforward: feedforward,
        });
    }
    doc.observer_torque = match cfg.observer_torque {
        ObserverTorque::Applied => "applied",
        ObserverTorque::Commanded => "commanded",
        ObserverTorque::AppliedKeepingV => "applied_keeping_v",
    };
    if let Some(lim) = &cfg.torque_limits {
        if !json {
            outln!(
                "torque limits {lim:?} N·m, actuator observer fed the {} torque",
                match cfg.observer_torque {
                    ObserverTorque::Applied => "applied (v left out while clipped)",
                    ObserverTorque::Commanded => "commanded",
                    ObserverTorque::AppliedKeepingV => "applied, v kept (diverges)",
                }
            );
        }
        doc.torque_limits = Some(lim.clone());
    }
    if args.compare_velocity {
        let comparison = compare_velocity(&model, &cfg, &progress)
            .map_err(|_| Error::CompareVelocityNeedsRate)?;
        out!("{comparison}");
        return Ok(());
    }
    let hint = check_hint(&args, &cfg, mismatch != Mismatch::default());
    let mut run_cfg = fj::experiments::config_like(&cfg);
    run_cfg.progress = progress("simulating");
    let result = match fjsim::simulate_to_stop(&model, &mut run_cfg) {
        // Refused before the first sample: nothing to write.
        Err(stopped) if stopped.trajectory.is_empty() => {
            return Err(Error::Stopped {
                stopped,
                hint: None,
            });
        }
        result => result,
    };
    let tr = match &result {
        Ok(tr) => tr,
        Err(s) => &s.trajectory,
    };
    let stopped = result.is_err();
    let t_end = tr.t.last().copied().unwrap_or(0.0);
    doc.output_samples = tr.len();
    doc.t_end = t_end;
    doc.stopped = stopped;
    if stopped {
        if !json {
            outln!(
                "{mode}: stopped early; {} output samples recorded over {t_end:.3} s",
                tr.len()
            );
        }
    } else {
        let summary = Summary::of(tr);
        if !json {
            outln!("{mode}, {} output samples over {t_end:.3} s", tr.len());
            out!("{}", summary.table());
        }
        doc.summary = Some(summary);
    }
    if tr.stats.saturated > 0 {
        let of = if tr.stats.samples > 0 {
            tr.stats.samples
        } else {
            tr.len()
        };
        if !json {
            outln!(
                "torque limited at {} of {of} law evaluations",
                tr.stats.saturated
            );
        }
        doc.torque_limited = Some(Clipped {
            clipped: tr.stats.saturated,
            of,
        });
    }
    if let Some(dir) = &args.out {
        let csv = dir.join(format!("{}.csv", model.name));
        let file = std::fs::File::create(&csv).map_err(Error::io("write", &csv))?;
        tr.write_csv(&mut std::io::BufWriter::new(file))
            .map_err(Error::io("write", &csv))?;
        if !json {
            outln!("wrote {}", csv.display());
        }
        doc.written.push(csv.display().to_string());
        let note = match (stopped, model.interpreted) {
            (true, true) => Some(format!(
                "interpreted model; stopped at t = {t_end:.3} s (see the message)"
            )),
            (true, false) => Some(format!("stopped at t = {t_end:.3} s (see the message)")),
            (false, true) => Some("interpreted model".to_owned()),
            (false, false) => None,
        };
        for p in fj::figures::write_run_figures(dir, &model.name, tr, note.as_deref())? {
            if !json {
                outln!("wrote {}", p.display());
            }
            doc.written.push(p.display().to_string());
        }
        if stopped && !json {
            outln!(
                "(the CSV and figures end at t = {t_end:.3} s, the last output sample before the stop)"
            );
        }
    }
    let result = match result {
        Ok(_) => Ok(()),
        Err(stopped) => Err(Error::Stopped {
            hint: stopped.divergence.is_some().then_some(hint),
            stopped,
        }),
    };
    if json {
        if let Err(e) = &result {
            doc.error = Some(e.to_string());
        }
        super::json::print(&doc)?;
    }
    result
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
    if let Some(p) = &args.preset {
        cmd.push_str(&format!(" --gains {p}"));
    }
    for g in &args.gains {
        cmd.push_str(&format!(" --gain {g}"));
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

/// The model file's `[limits] velocity`, `acceleration` and `jerk`, per
/// joint, if it gives them.
fn motion_limits(model: &str) -> Result<Option<Vec<fjctrl::waypoints::JointLimits>>, Error> {
    let m = fjgen::model::load(&model_path(model)).map_err(fjgen::generate::Error::from)?;
    Ok(fjsim::feasibility::Limits::of_model(&m).motion)
}

/// The trajectory `w` with its times picked from the model file's
/// `[limits] velocity`, `acceleration` and `jerk`, and its spans before and
/// after.
fn retimed(
    model: &str,
    w: fjsim::waypoints::WaypointReference,
) -> Result<(fjsim::waypoints::WaypointReference, Retimed), Error> {
    let Some(limits) = motion_limits(model)? else {
        return Err(Error::NoMotionLimits {
            model: model.to_owned(),
        });
    };
    let before = w.slices().map_or(f64::NAN, |s| s.limit_ratio(&limits));
    let retimed = w
        .retimed(&limits)
        .map_err(|e| Error::Retime(e.to_string()))?;
    let span = |w: &fjsim::waypoints::WaypointReference| {
        w.times().last().copied().unwrap_or(0.0) - w.times()[0]
    };
    let figures = Retimed {
        span_before: span(&w),
        span_after: span(&retimed),
        limit_ratio_before: before,
    };
    Ok((retimed, figures))
}
