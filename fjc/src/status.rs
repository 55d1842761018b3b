//! The statuses of the C ABI, the thread's last error and the guard that
//! turns a refusal (or a caught panic) into both, the statuses of the
//! controller's refusals ([`fjctrl::dynamic::Error`]), and the messages
//! made at run time that name where a set-up call's input is wrong.

use core::ffi::{CStr, c_char, c_int};
use std::cell::Cell;
use std::ffi::CString;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, PoisonError};

use fjcore::DriveError;
use fjctrl::StepError;
use fjctrl::dynamic;

// In scope for the documentation's links.
#[cfg(doc)]
use crate::{
    fj_controller_max_dt, fj_controller_reset, fj_controller_set_drive, fj_controller_step,
    fj_model_at, fj_plant_set_drive, fj_plant_step, fj_reference_filter_set_point,
    fj_trajectory_create,
};

/// The result of a call. `FJ_STATUS_OK` is 0; every other value is an
/// error whose details [`fj_last_error`] gives.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FjStatus {
    /// Success.
    Ok = 0,
    /// A required pointer is NULL or not aligned for its type, a model
    /// pointer is not one of [`fj_model_at`]'s, or an output overlaps an input.
    BadPointer = 1,
    /// No compiled-in model has that name.
    UnknownModel = 2,
    /// A length is not the model's N (or 5·N, 6·N where said).
    Length = 3,
    /// A measurement (q1 or x1) is NaN or infinite.
    NonFiniteMeasurement = 4,
    /// A reference value is NaN or infinite.
    NonFiniteReference = 5,
    /// dt is not a finite number > 0.
    BadTimeStep = 6,
    /// dt is longer than [`fj_controller_max_dt`]: one forward-Euler step
    /// that long overshoots the observers' own decay.
    TimeStepTooLarge = 7,
    /// A torque limit is not a finite number > 0.
    BadTorqueLimit = 8,
    /// The law produced a NaN or infinite torque or observer derivative.
    NonFiniteOutput = 9,
    /// A gain is not a finite number > 0.
    BadGain = 10,
    /// [`fj_controller_step`] before the first [`fj_controller_reset`].
    NotReset = 11,
    /// The model has no such constant (no torque or position limits).
    NotAvailable = 12,
    /// Another argument is out of its range (an unknown `FJ_CONST_*`, a
    /// NaN time, a NaN torque or state given to the plant).
    BadArgument = 13,
    /// The plant's state left the finite numbers or D(q1) lost positive
    /// definiteness during [`fj_plant_step`].
    PlantFailed = 14,
    /// A panic was caught at the boundary: a bug in fjc; report it.
    Panic = 15,
    /// A drive's value is out of its range ([`fj_controller_set_drive`],
    /// [`fj_plant_set_drive`]): a delay or friction value negative or not
    /// finite, a `friction_velocity` not finite > 0, or a delay (for the
    /// controller, delay + measurement_delay) beyond `FJ_MAX_DELAY`
    /// periods. Also a step refused because the controller's drive is so.
    BadDrive = 16,
    /// The controller's prediction over its loop delay reached a state
    /// where the model's D(q1) is not positive definite, or a non-finite
    /// one ([`fj_controller_step`] with prediction on).
    PredictionFailed = 17,
    /// Fewer than two waypoints ([`fj_trajectory_create`]).
    TooFewWaypoints = 18,
    /// A waypoint's time, position, velocity or acceleration is NaN or
    /// infinite ([`fj_trajectory_create`]; the last error names which).
    NonFiniteWaypoint = 19,
    /// The waypoint times do not increase strictly: unsorted, or two
    /// equal ([`fj_trajectory_create`]; the last error names where). Also
    /// a set-point's time before the last set-point's
    /// ([`fj_reference_filter_set_point`]).
    TimesNotIncreasing = 20,
}

/// A refused call: its status and the message [`fj_last_error`] gives.
pub(crate) struct Failure {
    pub(crate) status: FjStatus,
    pub(crate) message: &'static CStr,
}

impl Failure {
    pub(crate) const fn new(status: FjStatus, message: &'static CStr) -> Self {
        Failure { status, message }
    }
}

thread_local! {
    static LAST_ERROR: Cell<&'static CStr> = const { Cell::new(c"") };
}

pub(crate) fn set_last_error(message: &'static CStr) {
    LAST_ERROR.set(message);
}

/// The messages made at run time by [`detailed`], each distinct text once:
/// kept for the life of the process, so that [`fj_last_error`] can hand
/// them out as it does the static ones.
static DETAILED: Mutex<Vec<&'static CStr>> = Mutex::new(Vec::new());

