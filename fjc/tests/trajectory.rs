//! The trajectory handle called from Rust as a C caller would:
//!
//! - `fj_trajectory_sample` gives `WaypointSlices::sample_joint`'s numbers
//!   to the bit — at every knot, between knots, outside the waypoints —
//!   for one to seven joints, with velocities and accelerations given or
//!   not, and keeps giving them after the caller's arrays have changed
//!   (the handle holds a copy);
//! - bad input (too few waypoints, NaN, unsorted or repeated times, NULL
//!   and misaligned pointers, wrong lengths) returns its status and a
//!   last-error message that names the waypoint and the array, does not
//!   panic and writes nothing;
//! - sampling allocates nothing (a counting global allocator, per thread,
//!   as in `boundary.rs`).

use std::ptr::{null, null_mut};

mod support;

use fjc::*;
use fjctrl::waypoints::WaypointSlices;
use support::{allocations, last_error};

/// Waypoints of `n` joints at `count` irregular times (fixed numbers), with
/// a different bounded wiggle per joint, and velocities and accelerations
/// of the same shape to pass when a case gives them.
struct Case {
    n: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    velocities: Vec<f64>,
    accelerations: Vec<f64>,
}

fn case(n: usize, count: usize) -> Case {
    let gaps = [0.6, 0.8, 0.5, 0.9, 0.7, 0.55, 0.85];
    let mut times = vec![-0.25];
    for k in 1..count {
        times.push(times[k - 1] + gaps[k % gaps.len()]);
    }
    let values = |scale: f64, shift: f64| -> Vec<f64> {
        (0..count * n)
            .map(|i| scale * ((i / n * (i % n + 2)) as f64 * 0.9 + shift + i as f64 % 3.0).sin())
            .collect()
    };
    Case {
        n,
        positions: values(0.3, 0.0),
        velocities: values(0.5, 1.0),
        accelerations: values(2.0, 2.0),
        times,
    }
}

/// `case` as a handle, with velocities and accelerations when asked.
fn create(c: &Case, given: (bool, bool)) -> *mut FjTrajectory {
    let opt = |yes: bool, v: &Vec<f64>| if yes { v.as_ptr() } else { null() };
    let mut out = null_mut();
    // SAFETY: arrays of count and count·n doubles, a writable output.
    let s = unsafe {
        fj_trajectory_create(
            c.n,
            c.times.len(),
            c.times.as_ptr(),
            c.positions.as_ptr(),
            opt(given.0, &c.velocities),
            opt(given.1, &c.accelerations),
            &mut out,
        )
    };
    assert_eq!(s, FjStatus::Ok, "{}", last_error());
    assert!(!out.is_null());
    out
}

/// The sample through the C ABI.
fn sample(h: *const FjTrajectory, t: f64, n: usize) -> Vec<f64> {
    let mut r = vec![f64::NAN; 5 * n];
    // SAFETY: a live handle and a buffer of 5·n doubles.
    let s = unsafe { fj_trajectory_sample(h, t, r.as_mut_ptr(), r.len()) };
    assert_eq!(s, FjStatus::Ok, "{}", last_error());
    r
}

/// Times to sample: every knot, points between, before and after.
fn sample_times(times: &[f64]) -> Vec<f64> {
    let mut ts = vec![times[0] - 1.0, times[times.len() - 1] + 1.0];
    for w in times.windows(2) {
        let h = w[1] - w[0];
        ts.extend([
            w[0],
            w[0] + 1e-9,
            w[0] + 0.3 * h,
            w[0] + 0.5 * h,
            w[1] - 1e-9,
        ]);
    }
    ts.push(times[times.len() - 1]);
    ts
}

#[test]
fn the_c_sample_is_waypoint_slices_sample_joint_to_the_bit() {
    for (n, count) in [(1, 2), (3, 5), (7, 20)] {
        let c = case(n, count);
        for given in [(false, false), (true, false), (false, true), (true, true)] {
            let h = create(&c, given);
            // SAFETY: a live handle.
            unsafe {
                assert_eq!(fj_trajectory_joints(h), n);
                assert_eq!(fj_trajectory_start(h), c.times[0]);
                assert_eq!(fj_trajectory_end(h), c.times[count - 1]);
            }
            let w = WaypointSlices::new(
                n,
                &c.times,
                &c.positions,
                given.0.then_some(&c.velocities[..]),
                given.1.then_some(&c.accelerations[..]),
            )
            .expect("valid waypoints");
            for t in sample_times(&c.times) {
                let r = sample(h, t, n);
                for j in 0..n {
                    let d = w.sample_joint(t, j);
                    for (k, dk) in d.iter().enumerate() {
                        assert_eq!(
                            r[k * n + j].to_bits(),
                            dk.to_bits(),
                            "n = {n}, given {given:?}, t = {t}, derivative {k} of joint {j}"
                        );
                    }
                }
            }
            // At a knot the position is the waypoint's.
            for (k, &t) in c.times.iter().enumerate() {
                assert_eq!(sample(h, t, n)[..n], c.positions[k * n..(k + 1) * n]);
            }
            // SAFETY: a live handle, not used again.
            unsafe { fj_trajectory_destroy(h) };
        }
    }
}

