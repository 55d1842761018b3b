//! Trajectories behind the opaque handle: a planner's waypoints copied
//! once at [`fj_trajectory_create`] and sampled by
//! [`fj_trajectory_sample`] as [`fjctrl::waypoints::WaypointSlices`]
//! samples them — the C⁴ reference (degree-9 segments) with its first four
//! derivatives, in the layout [`fj_controller_step`] takes.
//!
//! The handle owns copies of the caller's arrays, checked once when it is
//! made, and samples them through [`WaypointSlices::new_unchecked`], so a
//! sample is a binary search and one polynomial per joint: no allocation,
//! no check of the data again.

use core::ffi::CStr;

use fjctrl::waypoints::{WaypointError, WaypointSlices};

use crate::FJ_REFERENCE_DERIVATIVES;
use crate::slices::{free_handle, input, optional_input, output, write_reference};
use crate::status::{
    Failure, FjStatus, bad_pointer, detailed, guard, guard_value, length, set_last_error,
};
// In scope for the documentation's links.
#[cfg(doc)]
use crate::{fj_controller_reset, fj_controller_step, fj_last_error};

/// A reference trajectory through waypoints, continuous to its fourth
/// derivative. Made by [`fj_trajectory_create`], freed by
/// [`fj_trajectory_destroy`]. Never changed once made: any number of
/// threads may sample one handle at the same time.
pub struct FjTrajectory {
    joints: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    velocities: Option<Vec<f64>>,
    accelerations: Option<Vec<f64>>,
}

impl FjTrajectory {
    /// The waypoints, checked when the handle was made.
    fn slices(&self) -> WaypointSlices<'_> {
        WaypointSlices::new_unchecked(
            self.joints,
            &self.times,
            &self.positions,
            self.velocities.as_deref(),
            self.accelerations.as_deref(),
        )
    }
}

/// A copy of `values`; `None` when it cannot be allocated.
fn copy_of(values: &[f64]) -> Option<Vec<f64>> {
    let mut v = Vec::new();
    v.try_reserve_exact(values.len()).ok()?;
    v.extend_from_slice(values);
    Some(v)
}

/// The status and message of waypoints [`WaypointSlices::new`] refused:
/// the message is the error's text, which names the waypoint and the array.
fn waypoint_failure(e: WaypointError) -> Failure {
    let (status, fallback): (FjStatus, &'static CStr) = match e {
        WaypointError::TooFew { .. } => (
            FjStatus::TooFewWaypoints,
            c"a trajectory needs at least 2 waypoints",
        ),
        WaypointError::Length { .. } => (
            FjStatus::Length,
            c"an array's length is not count (times) or count * joints",
        ),
        WaypointError::NotFinite { .. } => (
            FjStatus::NonFiniteWaypoint,
            c"a waypoint's time, position, velocity or acceleration is NaN or infinite",
        ),
        WaypointError::NotIncreasing { .. } => (
            FjStatus::TimesNotIncreasing,
            c"the waypoint times do not increase strictly",
        ),
        // Only time scaling takes limits; creating a trajectory does not.
        WaypointError::BadLimit { .. } => (
            FjStatus::BadArgument,
            c"a velocity, acceleration or jerk limit is not a finite number above 0",
        ),
    };
    detailed(status, &e.to_string(), fallback)
}

/// The trajectory behind `ptr`.
///
/// # Safety
/// `ptr`, when not NULL and aligned, came from [`fj_trajectory_create`]
/// and was not destroyed before `'a` ends.
unsafe fn trajectory<'a>(ptr: *const FjTrajectory) -> Result<&'a FjTrajectory, Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(c"the trajectory handle is NULL or misaligned"));
    }
    // SAFETY: non-null and aligned (checked above); a live handle from
    // fj_trajectory_create by the caller's contract, never written.
    Ok(unsafe { &*ptr })
}

/// `f` of the handle behind `ptr`, or `fallback` with the last error set
/// when the pointer is refused (the getters that return a value).
///
/// # Safety
/// As [`trajectory`].
unsafe fn read<T>(ptr: *const FjTrajectory, fallback: T, f: impl FnOnce(&FjTrajectory) -> T) -> T {
    // SAFETY: by this function's contract.
    match unsafe { trajectory(ptr) } {
        Ok(t) => f(t),
        Err(e) => {
            set_last_error(e.message);
            fallback
        }
    }
}

