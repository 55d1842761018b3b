//! A planner's trajectory file, read by [`fjgen::trajectory_file`] (CSV
//! `t,q_0,…` or a ROS JointTrajectory as JSON; errors at `file:line:col`),
//! as the simulator's waypoint reference.

use std::path::Path;

pub use fjgen::trajectory_file::{TrajectoryFileError, Waypoints, parse_csv, parse_json};
use fjsim::waypoints::WaypointReference;

/// Reads the trajectory of an `n`-joint arm from `path`
/// ([`fjgen::trajectory_file::read`]: JSON when the name ends in `.json`,
/// else CSV).
///
/// # Errors
/// The file cannot be read, or its content is refused.
pub fn read(path: &Path, n: usize) -> Result<WaypointReference, TrajectoryFileError> {
    let w = fjgen::trajectory_file::read(path, n)?;
    reference(path, w, n)
}

/// The waypoint reference of waypoints read from `path`.
///
/// # Errors
/// The waypoints are refused (never for waypoints the reader accepted: it
/// runs the same check).
pub fn reference(
    path: &Path,
    w: Waypoints,
    n: usize,
) -> Result<WaypointReference, TrajectoryFileError> {
    WaypointReference::from_data(n, w).map_err(|e| TrajectoryFileError::File {
        file: path.display().to_string(),
        message: e.to_string(),
    })
}
