//! fjc — the C ABI of the controllers fj generates.
//!
//! Every model compiled into `fjctrl` (one per file in `models/`) is
//! reachable from C and C++ through one set of functions with the joint
//! count N known at run time: a ros2_control controller reads the model's
//! name from its parameters, so [`fj_model_find`] by name is what it needs,
//! and the header (`include/fj.h`, generated from this file by cbindgen)
//! does not change when a model file is added.
//!
//! - **Models**: [`fj_model_count`], [`fj_model_at`], [`fj_model_find`]
//!   give a `const FjModel*` (static, never freed); [`fj_model_name`],
//!   [`fj_model_joints`], [`fj_model_constant`] (K, J, B, limits, default
//!   gains, the scenario's initial state), and the scenario's reference
//!   q1d with its first four derivatives ([`fj_model_reference`]).
//! - **Controllers**: [`fj_controller_create`] allocates the handle once;
//!   [`fj_controller_reset`] starts the observers from the first
//!   measurement; [`fj_controller_step`] computes the torque u from the
//!   link positions q1, the motor positions x1 and the reference sample,
//!   and advances the observers p1, p2 by dt (`fjctrl::Controller::step`:
//!   the law of eq 28, observers eqs 10–11 and 23–24, forward Euler, zero-
//!   order hold). Gains and torque limits can be read and changed.
//! - **Plants**: [`fj_plant_create`] and [`fj_plant_step`], the model's own
//!   flexible-joint dynamics (eqs 1–2) by RK4, to close a loop in a test.
//!
//! Layouts: per-joint arrays have N entries; gains are `6·N` doubles,
//! `gains[k·N + i]` is gain k (`FJ_GAIN_*`: λ1, kd, l1, k1, k2, l2) of
//! joint i; a reference sample is `5·N` doubles, `r[k·N + i]` the k-th time
//! derivative of q1d of joint i (q1d, q̇1d, q̈1d, q1d⁽³⁾, q1d⁽⁴⁾).
//!
//! Errors: every function that can fail returns an [`FjStatus`]; on failure
//! nothing changes — neither the handle (observers, gains, limits) nor the
//! caller's output buffers — and [`fj_last_error`] describes it. The
//! last error is **thread-local** (like `errno`): it is the message of the
//! latest failed call on the calling thread, a static string, so setting it
//! allocates nothing. Pointers are checked for NULL and alignment, lengths
//! against N, numbers for finiteness; a panic would be caught at the
//! boundary ([`FjStatus::Panic`]) but none is expected: the code indexes
//! only within lengths it has checked and never unwraps.
//! [`fj_controller_step`] does not allocate (`tests/boundary.rs` counts).
//!
//! Why one run-time API and no per-model functions (`fj_two_link_step`):
//! the functions would be the same for every model but N, a user's model
//! file would change the header, and a C++ controller would still need a
//! table to pick one by its parameter. N is checked on every call instead
//! (the `n` argument), which is one comparison.

use core::ffi::{CStr, c_char, c_int};
use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};

mod dispatch;
mod plant;

use dispatch::{DynController, DynModel, DynPlant};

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
}

/// Index of λ1 in a gains array (the filtered-error slope, r1 = ė1 + λ1 e1).
pub const FJ_GAIN_LAMBDA1: u32 = 0;
/// Index of kd (link damping gain of α1, eq 9).
pub const FJ_GAIN_KD: u32 = 1;
/// Index of l1 (link velocity observer gain, eqs 10–11).
pub const FJ_GAIN_L1: u32 = 2;
/// Index of k1 (z1 gain of α2, eq 21).
pub const FJ_GAIN_K1: u32 = 3;
/// Index of k2 (z2 gain of u, eq 28).
pub const FJ_GAIN_K2: u32 = 4;
/// Index of l2 (actuator velocity observer gain, eqs 23–24).
pub const FJ_GAIN_L2: u32 = 5;
/// Gains per joint: a gains array has `FJ_GAIN_COUNT * N` doubles.
pub const FJ_GAIN_COUNT: u32 = 6;
/// Reference values per joint (q1d and its first four time derivatives):
/// a reference sample has `FJ_REFERENCE_DERIVATIVES * N` doubles.
pub const FJ_REFERENCE_DERIVATIVES: u32 = 5;

