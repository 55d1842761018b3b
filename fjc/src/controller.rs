//! Controllers behind the opaque handle: a model's
//! [`fjctrl::dynamic::ArmController`] (observers p1, p2, gains, torque
//! limits) and whether it has been reset since it was made.

use fjctrl::drive::{Compensation, MAX_DELAY, loop_delay};
use fjctrl::dynamic::ArmController;

use crate::FJ_GAIN_COUNT;
use crate::model::{FjModel, known_model};
use crate::slices::{
    copy, drive_of, free_handle, gains_of, input, optional_output, output, overlaps, reference_of,
    write_gains,
};
use crate::status::{
    Failure, FjStatus, bad_pointer, drive_failure, dynamic_failure, guard, length, set_last_error,
};

/// A controller of one model: observers p1, p2, gains, torque limits.
/// Made by [`fj_controller_create`], freed by [`fj_controller_destroy`].
/// Not synchronised: use one handle from one thread at a time.
pub struct FjController {
    model: &'static FjModel,
    inner: Box<dyn ArmController>,
    /// False until the first [`fj_controller_reset`]: stepping before it
    /// is [`FjStatus::NotReset`], as the observers have no start yet.
    is_reset: bool,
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

impl FjController {
    /// N, the joints.
    fn joints(&self) -> usize {
        self.inner.joints()
    }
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
        let n = m.arm.joints();
        let gains = if gains.is_null() {
            None
        } else {
            if gains_len != FJ_GAIN_COUNT as usize * n {
                return Err(length(c"the gains array must hold 6*N doubles"));
            }
            // SAFETY: readable for `gains_len` doubles by contract.
            Some(unsafe { input(gains, gains_len, c"the gains array is misaligned")? })
        };
        let inner = m
            .arm
            .controller(gains.map(|g| gains_of(g, n)).as_ref())
            .map_err(dynamic_failure)?;
        let handle = Box::into_raw(Box::new(FjController {
            model: m,
            inner,
            is_reset: false,
        }));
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
        if n != c.joints() {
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
        c.inner
            .reset(q1, x1, &reference_of(r, n))
            .map_err(dynamic_failure)?;
        c.is_reset = true;
        Ok(())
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
        if n != c.joints() {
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
        if !c.is_reset {
            return Err(Failure::new(
                FjStatus::NotReset,
                c"call fj_controller_reset with the first measurement before stepping",
            ));
        }
        c.inner
            .step(dt, q1, x1, &reference_of(r, n), u)
            .map_err(dynamic_failure)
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
        if len != FJ_GAIN_COUNT as usize * c.joints() {
            return Err(length(c"the gains array must hold 6*N doubles"));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the gains array is NULL or misaligned")? };
        write_gains(&c.inner.gains(), out, c.joints())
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
        let n = c.joints();
        if len != FJ_GAIN_COUNT as usize * n {
            return Err(length(c"the gains array must hold 6*N doubles"));
        }
        // SAFETY: readable for `len` doubles by contract.
        let gains = unsafe { input(gains, len, c"the gains array is NULL or misaligned")? };
        c.inner
            .set_gains(&gains_of(gains, n))
            .map_err(dynamic_failure)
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
        if n != c.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        if has_limits.is_null() || !has_limits.is_aligned() {
            return Err(bad_pointer(c"has_limits is NULL or misaligned"));
        }
        // SAFETY: writable for `n` doubles by contract.
        let out = unsafe { output(out, n, c"the limits array is NULL or misaligned")? };
        let limits = c.inner.torque_limits();
        if let Some(l) = limits {
            copy(out, l)?;
        }
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe { has_limits.write(limits.is_some()) };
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
            return c.inner.set_torque_limits(None).map_err(dynamic_failure);
        }
        if n != c.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        // SAFETY: readable for `n` doubles by contract.
        let limits = unsafe { input(limits, n, c"the limits array is misaligned")? };
        c.inner
            .set_torque_limits(Some(limits))
            .map_err(dynamic_failure)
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
        if n != c.joints() {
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
        let (a, b) = c.inner.observer_states();
        copy(p1, a)?;
        copy(p2, b)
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

/// Tells the controller the drive between its torque and the arm
/// (`fjcore::Drive`, `fjctrl::Controller::drive`): the actuation `delay`
/// (control periods, whole plus a fraction: the torque computed at t_k
/// acts from t_k + delay·T), the `measurement_delay` (periods: the
/// readings at t_k are the arm's at t_k − measurement_delay·T), the
/// Coulomb friction of each motor and link joint and the viscous friction
/// of each link joint (`motor_coulomb`, `link_coulomb`, N·m;
/// `link_viscous`, N·m·s/rad; N = `n` doubles each, every value finite and
/// ≥ 0; a NULL array is all zeros) and `friction_velocity` (rad/s, finite
/// > 0, e.g. 1e-3), over which the Coulomb terms `c·tanh(w /
/// friction_velocity)` are regularised.
///
/// With a loop delay (delay + measurement_delay > 0, at most
/// `FJ_MAX_DELAY` periods) each [`fj_controller_step`] feeds the observers
/// the torque that acts on the measured interval and, as
/// [`fj_controller_set_compensation`] says, evaluates the law at the state
/// predicted one loop delay ahead and adds the motor friction's
/// feed-forward; the dt of those steps is the control period T the delays
/// are counted in. A new controller's drive is ideal (all zeros,
/// friction_velocity 1e-3). The observers and the torques sent are kept.
/// Out-of-range values are `FJ_STATUS_BAD_DRIVE` and change nothing.
/// Allocates: call it when configuring, not in the loop.
///
/// # Safety
/// `controller` is NULL or a live handle; each friction array NULL or
/// readable for `n` doubles.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fj_controller_set_drive(
    controller: *mut FjController,
    delay: f64,
    measurement_delay: f64,
    motor_coulomb: *const f64,
    link_coulomb: *const f64,
    link_viscous: *const f64,
    n: usize,
    friction_velocity: f64,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        if n != c.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        // SAFETY: each friction array NULL or readable for `n` doubles by
        // contract.
        let d = unsafe {
            drive_of(
                (delay, measurement_delay),
                [motor_coulomb, link_coulomb, link_viscous],
                n,
                friction_velocity,
            )?
        };
        d.validate(n).map_err(drive_failure)?;
        if loop_delay(&d) > MAX_DELAY as f64 {
            return Err(Failure::new(
                FjStatus::BadDrive,
                c"delay + measurement_delay is beyond FJ_MAX_DELAY periods",
            ));
        }
        c.inner.set_drive(&d.as_ref()).map_err(dynamic_failure)
    })
}

/// The drive the controller assumes ([`fj_controller_set_drive`]): writes
/// the delays to `*delay` and `*measurement_delay` (periods), the friction
/// to `motor_coulomb`, `link_coulomb`, `link_viscous` (`n` = N doubles
/// each) and the regularisation velocity to `*friction_velocity`; a NULL
/// output is skipped.
///
/// # Safety
/// `controller` is NULL or a live handle; each scalar output NULL or
/// writable; each array NULL or writable for `n` doubles, no two
/// overlapping.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fj_controller_drive(
    controller: *const FjController,
    delay: *mut f64,
    measurement_delay: *mut f64,
    motor_coulomb: *mut f64,
    link_coulomb: *mut f64,
    link_viscous: *mut f64,
    n: usize,
    friction_velocity: *mut f64,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        if n != c.joints() {
            return Err(length(c"n is not the controller's joint count"));
        }
        let arrays = [motor_coulomb, link_coulomb, link_viscous];
        for (i, a) in arrays.iter().enumerate() {
            for b in &arrays[i + 1..] {
                if overlaps(*a, n, *b, n) {
                    return Err(bad_pointer(c"two of the friction arrays overlap"));
                }
            }
        }
        // SAFETY: each non-null output writable for its length by contract;
        // the arrays overlap no other (checked above).
        let (delay, measurement_delay, friction_velocity, mc, lc, lv) = unsafe {
            (
                optional_output(delay, 1, c"delay is misaligned")?,
                optional_output(measurement_delay, 1, c"measurement_delay is misaligned")?,
                optional_output(friction_velocity, 1, c"friction_velocity is misaligned")?,
                optional_output(motor_coulomb, n, c"motor_coulomb is misaligned")?,
                optional_output(link_coulomb, n, c"link_coulomb is misaligned")?,
                optional_output(link_viscous, n, c"link_viscous is misaligned")?,
            )
        };
        let d = c.inner.drive();
        let scalars = [
            (delay, core::slice::from_ref(&d.delay)),
            (
                measurement_delay,
                core::slice::from_ref(&d.measurement_delay),
            ),
            (
                friction_velocity,
                core::slice::from_ref(&d.friction_velocity),
            ),
        ];
        let fields = [
            (mc, d.motor_coulomb),
            (lc, d.link_coulomb),
            (lv, d.link_viscous),
        ];
        for (out, v) in scalars.into_iter().chain(fields) {
            // A NULL output (empty here) is skipped.
            if !out.is_empty() {
                copy(out, v)?;
            }
        }
        Ok(())
    })
}

