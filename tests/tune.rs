//! `fj tune`: it finds 1 kHz gains where the given ones fail, the gains it
//! prints converge when simulated independently, it is reproducible for a
//! seed, it says "no" with a cause when nothing works at the rate, and it
//! refuses bad options without panicking.

use fj::lookup::sim_model;

mod support;
use fjsim::tune::{TuneError, TuneOptions, tune};
use fjsim::{Gains, Mode, SimConfig, SimModel, Summary, simulate};

/// The two-link case's gains (paper, section 4.2) on an n-joint arm.
fn paper_gains(n: usize) -> Gains {
    Gains::from_array([9.0, 15.0, 120.0, 360.0, 180.0, 120.0].map(|g| vec![g; n]))
}

/// Second-half max |e1| of the model's scenario sampled at `rate` Hz with
/// `gains` and the model's torque limits: the simulator run on its own,
/// outside `fj tune`.
fn second_half_error(model: &SimModel, gains: &Gains, rate: f64) -> f64 {
    let mut cfg = SimConfig::new(model);
    cfg.mode = Mode::Sampled { rate_hz: rate };
    cfg.gains = gains.clone();
    let tr = simulate(model, &mut cfg).expect("the tuned gains simulate");
    Summary::of(&tr).max_e1_second_half
}

fn quiet(_: fjsim::tune::Progress) {}

#[test]
fn planar3_gets_1khz_gains_from_the_kd15_set_that_fails() {
    let model = sim_model("planar3", false).unwrap();
    let start = paper_gains(3);
    // The starting point fails at 1 kHz: one sampled period grows errors.
    let before = fjsim::check::linearise_sampled(&model, &start, 1000.0, 5).unwrap();
    assert!(before.worst().radius > 1.05, "{}", before.worst().radius);
    let options = TuneOptions {
        evaluations: 60,
        fallback: false,
        ..TuneOptions::default()
    };
    let report = tune(&model, &start, &options, &quiet).unwrap();
    assert!(report.requested.works(), "{report}");
    let v = report.requested.verification.as_ref().unwrap();
    let gains = &report.requested.best.as_ref().unwrap().gains;
    // Stable with margin at 21 times, at every ±20 % corner, and every
    // corner's run tracks.
    assert!(
        v.sampled.worst().radius < (-1.0f64 / 1000.0).exp(),
        "{report}"
    );
    assert_eq!(v.corner_runs.len(), 32);
    assert!(v.failing_corner_runs().is_empty(), "{report}");
    assert!(v.sigma() > 1.0, "{report}");
    // The printed gains converge when simulated on their own.
    let e = second_half_error(&model, gains, 1000.0);
    assert!(e < 1e-4, "second-half max |e1| = {e:e} rad\n{report}");
    let text = report.to_string();
    assert!(text.contains("[gains]\nlambda1 = "), "{text}");
}

/// Gains tuned for a drive with one period of delay stay stable when the
/// plant's delay is a quarter period longer than the controller is told
/// (`DELAY_SLACK`), and `fj check`'s delay margin of them, told one
/// period, is past it. Without that constraint the Panda's gains tuned
/// for `--delay 1` had a told margin of 1.02 periods.
#[test]
fn gains_tuned_for_a_delay_keep_a_margin_past_it() {
    let model = sim_model("two_link", false).unwrap();
    let drive =
        fjsim::drive::with_settings(None, 2, &[fjsim::drive::DriveSetting::Delay(1.0)]).unwrap();
    let options = TuneOptions {
        evaluations: 30,
        mismatch: 0.0,
        fallback: false,
        drive: drive.clone(),
        ..TuneOptions::default()
    };
    let report = tune(&model, &model.gains, &options, &quiet).unwrap();
    assert!(report.requested.works(), "{report}");
    let v = report.requested.verification.as_ref().unwrap();
    let (slack, _) = v
        .delay_slack
        .expect("a delayed drive is checked past its delay");
    assert!(slack < 1.0, "{report}");
    let keys: Vec<&str> = v.constraints(0.0).iter().map(|c| c.key).collect();
    assert!(keys.contains(&"delay_slack_radius"), "{keys:?}");
    let gains = &report.requested.best.as_ref().unwrap().gains;
    let margin = fjsim::check::delay_margin(
        &model,
        gains,
        drive.as_ref(),
        fjctrl::drive::Compensation::default(),
        1000.0,
        5,
    )
    .unwrap();
    let p = margin.periods.expect("stable at its told delay");
    assert!(
        p >= 1.0 + fjsim::tune::DELAY_SLACK,
        "told margin {p} periods"
    );
}

