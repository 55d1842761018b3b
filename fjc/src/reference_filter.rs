//! Reference filters behind the opaque handle: streamed set-points, which
//! arrive irregularly and step, turned into the C⁴ reference the control
//! law needs, within per-joint velocity, acceleration and jerk limits
//! ([`fjctrl::reference_filter`]), sampled in the layout
//! [`fj_controller_step`] takes.
//!
//! The handle owns the filter's plain-data state — one
//! [`FilterTiming`] and one [`JointFilterState`] per joint, allocated once
//! at [`fj_reference_filter_create`] — and runs
//! [`ReferenceFilterSlices`] over it: a set-point re-plans in place and a
//! sample reads it, neither allocating.

use core::ffi::CStr;

use fjctrl::reference_filter::{
    DEFAULT_MAX_DURATION, DEFAULT_MIN_DURATION, FilterError, FilterTiming, JointFilterState,
    JointLimits, ReferenceFilterSlices,
};

use crate::FJ_REFERENCE_DERIVATIVES;
use crate::slices::{free_handle, input, output, write_reference};
use crate::status::{
    Failure, FjStatus, bad_pointer, detailed, guard, guard_value, length, set_last_error,
};
// In scope for the documentation's links.
#[cfg(doc)]
use crate::{fj_controller_reset, fj_controller_step, fj_last_error};

/// The shortest segment a filter plans by default, s: how much it smooths
/// at least (`fjctrl::reference_filter::DEFAULT_MIN_DURATION`).
pub const FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION: f64 = 0.05;

/// The longest segment a filter plans by default, s
/// (`fjctrl::reference_filter::DEFAULT_MAX_DURATION`).
pub const FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION: f64 = 60.0;

// cbindgen writes the literals above into the header; these keep them the
// filter's own defaults.
const _: () = assert!(FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION == DEFAULT_MIN_DURATION);
const _: () = assert!(FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION == DEFAULT_MAX_DURATION);

/// A reference filter of N joints: set-points in, the reference q1d with
/// its first four derivatives out. Made by [`fj_reference_filter_create`],
/// freed by [`fj_reference_filter_destroy`]. Sampling only reads it (any
/// number of threads may sample at once); a set-point changes it, so a
/// caller that takes set-points on one thread and samples on another
/// holds a lock across both calls.
pub struct FjReferenceFilter {
    timing: FilterTiming,
    joints: Box<[JointFilterState]>,
}

impl FjReferenceFilter {
    /// The filter over this handle's state, to re-plan.
    fn slices(&mut self) -> ReferenceFilterSlices<'_> {
        ReferenceFilterSlices::attach(&mut self.timing, &mut self.joints)
    }
}

/// The status of a refusal by the filter, and its message when a static
/// one must do (the calls of the control loop allocate nothing, so they
/// cannot name the joint or the time).
fn filter_status(e: &FilterError) -> (FjStatus, &'static CStr) {
    match e {
        FilterError::Limit { .. } => (
            FjStatus::BadArgument,
            c"a velocity, acceleration or jerk limit is not a finite number > 0",
        ),
        FilterError::Durations { .. } => (
            FjStatus::BadArgument,
            c"the segment durations are not finite 0 < min_duration <= max_duration <= 2^20 * min_duration",
        ),
        FilterError::NotFinite { field: "start", .. } => (
            FjStatus::NonFiniteReference,
            c"a start position of the reference filter is NaN or infinite",
        ),
        FilterError::NotFinite { .. } => (
            FjStatus::NonFiniteReference,
            c"a set-point's target is NaN or infinite",
        ),
        FilterError::TimeNotFinite => (
            FjStatus::BadArgument,
            c"the set-point's time t is NaN or infinite",
        ),
        FilterError::TimeBackwards { .. } => (
            FjStatus::TimesNotIncreasing,
            c"the set-point's time t is before the last set-point's",
        ),
        FilterError::Length { .. } => (
            FjStatus::Length,
            c"an array's length is not the filter's joint count",
        ),
        FilterError::Overflow { .. } => (
            FjStatus::BadArgument,
            c"the segment to the set-point's target overflows: the target is too far away",
        ),
    }
}

/// The refusal of a set-up call, whose message is the error's text (it
/// names the joint and the field).
fn create_failure(e: FilterError) -> Failure {
    let (status, fallback) = filter_status(&e);
    detailed(status, &e.to_string(), fallback)
}

/// The refusal of a control-loop call: a static message.
fn loop_failure(e: FilterError) -> Failure {
    let (status, message) = filter_status(&e);
    Failure::new(status, message)
}

const NULL_HANDLE: Failure = bad_pointer(c"the reference filter handle is NULL or misaligned");

/// `f` of the handle behind `ptr`, or `fallback` with the last error set
/// when the pointer is refused (the getters that return a value).
///
/// # Safety
/// `ptr` is NULL or a live handle from [`fj_reference_filter_create`].
unsafe fn read<T>(
    ptr: *const FjReferenceFilter,
    fallback: T,
    f: impl FnOnce(&FjReferenceFilter) -> T,
) -> T {
    if ptr.is_null() || !ptr.is_aligned() {
        set_last_error(NULL_HANDLE.message);
        return fallback;
    }
    // SAFETY: non-null and aligned (checked above); a live handle by the
    // caller's contract, only read here.
    f(unsafe { &*ptr })
}

