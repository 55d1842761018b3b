use super::*;
use crate::waypoints::segment;

/// Three joints with unlike limits, so that different joints and limits
/// set T.
const LIMITS: [JointLimits; 3] = [
    JointLimits {
        velocity: 2.0,
        acceleration: 10.0,
        jerk: 100.0,
    },
    JointLimits {
        velocity: 1.5,
        acceleration: 8.0,
        jerk: 60.0,
    },
    JointLimits {
        velocity: 3.0,
        acceleration: 20.0,
        jerk: 300.0,
    },
];

fn filter(start: [f64; 3]) -> ReferenceFilter<3> {
    ReferenceFilter::new(start, FilterLimits::new(LIMITS)).expect("valid limits")
}

fn parts(s: &ReferenceSample<[f64; 3]>, j: usize) -> [f64; 5] {
    [
        s.q1d[j],
        s.q1d_dot[j],
        s.q1d_ddot[j],
        s.q1d_d3[j],
        s.q1d_d4[j],
    ]
}

/// The largest of |q̇1d|/velocity, |q̈1d|/acceleration, |q1d⁽³⁾|/jerk of
/// one joint's five values.
fn ratio(p: &[f64; 5], l: &JointLimits) -> f64 {
    (p[1].abs() / l.velocity)
        .max(p[2].abs() / l.acceleration)
        .max(p[3].abs() / l.jerk)
}

/// The largest [`ratio`] over the joints at `t`.
fn ratio_at(f: &ReferenceFilter<3>, t: f64) -> f64 {
    let s = f.sample(t);
    (0..3).fold(0.0, |w: f64, j| w.max(ratio(&parts(&s, j), &LIMITS[j])))
}

/// The largest [`ratio_at`] on `[from, to]` at `points + 1` even points.
fn worst_on(f: &ReferenceFilter<3>, from: f64, to: f64, points: usize) -> f64 {
    (0..=points).fold(0.0, |w: f64, i| {
        w.max(ratio_at(f, from + (to - from) * i as f64 / points as f64))
    })
}

/// Points per piece 64 times finer than the check's.
const FINE: usize = 64 * CHECK_INTERVALS;

/// The largest [`ratio_at`] over the whole plan, segment and move, each on
/// a grid 64 times finer than the check's.
fn worst_of_plan(f: &ReferenceFilter<3>) -> f64 {
    let timing = f.timing();
    let (start, end) = (timing.segment_start(), timing.segment_end());
    let mut worst = worst_on(f, start, end, FINE);
    if timing.move_duration() > 0.0 {
        worst = worst.max(worst_on(f, end, timing.arrival(), FINE));
    }
    worst
}

/// A small seeded generator (64-bit LCG, top 53 bits).
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// A random stream of set-points: 1–30 ms apart, one in 20 after a gap of
/// up to 0.5 s; a share `steps` of them step every joint's target by up to
/// 1 rad, the others move it by up to 20 mrad.
fn stream(seed: u64, count: usize, steps: f64) -> impl Iterator<Item = (f64, [f64; 3])> {
    let mut rng = Lcg(seed);
    let mut t = 0.0;
    let mut target = [0.0; 3];
    (0..count).map(move |_| {
        t += if rng.unit() < 0.05 {
            rng.range(0.03, 0.5)
        } else {
            rng.range(0.001, 0.03)
        };
        let size = if rng.unit() < steps { 1.0 } else { 0.02 };
        for q in &mut target {
            *q += rng.range(-size, size);
        }
        (t, target)
    })
}

/// The smallest T, on a geometric grid of ratio 1.002 from `from`, whose
/// segments from `starts` to `targets` at rest keep the limits at 2000
/// points each.
fn brute_force_duration(starts: &[[f64; 5]; 3], targets: [f64; 3], from: f64) -> f64 {
    let mut duration = from;
    loop {
        let fits = (0..3).all(|j| {
            let c = segment(&starts[j], &[targets[j], 0.0, 0.0, 0.0, 0.0], duration);
            (0..=2000).all(|i| {
                let d = to_time(evaluate(&c, i as f64 / 2000.0), duration);
                ratio(&d, &LIMITS[j]) <= 1.0
            })
        });
        if fits {
            return duration;
        }
        duration *= 1.002;
    }
}

