use fjctrl::Real as _;
use num_dual::Dual2_64;

use super::*;
use crate::compiled;

/// A reference sample from per-joint `[q, q̇, q̈, q⁽³⁾, q⁽⁴⁾]`.
fn sample(joints: &[[f64; 5]]) -> Sample {
    let mut r = Sample::default().map(|_: Vec<f64>| vec![0.0; joints.len()]);
    for (j, d) in joints.iter().enumerate() {
        r.set_joint(j, fjcore::ReferenceSample::from_array(*d));
    }
    r
}

/// `a sin(ω t) + b` and its four derivatives.
fn sinusoid(a: f64, w: f64, b: f64, t: f64) -> [f64; 5] {
    let (s, c) = (w * t).sin_cos();
    [
        a * s + b,
        a * w * c,
        -a * w * w * s,
        -a * w.powi(3) * c,
        a * w.powi(4) * s,
    ]
}

/// one_link (D = 10, C = 0, g = 5 sin q, K = 100, J = B = 1) on
/// q = 0.7 sin 2t + 0.3, against τ, τ̇, τ̈ and u derived by hand.
#[test]
fn one_link_by_hand() {
    let m = compiled::model("one_link").expect("one_link is compiled in");
    let mut worst = [0.0f64; 3];
    for k in 0..200 {
        let t = 0.037 * k as f64;
        let [q, dq, ddq, d3, d4] = sinusoid(0.7, 2.0, 0.3, t);
        let tau = 10.0 * ddq + 5.0 * q.sin();
        let tau_dot = 10.0 * d3 + 5.0 * q.cos() * dq;
        let tau_ddot = 10.0 * d4 - 5.0 * q.sin() * dq * dq + 5.0 * q.cos() * ddq;
        let u = (ddq + tau_ddot / 100.0) + (dq + tau_dot / 100.0) + tau;
        let got = inverse_dynamics(&*m.plant, &sample(&[[q, dq, ddq, d3, d4]]));
        assert_eq!(got.tau[0], tau);
        assert!((got.x1[0] - (q + tau / 100.0)).abs() <= 1e-15);
        for (w, (g, e)) in worst.iter_mut().zip([
            (got.tau_dot[0], tau_dot),
            (got.tau_ddot[0], tau_ddot),
            (got.u[0], u),
        ]) {
            *w = w.max((g - e).abs() / (1.0 + e.abs()));
        }
    }
    // Relative to 1 + |value|; measured 9.6e-13, 1.5e-10 (τ̈'s rounding,
    // ε / JET_STEP²) and 5.1e-12.
    assert!(
        worst[0] < 1e-11 && worst[1] < 3e-9 && worst[2] < 1e-10,
        "{worst:?}"
    );
}

