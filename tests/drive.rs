//! Real drives: actuation delay and friction in the simulator, the delay
//! margin of `fj check` against simulation on both sides of it, and what
//! the controller's compensation buys (docs/control-law.md, "Real
//! drives").
//!
//! Every bound asserted is a measurement (stated next to it, this machine,
//! `fj simulate` in release; the test profile gives the same numbers) with
//! a margin, never a figure tuned to pass.

use fjctrl::drive::Compensation;
use fjsim::check::delay_margin;
use fjsim::compiled::model;
use fjsim::drive::{CompensationMode, DriveSetting, set_compensation, with_settings};
use fjsim::{Mode, SimConfig, SimModel, Summary, simulate};

fn shipped(name: &str) -> SimModel {
    model(name).unwrap_or_else(|| panic!("{name} is compiled in"))
}

/// A run at 1 kHz with `settings` on the plant's drive, the controller told
/// as `mode` says.
fn at_1khz(
    m: &SimModel,
    settings: &[DriveSetting],
    mode: CompensationMode,
    feedforward: bool,
) -> Result<Summary, fjsim::SimError> {
    let mut cfg = SimConfig::new(m);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    cfg.drive = with_settings(None, m.plant.n(), settings).unwrap();
    set_compensation(&mut cfg, m.plant.n(), mode, feedforward);
    simulate(m, &mut cfg).map(|tr| Summary::of(&tr))
}

fn delay(d: f64) -> Vec<DriveSetting> {
    vec![DriveSetting::Delay(d)]
}

/// two_link's shipped gains at 1 kHz, a controller told nothing of its
/// drive: `fj check two_link` finds a delay margin of 0.695 periods
/// (0.70 ms). Simulated, 0.1 period below it tracks (0.6 periods:
/// second-half max |e1| 2.7e-7 rad), 0.1 above it diverges (0.8 periods:
/// |u| passes 1e12 at 0.88 s).
#[test]
fn the_delay_margin_agrees_with_simulation_on_both_sides() {
    let m = shipped("two_link");
    let margin = delay_margin(&m, &m.gains, None, Compensation::default(), 1000.0, 11).unwrap();
    eprintln!("{margin:?}");
    let p = margin.periods.expect("stable without delay");
    assert!(!margin.beyond_scan);
    assert!((0.6..0.8).contains(&p), "margin {p} periods");
    assert!((margin.seconds().unwrap() - p * 1e-3).abs() < 1e-15);
    let below = at_1khz(&m, &delay(p - 0.1), CompensationMode::None, false).unwrap();
    assert!(
        below.max_e1_second_half < 1e-5,
        "{}",
        below.max_e1_second_half
    );
    let above = at_1khz(&m, &delay(p + 0.1), CompensationMode::None, false);
    assert!(
        above
            .as_ref()
            .is_err_and(|e| e.to_string().contains("diverged")),
        "{above:?}"
    );
}

/// Told its one-period delay, the controller predicts over it: two_link's
/// linearised loop is stable for plant delays 1 to 4.48 periods (measured
/// by `fj check two_link --delay 1`), and in simulation one period of delay
/// that diverges untold tracks (second-half max |e1| measured 1.8e-6 rad).
#[test]
fn a_controller_told_its_delay_holds_it() {
    let m = shipped("two_link");
    let d = with_settings(None, 2, &delay(1.0)).unwrap();
    let margin = delay_margin(
        &m,
        &m.gains,
        d.as_ref(),
        Compensation::default(),
        1000.0,
        11,
    )
    .unwrap();
    eprintln!("{margin:?}");
    let p = margin.periods.expect("stable at the delay it was told");
    assert!(p > 3.0, "compensated margin {p} periods");
    let untold = at_1khz(&m, &delay(1.0), CompensationMode::None, false);
    assert!(untold.is_err(), "{untold:?}");
    let told = at_1khz(&m, &delay(1.0), CompensationMode::Predict, false).unwrap();
    assert!(
        told.max_e1_second_half < 2e-6,
        "{}",
        told.max_e1_second_half
    );
    // Fed the torque acting but not predicting, the loop still sees the
    // delay: it diverges like the untold one.
    let observer_only = at_1khz(&m, &delay(1.0), CompensationMode::Observer, false);
    assert!(observer_only.is_err(), "{observer_only:?}");
}

fn coulomb(c: f64) -> DriveSetting {
    DriveSetting::Friction {
        name: "motor_coulomb".into(),
        values: vec![c],
    }
}

/// The Panda at 1 kHz, shipped gains, each drive effect alone (measured,
/// second-half max |e1_i| over the joints, `fj simulate panda --rate 1000
/// --delay 1` etc.):
///
/// | plant adds | untold | the controller compensating |
/// |---|---|---|
/// | one period of delay | 4.2e-1 (joint 7 at its 12 N·m limit) | 2.4e-6 (prediction) |
/// | 0.5 N·m motor Coulomb | 3.0e-4 (joint 7) | 1.9e-6 (feed-forward) |
///
/// (Without any drive effect: 1.6e-6.)
#[test]
fn panda_compensates_a_delay_and_its_friction() {
    let m = shipped("panda");
    let untold = at_1khz(&m, &delay(1.0), CompensationMode::None, false).unwrap();
    let peak = |s: &Summary| {
        s.max_e1_second_half_joint
            .iter()
            .copied()
            .fold(0.0, f64::max)
    };
    assert!(peak(&untold) > 0.1, "{}", peak(&untold));
    let told = at_1khz(&m, &delay(1.0), CompensationMode::Predict, false).unwrap();
    assert!(peak(&told) < 5e-6, "{}", peak(&told));
    let friction = [coulomb(0.5)];
    let bare = at_1khz(&m, &friction, CompensationMode::Predict, false).unwrap();
    assert!(peak(&bare) > 1e-4, "{}", peak(&bare));
    let ff = at_1khz(&m, &friction, CompensationMode::Predict, true).unwrap();
    assert!(peak(&ff) < 5e-6, "{}", peak(&ff));
}

