//! Waypoint data, the contract of a planner's trajectory: times, per-joint
//! positions and optional velocities and accelerations, in flat storage
//! (waypoint k's value of joint j at `k·n + j`), and its one check. The
//! model file (`[scenario] waypoints`), the trajectory files, the
//! controller's waypoint reference (`fjctrl::waypoints`) and the simulator
//! all refuse the same data for the same reason.

/// A planner's waypoints for `n` joints. `V` is `Vec<f64>` in the
/// generator and simulator, `&'static [f64]` in a generated module.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct WaypointData<V> {
    /// Waypoint times, s, strictly increasing.
    pub times: V,
    /// Positions, `times.len() · n` entries.
    pub positions: V,
    /// Velocities at the waypoints, when the planner gives them.
    pub velocities: Option<V>,
    /// Accelerations at the waypoints, when the planner gives them.
    pub accelerations: Option<V>,
}

impl<V> WaypointData<V> {
    /// The same waypoints in other storage (e.g. `&[f64]` to `Vec<f64>`).
    pub fn map<W>(self, f: impl Fn(V) -> W) -> WaypointData<W> {
        WaypointData {
            times: f(self.times),
            positions: f(self.positions),
            velocities: self.velocities.map(&f),
            accelerations: self.accelerations.map(&f),
        }
    }
}

impl<V: AsRef<[f64]>> WaypointData<V> {
    /// [`check_waypoints`] on this data.
    ///
    /// # Errors
    /// As [`check_waypoints`].
    pub fn validate(&self, n: usize) -> Result<(), WaypointError> {
        check_waypoints(
            n,
            self.times.as_ref(),
            self.positions.as_ref(),
            self.velocities.as_ref().map(AsRef::as_ref),
            self.accelerations.as_ref().map(AsRef::as_ref),
        )
    }

    /// Joint positions of waypoint `k` (empty past the end).
    pub fn positions_at(&self, n: usize, k: usize) -> &[f64] {
        self.positions
            .as_ref()
            .get(k * n..(k + 1) * n)
            .unwrap_or(&[])
    }
}

/// Checks waypoints of `n` joints: at least two, `n` entries per time in
/// each of `positions`, `velocities` and `accelerations` (the last two
/// when given), every value finite, times strictly increasing (so no
/// segment has zero length).
///
/// # Errors
/// The first problem found; a length error counts flat entries.
pub fn check_waypoints(
    n: usize,
    times: &[f64],
    positions: &[f64],
    velocities: Option<&[f64]>,
    accelerations: Option<&[f64]>,
) -> Result<(), WaypointError> {
    let count = times.len();
    if count < 2 {
        return Err(WaypointError::TooFew { found: count });
    }
    let fields = [
        ("positions", Some(positions)),
        ("velocities", velocities),
        ("accelerations", accelerations),
    ];
    for (field, values) in fields {
        let Some(values) = values else { continue };
        if values.len() != count * n {
            return Err(WaypointError::Length {
                field,
                found: values.len(),
                expected: count * n,
            });
        }
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(WaypointError::NotFinite {
                field,
                index: i / n.max(1),
            });
        }
    }
    if let Some(index) = times.iter().position(|t| !t.is_finite()) {
        return Err(WaypointError::NotFinite {
            field: "times",
            index,
        });
    }
    if let Some(index) = (1..count).find(|&k| times[k] <= times[k - 1]) {
        return Err(WaypointError::NotIncreasing { index });
    }
    Ok(())
}

/// Why waypoints are refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WaypointError {
    /// Fewer than two waypoints.
    TooFew {
        /// Waypoints given.
        found: usize,
    },
    /// `velocities` or `accelerations` has another length than `times`, or
    /// `positions` has.
    Length {
        /// `"positions"`, `"velocities"` or `"accelerations"`.
        field: &'static str,
        /// Entries found.
        found: usize,
        /// Entries expected (one per time).
        expected: usize,
    },
    /// A value is NaN or infinite.
    NotFinite {
        /// `"times"`, `"positions"`, `"velocities"` or `"accelerations"`.
        field: &'static str,
        /// Waypoint index, 0-based.
        index: usize,
    },
    /// `times[index]` is not after `times[index − 1]` (unsorted, or a
    /// segment of zero length).
    NotIncreasing {
        /// Waypoint index, 0-based.
        index: usize,
    },
    /// A time-scaling limit is not finite and positive.
    BadLimit {
        /// Joint index, 0-based.
        joint: usize,
        /// `"velocity"`, `"acceleration"` or `"jerk"`.
        field: &'static str,
    },
}

impl core::fmt::Display for WaypointError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            WaypointError::TooFew { found } => {
                write!(f, "a trajectory needs at least 2 waypoints, found {found}")
            }
            WaypointError::Length {
                field,
                found,
                expected,
            } => write!(
                f,
                "{field} has {found} entries, expected {expected} (one per waypoint time)"
            ),
            WaypointError::NotFinite { field, index } => {
                write!(f, "waypoint {index}: {field} is not a finite number")
            }
            WaypointError::NotIncreasing { index } => write!(
                f,
                "waypoint {index}: its time is not after waypoint {}'s (times must increase strictly)",
                index.saturating_sub(1)
            ),
            WaypointError::BadLimit { joint, field } => write!(
                f,
                "joint {joint}: the {field} limit must be a finite number above 0"
            ),
        }
    }
}

impl core::error::Error for WaypointError {}
