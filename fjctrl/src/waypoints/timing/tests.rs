use super::*;

/// Franka's published per-joint limits for the Panda: velocity (rad/s),
/// acceleration (rad/s²) and jerk (rad/s³).
fn panda_limits() -> [JointLimits; 7] {
    let v = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
    let a = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];
    let j = [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0];
    core::array::from_fn(|i| JointLimits {
        velocity: v[i],
        acceleration: a[i],
        jerk: j[i],
    })
}

/// 20 waypoints of a 7-joint path from a seeded generator (within ±1.5 rad
/// of the Panda's ready pose, a sharp turn and a hold among them).
fn panda_path() -> [f64; 20 * 7] {
    let mut state: u64 = 0x5eed_1234_abcd_0001;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let mut p = [0.0; 140];
    for k in 0..20 {
        for j in 0..7 {
            p[k * 7 + j] = ready[j] + 0.6 * next();
        }
    }
    // Waypoint 9 repeats waypoint 8: the arm holds still in between.
    for j in 0..7 {
        p[9 * 7 + j] = p[8 * 7 + j];
    }
    p
}

/// The trajectory's largest limit ratio on a grid `fine` times [`GRID`].
fn fine_ratio(w: &WaypointSlices<'_>, limits: &[JointLimits], fine: usize) -> f64 {
    let mut r: f64 = 0.0;
    let points = GRID * fine;
    for k in 0..w.len() - 1 {
        let (t0, t1) = (w.times[k], w.times[k + 1]);
        for i in 0..points {
            let t = t0 + (t1 - t0) * i as f64 / points as f64;
            for (j, l) in limits.iter().enumerate() {
                let d = w.sample_joint(t, j);
                r = r
                    .max(d[1].abs() / l.velocity)
                    .max((d[2].abs() / l.acceleration).sqrt())
                    .max((d[3].abs() / l.jerk).cbrt());
            }
        }
    }
    r
}

#[test]
fn one_joint_rest_to_rest_takes_the_profiles_own_time() {
    // Two waypoints: the segment is the degree-9 rest-to-rest profile, so
    // the shortest duration is the largest of the three peak formulas.
    let limits = [JointLimits {
        velocity: 1.0,
        acceleration: 4.0,
        jerk: 40.0,
    }];
    for distance in [0.01, 0.3, 2.0, 10.0] {
        let positions = [0.5, 0.5 + distance];
        let mut times = [0.0; 2];
        time_scale(1, 0.25, &positions, &limits, &mut times).expect("valid");
        let expected = (2.4609375 * distance / 1.0)
            .max((9.371976 * distance / 4.0).sqrt())
            .max((78.75 * distance / 40.0).cbrt());
        let h = times[1] - times[0];
        assert_eq!(times[0], 0.25);
        assert!(
            (h / expected - 1.0).abs() < 1e-3,
            "distance {distance}: {h} s, expected {expected} s"
        );
    }
}

#[test]
fn a_panda_path_meets_frankas_limits_with_every_segment_at_one() {
    let limits = panda_limits();
    let positions = panda_path();
    let mut times = [0.0; 20];
    time_scale(7, 0.0, &positions, &limits, &mut times).expect("valid");
    let w = WaypointSlices::new(7, &times, &positions, None, None).expect("increasing times");
    // At the checked points no limit is passed; between them, by at most
    // what the 16 times finer grid sees.
    assert!(w.limit_ratio(&limits) <= 1.0 + 1e-12);
    let fine = fine_ratio(&w, &limits, 16);
    assert!(fine <= 1.001, "ratio {fine} on the fine grid");
    // Near time-optimal for this family: every moving segment touches a
    // limit (the hold segment's neighbours move it too).
    for k in 0..19 {
        let r = ratio_on(&w, &limits, k);
        assert!(r > 0.97, "segment {k}: ratio {r}, times {times:?}");
    }
}

#[test]
fn stretching_times_divides_the_ratio() {
    let limits = panda_limits();
    let positions = panda_path();
    let mut times = [0.0; 20];
    time_scale(7, 1.0, &positions, &limits, &mut times).expect("valid");
    let fast: [f64; 20] = core::array::from_fn(|k| 1.0 + (times[k] - 1.0) / 2.0);
    let w = WaypointSlices::new(7, &fast, &positions, None, None).expect("valid");
    let r = w.limit_ratio(&limits);
    let at_one = WaypointSlices::new(7, &times, &positions, None, None)
        .expect("valid")
        .limit_ratio(&limits);
    assert!((r / at_one - 2.0).abs() < 1e-9, "{r} vs {at_one}");
}

#[test]
fn bad_limits_and_paths_are_refused() {
    let good = JointLimits {
        velocity: 1.0,
        acceleration: 1.0,
        jerk: 1.0,
    };
    let mut times = [0.0; 3];
    let positions = [0.0, 1.0, 2.0];
    for (bad, field) in [
        (
            JointLimits {
                velocity: 0.0,
                ..good
            },
            "velocity",
        ),
        (
            JointLimits {
                acceleration: f64::NAN,
                ..good
            },
            "acceleration",
        ),
        (JointLimits { jerk: -1.0, ..good }, "jerk"),
    ] {
        assert_eq!(
            time_scale(1, 0.0, &positions, &[bad], &mut times),
            Err(WaypointError::BadLimit { joint: 0, field })
        );
    }
    assert_eq!(
        time_scale(1, 0.0, &positions, &[good, good], &mut times),
        Err(WaypointError::Length {
            field: "limits",
            found: 2,
            expected: 1
        })
    );
    assert_eq!(
        time_scale(1, 0.0, &positions, &[good], &mut times[..1]),
        Err(WaypointError::TooFew { found: 1 })
    );
    assert_eq!(
        time_scale(1, 0.0, &[0.0, f64::NAN, 1.0], &[good], &mut times),
        Err(WaypointError::NotFinite {
            field: "positions",
            index: 1
        })
    );
    assert_eq!(
        time_scale(1, f64::INFINITY, &positions, &[good], &mut times),
        Err(WaypointError::NotFinite {
            field: "times",
            index: 0
        })
    );
    assert_eq!(
        time_scale(1, 0.0, &positions[..2], &[good], &mut times),
        Err(WaypointError::Length {
            field: "positions",
            found: 2,
            expected: 3
        })
    );
}
