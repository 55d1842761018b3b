//! Planning for a set-point: the check of a candidate segment, the search
//! for its duration, and the via point and move when no duration fits (see
//! the parent module's docs).

use super::{
    BISECTION_STEPS, CHECK_INTERVALS, CHECK_MARGIN, FilterError, FilterTiming, JointFilterState,
    MAX_DOUBLINGS, VIA_STEPS, sample,
};
use crate::waypoints::segment;

/// The largest peak ratio with which a check passes.
const PASS: f64 = 1.0 - CHECK_MARGIN;

/// The shortest remaining time of the running piece, as a fraction of
/// `min_duration`, that a via plan keeps as the segment's duration: over a
/// much shorter one, rounding in the coefficients would be amplified into
/// large derivatives (at 1/64 of 50 ms, jerk noise stays near 1e-3 rad/s³
/// per rad of position).
const VIA_MIN_REMAINING: f64 = 1.0 / 64.0;

/// The via segment's durations, in units of the running piece's remaining
/// time: 1 keeps that piece's timing (so fraction 0 is the piece itself);
/// 2 lets the segment carry the motion farther before it stops, which a
/// target running away faster than the limits allow needs.
const VIA_FACTORS: [f64; 2] = [1.0, 2.0];

/// The peaks of |velocity|, |acceleration| and |jerk| of the segment from
/// rest to rest over distance 1 in time 1: `630/256`, `1215/(49 √7)` and
/// `315/4` (at τ = 1/2, `1/2 ± 1/(2√7)` and 1/2).
const REST_TO_REST_PEAKS: [f64; 3] = [2.460_937_5, 9.371_976_218_494_103, 78.75];

/// `Σ_k |c_k| k!/(k − 4)!` of the move from rest to rest over distance 1:
/// a bound on every partial sum when [`crate::waypoints::evaluate`] computes its snap.
const MOVE_SNAP_SUM: f64 = 1.4e6;

/// What a set-point is planned into.
struct Chosen {
    /// The segment's duration, s.
    duration: f64,
    /// How far the segment's end lies from where the running piece stops
    /// to the target (1: the target itself).
    fraction: f64,
    /// The move from the via point to the target, s (0: none).
    move_duration: f64,
    /// The check's peak ratio of segment and move.
    peak_ratio: f64,
    /// Whether segment and move passed (see [`FilterTiming::within_limits`]).
    within_limits: bool,
}

impl Chosen {
    /// From the set-point to the hold at the target, s.
    fn arrival(&self) -> f64 {
        self.duration + self.move_duration
    }
}

/// Re-plans `joints` for the set-point `(t, target)` (see
/// [`super::ReferenceFilter::set_point`]); leaves everything as it was on
/// an error.
pub(super) fn plan(
    timing: &mut FilterTiming,
    joints: &mut [JointFilterState],
    t: f64,
    target: &[f64],
) -> Result<(), FilterError> {
    if !t.is_finite() {
        return Err(FilterError::TimeNotFinite);
    }
    if t < timing.start {
        return Err(FilterError::TimeBackwards {
            time: t,
            last: timing.start,
        });
    }
    if target.len() != joints.len() {
        return Err(FilterError::Length {
            field: "target",
            found: target.len(),
            expected: joints.len(),
        });
    }
    if let Some(joint) = target.iter().position(|q| !q.is_finite()) {
        return Err(FilterError::NotFinite {
            field: "target",
            joint,
        });
    }
    let chosen = Problem {
        timing,
        joints,
        t,
        target,
    }
    .choose()?;
    // Each joint's start and via point are read from the old state, so the
    // shared timing changes last.
    for (joint, &q) in joints.iter_mut().zip(target) {
        let start = sample(timing, joint, t);
        let via = end_position(timing, joint, t, q, chosen.fraction);
        joint.coefficients = segment(&start, &rest(via), chosen.duration);
        joint.via = via;
        joint.target = q;
    }
    *timing = FilterTiming {
        start: t,
        duration: chosen.duration,
        move_duration: chosen.move_duration,
        peak_ratio: chosen.peak_ratio,
        within_limits: chosen.within_limits,
        ..*timing
    };
    Ok(())
}