/// The tracking stage (`--track`): from the decay search's verified gains
/// it finds gains that track the scenario better with the controller
/// reading 2^17-count encoders with 1e-5 rad of noise, they meet every
/// constraint in full and keep half the decay search's σ, and the figure it
/// reports is what the simulator gives those gains on its own.
#[test]
fn the_tracking_stage_tracks_better_under_the_encoders_it_is_told() {
    let model = sim_model("one_link", false).unwrap();
    let sensors = fjsim::Sensors {
        encoder_counts: Some(131_072.0),
        noise_std: 1e-5,
        seed: 1,
        ..fjsim::Sensors::default()
    };
    let options = TuneOptions {
        evaluations: 30,
        fallback: false,
        track: Some(fjsim::tune::track::Track {
            evaluations: 20,
            sensors,
        }),
        ..TuneOptions::default()
    };
    let report = tune(&model, &model.gains, &options, &quiet).unwrap();
    let stage = report.requested.track.as_ref().expect("the stage ran");
    assert!(stage.adopted, "{report}");
    assert!(report.requested.works(), "{report}");
    let (from, best) = (&stage.from, &report.requested.best.as_ref().unwrap().gains);
    assert_ne!(from, best);
    // Outside fj tune: the same scenario, drive and sensors.
    let sensed = |gains: &Gains| {
        let mut cfg = SimConfig::new(&model);
        cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
        cfg.gains = gains.clone();
        cfg.sensors = sensors;
        let tr = simulate(&model, &mut cfg).expect("the gains simulate");
        Summary::of(&tr).max_e1_second_half_joint[0]
    };
    let (before, after) = (sensed(from), sensed(best));
    assert_eq!(
        after,
        fjsim::tune::track::score(stage.best_run.as_ref().unwrap())
    );
    assert_eq!(before, fjsim::tune::track::score(&stage.from_run));
    assert!(after < 0.95 * before, "{after:e} vs {before:e}\n{report}");
    // ... and on noise seeds the search did not see.
    let (from_mean, best_mean) = stage.validation.expect("noisy sensors are validated");
    assert!(best_mean < from_mean, "{report}");
    let v = report.requested.verification.as_ref().unwrap();
    assert!(
        v.sigma() >= fjsim::tune::track::SIGMA_FRACTION * stage.from_sigma,
        "{report}"
    );
    assert!(report.to_string().contains("tracking stage (--track 20)"));
}

#[test]
fn one_seed_one_result() {
    let model = sim_model("one_link", false).unwrap();
    let options = TuneOptions {
        evaluations: 20,
        fallback: false,
        ..TuneOptions::default()
    };
    let a = tune(&model, &model.gains, &options, &quiet).unwrap();
    let b = tune(&model, &model.gains, &options, &quiet).unwrap();
    let gains = |r: &fjsim::tune::TuneReport| r.requested.best.as_ref().map(|b| b.gains.clone());
    assert!(gains(&a).is_some());
    assert_eq!(gains(&a), gains(&b));
    assert_eq!(a.requested.evaluations, b.requested.evaluations);
}

#[test]
fn too_slow_a_rate_gets_a_plain_no_a_cause_and_a_rate_that_works() {
    // planar3 at 30 Hz (its fastest link-side mode is 6.5 Hz): measured,
    // the closest gain set's sampled radius is 0.9929 against the 0.9672
    // the margin asks, and 90 Hz works.
    let model = sim_model("planar3", false).unwrap();
    let options = TuneOptions {
        rate_hz: 30.0,
        evaluations: 40,
        mismatch: 0.0,
        ..TuneOptions::default()
    };
    let report = tune(&model, &model.gains, &options, &quiet).unwrap();
    assert!(!report.requested.works(), "{report}");
    let text = report.to_string();
    assert!(
        text.contains("no gains found that meet every constraint at 30 Hz"),
        "{text}"
    );
    assert!(text.contains("cause:\n  closest gain set: "), "{text}");
    assert!(
        text.contains("fastest link-side mode is joint 3's"),
        "{text}"
    );
    // Each joint alone was tried at 30 Hz too, and the report says how far
    // each got (measured: joints 1 and 2 alone have gains, joint 3, the
    // 6.5 Hz link, reaches radius 0.9682 against the 0.9672 asked).
    let stage = report
        .requested
        .joints
        .as_ref()
        .expect("the joint stage ran");
    assert_eq!(stage.joints.len(), 3);
    assert!(text.contains("joint by joint at 30 Hz"), "{text}");
    assert!(text.contains("  joint 3 (link mode 6.5 Hz): "), "{text}");
    let working = report.working().expect("a faster rate works");
    assert!(working.rate_hz > 30.0);
    assert!(
        text.contains(&format!("the lowest that works is {} Hz", working.rate_hz)),
        "{text}"
    );
    let gains = &working.best.as_ref().unwrap().gains;
    let e = second_half_error(&model, gains, working.rate_hz);
    // It tracks as `fj tune` and `fj mismatch` define it (measured: 5.6e-3
    // rad at 90 Hz, converging slowly from the 0.5 rad start).
    assert!(
        e < fjsim::tune::evaluate::TRACKING_BOUND,
        "second-half max |e1| = {e:e} rad at {} Hz",
        working.rate_hz
    );
}

