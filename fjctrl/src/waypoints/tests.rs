use super::*;

/// Irregular times, positions only, as a planner writes them (two joints).
const TIMES: [f64; 7] = [0.0, 0.4, 1.1, 1.3, 2.2, 2.9, 3.5];
const POSITIONS: [[f64; 2]; 7] = [
    [0.0, 1.0],
    [0.3, 0.8],
    [0.1, 0.2],
    [0.4, 0.25],
    [-0.5, 0.9],
    [-0.4, 1.4],
    [0.2, 1.0],
];

fn planner() -> Waypoints<'static, 2> {
    Waypoints::new(&TIMES, &POSITIONS, None, None).expect("valid waypoints")
}

fn parts(s: &ReferenceSample<[f64; 2]>, j: usize) -> [f64; 5] {
    [
        s.q1d[j],
        s.q1d_dot[j],
        s.q1d_ddot[j],
        s.q1d_d3[j],
        s.q1d_d4[j],
    ]
}

#[test]
fn passes_through_every_waypoint_and_rests_at_the_ends() {
    let w = planner();
    for (t, q) in TIMES.iter().zip(&POSITIONS) {
        let s = w.sample(*t);
        for j in 0..2 {
            assert!(
                (s.q1d[j] - q[j]).abs() < 1e-12,
                "t = {t}: {:?} vs {q:?}",
                s.q1d
            );
        }
    }
    for t in [-1.0, 0.0, 3.5, 9.0] {
        let s = w.sample(t);
        for j in 0..2 {
            assert_eq!(&parts(&s, j)[1..], &[0.0; 4], "t = {t}");
        }
    }
    assert_eq!(w.sample(f64::NAN).q1d, POSITIONS[0]);
    assert_eq!((w.start(), w.end(), w.len()), (0.0, 3.5, 7));
}

/// The fourth derivative and every lower one are continuous at every knot
/// (the first and last join the held ends): the jump across the knot
/// between t − ε and t + ε shrinks with ε, as it does only where the part
/// is continuous (a jump of the part itself would stay).
#[test]
fn every_derivative_to_the_fourth_is_continuous_at_every_knot() {
    let w = planner();
    let jump = |t: f64, eps: f64, j: usize, d: usize| {
        (parts(&w.sample(t + eps), j)[d] - parts(&w.sample(t - eps), j)[d]).abs()
    };
    for &t in &TIMES {
        for j in 0..2 {
            for d in 0..5 {
                let (wide, narrow) = (jump(t, 1e-6, j, d), jump(t, 1e-7, j, d));
                let scale = 1.0 + parts(&w.sample(t), j)[d].abs();
                assert!(
                    narrow <= 0.2 * wide + 1e-9 * scale,
                    "joint {j}, derivative {d} at t = {t}: jumps {wide:e} over ±1e-6 s, {narrow:e} over ±1e-7 s"
                );
            }
        }
    }
    // The criterion catches a real jump: an end velocity that is not zero
    // jumps to the held end's zero at the last knot.
    let (times, positions, v) = ([0.0, 1.0], [[0.0], [1.0]], [[0.0], [1.0]]);
    let moving_end = Waypoints::new(&times, &positions, Some(&v), None).unwrap();
    let jump_v = |eps: f64| {
        (moving_end.sample(1.0 + eps).q1d_dot[0] - moving_end.sample(1.0 - eps).q1d_dot[0]).abs()
    };
    assert!(
        jump_v(1e-7) > 0.2 * jump_v(1e-6) + 1e-9,
        "{} {}",
        jump_v(1e-6),
        jump_v(1e-7)
    );
}

/// Each derivative is the derivative of the one below it (central
/// differences at points inside segments).
#[test]
fn each_part_is_the_derivative_of_the_one_below() {
    let w = planner();
    let h = 1e-5;
    for k in 0..60 {
        let t = 0.013 + 3.45 * k as f64 / 60.0;
        if TIMES.iter().any(|tk| (tk - t).abs() < 10.0 * h) {
            continue;
        }
        let (lo, mid, hi) = (w.sample(t - h), w.sample(t), w.sample(t + h));
        for j in 0..2 {
            let (l, m, u) = (parts(&lo, j), parts(&mid, j), parts(&hi, j));
            for d in 0..4 {
                let numeric = (u[d] - l[d]) / (2.0 * h);
                let tol = 1e-5 * (1.0 + m[d + 1].abs());
                assert!(
                    (numeric - m[d + 1]).abs() < tol,
                    "joint {j}, t = {t}: d/dt of derivative {d} is {numeric}, part {} says {}",
                    d + 1,
                    m[d + 1]
                );
            }
        }
    }
}