/// At most this many distinct run-time messages are kept (some tens of
/// kilobytes); past that a failure reports its fixed message.
pub(crate) const DETAILED_MAX: usize = 256;

/// A refusal whose message names where (a waypoint's index, an array):
/// `text` made into a message that lives as long as the process, or
/// `fallback` when the table of such messages is full. It allocates (the
/// first time a text is seen), so it serves set-up calls, not the
/// real-time ones, whose messages are all static.
pub(crate) fn detailed(status: FjStatus, text: &str, fallback: &'static CStr) -> Failure {
    let Ok(text) = CString::new(text) else {
        return Failure::new(status, fallback);
    };
    // A panic while the table is held cannot leave it half-written (a push
    // is the only change), so a poisoned lock is still a good table.
    let mut table = DETAILED.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(&known) = table.iter().find(|m| **m == text.as_c_str()) {
        return Failure::new(status, known);
    }
    if table.len() >= DETAILED_MAX {
        return Failure::new(status, fallback);
    }
    let made: &'static CStr = Box::leak(text.into_boxed_c_str());
    table.push(made);
    Failure::new(status, made)
}

const PANIC_MESSAGE: &CStr =
    c"internal error: a panic was caught at the C boundary (a bug in fjc; please report it)";

/// Runs the body of a fallible C function: its error becomes the status
/// and the thread's last error; a panic (not expected) is caught here.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Failure>) -> FjStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => FjStatus::Ok,
        Ok(Err(failure)) => {
            set_last_error(failure.message);
            failure.status
        }
        Err(_) => {
            set_last_error(PANIC_MESSAGE);
            FjStatus::Panic
        }
    }
}

/// [`guard`] for a function that returns a value instead of a status.
pub(crate) fn guard_value<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|_| {
        set_last_error(PANIC_MESSAGE);
        fallback
    })
}

pub(crate) const fn bad_pointer(message: &'static CStr) -> Failure {
    Failure::new(FjStatus::BadPointer, message)
}

pub(crate) const fn length(message: &'static CStr) -> Failure {
    Failure::new(FjStatus::Length, message)
}

/// The status and message of a refused step or reset.
pub(crate) fn step_failure(e: StepError) -> Failure {
    match e {
        StepError::NonFiniteMeasurement => Failure::new(
            FjStatus::NonFiniteMeasurement,
            c"a measurement (q1 or x1) is NaN or infinite",
        ),
        StepError::NonFiniteReference => Failure::new(
            FjStatus::NonFiniteReference,
            c"a reference value (q1d or a derivative) is NaN or infinite",
        ),
        StepError::BadTimeStep => {
            Failure::new(FjStatus::BadTimeStep, c"dt is not a finite number > 0")
        }
        StepError::TimeStepTooLarge => Failure::new(
            FjStatus::TimeStepTooLarge,
            c"dt is longer than the observers allow (fj_controller_max_dt); reset after a stall",
        ),
        StepError::BadTorqueLimit => Failure::new(
            FjStatus::BadTorqueLimit,
            c"a torque limit is not a finite number > 0",
        ),
        StepError::NonFiniteOutput => Failure::new(
            FjStatus::NonFiniteOutput,
            c"the control law produced a NaN or infinite value",
        ),
        StepError::BadDrive => Failure::new(
            FjStatus::BadDrive,
            c"the drive is out of range: delays finite >= 0 with delay + measurement_delay at most FJ_MAX_DELAY periods, friction finite >= 0, friction_velocity finite > 0",
        ),
        StepError::PredictionFailed => Failure::new(
            FjStatus::PredictionFailed,
            c"the prediction over the loop delay reached a state where D(q1) is not positive definite or not finite",
        ),
    }
}

/// The status and message of a drive that does not validate
/// ([`fjcore::Drive::validate`]), naming the field.
pub(crate) fn drive_failure(e: DriveError) -> Failure {
    let message = match e {
        DriveError::Length { .. } => {
            return length(c"a friction array's length is not the model's joint count");
        }
        DriveError::Value { field, .. } => match field {
            "delay" => c"the drive's delay is NaN, infinite or negative: need a finite number of periods >= 0",
            "measurement_delay" => {
                c"the drive's measurement_delay is NaN, infinite or negative: need a finite number of periods >= 0"
            }
            "friction_velocity" => {
                c"the drive's friction_velocity is not a finite number > 0 (rad/s)"
            }
            "motor_coulomb" => c"a motor_coulomb value is NaN, infinite or negative",
            "link_coulomb" => c"a link_coulomb value is NaN, infinite or negative",
            "link_viscous" => c"a link_viscous value is NaN, infinite or negative",
            _ => c"a drive value is out of range",
        },
    };
    Failure::new(FjStatus::BadDrive, message)
}

