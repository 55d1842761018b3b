//! The reference filter handle called from Rust as a C caller would:
//!
//! - after the same set-points, `fj_reference_filter_sample` gives
//!   `ReferenceFilterSlices::sample_joint`'s numbers to the bit — before,
//!   between and after set-points, during a re-plan that needs a via
//!   point — for one, three and seven joints, and the getters give the
//!   timing's `within_limits`, `peak_ratio` and `arrival`;
//! - bad input (NULL and misaligned pointers, wrong lengths, zero, NaN and
//!   infinite limits, bad durations, a NaN start or target, a time that
//!   goes backwards) returns its status and a last-error message, does not
//!   panic and changes nothing: neither the output nor, for a set-point,
//!   the filter (every later sample is the same to the bit);
//! - set-points and samples allocate nothing (a counting global
//!   allocator, per thread, as in `boundary.rs`).

use std::ptr::{null, null_mut};

mod support;

use fjc::*;
use fjctrl::reference_filter::{
    FilterTiming, JointFilterState, JointLimits, ReferenceFilterSlices,
};
use support::{allocations, last_error};

/// A filter's set-up for `n` joints: a start and limits that differ per
/// joint (fixed numbers).
struct Setup {
    start: Vec<f64>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    jerk: Vec<f64>,
}

fn setup(n: usize) -> Setup {
    let per_joint = |base: f64, step: f64| (0..n).map(|i| base + step * i as f64).collect();
    Setup {
        start: (0..n).map(|i| 0.2 * (i as f64 + 1.0).sin()).collect(),
        velocity: per_joint(2.0, -0.15),
        acceleration: per_joint(10.0, 1.5),
        jerk: per_joint(100.0, 20.0),
    }
}

impl Setup {
    fn limits(&self) -> Vec<JointLimits> {
        (0..self.start.len())
            .map(|i| JointLimits {
                velocity: self.velocity[i],
                acceleration: self.acceleration[i],
                jerk: self.jerk[i],
            })
            .collect()
    }

    /// `fj_reference_filter_create` on these arrays.
    fn create(&self, min_duration: f64, max_duration: f64) -> (FjStatus, *mut FjReferenceFilter) {
        let mut out = null_mut();
        // SAFETY: four arrays of n doubles, a writable output.
        let s = unsafe {
            fj_reference_filter_create(
                self.start.len(),
                self.start.as_ptr(),
                self.velocity.as_ptr(),
                self.acceleration.as_ptr(),
                self.jerk.as_ptr(),
                min_duration,
                max_duration,
                &mut out,
            )
        };
        (s, out)
    }

    fn handle(&self) -> *mut FjReferenceFilter {
        let (s, h) = self.create(
            FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION,
            FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION,
        );
        assert_eq!(s, FjStatus::Ok, "{}", last_error());
        assert!(!h.is_null());
        h
    }
}

/// Set-points of `n` joints at irregular times: steps of different sizes
/// and signs, some arriving while the reference still moves (so that some
/// plans need a via point), one repeated time.
fn stream(n: usize) -> Vec<(f64, Vec<f64>)> {
    let times = [0.0, 0.013, 0.021, 0.05, 0.05, 0.31, 0.33, 0.9, 0.93, 1.6];
    times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let target = (0..n)
                .map(|i| 0.6 * ((k * (i + 2)) as f64 * 1.3 + i as f64).sin())
                .collect();
            (t, target)
        })
        .collect()
}

/// The sample through the C ABI.
fn sample(h: *const FjReferenceFilter, t: f64, n: usize) -> Vec<f64> {
    let mut r = vec![f64::NAN; 5 * n];
    // SAFETY: a live handle and a buffer of 5·n doubles.
    let s = unsafe { fj_reference_filter_sample(h, t, r.as_mut_ptr(), r.len()) };
    assert_eq!(s, FjStatus::Ok, "{}", last_error());
    r
}