#[test]
fn a_quadratic_motion_is_reproduced_exactly_inside() {
    let q = |t: f64| 0.2 - 0.5 * t + 0.75 * t * t;
    let times = [0.0, 0.3, 0.9, 1.0, 1.8];
    let positions = times.map(|t| [q(t)]);
    // The ends take the quadratic's own velocity and acceleration.
    let v = times.map(|t| [-0.5 + 1.5 * t]);
    let a = [[1.5]; 5];
    let w = Waypoints::new(&times, &positions, Some(&v), Some(&a)).unwrap();
    for k in 0..=36 {
        let t = 1.8 * k as f64 / 36.0 - 1e-9;
        if t < 0.0 {
            continue;
        }
        let s = w.sample(t);
        assert!((s.q1d[0] - q(t)).abs() < 1e-12, "t = {t}");
        assert!((s.q1d_dot[0] - (-0.5 + 1.5 * t)).abs() < 1e-10, "t = {t}");
        assert!((s.q1d_ddot[0] - 1.5).abs() < 1e-9, "t = {t}");
        assert!(
            s.q1d_d3[0].abs() < 1e-7 && s.q1d_d4[0].abs() < 1e-5,
            "t = {t}"
        );
    }
}

#[test]
fn given_velocities_and_accelerations_are_met() {
    let times = [0.0, 1.0, 2.5];
    let positions = [[0.0], [1.0], [0.5]];
    let v = [[0.2], [-0.7], [0.0]];
    let a = [[0.0], [3.0], [-1.0]];
    let w = Waypoints::new(&times, &positions, Some(&v), Some(&a)).unwrap();
    for k in 0..2 {
        let s = w.sample(times[k]);
        assert!((s.q1d_dot[0] - v[k][0]).abs() < 1e-12);
        assert!((s.q1d_ddot[0] - a[k][0]).abs() < 1e-12);
    }
    // The last knot is approached with its own velocity and acceleration.
    let s = w.sample(2.5 - 1e-9);
    assert!((s.q1d_ddot[0] - a[2][0]).abs() < 1e-6, "{}", s.q1d_ddot[0]);
}

#[test]
fn a_rest_to_rest_pair_is_the_point_to_point_shape() {
    let w = Waypoints::new(&[0.5, 2.5], &[[0.0], [1.0]], None, None).unwrap();
    let p2p = crate::reference::Reference::new([crate::reference::JointReference::PointToPoint {
        from: 0.0,
        to: 1.0,
        start: 0.5,
        duration: 2.0,
    }]);
    for k in 0..=20 {
        let t = 0.5 + 2.0 * k as f64 / 20.0;
        let (a, b) = (w.sample(t), p2p.sample(t));
        let (a, b) = (
            [
                a.q1d[0],
                a.q1d_dot[0],
                a.q1d_ddot[0],
                a.q1d_d3[0],
                a.q1d_d4[0],
            ],
            [
                b.q1d[0],
                b.q1d_dot[0],
                b.q1d_ddot[0],
                b.q1d_d3[0],
                b.q1d_d4[0],
            ],
        );
        for d in 0..5 {
            assert!(
                (a[d] - b[d]).abs() < 1e-9 * (1.0 + b[d].abs()),
                "t = {t}, d = {d}"
            );
        }
    }
}

#[test]
fn bad_waypoints_get_their_error_and_no_panic() {
    let p3 = [[0.0], [1.0], [2.0]];
    type Case<'a> = (&'a [f64], &'a [[f64; 1]], WaypointError);
    let cases: [Case<'_>; 5] = [
        (&[0.0], &[[0.0]], WaypointError::TooFew { found: 1 }),
        (
            &[0.0, 1.0, 0.5],
            &p3,
            WaypointError::NotIncreasing { index: 2 },
        ),
        (
            &[0.0, 1.0, 1.0],
            &p3,
            WaypointError::NotIncreasing { index: 2 },
        ),
        (
            &[0.0, f64::NAN, 2.0],
            &p3,
            WaypointError::NotFinite {
                field: "times",
                index: 1,
            },
        ),
        (
            &[0.0, 1.0],
            &p3,
            WaypointError::Length {
                field: "positions",
                found: 3,
                expected: 2,
            },
        ),
    ];
    for (times, positions, want) in cases {
        let got = Waypoints::new(times, positions, None, None).map(|_| ());
        assert_eq!(got, Err(want));
    }
    let nan = [[0.0], [f64::INFINITY], [2.0]];
    assert_eq!(
        Waypoints::new(&[0.0, 1.0, 2.0], &nan, None, None).map(|_| ()),
        Err(WaypointError::NotFinite {
            field: "positions",
            index: 1
        })
    );
    let short_v = [[0.0], [0.0]];
    assert_eq!(
        Waypoints::new(&[0.0, 1.0, 2.0], &p3, Some(&short_v), None).map(|_| ()),
        Err(WaypointError::Length {
            field: "velocities",
            found: 2,
            expected: 3
        })
    );
    let bad_a = [[0.0], [f64::NAN], [0.0]];
    assert_eq!(
        Waypoints::new(&[0.0, 1.0, 2.0], &p3, None, Some(&bad_a)).map(|_| ()),
        Err(WaypointError::NotFinite {
            field: "accelerations",
            index: 1
        })
    );
    #[cfg(feature = "std")]
    {
        let e = WaypointError::NotIncreasing { index: 2 }.to_string();
        assert!(e.contains("waypoint 2") && e.contains("waypoint 1"), "{e}");
    }
}

