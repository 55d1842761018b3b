//! A streamed set-point filter: the reference q1d, continuous to the fourth
//! derivative, from set-points that arrive irregularly.
//!
//! A teleoperation device or a higher loop sends joint set-points at its own
//! pace (50–500 Hz, with gaps and steps) while the controller runs faster
//! and differentiates q1d up to q1d⁽⁴⁾: a set-point fed through as it is,
//! or joined by a spline of lower order, turns every arrival into a torque
//! spike. [`ReferenceFilter`] turns the stream into a reference that is C⁴
//! everywhere and keeps every joint's velocity, acceleration and jerk
//! within its [`JointLimits`].
//!
//! # How it works
//! The filter holds one *segment*: per joint, the polynomial of degree 9
//! that [`crate::waypoints`] puts between two waypoints, fixed by the
//! position and its first four derivatives at both ends, over a duration T
//! shared by all joints.
//!
//! - **Re-planning.** A set-point `(t, target)` reads the reference at `t`:
//!   position, velocity, acceleration, jerk and snap per joint. The new
//!   segment starts from exactly these five values and ends at the target
//!   at rest (the four derivatives zero) T later. So the reference never
//!   jumps in any of the five values the law reads, however the set-points
//!   jump.
//! - **Holding.** Between set-points the filter samples the segment; once it
//!   has ended, it holds the target at rest, which the segment reaches with
//!   all four derivatives zero, so the hold joins it C⁴ too.
//! - **One duration for all joints.** T is the longest any joint needs, so
//!   all joints arrive together, and a step from rest moves along a
//!   straight line in joint space (every joint runs the same shape, scaled
//!   by its own distance).
//! - **The duration.** T is the shortest duration in
//!   `[min_duration, max_duration]` on which every joint keeps
//!   |q̇1d| ≤ velocity, |q̈1d| ≤ acceleration and |q1d⁽³⁾| ≤ jerk. The
//!   shortest duration ([`DEFAULT_MIN_DURATION`], 50 ms, by default) is how
//!   much the filter smooths at least: a step smaller than the limits ask
//!   for still takes that long, which also bounds the jerk and snap of
//!   tiny, fast set-point changes: a step `d` from rest has at most jerk
//!   `78.75 d / min_duration³` and snap `623 d / min_duration⁴`.
//!
//! # When no segment to the target fits the limits
//! From a moving state a single segment may not reach the target within
//! the limits at any duration: the segment's shape is fixed by its ten
//! conditions, and a longer one carries the start's acceleration, jerk and
//! snap further before it turns back. A target that jumps while the
//! reference moves near its limits, or that moves farther while a step is
//! still speeding up, often leaves no duration at all: in the tests'
//! random streams with a step at one set-point in three, half the plans.
//! The filter then keeps the limits by planning two pieces. The segment
//! ends at rest at a *via* point on the line from where the running piece
//! (segment or move) would have stopped to the new target, as far along it
//! as the limits allow (bisection on the fraction of the way); a *move*
//! from rest at the via point to rest at the target follows. The segment
//! takes the running piece's remaining time, where fraction 0 is the
//! running piece itself, which passed its check, so a via point always
//! exists; it also tries twice that time, which carries the motion farther
//! before it stops, and keeps the plan that arrives first. Every piece
//! starts with the five values its predecessor ends with, so the reference
//! stays C⁴. Where even that fails (the running piece nearly over, or
//! outside the limits itself, or a move from rest that needs more than
//! `max_duration`), the filter takes the candidate duration with the
//! smallest excess and says so: [`FilterTiming::within_limits`] is false
//! and [`FilterTiming::peak_ratio`] tells by how much.
//!
//! # The check and the search
//! A *check* of a candidate duration plans every joint's segment and
//! evaluates it at [`CHECK_INTERVALS`] + 1 evenly spaced points. Between
//! two neighbouring points it bounds velocity, acceleration and jerk by the
//! larger end value and, where the derivative of the checked quantity
//! changes sign inside, by the value where the tangents at both ends meet
//! (the derivatives come with the same evaluation: acceleration for
//! velocity, jerk for acceleration, snap for jerk). Near a smooth peak the
//! tangents lie above the curve, so the limits hold between the points,
//! not only on them (see *Tolerances*).
//!
//! The search doubles the candidate from `min_duration` until a check
//! passes or `max_duration` is reached (at most 21 checks, as
//! `max_duration / min_duration ≤ MAX_DURATION_RATIO = 2^20`); it also
//! tries the running piece's remaining time where that lies in range,
//! since with an unchanged target it reproduces the running piece.
//! [`BISECTION_STEPS`] halvings (geometric means) of the bracket then put
//! T within a factor `2^(1/64)` (1.1 %) above the shortest duration that
//! passes (the shortest of the first feasible stretch the doubling meets).
//! The via fraction takes [`VIA_STEPS`] halvings (resolution 1/256) for
//! each of the two durations, plus a check of fraction 0 for the longer
//! one; the move from rest has a closed form.
//!
//! # Cost
//! Per set-point at most [`MAX_CHECKS`] = 46 checks. One check costs, per
//! joint, one evaluation of the running plan (the start), one segment
//! solution, and velocity, acceleration, jerk and snap at
//! `CHECK_INTERVALS + 1 = 33` points (30 multiply-adds a point, from
//! coefficients derived once per segment). So at most 46 segment
//! solutions, 46 evaluations and 46 · 33 = 1518 points per joint, plus one
//! solution and one evaluation per joint to store the result. No
//! allocation, and no loop whose length depends on the data. A sample
//! costs one evaluation ([`crate::waypoints`]' degree-9 polynomial with
//! its four derivatives) per joint.
//!
//! # Tolerances
//! A check passes a candidate only with every bound at most
//! `1 − CHECK_MARGIN` (99.9 %) of its limit. The tangent bound can fall
//! short of the curve where an inflection lies close to a peak; in the
//! tests' 18,000 random plans the curve, sampled 64 times finer than the
//! check, rose at most 2.4e-4 of the limit above the check's bound, a
//! quarter of the margin. So where [`FilterTiming::within_limits`] is true
//! the limits hold, to within [`LIMIT_TOLERANCE`] (rounding), which is what
//! the tests assert on that finer grid and at 1 kHz.
//!
//! # Times
//! Set-point times must not decrease (an equal time re-plans from the same
//! state). Sampling before the last set-point's time gives the state at
//! that time (it is clamped, not extrapolated backwards); before the first
//! set-point, after the plan, and at a NaN time, the target held at rest
//! (the start position before any set-point).
//!
//! Everything here is allocation-free, panic-free and `no_std`. The state
//! is plain data ([`FilterTiming`] and one [`JointFilterState`] per joint),
//! so [`ReferenceFilterSlices`] runs the same filter over storage the caller
//! owns for a number of joints known at run time.
//!
//! # Example
//! ```
//! use fjctrl::reference_filter::{FilterLimits, JointLimits, ReferenceFilter};
//!
//! let joint = JointLimits { velocity: 2.0, acceleration: 10.0, jerk: 100.0 };
//! let mut filter = ReferenceFilter::new([0.0, 0.0], FilterLimits::new([joint; 2]))?;
//! filter.set_point(0.0, [0.5, -0.2])?;
//! // What the controller reads at 1 kHz between set-points.
//! let s = filter.sample(0.1);
//! assert!(s.q1d_dot[0] > 0.0 && s.q1d_dot[0] <= 2.0);
//! // The next set-point re-plans from the reference at 0.12 s.
//! let before = filter.sample(0.12);
//! filter.set_point(0.12, [0.6, 0.0])?;
//! assert!((filter.sample(0.12).q1d_d4[0] - before.q1d_d4[0]).abs() < 1e-9);
//! assert!(filter.within_limits());
//! # Ok::<(), fjctrl::reference_filter::FilterError>(())
//! ```