#[test]
fn a_step_from_rest_arrives_at_rest_along_a_line_in_about_the_shortest_time() {
    let (start, target) = ([0.2, -0.1, 0.0], [0.8, -0.5, 1.0]);
    let mut f = filter(start);
    f.set_point(1.0, target).unwrap();
    assert!(f.within_limits());
    let duration = f.timing().segment_duration();
    assert_eq!(f.timing().move_duration(), 0.0);

    // Arrived: the target exactly, at rest, and just before very nearly.
    let s = f.sample(f.arrival());
    assert_eq!(s.q1d, target);
    for (j, q) in target.iter().enumerate() {
        assert_eq!(&parts(&s, j)[1..], &[0.0; 4]);
        let near = parts(&f.sample(f.arrival() - 1e-6), j);
        assert!((near[0] - q).abs() < 1e-12, "{near:?}");
    }
    // Synchronised: every joint the same fraction of its way at all times.
    for i in 1..100 {
        let s = f.sample(1.0 + duration * i as f64 / 100.0);
        let fraction = |j: usize| (s.q1d[j] - start[j]) / (target[j] - start[j]);
        assert!((fraction(0) - fraction(1)).abs() < 1e-12);
        assert!((fraction(0) - fraction(2)).abs() < 1e-12);
    }

    // The shortest duration: from rest, the closed form of each limit
    // (joint 2's velocity binds: 2.4609375 · 1 / 3 = 0.8203 s) and a
    // brute-force scan of T checked at 2000 points, from half the filter's
    // T (from rest the limits hold for every longer T).
    let closed_form = (0..3).fold(0.0_f64, |t, j| {
        let (d, l) = ((target[j] - start[j]).abs(), LIMITS[j]);
        t.max(2.460_937_5 * d / l.velocity)
            .max((9.371_976_218_494_103 * d / l.acceleration).sqrt())
            .max((78.75 * d / l.jerk).cbrt())
    });
    assert!((closed_form - 2.460_937_5 / 3.0).abs() < 1e-12);
    let starts = start.map(|q| [q, 0.0, 0.0, 0.0, 0.0]);
    let scanned = brute_force_duration(&starts, target, 0.5 * duration);
    for shortest in [closed_form, scanned] {
        assert!(
            duration >= 0.998 * shortest && duration <= 1.02 * shortest,
            "T = {duration} s, shortest {shortest} s"
        );
    }
    // The limits hold on a grid 64 times finer than the check's, and one
    // of them is reached to within 2 %.
    let worst = worst_of_plan(&f);
    assert!(worst <= 1.0 + LIMIT_TOLERANCE && worst > 0.98, "{worst}");
}

#[test]
fn a_step_from_a_moving_state_takes_about_the_shortest_duration_that_fits() {
    let mut f = filter([0.0; 3]);
    f.set_point(0.0, [0.6, -0.4, 0.3]).unwrap();
    // Braking towards the first target, which the second moves farther.
    let t = 0.3;
    let s = f.sample(t);
    let starts = [0, 1, 2].map(|j| parts(&s, j));
    let target = [0.9, -0.6, 0.5];
    f.set_point(t, target).unwrap();
    assert!(f.within_limits() && f.timing().move_duration() == 0.0);
    let duration = f.timing().segment_duration();
    let scanned = brute_force_duration(&starts, target, DEFAULT_MIN_DURATION);
    assert!(
        duration >= 0.998 * scanned && duration <= 1.02 * scanned,
        "T = {duration} s, brute force {scanned} s"
    );
}