#[test]
fn the_handle_keeps_its_own_copy_of_the_waypoints() {
    let mut c = case(3, 5);
    let h = create(&c, (true, true));
    let ts = sample_times(&c.times);
    let before: Vec<Vec<f64>> = ts.iter().map(|&t| sample(h, t, 3)).collect();
    for v in [&mut c.times, &mut c.positions, &mut c.velocities] {
        v.iter_mut().for_each(|x| *x = f64::NAN);
    }
    drop(c);
    let after: Vec<Vec<f64>> = ts.iter().map(|&t| sample(h, t, 3)).collect();
    assert_eq!(
        before
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>(),
        after
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    );
    // SAFETY: a live handle, not used again; NULL is ignored.
    unsafe {
        fj_trajectory_destroy(h);
        fj_trajectory_destroy(null_mut());
    }
}

/// `fj_trajectory_create` on `c` with `edit` applied to a copy, expecting
/// `status` and a last error containing every one of `words`; the output
/// is left as it was.
fn refused(c: &Case, edit: impl FnOnce(&mut Case), status: FjStatus, words: &[&str]) {
    let mut bad = Case {
        n: c.n,
        times: c.times.clone(),
        positions: c.positions.clone(),
        velocities: c.velocities.clone(),
        accelerations: c.accelerations.clone(),
    };
    edit(&mut bad);
    let sentinel = std::ptr::dangling_mut::<FjTrajectory>();
    let mut out = sentinel;
    // SAFETY: arrays of the lengths passed (count from the edited times,
    // positions and the rest at least count·n); a writable output.
    let s = unsafe {
        fj_trajectory_create(
            bad.n,
            bad.times.len(),
            bad.times.as_ptr(),
            bad.positions.as_ptr(),
            bad.velocities.as_ptr(),
            null(),
            &mut out,
        )
    };
    let message = last_error();
    assert_eq!(s, status, "{message}");
    assert!(out == sentinel, "the output changed on {status:?}");
    for w in words {
        assert!(message.contains(w), "{status:?}: {message:?} lacks {w:?}");
    }
}

#[test]
fn bad_waypoints_give_their_status_and_a_message_naming_where() {
    let c = case(3, 5);
    let nan_at = |field: &'static str, i: usize| {
        move |b: &mut Case| match field {
            "times" => b.times[i] = f64::NAN,
            "positions" => b.positions[i] = f64::INFINITY,
            _ => b.velocities[i] = f64::NEG_INFINITY,
        }
    };
    refused(
        &c,
        nan_at("times", 2),
        FjStatus::NonFiniteWaypoint,
        &["waypoint 2", "times"],
    );
    refused(
        &c,
        nan_at("positions", 3 * 4 + 1),
        FjStatus::NonFiniteWaypoint,
        &["waypoint 4", "positions"],
    );
    refused(
        &c,
        nan_at("velocities", 3),
        FjStatus::NonFiniteWaypoint,
        &["waypoint 1", "velocities"],
    );
    refused(
        &c,
        |b| b.times.swap(2, 3),
        FjStatus::TimesNotIncreasing,
        &["waypoint 3", "increase"],
    );
    refused(
        &c,
        |b| b.times[1] = b.times[0],
        FjStatus::TimesNotIncreasing,
        &["waypoint 1"],
    );
    for count in [0, 1] {
        refused(
            &c,
            |b| b.times.truncate(count),
            FjStatus::TooFewWaypoints,
            &["at least 2 waypoints", &format!("found {count}")],
        );
    }
    refused(&c, |b| b.n = 0, FjStatus::BadArgument, &["joints is 0"]);
    // The same refusal twice gives the same message, kept once.
    refused(
        &c,
        nan_at("times", 2),
        FjStatus::NonFiniteWaypoint,
        &["waypoint 2"],
    );
    let first = fj_last_error();
    refused(
        &c,
        nan_at("times", 2),
        FjStatus::NonFiniteWaypoint,
        &["waypoint 2"],
    );
    assert_eq!(first, fj_last_error());
}