use crate::reference::ReferenceSample;
use crate::waypoints::evaluate;

mod error;
mod plan;

pub use error::FilterError;

/// The default shortest segment, s (see the module docs).
pub const DEFAULT_MIN_DURATION: f64 = 0.05;

/// The default longest segment, s.
pub const DEFAULT_MAX_DURATION: f64 = 60.0;

/// The largest `max_duration / min_duration` accepted: `2^20`, which caps
/// the doubling part of the search at 21 checks.
pub const MAX_DURATION_RATIO: f64 = 1_048_576.0;

/// Intervals between the points at which a candidate segment is checked.
pub const CHECK_INTERVALS: usize = 32;

/// Halvings of the bracket around the shortest duration that passes.
pub const BISECTION_STEPS: usize = 6;

/// Halvings of the via point's fraction of the way to the target.
pub const VIA_STEPS: usize = 8;

/// Checks per set-point at most: 21 doublings, the running piece's
/// remaining time, the bisection, and the via point's fraction for two
/// durations (one check of fraction 0 and the halvings each).
pub const MAX_CHECKS: usize = MAX_DOUBLINGS + 1 + BISECTION_STEPS + 2 * (1 + VIA_STEPS);

/// Doublings of the candidate duration at most: `log2(MAX_DURATION_RATIO)
/// + 1`.
const MAX_DOUBLINGS: usize = 21;

