//! The f64 control path allocates nothing: a counting global allocator
//! (wrapping `System`) sees no allocation during 1000 `Controller::step`s
//! or 1000 `m::control` calls, for every model, after a warm-up. A positive
//! control shows the counter sees an allocation when one happens.
//!
//! The count is per thread (a `const`-initialised thread-local `Cell`,
//! which needs no lazy initialisation or destructor, so reading it inside
//! the allocator cannot allocate), so tests running in parallel on other
//! threads do not disturb each other's counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use fjctrl::{ArmModel, Controller, LawInputs};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call unchanged to `System`; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (alloc, alloc_zeroed, realloc) made on this thread so far.
fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// The number of allocations `f` makes on this thread.
fn count<R>(f: impl FnOnce() -> R) -> (u64, R) {
    let before = allocations();
    let r = f();
    let after = allocations();
    (after - before, r)
}

const STEPS: usize = 1000;
const DT: f64 = 1e-3;

#[test]
fn counter_sees_allocations() {
    let (n, v) = count(|| {
        let mut v: Vec<u64> = Vec::with_capacity(4);
        v.extend(0..100); // grows: at least one realloc too
        black_box(v)
    });
    assert!(n >= 2, "the counter missed allocations: {n}");
    assert_eq!(v.len(), 100);
    let (n, b) = count(|| black_box(Box::new([0u8; 64])));
    assert_eq!(n, 1, "one Box, one allocation");
    drop(b);
    let (n, ()) = count(|| ());
    assert_eq!(n, 0, "nothing done, nothing counted");
}

/// 1000 controller steps along the model's scenario reference (measured q1
/// a little off the reference, x1 near q1), after a warm-up of 10 steps;
/// and 1000 `control` calls. Returns the allocation counts.
fn measure<M: ArmModel<N>, const N: usize>(
    scenario: &fjctrl::Scenario<N>,
    control: fn(&LawInputs<f64, N>, &fjctrl::Gains<f64, N>) -> fjctrl::ControlOutput<f64, N>,
) -> (u64, u64) {
    let reference = scenario.reference;
    let measure_at = |k: usize| {
        let t = k as f64 * DT;
        let r = reference.sample(t);
        let q1: [f64; N] = std::array::from_fn(|i| r.q1d[i] + 0.1 * (3.0 * t + i as f64).sin());
        let x1: [f64; N] = std::array::from_fn(|i| q1[i] + 0.01 * (5.0 * t).cos());
        (q1, x1, r)
    };
    let mut ctrl = Controller::<M, N>::with_default_gains();
    let (q1, x1, r) = measure_at(0);
    ctrl.reset(&q1, &x1, &r).expect("reset");
    for k in 1..=10 {
        let (q1, x1, r) = measure_at(k);
        ctrl.step(DT, &q1, &x1, &r).expect("warm-up step");
    }
    let (steps, ok) = count(|| {
        let mut ok = 0usize;
        for k in 11..11 + STEPS {
            let (q1, x1, r) = measure_at(k);
            if black_box(ctrl.step(DT, black_box(&q1), black_box(&x1), &r)).is_ok() {
                ok += 1;
            }
        }
        ok
    });
    assert_eq!(ok, STEPS, "{}: every step must succeed", M::NAME);

    // Saturated steps (every joint clipped: the path that moves ṗ2 by J⁻¹Δu − v)
    // and refused steps (NaN measurement, dt too large).
    let mut limited = ctrl;
    limited.torque_limits = Some([1e-3; N]);
    let (saturated, ok) = count(|| {
        let mut ok = 0usize;
        for k in 11..11 + STEPS {
            let (q1, x1, r) = measure_at(k);
            if black_box(limited.step(DT, black_box(&q1), black_box(&x1), &r)).is_ok() {
                ok += 1;
            }
            let mut bad = q1;
            bad[0] = f64::NAN;
            assert!(limited.step(DT, &bad, &x1, &r).is_err());
            assert!(limited.step(1e3, &q1, &x1, &r).is_err());
        }
        ok
    });
    assert_eq!(ok, STEPS, "{}: every saturated step must succeed", M::NAME);
    assert_eq!(
        saturated,
        0,
        "{}: saturated or refused steps allocated {saturated} times",
        M::NAME
    );

    let gains = M::DEFAULT_GAINS;
    let inputs: Vec<LawInputs<f64, N>> = (0..STEPS)
        .map(|k| {
            let (q1, x1, r) = measure_at(k);
            LawInputs::new(q1, x1, ctrl.p1, ctrl.p2, r)
        })
        .collect();
    black_box(control(&inputs[0], &gains));
    let (calls, sum) = count(|| {
        let mut sum = 0.0;
        for x in &inputs {
            sum += black_box(control(black_box(x), &gains)).u[0];
        }
        sum
    });
    assert!(sum.is_finite());
    (steps, calls)
}