/// The Panda on a sinusoid per joint: τ, τ̇, τ̈ exact by second-order dual
/// numbers through the generated D, C, g along the true reference (t the
/// dual variable), against the jet differences of the plant's values.
#[test]
fn panda_against_num_dual() {
    use fjctrl::models::panda as m;
    const N: usize = m::N;
    let plant = compiled::model("panda")
        .expect("panda is compiled in")
        .plant;
    let amp = [0.4, 0.3, 0.5, 0.4, 0.6, 0.5, 0.7];
    let omega = [2.0, 3.0, 2.5, 3.5, 4.0, 5.0, 6.0];
    // Franka's "ready" pose.
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let offset = [
        0.0,
        -FRAC_PI_4,
        0.0,
        -3.0 * FRAC_PI_4,
        0.0,
        FRAC_PI_2,
        FRAC_PI_4,
    ];
    let (k, jm, b) = (m::STIFFNESS, m::ACTUATOR_INERTIA, m::ACTUATOR_DAMPING);
    let (mut worst, mut scale) = ([0.0f64; 4], [0.0f64; 4]);
    for step in 0..100 {
        let t = 0.0173 * step as f64;
        let td = Dual2_64::new(t, 1.0, 0.0);
        let q: [Dual2_64; N] = std::array::from_fn(|j| (td * omega[j]).sin() * amp[j] + offset[j]);
        let dq: [Dual2_64; N] =
            std::array::from_fn(|j| (td * omega[j]).cos() * (amp[j] * omega[j]));
        let ddq: [Dual2_64; N] =
            std::array::from_fn(|j| (td * omega[j]).sin() * (-amp[j] * omega[j] * omega[j]));
        let (d, c, g) = (m::inertia(&q), m::coriolis(&q, &dq), m::gravity(&q));
        let tau: [Dual2_64; N] = std::array::from_fn(|i| {
            (0..N).fold(g[i], |acc, j| acc + d[i][j] * ddq[j] + c[i][j] * dq[j])
        });
        let joints: Vec<[f64; 5]> = (0..N)
            .map(|j| sinusoid(amp[j], omega[j], offset[j], t))
            .collect();
        let got = inverse_dynamics(&*plant, &sample(&joints));
        for i in 0..N {
            let [_, dqi, ddqi, _, _] = joints[i];
            let u = jm[i] * (ddqi + tau[i].v2 / k[i]) + b[i] * (dqi + tau[i].v1 / k[i]) + tau[i].re;
            for (n, (g, e)) in [
                (got.tau[i], tau[i].re),
                (got.tau_dot[i], tau[i].v1),
                (got.tau_ddot[i], tau[i].v2),
                (got.u[i], u),
            ]
            .into_iter()
            .enumerate()
            {
                worst[n] = worst[n].max((g - e).abs());
                scale[n] = scale[n].max(e.abs());
            }
        }
    }
    let rel: Vec<f64> = worst.iter().zip(&scale).map(|(w, s)| w / s).collect();
    // Relative to each quantity's largest magnitude over the run (22 N·m,
    // 37 N·m/s, 257 N·m/s², 25 N·m); measured 3.2e-16, 4.6e-12, 4.8e-10,
    // 3.0e-13.
    assert!(
        rel[0] < 1e-14 && rel[1] < 1e-10 && rel[2] < 1e-8 && rel[3] < 1e-11,
        "{rel:?} (scales {scale:?})"
    );
}

/// At rest the inverse dynamics is gravity: u = τ = g(q), x1 = q + K⁻¹ g.
#[test]
fn at_rest_it_is_gravity() {
    let m = compiled::model("two_link").expect("two_link is compiled in");
    let q = [0.4, -1.1];
    let got = inverse_dynamics(
        &*m.plant,
        &sample(&[[q[0], 0.0, 0.0, 0.0, 0.0], [q[1], 0.0, 0.0, 0.0, 0.0]]),
    );
    let mut g = [0.0; 2];
    m.plant.gravity(&q, &mut g);
    assert_eq!(got.u, g.to_vec());
    assert_eq!(got.tau_dot, vec![0.0; 2]);
}

/// The path `c` times slower is q(t₀ + (t − t₀)/c), derivatives scaled.
#[test]
fn time_scaling_is_exact() {
    let w = WaypointReference::new(
        2,
        vec![0.5, 1.0, 1.7, 2.0],
        vec![0.0, 1.0, 0.4, -0.2, 0.9, 0.3, 0.1, 0.0],
        None,
        None,
    )
    .unwrap();
    let c = 2.5;
    let s = w.time_scaled(c).unwrap();
    assert_eq!(s.times(), &[0.5, 1.75, 3.5, 4.25]);
    let (a, b) = (w.slices().unwrap(), s.slices().unwrap());
    for k in 0..50 {
        let t = 0.5 + 0.07 * k as f64;
        for j in 0..2 {
            let (x, y) = (a.sample_joint(t, j), b.sample_joint(0.5 + c * (t - 0.5), j));
            for (d, (x, y)) in x.iter().zip(y).enumerate() {
                let want = x / c.powi(d as i32);
                assert!(
                    (y - want).abs() <= 1e-9 * (1.0 + want.abs()),
                    "t {t} j {j} d {d}: {y} vs {want}"
                );
            }
        }
    }
    assert!(w.time_scaled(0.0).is_err() && w.time_scaled(f64::NAN).is_err());
}