/// [`fj_model_constant`]: K, the joint stiffness (N values).
pub const FJ_CONST_STIFFNESS: u32 = 0;
/// J, the actuator (motor) inertia, link side (N values).
pub const FJ_CONST_ACTUATOR_INERTIA: u32 = 1;
/// B, the actuator damping, link side (N values).
pub const FJ_CONST_ACTUATOR_DAMPING: u32 = 2;
/// The model file's torque limits |u_i| ≤ limit_i (N values; may be absent).
pub const FJ_CONST_TORQUE_LIMITS: u32 = 3;
/// Lower joint position limits (N values; may be absent).
pub const FJ_CONST_POSITION_LOWER: u32 = 4;
/// Upper joint position limits (N values; may be absent).
pub const FJ_CONST_POSITION_UPPER: u32 = 5;
/// The default gains (`FJ_GAIN_COUNT * N` values, gains layout).
pub const FJ_CONST_DEFAULT_GAINS: u32 = 6;
/// The scenario's initial link positions q1(0) (N values).
pub const FJ_CONST_INITIAL_Q1: u32 = 7;
/// The scenario's initial link velocities q̇1(0) (N values).
pub const FJ_CONST_INITIAL_DQ1: u32 = 8;
/// The scenario's initial motor positions x1(0) (N values).
pub const FJ_CONST_INITIAL_X1: u32 = 9;
/// The scenario's initial motor velocities x2(0) (N values).
pub const FJ_CONST_INITIAL_X2: u32 = 10;

/// A compiled-in model: static, never freed, compared by address.
pub struct FjModel {
    name: &'static CStr,
    ops: &'static dyn DynModel,
}

/// A controller of one model: observers p1, p2, gains, torque limits.
/// Made by [`fj_controller_create`], freed by [`fj_controller_destroy`].
/// Not synchronised: use one handle from one thread at a time.
pub struct FjController {
    model: &'static FjModel,
    inner: Box<dyn DynController>,
}

/// A simulated flexible-joint arm of one model (eqs 1–2), for tests.
/// Made by [`fj_plant_create`], freed by [`fj_plant_destroy`].
pub struct FjPlant {
    inner: Box<dyn DynPlant>,
}

/// A refused call: its status and the message [`fj_last_error`] gives.
pub(crate) struct Failure {
    status: FjStatus,
    message: &'static CStr,
}

impl Failure {
    pub(crate) const fn new(status: FjStatus, message: &'static CStr) -> Self {
        Failure { status, message }
    }
}

thread_local! {
    static LAST_ERROR: Cell<&'static CStr> = const { Cell::new(c"") };
}

fn set_last_error(message: &'static CStr) {
    LAST_ERROR.set(message);
}

const PANIC_MESSAGE: &CStr =
    c"internal error: a panic was caught at the C boundary (a bug in fjc; please report it)";

/// Runs the body of a fallible C function: its error becomes the status
/// and the thread's last error; a panic (not expected) is caught here.
fn guard(body: impl FnOnce() -> Result<(), Failure>) -> FjStatus {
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
fn guard_value<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|_| {
        set_last_error(PANIC_MESSAGE);
        fallback
    })
}

const fn bad_pointer(message: &'static CStr) -> Failure {
    Failure::new(FjStatus::BadPointer, message)
}

const fn length(message: &'static CStr) -> Failure {
    Failure::new(FjStatus::Length, message)
}

/// `ptr` as a slice of `len` doubles to read.
///
/// # Safety
/// `ptr`, when not NULL and aligned, points to `len` readable doubles that
/// nothing writes during `'a`.
unsafe fn input<'a>(
    ptr: *const f64,
    len: usize,
    what: &'static CStr,
) -> Result<&'a [f64], Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(what));
    }
    // SAFETY: non-null and aligned (checked above); readable for `len`
    // doubles and not written meanwhile by this function's contract; `len`
    // is at most 6·N for a compiled model, far below isize::MAX bytes.
    Ok(unsafe { core::slice::from_raw_parts(ptr, len) })
}

/// `ptr` as a slice of `len` doubles to write.
///
/// # Safety
/// `ptr`, when not NULL and aligned, points to `len` writable doubles that
/// nothing else reads or writes during `'a`.
unsafe fn output<'a>(
    ptr: *mut f64,
    len: usize,
    what: &'static CStr,
) -> Result<&'a mut [f64], Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(what));
    }
    // SAFETY: non-null and aligned (checked above); writable and
    // unaliased for `len` doubles by this function's contract.
    Ok(unsafe { core::slice::from_raw_parts_mut(ptr, len) })
}

