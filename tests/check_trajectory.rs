//! `fj check MODEL --trajectory FILE` end to end: a Panda path too fast for
//! Franka's torque limits is flagged with the joint, time and torque; the
//! same path slowed down by the factor it suggests is accepted, and 3 %
//! less slowing is not; a path outside a position limit cannot be fixed by
//! slowing down; broken files are refused where they are wrong.

use std::path::{Path, PathBuf};

use fjsim::feasibility::{self, Verdict};

mod support;
use support::fj;

fn out_dir(name: &str) -> PathBuf {
    support::scratch("check_trajectory", name)
}

/// The gain analysis kept short: the trajectory is what these tests are about.
const QUICK: [&str; 5] = ["--samples", "10", "--times", "1", "--no-delay-margin"];

/// Six Panda waypoints 0.3 s apart, swinging every joint about Franka's
/// "ready" pose, inside the position limits: too fast for the torque limits.
const FAST: [[f64; 7]; 6] = [
    [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
    [0.5, -0.3, 0.4, -1.8, 0.5, 2.0, 1.3],
    [-0.2, -0.9, -0.3, -2.6, -0.4, 1.2, 0.2],
    [0.6, -0.2, 0.5, -1.6, 0.6, 2.1, 1.4],
    [-0.3, -1.0, -0.4, -2.5, -0.5, 1.3, 0.3],
    [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
];

/// Writes `rows` at times `c · 0.3 k` (the form `{}` reads back exactly).
fn write_panda(dir: &Path, name: &str, c: f64) -> PathBuf {
    let mut text = String::from("t,q_0,q_1,q_2,q_3,q_4,q_5,q_6\n");
    for (k, row) in FAST.iter().enumerate() {
        let t = c * (0.3 * k as f64);
        let q: Vec<String> = row.iter().map(|x| x.to_string()).collect();
        text += &format!("{t},{}\n", q.join(","));
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The figure after `key` on the line that starts with `start`.
fn figure(stdout: &str, start: &str, key: &str) -> f64 {
    stdout
        .lines()
        .find(|l| l.starts_with(start))
        .and_then(|l| l.split_once(key))
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no `{key}` figure on a line starting `{start}`:\n{stdout}"))
}

#[test]
fn a_too_fast_panda_path_gets_a_tight_slow_down_factor() {
    let dir = out_dir("panda");
    let fast = write_panda(&dir, "fast.csv", 1.0);
    let f = fast.to_str().unwrap();
    let mut args = vec!["check", "panda", "--rate", "1000", "--trajectory", f];
    args.extend(QUICK);
    let (ok, stdout, stderr) = fj(&args);
    assert!(!ok, "an infeasible trajectory exits non-zero:\n{stdout}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("is infeasible for `panda`: over a torque or motion limit"),
        "{stderr}"
    );
    assert!(
        stdout.contains("6 waypoints, t = 0.000 to 1.500 s"),
        "{stdout}"
    );
    assert!(stdout.contains("at 1501 times (every 1/1000 s"), "{stdout}");
    // Joint 5's is the worst ratio: 33.8 N·m against 12 (281 %) at
    // t = 0.703 s; joint 3 the largest torque, 157 N·m against 87.
    let flag = "  ! joint 5 (q_4): torque ";
    let torque = figure(&stdout, flag, "torque");
    assert!((torque - 33.78).abs() < 0.05, "{torque}\n{stdout}");
    let t = figure(&stdout, flag, "at t =");
    assert!((t - 0.703).abs() < 1.5e-3, "{t}\n{stdout}");
    assert!(stdout.contains("281 % of its 12.00 N·m limit"), "{stdout}");
    let j3 = figure(&stdout, "  ! joint 3 (q_2): torque ", "torque");
    assert!((j3 - 156.7).abs() < 0.2, "{j3}\n{stdout}");
    // Joint 4 stays just inside (86.7 N·m, 100 %): no flag.
    assert!(!stdout.contains("! joint 4"), "{stdout}");
    assert!(
        !stdout.contains("position "),
        "within the position limits:\n{stdout}"
    );

    // Franka's velocity, acceleration and jerk limits ask more: the path
    // is 3.14 times too fast for them, more than its torque asks.
    let ratio = figure(&stdout, "  ! motion limits", "the path is");
    assert!((ratio - 3.139).abs() < 0.005, "{ratio}\n{stdout}");

    let last = stdout.lines().last().unwrap_or_default();
    let c: f64 = last
        .strip_prefix("infeasible: slow it down by a factor c = ")
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no factor on the last line:\n{stdout}"));
    // The motion limits' ratio rounded up to the search's 0.001.
    assert!(c >= ratio && c - ratio < 1.5e-3, "{c} vs {ratio}\n{stdout}");

    // The same path with its times × c is accepted.
    let slow = write_panda(&dir, "slow.csv", c);
    let s = slow.to_str().unwrap();
    let mut args = vec!["check", "panda", "--rate", "1000", "--trajectory", s];
    args.extend(QUICK);
    let (ok, stdout, stderr) = fj(&args);
    assert!(ok, "{stdout}\n{stderr}");
    assert_eq!(stdout.lines().last(), Some("feasible"), "{stdout}");
    assert!(!stdout.contains("  ! "), "{stdout}");
    assert!(
        stdout.contains("motion limits ([limits] velocity, acceleration, jerk): within them"),
        "{stdout}"
    );

    // Tight: 0.97 c is still over a limit (the library, same computation,
    // without the gain analysis again).
    let plant = fjsim::compiled::model("panda").unwrap().plant;
    let model = fjgen::model::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/panda.toml"
    )))
    .unwrap();
    let all = feasibility::Limits::of_model(&model);
    let options = feasibility::CheckOptions::default();
    let at = |c: f64, limits: &feasibility::Limits| {
        let path = write_panda(&dir, "trial.csv", c);
        let w = fj::trajectory_file::read(&path, 7).unwrap();
        feasibility::check_trajectory(&*plant, &w, limits, &options).unwrap()
    };
    assert_eq!(at(c, &all).verdict, Verdict::Feasible);
    assert!(matches!(
        at(0.97 * c, &all).verdict,
        Verdict::SlowDown { .. }
    ));
    // The torque limits alone: measured 1.959 (joint 5 from 281 % down to
    // its limit: the torque falls faster than 1/c, slower than 1/c²,
    // gravity staying).
    let torque = feasibility::Limits {
        motion: None,
        ..all.clone()
    };
    let Verdict::SlowDown { factor: c } = at(1.0, &torque).verdict else {
        panic!("the torque limits alone are passed too")
    };
    assert!((c - 1.959).abs() < 0.005, "{c}");
    let exact = at(c, &torque);
    assert_eq!(exact.verdict, Verdict::Feasible);
    // Joint 5 is the one at its limit there: 12.00 of 12 N·m.
    assert!(
        (exact.joints[4].torque.value.abs() - 12.0).abs() < 0.01,
        "{exact}"
    );
    let tighter = at(0.97 * c, &torque);
    assert!(
        matches!(tighter.verdict, Verdict::SlowDown { .. }),
        "{tighter}"
    );
    // Joint 5 at 104 % of its limit (12.53 N·m), the only one over.
    let worst = tighter.joints[4].torque_ratio.unwrap().value;
    assert!((worst - 1.044).abs() < 0.005, "{worst}\n{tighter}");
    let over: Vec<usize> = (0..7)
        .filter(|&j| tighter.joints[j].torque_over.is_some())
        .collect();
    assert_eq!(over, [4], "{tighter}");
}

#[test]
fn a_position_limit_is_not_fixed_by_slowing_down() {
    let dir = out_dir("position");
    let path = dir.join("wide.csv");
    // two_link's limits are ±π; joint 2 goes to 3.3 rad at t = 1 s.
    std::fs::write(&path, "t,q_0,q_1\n0,0,0\n1,0.5,3.3\n2,0,0\n").unwrap();
    let p = path.to_str().unwrap();
    let mut args = vec!["check", "two_link", "--trajectory", p];
    args.extend(QUICK);
    let (ok, stdout, stderr) = fj(&args);
    assert!(!ok, "{stdout}");
    assert!(
        stderr.contains("outside a position limit, at any speed"),
        "{stderr}"
    );
    assert!(
        stdout.contains(
            "  ! joint 2 (q_1): position 3.300 rad at t = 1.000 s, above its upper limit 3.142 rad"
        ),
        "{stdout}"
    );
    let last = stdout.lines().last().unwrap_or_default();
    assert!(
        last.starts_with(
            "infeasible: joint 2 (q_1) leaves its position limits (3.300 rad at t = 1.000 s"
        ) && last.contains("slowing down cannot help"),
        "{stdout}"
    );
    // two_link has no torque limits: they are said to be unchecked.
    assert!(
        stdout.contains("the model gives no torque limits"),
        "{stdout}"
    );

    // The model file, interpreted through the generator's graph, gives the
    // compiled model's report.
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/models/two_link.toml");
    let mut args = vec!["check", file, "--trajectory", p];
    args.extend(QUICK);
    let (ok, interpreted, _) = fj(&args);
    let section = |s: &str| s.split_once("\ntrajectory ").map(|(_, t)| t.to_string());
    assert!(!ok);
    assert!(section(&stdout).is_some(), "{stdout}");
    assert_eq!(section(&interpreted), section(&stdout), "{interpreted}");
}

#[test]
fn a_broken_trajectory_file_is_refused_where_it_is_wrong() {
    let dir = out_dir("broken");
    let missing = dir.join("missing.csv");
    let m = missing.to_str().unwrap();
    let (ok, _, stderr) = fj(&["check", "two_link", "--trajectory", m]);
    assert!(
        !ok && stderr.contains(&format!("cannot read trajectory file `{m}`")),
        "{stderr}"
    );
    let cases = [
        (
            "columns.csv",
            "t,q_0,q_1\n0,0,0\n1,0.5\n",
            ":3:1: 2 columns, expected 3",
        ),
        (
            "unsorted.csv",
            "0,0,0\n1,0.5,0.1\n0.5,0,0\n",
            ":3:1: time 0.5 is not after the previous row's (1, line 2)",
        ),
        (
            "nan.csv",
            "0,0,0\n1,NaN,0.1\n",
            ":2:3: `NaN` is not a finite number (joint 0's position)",
        ),
    ];
    for (name, text, want) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let p = path.to_str().unwrap();
        let (ok, stdout, stderr) = fj(&["check", "two_link", "--trajectory", p]);
        assert!(!ok, "{name}: {stdout}");
        assert!(stderr.contains(&format!("{p}{want}")), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        // Refused before the gain analysis ran.
        assert!(!stdout.contains("linearised closed loop"), "{stdout}");
    }
}