macro_rules! alloc_test {
    ($m:ident) => {
        #[test]
        fn $m() {
            use fjctrl::models::$m as m;
            let (steps, calls) = super::measure::<m::Model, { m::N }>(&m::SCENARIO, m::control);
            assert_eq!(
                steps,
                0,
                "{}: Controller::step allocated {steps} times in {} steps",
                m::NAME,
                super::STEPS
            );
            assert_eq!(
                calls,
                0,
                "{}: control allocated {calls} times in {} calls",
                m::NAME,
                super::STEPS
            );
        }
    };
}

mod no_allocation {
    fjctrl::for_each_model!(alloc_test);
}

/// The run-time layer adds no allocation: 1000 `fjctrl::dynamic` steps of
/// every compiled-in arm (slices in and out, as the C ABI, the Python
/// module and the simulator call it), after the controller is made and
/// warmed up, allocate nothing; nor do its `reference`, `control`,
/// `inertia`, `coriolis` and `gravity`.
#[test]
fn dynamic_steps_allocate_nothing() {
    use fjcore::{ControlOutput, LawInputs, ReferenceSample};
    for arm in fjctrl::dynamic::arms() {
        let n = arm.joints();
        let mut ctrl = arm.controller(None).expect("the model's gains");
        let mut r = ReferenceSample::<f64>::default().map(|_| vec![0.0; n]);
        let (mut q1, mut x1, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut out = ControlOutput::<Vec<f64>>::default().map(|_| vec![0.0; n]);
        let mut d = vec![0.0; n * n];
        let measure =
            |k: usize, r: &mut ReferenceSample<Vec<f64>>, q1: &mut [f64], x1: &mut [f64]| {
                let t = k as f64 * DT;
                arm.reference(t, &mut r.as_mut()).expect("n entries");
                for i in 0..n {
                    q1[i] = r.q1d[i] + 0.1 * (3.0 * t + i as f64).sin();
                    x1[i] = q1[i] + 0.01 * (5.0 * t).cos();
                }
            };
        measure(0, &mut r, &mut q1, &mut x1);
        ctrl.reset(&q1, &x1, &r.as_ref()).expect("reset");
        for k in 1..=10 {
            measure(k, &mut r, &mut q1, &mut x1);
            ctrl.step(DT, &q1, &x1, &r.as_ref(), &mut u)
                .expect("warm-up step");
        }
        let (allocs, ok) = count(|| {
            let mut ok = 0usize;
            for k in 11..11 + STEPS {
                measure(k, &mut r, &mut q1, &mut x1);
                ok += usize::from(ctrl.step(DT, &q1, &x1, &r.as_ref(), &mut u).is_ok());
                let (p1, p2) = ctrl.observer_states();
                let x = LawInputs::new(&q1[..], &x1[..], p1, p2, r.as_ref());
                ok += usize::from(arm.control(&x, &ctrl.gains(), &mut out.as_mut()).is_ok());
                ok += usize::from(arm.inertia(&q1, &mut d).is_ok());
                ok += usize::from(arm.coriolis(&q1, &x1, &mut d).is_ok());
                ok += usize::from(arm.gravity(&q1, &mut u).is_ok());
            }
            ok
        });
        assert_eq!(ok, 5 * STEPS, "{}: every call must succeed", arm.name());
        assert_eq!(
            allocs,
            0,
            "{}: fjctrl::dynamic allocated {allocs} times",
            arm.name()
        );
    }
}
