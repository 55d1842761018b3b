//! Identification of a simulated run: the simulator's plant with a known
//! drive, logged as a robot logs it ([`crate::Log::Measured`]).

use super::*;
use crate::drive::{DriveSetting, with_settings};
use crate::excite::{ExciteOptions, excite};
use crate::feasibility::Limits;
use crate::{Log, Mode, Sensors, SimConfig, compiled};

/// `name` (compiled) excited for `duration` s about its scenario's start
/// and run at 1 kHz with 2^17-count encoders, 1e-5 rad noise, a
/// one-period delay and 0.5 N·m of motor Coulomb friction; the log.
pub(crate) fn simulated_run(
    name: &str,
    duration: f64,
    amplitude: f64,
) -> (crate::SimModel, RunData) {
    let model = compiled::model(name).unwrap();
    let m = fjgen::model::load(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../models/{name}.toml")),
    )
    .unwrap();
    let limits = Limits::of_model(&m);
    let options = ExciteOptions {
        duration,
        amplitude: vec![amplitude],
        ..ExciteOptions::default()
    };
    let centre = model.scenario.q1.clone();
    let ex = excite(&*model.plant, &limits, &centre, &options).unwrap();
    let n = model.plant.n();
    let sim = model.clone().with_waypoints(ex.waypoints).unwrap();
    let mut cfg = SimConfig::new(&sim);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    cfg.output_step = 1e-3;
    cfg.integrator = crate::Integrator::Rk4 { dt: 1e-4 };
    cfg.sensors = Sensors {
        encoder_counts: Some(131072.0),
        motor_encoder_counts: None,
        noise_std: 1e-5,
        seed: 1,
    };
    cfg.drive = with_settings(
        None,
        n,
        &[
            DriveSetting::Delay(1.0),
            DriveSetting::Friction {
                name: "motor_coulomb".into(),
                values: vec![0.5],
            },
        ],
    )
    .unwrap();
    cfg.log = Log::Measured;
    let tr = crate::simulate(&sim, &mut cfg).unwrap();
    (model, RunData::from_trajectory(&tr))
}

/// two_link (the paper's soft joints, K = 10 and 5 N·m/rad): the link
/// equation's K and the delay. Its motor equation's J and Coulomb term
/// are not recovered on this arm (measured: J 22 % high on joint 1, Fc
/// 9 N·m instead of 0.5): the closed loop's torque chatter there swings
/// the motor velocity across 0 within a period, which neither the
/// filtered nor the raw velocity's Coulomb column follows (docs/identify.md).
#[test]
fn two_link_link_equation_k_and_delay_are_recovered_from_a_noisy_delayed_run() {
    let (model, data) = simulated_run("two_link", 20.0, 0.3);
    let id = identify(&*model.plant, &data, &IdentifyOptions::default()).unwrap();
    let p = &*model.plant;
    for (i, j) in id.joints.iter().enumerate() {
        let k = p.stiffness()[i];
        assert!(
            (j.stiffness_link.value - k).abs() < 0.01 * k,
            "K{i} = {:?}",
            j.stiffness_link
        );
    }
    assert_eq!(id.delay, 1.0);
}
