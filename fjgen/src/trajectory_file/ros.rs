//! A ROS JointTrajectory as JSON (`trajectory_msgs/JointTrajectory`, as
//! `ros2 topic echo --json`, rosbridge or a script writes it): `points`,
//! each with `positions` and optionally `velocities` and `accelerations`
//! (empty means not given, as in ROS), and `time_from_start` as
//! `{"sec": s, "nanosec": ns}` (ROS 2), `{"secs": s, "nsecs": ns}` (ROS 1)
//! or a number of seconds. The message may also be the `joint_trajectory`
//! of a MoveIt `RobotTrajectory`. `joint_names`, when present, must have
//! one name per joint; the positions are taken in the model's joint order.

use serde_json::Value;

use super::{TrajectoryFileError, Waypoints};

/// [`super::read`] on the JSON text of `file`, for an `n`-joint arm.
///
/// # Errors
/// Malformed JSON (at its line and column), a missing or mistyped field
/// (named by its path, e.g. `points[3].positions`), lists of the wrong
/// length, values that are not finite, velocities or accelerations given
/// for some points only, or waypoints refused (times not increasing).
pub fn parse_json(file: &str, text: &str, n: usize) -> Result<Waypoints, TrajectoryFileError> {
    let fail = |message: String| TrajectoryFileError::File {
        file: file.to_string(),
        message,
    };
    let root: Value = serde_json::from_str(text).map_err(|e| TrajectoryFileError::At {
        file: file.to_string(),
        line: e.line(),
        col: e.column(),
        message: format!("not a JSON document: {e}"),
    })?;
    let msg = root.get("joint_trajectory").unwrap_or(&root);
    if let Some(names) = msg.get("joint_names") {
        let names = names
            .as_array()
            .ok_or_else(|| fail("joint_names: expected a list of names".into()))?;
        if names.len() != n {
            return Err(fail(format!(
                "joint_names has {} names, expected {n} (one per joint of the arm)",
                names.len()
            )));
        }
    }
    let points = msg
        .get("points")
        .and_then(Value::as_array)
        .ok_or_else(|| fail("no `points` list: expected a ROS JointTrajectory".into()))?;
    let mut times = Vec::with_capacity(points.len());
    let mut positions = Vec::with_capacity(points.len() * n);
    let mut velocities = Vec::new();
    let mut accelerations = Vec::new();
    // Whether point 0 gave velocities and accelerations: every point must agree.
    let mut given = (false, false);
    for (k, p) in points.iter().enumerate() {
        let at = |field: &str| format!("points[{k}].{field}");
        times.push(
            time_from_start(p.get("time_from_start"))
                .map_err(|m| fail(format!("{}: {m}", at("time_from_start"))))?,
        );
        let q = numbers(p.get("positions"), n)
            .map_err(|m| fail(format!("{}: {m}", at("positions"))))?;
        positions.extend(q.ok_or_else(|| fail(format!("{}: missing or empty", at("positions"))))?);
        for (field, out, flag) in [
            ("velocities", &mut velocities, &mut given.0),
            ("accelerations", &mut accelerations, &mut given.1),
        ] {
            let values =
                numbers(p.get(field), n).map_err(|m| fail(format!("{}: {m}", at(field))))?;
            if k == 0 {
                *flag = values.is_some();
            }
            match (values, *flag) {
                (Some(v), true) => out.extend(v),
                (None, false) => {}
                (_, first) => {
                    return Err(fail(format!(
                        "{}: {} here but {} at points[0]: give {field} at every point or none",
                        at(field),
                        if first { "missing" } else { "given" },
                        if first { "given" } else { "missing" },
                    )));
                }
            }
        }
    }
    let velocities = given.0.then_some(velocities);
    let accelerations = given.1.then_some(accelerations);
    let w = Waypoints {
        times,
        positions,
        velocities,
        accelerations,
    };
    w.validate(n).map(|()| w).map_err(|e| match e {
        fjcore::WaypointError::NotIncreasing { index } => fail(format!(
            "points[{index}].time_from_start is not after points[{}]'s: times must increase strictly",
            index.saturating_sub(1)
        )),
        other => fail(other.to_string()),
    })
}

