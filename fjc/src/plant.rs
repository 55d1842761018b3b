//! Plants behind the opaque handle: fjsim's flexible-joint arm (eqs 1–2)
//! of a compiled-in model, advanced by RK4 with the torque held
//! ([`fjsim::stepped::SteppedPlant`]), so that a C or C++ caller can close
//! the loop around its controller without a simulator of its own; with a
//! real drive ([`fj_plant_set_drive`]) its friction and actuation delay.

use fjctrl::drive::MAX_DELAY;
use fjsim::stepped::{PlantError, SteppedPlant};

use crate::model::{FjModel, known_model};
use crate::slices::{copy, drive_of, free_handle, input, optional_output, overlaps};
use crate::status::{Failure, FjStatus, bad_pointer, drive_failure, guard, length};

/// A simulated flexible-joint arm of one model (eqs 1–2), for tests.
/// Made by [`fj_plant_create`], freed by [`fj_plant_destroy`].
pub struct FjPlant {
    inner: SteppedPlant,
}

/// The status and message of a call the plant refused.
fn plant_failure(e: PlantError) -> Failure {
    match e {
        PlantError::Length { .. } => length(c"an array's length is not the model's joint count"),
        PlantError::BadTimeStep => Failure::new(
            FjStatus::BadTimeStep,
            c"the plant's dt must be a finite number > 0 and substeps at least 1",
        ),
        PlantError::NonFiniteTorque => Failure::new(
            FjStatus::BadArgument,
            c"a torque u given to the plant is NaN or infinite",
        ),
        PlantError::NonFiniteState => Failure::new(
            FjStatus::BadArgument,
            c"a plant state entry is NaN or infinite",
        ),
        PlantError::NotPositiveDefinite | PlantError::Diverged => Failure::new(
            FjStatus::PlantFailed,
            c"the plant's state left the finite numbers or D(q1) is not positive definite",
        ),
        PlantError::BadDrive { .. } => Failure::new(
            FjStatus::BadDrive,
            c"the plant's drive is out of range (delay finite, >= 0 and at most FJ_MAX_DELAY periods, friction finite >= 0, friction_velocity finite > 0)",
        ),
    }
}

/// The plant behind `ptr`.
///
/// # Safety
/// `ptr`, when not NULL and aligned, came from [`fj_plant_create`], was
/// not destroyed, and no other call uses it during `'a`.
unsafe fn plant<'a>(ptr: *mut FjPlant) -> Result<&'a mut FjPlant, Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(c"the plant handle is NULL or misaligned"));
    }
    // SAFETY: non-null and aligned (checked above); a live, exclusively
    // used handle from fj_plant_create by the caller's contract.
    Ok(unsafe { &mut *ptr })
}

/// Makes a plant of `model` at its scenario's initial state (link and
/// motor positions and velocities) and writes the handle to `*out`.
///
/// # Safety
/// `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_create(
    model: *const FjModel,
    out: *mut *mut FjPlant,
) -> FjStatus {
    guard(|| {
        let m = known_model(model)?;
        if out.is_null() || !out.is_aligned() {
            return Err(bad_pointer(c"the output pointer is NULL or misaligned"));
        }
        let sim = fjsim::compiled::model(m.arm.name()).ok_or(Failure::new(
            FjStatus::UnknownModel,
            c"the simulator has no plant for this model",
        ))?;
        let inner = SteppedPlant::at_scenario_start(&sim).map_err(plant_failure)?;
        let handle = Box::into_raw(Box::new(FjPlant { inner }));
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { out.write(handle) };
        Ok(())
    })
}

/// Frees a plant. NULL is ignored.
///
/// # Safety
/// `plant` is NULL or a live handle from [`fj_plant_create`], not used again.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_destroy(plant: *mut FjPlant) {
    // SAFETY: NULL, or from Box::into_raw in fj_plant_create and not yet
    // freed, by the caller's contract.
    unsafe { free_handle(plant) }
}

/// The plant's state: link positions q1 and velocities q̇1, motor positions
/// x1 and velocities x2, N doubles each; a NULL array is skipped.
///
/// # Safety
/// `plant` is NULL or a live handle; each array NULL or writable for `n`
/// doubles, none overlapping another.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_state(
    plant: *mut FjPlant,
    q1: *mut f64,
    dq1: *mut f64,
    x1: *mut f64,
    x2: *mut f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let p = unsafe { self::plant(plant)? };
        if n != p.inner.n() {
            return Err(length(c"n is not the plant's joint count"));
        }
        let ptrs = [q1, dq1, x1, x2];
        for (i, a) in ptrs.iter().enumerate() {
            for b in &ptrs[i + 1..] {
                if !a.is_null() && !b.is_null() && overlaps(*a, n, *b, n) {
                    return Err(bad_pointer(c"two of the state arrays overlap"));
                }
            }
        }
        // SAFETY: each non-null array is writable for `n` doubles by
        // contract and overlaps no other (checked above).
        let (q1, dq1, x1, x2) = unsafe {
            (
                optional_output(q1, n, c"q1 is misaligned")?,
                optional_output(dq1, n, c"dq1 is misaligned")?,
                optional_output(x1, n, c"x1 is misaligned")?,
                optional_output(x2, n, c"x2 is misaligned")?,
            )
        };
        let (sq1, sdq1, sx1, sx2) = p.inner.state();
        for (out, v) in [(q1, sq1), (dq1, sdq1), (x1, sx1), (x2, sx2)] {
            // A NULL array (empty here) is skipped.
            if !out.is_empty() {
                copy(out, v)?;
            }
        }
        Ok(())
    })
}

