//! A planner's trajectory: 20 Panda waypoints with irregular times,
//! positions only, tracked at 1 kHz in the sampled simulator under
//! Franka's torque limits through `fjctrl::waypoints`' C⁴ reference.

use fj::lookup::sim_model;
use fjsim::waypoints::WaypointReference;
use fjsim::{Mode, SimConfig, SimModel, Summary, simulate};

/// 20 waypoints around `ready` (the Panda's scenario start, its ready
/// pose), ±0.3 rad per joint, at irregular times 0.5 to 0.9 s apart (fixed
/// numbers, as a planner would write them).
fn planner_waypoints(ready: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let gaps = [
        0.6, 0.8, 0.5, 0.9, 0.7, 0.55, 0.85, 0.6, 0.75, 0.5, 0.9, 0.65, 0.8, 0.55, 0.7, 0.6, 0.85,
        0.5, 0.75,
    ];
    let mut times = vec![0.0];
    for g in gaps {
        times.push(times.last().unwrap() + g);
    }
    let mut positions = Vec::new();
    for k in 0..times.len() {
        for (j, ready) in ready.iter().enumerate() {
            // A different, bounded wiggle per joint; the first waypoint is
            // the ready pose itself.
            let phase = (k * (j + 2)) as f64 * 0.9 + j as f64;
            let offset = if k == 0 { 0.0 } else { 0.3 * phase.sin() };
            positions.push(ready + offset);
        }
    }
    (times, positions)
}

fn panda() -> SimModel {
    sim_model("panda", false).expect("the Panda is compiled in")
}

fn panda_on_waypoints() -> SimModel {
    let panda = panda();
    let (times, positions) = planner_waypoints(&panda.scenario.q1);
    let w = WaypointReference::new(7, times, positions, None, None).expect("valid waypoints");
    panda.with_waypoints(w).expect("seven joints")
}

#[test]
fn twenty_panda_waypoints_are_tracked_at_1khz_under_frankas_limits() {
    let model = panda_on_waypoints();
    let end = *planner_waypoints(&panda().scenario.q1).0.last().unwrap();
    assert_eq!(model.scenario.duration, end + fjsim::waypoints::HOLD_AFTER);
    let mut cfg = SimConfig::new(&model);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    let limits = model
        .torque_limits
        .clone()
        .expect("the Panda file gives Franka's limits");
    let tr = simulate(&model, &mut cfg).expect("the run finishes");
    let s = Summary::of(&tr);
    // The figure: every joint's second-half max |e1_i| below 1e-4
    // rad (measured: 6.4e-5 worst, joint 3; the norm over the joints 9.4e-5).
    for (j, e) in s.max_e1_second_half_joint.iter().enumerate() {
        assert!(
            *e < 1e-4,
            "joint {}: second-half max |e1_i| = {e:e} rad",
            j + 1
        );
    }
    for (u, l) in s.max_u_joint.iter().zip(&limits) {
        assert!(*u <= l * (1.0 + 1e-12), "peak {u} N·m over the limit {l}");
    }
    eprintln!(
        "20 waypoints: second-half max |e1_i| per joint {:?} rad (norm {:.3e}), peak torque {:?}, clipped at {} of {} samples",
        s.max_e1_second_half_joint,
        s.max_e1_second_half,
        s.max_u_joint,
        tr.stats.saturated,
        tr.stats.samples
    );
}

/// The reference the run tracks has no jump in its fourth derivative (nor
/// any lower one) at any of the 20 knots.
#[test]
fn the_reference_is_continuous_to_the_fourth_derivative_at_every_knot() {
    let model = panda_on_waypoints();
    let (times, _) = planner_waypoints(&panda().scenario.q1);
    let parts = |t: f64| model.reference(t).to_array();
    for &t in &times {
        let jump = |eps: f64| -> Vec<f64> {
            let (a, b) = (parts(t + eps), parts(t - eps));
            a.iter()
                .zip(&b)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a - b).abs()))
                .collect()
        };
        let (wide, narrow) = (jump(1e-6), jump(1e-7));
        let here: Vec<f64> = parts(t).iter().flatten().map(|v| 1.0 + v.abs()).collect();
        for ((w, n), s) in wide.iter().zip(&narrow).zip(&here) {
            assert!(
                *n <= 0.2 * w + 1e-9 * s,
                "a jump at t = {t}: {w:e} over ±1e-6 s, {n:e} over ±1e-7 s"
            );
        }
    }
}