/// `fj check` gives the delay margin of every shipped gain set and preset.
/// Measured at 1 kHz (`fj check <model> --delay 1`, 21 times; here 3, the
/// same figures to 0.01 period), untold / told one period:
///
/// | model | gains | untold | told 1 period |
/// |---|---|---|---|
/// | one_link | shipped | 7.17 | ≥ 8 |
/// | two_link | shipped | 0.70 | 4.48 |
/// | planar3 | shipped | 1.09 | 4.05 |
/// | panda | shipped | 0.80 | 1.81 |
///
/// A preset that is unstable at 1 kHz without delay (the Panda's `paper`)
/// has no margin, which the check says rather than inventing one.
#[test]
fn every_shipped_gain_set_has_a_delay_margin() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    // The shipped arms only: a model file a user adds need not work at 1 kHz.
    for name in ["one_link", "two_link", "planar3", "panda"] {
        let m = shipped(name);
        let file = fjgen::model::load(&root.join(format!("{name}.toml"))).unwrap();
        let mut sets = vec![("shipped".to_string(), m.gains.clone())];
        sets.extend(file.presets.iter().cloned());
        for (set, gains) in sets {
            let untold =
                delay_margin(&m, &gains, None, Compensation::default(), 1000.0, 3).unwrap();
            eprintln!(
                "{name} {set}: untold {:?} (beyond the scan: {})",
                untold.periods, untold.beyond_scan
            );
            if set == "shipped" {
                let p = untold.periods.expect("shipped gains work at 1 kHz");
                assert!(p > 0.5, "{name}: {p}");
                let d = with_settings(None, m.plant.n(), &delay(1.0)).unwrap();
                let told = delay_margin(&m, &gains, d.as_ref(), Compensation::default(), 1000.0, 3)
                    .unwrap();
                let told = told.periods.expect("told its delay, the loop holds it");
                assert!(told > 1.5, "{name}: told {told}");
            }
            // The margin is where the scan turned: stable at it, unstable
            // past it (or still stable at the scan's end).
            if let Some(p) = untold.periods {
                let stable_at = untold.scan.iter().filter(|(d, _)| *d <= p);
                assert!(stable_at.clone().all(|(_, r)| *r < 1.0), "{name} {set}");
                assert!(
                    untold.beyond_scan || untold.scan.iter().any(|(d, r)| *d > p && *r >= 1.0),
                    "{name} {set}"
                );
            } else {
                assert!(untold.scan[0].1 >= 1.0);
            }
        }
    }
}

/// The Panda's `[presets.real_drive]` (the tuned gains with λ1 = 90) at
/// 1 kHz under each drive effect of a real arm alone and all together,
/// the controller told its drive. Measured, second-half max |e1_i| over
/// the joints (`fj simulate panda --rate 1000 --gains real_drive …`):
///
/// | plant adds | real_drive | shipped `[gains]` |
/// |---|---|---|
/// | one period of delay | 1.41e-6 | 2.36e-6 |
/// | 0.5 N·m motor Coulomb | 1.18e-6 | 1.91e-6 |
/// | `--mismatch inertia=1.2` | 1.31e-5 (joint 3) | 2.21e-5 |
/// | 2^17-count encoders, x1's behind a 100:1 gear | 1.78e-5 (joint 7) | 2.08e-5 |
/// | all four | 5.90e-5 | 5.91e-5 |
///
/// The encoder figure sits at the link encoder's resolution (half a step
/// of 2^17 counts is 2.4e-5 rad).
#[test]
fn panda_real_drive_gains_hold_each_effect_of_a_real_arm() {
    use fjsim::{Mismatch, Sensors};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let file = fjgen::model::load(&root.join("panda.toml")).unwrap();
    let gains = file
        .presets
        .iter()
        .find(|(name, _)| name == "real_drive")
        .map(|(_, g)| g.clone())
        .expect("panda.toml has [presets.real_drive]");
    let encoders = Sensors {
        encoder_counts: Some(131_072.0),
        motor_encoder_counts: Some(131_072.0 * 100.0),
        noise_std: 0.0,
        seed: 1,
    };
    let inertia = Mismatch {
        inertia: 1.2,
        ..Mismatch::default()
    };
    let run = |settings: &[DriveSetting], sensors: Option<&Sensors>, mismatch: Mismatch| {
        let m = shipped("panda").with_mismatch(mismatch);
        let mut cfg = SimConfig::new(&m);
        cfg.gains = gains.clone();
        cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
        cfg.drive = with_settings(None, m.plant.n(), settings).unwrap();
        set_compensation(&mut cfg, m.plant.n(), CompensationMode::Predict, true);
        if let Some(s) = sensors {
            cfg.sensors = *s;
        }
        let s = Summary::of(&simulate(&m, &mut cfg).unwrap());
        eprintln!(
            "{settings:?} {sensors:?} {mismatch:?}: {:?}",
            s.max_e1_second_half_joint
        );
        s.max_e1_second_half_joint
            .iter()
            .copied()
            .fold(0.0, f64::max)
    };
    let none = Mismatch::default();
    assert!(run(&delay(1.0), None, none) < 2e-5);
    assert!(run(&[coulomb(0.5)], None, none) < 2e-5);
    assert!(run(&[], None, inertia) < 2e-5);
    assert!(run(&[], Some(&encoders), none) < 2e-5);
    let all = [DriveSetting::Delay(1.0), coulomb(0.5)];
    assert!(run(&all, Some(&encoders), inertia) < 1e-4);
}
