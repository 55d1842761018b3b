//! The C ABI called from Rust as a C caller would, for every compiled-in
//! model (`fjctrl::for_each_model!`, so a model file added to `models/` is
//! tested too):
//!
//! - the handle steps exactly as `fjctrl::Controller` does;
//! - bad input across the boundary (NaN in q1 or the reference, NULL
//!   pointers, a wrong model name, dt ≤ 0, NaN dt, wrong lengths, bad
//!   gains and limits) returns its status code, sets a last-error message,
//!   does not panic and leaves the observers, gains, limits and the output
//!   buffer as they were;
//! - `fj_controller_step` allocates nothing (a counting global allocator,
//!   per thread, as in the workspace's `tests/alloc.rs`).

use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

mod support;

use fjc::*;
use fjctrl::reference::ReferenceSample;
use fjctrl::{ArmModel, Controller};
use support::{allocations, last_error};

fn find(name: &str) -> *const FjModel {
    let name = CString::new(name).expect("no NUL");
    let mut m = null();
    // SAFETY: a NUL-terminated name and a writable output.
    let s = unsafe { fj_model_find(name.as_ptr(), &mut m) };
    assert_eq!(s, FjStatus::Ok, "{}", last_error());
    m
}

fn flat_reference<const N: usize>(r: &ReferenceSample<[f64; N]>) -> Vec<f64> {
    [r.q1d, r.q1d_dot, r.q1d_ddot, r.q1d_d3, r.q1d_d4].concat()
}

/// Observers, gains and limits: what an error must leave unchanged.
fn snapshot(c: *mut FjController, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, bool) {
    let (mut p1, mut p2, mut g, mut l) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; 6 * n], vec![0.0; n]);
    let mut has = false;
    // SAFETY: a live handle and buffers of the lengths given.
    unsafe {
        assert_eq!(
            fj_controller_observers(c, p1.as_mut_ptr(), p2.as_mut_ptr(), n),
            FjStatus::Ok
        );
        assert_eq!(fj_controller_gains(c, g.as_mut_ptr(), 6 * n), FjStatus::Ok);
        assert_eq!(
            fj_controller_torque_limits(c, l.as_mut_ptr(), n, &mut has),
            FjStatus::Ok
        );
    }
    (p1, p2, g, l, has)
}

/// For model `M`: 200 steps through the ABI equal `fjctrl::Controller`'s,
/// bit for bit, from the scenario start along the scenario reference.
fn steps_like_the_rust_controller<M: ArmModel<N>, const N: usize>() {
    let m = find(M::NAME);
    assert_eq!(fj_model_joints(m), N);
    let mut c = null_mut();
    // SAFETY: a model, NULL gains (defaults) and a writable output.
    assert_eq!(
        unsafe { fj_controller_create(m, null(), 0, &mut c) },
        FjStatus::Ok
    );
    let mut rust = Controller::<M, N>::with_default_gains();
    let dt = (rust.max_dt() / 2.0).min(1e-4);
    let (mut q1, mut x1) = (M::SCENARIO.q1, M::SCENARIO.x1);
    let mut r = vec![0.0; 5 * N];
    for i in 0..200 {
        let t = i as f64 * dt;
        let sample = M::SCENARIO.reference.sample(t);
        // SAFETY: buffers of the lengths given.
        let s = unsafe { fj_model_reference(m, t, r.as_mut_ptr(), 5 * N) };
        assert_eq!(s, FjStatus::Ok);
        assert_eq!(r, flat_reference(&sample));
        let mut u = [0.0; N];
        if i == 0 {
            rust.reset(&q1, &x1, &sample).expect("reset");
            // SAFETY: a live handle and buffers of N and 5·N doubles.
            let s = unsafe { fj_controller_reset(c, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), N) };
            assert_eq!(s, FjStatus::Ok);
        }
        let expected = rust.step(dt, &q1, &x1, &sample).expect("step");
        // SAFETY: a live handle and buffers of N and 5·N doubles.
        let s = unsafe {
            fj_controller_step(
                c,
                dt,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                N,
            )
        };
        assert_eq!(s, FjStatus::Ok, "{}", last_error());
        assert_eq!(u, expected, "{} step {i}", M::NAME);
        // Move the "measurements" a little so later steps are not trivial.
        for j in 0..N {
            q1[j] += 1e-4 * (j as f64 + 1.0);
            x1[j] -= 1e-4;
        }
    }
    let (p1, p2, ..) = snapshot(c, N);
    assert_eq!((p1.as_slice(), p2.as_slice()), (&rust.p1[..], &rust.p2[..]));
    // SAFETY: a live handle, not used again.
    unsafe { fj_controller_destroy(c) };
}

