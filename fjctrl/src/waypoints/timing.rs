//! Time scaling: waypoint times from per-joint velocity, acceleration and
//! jerk limits, for a planner's path that comes without times or with times
//! the arm cannot follow.
//!
//! What is chosen: the trajectory stays the one of the module docs (degree-9
//! segments, knot velocities and accelerations by the parabola rule), and
//! only the segment durations `h_k` are picked. A segment's *limit ratio*
//! is the largest, over its joints and over [`GRID`] points of the segment,
//! of `|q̇|/v_max`, `(|q̈|/a_max)^½` and `(|q⁽³⁾|/j_max)^⅓`: each term scales
//! as `1/c` when the segment is stretched by `c`, so a ratio of 1 means the
//! segment touches a limit and a ratio `r` asks for a duration `h·r`.
//!
//! 1. Start from the rest-to-rest estimate per segment: the largest of
//!    `2.461 |Δq|/v_max`, `(9.372 |Δq|/a_max)^½` and `(78.75 |Δq|/j_max)^⅓`
//!    over the joints (the peaks of the degree-9 rest-to-rest profile's
//!    first three derivatives), at least [`MIN_SEGMENT`].
//! 2. [`SWEEPS`] Gauss–Seidel sweeps: each segment's duration becomes
//!    `h·r` (at least [`MIN_SEGMENT`]), its successors' times shifting
//!    with it. A segment's shape depends on its neighbours' durations
//!    (through the knot velocities), so the sweeps settle every segment
//!    near a ratio of 1, each with some joint at some limit.
//! 3. The largest ratio left, `r_max`, scales every duration when above 1.
//!    Uniform scaling divides every term of every ratio by the same factor,
//!    so afterwards no sampled point is above a limit.
//!
//! That is near time-optimal for this family of C⁴ trajectories (every
//! segment ends at a limit), not time-optimal along the path: a phase-plane
//! method (TOPP) would also re-shape the velocity profile inside segments.
//! Between grid points a derivative can exceed its sampled peak slightly:
//! the tests measure it on a 16 times finer grid.

use super::{WaypointError, WaypointSlices};

/// Points per segment at which limits are checked.
pub const GRID: usize = 64;

/// Gauss–Seidel sweeps over the segments.
pub const SWEEPS: usize = 12;

/// The shortest segment, s: a segment whose joints do not move still gets
/// this much time, so times increase strictly.
pub const MIN_SEGMENT: f64 = 1e-3;

/// A joint's bounds (velocity, acceleration, jerk): one type for time
/// scaling and for the set-point filter.
pub use crate::reference_filter::JointLimits;

/// Fills `times` (one entry per waypoint, `times[0] = start`) for the path
/// of `n` joints through `positions` (`positions[k·n + j]`), so that the
/// trajectory respects `limits[j]` for every joint j (see the module docs).
/// Nothing is allocated: `times` is the only storage used.
///
/// # Errors
/// Fewer than two waypoints, `positions` or `limits` of the wrong length, a
/// position or `start` not finite, a limit not finite and positive. On
/// error `times` is unspecified.
pub fn time_scale(
    n: usize,
    start: f64,
    positions: &[f64],
    limits: &[JointLimits],
    times: &mut [f64],
) -> Result<(), WaypointError> {
    let count = times.len();
    if count < 2 {
        return Err(WaypointError::TooFew { found: count });
    }
    if limits.len() != n {
        return Err(WaypointError::Length {
            field: "limits",
            found: limits.len(),
            expected: n,
        });
    }
    for (j, l) in limits.iter().enumerate() {
        if let Err(crate::reference_filter::FilterError::Limit { joint, field, .. }) = l.validate(j)
        {
            return Err(WaypointError::BadLimit { joint, field });
        }
    }
    if !start.is_finite() {
        return Err(WaypointError::NotFinite {
            field: "times",
            index: 0,
        });
    }
    // Rest-to-rest estimates, then a check of everything else by building
    // the trajectory once.
    times[0] = start;
    for k in 1..count {
        let h = rest_to_rest(n, positions, limits, k);
        times[k] = times[k - 1] + h;
    }
    WaypointSlices::new(n, times, positions, None, None)?;
    for _ in 0..SWEEPS {
        for k in 0..count - 1 {
            let r = segment_ratio(n, times, positions, limits, k);
            let h = times[k + 1] - times[k];
            let stretched = (h * r).max(MIN_SEGMENT);
            shift_from(times, k + 1, stretched - h);
        }
    }
    let r_max = (0..count - 1)
        .map(|k| segment_ratio(n, times, positions, limits, k))
        .fold(0.0, f64::max);
    if r_max > 1.0 {
        for k in (1..count).rev() {
            times[k] = start + (times[k] - start) * r_max;
        }
    }
    Ok(())
}

impl WaypointSlices<'_> {
    /// The largest limit ratio of the trajectory (see the module docs): 1
    /// or less when it respects `limits` (one per joint) at every checked
    /// point; `r` above 1 when every time must be stretched by `r` about
    /// the start for it to. NaN when `limits` has not one entry per joint.
    pub fn limit_ratio(&self, limits: &[JointLimits]) -> f64 {
        if limits.len() != self.n {
            return f64::NAN;
        }
        (0..self.len() - 1)
            .map(|k| ratio_on(self, limits, k))
            .fold(0.0, f64::max)
    }
}

/// Adds `dt` to `times[from..]`.
fn shift_from(times: &mut [f64], from: usize, dt: f64) {
    for t in &mut times[from..] {
        *t += dt;
    }
}

/// The rest-to-rest duration of segment `k − 1 → k` (module docs, step 1).
fn rest_to_rest(n: usize, positions: &[f64], limits: &[JointLimits], k: usize) -> f64 {
    let mut h = MIN_SEGMENT;
    for (j, l) in limits.iter().enumerate().take(n) {
        let (Some(a), Some(b)) = (positions.get((k - 1) * n + j), positions.get(k * n + j)) else {
            continue;
        };
        let d = libm::fabs(b - a);
        h = h
            .max(2.4609375 * d / l.velocity)
            .max(libm::sqrt(9.372 * d / l.acceleration))
            .max(libm::cbrt(78.75 * d / l.jerk));
    }
    h
}

/// Segment `k`'s limit ratio with the current `times` (checked finite and
/// increasing by the caller, so the trajectory exists).
fn segment_ratio(
    n: usize,
    times: &[f64],
    positions: &[f64],
    limits: &[JointLimits],
    k: usize,
) -> f64 {
    match WaypointSlices::new(n, times, positions, None, None) {
        Ok(w) => ratio_on(&w, limits, k),
        Err(_) => f64::INFINITY,
    }
}

/// Segment `k`'s limit ratio on trajectory `w`.
fn ratio_on(w: &WaypointSlices<'_>, limits: &[JointLimits], k: usize) -> f64 {
    let (t0, t1) = (w.times[k], w.times[k + 1]);
    let mut r: f64 = 0.0;
    for i in 0..=GRID {
        // The last point is taken just inside the segment: at t1 itself
        // the next segment (or the hold after the end) is sampled.
        let x = (i as f64 / GRID as f64).min(1.0 - 1e-12);
        let t = t0 + x * (t1 - t0);
        for (j, l) in limits.iter().enumerate() {
            let d = w.sample_joint(t, j);
            r = r
                .max(libm::fabs(d[1]) / l.velocity)
                .max(libm::sqrt(libm::fabs(d[2]) / l.acceleration))
                .max(libm::cbrt(libm::fabs(d[3]) / l.jerk));
        }
    }
    r
}

#[cfg(test)]
mod tests;