/// Every period from the first waypoint, and every waypoint, once.
#[test]
fn grid_has_every_period_and_knot() {
    let w = WaypointReference::new(1, vec![0.0, 0.0105, 0.02], vec![0.0, 1.0, 0.0], None, None)
        .unwrap();
    let g = grid(&w, 1000.0).unwrap();
    assert_eq!(g.len(), 22, "{g:?}");
    assert!(g.windows(2).all(|p| p[0] < p[1]));
    assert!(g.contains(&0.0105) && g.contains(&0.02) && g[0] == 0.0);
}

/// one_link moving 1 rad and back in 0.4 s under a torque limit of half
/// its peak: the factor found makes it feasible, one step less does not.
#[test]
fn slow_down_factor_is_tight() {
    let m = compiled::model("one_link").unwrap();
    let w =
        WaypointReference::new(1, vec![0.0, 0.2, 0.4], vec![0.0, 1.0, 0.0], None, None).unwrap();
    let free =
        check_trajectory(&*m.plant, &w, &Limits::default(), &CheckOptions::default()).unwrap();
    assert_eq!(free.verdict, Verdict::Feasible);
    let peak = free.joints[0].torque.value.abs();
    let limits = Limits {
        torque: Some(vec![0.5 * peak]),
        position: None,
        ..Limits::default()
    };
    let check = check_trajectory(&*m.plant, &w, &limits, &CheckOptions::default()).unwrap();
    let Verdict::SlowDown { factor } = check.verdict else {
        panic!("{check}");
    };
    // The motor's share J K⁻¹ τ̈ ≈ 0.1 q⁽⁴⁾ dominates u here and falls as
    // 1/c⁴: half the torque at c ≈ 2^¼ = 1.19 (measured 1.181).
    assert!(factor > 1.15 && factor < 1.25, "{factor}");
    let at = |c: f64| {
        check_trajectory(
            &*m.plant,
            &w.time_scaled(c).unwrap(),
            &limits,
            &CheckOptions::default(),
        )
        .unwrap()
        .verdict
    };
    assert_eq!(at(factor), Verdict::Feasible);
    assert!(matches!(at(factor - FACTOR_STEP), Verdict::SlowDown { .. }));
    let text = check.to_string();
    assert!(
        text.lines()
            .last()
            .unwrap()
            .starts_with("infeasible: slow it down by a factor c = "),
        "{text}"
    );
    assert!(text.contains("! joint 1 (q_0): torque "), "{text}");
}

/// A position limit crossed, or gravity over a limit at rest: no factor.
#[test]
fn what_no_slow_down_fixes() {
    let m = compiled::model("one_link").unwrap();
    let w =
        WaypointReference::new(1, vec![0.0, 1.0, 2.0], vec![0.0, 1.5, 0.0], None, None).unwrap();
    let position = Limits {
        torque: None,
        position: Some((vec![-1.0], vec![1.2])),
        ..Limits::default()
    };
    let check = check_trajectory(&*m.plant, &w, &position, &CheckOptions::default()).unwrap();
    let Verdict::PositionLimit {
        joint: 0,
        violation,
    } = check.verdict
    else {
        panic!("{check}");
    };
    assert_eq!(violation.limit, 1.2);
    assert!(
        (violation.value - 1.5).abs() < 1e-9 && (violation.t - 1.0).abs() < 1e-9,
        "{violation:?}"
    );
    // g = 5 sin q reaches 4.99 at q = 1.5: over a 4.5 N·m limit at any speed.
    let gravity = Limits {
        torque: Some(vec![4.5]),
        position: None,
        ..Limits::default()
    };
    let check = check_trajectory(&*m.plant, &w, &gravity, &CheckOptions::default()).unwrap();
    let Verdict::Gravity {
        joint: 0, torque, ..
    } = check.verdict
    else {
        panic!("{check}");
    };
    assert!((torque - 5.0 * 1.5f64.sin()).abs() < 1e-9, "{torque}");
    assert!(check.to_string().contains("gravity"), "{check}");
}

/// The search stops at its cap.
#[test]
fn the_search_has_a_cap() {
    let m = compiled::model("one_link").unwrap();
    let w =
        WaypointReference::new(1, vec![0.0, 0.2, 0.4], vec![0.0, 1.0, 0.0], None, None).unwrap();
    let limits = Limits {
        torque: Some(vec![4.3]),
        position: None,
        ..Limits::default()
    };
    let options = CheckOptions {
        max_factor: 3.0,
        ..CheckOptions::default()
    };
    let check = check_trajectory(&*m.plant, &w, &limits, &options).unwrap();
    assert!(
        matches!(
            check.verdict,
            Verdict::BeyondCap {
                cap: 3.0,
                joint: 0,
                ..
            }
        ),
        "{check}"
    );
}