/// The share of each limit a check keeps free: a candidate passes only
/// with every bound at most `1 − CHECK_MARGIN` of its limit, which covers
/// what the curve may rise above the check's bound between its points.
pub const CHECK_MARGIN: f64 = 1e-3;

/// How far (relative) velocity, acceleration or jerk may exceed its limit
/// where the filter reports the plan within the limits: rounding (see the
/// module docs).
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// One joint's bounds on the reference the filter makes.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct JointLimits {
    /// Largest |q̇1d|, rad/s.
    pub velocity: f64,
    /// Largest |q̈1d|, rad/s².
    pub acceleration: f64,
    /// Largest |q1d⁽³⁾|, rad/s³.
    pub jerk: f64,
}

impl JointLimits {
    /// Checks that every limit is a finite number > 0; `joint` names the
    /// joint in the error.
    ///
    /// # Errors
    /// [`FilterError::Limit`] for the first limit that is not.
    pub fn validate(&self, joint: usize) -> Result<(), FilterError> {
        for (field, value) in [
            ("velocity", self.velocity),
            ("acceleration", self.acceleration),
            ("jerk", self.jerk),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(FilterError::Limit {
                    joint,
                    field,
                    value,
                });
            }
        }
        Ok(())
    }
}

/// What [`ReferenceFilter::new`] limits the reference by: the joints'
/// bounds and the range of segment durations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterLimits<const N: usize> {
    /// Per-joint bounds.
    pub joints: [JointLimits; N],
    /// The shortest segment, s: the least smoothing (see the module docs).
    pub min_duration: f64,
    /// The longest segment, s.
    pub max_duration: f64,
}

impl<const N: usize> FilterLimits<N> {
    /// The joints' bounds with [`DEFAULT_MIN_DURATION`] and
    /// [`DEFAULT_MAX_DURATION`].
    pub const fn new(joints: [JointLimits; N]) -> Self {
        FilterLimits {
            joints,
            min_duration: DEFAULT_MIN_DURATION,
            max_duration: DEFAULT_MAX_DURATION,
        }
    }
}

/// The part of a filter's state that all joints share: the range of
/// durations, the plan's times, and how its check went. Plain data,
/// changed only by the filter.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct FilterTiming {
    min_duration: f64,
    max_duration: f64,
    /// The last set-point's time, where the segment starts, s (−∞ before
    /// the first set-point).
    start: f64,
    /// The segment's duration, s (0 before the first set-point).
    duration: f64,
    /// The move from the via point to the target after the segment, s (0
    /// when the segment ends at the target).
    move_duration: f64,
    peak_ratio: f64,
    within_limits: bool,
}