#[test]
fn a_small_step_takes_the_shortest_segment() {
    let mut f = filter([0.0; 3]);
    f.set_point(0.0, [1e-5, 0.0, -1e-5]).unwrap();
    assert_eq!(f.timing().segment_duration(), DEFAULT_MIN_DURATION);
    // Jerk 78.75 · 1e-5 / 0.05³ = 6.3 rad/s³ on joint 0.
    assert!((f.peak_ratio() - 0.063).abs() < 0.002, "{}", f.peak_ratio());
}

/// Streams with steps at one set-point in 50 and at one in 3: every plan
/// passes its check, and the limits hold on each plan at 64 times the
/// check's points and on the reference as a 1 kHz controller samples it.
#[test]
fn random_streams_keep_every_limit() {
    let (mut plans, mut vias, mut worst_plan, mut worst_1khz) = (0, 0, 0.0_f64, 0.0_f64);
    for (seed, steps) in [(1, 0.02), (2, 0.02), (3, 0.3), (4, 0.3), (5, 0.3)] {
        let mut f = filter([0.0; 3]);
        let mut tick = 0.0;
        for (t, target) in stream(seed, 300, steps) {
            // The controller's samples up to this set-point.
            while tick < t {
                worst_1khz = worst_1khz.max(ratio_at(&f, tick));
                tick += 1e-3;
            }
            f.set_point(t, target).unwrap();
            assert!(
                f.within_limits(),
                "seed {seed}, t = {t}: {}",
                f.peak_ratio()
            );
            plans += 1;
            vias += usize::from(f.timing().move_duration() > 0.0);
            worst_plan = worst_plan.max(worst_of_plan(&f));
        }
    }
    assert!(
        worst_plan <= 1.0 + LIMIT_TOLERANCE && worst_1khz <= 1.0 + LIMIT_TOLERANCE,
        "worst ratio {worst_plan} over the plans, {worst_1khz} at 1 kHz"
    );
    // The streams reach the limits and need via points.
    assert!(
        worst_plan > 0.999 && vias > plans / 10,
        "{worst_plan}, {vias} of {plans}"
    );
}

/// At every re-plan, the five values just before (the old plan at t) and
/// just after (the new plan at t) agree; so do the segment's end and the
/// move's start, and the move's end and the hold.
#[test]
fn every_derivative_to_the_fourth_is_continuous_at_every_replan() {
    let close = |a: &[f64; 5], b: &[f64; 5], scale: &[f64; 5]| {
        (0..5).all(|k| (a[k] - b[k]).abs() <= 1e-9 * (scale[k] + a[k].abs().max(b[k].abs())))
    };
    let mut f = filter([0.0; 3]);
    for (t, target) in stream(6, 400, 0.3) {
        let before = f.sample(t);
        f.set_point(t, target).unwrap();
        let after = f.sample(t);
        for j in 0..3 {
            let (b, a) = (parts(&before, j), parts(&after, j));
            assert!(
                close(&b, &a, &[1.0; 5]),
                "t = {t}, joint {j}: {b:?} then {a:?}"
            );
        }
        // Inside the plan: the segment's end is the via point at rest, as
        // the move (or hold) starts; derivative k compared to its size on
        // the segment.
        let timing = *f.timing();
        for (j, joint) in f.joints.iter().enumerate() {
            let d = timing.segment_duration();
            let end = to_time(evaluate(&joint.coefficients, 1.0), d);
            let mut scale = [1.0; 5];
            for i in 0..=64 {
                let p = to_time(evaluate(&joint.coefficients, i as f64 / 64.0), d);
                for k in 0..5 {
                    scale[k] = f64::max(scale[k], p[k].abs());
                }
            }
            let via = [joint.via(), 0.0, 0.0, 0.0, 0.0];
            assert!(
                close(&end, &via, &scale),
                "t = {t}, joint {j}: {end:?}, {via:?}"
            );
            let next = parts(&f.sample(timing.segment_end()), j);
            assert!(
                close(&next, &via, &scale),
                "t = {t}, joint {j}: {next:?}, {via:?}"
            );
            let held = parts(&f.sample(timing.arrival() + 1e-9), j);
            assert_eq!(held, [joint.target(), 0.0, 0.0, 0.0, 0.0]);
        }
    }
}