fn set_point(h: *mut FjReferenceFilter, t: f64, target: &[f64]) -> FjStatus {
    // SAFETY: a live handle and an array of target.len() doubles.
    unsafe { fj_reference_filter_set_point(h, t, target.as_ptr(), target.len()) }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_c_sample_is_reference_filter_slices_to_the_bit() {
    for n in [1, 3, 7] {
        let s = setup(n);
        let h = s.handle();
        let (mut timing, mut joints) = (
            FilterTiming::default(),
            vec![JointFilterState::default(); n],
        );
        let mut f = ReferenceFilterSlices::new(
            &mut timing,
            &mut joints,
            &s.start,
            &s.limits(),
            FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION,
            FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION,
        )
        .expect("valid set-up");
        // SAFETY: a live handle.
        unsafe { assert_eq!(fj_reference_filter_joints(h), n) };
        let compare = |f: &ReferenceFilterSlices<'_>, t: f64| {
            let r = sample(h, t, n);
            for j in 0..n {
                for (k, dk) in f.sample_joint(t, j).iter().enumerate() {
                    assert_eq!(
                        r[k * n + j].to_bits(),
                        dk.to_bits(),
                        "n = {n}, t = {t}, derivative {k} of joint {j}"
                    );
                }
            }
        };
        compare(&f, -1.0);
        let points = stream(n);
        let mut vias = 0;
        for (k, (t, target)) in points.iter().enumerate() {
            assert_eq!(set_point(h, *t, target), FjStatus::Ok, "{}", last_error());
            f.set_point(*t, target).expect("a valid set-point");
            let timing = *f.timing();
            vias += usize::from(timing.move_duration() > 0.0);
            // SAFETY: a live handle.
            unsafe {
                assert_eq!(fj_reference_filter_within_limits(h), timing.within_limits());
                assert_eq!(
                    fj_reference_filter_peak_ratio(h).to_bits(),
                    timing.peak_ratio().to_bits()
                );
                assert_eq!(fj_reference_filter_arrival(h), timing.arrival());
            }
            let next = points.get(k + 1).map_or(t + 3.0, |p| p.0);
            for i in 0..=40 {
                compare(&f, t + (next - t) * f64::from(i) / 40.0);
            }
            compare(&f, t - 0.01);
            compare(&f, timing.arrival() + 1e-3);
        }
        assert!(vias > 0 || n == 1, "n = {n}: no plan needed a via point");
        // At rest at the last target once the plan has arrived.
        let r = sample(h, 100.0, n);
        assert_eq!(r[..n], points[points.len() - 1].1[..]);
        assert!(r[n..].iter().all(|&x| x == 0.0));
        // SAFETY: a live handle, not used again.
        unsafe { fj_reference_filter_destroy(h) };
    }
}

/// `status` is `want` and the last error contains every one of `words`.
fn check(status: FjStatus, want: FjStatus, words: &[&str]) {
    let message = last_error();
    assert_eq!(status, want, "{words:?}: {message}");
    for w in words {
        assert!(message.contains(w), "{want:?}: {message:?} lacks {w:?}");
    }
}

#[test]
fn a_bad_set_up_is_refused_with_a_message_naming_the_joint() {
    let good = setup(3);
    let (min, max) = (0.05, 60.0);
    let refused = |edit: &dyn Fn(&mut Setup), min: f64, max: f64, want, words: &[&str]| {
        let mut s = setup(3);
        edit(&mut s);
        let (status, out) = s.create(min, max);
        check(status, want, words);
        assert!(out.is_null(), "a refused create wrote its output");
    };
    let bad = FjStatus::BadArgument;
    refused(
        &|s| s.velocity[1] = 0.0,
        min,
        max,
        bad,
        &["joint 1", "velocity limit is 0"],
    );
    refused(
        &|s| s.acceleration[2] = -1.0,
        min,
        max,
        bad,
        &["joint 2", "acceleration"],
    );
    refused(
        &|s| s.jerk[0] = f64::INFINITY,
        min,
        max,
        bad,
        &["joint 0", "jerk"],
    );
    refused(
        &|s| s.velocity[0] = f64::NAN,
        min,
        max,
        bad,
        &["joint 0", "velocity"],
    );
    let nf = FjStatus::NonFiniteReference;
    refused(
        &|s| s.start[2] = f64::NAN,
        min,
        max,
        nf,
        &["joint 2", "start"],
    );
    for (lo, hi) in [
        (0.0, 1.0),
        (0.1, 0.05),
        (0.05, f64::INFINITY),
        (1e-6, 60.0),
        (f64::NAN, 1.0),
    ] {
        refused(&|_| {}, lo, hi, bad, &["segment durations", "min_duration"]);
    }
    let mut out: *mut FjReferenceFilter = null_mut();
    let (q, v, a, j) = (
        good.start.as_ptr(),
        good.velocity.as_ptr(),
        good.acceleration.as_ptr(),
        good.jerk.as_ptr(),
    );
    let odd = (q as *const u8).wrapping_add(1) as *const f64;
    let ptr = FjStatus::BadPointer;
    // SAFETY (every call): arrays of 3 doubles, or pointers refused before
    // any read; a writable output, or NULL on purpose.
    unsafe {
        let o = &mut out as *mut *mut FjReferenceFilter;
        let create = |n, q, v, a, j, o| fj_reference_filter_create(n, q, v, a, j, min, max, o);
        check(create(3, null(), v, a, j, o), ptr, &["start"]);
        check(create(3, odd, v, a, j, o), ptr, &["start"]);
        check(create(3, q, null(), a, j, o), ptr, &["velocity_limits"]);
        check(create(3, q, v, null(), j, o), ptr, &["acceleration_limits"]);
        check(create(3, q, v, a, null(), o), ptr, &["jerk_limits"]);
        check(create(3, q, v, a, j, null_mut()), ptr, &["output"]);
        check(create(0, q, v, a, j, o), bad, &["joints is 0"]);
        check(
            create(usize::MAX / 2, q, v, a, j, o),
            FjStatus::Length,
            &["too large"],
        );
    }
    assert!(out.is_null(), "a refused create wrote its output");
}