/// `q` at rest.
fn rest(q: f64) -> [f64; 5] {
    [q, 0.0, 0.0, 0.0, 0.0]
}

/// Whether `t` falls in the segment (not the move or the hold after it),
/// as [`sample`] decides it.
fn in_segment(timing: &FilterTiming, t: f64) -> bool {
    (t - timing.start) / timing.duration < 1.0
}

/// The time the piece running at `t` (segment or move) still has, s (≤ 0
/// when the target is held).
fn remaining(timing: &FilterTiming, t: f64) -> f64 {
    if in_segment(timing, t) {
        timing.start + timing.duration - t
    } else {
        timing.start + timing.duration + timing.move_duration - t
    }
}

/// The end of a new segment for joint target `q`: `fraction` of the way
/// from where the piece running at `t` stops at rest to `q`.
fn end_position(
    timing: &FilterTiming,
    joint: &JointFilterState,
    t: f64,
    q: f64,
    fraction: f64,
) -> f64 {
    if fraction >= 1.0 {
        return q;
    }
    let stop = if in_segment(timing, t) {
        joint.via
    } else {
        joint.target
    };
    stop + fraction * (q - stop)
}

/// A set-point against the filter's current state.
struct Problem<'p> {
    timing: &'p FilterTiming,
    joints: &'p [JointFilterState],
    t: f64,
    target: &'p [f64],
}