#[test]
fn sampling_holds_clamps_and_survives_nan() {
    let mut f = filter([0.1, 0.2, 0.3]);
    // Before any set-point: the start at rest, at any time.
    for t in [f64::NEG_INFINITY, -1.0, 0.0, 1e9, f64::NAN] {
        assert_eq!(f.sample(t).q1d, [0.1, 0.2, 0.3]);
        assert_eq!(f.sample(t).q1d_dot, [0.0; 3]);
    }
    f.set_point(1.0, [0.5, 0.0, 0.3]).unwrap();
    f.set_point(1.05, [0.7, -0.3, 0.6]).unwrap();
    // Before the last set-point: its state, not the old plan.
    let at = f.sample(1.05);
    assert_eq!(f.sample(1.0), at);
    assert_eq!(f.sample(f64::NEG_INFINITY), at);
    assert!(at.q1d_dot[0] > 0.0);
    // A NaN time holds the target, as after the plan.
    assert_eq!(f.sample(f64::NAN), f.sample(f.arrival() + 1.0));
    assert_eq!(f.sample(f64::NAN).q1d, [0.7, -0.3, 0.6]);
    assert_eq!(f.target(), [0.7, -0.3, 0.6]);
    // A set-point at the same time re-plans from the same state.
    f.set_point(1.05, [0.0; 3]).unwrap();
    for j in 0..3 {
        let (a, b) = (parts(&f.sample(1.05), j), parts(&at, j));
        assert!(
            (0..5).all(|k| (a[k] - b[k]).abs() <= 1e-12 * (1.0 + b[k].abs())),
            "{a:?}, {b:?}"
        );
    }
}

