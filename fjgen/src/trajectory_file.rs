//! A planner's trajectory from a file: a ROS JointTrajectory as JSON
//! ([`parse_json`], for a `.json` file) or CSV. CSV has one waypoint per row, `t` then
//! one position per joint (`t,q_0,…,q_(n−1)`), comma separated. Blank lines
//! and lines starting with `#` are skipped; the first other line may be a
//! header (its first field is not a number). A row may also give each
//! joint's velocity, or its velocity and acceleration, after the positions
//! (`t,q_0,…,dq_0,…` or `t,q_0,…,dq_0,…,ddq_0,…`: 2n + 1 or 3n + 1
//! columns, the same in every row); what is not given comes from the
//! waypoint reference's rule (`fjctrl::waypoints`). Dense waypoints (a
//! planner's 100 Hz samples) should give them: the rule's estimates from
//! positions alone make the reference's snap ripple between knots. The model file's `[scenario] waypoints`, `fj
//! simulate --trajectory` and `fj check --trajectory` read files here.
//!
//! Every problem is reported as `file:line:col: what`; the data is checked
//! by [`fjcore::check_waypoints`], the check every consumer of waypoints
//! shares.

use std::path::Path;

use fjcore::{WaypointData, WaypointError};

/// Waypoints as read from a file: flat per-joint storage
/// ([`fjcore::WaypointData`]), checked.
pub type Waypoints = WaypointData<Vec<f64>>;

/// Why a trajectory file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryFileError {
    /// The file cannot be read.
    #[error("cannot read trajectory file `{file}`: {source}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// A problem at a place in the file.
    #[error("{file}:{line}:{col}: {message}")]
    At {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// A problem of the whole file.
    #[error("{file}: {message}")]
    File {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

mod ros;

pub use ros::parse_json;

/// Reads the trajectory of an `n`-joint arm from `path`: a ROS
/// JointTrajectory ([`parse_json`]) when the name ends in `.json`, else CSV
/// ([`parse_csv`]).
///
/// # Errors
/// The file cannot be read, or its content is refused (see the parsers).
pub fn read(path: &Path, n: usize) -> Result<Waypoints, TrajectoryFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TrajectoryFileError::Read {
        file: file.clone(),
        source,
    })?;
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        parse_json(&file, &text, n)
    } else {
        parse_csv(&file, &text, n)
    }
}

/// Reads the CSV trajectory of an `n`-joint arm from `path`.
///
/// # Errors
/// The file cannot be read, a row has another number of columns than
/// `1 + n`, a field is not a finite number, or the waypoints are refused
/// (times not increasing, fewer than two rows).
pub fn read_csv(path: &Path, n: usize) -> Result<Waypoints, TrajectoryFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TrajectoryFileError::Read {
        file: file.clone(),
        source,
    })?;
    parse_csv(&file, &text, n)
}