/// `n` finite numbers from a JSON list; `None` for a missing or empty list
/// (ROS's "not given").
fn numbers(value: Option<&Value>, n: usize) -> Result<Option<Vec<f64>>, String> {
    let Some(value) = value else { return Ok(None) };
    let list = value.as_array().ok_or("expected a list of numbers")?;
    if list.is_empty() {
        return Ok(None);
    }
    if list.len() != n {
        return Err(format!(
            "{} entries, expected {n} (one per joint of the arm)",
            list.len()
        ));
    }
    list.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("entry {i} (`{x}`) is not a finite number"))
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// Seconds from a `time_from_start`: `{sec, nanosec}`, `{secs, nsecs}` or a number.
fn time_from_start(value: Option<&Value>) -> Result<f64, String> {
    let value = value.ok_or("missing")?;
    if let Some(s) = value.as_f64() {
        return if s.is_finite() {
            Ok(s)
        } else {
            Err("not a finite number".into())
        };
    }
    let part = |names: [&str; 2]| names.iter().find_map(|k| value.get(*k));
    let (Some(sec), nanosec) = (part(["sec", "secs"]), part(["nanosec", "nsecs"])) else {
        return Err("expected {\"sec\": …, \"nanosec\": …} or a number of seconds".into());
    };
    let whole = |v: &Value, what: &str| {
        v.as_f64()
            .filter(|x| x.is_finite() && x.fract() == 0.0)
            .ok_or_else(|| format!("{what} (`{v}`) is not a whole number"))
    };
    let s = whole(sec, "sec")?;
    let ns = nanosec
        .map(|v| whole(v, "nanosec"))
        .transpose()?
        .unwrap_or(0.0);
    Ok(s + ns * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROS2: &str = r#"{
      "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
      "joint_names": ["a", "b"],
      "points": [
        {"positions": [0.0, 1.0], "velocities": [], "accelerations": [], "effort": [],
         "time_from_start": {"sec": 0, "nanosec": 0}},
        {"positions": [0.3, 0.8], "velocities": [], "accelerations": [], "effort": [],
         "time_from_start": {"sec": 0, "nanosec": 400000000}},
        {"positions": [0.1, 0.2], "velocities": [], "accelerations": [], "effort": [],
         "time_from_start": {"sec": 1, "nanosec": 100000000}}
      ]
    }"#;

    #[test]
    fn a_ros2_message_and_a_moveit_trajectory() {
        let w = parse_json("t.json", ROS2, 2).unwrap();
        assert_eq!(w.times, [0.0, 0.4, 1.1]);
        assert_eq!(w.positions_at(2, 2), [0.1, 0.2]);
        let moveit = format!(r#"{{"joint_trajectory": {ROS2}}}"#);
        assert_eq!(parse_json("t.json", &moveit, 2).unwrap(), w);
    }

    #[test]
    fn ros1_times_numbers_and_given_derivatives() {
        let text = r#"{"points": [
          {"positions": [0, 0], "velocities": [0, 0], "time_from_start": {"secs": 0, "nsecs": 0}},
          {"positions": [1, 2], "velocities": [0.5, 0.1], "time_from_start": 1.5},
          {"positions": [2, 2], "velocities": [0, 0], "time_from_start": {"secs": 3, "nsecs": 0}}
        ]}"#;
        let w = parse_json("t.json", text, 2).unwrap();
        assert_eq!(w.times, [0.0, 1.5, 3.0]);
        assert_eq!(w.velocities, Some(vec![0.0, 0.0, 0.5, 0.1, 0.0, 0.0]));
        assert_eq!(w.accelerations, None);
    }

    #[test]
    fn bad_messages_say_where_and_what() {
        let point = |q: &str, t: &str| format!(r#"{{"positions": {q}, "time_from_start": {t}}}"#);
        let doc = |pts: &[String]| format!(r#"{{"points": [{}]}}"#, pts.join(","));
        let ok = point("[0, 0]", "0");
        let cases = [
            (
                "{\"points\": [\n  {,}]}".to_string(),
                "t.json:2:4: not a JSON document",
            ),
            ("{}".into(), "t.json: no `points` list"),
            (
                doc(&[ok.clone(), point("[1]", "1")]),
                "t.json: points[1].positions: 1 entries, expected 2",
            ),
            (
                doc(&[ok.clone(), point("[1, \"x\"]", "1")]),
                "t.json: points[1].positions: entry 1 (`\"x\"`) is not a finite number",
            ),
            (
                doc(&[ok.clone(), point("[1, 1]", "{\"sec\": 0.5}")]),
                "t.json: points[1].time_from_start: sec (`0.5`) is not a whole number",
            ),
            (
                doc(&[ok.clone(), point("[1, 1]", "0")]),
                "t.json: points[1].time_from_start is not after points[0]'s",
            ),
            (
                doc(&[ok.clone(), point("[]", "1")]),
                "t.json: points[1].positions: missing or empty",
            ),
            (
                doc(std::slice::from_ref(&ok)),
                "t.json: a trajectory needs at least 2 waypoints, found 1",
            ),
            (
                r#"{"points": [{"positions": [0, 0], "velocities": [0, 0], "time_from_start": 0},
                              {"positions": [1, 1], "time_from_start": 1}]}"#
                    .into(),
                "t.json: points[1].velocities: missing here but given at points[0]",
            ),
            (
                r#"{"joint_names": ["a"], "points": []}"#.into(),
                "t.json: joint_names has 1 names, expected 2",
            ),
        ];
        for (text, want) in cases {
            let e = parse_json("t.json", &text, 2)
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(want), "{text}: {e}");
        }
    }
}