#[test]
fn errors_say_what_is_wrong_and_change_nothing() {
    let mut f = filter([0.0; 3]);
    f.set_point(1.0, [0.5, 0.5, 0.5]).unwrap();
    let snapshot = f;
    let refused = [
        (
            0.5,
            [0.0; 3],
            FilterError::TimeBackwards {
                time: 0.5,
                last: 1.0,
            },
        ),
        (f64::NAN, [0.0; 3], FilterError::TimeNotFinite),
        (f64::INFINITY, [0.0; 3], FilterError::TimeNotFinite),
        (
            1.1,
            [0.0, f64::NAN, 0.0],
            FilterError::NotFinite {
                field: "target",
                joint: 1,
            },
        ),
        (
            1.1,
            [0.0, 0.0, f64::NEG_INFINITY],
            FilterError::NotFinite {
                field: "target",
                joint: 2,
            },
        ),
        (1.1, [1e307, 0.0, 0.0], FilterError::Overflow { joint: 0 }),
    ];
    for (t, target, error) in refused {
        assert_eq!(f.set_point(t, target), Err(error), "t = {t}, {target:?}");
        assert_eq!(f, snapshot);
    }
    // Messages need `alloc` to be compared; the no_std test run skips them.
    #[cfg(feature = "std")]
    assert_eq!(
        FilterError::TimeBackwards {
            time: 0.5,
            last: 1.0
        }
        .to_string(),
        "the set-point's time 0.5 s is before the last set-point's, 1 s"
    );

    // Limits: zero, negative, NaN, infinite, in each field.
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        for (k, field) in ["velocity", "acceleration", "jerk"].into_iter().enumerate() {
            let mut limits = FilterLimits::new(LIMITS);
            let l = &mut limits.joints[2];
            *[&mut l.velocity, &mut l.acceleration, &mut l.jerk][k] = bad;
            let error = ReferenceFilter::new([0.0; 3], limits).unwrap_err();
            assert!(
                matches!(error, FilterError::Limit { joint: 2, field: f, .. } if f == field),
                "{error:?}"
            );
            #[cfg(feature = "std")]
            assert!(
                error
                    .to_string()
                    .starts_with(&format!("joint 2: the {field} limit is"))
            );
        }
    }
    for (min, max) in [
        (0.0, 1.0),
        (-0.1, 1.0),
        (0.2, 0.1),
        (f64::NAN, 1.0),
        (0.05, f64::INFINITY),
        (1e-7, 1.0),
    ] {
        let limits = FilterLimits {
            min_duration: min,
            max_duration: max,
            ..FilterLimits::new(LIMITS)
        };
        let error = ReferenceFilter::new([0.0; 3], limits).unwrap_err();
        assert!(
            matches!(error, FilterError::Durations { .. }),
            "{min}, {max}: {error:?}"
        );
    }
    assert_eq!(
        ReferenceFilter::new([0.0, f64::NAN, 0.0], FilterLimits::new(LIMITS)),
        Err(FilterError::NotFinite {
            field: "start",
            joint: 1
        })
    );

    // The slice form: lengths, and storage left alone on an error.
    let mut timing = FilterTiming::default();
    let mut joints = [JointFilterState::default(); 3];
    let wrong_start =
        ReferenceFilterSlices::new(&mut timing, &mut joints, &[0.0; 2], &LIMITS, 0.05, 60.0);
    assert_eq!(
        wrong_start.unwrap_err(),
        FilterError::Length {
            field: "start",
            found: 2,
            expected: 3
        }
    );
    let wrong_limits = ReferenceFilterSlices::new(
        &mut timing,
        &mut joints,
        &[0.0; 3],
        &LIMITS[..1],
        0.05,
        60.0,
    );
    assert_eq!(
        wrong_limits.unwrap_err(),
        FilterError::Length {
            field: "limits",
            found: 1,
            expected: 3
        }
    );
    let mut bad = LIMITS;
    bad[1].jerk = 0.0;
    assert!(
        ReferenceFilterSlices::new(&mut timing, &mut joints, &[0.0; 3], &bad, 0.05, 60.0).is_err()
    );
    assert_eq!(timing, FilterTiming::default());
    assert_eq!(joints, [JointFilterState::default(); 3]);
    let mut s =
        ReferenceFilterSlices::new(&mut timing, &mut joints, &[0.0; 3], &LIMITS, 0.05, 60.0)
            .unwrap();
    assert_eq!(
        s.set_point(0.0, &[0.0; 4]),
        Err(FilterError::Length {
            field: "target",
            found: 4,
            expected: 3
        })
    );
    assert_eq!(s.timing().segment_start(), f64::NEG_INFINITY);
}

#[test]
fn the_array_and_slice_forms_give_the_same_numbers() {
    let mut f = filter([0.1, -0.2, 0.3]);
    let mut timing = FilterTiming::default();
    let mut joints = [JointFilterState::default(); 3];
    ReferenceFilterSlices::new(
        &mut timing,
        &mut joints,
        &[0.1, -0.2, 0.3],
        &LIMITS,
        DEFAULT_MIN_DURATION,
        DEFAULT_MAX_DURATION,
    )
    .unwrap();
    for (t, target) in stream(8, 200, 0.3) {
        f.set_point(t, target).unwrap();
        let mut s = ReferenceFilterSlices::attach(&mut timing, &mut joints);
        s.set_point(t, &target).unwrap();
        assert_eq!(s.timing(), f.timing());
        for k in 0..20 {
            let at = t + 0.002 * k as f64;
            let a = f.sample(at);
            for j in 0..3 {
                let p = parts(&a, j);
                assert_eq!(s.sample_joint(at, j).map(f64::to_bits), p.map(f64::to_bits));
            }
        }
        assert_eq!(s.sample_joint(t, 3), [0.0; 5]);
        assert_eq!(s.joints(), 3);
    }
    assert_eq!(joints, f.joints);
}

/// A target that runs away at twice joint 1's velocity limit: the filter
/// keeps the limits with via points and still covers, on average, 70 % of
/// the distance joint 1's velocity limit allows (77 % measured).
#[test]
fn a_target_running_away_is_followed_within_the_limits() {
    let mut f = filter([0.0; 3]);
    let mut rng = Lcg(9);
    let mut t = 0.0;
    while t < 10.0 {
        t += rng.range(0.005, 0.015);
        f.set_point(t, [3.0 * t; 3]).unwrap();
        assert!(f.within_limits());
    }
    let covered = f.sample(t).q1d[1];
    assert!(covered > 0.7 * 1.5 * t, "{covered} rad in {t} s");
}