/// The status and message of a call [`fjctrl::dynamic`] refused. The
/// boundary checks every length against N before calling, so
/// [`dynamic::Error::Length`] does not occur; were it to, it is reported
/// as the length error it is.
pub(crate) fn dynamic_failure(e: dynamic::Error) -> Failure {
    match e {
        dynamic::Error::Length { .. } => {
            length(c"an array's length is not the model's joint count (or 5 or 6 times it)")
        }
        dynamic::Error::BadGain => Failure::new(
            FjStatus::BadGain,
            c"every gain of every joint must be a finite number > 0",
        ),
        dynamic::Error::Step(e) => step_failure(e),
    }
}

/// A short static description of `status` (an [`FjStatus`] value); "unknown
/// status" for any other number. Never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn fj_status_message(status: c_int) -> *const c_char {
    let text: &'static CStr = match status {
        0 => c"ok",
        1 => c"a pointer is NULL, misaligned, unknown or overlaps another",
        2 => c"no compiled-in model has that name",
        3 => c"a length does not match the model's joint count",
        4 => c"a measurement (q1 or x1) is NaN or infinite",
        5 => c"a reference value is NaN or infinite",
        6 => c"dt is not a finite number > 0",
        7 => c"dt is longer than the observers allow",
        8 => c"a torque limit is not a finite number > 0",
        9 => c"the control law produced a NaN or infinite value",
        10 => c"a gain is not a finite number > 0",
        11 => c"the controller was not reset before stepping",
        12 => c"the model has no such constant",
        13 => c"an argument is out of range",
        14 => c"the plant's state is no longer finite",
        15 => c"internal error: a panic was caught",
        16 => c"a drive value (delay or friction) is out of range",
        17 => c"the prediction over the loop delay failed",
        18 => c"a trajectory needs at least two waypoints",
        19 => c"a waypoint value is NaN or infinite",
        20 => c"the times do not increase (waypoints: strictly; set-points: not backwards)",
        _ => c"unknown status",
    };
    text.as_ptr()
}

/// The message of the latest failed call on this thread (thread-local,
/// like `errno`; successful calls leave it as it was); "" before any
/// failure. A static string: never NULL, never freed.
#[unsafe(no_mangle)]
pub extern "C" fn fj_last_error() -> *const c_char {
    LAST_ERROR.get().as_ptr()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The last guard: a panic inside a call becomes `FjStatus::Panic` and
    /// a message, not an unwind into C (nothing in fjc is expected to
    /// panic, so the test makes one).
    #[test]
    fn a_panic_is_caught_at_the_boundary() {
        let status = guard(|| panic!("deliberate"));
        assert_eq!(status, FjStatus::Panic);
        assert_eq!(LAST_ERROR.get(), PANIC_MESSAGE);
        assert_eq!(guard_value(7, || panic!("deliberate")), 7);
    }

    /// A run-time message is made once per distinct text, and once the
    /// table is full a failure falls back to its fixed message.
    #[test]
    fn detailed_messages_are_kept_once_each_and_bounded() {
        let a = detailed(FjStatus::BadArgument, "waypoint 3: a test", c"fixed");
        let b = detailed(FjStatus::BadArgument, "waypoint 3: a test", c"fixed");
        assert!(core::ptr::eq(a.message, b.message));
        assert_eq!(a.message, c"waypoint 3: a test");
        assert_eq!(
            detailed(FjStatus::Ok, "a NUL\0 inside", c"fixed").message,
            c"fixed"
        );
        for i in 0..DETAILED_MAX {
            let _ = detailed(FjStatus::BadArgument, &format!("filler {i}"), c"fixed");
        }
        let late = detailed(FjStatus::BadArgument, "one text too many", c"fixed");
        assert_eq!(
            (late.status, late.message),
            (FjStatus::BadArgument, c"fixed")
        );
        assert!(DETAILED.lock().map_or(0, |t| t.len()) <= DETAILED_MAX);
        // A text already kept is still found when the table is full.
        assert_eq!(
            detailed(FjStatus::BadArgument, "waypoint 3: a test", c"fixed").message,
            c"waypoint 3: a test"
        );
    }
}
