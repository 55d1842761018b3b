//! The compiled-in models as the C caller sees them: a static table of
//! descriptors, one per [`fjctrl::dynamic::arms`] entry (so a model file
//! added to `models/` is here without any edit), with their names, joint
//! counts, constants and scenario references.

use core::ffi::{CStr, c_char};
use std::sync::OnceLock;

use fjcore::ReferenceSample;
use fjctrl::dynamic::{self, Arm};

use crate::slices::{copy, output, rows_mut, write_gains};
use crate::status::{
    Failure, FjStatus, bad_pointer, dynamic_failure, guard, guard_value, length, set_last_error,
};
use crate::{
    FJ_CONST_ACTUATOR_DAMPING, FJ_CONST_ACTUATOR_INERTIA, FJ_CONST_DEFAULT_GAINS,
    FJ_CONST_INITIAL_DQ1, FJ_CONST_INITIAL_Q1, FJ_CONST_INITIAL_X1, FJ_CONST_INITIAL_X2,
    FJ_CONST_POSITION_LOWER, FJ_CONST_POSITION_UPPER, FJ_CONST_STIFFNESS, FJ_CONST_TORQUE_LIMITS,
    FJ_GAIN_COUNT, FJ_REFERENCE_DERIVATIVES,
};
// In scope for the documentation's links.
#[cfg(doc)]
use crate::{fj_controller_reset, fj_controller_step};

/// A compiled-in model: static, never freed, compared by address.
pub struct FjModel {
    pub(crate) arm: &'static dyn Arm,
}

/// The descriptors, in [`dynamic::arms`] order (sorted by name), built on
/// first use; their addresses are what [`fj_model_at`] and
/// [`fj_model_find`] hand out and [`known_model`] recognises.
fn models() -> &'static [FjModel] {
    static MODELS: OnceLock<Box<[FjModel]>> = OnceLock::new();
    MODELS.get_or_init(|| dynamic::arms().iter().map(|&arm| FjModel { arm }).collect())
}

/// The model behind `ptr`, if it is one of this library's descriptors
/// (found by address: a stale or foreign pointer is refused, never read).
pub(crate) fn known_model(ptr: *const FjModel) -> Result<&'static FjModel, Failure> {
    models()
        .iter()
        .find(|m| core::ptr::eq(*m, ptr))
        .ok_or(bad_pointer(
            c"the model pointer is NULL or not one returned by fj_model_at/fj_model_find",
        ))
}

/// The doubles of constant `which` (`FJ_CONST_*`) of an N-joint model.
fn constant_len(which: u32, n: usize) -> Result<usize, Failure> {
    match which {
        FJ_CONST_DEFAULT_GAINS => Ok(FJ_GAIN_COUNT as usize * n),
        FJ_CONST_STIFFNESS
        | FJ_CONST_ACTUATOR_INERTIA
        | FJ_CONST_ACTUATOR_DAMPING
        | FJ_CONST_TORQUE_LIMITS
        | FJ_CONST_POSITION_LOWER
        | FJ_CONST_POSITION_UPPER
        | FJ_CONST_INITIAL_Q1
        | FJ_CONST_INITIAL_DQ1
        | FJ_CONST_INITIAL_X1
        | FJ_CONST_INITIAL_X2 => Ok(n),
        _ => Err(Failure::new(
            FjStatus::BadArgument,
            c"unknown constant: use one of the FJ_CONST_* values",
        )),
    }
}

/// Writes constant `which` of `arm` into `out` (its length checked against
/// [`constant_len`]).
fn constant(arm: &dyn Arm, which: u32, out: &mut [f64]) -> Result<(), Failure> {
    let absent = |what| Failure::new(FjStatus::NotAvailable, what);
    let s = arm.scenario();
    match which {
        FJ_CONST_DEFAULT_GAINS => write_gains(&arm.default_gains(), out, arm.joints()),
        FJ_CONST_STIFFNESS => copy(out, arm.stiffness()),
        FJ_CONST_ACTUATOR_INERTIA => copy(out, arm.actuator_inertia()),
        FJ_CONST_ACTUATOR_DAMPING => copy(out, arm.actuator_damping()),
        FJ_CONST_TORQUE_LIMITS => match arm.torque_limits() {
            Some(l) => copy(out, l),
            None => Err(absent(c"the model file gives no torque limits")),
        },
        FJ_CONST_POSITION_LOWER | FJ_CONST_POSITION_UPPER => match arm.position_limits() {
            Some(l) => {
                if out.len() != l.len() {
                    return Err(length(c"the output length is not the model's joint count"));
                }
                for (o, (lo, hi)) in out.iter_mut().zip(l) {
                    *o = if which == FJ_CONST_POSITION_LOWER {
                        *lo
                    } else {
                        *hi
                    };
                }
                Ok(())
            }
            None => Err(absent(c"the model file gives no position limits")),
        },
        FJ_CONST_INITIAL_Q1 => copy(out, s.q1),
        FJ_CONST_INITIAL_DQ1 => copy(out, s.dq1),
        FJ_CONST_INITIAL_X1 => copy(out, s.x1),
        FJ_CONST_INITIAL_X2 => copy(out, s.x2),
        _ => constant_len(which, arm.joints()).map(|_| ()),
    }
}

/// How many models are compiled in (one per file of `models/`).
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_count() -> usize {
    guard_value(0, || models().len())
}

/// The `index`-th model, sorted by name (0-based); NULL past the last.
#[unsafe(no_mangle)]
pub extern "C" fn fj_model_at(index: usize) -> *const FjModel {
    guard_value(core::ptr::null(), || {
        models()
            .get(index)
            .map_or(core::ptr::null(), |m| m as *const FjModel)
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
        let model = models()
            .iter()
            .find(|m| m.arm.c_name() == name)
            .ok_or(Failure::new(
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
        Ok(m) => m.arm.c_name().as_ptr(),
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
        Ok(m) => m.arm.joints(),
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
        if constant_len(which, m.arm.joints())? != len {
            return Err(length(
                c"the output length is not the constant's (N, or 6*N for the gains)",
            ));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the output array is NULL or misaligned")? };
        constant(m.arm, which, out)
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
        out[0] = m.arm.scenario().duration;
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
        let n = m.arm.joints();
        if len != FJ_REFERENCE_DERIVATIVES as usize * n {
            return Err(length(c"the reference array must hold 5*N doubles"));
        }
        // SAFETY: writable for `len` doubles by contract.
        let out = unsafe { output(out, len, c"the reference array is NULL or misaligned")? };
        if !t.is_finite() {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"the reference's time t is NaN or infinite",
            ));
        }
        let mut sample = ReferenceSample::from_array(rows_mut::<5>(out, n));
        m.arm.reference(t, &mut sample).map_err(dynamic_failure)
    })
}