impl FilterTiming {
    /// The timing of a filter before its first set-point, with segments
    /// from `min_duration` to `max_duration` long.
    ///
    /// # Errors
    /// [`FilterError::Durations`] unless `0 < min_duration ≤ max_duration ≤
    /// MAX_DURATION_RATIO · min_duration`, both finite.
    pub fn new(min_duration: f64, max_duration: f64) -> Result<Self, FilterError> {
        let valid = min_duration > 0.0
            && max_duration.is_finite()
            && min_duration <= max_duration
            && max_duration <= MAX_DURATION_RATIO * min_duration;
        if !valid {
            return Err(FilterError::Durations {
                min_duration,
                max_duration,
            });
        }
        Ok(FilterTiming {
            min_duration,
            max_duration,
            start: f64::NEG_INFINITY,
            duration: 0.0,
            move_duration: 0.0,
            peak_ratio: 0.0,
            within_limits: true,
        })
    }

    /// The shortest segment, s.
    pub fn min_duration(&self) -> f64 {
        self.min_duration
    }

    /// The longest segment, s.
    pub fn max_duration(&self) -> f64 {
        self.max_duration
    }

    /// The last set-point's time, where the segment starts, s (−∞ before
    /// the first set-point).
    pub fn segment_start(&self) -> f64 {
        self.start
    }

    /// The segment's duration T, s (0 before the first set-point).
    pub fn segment_duration(&self) -> f64 {
        self.duration
    }

    /// When the segment ends, s (−∞ before the first set-point).
    pub fn segment_end(&self) -> f64 {
        self.start + self.duration
    }

    /// The duration of the move from the via point to the target after
    /// the segment, s: 0 unless the limits made the filter plan two pieces
    /// (see the module docs).
    pub fn move_duration(&self) -> f64 {
        self.move_duration
    }

    /// When the plan reaches the target and the hold begins, s (−∞ before
    /// the first set-point).
    pub fn arrival(&self) -> f64 {
        self.start + self.duration + self.move_duration
    }

    /// The largest of |q̇1d|/velocity, |q̈1d|/acceleration and
    /// |q1d⁽³⁾|/jerk over all joints that the check found on the plan (0
    /// before the first set-point).
    pub fn peak_ratio(&self) -> f64 {
        self.peak_ratio
    }

    /// Whether the plan passed its check (segment and move); false when no
    /// plan did and the filter took the one with the smallest excess.
    pub fn within_limits(&self) -> bool {
        self.within_limits
    }
}

/// One joint's part of a filter's state: its limits, target, via point
/// and the segment's coefficients (on `τ ∈ [0, 1]`). Plain data, changed
/// only by the filter.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct JointFilterState {
    limits: JointLimits,
    target: f64,
    /// Where the segment ends at rest: the target, or the via point when a
    /// move follows.
    via: f64,
    coefficients: [f64; 10],
}

impl JointFilterState {
    /// At rest at `position` under `limits`; `joint` names it in errors.
    ///
    /// # Errors
    /// A limit that fails [`JointLimits::validate`], or a position that is
    /// not finite.
    pub fn at_rest(position: f64, limits: JointLimits, joint: usize) -> Result<Self, FilterError> {
        limits.validate(joint)?;
        if !position.is_finite() {
            return Err(FilterError::NotFinite {
                field: "start",
                joint,
            });
        }
        let mut coefficients = [0.0; 10];
        coefficients[0] = position;
        Ok(JointFilterState {
            limits,
            target: position,
            via: position,
            coefficients,
        })
    }

    /// The joint's limits.
    pub fn limits(&self) -> JointLimits {
        self.limits
    }

    /// The last set-point's target (the start position before any).
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Where the segment ends at rest: the target, or the via point when a
    /// move to the target follows.
    pub fn via(&self) -> f64 {
        self.via
    }
}

/// The filter for `N` joints known at compile time: what a Rust controller
/// holds (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceFilter<const N: usize> {
    timing: FilterTiming,
    joints: [JointFilterState; N],
}