/// What each step does about the drive ([`fj_controller_set_drive`]):
/// `predict` evaluates the law at the state predicted one loop delay
/// ahead (the default, true), `friction_feedforward` adds the drive's
/// motor Coulomb friction at the motor-velocity estimate to u (the
/// default, true). With an ideal drive neither changes a step but the
/// feed-forward of a drive with friction and no delay. Cannot fail but for
/// a bad handle.
///
/// # Safety
/// `controller` is NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_set_compensation(
    controller: *mut FjController,
    predict: bool,
    friction_feedforward: bool,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live, exclusively used handle by contract.
        let c = unsafe { self::controller(controller)? };
        c.inner.set_compensation(Compensation {
            predict,
            friction_feedforward,
        });
        Ok(())
    })
}

/// What each step does about the drive ([`fj_controller_set_compensation`]):
/// writes it to `*predict` and `*friction_feedforward`.
///
/// # Safety
/// `controller` is NULL or a live handle; `predict` and
/// `friction_feedforward` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fj_controller_compensation(
    controller: *const FjController,
    predict: *mut bool,
    friction_feedforward: *mut bool,
) -> FjStatus {
    guard(|| {
        // SAFETY: NULL or a live handle by contract.
        let c = unsafe { controller_ref(controller)? };
        for p in [predict, friction_feedforward] {
            if p.is_null() || !p.is_aligned() {
                return Err(bad_pointer(
                    c"predict or friction_feedforward is NULL or misaligned",
                ));
            }
        }
        let k = c.inner.compensation();
        // SAFETY: non-null and aligned (checked above), writable by contract.
        unsafe {
            predict.write(k.predict);
            friction_feedforward.write(k.friction_feedforward);
        }
        Ok(())
    })
}