/// [`read_csv`] on the text of `file`.
///
/// # Errors
/// As [`read_csv`].
pub fn parse_csv(file: &str, text: &str, n: usize) -> Result<Waypoints, TrajectoryFileError> {
    let at = |line: usize, col: usize, message: String| TrajectoryFileError::At {
        file: file.to_string(),
        line,
        col,
        message,
    };
    // Per data row: its line and its time as written, for the messages.
    let (mut times, mut positions, mut rows) = (Vec::new(), Vec::new(), Vec::new());
    let (mut velocities, mut accelerations) = (Vec::new(), Vec::new());
    // Columns per row, fixed by the first row (header or data).
    let mut width = None;
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let mut fields = Vec::new();
        let mut col = 1;
        for f in raw.split(',') {
            let lead = f.len() - f.trim_start().len();
            fields.push((col + lead, f.trim()));
            col += f.chars().count() + 1;
        }
        let header = first && fields[0].1.parse::<f64>().is_err();
        first = false;
        let expected = *width.get_or_insert(fields.len());
        if fields.len() != expected || ![n + 1, 2 * n + 1, 3 * n + 1].contains(&expected) {
            return Err(at(
                line,
                1,
                format!(
                    "{} columns, expected {} (t, then one position per joint of the {n}-joint arm; \
                     or {} with velocities, {} with velocities and accelerations){}",
                    fields.len(),
                    n + 1,
                    2 * n + 1,
                    3 * n + 1,
                    if fields.len() != expected {
                        format!(" and as many as the first row's {expected}")
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        if header {
            continue;
        }
        for (k, (col, f)) in fields.iter().enumerate() {
            let value = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    let what = match (k, (k.max(1) - 1) / n.max(1)) {
                        (0, _) => "the time".to_string(),
                        (_, 0) => format!("joint {}'s position", k - 1),
                        (_, 1) => format!("joint {}'s velocity", k - 1 - n),
                        _ => format!("joint {}'s acceleration", k - 1 - 2 * n),
                    };
                    at(line, *col, format!("`{f}` is not a finite number ({what})"))
                })?;
            match (k, (k.max(1) - 1) / n.max(1)) {
                (0, _) => times.push(value),
                (_, 0) => positions.push(value),
                (_, 1) => velocities.push(value),
                _ => accelerations.push(value),
            }
        }
        rows.push((line, fields[0].1));
    }
    let (velocities, accelerations) = match width {
        Some(w) if w == 2 * n + 1 => (Some(velocities), None),
        Some(w) if w == 3 * n + 1 => (Some(velocities), Some(accelerations)),
        _ => (None, None),
    };
    let w = Waypoints {
        times,
        positions,
        velocities,
        accelerations,
    };
    w.validate(n).map(|()| w).map_err(|e| match e {
        WaypointError::NotIncreasing { index } => {
            let ((line, time), (before_line, before)) = (rows[index], rows[index - 1]);
            at(
                line,
                1,
                format!(
                    "time {time} is not after the previous row's ({before}, line {before_line}): \
                     times must increase strictly"
                ),
            )
        }
        other => TrajectoryFileError::File {
            file: file.to_string(),
            message: other.to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_headers_and_comments() {
        let w = parse_csv(
            "t.csv",
            "# planner output\nt,q_0,q_1\n0, 0.0, 1.0\n\n0.5,0.2,0.9\n1.25,0.1,0.7\n",
            2,
        )
        .unwrap();
        assert_eq!(w.times, [0.0, 0.5, 1.25]);
        assert_eq!(w.positions_at(2, 1), [0.2, 0.9]);
    }

    #[test]
    fn velocities_and_accelerations_after_the_positions() {
        let w = parse_csv("t.csv", "t,q_0,q_1,dq_0,dq_1\n0,0,1,0,0\n1,2,3,4,5\n", 2).unwrap();
        assert_eq!(w.velocities.as_deref(), Some(&[0.0, 0.0, 4.0, 5.0][..]));
        assert_eq!(w.accelerations, None);
        let w = parse_csv("t.csv", "0,0,0,0\n1,2,3,4\n", 1).unwrap();
        assert_eq!(w.positions, [0.0, 2.0]);
        assert_eq!(w.velocities.as_deref(), Some(&[0.0, 3.0][..]));
        assert_eq!(w.accelerations.as_deref(), Some(&[0.0, 4.0][..]));
    }

    #[test]
    fn bad_files_say_where_and_what() {
        let cases = [
            ("0,0\n1,1,2\n", "t.csv:1:1: 2 columns, expected 3"),
            (
                "0,0,0\n1,1,2,3,4\n",
                "t.csv:2:1: 5 columns, expected 3 (t, then one position per joint of the 2-joint \
                 arm; or 5 with velocities, 7 with velocities and accelerations) and as many as \
                 the first row's 3",
            ),
            (
                "0,0,0,0,0,0,0\n1,1,2,3,4,5,z\n",
                "t.csv:2:13: `z` is not a finite number (joint 1's acceleration)",
            ),
            (
                "0,0,0,0,0\n1,1,2,y,4\n",
                "t.csv:2:7: `y` is not a finite number (joint 0's velocity)",
            ),
            (
                "0,0,0\n1,x,2\n",
                "t.csv:2:3: `x` is not a finite number (joint 0's position)",
            ),
            (
                "0,0,0\n1, nan,2\n",
                "t.csv:2:4: `nan` is not a finite number",
            ),
            (
                "0,0,0\n1,1,1\n1,2,2\n",
                "t.csv:3:1: time 1 is not after the previous row's (1, line 2)",
            ),
            ("0,0,0\n2,1,1\n1,2,2\n", "t.csv:3:1: time 1 is not after"),
            (
                "t,a,b\n0,0,0\n",
                "t.csv: a trajectory needs at least 2 waypoints, found 1",
            ),
            (
                "",
                "t.csv: a trajectory needs at least 2 waypoints, found 0",
            ),
        ];
        for (text, want) in cases {
            let e = parse_csv("t.csv", text, 2)
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(want), "{text:?}: {e}");
        }
    }
}