impl<const N: usize> ReferenceFilter<N> {
    /// A filter at rest at `start`, which it holds until the first
    /// set-point.
    ///
    /// # Errors
    /// A limit that is not a finite number > 0, a bad duration range (see
    /// [`FilterTiming::new`]), or a start position that is not finite.
    pub fn new(start: [f64; N], limits: FilterLimits<N>) -> Result<Self, FilterError> {
        let timing = FilterTiming::new(limits.min_duration, limits.max_duration)?;
        let mut joints = [JointFilterState::default(); N];
        start_joints(&mut joints, &start, &limits.joints)?;
        Ok(ReferenceFilter { timing, joints })
    }

    /// Re-plans from the reference at `t` to `target` at rest (see the
    /// module docs).
    ///
    /// # Errors
    /// A time that is not finite or before the last set-point's, a target
    /// that is not finite, or a segment that overflows; the filter is then
    /// left as it was.
    pub fn set_point(&mut self, t: f64, target: [f64; N]) -> Result<(), FilterError> {
        plan::plan(&mut self.timing, &mut self.joints, t, &target)
    }

    /// The reference and its four derivatives at `t` (see the module docs
    /// for times before the last set-point and NaN).
    pub fn sample(&self, t: f64) -> ReferenceSample<[f64; N]> {
        let mut out = ReferenceSample::<f64>::default().per_joint::<N>();
        for (j, joint) in self.joints.iter().enumerate() {
            out.set_joint(
                j,
                ReferenceSample::from_array(sample(&self.timing, joint, t)),
            );
        }
        out
    }

    /// The last set-point's target (the start before any).
    pub fn target(&self) -> [f64; N] {
        self.joints.map(|j| j.target)
    }

    /// The joints' limits.
    pub fn limits(&self) -> [JointLimits; N] {
        self.joints.map(|j| j.limits)
    }

    /// The shared timing: the plan's times and its check.
    pub fn timing(&self) -> &FilterTiming {
        &self.timing
    }

    /// Joint `j`'s state (limits, target, via point).
    pub fn joint(&self, j: usize) -> Option<&JointFilterState> {
        self.joints.get(j)
    }

    /// When the segment ends, s (see [`FilterTiming::segment_end`]).
    pub fn segment_end(&self) -> f64 {
        self.timing.segment_end()
    }

    /// When the plan reaches the target, s (see [`FilterTiming::arrival`]).
    pub fn arrival(&self) -> f64 {
        self.timing.arrival()
    }

    /// Whether the plan passed its check (see
    /// [`FilterTiming::within_limits`]).
    pub fn within_limits(&self) -> bool {
        self.timing.within_limits
    }

    /// The check's peak ratio of the plan (see [`FilterTiming::peak_ratio`]).
    pub fn peak_ratio(&self) -> f64 {
        self.timing.peak_ratio
    }
}

/// The same filter for `n` joints known at run time, over the caller's
/// storage: one [`FilterTiming`] and one [`JointFilterState`] per joint.
/// What a C or Python wrapper holds; nothing is allocated.
#[derive(Debug)]
pub struct ReferenceFilterSlices<'a> {
    timing: &'a mut FilterTiming,
    joints: &'a mut [JointFilterState],
}

impl<'a> ReferenceFilterSlices<'a> {
    /// Starts a filter at rest at `start` in `timing` and `joints` (one
    /// entry per joint, whatever they held), with segments from
    /// `min_duration` to `max_duration` long.
    ///
    /// # Errors
    /// As [`ReferenceFilter::new`], and [`FilterError::Length`] when
    /// `start` or `limits` has another length than `joints`; the storage is
    /// left as it was on any error.
    pub fn new(
        timing: &'a mut FilterTiming,
        joints: &'a mut [JointFilterState],
        start: &[f64],
        limits: &[JointLimits],
        min_duration: f64,
        max_duration: f64,
    ) -> Result<Self, FilterError> {
        let started = FilterTiming::new(min_duration, max_duration)?;
        start_joints(joints, start, limits)?;
        *timing = started;
        Ok(ReferenceFilterSlices { timing, joints })
    }

    /// The filter in storage that [`ReferenceFilterSlices::new`] started
    /// (storage it did not start gives unspecified numbers or errors,
    /// never a panic).
    pub fn attach(timing: &'a mut FilterTiming, joints: &'a mut [JointFilterState]) -> Self {
        ReferenceFilterSlices { timing, joints }
    }