#[test]
fn every_model_steps_through_the_abi_as_the_rust_controller_does() {
    macro_rules! check {
        ($m:ident) => {
            steps_like_the_rust_controller::<fjctrl::models::$m::Model, { fjctrl::models::$m::N }>(
            );
        };
    }
    fjctrl::for_each_model!(check);
    assert_eq!(fj_model_count(), fjctrl::models::MODEL_NAMES.len());
    for (i, name) in fjctrl::models::MODEL_NAMES.iter().enumerate() {
        let m = fj_model_at(i);
        // SAFETY: fj_model_name returns a static string for a model.
        let got = unsafe { CStr::from_ptr(fj_model_name(m)) };
        assert_eq!(got.to_str(), Ok(*name));
    }
    assert!(fj_model_at(fjctrl::models::MODEL_NAMES.len()).is_null());
}

#[test]
fn bad_input_gives_its_status_and_changes_nothing() {
    for i in 0..fj_model_count() {
        let m = fj_model_at(i);
        let n = fj_model_joints(m);
        let mut c = null_mut();
        // SAFETY (every call below): the handle is live, every buffer has
        // the length passed or more; NULLs and wrong lengths are the point.
        unsafe {
            assert_eq!(fj_controller_create(m, null(), 0, &mut c), FjStatus::Ok);
            let (mut q1, mut x1, mut r) = (vec![0.0; n], vec![0.0; n], vec![0.0; 5 * n]);
            assert_eq!(
                fj_model_constant(m, FJ_CONST_INITIAL_Q1, q1.as_mut_ptr(), n),
                FjStatus::Ok
            );
            assert_eq!(
                fj_model_constant(m, FJ_CONST_INITIAL_X1, x1.as_mut_ptr(), n),
                FjStatus::Ok
            );
            assert_eq!(
                fj_model_reference(m, 0.0, r.as_mut_ptr(), 5 * n),
                FjStatus::Ok
            );
            let mut u = vec![7.0; n];
            let mut max_dt = 0.0;
            assert_eq!(fj_controller_max_dt(c, &mut max_dt), FjStatus::Ok);
            let dt = (max_dt / 2.0).min(1e-3);

            // Stepping before the first reset.
            let s = fj_controller_step(
                c,
                dt,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                n,
            );
            assert_eq!(s, FjStatus::NotReset);
            assert_eq!(
                fj_controller_reset(c, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), n),
                FjStatus::Ok
            );
            let s = fj_controller_step(
                c,
                dt,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                n,
            );
            assert_eq!(s, FjStatus::Ok);
            let before = snapshot(c, n);
            let u_before = u.clone();

            let mut nan_q1 = q1.clone();
            nan_q1[n - 1] = f64::NAN;
            let mut inf_x1 = x1.clone();
            inf_x1[0] = f64::INFINITY;
            let mut nan_r = r.clone();
            nan_r[4 * n] = f64::NAN; // q1d⁽⁴⁾ of joint 0
            let u_ptr = u.as_mut_ptr();
            let cases: Vec<(&str, FjStatus, FjStatus)> = vec![
                (
                    "NaN in q1",
                    fj_controller_step(c, dt, nan_q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::NonFiniteMeasurement,
                ),
                (
                    "inf in x1",
                    fj_controller_step(c, dt, q1.as_ptr(), inf_x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::NonFiniteMeasurement,
                ),
                (
                    "NaN in the reference",
                    fj_controller_step(c, dt, q1.as_ptr(), x1.as_ptr(), nan_r.as_ptr(), u_ptr, n),
                    FjStatus::NonFiniteReference,
                ),
                (
                    "dt = 0",
                    fj_controller_step(c, 0.0, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::BadTimeStep,
                ),
                (
                    "dt < 0",
                    fj_controller_step(c, -dt, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::BadTimeStep,
                ),
                (
                    "NaN dt",
                    fj_controller_step(c, f64::NAN, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::BadTimeStep,
                ),
                (
                    "infinite dt",
                    fj_controller_step(
                        c,
                        f64::INFINITY,
                        q1.as_ptr(),
                        x1.as_ptr(),
                        r.as_ptr(),
                        u_ptr,
                        n,
                    ),
                    FjStatus::BadTimeStep,
                ),
                (
                    "dt beyond max_dt",
                    fj_controller_step(
                        c,
                        2.0 * max_dt,
                        q1.as_ptr(),
                        x1.as_ptr(),
                        r.as_ptr(),
                        u_ptr,
                        n,
                    ),
                    FjStatus::TimeStepTooLarge,
                ),
                (
                    "NULL handle",
                    fj_controller_step(
                        null_mut(),
                        dt,
                        q1.as_ptr(),
                        x1.as_ptr(),
                        r.as_ptr(),
                        u_ptr,
                        n,
                    ),
                    FjStatus::BadPointer,
                ),
                (
                    "NULL q1",
                    fj_controller_step(c, dt, null(), x1.as_ptr(), r.as_ptr(), u_ptr, n),
                    FjStatus::BadPointer,
                ),
                (
                    "NULL x1",
                    fj_controller_step(c, dt, q1.as_ptr(), null(), r.as_ptr(), u_ptr, n),
                    FjStatus::BadPointer,
                ),
                (
                    "NULL reference",
                    fj_controller_step(c, dt, q1.as_ptr(), x1.as_ptr(), null(), u_ptr, n),
                    FjStatus::BadPointer,
                ),
                (
                    "NULL u",
                    fj_controller_step(c, dt, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), null_mut(), n),
                    FjStatus::BadPointer,
                ),
                (
                    "misaligned q1",
                    fj_controller_step(
                        c,
                        dt,
                        q1.as_ptr().cast::<u8>().add(1).cast(),
                        x1.as_ptr(),
                        r.as_ptr(),
                        u_ptr,
                        n,
                    ),
                    FjStatus::BadPointer,
                ),
                (
                    "u overlapping the reference",
                    fj_controller_step(
                        c,
                        dt,
                        q1.as_ptr(),
                        x1.as_ptr(),
                        r.as_ptr(),
                        r.as_ptr().add(n).cast_mut(),
                        n,
                    ),
                    FjStatus::BadPointer,
                ),
                (
                    "n + 1",
                    fj_controller_step(c, dt, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, n + 1),
                    FjStatus::Length,
                ),
                (
                    "n = 0",
                    fj_controller_step(c, dt, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), u_ptr, 0),
                    FjStatus::Length,
                ),
                (
                    "reset with NaN q1",
                    fj_controller_reset(c, nan_q1.as_ptr(), x1.as_ptr(), r.as_ptr(), n),
                    FjStatus::NonFiniteMeasurement,
                ),
                (
                    "reset with NaN reference",
                    fj_controller_reset(c, q1.as_ptr(), x1.as_ptr(), nan_r.as_ptr(), n),
                    FjStatus::NonFiniteReference,
                ),
                (
                    "reset with NULL x1",
                    fj_controller_reset(c, q1.as_ptr(), null(), r.as_ptr(), n),
                    FjStatus::BadPointer,
                ),
                (
                    "negative kd",
                    {
                        let mut g = before.2.clone();
                        g[FJ_GAIN_KD as usize * n] = -1.0;
                        fj_controller_set_gains(c, g.as_ptr(), 6 * n)
                    },
                    FjStatus::BadGain,
                ),
                (
                    "NaN l2",
                    {
                        let mut g = before.2.clone();
                        g[FJ_GAIN_L2 as usize * n + n - 1] = f64::NAN;
                        fj_controller_set_gains(c, g.as_ptr(), 6 * n)
                    },
                    FjStatus::BadGain,
                ),
                (
                    "gains too short",
                    fj_controller_set_gains(c, before.2.as_ptr(), 6 * n - 1),
                    FjStatus::Length,
                ),
                (
                    "zero torque limit",
                    fj_controller_set_torque_limits(c, vec![0.0; n].as_ptr(), n),
                    FjStatus::BadTorqueLimit,
                ),
                (
                    "NaN torque limit",
                    fj_controller_set_torque_limits(c, vec![f64::NAN; n].as_ptr(), n),
                    FjStatus::BadTorqueLimit,
                ),
            ];
            for (what, got, want) in cases {
                assert_eq!(got, want, "{what}");
                assert!(!last_error().is_empty(), "{what}: no message");
                assert_eq!(snapshot(c, n), before, "{what}: the state changed");
                assert_eq!(u, u_before, "{what}: u was written");
            }

            // Adjacent is not overlapping: u just before and just after the
            // reference in one buffer.
            for u_at in [0, 5 * n] {
                let mut buffer = vec![0.0; 6 * n];
                let r_at = if u_at == 0 { n } else { 0 };
                buffer[r_at..r_at + 5 * n].copy_from_slice(&r);
                let b = buffer.as_mut_ptr();
                let s = fj_controller_step(
                    c,
                    dt,
                    q1.as_ptr(),
                    x1.as_ptr(),
                    b.add(r_at),
                    b.add(u_at),
                    n,
                );
                assert_eq!(s, FjStatus::Ok, "u at {u_at}: {}", last_error());
            }

            // After all of that the controller still steps.
            let s = fj_controller_step(
                c,
                dt,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                n,
            );
            assert_eq!(s, FjStatus::Ok);
            fj_controller_destroy(c);
        }
    }
}

#[test]
fn bad_models_names_and_arguments_are_refused() {
    let mut m = null();
    let name = CString::new("no_such_arm").expect("no NUL");
    // SAFETY (every call below): valid or deliberately NULL pointers.
    unsafe {
        assert_eq!(fj_model_find(name.as_ptr(), &mut m), FjStatus::UnknownModel);
        assert!(m.is_null());
        assert!(
            last_error().contains("no compiled-in model"),
            "{}",
            last_error()
        );
        assert_eq!(fj_model_find(null(), &mut m), FjStatus::BadPointer);
        assert_eq!(
            fj_model_find(name.as_ptr(), null_mut()),
            FjStatus::BadPointer
        );
        // A pointer that is not a model is refused without being read.
        let fake = &m as *const *const FjModel as *const FjModel;
        assert_eq!(fj_model_joints(fake), 0);
        assert!(fj_model_name(fake).is_null());
        let mut c = null_mut();
        assert_eq!(
            fj_controller_create(fake, null(), 0, &mut c),
            FjStatus::BadPointer
        );
        assert_eq!(
            fj_controller_create(null(), null(), 0, &mut c),
            FjStatus::BadPointer
        );
        assert!(c.is_null());

        let m = fj_model_at(0);
        let n = fj_model_joints(m);
        let mut out = vec![0.0; 6 * n];
        assert_eq!(
            fj_model_constant(m, 99, out.as_mut_ptr(), n),
            FjStatus::BadArgument
        );
        assert_eq!(
            fj_model_constant(m, FJ_CONST_STIFFNESS, out.as_mut_ptr(), n + 1),
            FjStatus::Length
        );
        assert_eq!(
            fj_model_constant(m, FJ_CONST_STIFFNESS, null_mut(), n),
            FjStatus::BadPointer
        );
        assert_eq!(
            fj_model_reference(m, f64::NAN, out.as_mut_ptr(), 5 * n),
            FjStatus::BadArgument
        );
        assert_eq!(
            fj_controller_create(m, out.as_ptr(), 5 * n, &mut c),
            FjStatus::Length
        );
        assert_eq!(
            fj_controller_create(m, vec![-1.0; 6 * n].as_ptr(), 6 * n, &mut c),
            FjStatus::BadGain
        );
        assert!(c.is_null());

        // Destroying NULL is a no-op; the messages are static.
        fj_controller_destroy(null_mut());
        fj_plant_destroy(null_mut());
        for status in 0..=16 {
            assert!(!CStr::from_ptr(fj_status_message(status)).is_empty());
        }
    }
}

#[test]
fn gains_and_limits_round_trip() {
    for i in 0..fj_model_count() {
        let m = fj_model_at(i);
        let n = fj_model_joints(m);
        let mut c = null_mut();
        // SAFETY (every call below): a live handle and buffers of the
        // lengths given.
        unsafe {
            let mut defaults = vec![0.0; 6 * n];
            assert_eq!(
                fj_model_constant(m, FJ_CONST_DEFAULT_GAINS, defaults.as_mut_ptr(), 6 * n),
                FjStatus::Ok
            );
            let doubled: Vec<f64> = defaults.iter().map(|g| 2.0 * g).collect();
            assert_eq!(
                fj_controller_create(m, doubled.as_ptr(), 6 * n, &mut c),
                FjStatus::Ok
            );
            let (_, _, g, l, has) = snapshot(c, n);
            assert_eq!(g, doubled);
            let mut model_limits = vec![0.0; n];
            let s = fj_model_constant(m, FJ_CONST_TORQUE_LIMITS, model_limits.as_mut_ptr(), n);
            match s {
                FjStatus::Ok => assert!(has && l == model_limits),
                FjStatus::NotAvailable => assert!(!has),
                other => panic!("torque limits: {other:?}"),
            }
            let limits: Vec<f64> = (0..n).map(|j| 10.0 + j as f64).collect();
            assert_eq!(
                fj_controller_set_torque_limits(c, limits.as_ptr(), n),
                FjStatus::Ok
            );
            assert_eq!(snapshot(c, n).3, limits);
            assert_eq!(fj_controller_set_torque_limits(c, null(), 0), FjStatus::Ok);
            assert!(!snapshot(c, n).4);
            assert_eq!(
                fj_controller_set_gains(c, defaults.as_ptr(), 6 * n),
                FjStatus::Ok
            );
            assert_eq!(snapshot(c, n).2, defaults);
            fj_controller_destroy(c);
        }
    }
}

#[test]
fn step_allocates_nothing() {
    for i in 0..fj_model_count() {
        let m = fj_model_at(i);
        let n = fj_model_joints(m);
        let (mut c, mut p) = (null_mut(), null_mut());
        // SAFETY (every call below): live handles and buffers of the
        // lengths given.
        unsafe {
            assert_eq!(fj_controller_create(m, null(), 0, &mut c), FjStatus::Ok);
            assert_eq!(fj_plant_create(m, &mut p), FjStatus::Ok);
            let (mut q1, mut x1, mut r, mut u) =
                (vec![0.0; n], vec![0.0; n], vec![0.0; 5 * n], vec![0.0; n]);
            let mut max_dt = 0.0;
            assert_eq!(fj_controller_max_dt(c, &mut max_dt), FjStatus::Ok);
            let dt = (max_dt / 2.0).min(1e-4);
            assert_eq!(
                fj_plant_state(
                    p,
                    q1.as_mut_ptr(),
                    null_mut(),
                    x1.as_mut_ptr(),
                    null_mut(),
                    n
                ),
                FjStatus::Ok
            );
            assert_eq!(
                fj_model_reference(m, 0.0, r.as_mut_ptr(), 5 * n),
                FjStatus::Ok
            );
            assert_eq!(
                fj_controller_reset(c, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), n),
                FjStatus::Ok
            );
            let before = allocations();
            for k in 0..500 {
                let t = k as f64 * dt;
                assert_eq!(
                    fj_plant_state(
                        p,
                        q1.as_mut_ptr(),
                        null_mut(),
                        x1.as_mut_ptr(),
                        null_mut(),
                        n
                    ),
                    FjStatus::Ok
                );
                assert_eq!(
                    fj_model_reference(m, t, r.as_mut_ptr(), 5 * n),
                    FjStatus::Ok
                );
                let s = fj_controller_step(
                    c,
                    dt,
                    q1.as_ptr(),
                    x1.as_ptr(),
                    r.as_ptr(),
                    u.as_mut_ptr(),
                    n,
                );
                assert_eq!(s, FjStatus::Ok);
                assert_eq!(fj_plant_step(p, dt, 2, u.as_ptr(), n), FjStatus::Ok);
            }
            assert_eq!(
                allocations() - before,
                0,
                "model {i}: allocations in the ideal loop"
            );
            // With a real drive on both sides (a delay of one and a half
            // periods, friction, prediction and feed-forward on): still
            // nothing.
            let coulomb = vec![0.2; n];
            assert_eq!(
                fj_plant_set_drive(p, 1.5, coulomb.as_ptr(), null(), coulomb.as_ptr(), n, 1e-3),
                FjStatus::Ok
            );
            assert_eq!(
                fj_controller_set_drive(
                    c,
                    1.5,
                    0.0,
                    coulomb.as_ptr(),
                    null(),
                    coulomb.as_ptr(),
                    n,
                    1e-3
                ),
                FjStatus::Ok
            );
            assert_eq!(fj_controller_set_compensation(c, true, true), FjStatus::Ok);
            let before = allocations();
            for k in 500..700 {
                let t = k as f64 * dt;
                let read = fj_plant_state(
                    p,
                    q1.as_mut_ptr(),
                    null_mut(),
                    x1.as_mut_ptr(),
                    null_mut(),
                    n,
                );
                assert_eq!(read, FjStatus::Ok);
                assert_eq!(
                    fj_model_reference(m, t, r.as_mut_ptr(), 5 * n),
                    FjStatus::Ok
                );
                let s = fj_controller_step(
                    c,
                    dt,
                    q1.as_ptr(),
                    x1.as_ptr(),
                    r.as_ptr(),
                    u.as_mut_ptr(),
                    n,
                );
                assert_eq!(s, FjStatus::Ok, "{}", last_error());
                assert_eq!(fj_plant_step(p, dt, 2, u.as_ptr(), n), FjStatus::Ok);
            }
            // An error path allocates nothing either (static messages).
            let s = fj_controller_step(
                c,
                f64::NAN,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                n,
            );
            assert_eq!(s, FjStatus::BadTimeStep);
            assert_eq!(
                allocations() - before,
                0,
                "model {i}: allocations in the loop"
            );
            // The counter does see allocations.
            let boxed = std::hint::black_box(Box::new(1.0));
            assert!(allocations() > before);
            drop(boxed);
            fj_plant_destroy(p);
            fj_controller_destroy(c);
        }
    }
}

#[test]
fn plant_refuses_bad_input_and_keeps_its_state() {
    for i in 0..fj_model_count() {
        let m = fj_model_at(i);
        let n = fj_model_joints(m);
        let mut p = null_mut();
        // SAFETY (every call below): a live handle and buffers of the
        // lengths given, or NULL on purpose.
        unsafe {
            assert_eq!(fj_plant_create(m, &mut p), FjStatus::Ok);
            let state = |p| {
                let mut s = vec![0.0; 4 * n];
                let b = s.as_mut_ptr();
                assert_eq!(
                    fj_plant_state(p, b, b.add(n), b.add(2 * n), b.add(3 * n), n),
                    FjStatus::Ok
                );
                s
            };
            let start = state(p);
            let mut q1 = vec![0.0; n];
            assert_eq!(
                fj_model_constant(m, FJ_CONST_INITIAL_Q1, q1.as_mut_ptr(), n),
                FjStatus::Ok
            );
            assert_eq!(&start[..n], &q1[..]);
            let u = vec![0.0; n];
            assert_eq!(
                fj_plant_step(p, f64::NAN, 1, u.as_ptr(), n),
                FjStatus::BadTimeStep
            );
            assert_eq!(
                fj_plant_step(p, 1e-3, 0, u.as_ptr(), n),
                FjStatus::BadTimeStep
            );
            assert_eq!(
                fj_plant_step(p, 1e-3, 1, vec![f64::NAN; n].as_ptr(), n),
                FjStatus::BadArgument
            );
            assert_eq!(fj_plant_step(p, 1e-3, 1, null(), n), FjStatus::BadPointer);
            assert_eq!(
                fj_plant_step(p, 1e-3, 1, u.as_ptr(), n + 1),
                FjStatus::Length
            );
            let nan = vec![f64::NAN; n];
            assert_eq!(
                fj_plant_set_state(p, nan.as_ptr(), u.as_ptr(), u.as_ptr(), u.as_ptr(), n),
                FjStatus::BadArgument
            );
            let mut buffer = vec![0.0; n];
            let b = buffer.as_mut_ptr();
            assert_eq!(
                fj_plant_state(p, b, b, null_mut(), null_mut(), n),
                FjStatus::BadPointer
            );
            assert_eq!(state(p), start);
            assert_eq!(fj_plant_step(p, 1e-3, 4, u.as_ptr(), n), FjStatus::Ok);
            assert_ne!(state(p), start);
            fj_plant_destroy(p);
        }
    }
}

/// The controller's drive as `fj_controller_drive` reads it back: the
/// delays, the friction (3·n) and the regularisation velocity.
fn drive_of(c: *const FjController, n: usize) -> (f64, f64, Vec<f64>, f64) {
    let (mut delay, mut meas, mut velocity) = (0.0, 0.0, 0.0);
    let mut friction = vec![0.0; 3 * n];
    let f = friction.as_mut_ptr();
    // SAFETY: a live handle and buffers of the lengths given.
    let s = unsafe {
        fj_controller_drive(
            c,
            &mut delay,
            &mut meas,
            f,
            f.add(n),
            f.add(2 * n),
            n,
            &mut velocity,
        )
    };
    assert_eq!(s, FjStatus::Ok, "{}", last_error());
    (delay, meas, friction, velocity)
}

#[test]
fn bad_drives_give_their_status_and_change_nothing() {
    for i in 0..fj_model_count() {
        let m = fj_model_at(i);
        let n = fj_model_joints(m);
        let (mut c, mut p) = (null_mut(), null_mut());
        // SAFETY (every call below): live handles and buffers of the
        // lengths given; NULLs, wrong lengths and bad values on purpose.
        unsafe {
            assert_eq!(fj_controller_create(m, null(), 0, &mut c), FjStatus::Ok);
            assert_eq!(fj_plant_create(m, &mut p), FjStatus::Ok);
            // A new controller's drive is ideal, its compensation the default.
            assert_eq!(drive_of(c, n), (0.0, 0.0, vec![0.0; 3 * n], 1e-3));
            let (mut predict, mut feedforward) = (false, false);
            assert_eq!(
                fj_controller_compensation(c, &mut predict, &mut feedforward),
                FjStatus::Ok
            );
            assert!(predict && feedforward);

            let coulomb: Vec<f64> = (0..n).map(|j| 0.1 * (j + 1) as f64).collect();
            let viscous = vec![0.05; n];
            let s = fj_controller_set_drive(
                c,
                1.5,
                0.5,
                coulomb.as_ptr(),
                null(),
                viscous.as_ptr(),
                n,
                2e-3,
            );
            assert_eq!(s, FjStatus::Ok, "{}", last_error());
            let set = drive_of(c, n);
            assert_eq!(
                set,
                (
                    1.5,
                    0.5,
                    [&coulomb[..], &vec![0.0; n], &viscous].concat(),
                    2e-3
                )
            );
            let before = snapshot(c, n);
            let negative = vec![-0.1; n];
            let nan = vec![f64::NAN; n];
            let bad: [(f64, f64, *const f64, *const f64, f64, &str); 9] = [
                (f64::NAN, 0.0, null(), null(), 1e-3, "delay"),
                (-1.0, 0.0, null(), null(), 1e-3, "delay"),
                (
                    0.0,
                    f64::INFINITY,
                    null(),
                    null(),
                    1e-3,
                    "measurement_delay",
                ),
                (9.0, 0.0, null(), null(), 1e-3, "FJ_MAX_DELAY"),
                (4.0, 4.5, null(), null(), 1e-3, "FJ_MAX_DELAY"),
                (1.0, 0.0, negative.as_ptr(), null(), 1e-3, "motor_coulomb"),
                (1.0, 0.0, null(), nan.as_ptr(), 1e-3, "link_coulomb"),
                (1.0, 0.0, null(), null(), 0.0, "friction_velocity"),
                (1.0, 0.0, null(), null(), f64::NAN, "friction_velocity"),
            ];
            for (delay, meas, mc, lc, fv, what) in bad {
                let s = fj_controller_set_drive(c, delay, meas, mc, lc, null(), n, fv);
                assert_eq!(s, FjStatus::BadDrive, "{what}");
                assert!(last_error().contains(what), "{what}: {}", last_error());
                assert_eq!(drive_of(c, n), set, "{what}");
            }
            let s = fj_controller_set_drive(c, 1.0, 0.0, null(), null(), null(), n + 1, 1e-3);
            assert_eq!(s, FjStatus::Length);
            let s = fj_controller_set_drive(null_mut(), 1.0, 0.0, null(), null(), null(), n, 1e-3);
            assert_eq!(s, FjStatus::BadPointer);
            let misaligned = (coulomb.as_ptr() as *const u8).add(1) as *const f64;
            let s = fj_controller_set_drive(c, 1.0, 0.0, misaligned, null(), null(), n, 1e-3);
            assert_eq!(s, FjStatus::BadPointer);
            assert_eq!(drive_of(c, n), set);
            assert_eq!(snapshot(c, n), before);
            // Reading back: NULL outputs are skipped, overlapping ones refused.
            let mut buffer = vec![0.0; n];
            let b = buffer.as_mut_ptr();
            let s = fj_controller_drive(c, null_mut(), null_mut(), b, b, null_mut(), n, null_mut());
            assert_eq!(s, FjStatus::BadPointer);
            let s = fj_controller_drive(
                c,
                null_mut(),
                null_mut(),
                null_mut(),
                null_mut(),
                b,
                n,
                null_mut(),
            );
            assert_eq!(s, FjStatus::Ok);
            assert_eq!(buffer, viscous);
            assert_eq!(
                fj_controller_drive(
                    c,
                    null_mut(),
                    null_mut(),
                    b,
                    null_mut(),
                    null_mut(),
                    n + 1,
                    null_mut()
                ),
                FjStatus::Length
            );
            assert_eq!(fj_controller_set_compensation(c, false, true), FjStatus::Ok);
            assert_eq!(
                fj_controller_compensation(c, &mut predict, &mut feedforward),
                FjStatus::Ok
            );
            assert!(!predict && feedforward);
            assert_eq!(
                fj_controller_compensation(c, null_mut(), &mut feedforward),
                FjStatus::BadPointer
            );
            assert_eq!(
                fj_controller_set_compensation(null_mut(), true, true),
                FjStatus::BadPointer
            );

            // The plant: the same checks, its delay at most FJ_MAX_DELAY.
            let state = |p| {
                let mut s = vec![0.0; 4 * n];
                let b = s.as_mut_ptr();
                assert_eq!(
                    fj_plant_state(p, b, b.add(n), b.add(2 * n), b.add(3 * n), n),
                    FjStatus::Ok
                );
                s
            };
            let start = state(p);
            for (delay, mc, fv) in [
                (f64::NAN, null(), 1e-3),
                (-0.5, null(), 1e-3),
                (f64::from(FJ_MAX_DELAY) + 0.5, null(), 1e-3),
                (1.0, negative.as_ptr(), 1e-3),
                (1.0, null(), -1.0),
            ] {
                let s = fj_plant_set_drive(p, delay, mc, null(), null(), n, fv);
                assert_eq!(s, FjStatus::BadDrive, "delay {delay}");
                assert!(!last_error().is_empty());
            }
            assert_eq!(
                fj_plant_set_drive(p, 1.0, null(), null(), null(), n + 1, 1e-3),
                FjStatus::Length
            );
            assert_eq!(
                fj_plant_set_drive(null_mut(), 1.0, null(), null(), null(), n, 1e-3),
                FjStatus::BadPointer
            );
            assert_eq!(state(p), start);
            // Still an ideal plant: a step under u moves it as it did before.
            let u = vec![0.1; n];
            let mut ideal = null_mut();
            assert_eq!(fj_plant_create(m, &mut ideal), FjStatus::Ok);
            assert_eq!(fj_plant_step(p, 1e-3, 2, u.as_ptr(), n), FjStatus::Ok);
            assert_eq!(fj_plant_step(ideal, 1e-3, 2, u.as_ptr(), n), FjStatus::Ok);
            assert_eq!(state(p), state(ideal));
            assert_eq!(
                fj_plant_set_drive(
                    p,
                    f64::from(FJ_MAX_DELAY),
                    coulomb.as_ptr(),
                    null(),
                    null(),
                    n,
                    1e-3
                ),
                FjStatus::Ok
            );
            for status in [FjStatus::BadDrive, FjStatus::PredictionFailed] {
                let text = CStr::from_ptr(fj_status_message(status as i32));
                assert_ne!(text.to_str(), Ok("unknown status"));
            }
            fj_plant_destroy(ideal);
            fj_plant_destroy(p);
            fj_controller_destroy(c);
        }
    }
}

/// What the controller of a [`closed_loop`] is told of the drive.
#[derive(Clone, Copy, Debug)]
enum Told {
    /// Nothing: an ideal drive.
    Nothing,
    /// The plant's delay, with prediction on or off.
    Delay { predict: bool },
}

/// Max over the run's second half of |e1| (the norm over joints, as
/// fjsim's summary), for `model`'s scenario over `duration` s at `rate`
/// Hz: the plant has an actuation delay of `delay` periods, the controller
/// is `told`. `None` when the plant or the controller fails.
fn closed_loop(model: &str, rate: f64, duration: f64, delay: f64, told: Told) -> Option<f64> {
    let m = find(model);
    let n = fj_model_joints(m);
    let (mut c, mut p) = (null_mut(), null_mut());
    let dt = 1.0 / rate;
    let steps = (duration * rate).round() as usize;
    let (mut q1, mut x1, mut r, mut u) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; 5 * n], vec![0.0; n]);
    let mut worst: f64 = 0.0;
    // SAFETY (every call below): live handles and buffers of the lengths
    // given.
    unsafe {
        assert_eq!(fj_controller_create(m, null(), 0, &mut c), FjStatus::Ok);
        assert_eq!(fj_plant_create(m, &mut p), FjStatus::Ok);
        let s = fj_plant_set_drive(p, delay, null(), null(), null(), n, 1e-3);
        assert_eq!(s, FjStatus::Ok);
        if let Told::Delay { predict } = told {
            let s = fj_controller_set_drive(c, delay, 0.0, null(), null(), null(), n, 1e-3);
            assert_eq!(s, FjStatus::Ok);
            assert_eq!(
                fj_controller_set_compensation(c, predict, false),
                FjStatus::Ok
            );
        }
        let mut ok = true;
        for k in 0..=steps {
            let t = k as f64 * dt;
            let read = fj_plant_state(
                p,
                q1.as_mut_ptr(),
                null_mut(),
                x1.as_mut_ptr(),
                null_mut(),
                n,
            );
            assert_eq!(read, FjStatus::Ok);
            assert_eq!(
                fj_model_reference(m, t, r.as_mut_ptr(), 5 * n),
                FjStatus::Ok
            );
            if t >= duration / 2.0 {
                let e: f64 = (0..n).map(|j| (q1[j] - r[j]).powi(2)).sum::<f64>().sqrt();
                worst = worst.max(e);
            }
            if k == 0 {
                let s = fj_controller_reset(c, q1.as_ptr(), x1.as_ptr(), r.as_ptr(), n);
                assert_eq!(s, FjStatus::Ok);
            }
            if k == steps {
                break;
            }
            let s = fj_controller_step(
                c,
                dt,
                q1.as_ptr(),
                x1.as_ptr(),
                r.as_ptr(),
                u.as_mut_ptr(),
                n,
            );
            if s != FjStatus::Ok || fj_plant_step(p, dt, 10, u.as_ptr(), n) != FjStatus::Ok {
                ok = false;
                break;
            }
        }
        fj_plant_destroy(p);
        fj_controller_destroy(c);
        ok.then_some(worst)
    }
}