impl Problem<'_> {
    /// The check of the segment of `duration` to `fraction` of the way to
    /// the target: the largest of |q̇1d|/velocity, |q̈1d|/acceleration and
    /// |q1d⁽³⁾|/jerk over all joints, bounded between the check's points
    /// (see the module docs). Returns as soon as it exceeds `stop_above`;
    /// Err(joint) when that joint's segment is not finite.
    fn check(&self, duration: f64, fraction: f64, stop_above: f64) -> Result<f64, usize> {
        let h = duration / CHECK_INTERVALS as f64;
        let mut peak: f64 = 0.0;
        for (j, (joint, &q)) in self.joints.iter().zip(self.target).enumerate() {
            let start = sample(self.timing, joint, self.t);
            let end = end_position(self.timing, joint, self.t, q, fraction);
            let d = Derivatives::new(&segment(&start, &rest(end), duration), duration);
            let l = joint.limits;
            let per_limit = [1.0 / l.velocity, 1.0 / l.acceleration, 1.0 / l.jerk];
            let mut before = d.at(0.0);
            for i in 1..=CHECK_INTERVALS {
                let after = d.at(i as f64 / CHECK_INTERVALS as f64);
                for (k, per_limit) in per_limit.iter().enumerate() {
                    let (f0, d0) = (before[k], before[k + 1]);
                    let (f1, d1) = (after[k], after[k + 1]);
                    let ratio = interval_bound(f0, d0, f1, d1, h) * per_limit;
                    // Infinite or NaN: a segment that overflowed.
                    if !ratio.is_finite() {
                        return Err(j);
                    }
                    peak = peak.max(ratio);
                }
                if peak > stop_above {
                    return Ok(peak);
                }
                before = after;
            }
        }
        Ok(peak)
    }

    /// The plan for the set-point: the shortest duration in range whose
    /// segment to the target passes, else a via point and a move, else the
    /// candidate with the smallest excess.
    fn choose(&self) -> Result<Chosen, FilterError> {
        let (min, max) = (self.timing.min_duration, self.timing.max_duration);
        let remaining = remaining(self.timing, self.t);
        let mut best: Option<(f64, f64)> = None;
        let mut overflow = 0;
        let mut failed: Option<f64> = None;
        let mut passed = None;
        let mut candidate = min;
        'doubling: for _ in 0..MAX_DOUBLINGS {
            // The running piece's remaining time, when it lies between the
            // last candidate and this one.
            let extra =
                remaining > min && remaining < candidate && remaining > failed.unwrap_or(0.0);
            for d in extra
                .then_some(remaining)
                .into_iter()
                .chain(core::iter::once(candidate))
            {
                match self.check(d, 1.0, f64::INFINITY) {
                    Err(j) => overflow = j,
                    Ok(r) => {
                        if best.is_none_or(|(_, b)| r < b) {
                            best = Some((d, r));
                        }
                        if r <= PASS {
                            passed = Some((d, r));
                            break 'doubling;
                        }
                    }
                }
                failed = Some(d);
            }
            if candidate >= max {
                break;
            }
            candidate = (2.0 * candidate).min(max);
        }
        if let Some((mut hi, mut ratio)) = passed {
            if let Some(mut lo) = failed {
                for _ in 0..BISECTION_STEPS {
                    let mid = libm::sqrt(lo * hi);
                    match self.check(mid, 1.0, PASS) {
                        Ok(r) if r <= PASS => (hi, ratio) = (mid, r),
                        _ => lo = mid,
                    }
                }
            }
            return Ok(Chosen {
                duration: hi,
                fraction: 1.0,
                move_duration: 0.0,
                peak_ratio: ratio,
                within_limits: true,
            });
        }
        if let Some(chosen) = self.via(remaining) {
            return Ok(chosen);
        }
        match best {
            Some((duration, peak_ratio)) => Ok(Chosen {
                duration,
                fraction: 1.0,
                move_duration: 0.0,
                peak_ratio,
                within_limits: false,
            }),
            None => Err(FilterError::Overflow { joint: overflow }),
        }
    }

    /// The plan through a via point when no segment to the target passes:
    /// over the running piece's `remaining` time and over twice that, the
    /// via point farthest towards the target that passes, and the move from
    /// it; of the two, the one that arrives first. None when the piece is
    /// nearly over or neither has a via point that passes.
    fn via(&self, remaining: f64) -> Option<Chosen> {
        if remaining.is_nan() || remaining < VIA_MIN_REMAINING * self.timing.min_duration {
            return None;
        }
        let mut best: Option<Chosen> = None;
        for (k, factor) in VIA_FACTORS.into_iter().enumerate() {
            let duration = remaining * factor;
            // A new shape shorter than min_duration would bring the large
            // snap that min_duration is there to prevent; only the rest of
            // the running piece may be shorter.
            let new_shape = k > 0;
            if duration > self.timing.max_duration
                || (new_shape && duration < self.timing.min_duration)
            {
                continue;
            }
            let Some(c) = self.via_over(duration, k == 0) else {
                continue;
            };
            if best.as_ref().is_none_or(|b| c.arrival() < b.arrival()) {
                best = Some(c);
            }
        }
        best
    }

    /// The segment of `duration` to the via point farthest towards the
    /// target that passes, and the move from it. `rest_of_running`: the
    /// duration is the running piece's remaining time, so fraction 0 is the
    /// rest of that piece, as good as its own check (which a check on
    /// points of its own may put a little above 1, the tangent bound being
    /// pessimistic).
    fn via_over(&self, duration: f64, rest_of_running: bool) -> Option<Chosen> {
        let mut ratio = if rest_of_running && self.timing.within_limits {
            self.timing.peak_ratio
        } else {
            match self.check(duration, 0.0, PASS) {
                Ok(r) if r <= PASS => r,
                _ => return None,
            }
        };
        // Each derivative is affine in the fraction, so the fractions that
        // pass are one interval from 0: bisection finds its end.
        // Below min_duration, only the rest of the running piece itself
        // (fraction 0), for the same reason.
        let (mut lo, mut hi) = (0.0, 1.0);
        let steps = if duration < self.timing.min_duration {
            0
        } else {
            VIA_STEPS
        };
        for _ in 0..steps {
            let mid = 0.5 * (lo + hi);
            match self.check(duration, mid, PASS) {
                Ok(r) if r <= PASS => (lo, ratio) = (mid, r),
                _ => hi = mid,
            }
        }
        let (move_duration, move_ratio) = self.move_from_via(lo)?;
        Some(Chosen {
            duration,
            fraction: lo,
            move_duration,
            peak_ratio: ratio.max(move_ratio),
            within_limits: move_ratio <= 1.0,
        })
    }

    /// The shortest move in range from rest at the via points `fraction` of
    /// the way to the target, and its peak ratio (closed form: the move
    /// from rest to rest scales [`REST_TO_REST_PEAKS`]); None when a
    /// derivative of the move could overflow.
    fn move_from_via(&self, fraction: f64) -> Option<(f64, f64)> {
        let peaks = REST_TO_REST_PEAKS;
        let distance = |joint: &JointFilterState, q: f64| {
            libm::fabs(q - end_position(self.timing, joint, self.t, q, fraction))
        };
        let mut shortest: f64 = 0.0;
        for (joint, &q) in self.joints.iter().zip(self.target) {
            let (d, l) = (distance(joint, q), joint.limits);
            shortest = shortest
                .max(peaks[0] * d / l.velocity)
                .max(libm::sqrt(peaks[1] * d / l.acceleration))
                .max(libm::cbrt(peaks[2] * d / l.jerk));
        }
        if shortest == 0.0 {
            return Some((0.0, 0.0));
        }
        // A hair longer, so that rounding leaves every ratio at most 1.
        let (min, max) = (self.timing.min_duration, self.timing.max_duration);
        let duration = (shortest * (1.0 + 1e-12)).max(min).min(max);
        let inv = 1.0 / duration;
        let mut ratio: f64 = 0.0;
        for (joint, &q) in self.joints.iter().zip(self.target) {
            let (d, l) = (distance(joint, q), joint.limits);
            // Horner's partial sums for the move's snap stay below
            // MOVE_SNAP_SUM · d, then scaled by 1/T⁴.
            let scale = inv.max(1.0);
            if !(MOVE_SNAP_SUM * d * scale * scale * scale * scale).is_finite() {
                return None;
            }
            ratio = ratio
                .max(peaks[0] * d * inv / l.velocity)
                .max(peaks[1] * d * inv * inv / l.acceleration)
                .max(peaks[2] * d * inv * inv * inv / l.jerk);
        }
        Some((duration, ratio))
    }
}