#[test]
fn bad_options_are_refused_not_panicked_on() {
    let model = sim_model("one_link", false).unwrap();
    let bad = [
        TuneOptions {
            rate_hz: 0.0,
            ..TuneOptions::default()
        },
        TuneOptions {
            rate_hz: f64::NAN,
            ..TuneOptions::default()
        },
        TuneOptions {
            mismatch: 1.5,
            ..TuneOptions::default()
        },
        TuneOptions {
            evaluations: 3,
            ..TuneOptions::default()
        },
        TuneOptions {
            margin: -1.0,
            ..TuneOptions::default()
        },
        TuneOptions {
            torque_limits: Some(vec![1.0, 2.0]),
            ..TuneOptions::default()
        },
        TuneOptions {
            track: Some(fjsim::tune::track::Track {
                evaluations: 3,
                sensors: fjsim::Sensors::default(),
            }),
            ..TuneOptions::default()
        },
        TuneOptions {
            track: Some(fjsim::tune::track::Track {
                evaluations: 20,
                sensors: fjsim::Sensors {
                    noise_std: f64::NAN,
                    ..fjsim::Sensors::default()
                },
            }),
            ..TuneOptions::default()
        },
        TuneOptions {
            track: Some(fjsim::tune::track::Track {
                evaluations: 20,
                sensors: fjsim::Sensors {
                    encoder_counts: Some(0.0),
                    ..fjsim::Sensors::default()
                },
            }),
            ..TuneOptions::default()
        },
    ];
    for o in bad {
        let r = tune(&model, &model.gains, &o, &quiet);
        assert!(matches!(r, Err(TuneError::Option(_))), "{o:?}");
    }
    let wrong = paper_gains(2);
    let r = tune(&model, &wrong, &TuneOptions::default(), &quiet);
    assert!(matches!(r, Err(TuneError::Option(_))));
}

/// A six-joint standard-DH arm (the test model `six_r`, interpreted from
/// its file): 1 kHz gains from the paper's, and they converge. Slow in the
/// graph evaluator (minutes), so run by `.ci/run` in release:
/// `cargo test --release --test tune -- --ignored`.
#[test]
#[ignore = "minutes in the graph evaluator; .ci/run runs it in release"]
fn a_six_joint_dh_arm_gets_1khz_gains() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fjgen/tests/models/six_r.toml");
    let model = fjsim::interpreted::from_file(std::path::Path::new(path)).unwrap();
    let start = paper_gains(6);
    let before = fjsim::check::linearise_sampled(&model, &start, 1000.0, 3).unwrap();
    assert!(before.worst().radius > 1.0, "{}", before.worst().radius);
    let options = TuneOptions {
        evaluations: 40,
        mismatch: 0.0,
        fallback: false,
        ..TuneOptions::default()
    };
    let report = tune(&model, &start, &options, &quiet).unwrap();
    assert!(report.requested.works(), "{report}");
    let gains = &report.requested.best.as_ref().unwrap().gains;
    let e = second_half_error(&model, gains, 1000.0);
    assert!(e < 1e-3, "second-half max |e1| = {e:e} rad\n{report}");
    // The same gains with one period of actuation delay, the controller
    // told it and predicting over it (`fj simulate six_r.toml --rate 1000
    // --delay 1` with these gains, measured: 2.5e-5 rad; 1.6e-5 without the
    // delay). Its spring mode at joint 6 is 987 Hz: the prediction takes
    // RK4 steps that advance it by at most 0.5 rad, 13 per period.
    let mut cfg = SimConfig::new(&model);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    cfg.gains = gains.clone();
    cfg.drive =
        fjsim::drive::with_settings(None, 6, &[fjsim::drive::DriveSetting::Delay(1.0)]).unwrap();
    let tr = simulate(&model, &mut cfg).expect("the delayed loop simulates");
    let delayed = Summary::of(&tr).max_e1_second_half;
    assert!(delayed < 1e-3, "with one period of delay: {delayed:e} rad");
}