/// [`output`], or an empty slice for NULL (an output the caller skips).
///
/// # Safety
/// As [`output`].
unsafe fn optional_output<'a>(
    ptr: *mut f64,
    len: usize,
    what: &'static CStr,
) -> Result<&'a mut [f64], Failure> {
    if ptr.is_null() {
        return Ok(&mut []);
    }
    // SAFETY: non-null; the rest is the caller's contract, as for `output`.
    unsafe { output(ptr, len, what) }
}

/// Whether `a_len` doubles at `a` and `b_len` doubles at `b` overlap
/// (compared as addresses only; nothing is dereferenced). NULL overlaps
/// nothing (the NULL checks report it).
fn overlaps(a: *const f64, a_len: usize, b: *const f64, b_len: usize) -> bool {
    if a.is_null() || b.is_null() {
        return false;
    }
    let size = core::mem::size_of::<f64>();
    let (a, b) = (a as usize, b as usize);
    a < b.saturating_add(b_len.saturating_mul(size))
        && b < a.saturating_add(a_len.saturating_mul(size))
}

/// The model behind `ptr`, if it is one of this library's descriptors
/// (found by address: a stale or foreign pointer is refused, never read).
fn known_model(ptr: *const FjModel) -> Result<&'static FjModel, Failure> {
    let mut found = None;
    dispatch::visit_models(|m| {
        let hit = core::ptr::eq(m, ptr);
        if hit {
            found = Some(m);
        }
        hit
    });
    found.ok_or(bad_pointer(
        c"the model pointer is NULL or not one returned by fj_model_at/fj_model_find",
    ))
}

/// The controller behind `ptr`.
///
/// # Safety
/// `ptr`, when not NULL and aligned, came from [`fj_controller_create`],
/// was not destroyed, and no other call uses it during `'a`.
unsafe fn controller<'a>(ptr: *mut FjController) -> Result<&'a mut FjController, Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(c"the controller handle is NULL or misaligned"));
    }
    // SAFETY: non-null and aligned (checked above); a live, exclusively
    // used handle from fj_controller_create by the caller's contract.
    Ok(unsafe { &mut *ptr })
}

/// The controller behind `ptr`, to read.
///
/// # Safety
/// `ptr`, when not NULL and aligned, came from [`fj_controller_create`],
/// was not destroyed, and nothing changes it during `'a`.
unsafe fn controller_ref<'a>(ptr: *const FjController) -> Result<&'a FjController, Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(c"the controller handle is NULL or misaligned"));
    }
    // SAFETY: non-null and aligned (checked above); a live handle that
    // nothing changes meanwhile, by the caller's contract.
    Ok(unsafe { &*ptr })
}

/// The plant behind `ptr`.
///
/// # Safety
/// As [`controller`], for [`fj_plant_create`].
unsafe fn plant<'a>(ptr: *mut FjPlant) -> Result<&'a mut FjPlant, Failure> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(bad_pointer(c"the plant handle is NULL or misaligned"));
    }
    // SAFETY: non-null and aligned (checked above); a live, exclusively
    // used handle from fj_plant_create by the caller's contract.
    Ok(unsafe { &mut *ptr })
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

/// How many models are compiled in (one per file of `models/`).
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_count() -> usize {
    guard_value(0, dispatch::model_count)
}

/// The `index`-th model, sorted by name (0-based); NULL past the last.
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_at(index: usize) -> *const FjModel {
    guard_value(core::ptr::null(), || {
        dispatch::model_at(index).map_or(core::ptr::null(), |m| m as *const FjModel)
    })
}

/// Looks up a model by name (the model file's `name`, e.g. "two_link")
/// and writes its descriptor to `*out` (unchanged on error).
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_model_find(name: *const c_char, out: *mut *const FjModel) -> FjStatus {
    guard(|| {
        if name.is_null() {
            return Err(bad_pointer(c"the model name is NULL"));
        }
        if out.is_null() || !out.is_aligned() {
            return Err(bad_pointer(c"the output pointer is NULL or misaligned"));
        }
        // SAFETY: non-null (checked above) and NUL-terminated by contract.
        let name = unsafe { CStr::from_ptr(name) };
        let model = dispatch::find_model(name.to_bytes()).ok_or(Failure::new(
            FjStatus::UnknownModel,
            c"no compiled-in model has that name (fj_model_count/fj_model_at list them)",
        ))?;
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { out.write(model) };
        Ok(())
    })
}