/// A one-period actuation delay at 1 kHz, the plant's and the loop's
/// (`fj_plant_set_drive`): the Panda's controller told nothing of it
/// oscillates (fjsim: 0.42 rad over the second half), one told of it that
/// predicts over it tracks as well as without a delay; two_link's diverges
/// told nothing and tracks predicting.
#[test]
fn a_controller_that_predicts_over_the_plants_delay_tracks() {
    let nothing = closed_loop("panda", 1000.0, 10.0, 1.0, Told::Nothing);
    let observer = closed_loop("panda", 1000.0, 10.0, 1.0, Told::Delay { predict: false });
    let predict = closed_loop("panda", 1000.0, 10.0, 1.0, Told::Delay { predict: true });
    let ideal = closed_loop("panda", 1000.0, 10.0, 0.0, Told::Nothing);
    eprintln!(
        "panda, 1 kHz, delay 1: told nothing {nothing:?}, no prediction {observer:?}, \
         predicting {predict:?}; no delay {ideal:?}"
    );
    assert!(nothing.is_some_and(|e| e > 0.1), "{nothing:?}");
    assert!(observer.is_some_and(|e| e > 0.1), "{observer:?}");
    let (predict, ideal) = (predict.expect("tracks"), ideal.expect("tracks"));
    assert!(
        predict < 2e-5 && predict < 3.0 * ideal,
        "{predict} against {ideal}"
    );

    let nothing = closed_loop("two_link", 1000.0, 10.0, 1.0, Told::Nothing);
    let predict = closed_loop("two_link", 1000.0, 10.0, 1.0, Told::Delay { predict: true });
    eprintln!("two_link, 1 kHz, delay 1: told nothing {nothing:?}, predicting {predict:?}");
    assert_eq!(nothing, None, "two_link told nothing of the delay diverges");
    assert!(predict.is_some_and(|e| e < 1e-5), "{predict:?}");
}
