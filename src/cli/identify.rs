//! `fj excite` (a trajectory rich enough to identify the drive, within the
//! model's limits) and `fj identify` (the drive's K, J, B, friction and
//! delay from a logged run of it): the CLI over [`fjsim::excite`] and
//! [`fjsim::identify`].

use std::path::PathBuf;

use fj::lookup::{model_path, sim_model};
use fjsim::identify::{Estimate, Identification, IdentifyOptions};
use serde_json::{Value, json};

use super::Error;

#[derive(clap::Args)]
pub struct ExciteArgs {
    /// A model name from `models/` or a path to a model file.
    pub model: String,
    /// Length of the excitation, s (ramps in and out of 1 s included).
    #[arg(long, default_value_t = 20.0, value_parser = super::values::seconds)]
    pub duration: f64,
    /// The fraction (0, 1] of each joint's position range about the centre pose and of its
    /// velocity, acceleration and jerk limits the excitation may reach: one value, or one per
    /// joint (`0.5,0.5,0.3`).
    #[arg(
        long,
        value_name = "FRACTION",
        default_value = "0.5",
        value_delimiter = ','
    )]
    pub amplitude: Vec<f64>,
    /// The Fourier series' base period, s (its lowest frequency is 1 / period).
    #[arg(long, default_value_t = 10.0, value_parser = super::values::seconds)]
    pub period: f64,
    /// Harmonics per joint (joint i of n gets i+1, i+1+n, …).
    #[arg(long, default_value_t = 5)]
    pub harmonics: usize,
    /// The pose to excite about, one position per joint, rad (default: the scenario's q1).
    #[arg(long, value_name = "Q,…", value_delimiter = ',')]
    pub centre: Option<Vec<f64>>,
    /// Write the CSV of waypoints here (default: standard output).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// The encoders the run will be logged with, counts per revolution of q1 and x1
    /// (`2^17`): warns of a joint whose spring deflection is below 0.3 of a step, whose K
    /// `fj identify` will likely resolve only from the link equation (with the model's D, g).
    #[arg(long, value_name = "COUNTS", value_parser = super::values::encoder_counts)]
    pub encoder_counts: Option<f64>,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    pub interpret: bool,
}

#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// A model name from `models/` or a path to a model file (its D, C, g are used; its K, J,
    /// B and friction are what is estimated).
    pub model: String,
    /// The logged run: a CSV with `t` and per joint i (0-based) `q1_i` (link position),
    /// `x1_i` (motor position, link side) and `u_i` (the torque sent), one row per control
    /// period; `fj simulate --rate R --output-step 1/R --log measured` writes one.
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Write K, J, B into the model file's `[dynamics]` and the friction and delay into its
    /// `[drive]` (comments kept).
    #[arg(long)]
    pub write: bool,
    /// Print the estimates as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// The largest actuation delay tried, control periods.
    #[arg(long, default_value_t = 5.0, value_parser = super::drive::periods)]
    pub max_delay: f64,
    /// The delay grid's step, control periods: whole periods by default (a digital drive's
    /// delay is whole bus cycles); a fraction, e.g. 0.05, fits a fractional delay too.
    #[arg(long, default_value_t = 1.0, value_parser = super::values::seconds)]
    pub delay_step: f64,
    /// The zero-phase Gaussian smoother's standard deviation, s.
    #[arg(long, value_name = "SECONDS", default_value_t = fjsim::identify::DEFAULT_SIGMA, value_parser = super::values::seconds)]
    pub sigma: f64,
    /// Interpret the model from its file even if it is compiled in.
    #[arg(long)]
    pub interpret: bool,
}

/// `fj excite`.
pub fn excite(args: ExciteArgs) -> Result<(), Error> {
    let model = sim_model(&args.model, args.interpret)?;
    let m = fjgen::model::load(&model_path(&args.model)).map_err(fjgen::generate::Error::from)?;
    let limits = fjsim::feasibility::Limits::of_model(&m);
    let centre = args.centre.unwrap_or_else(|| model.scenario.q1.clone());
    let options = fjsim::excite::ExciteOptions {
        duration: args.duration,
        amplitude: args.amplitude,
        period: args.period,
        harmonics: args.harmonics,
        ..fjsim::excite::ExciteOptions::default()
    };
    let ex = fjsim::excite::excite(&*model.plant, &limits, &centre, &options)
        .map_err(|e| Error::Identify(e.to_string()))?;
    let csv = ex.csv();
    let say = |s: String| {
        if args.out.is_some() {
            outln!("{s}");
        } else {
            eprintln!("{s}");
        }
    };
    say(format!(
        "excitation of {} for {} s about {:?}: a Fourier series per joint, base {} Hz, \
         harmonics {:?}, Schroeder phases, C⁴ ramps of 1 s",
        model.name, args.duration, ex.centre, ex.base_hz, ex.harmonics
    ));
    for (i, j) in ex.check.joints.iter().enumerate() {
        say(format!(
            "  joint {}: {:.3} to {:.3} rad, |q̇| ≤ {:.3} rad/s, |q̈| ≤ {:.3} rad/s², |u| ≤ {:.2} N·m{}, \
             spring x1 − q1 varies by {:.2e} rad RMS",
            i + 1,
            j.position_range.0.value,
            j.position_range.1.value,
            j.velocity.value.abs(),
            j.acceleration.value.abs(),
            j.torque.value.abs(),
            j.torque_limit
                .map_or(String::new(), |l| format!(" (limit {l})")),
            ex.deflection_rms[i]
        ));
    }
    if let Some(counts) = args.encoder_counts {
        for i in 0..ex.deflection_rms.len() {
            if let Some(note) = ex.deflection_note(i, counts) {
                say(format!("  note: {note}"));
            }
        }
    }
    if ex.cuts > 0 {
        say(format!(
            "  scaled down {} times by 20 % to keep the torque (inverse dynamics of eqs 1–2) within its limits",
            ex.cuts
        ));
    }
    say("  within the model's limits (`fj check --trajectory` agrees); run it under a controller that tracks it and log t, q1_i, x1_i, u_i at the control rate for `fj identify`".into());
    match &args.out {
        Some(path) => {
            std::fs::write(path, csv).map_err(Error::io("write", path))?;
            outln!("wrote {}", path.display());
        }
        None => out!("{csv}"),
    }
    Ok(())
}