/// The model's name, a static NUL-terminated string; NULL for a pointer
/// that is not a model.
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_name(model: *const FjModel) -> *const c_char {
    guard_value(core::ptr::null(), || match known_model(model) {
        Ok(m) => m.name.as_ptr(),
        Err(f) => {
            set_last_error(f.message);
            core::ptr::null()
        }
    })
}

/// N, the model's joints; 0 for a pointer that is not a model.
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_joints(model: *const FjModel) -> usize {
    guard_value(0, || match known_model(model) {
        Ok(m) => m.ops.joints(),
        Err(f) => {
            set_last_error(f.message);
            0
        }
    })
}

/// Writes the model's constant `which` (`FJ_CONST_*`) to `out`, which holds
/// `len` doubles: N for every constant but `FJ_CONST_DEFAULT_GAINS` (6·N).
/// `FJ_STATUS_NOT_AVAILABLE` when the model file gives no such limits.
///
/// # Safety
/// `out` is NULL or writable for `len` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_model_constant(
    model: *const FjModel,
    which: u32,
    out: *mut f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        let m = known_model(model)?;
        if m.ops.constant_len(which)? != len {
            return Err(length(
                c"the output length is not the constant's (N, or 6*N for the gains)",
            ));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the output array is NULL or misaligned")? };
        m.ops.constant(which, out)
    })
}

/// The duration of the model's scenario, s, to `*out`.
///
/// # Safety
/// `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_model_scenario_duration(
    model: *const FjModel,
    out: *mut f64,
) -> FjStatus {
    guard(|| {
        let m = known_model(model)?;
        // SAFETY: writable for one double by contract.
        let out = unsafe { output(out, 1, c"the output pointer is NULL or misaligned")? };
        out[0] = m.ops.duration();
        Ok(())
    })
}

/// Samples the model's scenario reference at time `t` (s): q1d and its
/// first four time derivatives into `out` (`len` = 5·N doubles, reference
/// layout), ready for [`fj_controller_reset`] and [`fj_controller_step`].
///
/// # Safety
/// `out` is NULL or writable for `len` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_model_reference(
    model: *const FjModel,
    t: f64,
    out: *mut f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        let m = known_model(model)?;
        if len != FJ_REFERENCE_DERIVATIVES as usize * m.ops.joints() {
            return Err(length(c"the reference array must hold 5*N doubles"));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the reference array is NULL or misaligned")? };
        m.ops.reference(t, out)
    })
}

/// Makes a controller of `model` with `gains` (`gains_len` = 6·N doubles,
/// gains layout) or, when `gains` is NULL, the model file's default gains,
/// and writes the handle to `*out` (unchanged on error). Its torque limits
/// start as the model file's. Call [`fj_controller_reset`] before the first
/// step. The only allocation of a controller's life.
///
/// # Safety
/// `gains` is NULL or readable for `gains_len` doubles; `out` is NULL or
/// writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_create(
    model: *const FjModel,
    gains: *const f64,
    gains_len: usize,
    out: *mut *mut FjController,
) -> FjStatus {
    guard(|| {
        let m = known_model(model)?;
        if out.is_null() || !out.is_aligned() {
            return Err(bad_pointer(c"the output pointer is NULL or misaligned"));
        }
        let gains = if gains.is_null() {
            None
        } else {
            if gains_len != FJ_GAIN_COUNT as usize * m.ops.joints() {
                return Err(length(c"the gains array must hold 6*N doubles"));
            }
            // SAFETY: readable for `gains_len` doubles by contract.
            Some(unsafe { input(gains, gains_len, c"the gains array is misaligned")? })
        };
        let inner = m.ops.controller(gains)?;
        let handle = Box::into_raw(Box::new(FjController { model: m, inner }));
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { out.write(handle) };
        Ok(())
    })
}

/// Frees a controller. NULL is ignored.
///
/// # Safety
/// `controller` is NULL or a live handle from [`fj_controller_create`],
/// not used again afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_destroy(controller: *mut FjController) {
    // SAFETY: NULL, or from Box::into_raw in fj_controller_create and not
    // yet freed, by the caller's contract.
    unsafe { free_handle(controller) }
}

