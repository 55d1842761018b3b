//! The C caller's pointers as checked slices, the flat layouts of the
//! gains (`g[k·N + i]`, 6·N) and reference samples (`r[k·N + i]`, 5·N) as
//! their rows of N, and the freeing of handles.

use core::ffi::CStr;
use std::panic::{AssertUnwindSafe, catch_unwind};

use fjcore::{Drive, Gains, ReferenceSample};

use crate::status::{Failure, bad_pointer, length};

/// `ptr` as a slice of `len` doubles to read.
///
/// # Safety
/// `ptr`, when not NULL and aligned, points to `len` readable doubles that
/// nothing writes during `'a`.
pub(crate) unsafe fn input<'a>(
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

/// [`input`], or `None` for NULL (an input the caller leaves out).
///
/// # Safety
/// As [`input`].
pub(crate) unsafe fn optional_input<'a>(
    ptr: *const f64,
    len: usize,
    what: &'static CStr,
) -> Result<Option<&'a [f64]>, Failure> {
    if ptr.is_null() {
        return Ok(None);
    }
    // SAFETY: non-null; the rest is the caller's contract, as for `input`.
    unsafe { input(ptr, len, what) }.map(Some)
}

/// A drive from the C caller's values: its delays, the three per-joint
/// friction arrays of `n` doubles (`motor_coulomb`, `link_coulomb`,
/// `link_viscous`; NULL: zeros) and the regularisation velocity. Copied,
/// not yet checked ([`fjcore::Drive::validate`]).
///
/// # Safety
/// Each friction pointer is NULL or readable for `n` doubles.
pub(crate) unsafe fn drive_of(
    (delay, measurement_delay): (f64, f64),
    [motor_coulomb, link_coulomb, link_viscous]: [*const f64; 3],
    n: usize,
    friction_velocity: f64,
) -> Result<Drive<Vec<f64>>, Failure> {
    // SAFETY: each NULL or readable for `n` doubles by contract.
    let (mc, lc, lv) = unsafe {
        (
            optional_input(motor_coulomb, n, c"motor_coulomb is misaligned")?,
            optional_input(link_coulomb, n, c"link_coulomb is misaligned")?,
            optional_input(link_viscous, n, c"link_viscous is misaligned")?,
        )
    };
    let values = |v: Option<&[f64]>| v.map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
    Ok(Drive {
        delay,
        measurement_delay,
        motor_coulomb: values(mc),
        link_coulomb: values(lc),
        link_viscous: values(lv),
        friction_velocity,
    })
}

/// `ptr` as a slice of `len` doubles to write.
///
/// # Safety
/// `ptr`, when not NULL and aligned, points to `len` writable doubles that
/// nothing else reads or writes during `'a`.
pub(crate) unsafe fn output<'a>(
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
pub(crate) unsafe fn optional_output<'a>(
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
pub(crate) fn overlaps(a: *const f64, a_len: usize, b: *const f64, b_len: usize) -> bool {
    if a.is_null() || b.is_null() {
        return false;
    }
    let size = core::mem::size_of::<f64>();
    let (a, b) = (a as usize, b as usize);
    a < b.saturating_add(b_len.saturating_mul(size))
        && b < a.saturating_add(a_len.saturating_mul(size))
}

/// Frees a handle made by `Box::into_raw`; NULL is ignored, and a panic in
/// a destructor stays on this side of the boundary.
///
/// # Safety
/// `handle` is NULL or from `Box::into_raw` and not yet freed.
pub(crate) unsafe fn free_handle<T>(handle: *mut T) {
    if handle.is_null() {
        return;
    }
    // SAFETY: by this function's contract.
    let boxed = unsafe { Box::from_raw(handle) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}

/// The flat layout `flat[k·n + i]` as its K rows of n (sub-slices, no
/// copy). The caller has checked `flat.len() == K·n`; rows past the end of
/// a shorter `flat` would be empty.
pub(crate) fn rows<const K: usize>(flat: &[f64], n: usize) -> [&[f64]; K] {
    let mut chunks = flat.chunks_exact(n.max(1));
    core::array::from_fn(|_| chunks.next().unwrap_or(&[]))
}

/// [`rows`], to write.
pub(crate) fn rows_mut<const K: usize>(flat: &mut [f64], n: usize) -> [&mut [f64]; K] {
    let mut chunks = flat.chunks_exact_mut(n.max(1));
    core::array::from_fn(|_| chunks.next().unwrap_or(&mut []))
}

/// Writes joint j's `sample(j)` (q1d and its four derivatives) into the
/// flat reference `out` of `n` joints, `out[k·n + j]`.
pub(crate) fn write_reference(out: &mut [f64], n: usize, sample: impl Fn(usize) -> [f64; 5]) {
    let mut rows = rows_mut::<5>(out, n);
    for j in 0..n {
        for (row, value) in rows.iter_mut().zip(sample(j)) {
            if let Some(slot) = row.get_mut(j) {
                *slot = value;
            }
        }
    }
}

/// Copies `values` into `out`, which has been checked to hold as many
/// (a mismatch is a length error, not a panic).
pub(crate) fn copy(out: &mut [f64], values: &[f64]) -> Result<(), Failure> {
    if out.len() != values.len() {
        return Err(length(
            c"an array's length is not the model's joint count (or 5 or 6 times it)",
        ));
    }
    out.copy_from_slice(values);
    Ok(())
}

/// The flat gains `g[k·N + i]` (6·N doubles, `FJ_GAIN_*` order) as rows.
pub(crate) fn gains_of(flat: &[f64], n: usize) -> Gains<&[f64]> {
    Gains::from_array(rows::<6>(flat, n))
}

/// The flat reference sample `r[k·N + i]` (5·N doubles) as rows.
pub(crate) fn reference_of(flat: &[f64], n: usize) -> ReferenceSample<&[f64]> {
    ReferenceSample::from_array(rows::<5>(flat, n))
}

/// Writes `gains` into `out` in the flat gains layout `out[k·N + i]`
/// (`out` holds 6·N doubles).
pub(crate) fn write_gains(gains: &Gains<&[f64]>, out: &mut [f64], n: usize) -> Result<(), Failure> {
    for (row, values) in rows_mut::<6>(out, n).into_iter().zip(gains.to_array()) {
        copy(row, values)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn flat_layouts_split_into_rows() {
        let flat: Vec<f64> = (0..6).map(f64::from).collect();
        assert_eq!(
            rows::<3>(&flat, 2),
            [&[0.0, 1.0][..], &[2.0, 3.0], &[4.0, 5.0]]
        );
        let empty: &[f64] = &[];
        assert_eq!(rows::<2>(&[], 0), [empty, empty]);
        let mut out = vec![0.0; 4];
        let [a, b] = rows_mut::<2>(&mut out, 2);
        a.copy_from_slice(&[1.0, 2.0]);
        b.copy_from_slice(&[3.0, 4.0]);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0]);
    }
}