#[test]
fn a_refused_call_changes_nothing() {
    let n = 3;
    let s = setup(n);
    let h = s.handle();
    assert_eq!(set_point(h, 0.5, &[0.3, -0.4, 0.1]), FjStatus::Ok);
    let ts: Vec<f64> = (0..200).map(|i| 0.4 + f64::from(i) * 0.01).collect();
    let record = || -> Vec<u64> { ts.iter().flat_map(|&t| bits(&sample(h, t, n))).collect() };
    let before = record();
    let target = [0.1, 0.2, 0.3];
    let st = FjStatus::TimesNotIncreasing;
    check(
        set_point(h, 0.49, &target),
        st,
        &["before the last set-point"],
    );
    check(
        set_point(h, f64::NAN, &target),
        FjStatus::BadArgument,
        &["time t is NaN"],
    );
    let inf = f64::INFINITY;
    check(
        set_point(h, inf, &target),
        FjStatus::BadArgument,
        &["NaN or infinite"],
    );
    let nan_target = [0.1, f64::NAN, 0.3];
    check(
        set_point(h, 0.6, &nan_target),
        FjStatus::NonFiniteReference,
        &["target"],
    );
    check(
        set_point(h, 0.6, &[f64::MAX, 0.0, 0.0]),
        FjStatus::BadArgument,
        &["overflows"],
    );
    check(
        set_point(h, 0.6, &target[..2]),
        FjStatus::Length,
        &["N doubles"],
    );
    let odd = (target.as_ptr() as *const u8).wrapping_add(1) as *const f64;
    // SAFETY (every call): a live handle or NULL on purpose; pointers
    // refused before any read, or arrays of the lengths passed.
    unsafe {
        let null_target = fj_reference_filter_set_point(h, 0.6, null(), n);
        check(null_target, FjStatus::BadPointer, &["target"]);
        let odd_target = fj_reference_filter_set_point(h, 0.6, odd, n);
        check(odd_target, FjStatus::BadPointer, &["target"]);
        let null_handle = fj_reference_filter_set_point(null_mut(), 0.6, target.as_ptr(), n);
        check(null_handle, FjStatus::BadPointer, &["handle"]);
    }
    assert_eq!(record(), before, "a refused set-point changed the filter");

    let mut r = vec![7.0; 5 * n];
    let p = r.as_mut_ptr();
    // SAFETY (every call): a live handle or NULL on purpose, a buffer of
    // 15 doubles, at least the length passed.
    unsafe {
        check(
            fj_reference_filter_sample(h, 0.6, p, 14),
            FjStatus::Length,
            &["5*N"],
        );
        check(
            fj_reference_filter_sample(h, 0.6, p, 16),
            FjStatus::Length,
            &["5*N"],
        );
        let nan = fj_reference_filter_sample(h, f64::NAN, p, 15);
        check(nan, FjStatus::BadArgument, &["NaN or infinite"]);
        let null_out = fj_reference_filter_sample(h, 0.6, null_mut(), 15);
        check(null_out, FjStatus::BadPointer, &["reference"]);
        let null_handle = fj_reference_filter_sample(null(), 0.6, p, 15);
        check(null_handle, FjStatus::BadPointer, &["handle"]);
        assert_eq!(fj_reference_filter_joints(null()), 0);
        assert!(!fj_reference_filter_within_limits(null()));
        assert!(fj_reference_filter_peak_ratio(null()).is_nan());
        assert!(fj_reference_filter_arrival(null()).is_nan());
        assert!(last_error().contains("handle"));
        fj_reference_filter_destroy(h);
        fj_reference_filter_destroy(null_mut());
    }
    assert_eq!(r, [7.0; 15], "a refused sample wrote its output");
}

#[test]
fn set_points_and_samples_allocate_nothing() {
    let n = 7;
    let s = setup(n);
    let h = s.handle();
    let points = stream(n);
    let mut r = vec![0.0; 5 * n];
    let before = allocations();
    for (t, target) in &points {
        assert_eq!(set_point(h, *t, target), FjStatus::Ok);
        for i in 0..50 {
            // SAFETY: a live handle and a buffer of 5·n doubles.
            let st = unsafe {
                fj_reference_filter_sample(h, t + f64::from(i) * 1e-3, r.as_mut_ptr(), 5 * n)
            };
            assert_eq!(st, FjStatus::Ok);
        }
    }
    // Refusals have static messages: they allocate nothing either.
    assert_eq!(
        set_point(h, -1.0, &points[0].1),
        FjStatus::TimesNotIncreasing
    );
    assert_eq!(
        set_point(h, 9.0, &[f64::NAN; 7]),
        FjStatus::NonFiniteReference
    );
    assert_eq!(allocations(), before, "a set-point or a sample allocated");
    // A positive control: the counter sees an allocation.
    let v = vec![1.0f64; 8];
    assert!(allocations() > before, "{v:?}");
    // SAFETY: a live handle, not used again.
    unsafe { fj_reference_filter_destroy(h) };
}
