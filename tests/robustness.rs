//! Reliability under faults the paper does not model: torque limits,
//! encoders and noise, model mismatch (the reliability issue).
//!
//! Every figure asserted here was measured with the same configuration
//! through the CLI (commands in README, "Robustness").

use fjctrl::reference::JointReference;
use fjsim::sweep::{CORNERS, SweepConfig, draw, mismatch_sweep};
use fjsim::{
    Mode, ObserverTorque, Sensors, SimConfig, SimModel, Summary, Trajectory, VelocitySource,
    compiled, simulate,
};

fn two_link() -> SimModel {
    compiled::model("two_link").expect("two_link is compiled in")
}

/// two_link at rest on its reference, then joint 1 moves 0 → 1 rad in
/// 0.5 s from t = 1 s (a rest-to-rest point-to-point, smooth to the 4th
/// derivative). Unlimited, the move needs 1 975 N·m peak on joint 1 and
/// 103 N·m on joint 2 (measured), against 47.6 N·m to hold the arm.
fn two_link_move() -> SimModel {
    let mut m = two_link();
    // x1 = q1 + K⁻¹ g(q1) at q1 = 0: g = (a4 + a5, a4) = (47.64, 2.274).
    m.scenario.q1 = vec![0.0, 0.0];
    m.scenario.dq1 = vec![0.0, 0.0];
    m.scenario.x1 = vec![47.64 / 10.0, 2.274 / 5.0];
    m.scenario.x2 = vec![0.0, 0.0];
    m.scenario.reference = vec![
        JointReference::PointToPoint {
            from: 0.0,
            to: 1.0,
            start: 1.0,
            duration: 0.5,
        },
        JointReference::Constant { value: 0.0 },
    ];
    m
}

fn run(m: &SimModel, edit: impl FnOnce(&mut SimConfig)) -> Result<Trajectory, String> {
    let mut c = SimConfig::new(m);
    edit(&mut c);
    simulate(m, &mut c).map_err(|e| e.to_string())
}