/// The controller's model; NULL for a NULL handle.
///
/// # Safety
/// `controller` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_model(controller: *const FjController) -> *const FjModel {
    // SAFETY: NULL or a live handle by contract.
    match unsafe { controller_ref(controller) } {
        Ok(c) => c.model,
        Err(f) => {
            set_last_error(f.message);
            core::ptr::null()
        }
    }
}

/// Starts the observers from the first measurement, assuming the arm at
/// rest (`fjctrl::Controller::reset`): r̂1(0) = λ1 e1(0) − q̇1d(0), so
/// p1(0) = r̂1(0) − l1 e1(0), and x̂2(0) = 0, so p2(0) = −l2 x1(0). `q1`
/// (link) and `x1` (motor) hold `n` = N doubles, `reference` 5·N
/// (reference layout). Call it on activation and after any stall.
///
/// # Safety
/// `controller` is NULL or a live handle; the arrays are NULL or readable
/// for their lengths.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_reset(
    controller: *mut FjController,
    q1: *const f64,
    x1: *const f64,
    reference: *const f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        if n != c.inner.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        // SAFETY: readable for their lengths by contract.
        let (q1, x1, r) = unsafe {
            (
                input(q1, n, c"q1 is NULL or misaligned")?,
                input(x1, n, c"x1 is NULL or misaligned")?,
                input(
                    reference,
                    5 * n,
                    c"the reference array is NULL or misaligned",
                )?,
            )
        };
        c.inner.reset(q1, x1, r)
    })
}

/// One sampled-data step (`fjctrl::Controller::step`): from the link
/// positions `q1`, motor positions `x1` (N doubles each) and the reference
/// sample at this instant (5·N, reference layout), computes the torque u
/// (eq 28), clamps it to the torque limits, writes it to `u` (N doubles)
/// and advances p1, p2 over `dt` s by forward Euler with u held. On error
/// nothing changes, `u` included. Allocates nothing.
///
/// # Safety
/// `controller` is NULL or a live handle; the inputs are NULL or readable,
/// `u` NULL or writable, for their lengths.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_step(
    controller: *mut FjController,
    dt: f64,
    q1: *const f64,
    x1: *const f64,
    reference: *const f64,
    u: *mut f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        if n != c.inner.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        let u_const = u.cast_const();
        if overlaps(u_const, n, q1, n)
            || overlaps(u_const, n, x1, n)
            || overlaps(u_const, n, reference, 5 * n)
        {
            return Err(bad_pointer(c"the torque output u overlaps an input array"));
        }
        // SAFETY: readable (inputs) and writable (u) for their lengths by
        // contract; u overlaps no input (checked above).
        let (q1, x1, r, u) = unsafe {
            (
                input(q1, n, c"q1 is NULL or misaligned")?,
                input(x1, n, c"x1 is NULL or misaligned")?,
                input(
                    reference,
                    5 * n,
                    c"the reference array is NULL or misaligned",
                )?,
                output(u, n, c"the torque output u is NULL or misaligned")?,
            )
        };
        c.inner.step(dt, q1, x1, r, u)
    })
}

/// The gains in use, 6·N doubles (gains layout), to `out`.
///
/// # Safety
/// `controller` is NULL or a live handle; `out` NULL or writable for `len`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_gains(
    controller: *const FjController,
    out: *mut f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        if len != FJ_GAIN_COUNT as usize * c.inner.joints() {
            return Err(length(c"the gains array must hold 6*N doubles"));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the gains array is NULL or misaligned")? };
        c.inner.gains(out)
    })
}

/// Replaces the gains (6·N doubles, gains layout; each finite and > 0).
/// Takes effect at the next step; the observers keep their states.
///
/// # Safety
/// `controller` is NULL or a live handle; `gains` NULL or readable for `len`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_set_gains(
    controller: *mut FjController,
    gains: *const f64,
    len: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        if len != FJ_GAIN_COUNT as usize * c.inner.joints() {
            return Err(length(c"the gains array must hold 6*N doubles"));
        }
        // SAFETY: readable for `len` doubles by contract.
        let gains = unsafe { input(gains, len, c"the gains array is NULL or misaligned")? };
        c.inner.set_gains(gains)
    })
}