/// `fj identify`.
pub fn identify(args: IdentifyArgs) -> Result<(), Error> {
    let model = sim_model(&args.model, args.interpret)?;
    let n = model.plant.n();
    let file = args.data.display().to_string();
    let text = std::fs::read_to_string(&args.data).map_err(Error::io("read", &args.data))?;
    let data =
        fjsim::identify::parse_csv(&file, &text, n).map_err(|e| Error::Identify(e.to_string()))?;
    let options = IdentifyOptions {
        sigma: Some(args.sigma),
        max_delay: args.max_delay,
        delay_step: args.delay_step,
        friction_velocity: model
            .drive
            .as_ref()
            .map_or(fjcore::DEFAULT_FRICTION_VELOCITY, |d| d.friction_velocity),
        torque_limits: model.torque_limits.clone(),
    };
    let id = fjsim::identify::identify(&*model.plant, &data, &options)
        .map_err(|e| Error::Identify(format!("{file}: {e}")))?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&to_json(&id)).unwrap_or_default()
        );
    } else {
        out!("{id}");
    }
    if args.write {
        let path = model_path(&args.model);
        let comment = format!(
            "fj identify: K, J, B in [dynamics] and this table from {} ({} samples at {} Hz)",
            args.data.display(),
            id.samples,
            id.rate_hz.round()
        );
        fjsim::identify::write::write_identified(&path, &id, &comment)
            .map_err(|e| Error::Identify(e.to_string()))?;
        let say = format!(
            "wrote K, J, B into [dynamics] and the delay and friction into [drive] of {}; `fj tune {} --write` designs gains for them",
            path.display(),
            args.model
        );
        if args.json {
            eprintln!("{say}");
        } else {
            outln!("\n{say}");
        }
    }
    Ok(())
}

fn estimates(
    id: &Identification,
    f: impl Fn(&fjsim::identify::JointIdentification) -> Estimate,
) -> Value {
    let e: Vec<Estimate> = id.joints.iter().map(f).collect();
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    json!({
        "value": e.iter().map(|e| num(e.value)).collect::<Vec<_>>(),
        "std_error": e.iter().map(|e| num(e.std_error)).collect::<Vec<_>>(),
    })
}

/// The JSON of `fj identify --json`: per joint arrays of `value` and
/// `std_error` (null where the data does not determine it).
fn to_json(id: &Identification) -> Value {
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let mut stiffness = estimates(id, |j| j.stiffness);
    stiffness["link_equation"] = estimates(id, |j| j.stiffness_link);
    stiffness["written"] = json!({
        "value": id.joints.iter().map(|j| j.written_stiffness().map(|(k, _)| num(k.value))).collect::<Vec<_>>(),
        "from": id.joints.iter().map(|j| j.written_stiffness().map(|(_, link)| if link { "link_equation" } else { "motor_equation" })).collect::<Vec<_>>(),
    });
    json!({
        "rate_hz": id.rate_hz,
        "samples": id.samples,
        "stiffness": stiffness,
        "actuator_inertia": estimates(id, |j| j.actuator_inertia),
        "actuator_damping": estimates(id, |j| j.actuator_damping),
        "friction": {
            "coulomb": estimates(id, |j| j.motor_coulomb),
            "viscous": estimates(id, |j| j.actuator_damping),
            "link_coulomb": estimates(id, |j| j.link_coulomb),
            "link_viscous": estimates(id, |j| j.link_viscous),
        },
        "delay": {
            "unit": "control periods",
            "value": id.joints.iter().map(|j| num(j.delay)).collect::<Vec<_>>(),
            "std_error": id.joints.iter().map(|j| num(j.delay_std_error)).collect::<Vec<_>>(),
            "common": num(id.delay),
            "common_std_error": num(id.delay_std_error),
        },
        "residual": {
            "motor_rms": id.joints.iter().map(|j| num(j.motor_residual.0)).collect::<Vec<_>>(),
            "motor_rms_torque": id.joints.iter().map(|j| num(j.motor_residual.1)).collect::<Vec<_>>(),
            "link_rms": id.joints.iter().map(|j| num(j.link_residual.0)).collect::<Vec<_>>(),
            "link_rms_torque": id.joints.iter().map(|j| num(j.link_residual.1)).collect::<Vec<_>>(),
        },
        "notes": id.joints.iter().map(|j| j.notes.clone()).collect::<Vec<_>>(),
    })
}
