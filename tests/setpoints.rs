//! Streamed set-points: a 100 Hz stream with jitter, a gap and steps drives
//! the Panda at 1 kHz through `fjctrl::reference_filter`, under Franka's
//! torque limits and the filter held to Franka's velocity, acceleration
//! and jerk limits.

use fj::lookup::{model_path, sim_model};
use fjctrl::reference_filter::{DEFAULT_MAX_DURATION, DEFAULT_MIN_DURATION, JointLimits};
use fjsim::setpoints::SetPointReference;
use fjsim::{Mode, SimConfig, SimModel, Summary, simulate};

/// Franka's velocity, acceleration and jerk limits, from the model file,
/// with the acceleration limits times `acceleration`.
fn franka_limits(acceleration: f64) -> Vec<JointLimits> {
    let m = fjgen::model::load(&model_path("panda")).expect("the Panda's file loads");
    let l = m
        .motion_limits
        .expect("the Panda file gives Franka's motion limits");
    (0..7)
        .map(|i| JointLimits {
            velocity: l.velocity[i],
            acceleration: l.acceleration[i] * acceleration,
            jerk: l.jerk[i],
        })
        .collect()
}

/// The stream: every 10 ms with ±2 ms of jitter for 6 s, nothing between
/// 2.0 and 2.4 s (a dropped link), a slow motion of every joint around the
/// ready pose, and steps: joint 1 +0.3 rad at 1.5 s, joint 4 −0.25 rad at
/// 3.0 s, joint 6 +0.4 rad at 4.2 s.
fn stream(ready: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut times, mut targets) = (Vec::new(), Vec::new());
    for k in 0..=600 {
        let t = 0.01 * k as f64 + 0.002 * (k as f64 * 1.7).sin();
        if (2.0..2.4).contains(&t) {
            continue;
        }
        times.push(t.max(0.0));
        for (j, r) in ready.iter().enumerate() {
            let slow = 0.1 * (0.8 * t + j as f64).sin() - 0.1 * (j as f64).sin();
            let step = match j {
                0 if t >= 1.5 => 0.3,
                3 if t >= 3.0 => -0.25,
                5 if t >= 4.2 => 0.4,
                _ => 0.0,
            };
            targets.push(r + slow + step);
        }
    }
    (times, targets)
}

fn panda_on_the_stream(acceleration: f64) -> (SimModel, SetPointReference) {
    let panda = sim_model("panda", false).expect("the Panda is compiled in");
    let ready = panda.scenario.q1.clone();
    let (times, targets) = stream(&ready);
    let r = SetPointReference::new(
        &ready,
        &franka_limits(acceleration),
        DEFAULT_MIN_DURATION,
        DEFAULT_MAX_DURATION,
        &times,
        &targets,
    )
    .expect("a valid stream");
    (panda.with_set_points(r.clone()).expect("seven joints"), r)
}

/// The run at 1 kHz: its summary and how many samples were clipped.
fn run(model: &SimModel) -> (Summary, usize) {
    let mut cfg = SimConfig::new(model);
    cfg.mode = Mode::Sampled { rate_hz: 1000.0 };
    let tr = simulate(model, &mut cfg).expect("the run finishes");
    (Summary::of(&tr), tr.stats.saturated)
}

/// The figures, and what the filter's limits cost: with the
/// filter at Franka's full limits the steps move joints at their
/// acceleration limits and the shipped gains track to 1.5e-4 rad (joint 6,
/// during the step's deceleration); with half of Franka's acceleration
/// limits to below 1e-4 rad. The tracking error grows with the
/// acceleration the filter allows, not with its jerk limit.
#[test]
fn a_100hz_stream_with_steps_drives_the_panda_within_its_limits() {
    let torque = sim_model("panda", false)
        .expect("the Panda is compiled in")
        .torque_limits
        .expect("Franka's torque limits");
    for (acceleration, bound) in [(1.0, 2e-4), (0.5, 1e-4)] {
        let (model, r) = panda_on_the_stream(acceleration);
        assert!(r.within_limits(), "peak ratio {}", r.peak_ratio());
        let (s, clipped) = run(&model);
        // No torque above the limits: the law never asks for more, so the
        // clamp never acts.
        assert_eq!(clipped, 0, "clipped samples");
        for (u, l) in s.max_u_joint.iter().zip(&torque) {
            assert!(u < l, "peak {u} N·m, limit {l}");
        }
        // Tracking of the filtered reference, the whole run.
        for (j, e) in s.max_e1_joint.iter().enumerate() {
            assert!(
                *e < bound,
                "acceleration limits × {acceleration}: joint {}: max |e1_i| = {e:e} rad",
                j + 1
            );
        }
        eprintln!(
            "set-point stream, acceleration limits × {acceleration}: max |e1_i| per joint {:?} rad, peak torque {:?} N·m, filter peak ratio {:.4}, {} set-points, motion ends at {:.3} s",
            s.max_e1_joint,
            s.max_u_joint,
            r.peak_ratio(),
            r.times().len(),
            r.end()
        );
    }
}

/// The reference the run tracks keeps Franka's motion limits at every
/// control period and has no jump in any derivative at any set-point.
#[test]
fn the_filtered_reference_is_c4_and_within_frankas_limits() {
    let (model, r) = panda_on_the_stream(1.0);
    let limits = franka_limits(1.0);
    let tolerance = 1.0 + fjctrl::reference_filter::LIMIT_TOLERANCE;
    let steps = (model.scenario.duration * 1000.0) as usize;
    for k in 0..=steps {
        let s = model.reference(k as f64 * 1e-3);
        for (j, l) in limits.iter().enumerate() {
            assert!(s.q1d_dot[j].abs() <= l.velocity * tolerance);
            assert!(s.q1d_ddot[j].abs() <= l.acceleration * tolerance);
            assert!(s.q1d_d3[j].abs() <= l.jerk * tolerance);
        }
    }
    let parts = |t: f64| model.reference(t).to_array();
    for &t in r.times() {
        let jump = |eps: f64| -> Vec<f64> {
            let (a, b) = (parts(t + eps), parts(t - eps));
            a.iter()
                .zip(&b)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a - b).abs()))
                .collect()
        };
        let (wide, narrow) = (jump(1e-6), jump(1e-7));
        // What round-off allows: relative to the value and to the scale
        // of that derivative on the segments (its limit; for the snap the
        // jerk limit over the shortest segment), as a degree-9 segment is
        // evaluated with cancellation between its terms.
        let here = parts(t);
        for (i, (w, n)) in wide.iter().zip(&narrow).enumerate() {
            let (k, j) = (i / 7, i % 7);
            let l = &limits[j];
            let scale = [
                0.0,
                l.velocity,
                l.acceleration,
                l.jerk,
                l.jerk / DEFAULT_MIN_DURATION,
            ][k];
            let floor = 1e-9 * (1.0 + here[k][j].abs() + scale);
            assert!(
                *n <= 0.2 * w + floor,
                "a jump at t = {t} in derivative {k} of joint {}: {w:e} over ±1e-6 s, {n:e} over ±1e-7 s",
                j + 1
            );
        }
    }
}