/// Makes a filter of `joints` joints at rest at `start[i]` (rad), which it
/// holds until the first set-point, and writes the handle to `*out`
/// (unchanged on error). Joint i keeps |q̇1d| ≤ `velocity_limits[i]`
/// (rad/s), |q̈1d| ≤ `acceleration_limits[i]` (rad/s²) and |q1d⁽³⁾| ≤
/// `jerk_limits[i]` (rad/s³); each set-point is reached by a segment of
/// `min_duration` to `max_duration` seconds
/// (`FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION`, 0.05 s, and
/// `FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION`, 60 s, are the defaults):
/// the shortest duration is how much the filter smooths at least.
///
/// `FJ_STATUS_BAD_ARGUMENT` for joints = 0, a limit that is not a finite
/// number > 0, or durations not `0 < min ≤ max ≤ 2^20·min`;
/// `FJ_STATUS_NON_FINITE_REFERENCE` for a NaN or infinite start —
/// [`fj_last_error`] names the joint and the field —;
/// `FJ_STATUS_BAD_POINTER` for a NULL or misaligned array or `out`;
/// `FJ_STATUS_LENGTH` for a joint count whose state does not fit in
/// memory. Allocates (the state, once): call it at set-up, not in the
/// control loop.
///
/// # Safety
/// `start` and the three limit arrays are NULL or readable for `joints`
/// doubles each; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_create(
    joints: usize,
    start: *const f64,
    velocity_limits: *const f64,
    acceleration_limits: *const f64,
    jerk_limits: *const f64,
    min_duration: f64,
    max_duration: f64,
    out: *mut *mut FjReferenceFilter,
) -> FjStatus {
    guard(|| {
        if out.is_null() || !out.is_aligned() {
            return Err(bad_pointer(c"the output pointer is NULL or misaligned"));
        }
        if joints == 0 {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"joints is 0: a reference filter has at least one joint",
            ));
        }
        // A slice may span at most isize::MAX bytes; the largest here is
        // the joints' state.
        if joints
            .checked_mul(size_of::<JointFilterState>())
            .is_none_or(|bytes| bytes > isize::MAX as usize)
        {
            return Err(length(
                c"joints is too large: the filter's state would not fit in memory",
            ));
        }
        // SAFETY: each readable for `joints` doubles by contract (NULL and
        // misalignment are refused); the length fits in isize (above).
        let (q, v, a, j) = unsafe {
            (
                input(start, joints, c"start is NULL or misaligned")?,
                input(
                    velocity_limits,
                    joints,
                    c"velocity_limits is NULL or misaligned",
                )?,
                input(
                    acceleration_limits,
                    joints,
                    c"acceleration_limits is NULL or misaligned",
                )?,
                input(jerk_limits, joints, c"jerk_limits is NULL or misaligned")?,
            )
        };
        let cannot_allocate = || length(c"cannot allocate the reference filter's state");
        let mut limits = Vec::new();
        limits
            .try_reserve_exact(joints)
            .map_err(|_| cannot_allocate())?;
        limits.extend(v.iter().zip(a).zip(j).map(|((&v, &a), &j)| JointLimits {
            velocity: v,
            acceleration: a,
            jerk: j,
        }));
        let mut state = Vec::new();
        state
            .try_reserve_exact(joints)
            .map_err(|_| cannot_allocate())?;
        state.resize(joints, JointFilterState::default());
        let mut handle = FjReferenceFilter {
            timing: FilterTiming::default(),
            joints: state.into_boxed_slice(),
        };
        ReferenceFilterSlices::new(
            &mut handle.timing,
            &mut handle.joints,
            q,
            &limits,
            min_duration,
            max_duration,
        )
        .map_err(create_failure)?;
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { out.write(Box::into_raw(Box::new(handle))) };
        Ok(())
    })
}

/// Frees a filter. NULL is ignored.
///
/// # Safety
/// `filter` is NULL or a live handle from [`fj_reference_filter_create`],
/// not used again afterwards (by any thread).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_destroy(filter: *mut FjReferenceFilter) {
    // SAFETY: NULL, or from Box::into_raw in fj_reference_filter_create
    // and not yet freed, by the caller's contract.
    unsafe { free_handle(filter) }
}

