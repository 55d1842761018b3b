//! Why a filter refuses its limits, start or a set-point.

use super::MAX_DURATION_RATIO;

/// Why a filter refuses its limits, start or a set-point. A refused
/// set-point leaves the filter as it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterError {
    /// A joint limit is not a finite number > 0.
    Limit {
        /// Joint index, 0-based.
        joint: usize,
        /// `"velocity"`, `"acceleration"` or `"jerk"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The durations are not `0 < min_duration ≤ max_duration ≤
    /// MAX_DURATION_RATIO · min_duration`, finite.
    Durations {
        /// The shortest segment given, s.
        min_duration: f64,
        /// The longest segment given, s.
        max_duration: f64,
    },
    /// A start position or a target is NaN or infinite.
    NotFinite {
        /// `"start"` or `"target"`.
        field: &'static str,
        /// Joint index, 0-based.
        joint: usize,
    },
    /// A set-point's time is NaN or infinite.
    TimeNotFinite,
    /// A set-point's time is before the last set-point's.
    TimeBackwards {
        /// The set-point's time, s.
        time: f64,
        /// The last set-point's time, s.
        last: f64,
    },
    /// A slice has another length than the filter has joints.
    Length {
        /// `"start"`, `"limits"` or `"target"`.
        field: &'static str,
        /// Entries found.
        found: usize,
        /// Entries expected (one per joint).
        expected: usize,
    },
    /// Every segment to the target overflows `f64`: a target so far away
    /// that a derivative is not a finite number.
    Overflow {
        /// Joint index, 0-based.
        joint: usize,
    },
}

impl core::fmt::Display for FilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FilterError::Limit {
                joint,
                field,
                value,
            } => write!(
                f,
                "joint {joint}: the {field} limit is {value}, expected a finite number > 0"
            ),
            FilterError::Durations {
                min_duration,
                max_duration,
            } => write!(
                f,
                "segment durations from {min_duration} s to {max_duration} s: expected finite \
                 0 < min_duration <= max_duration <= {MAX_DURATION_RATIO} * min_duration"
            ),
            FilterError::NotFinite { field, joint } => {
                write!(f, "joint {joint}: the {field} is not a finite number")
            }
            FilterError::TimeNotFinite => {
                f.write_str("the set-point's time is not a finite number")
            }
            FilterError::TimeBackwards { time, last } => write!(
                f,
                "the set-point's time {time} s is before the last set-point's, {last} s"
            ),
            FilterError::Length {
                field,
                found,
                expected,
            } => write!(
                f,
                "{field} has {found} entries, expected {expected} (one per joint)"
            ),
            FilterError::Overflow { joint } => write!(
                f,
                "joint {joint}: the segment to the target overflows (a derivative is not a finite number)"
            ),
        }
    }
}