#[test]
fn unchecked_data_gives_the_same_numbers_when_valid_and_never_panics_when_not() {
    let flat = POSITIONS.as_flattened();
    let checked = WaypointSlices::new(2, &TIMES, flat, None, None).unwrap();
    let unchecked = WaypointSlices::new_unchecked(2, &TIMES, flat, None, None);
    for i in 0..=400 {
        let t = -0.2 + i as f64 * 0.01;
        for j in 0..3 {
            assert_eq!(
                checked.sample_joint(t, j).map(f64::to_bits),
                unchecked.sample_joint(t, j).map(f64::to_bits)
            );
        }
    }
    // Data `new` refuses: empty, one waypoint, short positions, unsorted
    // times, velocities too short, a NaN time.
    let unsorted = [0.0, 2.0, 1.0, 3.0];
    let nan = [0.0, f64::NAN, 1.0];
    type Case<'a> = (&'a [f64], &'a [f64], Option<&'a [f64]>);
    let cases: [Case; 6] = [
        (&[], &[], None),
        (&[1.0], &[0.5, 0.5], None),
        (&TIMES, &flat[..3], None),
        (&unsorted, &flat[..8], None),
        (&TIMES, flat, Some(&[1.0])),
        (&nan, &flat[..6], None),
    ];
    for (times, positions, velocities) in cases {
        let w = WaypointSlices::new_unchecked(2, times, positions, velocities, None);
        for i in 0..=80 {
            let t = -0.5 + i as f64 * 0.05;
            let _ = (
                w.sample_joint(t, 0),
                w.sample_joint(t, 1),
                w.start(),
                w.end(),
            );
        }
        let _ = w.sample_joint(f64::NAN, 0);
    }
}

/// Dense samples of `0.1 sin(π t)` every 10 ms: with their velocities and
/// accelerations given, the snap between knots follows the true one
/// (jerk and snap at the knots from the given accelerations); from the
/// positions alone it swings by thousands (module docs).
#[test]
fn dense_samples_with_accelerations_keep_the_snap() {
    use core::f64::consts::PI;
    const N: usize = 101;
    let times: [f64; N] = core::array::from_fn(|k| k as f64 * 0.01);
    let f = |t: f64, d: i32| {
        let (s, c) = libm::sincos(PI * t);
        let w = PI.powi(d);
        0.1 * w
            * match d.rem_euclid(4) {
                0 => s,
                1 => c,
                2 => -s,
                _ => -c,
            }
    };
    let positions = times.map(|t| [f(t, 0)]);
    let v = times.map(|t| [f(t, 1)]);
    let a = times.map(|t| [f(t, 2)]);
    let given = Waypoints::new(&times, &positions, Some(&v), Some(&a)).unwrap();
    let alone = Waypoints::new(&times, &positions, None, None).unwrap();
    let (mut err_given, mut err_alone) = (0.0f64, 0.0f64);
    // Away from the ends, where the run starts and stops at rest.
    for k in 200..800 {
        let t = k as f64 * 1e-3 + 3.7e-4;
        let truth = f(t, 4);
        err_given = err_given.max((given.sample(t).q1d_d4[0] - truth).abs());
        err_alone = err_alone.max((alone.sample(t).q1d_d4[0] - truth).abs());
    }
    let snap = 0.1 * PI.powi(4);
    assert!(err_given < 0.1 * snap, "snap error {err_given} of {snap}");
    assert!(err_alone > 100.0 * snap, "positions alone: {err_alone}");
}