fn six_dh() -> SimModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/large_arms/six_dh.toml");
    fjsim::interpreted::from_file(std::path::Path::new(path)).unwrap()
}

/// UR5-like torque limits, N·m.
const UR5_LIMITS: [f64; 6] = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0];

/// Is 1 kHz out of reach for a UR5-like arm's wrist, or out of the
/// search's reach? The search's: the wrist of `tests/large_arms/six_dh.toml`
/// alone (D = 1.3e-4 kg·m², K = 667 N·m/rad, a 360 Hz link mode, 2.8
/// samples per period at 1 kHz) under a 28 N·m limit: the search around the
/// pattern finds nothing, and the joint-by-joint stage's global samples do.
/// Run by `.ci/run` in release.
#[test]
#[ignore = "a minute in the graph evaluator; .ci/run runs it in release"]
fn a_ur5_like_wrist_gets_1khz_gains_joint_by_joint() {
    let arm = six_dh();
    let scales = fjsim::tune::TimeScales::of(&arm);
    let wrist = fjsim::tune::joints::joint_model(&arm, &scales, 5).unwrap();
    let options = TuneOptions {
        torque_limits: Some(vec![UR5_LIMITS[5]]),
        fallback: false,
        ..TuneOptions::default()
    };
    let report = tune(
        &wrist,
        &arm.gains.joint(5).map(|g| g.map(|v| vec![v])).unwrap(),
        &options,
        &quiet,
    )
    .unwrap();
    assert!(report.requested.works(), "{report}");
    let stage = report
        .requested
        .joints
        .as_ref()
        .expect("the pattern's search alone found nothing, so the joint stage ran");
    assert!(stage.joints[0].link_mode_hz > 350.0, "{report}");
    assert!(stage.joints[0].feasible(), "{report}");
    assert!(
        report.to_string().contains("joint by joint at 1000 Hz"),
        "{report}"
    );
    // The printed gains track when simulated on their own, under the limit.
    let gains = &report.requested.best.as_ref().unwrap().gains;
    let mut cfg = SimConfig::new(&wrist);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    cfg.gains = gains.clone();
    cfg.torque_limits = Some(vec![UR5_LIMITS[5]]);
    let tr = simulate(&wrist, &mut cfg).expect("the tuned gains simulate");
    let e = Summary::of(&tr).max_e1_second_half;
    assert!(e < 1e-4, "second-half max |e1| = {e:e} rad\n{report}");
}

/// The whole UR5-like arm under UR5-like limits at 1 kHz: the joint stage
/// gives gains the whole arm's search then improves (measured: σ = 12.6
/// 1/s, all 32 corner runs hold; the same as `fj tune
/// tests/large_arms/six_dh.toml --torque-limit 150,150,150,28,28,28`).
/// About four minutes in release (217 s), so not in `.ci/run`: run it by
/// hand.
#[test]
#[ignore = "about four minutes in release; run by hand"]
fn a_ur5_like_arm_gets_1khz_gains_joint_by_joint() {
    let model = six_dh();
    let options = TuneOptions {
        torque_limits: Some(UR5_LIMITS.to_vec()),
        fallback: false,
        ..TuneOptions::default()
    };
    let report = tune(&model, &model.gains, &options, &quiet).unwrap();
    assert!(report.requested.works(), "{report}");
    assert!(report.requested.joints.is_some(), "{report}");
    let gains = &report.requested.best.as_ref().unwrap().gains;
    let mut cfg = SimConfig::new(&model);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    cfg.gains = gains.clone();
    cfg.torque_limits = Some(UR5_LIMITS.to_vec());
    let tr = simulate(&model, &mut cfg).expect("the tuned gains simulate");
    let e = Summary::of(&tr).max_e1_second_half;
    assert!(e < 1e-4, "second-half max |e1| = {e:e} rad\n{report}");
}