/// Inputs that do not fit are errors, not panics.
#[test]
fn bad_inputs_are_errors() {
    let m = compiled::model("two_link").unwrap();
    let one = WaypointReference::new(1, vec![0.0, 1.0], vec![0.0, 1.0], None, None).unwrap();
    let two =
        WaypointReference::new(2, vec![0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0], None, None).unwrap();
    let o = CheckOptions::default();
    let run =
        |w: &WaypointReference, l: &Limits, o: &CheckOptions| check_trajectory(&*m.plant, w, l, o);
    assert!(matches!(
        run(&one, &Limits::default(), &o),
        Err(FeasibilityError::Joints {
            trajectory: 1,
            model: 2
        })
    ));
    let short = Limits {
        torque: Some(vec![1.0]),
        position: None,
        ..Limits::default()
    };
    assert!(matches!(
        run(&two, &short, &o),
        Err(FeasibilityError::Limit {
            found: 1,
            expected: 2,
            ..
        })
    ));
    let crossed = Limits {
        torque: None,
        position: Some((vec![0.0, 1.0], vec![1.0, 0.0])),
        ..Limits::default()
    };
    assert!(run(&two, &crossed, &o).is_err());
    for rate_hz in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = CheckOptions { rate_hz, ..o };
        assert!(matches!(
            run(&two, &Limits::default(), &o),
            Err(FeasibilityError::Options(_))
        ));
    }
    let o = CheckOptions { rate_hz: 1e12, ..o };
    let e = run(&two, &Limits::default(), &o).unwrap_err();
    assert!(matches!(e, FeasibilityError::TooManySamples { .. }), "{e}");
}

#[test]
fn a_path_too_fast_for_its_motion_limits_gets_their_ratio_as_factor() {
    // One link, no torque limit: only the motion limits decide, and the
    // limit ratio is exact under uniform slowing, so the factor is the
    // ratio rounded up to the search's resolution.
    let m = crate::compiled::model("one_link").expect("one_link is compiled in");
    let w =
        WaypointReference::new(1, vec![0.0, 0.2, 0.4], vec![0.0, 1.0, 0.0], None, None).unwrap();
    let motion = vec![fjctrl::waypoints::JointLimits {
        velocity: 2.0,
        acceleration: 40.0,
        jerk: 2000.0,
    }];
    let ratio = w.slices().unwrap().limit_ratio(&motion);
    assert!(ratio > 1.0, "{ratio}");
    let limits = Limits {
        motion: Some(motion.clone()),
        ..Limits::default()
    };
    let check = check_trajectory(&*m.plant, &w, &limits, &CheckOptions::default()).unwrap();
    assert_eq!(check.motion_ratio, Some(ratio));
    let Verdict::SlowDown { factor } = check.verdict else {
        panic!("{:?}", check.verdict)
    };
    assert!(
        factor >= ratio && factor < ratio + FACTOR_STEP + 1e-12,
        "{factor} vs {ratio}"
    );
    let slowed = w.time_scaled(factor).unwrap();
    assert!(slowed.slices().unwrap().limit_ratio(&motion) <= 1.0);
    // Within them: feasible, with the ratio reported.
    let slow = w.time_scaled(2.0 * ratio).unwrap();
    let check = check_trajectory(&*m.plant, &slow, &limits, &CheckOptions::default()).unwrap();
    assert!(check.verdict.is_feasible());
    assert!((check.motion_ratio.unwrap() - 0.5).abs() < 1e-9);
    // Bad motion limits are refused.
    let bad = Limits {
        motion: Some(vec![fjctrl::waypoints::JointLimits {
            velocity: 0.0,
            ..motion[0]
        }]),
        ..Limits::default()
    };
    assert!(check_trajectory(&*m.plant, &w, &bad, &CheckOptions::default()).is_err());
}
