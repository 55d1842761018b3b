//! A model file whose scenario's reference is a planner's trajectory
//! (`[scenario] waypoints`): the shipped `two_link_waypoints`, whose CSV
//! lies beside it, compiled into fjctrl and interpreted, and inline
//! waypoints in a model file of the test's own.

use std::path::Path;

use fj::lookup::sim_model;
use fjctrl::dynamic;
use fjsim::{Mode, SimConfig, Summary, simulate};

const MODEL: &str = "two_link_waypoints";

fn models_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/models"))
}

/// The CSV beside the model file, read as `fj simulate --trajectory` reads it.
fn csv_reference() -> fjsim::waypoints::WaypointReference {
    fj::trajectory_file::read(&models_dir().join("two_link_waypoints.csv"), 2)
        .expect("the shipped CSV reads")
}

/// Times across the whole run: before the first waypoint, at and between
/// knots, and after the last.
fn times() -> Vec<f64> {
    (0..=200).map(|k| 0.05 * k as f64).collect()
}

#[test]
fn the_compiled_scenario_reference_is_the_csvs_waypoint_reference() {
    let arm = dynamic::arm(MODEL).expect("two_link_waypoints is compiled in");
    let w = arm.waypoints().expect("the model file gives waypoints");
    assert_eq!(w.times.len(), 8);
    let reference = csv_reference();
    let slices = reference.slices().expect("checked waypoints");
    let mut out = fjcore::ReferenceSample::from_array([(); 5].map(|()| vec![0.0; 2]));
    let mut moved = 0.0_f64;
    for t in times() {
        arm.reference(t, &mut out.as_mut())
            .expect("two entries each");
        for j in 0..2 {
            let want = slices.sample_joint(t, j);
            let got = [
                out.q1d[j],
                out.q1d_dot[j],
                out.q1d_ddot[j],
                out.q1d_d3[j],
                out.q1d_d4[j],
            ];
            // Bit for bit: the same numbers through the same segments.
            assert_eq!(got, want, "t = {t}, joint {j}");
            moved = moved.max(out.q1d_dot[j].abs());
        }
    }
    // Not a constant held at the first waypoint.
    assert!(moved > 0.5, "peak reference velocity {moved}");
    // Before the waypoints start, the scenario's per-joint shapes are what
    // the reference is: the first waypoint held.
    let s = arm.scenario();
    for (j, r) in s.reference.iter().enumerate() {
        assert_eq!(
            *r,
            fjcore::JointReference::Constant {
                value: slices.sample_joint(0.0, j)[0]
            }
        );
    }
}

#[test]
fn compiled_and_interpreted_models_agree_and_track_the_waypoints() {
    let compiled = sim_model(MODEL, false).expect("compiled");
    let interpreted = sim_model(MODEL, true).expect("interpreted");
    for t in times() {
        assert_eq!(compiled.reference(t), interpreted.reference(t), "t = {t}");
    }
    let mut cfg = SimConfig::new(&compiled);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    let tr = simulate(&compiled, &mut cfg).expect("the run finishes");
    let s = Summary::of(&tr);
    // The file's own duration (10 s), not the `--trajectory` default.
    assert!((tr.t.last().copied().unwrap_or(0.0) - 10.0).abs() < 1e-9);
    // Measured: 5.4e-7 and 8.3e-8 rad (`fj simulate two_link_waypoints
    // --rate 1000`); asserted with room, far below the 0.5 rad the
    // reference moves.
    for (j, e) in s.max_e1_second_half_joint.iter().enumerate() {
        assert!(*e < 1e-5, "joint {j}: second-half max |e1| {e:.3e}");
    }
}

#[test]
fn inline_waypoints_in_a_model_file_of_ones_own() {
    let text = std::fs::read_to_string(models_dir().join("two_link_waypoints.toml"))
        .expect("the shipped model file");
    let inline = text.replace(
        "waypoints = \"two_link_waypoints.csv\"",
        "waypoints = [\n  { t = 1.0, q = [0.5, 0.5] },\n  { t = \"1 + pi/2\", q = [1.0, 0.0], dq = [0.0, 0.0] },\n  { t = 4.0, q = [0.5, 0.5], dq = [0.0, 0.0] },\n]",
    );
    assert_ne!(inline, text, "the model file names its CSV");
    // dq at some waypoints only is refused; given at every one it is used.
    let err = fjgen::generate::Pipeline::from_str("mine.toml", &inline)
        .err()
        .expect("dq at two of three waypoints is refused")
        .to_string();
    assert!(
        err.contains("mine.toml:") && err.contains("waypoint 1 gives `dq` but waypoint 0 does not"),
        "{err}"
    );
    let inline = inline.replace(
        "{ t = 1.0, q = [0.5, 0.5] }",
        "{ t = 1.0, q = [0.5, 0.5], dq = [0.0, 0.0] }",
    );
    let p =
        fjgen::generate::Pipeline::from_str("mine.toml", &inline).expect("valid inline waypoints");
    let w = p.model.waypoints.as_ref().expect("inline waypoints");
    assert_eq!(w.file, None);
    assert_eq!(w.data.times, [1.0, 1.0 + std::f64::consts::FRAC_PI_2, 4.0]);
    assert_eq!(w.data.positions, [0.5, 0.5, 1.0, 0.0, 0.5, 0.5]);
    assert_eq!(w.data.velocities, Some(vec![0.0; 6]));
    let m = fjsim::interpreted::from_pipeline(&p);
    let at_knot = m.reference(1.0 + std::f64::consts::FRAC_PI_2);
    assert_eq!(at_knot.q1d, [1.0, 0.0]);
    assert_eq!(at_knot.q1d_dot, [0.0, 0.0]);
}

#[test]
fn a_waypoint_file_is_an_input_of_the_build() {
    let p = fjgen::generate::Pipeline::from_file(&models_dir().join("two_link_waypoints.toml"))
        .expect("the shipped model");
    let inputs = p.model.extra_inputs();
    assert_eq!(inputs, [models_dir().join("two_link_waypoints.csv")]);
}