/// Makes the trajectory of `joints` joints through `count` waypoints and
/// writes the handle to `*out` (unchanged on error): waypoint k at time
/// `times[k]` (s, strictly increasing) has the positions
/// `positions[k·joints + i]` (joint i, rad), and, when the array is not
/// NULL, the velocities `velocities[k·joints + i]` and accelerations
/// `accelerations[k·joints + i]`. Where not given, the velocity and the
/// acceleration are zero at the first and last waypoint (the arm starts
/// and ends at rest) and, between, those of the parabola through the
/// waypoint and its two neighbours; jerk and snap are zero at every
/// waypoint. Between two waypoints the reference is the polynomial of
/// degree 9 that matches those five values at both, so it is continuous
/// to the fourth derivative, as the control law needs.
///
/// The data is copied (the caller's arrays may be freed afterwards) and
/// checked: `FJ_STATUS_TOO_FEW_WAYPOINTS` for count < 2,
/// `FJ_STATUS_NON_FINITE_WAYPOINT` for a NaN or infinite value,
/// `FJ_STATUS_TIMES_NOT_INCREASING` for times that are unsorted or
/// repeated — [`fj_last_error`] names the waypoint
/// and the array —, `FJ_STATUS_BAD_ARGUMENT` for joints = 0,
/// `FJ_STATUS_BAD_POINTER` for a NULL `times`, `positions` or `out` or a
/// misaligned array, `FJ_STATUS_LENGTH` for data that does not fit in
/// memory. Allocates: call it when a plan arrives, not in the control
/// loop.
///
/// # Safety
/// `times` is NULL or readable for `count` doubles; `positions` NULL or
/// readable for `count·joints` doubles, and each of `velocities` and
/// `accelerations` as well; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_create(
    joints: usize,
    count: usize,
    times: *const f64,
    positions: *const f64,
    velocities: *const f64,
    accelerations: *const f64,
    out: *mut *mut FjTrajectory,
) -> FjStatus {
    guard(|| {
        if out.is_null() || !out.is_aligned() {
            return Err(bad_pointer(c"the output pointer is NULL or misaligned"));
        }
        if joints == 0 {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"joints is 0: a trajectory has at least one joint",
            ));
        }
        if count < 2 {
            return Err(waypoint_failure(WaypointError::TooFew { found: count }));
        }
        // A slice may span at most isize::MAX bytes; the whole copy holds
        // count + 3·count·joints doubles.
        let values = count
            .checked_mul(joints)
            .filter(|v| {
                v.checked_mul(3)
                    .and_then(|v| v.checked_add(count))
                    .and_then(|v| v.checked_mul(size_of::<f64>()))
                    .is_some_and(|bytes| bytes <= isize::MAX as usize)
            })
            .ok_or(length(
                c"count * joints is too large: the waypoints would not fit in memory",
            ))?;
        // SAFETY: each readable for the length given by contract (NULL and
        // misalignment are refused); the lengths fit in isize (above).
        let (t, q, v, a) = unsafe {
            (
                input(times, count, c"times is NULL or misaligned")?,
                input(positions, values, c"positions is NULL or misaligned")?,
                optional_input(velocities, values, c"velocities is misaligned")?,
                optional_input(accelerations, values, c"accelerations is misaligned")?,
            )
        };
        // Checked on the caller's arrays first: a refusal allocates nothing
        // (but its message, the first time).
        WaypointSlices::new(joints, t, q, v, a).map_err(waypoint_failure)?;
        let no_memory = || length(c"cannot allocate the copy of the waypoints");
        let copy = |x: &[f64]| copy_of(x).ok_or_else(no_memory);
        let trajectory = FjTrajectory {
            joints,
            times: copy(t)?,
            positions: copy(q)?,
            velocities: v.map(copy).transpose()?,
            accelerations: a.map(copy).transpose()?,
        };
        let handle = Box::into_raw(Box::new(trajectory));
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { out.write(handle) };
        Ok(())
    })
}

/// Frees a trajectory. NULL is ignored.
///
/// # Safety
/// `trajectory` is NULL or a live handle from [`fj_trajectory_create`],
/// not used again afterwards (by any thread).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_destroy(trajectory: *mut FjTrajectory) {
    // SAFETY: NULL, or from Box::into_raw in fj_trajectory_create and not
    // yet freed, by the caller's contract.
    unsafe { free_handle(trajectory) }
}

/// Samples the trajectory at time `t` (s): q1d and its first four time
/// derivatives into `reference` (`len` = 5·N doubles, `reference[k·N + i]`
/// the k-th derivative of joint i), the sample [`fj_controller_reset`] and
/// [`fj_controller_step`] take. Before the first waypoint it holds the
/// first position, after the last the last, with zero derivatives. No
/// allocation, no lock: safe in the control loop and from several threads
/// at once. `FJ_STATUS_BAD_ARGUMENT` for a NaN or infinite `t`,
/// `FJ_STATUS_LENGTH` for `len` ≠ 5·N; on error `reference` is unchanged.
///
/// # Safety
/// `trajectory` is NULL or a live handle; `reference` NULL or writable for
/// `len` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_sample(
    trajectory: *const FjTrajectory,
    t: f64,
    reference: *mut f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let w = unsafe { self::trajectory(trajectory)? }.slices();
        let n = w.joints();
        if Some(len) != n.checked_mul(FJ_REFERENCE_DERIVATIVES as usize) {
            return Err(length(
                c"the reference array must hold 5*N doubles (N = fj_trajectory_joints)",
            ));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(reference, len, c"the reference array is NULL or misaligned")? };
        if !t.is_finite() {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"the trajectory's time t is NaN or infinite",
            ));
        }
        write_reference(out, n, |j| w.sample_joint(t, j));
        Ok(())
    })
}

/// N, the trajectory's joints; 0 for a NULL handle.
///
/// # Safety
/// `trajectory` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_joints(trajectory: *const FjTrajectory) -> usize {
    // SAFETY: NULL or a live handle by contract.
    guard_value(0, || unsafe {
        read(trajectory, 0, |t| t.slices().joints())
    })
}

/// The first waypoint's time, s; NaN for a NULL handle.
///
/// # Safety
/// `trajectory` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_start(trajectory: *const FjTrajectory) -> f64 {
    // SAFETY: NULL or a live handle by contract.
    guard_value(f64::NAN, || unsafe {
        read(trajectory, f64::NAN, |t| t.slices().start())
    })
}

/// The last waypoint's time, s; NaN for a NULL handle.
///
/// # Safety
/// `trajectory` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_trajectory_end(trajectory: *const FjTrajectory) -> f64 {
    // SAFETY: NULL or a live handle by contract.
    guard_value(f64::NAN, || unsafe {
        read(trajectory, f64::NAN, |t| t.slices().end())
    })
}