/// The torque limits in use: writes N doubles to `out` and true to
/// `*has_limits`, or false (and leaves `out` as it was) when unlimited.
///
/// # Safety
/// `controller` is NULL or a live handle; `out` NULL or writable for `n`
/// doubles; `has_limits` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_torque_limits(
    controller: *const FjController,
    out: *mut f64,
    n: usize,
    has_limits: *mut bool,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        if n != c.inner.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        if has_limits.is_null() || !has_limits.is_aligned() {
            return Err(bad_pointer(c"has_limits is NULL or misaligned"));
        }
        // SAFETY: writable for `n` doubles by contract.
        let out = unsafe { output(out, n, c"the limits array is NULL or misaligned")? };
        let has = c.inner.torque_limits(out)?;
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { has_limits.write(has) };
        Ok(())
    })
}

/// Sets the torque limits (N doubles, each finite and > 0: |u_i| ≤
/// limit_i), or removes them when `limits` is NULL.
///
/// # Safety
/// `controller` is NULL or a live handle; `limits` NULL or readable for `n`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_set_torque_limits(
    controller: *mut FjController,
    limits: *const f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        if limits.is_null() {
            return c.inner.set_torque_limits(None);
        }
        if n != c.inner.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        // SAFETY: readable for `n` doubles by contract.
        let limits = unsafe { input(limits, n, c"the limits array is misaligned")? };
        c.inner.set_torque_limits(Some(limits))
    })
}

/// The observer states p1 (link velocity observer, eq 11) and p2
/// (actuator velocity observer, eq 24), N doubles each.
///
/// # Safety
/// `controller` is NULL or a live handle; `p1`, `p2` NULL or writable for
/// `n` doubles, not overlapping.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_observers(
    controller: *const FjController,
    p1: *mut f64,
    p2: *mut f64,
    n: usize,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        if n != c.inner.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        if overlaps(p1, n, p2, n) {
            return Err(bad_pointer(c"p1 and p2 overlap"));
        }
        // SAFETY: writable for `n` doubles each and not overlapping (checked).
        let (p1, p2) = unsafe {
            (
                output(p1, n, c"p1 is NULL or misaligned")?,
                output(p2, n, c"p2 is NULL or misaligned")?,
            )
        };
        c.inner.observers(p1, p2)
    })
}

/// The longest dt [`fj_controller_step`] accepts with the current gains,
/// s: `1 / max_i max(l1_i, l2_i + B_i/J_i)`. Stability of the sampled loop
/// needs a much shorter dt (`fj check MODEL --rate HZ`).
///
/// # Safety
/// `controller` is NULL or a live handle; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_max_dt(
    controller: *const FjController,
    out: *mut f64,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        // SAFETY: writable for one double by contract.
        let out = unsafe { output(out, 1, c"the output pointer is NULL or misaligned")? };
        out[0] = c.inner.max_dt();
        Ok(())
    })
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
        let handle = Box::into_raw(Box::new(FjPlant {
            inner: m.ops.plant(),
        }));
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

/// Frees a handle made by `Box::into_raw`; NULL is ignored, and a panic in
/// a destructor stays on this side of the boundary.
///
/// # Safety
/// `handle` is NULL or from `Box::into_raw` and not yet freed.
unsafe fn free_handle<T>(handle: *mut T) {
    if handle.is_null() {
        return;
    }
    // SAFETY: by this function's contract.
    let boxed = unsafe { Box::from_raw(handle) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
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
        if n != p.inner.joints() {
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
        p.inner.state(q1, dq1, x1, x2);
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
        if n != p.inner.joints() {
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
        p.inner.set_state(q1, dq1, x1, x2)
    })
}

/// Advances the plant by `dt` s with the torque `u` (N doubles) held, in
/// `substeps` RK4 steps of dt/substeps. On error the state is unchanged.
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
        if n != p.inner.joints() {
            return Err(length(c"n is not the plant's joint count"));
        }
        // SAFETY: readable for `n` doubles by contract.
        let u = unsafe { input(u, n, c"u is NULL or misaligned")? };
        p.inner.step(dt, substeps, u)
    })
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

    #[test]
    fn overlap_is_by_address_range() {
        let buffer = [0.0f64; 8];
        let p = buffer.as_ptr();
        // SAFETY: offsets within `buffer`.
        let at = |i| unsafe { p.add(i) };
        assert!(overlaps(p, 2, at(1), 2));
        assert!(!overlaps(p, 2, at(2), 2));
        assert!(!overlaps(at(2), 6, p, 2));
        assert!(overlaps(at(2), 6, p, 3));
        assert!(!overlaps(core::ptr::null(), 8, p, 8));
    }
}