/// The measurement behind the module docs' tolerances (about 40 s at the
/// test profile, so not run by default: `cargo test -p fjctrl
/// reference_filter -- --ignored`): 60 streams of 300 set-points, steps at
/// none, one in 50, one in 3 and all of them. Every plan passes; on a grid
/// 64 times finer than the check's the curve rises above the check's bound
/// by less than half of CHECK_MARGIN (2.4e-4 measured), so the limits hold.
#[test]
#[ignore]
fn many_random_streams_keep_every_limit_with_the_margin_to_spare() {
    let (mut plans, mut worst, mut above_check) = (0, 0.0_f64, 0.0_f64);
    for seed in 100..160u64 {
        let steps = [0.0, 0.02, 0.3, 1.0][(seed % 4) as usize];
        let mut f = filter([0.0; 3]);
        for (t, target) in stream(seed, 300, steps) {
            f.set_point(t, target).unwrap();
            assert!(f.within_limits(), "seed {seed}, t = {t}");
            plans += 1;
            let w = worst_of_plan(&f);
            worst = worst.max(w);
            above_check = above_check.max(w - f.peak_ratio());
        }
    }
    assert_eq!(plans, 18_000);
    assert!(
        worst <= 1.0 + LIMIT_TOLERANCE && above_check < 0.5 * CHECK_MARGIN,
        "worst ratio {worst}, {above_check:e} above the check's bound"
    );
}

/// A step that reverses the target at full speed: no single segment fits,
/// so the filter stops at a via point on the line from the first target
/// towards the new one, and moves from there, within the limits.
#[test]
fn a_reversal_at_full_speed_goes_through_a_via_point() {
    let mut f = filter([0.0; 3]);
    f.set_point(0.0, [1.0, 0.8, 1.5]).unwrap();
    let t = 0.5 * f.arrival();
    let (first, target) = (f.target(), [-0.5, -0.5, -0.5]);
    f.set_point(t, target).unwrap();
    assert!(f.within_limits() && f.timing().move_duration() > 0.0);
    for (j, joint) in f.joints.iter().enumerate() {
        // On the line, the same fraction of the way for every joint.
        let fraction = (joint.via() - first[j]) / (target[j] - first[j]);
        let fraction_0 = (f.joints[0].via() - first[0]) / (target[0] - first[0]);
        assert!((0.0..1.0).contains(&fraction) && (fraction - fraction_0).abs() < 1e-12);
    }
    let worst = worst_of_plan(&f);
    assert!(worst <= 1.0 + LIMIT_TOLERANCE, "{worst}");
    let held = f.sample(f.arrival());
    assert_eq!((held.q1d, held.q1d_dot), (target, [0.0; 3]));
}

/// A step from rest that needs more than max_duration: the longest
/// duration, reported outside the limits by the closed form's ratio (joint
/// 1's jerk: 78.75 · 10 / (0.5³ · 60) = 105).
#[test]
fn a_step_longer_than_max_duration_takes_the_longest_and_says_so() {
    let limits = FilterLimits {
        max_duration: 0.5,
        ..FilterLimits::new(LIMITS)
    };
    let mut f = ReferenceFilter::new([0.0; 3], limits).unwrap();
    f.set_point(0.0, [10.0; 3]).unwrap();
    assert!(!f.within_limits());
    assert_eq!(f.timing().segment_duration(), 0.5);
    let expected = 78.75 * 10.0 / (0.125 * 60.0);
    assert!(
        (f.peak_ratio() / expected - 1.0).abs() < 0.01,
        "{}",
        f.peak_ratio()
    );
    assert_eq!(f.sample(0.5).q1d, [10.0; 3]);
}