/// `status` is `want` and the last error contains `word`.
fn check(status: FjStatus, want: FjStatus, word: &str) {
    assert_eq!(status, want, "{word}: {}", last_error());
    assert!(last_error().contains(word), "{word}: {}", last_error());
}

#[test]
fn null_misaligned_and_oversized_inputs_are_refused() {
    let c = case(2, 4);
    let (t, q) = (c.times.as_ptr(), c.positions.as_ptr());
    let odd = (q as *const u8).wrapping_add(1) as *const f64;
    let mut out: *mut FjTrajectory = null_mut();
    let bad = FjStatus::BadPointer;
    // SAFETY (every call): arrays of 4 and 8 doubles, or pointers that are
    // refused before any read; a writable output, or NULL on purpose.
    unsafe {
        let out = &mut out as *mut *mut FjTrajectory;
        let create = |t, q, v, a, out| fj_trajectory_create(2, 4, t, q, v, a, out);
        check(create(null(), q, null(), null(), out), bad, "times");
        check(create(t, null(), null(), null(), out), bad, "positions");
        check(create(t, odd, null(), null(), out), bad, "positions");
        check(create(t, q, odd, null(), out), bad, "velocities");
        check(create(t, q, null(), odd, out), bad, "accelerations");
        check(create(t, q, null(), null(), null_mut()), bad, "output");
        let huge = fj_trajectory_create(usize::MAX / 2, 4, t, q, null(), null(), out);
        check(huge, FjStatus::Length, "too large");
    }
    assert!(out.is_null(), "a refused create wrote its output");
}

#[test]
fn a_refused_sample_writes_nothing() {
    let c = case(2, 4);
    let h = create(&c, (false, false));
    let mut r = vec![7.0; 10];
    let p = r.as_mut_ptr();
    // SAFETY (every call): a live handle or NULL on purpose, a buffer of
    // 10 doubles, at least the length passed.
    unsafe {
        check(fj_trajectory_sample(h, 0.1, p, 9), FjStatus::Length, "5*N");
        check(fj_trajectory_sample(h, 0.1, p, 11), FjStatus::Length, "5*N");
        let nan = fj_trajectory_sample(h, f64::NAN, p, 10);
        check(nan, FjStatus::BadArgument, "NaN or infinite");
        let inf = fj_trajectory_sample(h, f64::INFINITY, p, 10);
        check(inf, FjStatus::BadArgument, "NaN or infinite");
        let null_out = fj_trajectory_sample(h, 0.1, null_mut(), 10);
        check(null_out, FjStatus::BadPointer, "reference");
        let null_handle = fj_trajectory_sample(null(), 0.1, p, 10);
        check(null_handle, FjStatus::BadPointer, "handle");
        assert_eq!(fj_trajectory_joints(null()), 0);
        assert!(fj_trajectory_start(null()).is_nan());
        assert!(fj_trajectory_end(null()).is_nan());
        assert!(last_error().contains("handle"));
        fj_trajectory_destroy(h);
    }
    assert_eq!(r, [7.0; 10], "a refused sample wrote its output");
}

#[test]
fn sampling_allocates_nothing() {
    let c = case(7, 20);
    let h = create(&c, (true, false));
    let ts = sample_times(&c.times);
    let mut r = vec![0.0; 35];
    let before = allocations();
    for &t in &ts {
        // SAFETY: a live handle and a buffer of 35 doubles.
        let s = unsafe { fj_trajectory_sample(h, t, r.as_mut_ptr(), 35) };
        assert_eq!(s, FjStatus::Ok);
        // SAFETY: a live handle.
        unsafe {
            assert_eq!(fj_trajectory_joints(h), 7);
            assert!(fj_trajectory_end(h) > fj_trajectory_start(h));
        }
    }
    // A refused sample has a static message: it allocates nothing either.
    // SAFETY: as above, with a wrong length on purpose.
    let s = unsafe { fj_trajectory_sample(h, 0.0, r.as_mut_ptr(), 34) };
    assert_eq!(s, FjStatus::Length);
    assert_eq!(allocations(), before, "fj_trajectory_sample allocated");
    // A positive control: the counter sees an allocation.
    let v = vec![1.0f64; 8];
    assert!(allocations() > before, "{v:?}");
    // SAFETY: a live handle, not used again.
    unsafe { fj_trajectory_destroy(h) };
}