/// A set-point: re-plans from the reference at time `t` (s) to `target`
/// (`len` = N doubles, rad) at rest, so that the reference stays
/// continuous to its fourth derivative however the set-points jump, and
/// within the limits (see [`fj_reference_filter_within_limits`] for when
/// no plan fits). Set-point times must not decrease (an equal time
/// re-plans from the same state). No allocation, no panic: safe in the
/// control loop (a plan costs at most 46 checks of 33 points per joint).
///
/// `FJ_STATUS_TIMES_NOT_INCREASING` for a `t` before the last set-point's,
/// `FJ_STATUS_BAD_ARGUMENT` for a NaN or infinite `t` or a target so far
/// away that the segment overflows, `FJ_STATUS_NON_FINITE_REFERENCE` for a
/// NaN or infinite target, `FJ_STATUS_LENGTH` for `len` ≠ N,
/// `FJ_STATUS_BAD_POINTER` for a NULL or misaligned handle or target. The
/// messages are static (this call allocates nothing, so they do not name
/// the joint); on error the filter is unchanged.
///
/// # Safety
/// `filter` is NULL or a live handle that no other thread uses during the
/// call; `target` NULL or readable for `len` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_set_point(
    filter: *mut FjReferenceFilter,
    t: f64,
    target: *const f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        if filter.is_null() || !filter.is_aligned() {
            return Err(NULL_HANDLE);
        }
        // SAFETY: non-null and aligned (checked above); a live handle used
        // by no one else during the call, by contract.
        let f = unsafe { &mut *filter };
        if len != f.joints.len() {
            return Err(length(
                c"the target must hold N doubles (N = fj_reference_filter_joints)",
            ));
        }
        // SAFETY: readable for `len` doubles by contract; `len` is the
        // joint count, whose state was allocated, so it fits in isize.
        let target = unsafe { input(target, len, c"the target is NULL or misaligned")? };
        f.slices().set_point(t, target).map_err(loop_failure)
    })
}

/// Samples the filter at time `t` (s): q1d and its first four time
/// derivatives into `reference` (`len` = 5·N doubles, `reference[k·N + i]`
/// the k-th derivative of joint i), the sample [`fj_controller_reset`] and
/// [`fj_controller_step`] take. Before the last set-point's time it gives
/// the state at that time; before the first set-point and once the plan
/// has arrived, the target (the start before any) at rest. No allocation,
/// no lock. `FJ_STATUS_BAD_ARGUMENT` for a NaN or infinite `t`,
/// `FJ_STATUS_LENGTH` for `len` ≠ 5·N, `FJ_STATUS_BAD_POINTER` for a NULL
/// or misaligned handle or array; on error `reference` is unchanged.
///
/// # Safety
/// `filter` is NULL or a live handle that no thread changes during the
/// call; `reference` NULL or writable for `len` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_sample(
    filter: *const FjReferenceFilter,
    t: f64,
    reference: *mut f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        if filter.is_null() || !filter.is_aligned() {
            return Err(NULL_HANDLE);
        }
        // SAFETY: non-null and aligned (checked above); a live handle that
        // nothing writes during the call, by contract.
        let f = unsafe { &*filter };
        let n = f.joints.len();
        if Some(len) != n.checked_mul(FJ_REFERENCE_DERIVATIVES as usize) {
            return Err(length(
                c"the reference array must hold 5*N doubles (N = fj_reference_filter_joints)",
            ));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(reference, len, c"the reference array is NULL or misaligned")? };
        if !t.is_finite() {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"the reference filter's time t is NaN or infinite",
            ));
        }
        write_reference(out, n, |j| {
            f.joints
                .get(j)
                .map_or([0.0; 5], |joint| joint.sample(&f.timing, t))
        });
        Ok(())
    })
}

/// N, the filter's joints; 0 for a NULL handle.
///
/// # Safety
/// `filter` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_joints(filter: *const FjReferenceFilter) -> usize {
    // SAFETY: NULL or a live handle by contract.
    guard_value(0, || unsafe { read(filter, 0, |f| f.joints.len()) })
}

/// Whether the current plan passed the filter's check of the limits
/// (true before the first set-point). False when no plan to the last
/// target fits the limits — a target that jumps while the reference moves
/// near its limits, a step longer than `max_duration` — and the filter
/// took the one with the smallest excess, which
/// [`fj_reference_filter_peak_ratio`] gives. False for a NULL handle.
///
/// # Safety
/// `filter` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_within_limits(
    filter: *const FjReferenceFilter,
) -> bool {
    // SAFETY: NULL or a live handle by contract.
    guard_value(false, || unsafe {
        read(filter, false, |f| f.timing.within_limits())
    })
}

/// The largest of |q̇1d|/velocity, |q̈1d|/acceleration and
/// |q1d⁽³⁾|/jerk over all joints that the check found on the current plan:
/// at most 1 (to rounding) when [`fj_reference_filter_within_limits`] is
/// true, 0 before the first set-point; NaN for a NULL handle.
///
/// # Safety
/// `filter` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_peak_ratio(filter: *const FjReferenceFilter) -> f64 {
    // SAFETY: NULL or a live handle by contract.
    guard_value(f64::NAN, || unsafe {
        read(filter, f64::NAN, |f| f.timing.peak_ratio())
    })
}

/// When the current plan reaches the last target and the hold at rest
/// begins, s: −∞ before the first set-point, NaN for a NULL handle.
///
/// # Safety
/// `filter` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_reference_filter_arrival(filter: *const FjReferenceFilter) -> f64 {
    // SAFETY: NULL or a live handle by contract.
    guard_value(f64::NAN, || unsafe {
        read(filter, f64::NAN, |f| f.timing.arrival())
    })
}