/// The README's path for a real arm, on the paper's one-link arm, with the
/// true arm simulated: `fj excite` → a run at 1 kHz under 2^17-count
/// encoders, 1e-5 rad noise, one period of delay and 0.5 N·m motor
/// Coulomb (`--log measured`) → `fj identify --write` into a file with K,
/// J, B 30 % off → `fj tune --write` on it, and on the true model with
/// the true drive. Measured (release): both searches end at the same
/// gains, so those gains track the true arm exactly as well (6.15e-6 rad,
/// 1.00×); the identified model's whole controller (its K, J, B and
/// friction as identified) on the true arm tracks to 1.31e-5 rad (2.14×).
#[test]
#[ignore = "half a minute in release; .ci/run runs it"]
fn gains_tuned_on_an_identified_model_track_the_true_arm_as_the_true_models() {
    use support::fj;
    let dir = support::scratch("tune", "identified");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/one_link.toml"))
            .unwrap();
    let truth = format!("{text}\n[drive]\ndelay = 1.0\nmotor_coulomb = 0.5\n");
    std::fs::write(path("true.toml"), &truth).unwrap();
    let off = text
        .replace("stiffness = [100.0]", "stiffness = [130.0]")
        .replace("actuator_inertia = [1.0]", "actuator_inertia = [0.7]")
        .replace("actuator_damping = [1.0]", "actuator_damping = [1.3]");
    assert_ne!(off, text);
    std::fs::write(path("identified.toml"), off).unwrap();
    let ok = |args: &[&str]| {
        let (ok, out, err) = fj(args);
        assert!(ok, "fj {args:?}: {out}\n{err}");
        out
    };
    ok(&["excite", "one_link", "--out", &path("excite.csv")]);
    let (excite, run) = (path("excite.csv"), path("run"));
    let mut args = vec!["simulate", "one_link"];
    args.extend_from_slice(support::MEASURED_RUN);
    args.extend(["--trajectory", &excite, "--out", &run]);
    ok(&args);
    ok(&[
        "identify",
        &path("identified.toml"),
        "--data",
        &path("run/one_link.csv"),
        "--write",
    ]);
    for file in ["true.toml", "identified.toml"] {
        ok(&["tune", &path(file), "--rate", "1000", "--write"]);
    }
    let gains = |file: &str| {
        let t = std::fs::read_to_string(path(file)).unwrap();
        let at = t.find("[gains]").unwrap();
        t[at..at + t[at..].find("\n\n").unwrap()].to_string()
    };
    // The true model's controller with the identified model's gains.
    let (true_gains, identified_gains) = (gains("true.toml"), gains("identified.toml"));
    std::fs::write(
        path("true_with_identified_gains.toml"),
        std::fs::read_to_string(path("true.toml"))
            .unwrap()
            .replace(&true_gains, &identified_gains),
    )
    .unwrap();
    let e1 = |args: &[&str]| -> f64 {
        let mut all = vec!["simulate", "--rate", "1000", "--json"];
        all.extend_from_slice(args);
        let v: serde_json::Value = serde_json::from_str(&ok(&all)).unwrap();
        v["summary"]["max_e1_second_half"].as_f64().unwrap()
    };
    let baseline = e1(&[&path("true.toml")]);
    let gains_only = e1(&[&path("true_with_identified_gains.toml")]);
    let whole = e1(&[&path("identified.toml"), "--plant", &path("true.toml")]);
    eprintln!(
        "true {baseline:e}, identified gains {gains_only:e}, identified controller {whole:e}"
    );
    assert!(baseline < 1e-4, "{baseline}");
    assert!(gains_only <= 2.0 * baseline, "{gains_only} vs {baseline}");
    // The whole identified controller: measured 2.14× (the model's own
    // error, not the gains'); asserted as a bound on regressions.
    assert!(whole <= 3.0 * baseline, "{whole} vs {baseline}");
    // Read through the encoders the run was logged with, as on the arm:
    // measured 1.60×.
    let sensed = ["--encoder-counts", "2^17", "--noise", "1e-5"];
    let baseline_sensed = e1(&[&[path("true.toml").as_str()][..], &sensed].concat());
    let whole_sensed = e1(&[
        &[
            path("identified.toml").as_str(),
            "--plant",
            path("true.toml").as_str(),
        ][..],
        &sensed,
    ]
    .concat());
    eprintln!("under the encoders: true {baseline_sensed:e}, identified {whole_sensed:e}");
    assert!(
        whole_sensed <= 2.0 * baseline_sensed,
        "{whole_sensed} vs {baseline_sensed}"
    );
}