    /// Joints.
    pub fn joints(&self) -> usize {
        self.joints.len()
    }

    /// As [`ReferenceFilter::set_point`], `target` one entry per joint.
    ///
    /// # Errors
    /// As [`ReferenceFilter::set_point`], and [`FilterError::Length`] for a
    /// target of another length.
    pub fn set_point(&mut self, t: f64, target: &[f64]) -> Result<(), FilterError> {
        plan::plan(self.timing, self.joints, t, target)
    }

    /// Joint `j`'s reference and its four derivatives at `t` (zeros for a
    /// joint past the last).
    pub fn sample_joint(&self, t: f64, j: usize) -> [f64; 5] {
        match self.joints.get(j) {
            Some(joint) => sample(self.timing, joint, t),
            None => [0.0; 5],
        }
    }

    /// Joint `j`'s state (limits, target, via point).
    pub fn joint(&self, j: usize) -> Option<&JointFilterState> {
        self.joints.get(j)
    }

    /// The shared timing (see [`ReferenceFilter::timing`]).
    pub fn timing(&self) -> &FilterTiming {
        self.timing
    }
}

/// Fills `joints` at rest at `start`, or leaves it alone on an error.
fn start_joints(
    joints: &mut [JointFilterState],
    start: &[f64],
    limits: &[JointLimits],
) -> Result<(), FilterError> {
    for (field, found) in [("start", start.len()), ("limits", limits.len())] {
        if found != joints.len() {
            return Err(FilterError::Length {
                field,
                found,
                expected: joints.len(),
            });
        }
    }
    for (j, (&q, l)) in start.iter().zip(limits).enumerate() {
        JointFilterState::at_rest(q, *l, j)?;
    }
    for (j, (slot, (&q, l))) in joints.iter_mut().zip(start.iter().zip(limits)).enumerate() {
        *slot = JointFilterState::at_rest(q, *l, j)?;
    }
    Ok(())
}

/// One joint's reference and its four time derivatives at `t`: the
/// segment, then the move from the via point, then the hold.
fn sample(timing: &FilterTiming, joint: &JointFilterState, t: f64) -> [f64; 5] {
    let tau = (t - timing.start) / timing.duration;
    if tau < 1.0 {
        // Before the last set-point: its state (clamped).
        return to_time(evaluate(&joint.coefficients, tau.max(0.0)), timing.duration);
    }
    // Past the segment; NaN before the first set-point (start −∞, duration
    // 0) and at a NaN time, which hold the target.
    let sigma = (t - timing.start - timing.duration) / timing.move_duration;
    if sigma < 1.0 {
        let c = rest_to_rest(joint.via, joint.target);
        return to_time(evaluate(&c, sigma.max(0.0)), timing.move_duration);
    }
    [joint.target, 0.0, 0.0, 0.0, 0.0]
}

/// The degree-9 segment from rest at `from` to rest at `to` on `τ ∈ [0, 1]`
/// (what [`crate::waypoints`]' segment gives for these ends).
fn rest_to_rest(from: f64, to: f64) -> [f64; 10] {
    let d = to - from;
    [
        from,
        0.0,
        0.0,
        0.0,
        0.0,
        126.0 * d,
        -420.0 * d,
        540.0 * d,
        -315.0 * d,
        70.0 * d,
    ]
}

/// Derivatives in τ to derivatives in t over a piece `h` seconds long.
fn to_time(mut d: [f64; 5], h: f64) -> [f64; 5] {
    let inv = 1.0 / h;
    let mut scale = 1.0;
    for dk in &mut d {
        *dk *= scale;
        scale *= inv;
    }
    d
}

#[cfg(test)]
mod tests;

impl JointFilterState {
    /// This joint's reference and its four derivatives at `t` under the
    /// filter's shared `timing`: what [`ReferenceFilterSlices::sample_joint`]
    /// returns, from state that is only read (e.g. a recorded copy).
    pub fn sample(&self, timing: &FilterTiming, t: f64) -> [f64; 5] {
        sample(timing, self, t)
    }
}