/// Sets the plant's state (N doubles each, all finite).
///
/// # Safety
/// `plant` is NULL or a live handle; each array NULL or readable for `n`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_set_state(
    plant: *mut FjPlant,
    q1: *const f64,
    dq1: *const f64,
    x1: *const f64,
    x2: *const f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let p = unsafe { self::plant(plant)? };
        if n != p.inner.n() {
            return Err(length(c"n is not the plant's joint count"));
        }
        // SAFETY: readable for `n` doubles each by contract.
        let (q1, dq1, x1, x2) = unsafe {
            (
                input(q1, n, c"q1 is NULL or misaligned")?,
                input(dq1, n, c"dq1 is NULL or misaligned")?,
                input(x1, n, c"x1 is NULL or misaligned")?,
                input(x2, n, c"x2 is NULL or misaligned")?,
            )
        };
        p.inner.set_state(q1, dq1, x1, x2).map_err(plant_failure)
    })
}

/// Advances the plant by `dt` s with the torque `u` (N doubles) given at
/// the step's start, in `substeps` RK4 steps of dt/substeps. With an ideal
/// drive (the default) u is held over the step; with a delay
/// ([`fj_plant_set_drive`]) the step applies the torques given before
/// where the delay puts them. On error the state is unchanged, and so are
/// the torques given. Allocates nothing.
///
/// # Safety
/// `plant` is NULL or a live handle; `u` NULL or readable for `n` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_step(
    plant: *mut FjPlant,
    dt: f64,
    substeps: u32,
    u: *const f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let p = unsafe { self::plant(plant)? };
        if n != p.inner.n() {
            return Err(length(c"n is not the plant's joint count"));
        }
        // SAFETY: readable for `n` doubles by contract.
        let u = unsafe { input(u, n, c"u is NULL or misaligned")? };
        p.inner
            .step(dt, substeps as usize, u)
            .map_err(plant_failure)
    })
}

/// Gives the plant a real drive (`fjcore::Drive`): its friction joins eqs
/// 1–2 — `motor_coulomb`, `link_coulomb` (N·m) and `link_viscous`
/// (N·m·s/rad), N = `n` doubles each, every value finite and ≥ 0, NULL for
/// all zeros; the Coulomb terms `c·tanh(w / friction_velocity)` with
/// `friction_velocity` finite > 0 (rad/s, e.g. 1e-3) — and its actuation
/// `delay`, in steps of the caller's loop (finite, ≥ 0, at most
/// `FJ_MAX_DELAY`; whole plus a fraction): the torque given to the
/// [`fj_plant_step`] that starts at t_k acts from t_k + delay·dt, over the
/// first fraction of a step the older torque and then the newer, and zero
/// torque before the first steps. A delay counts in steps of the dt the
/// loop passes to [`fj_plant_step`], so keep dt fixed.
///
/// The measurement delay is not the plant's: a loop that reads
/// [`fj_plant_state`] late models it. The state and the torques given are
/// kept; all zeros is the ideal drive a plant starts with. Out-of-range
/// values are `FJ_STATUS_BAD_DRIVE` and change nothing. Allocates: call it
/// when configuring, not in the loop.
///
/// # Safety
/// `plant` is NULL or a live handle; each friction array NULL or readable
/// for `n` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_plant_set_drive(
    plant: *mut FjPlant,
    delay: f64,
    motor_coulomb: *const f64,
    link_coulomb: *const f64,
    link_viscous: *const f64,
    n: usize,
    friction_velocity: f64,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let p = unsafe { self::plant(plant)? };
        if n != p.inner.n() {
            return Err(length(c"n is not the plant's joint count"));
        }
        // SAFETY: each friction array NULL or readable for `n` doubles by
        // contract.
        let d = unsafe {
            drive_of(
                (delay, 0.0),
                [motor_coulomb, link_coulomb, link_viscous],
                n,
                friction_velocity,
            )?
        };
        d.validate(n).map_err(drive_failure)?;
        if d.delay > MAX_DELAY as f64 {
            return Err(Failure::new(
                FjStatus::BadDrive,
                c"the plant's delay is beyond FJ_MAX_DELAY steps",
            ));
        }
        p.inner.set_drive(Some(&d)).map_err(plant_failure)
    })
}