/// Largest |x̃2| (actuator velocity estimate error) over t in [a, b].
fn max_x2_tilde(tr: &Trajectory, a: f64, b: f64) -> f64 {
    tr.t.iter()
        .zip(&tr.x2_tilde)
        .filter(|(t, _)| (a..=b).contains(*t))
        .map(|(_, v)| v.iter().map(|x| x * x).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

// ------------------------------------------------------------ torque limits

/// A saturated stretch: joint 1 limited to 1 800 N·m (the move asks
/// 1 975), 1 kHz. Measured: clipped at 100 of 10 001 samples; max |e1|
/// 3.5e-3 rad during the move, 2.4e-10 rad over the second half: tracking
/// recovers. The commanded torque in the observer recovers too (3.3e-3,
/// 2.2e-10) but its x̂2 is wrong while clipped (max |x̃2| over the move
/// 42.2 rad/s against the applied-torque observer's 9.4); eq 24 as printed with the applied
/// torque (v kept) diverges 0.26 s after the move starts.
#[test]
fn tracking_recovers_after_a_saturated_stretch() {
    let m = two_link_move();
    let limited = |ot: ObserverTorque| {
        run(&m, |c| {
            c.mode = Mode::Sampled { rate_hz: 1000.0 };
            c.torque_limits = Some(vec![1800.0, 200.0]);
            c.observer_torque = ot;
        })
    };
    let free = run(&m, |c| c.mode = Mode::Sampled { rate_hz: 1000.0 }).unwrap();
    let sf = Summary::of(&free);
    assert!(
        sf.max_u > 1900.0,
        "the move must exceed the limit: {}",
        sf.max_u
    );
    assert_eq!(free.stats.saturated, 0);

    let applied = limited(ObserverTorque::Applied).unwrap();
    let sa = Summary::of(&applied);
    eprintln!("applied (fjctrl):\n{}", sa.table());
    assert!(applied.stats.saturated > 50, "{}", applied.stats.saturated);
    assert!(sa.max_u <= 1800.0f64.hypot(200.0) + 1e-9);
    assert!(
        sa.max_e1 > 1e-3,
        "the stretch costs tracking: {}",
        sa.max_e1
    );
    assert!(sa.max_e1 < 2e-2, "{}", sa.max_e1);
    assert!(
        sa.max_e1_second_half < 1e-8,
        "recovered: {}",
        sa.max_e1_second_half
    );

    let commanded = limited(ObserverTorque::Commanded).unwrap();
    let sc = Summary::of(&commanded);
    eprintln!("commanded:\n{}", sc.table());
    assert!(sc.max_e1_second_half < 1e-8);
    let (xa, xc) = (
        max_x2_tilde(&applied, 1.0, 1.5),
        max_x2_tilde(&commanded, 1.0, 1.5),
    );
    eprintln!("max |x̃2| during the move: applied {xa:.3e}, commanded {xc:.3e}");
    assert!(
        xc > 3.0 * xa,
        "the commanded torque misleads the actuator observer: {xc} vs {xa}"
    );

    let err = limited(ObserverTorque::AppliedKeepingV).unwrap_err();
    assert!(err.contains("diverged"), "{err}");
}

/// The simulator's saturated sample is exactly `fjctrl::Controller::step`
/// with torque limits (the runtime drops v on the clipped joint too).
#[test]
fn saturated_sampled_mode_is_the_runtime_controller() {
    use fjctrl::Controller;
    use fjctrl::models::two_link as arm;
    // The paper's start asks 5e5 N·m: clipped from the first sample.
    let m = two_link();
    let lim = [100.0, 50.0];
    let tr = run(&m, |c| {
        c.duration = 0.003;
        c.output_step = 1e-3;
        c.mode = Mode::Sampled { rate_hz: 1000.0 };
        c.torque_limits = Some(lim.to_vec());
    })
    .unwrap();
    assert_eq!(tr.stats.saturated, tr.stats.samples);
    let reference = arm::SCENARIO.reference;
    let mut ctrl = Controller::<arm::Model, 2>::with_default_gains();
    ctrl.torque_limits = Some(lim);
    let arr = |v: &Vec<f64>| -> [f64; 2] { v.clone().try_into().unwrap() };
    ctrl.reset(&arr(&tr.q1[0]), &arr(&tr.x1[0]), &reference.sample(0.0))
        .unwrap();
    for k in 0..3 {
        assert_eq!(ctrl.p1.to_vec(), tr.p1[k], "p1 at sample {k}");
        assert_eq!(ctrl.p2.to_vec(), tr.p2[k], "p2 at sample {k}");
        let u = ctrl
            .step(
                1e-3,
                &arr(&tr.q1[k]),
                &arr(&tr.x1[k]),
                &reference.sample(tr.t[k]),
            )
            .unwrap();
        assert_eq!(u.to_vec(), tr.u[k], "sample {k}");
        assert_eq!(u[0].abs(), lim[0]);
    }
}

// ------------------------------------------------------------ sensors

fn encoders(velocity: VelocitySource, noise_std: f64, seed: u64) -> Trajectory {
    run(&two_link(), |c| {
        c.mode = Mode::Sampled { rate_hz: 1000.0 };
        c.sensors = Sensors {
            encoder_counts: Some(131_072.0),
            motor_encoder_counts: None,
            noise_std,
            seed,
        };
        c.velocity = velocity;
    })
    .unwrap()
}

/// two_link at 1 kHz with 2^17-count encoders on q1 and x1, the paper's
/// scenario. Measured (second half of 10 s): observers max |e1| 2.2e-5,
/// rms 4.6e-6 rad; finite differences fed to the same law 1.8e-4 and
/// 1.25e-4 rad. With σ = 1e-4 rad noise as well: 1.3e-4 / 3.6e-5 against
/// 2.3e-4 / 1.3e-4.
#[test]
fn observers_beat_finite_differences_under_encoder_quantization() {
    let obs = Summary::of(&encoders(VelocitySource::Observers, 0.0, 1));
    let fd = Summary::of(&encoders(VelocitySource::FiniteDifference, 0.0, 1));
    eprintln!(
        "observers:\n{}\nfinite differences:\n{}",
        obs.table(),
        fd.table()
    );
    assert!(obs.max_e1_second_half < 5e-5, "{}", obs.max_e1_second_half);
    assert!(
        fd.max_e1_second_half < 1e-3,
        "bounded: {}",
        fd.max_e1_second_half
    );
    assert!(
        fd.rms_e1_second_half > 10.0 * obs.rms_e1_second_half,
        "rms {} vs {}",
        fd.rms_e1_second_half,
        obs.rms_e1_second_half
    );
    // Quantization is what limits the observers: exact readings at 1 kHz
    // give 2.5e-7 rad (measured).
    let exact =
        Summary::of(&run(&two_link(), |c| c.mode = Mode::Sampled { rate_hz: 1000.0 }).unwrap());
    assert!(
        exact.max_e1_second_half < 0.1 * obs.max_e1_second_half,
        "{} vs {}",
        exact.max_e1_second_half,
        obs.max_e1_second_half
    );

    let obs_n = Summary::of(&encoders(VelocitySource::Observers, 1e-4, 7));
    let fd_n = Summary::of(&encoders(VelocitySource::FiniteDifference, 1e-4, 7));
    assert!(
        obs_n.rms_e1_second_half < 1e-4,
        "{}",
        obs_n.rms_e1_second_half
    );
    assert!(fd_n.rms_e1_second_half > 2.0 * obs_n.rms_e1_second_half);
}

#[test]
fn measurement_noise_is_seeded() {
    let a = encoders(VelocitySource::Observers, 1e-4, 3);
    let b = encoders(VelocitySource::Observers, 1e-4, 3);
    let c = encoders(VelocitySource::Observers, 1e-4, 4);
    assert_eq!(a.e1, b.e1, "same seed, same run");
    assert_ne!(a.e1, c.e1, "another seed, another run");
}

#[test]
fn sensor_options_need_a_sampled_run() {
    let m = two_link();
    let e = run(&m, |c| c.sensors.encoder_counts = Some(4096.0)).unwrap_err();
    assert!(e.contains("sampled-data"), "{e}");
    let e = run(&m, |c| c.velocity = VelocitySource::FiniteDifference).unwrap_err();
    assert!(e.contains("sampled-data"), "{e}");
    let e = run(&m, |c| {
        c.mode = Mode::Sampled { rate_hz: 1000.0 };
        c.sensors.noise_std = -1.0;
    })
    .unwrap_err();
    assert!(e.contains("noise"), "{e}");
    let e = run(&m, |c| c.torque_limits = Some(vec![1.0, 0.0])).unwrap_err();
    assert!(e.contains("torque limits"), "{e}");
}

// ------------------------------------------------------------ mismatch

#[test]
fn mismatch_draws_are_deterministic_corners_first() {
    for k in 0..CORNERS {
        let m = draw(k, 0.2, 9);
        for f in [
            m.inertia,
            m.gravity,
            m.stiffness,
            m.actuator_inertia,
            m.actuator_damping,
        ] {
            assert!(f == 0.8 || f == 1.2, "corner {k}: {f}");
        }
    }
    assert_eq!(draw(40, 0.2, 9), draw(40, 0.2, 9));
    assert_ne!(draw(40, 0.2, 9), draw(41, 0.2, 9));
    assert_ne!(draw(40, 0.2, 9), draw(40, 0.2, 10));
    let m = draw(77, 0.1, 1);
    assert!((0.9..=1.1).contains(&m.stiffness));
}

/// ±20 % on D, g, K, J, B: all 32 corners and 8 random draws stay bounded.
/// Measured with 96 random draws (`fj mismatch two_link`): second-half
/// max |e1| median 3.3e-2, max 0.172 rad (D×0.8 g×1.2 K×0.8 J×0.8 B×1.2); no
/// run diverged. The law has no integral action: a wrong gravity or
/// stiffness leaves a steady error.
#[test]
fn two_link_tracking_stays_bounded_under_twenty_percent_mismatch() {
    let cfg = SweepConfig {
        random_runs: 8,
        spread: 0.2,
        ..SweepConfig::default()
    };
    let report = mismatch_sweep(|| Ok(two_link()), cfg).unwrap();
    eprintln!("{}", report.table());
    assert_eq!(report.runs.len(), CORNERS + 8);
    assert_eq!(report.failed(), 0);
    let worst = report.worst_e1_second_half();
    assert!(worst < 0.25, "{worst}");
    assert!(
        worst > 1e-3,
        "a mismatched plant cannot track exactly: {worst}"
    );
    // The exact model is the best case.
    let exact = Summary::of(&run(&two_link(), |_| {}).unwrap());
    assert!(exact.max_e1_second_half < 1e-3 * worst);
    assert!(report.table().contains("worst run #"));
}

/// The Panda with Franka's torque limits (`[limits] torque` of
/// models/panda.toml) at 1 kHz, with the two-link case's gains (the
/// Panda's before `fj tune`, pinned here for the comparison of the
/// observer's torque). Measured: the start transient asks up to
/// 305 N·m; with the limits, clipped at 391 of 10 001 samples and
/// second-half max |e1| 6.6e-4 rad (bounded, not converging: clipping
/// recurs); fed the commanded torque, clipped at 7 712 samples and
/// 2.3e-3 rad; eq 24 as printed with the applied torque diverges at
/// 0.095 s. Unlimited at 1 kHz the loop does not track (4.2 rad: these
/// gains need ≳ 1.2 kHz on the Panda); at 2 kHz with the limits 4.3e-6 rad.
/// The shipped (tuned) gains track at 1 kHz within the limits: clipped at
/// 4 samples, second-half max |e1| 4.1e-6 rad.
#[test]
fn panda_at_one_kilohertz_with_its_torque_limits() {
    let m = compiled::model("panda").expect("panda is compiled in");
    assert_eq!(
        m.torque_limits.as_deref(),
        Some(&[87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0][..])
    );
    let shipped = run(&m, |c| c.mode = Mode::Sampled { rate_hz: 1000.0 }).unwrap();
    let s = Summary::of(&shipped);
    assert!(s.max_e1_second_half < 1e-5, "{}", s.max_e1_second_half);
    assert!(shipped.stats.saturated < 20, "{}", shipped.stats.saturated);
    let paper =
        fjsim::Gains::from_array([9.0, 15.0, 120.0, 360.0, 180.0, 120.0].map(|g| vec![g; 7]));
    let at = |rate_hz: f64, ot: ObserverTorque| {
        run(&m, |c| {
            c.mode = Mode::Sampled { rate_hz };
            c.observer_torque = ot;
            c.gains = paper.clone();
        })
    };
    let applied = at(1000.0, ObserverTorque::Applied).unwrap();
    let commanded = at(1000.0, ObserverTorque::Commanded).unwrap();
    let (sa, sc) = (Summary::of(&applied), Summary::of(&commanded));
    eprintln!(
        "applied: {} clipped, {:.3e} rad; commanded: {} clipped, {:.3e} rad",
        applied.stats.saturated,
        sa.max_e1_second_half,
        commanded.stats.saturated,
        sc.max_e1_second_half
    );
    assert!(sa.max_e1_second_half < 2e-3, "{}", sa.max_e1_second_half);
    assert!(sc.max_e1_second_half > 2.0 * sa.max_e1_second_half);
    assert!(commanded.stats.saturated > 10 * applied.stats.saturated);
    let err = at(1000.0, ObserverTorque::AppliedKeepingV).unwrap_err();
    assert!(err.contains("diverged"), "{err}");
    let unlimited = run(&m, |c| {
        c.mode = Mode::Sampled { rate_hz: 1000.0 };
        c.torque_limits = None;
        c.gains = paper.clone();
    });
    if let Ok(tr) = &unlimited {
        let s = Summary::of(tr);
        assert!(s.max_e1_second_half > 0.1, "{}", s.max_e1_second_half);
    }
    let fast = Summary::of(&at(2000.0, ObserverTorque::Applied).unwrap());
    assert!(
        fast.max_e1_second_half < 1e-4,
        "{}",
        fast.max_e1_second_half
    );
}

/// A payload the controller does not know: a point mass at the Panda's
/// flange (0.107 m along the last frame's z), merged into the tip body.
/// Measured (continuous, 6 s, `fj simulate panda --payload 3 --payload-com
/// 0,0,0.107 --duration 6`, the shipped gains): second-half max |e1|
/// 2.0e-3 rad with 1 kg, 6.0e-3 rad with Franka's rated 3 kg — bounded,
/// proportional to the mass (no integral action); the arm without payload
/// tracks to 4e-13. (With the two-link case's gains, the Panda's before
/// `fj tune`: 1.6e-2 and 4.9e-2 rad.)
#[test]
fn panda_with_an_unknown_payload_stays_bounded() {
    use fjgen::generate::Pipeline;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/panda.toml");
    let p = Pipeline::from_file(&path).unwrap();
    let mut errs = vec![];
    for kg in [1.0, 3.0] {
        let heavy =
            Pipeline::from_model(p.model.with_payload(kg, [0.0, 0.0, 0.107]).unwrap()).unwrap();
        let mut m = compiled::model("panda").unwrap();
        m.plant = fjsim::interpreted::plant_from_pipeline(&heavy);
        let s = Summary::of(&run(&m, |c| c.duration = 6.0).unwrap());
        eprintln!("{kg} kg: {:.3e} rad", s.max_e1_second_half);
        errs.push(s.max_e1_second_half);
    }
    assert!(errs[0] > 1e-3 && errs[0] < 4e-3, "{errs:?}");
    assert!(errs[1] > 2.0 * errs[0] && errs[1] < 2e-2, "{errs:?}");
    let e = two_link_model_payload_error();
    assert!(e.contains("kinematic chain"), "{e}");
}

fn two_link_model_payload_error() -> String {
    use fjgen::generate::Pipeline;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/two_link.toml");
    let p = Pipeline::from_file(&path).unwrap();
    p.model.with_payload(1.0, [0.0; 3]).unwrap_err().to_string()
}