/// A segment's velocity, acceleration, jerk and snap as polynomials in τ
/// with coefficients in time units. The check evaluates these at every
/// point of every candidate; it needs no position, and derived once per
/// segment they cost 30 multiply-adds a point, about a third of
/// [`crate::waypoints::evaluate`] with the scaling to time.
struct Derivatives {
    velocity: [f64; 9],
    acceleration: [f64; 8],
    jerk: [f64; 7],
    snap: [f64; 6],
}

impl Derivatives {
    /// From the segment's coefficients `c` on `τ ∈ [0, 1]` over `duration`.
    fn new(c: &[f64; 10], duration: f64) -> Self {
        /// The derivative in t of the polynomial in τ with coefficients `p`.
        fn derive<const M: usize>(p: &[f64], inv: f64) -> [f64; M] {
            core::array::from_fn(|k| p[k + 1] * (k + 1) as f64 * inv)
        }
        let inv = 1.0 / duration;
        let velocity = derive(c, inv);
        let acceleration = derive(&velocity, inv);
        let jerk = derive(&acceleration, inv);
        let snap = derive(&jerk, inv);
        Derivatives {
            velocity,
            acceleration,
            jerk,
            snap,
        }
    }

    /// Velocity, acceleration, jerk and snap at `τ`.
    fn at(&self, tau: f64) -> [f64; 4] {
        let horner = |p: &[f64]| p.iter().rev().fold(0.0, |acc, &pk| acc * tau + pk);
        [
            horner(&self.velocity),
            horner(&self.acceleration),
            horner(&self.jerk),
            horner(&self.snap),
        ]
    }
}

/// A bound on |f| over an interval `h` long with values `f0`, `f1` at its
/// ends and derivatives `d0`, `d1` there: the larger end and, where the
/// derivative changes sign inside, the value where the tangents at the
/// ends meet (above a smooth peak, which is concave there).
fn interval_bound(f0: f64, d0: f64, f1: f64, d1: f64, h: f64) -> f64 {
    let mut m = libm::fabs(f0).max(libm::fabs(f1));
    if (d0 > 0.0 && d1 < 0.0) || (d0 < 0.0 && d1 > 0.0) {
        let x = ((f1 - f0 - d1 * h) / (d0 - d1)).max(0.0).min(h);
        m = m.max(libm::fabs(f0 + d0 * x));
    }
    m
}
