//! `fj simulate` end to end: CSV and figures on disk, the summary table,
//! and the interpreted path against the compiled one.

use std::path::{Path, PathBuf};

use fjsim::{SimConfig, compiled, interpreted, simulate};

mod support;
use support::fj;

fn out_dir(name: &str) -> PathBuf {
    support::scratch("cli", name)
}

/// A PNG: signature, IHDR size, and more than a trivial number of bytes.
fn assert_png(path: &Path, width: u32, min_bytes: usize) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    assert_eq!(w, width, "{}", path.display());
    assert!(h >= 300, "{}: height {h}", path.display());
    assert!(
        bytes.len() > min_bytes,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
}

#[test]
fn simulate_two_link_writes_csv_and_figures() {
    let dir = out_dir("two_link");
    let (ok, stdout, stderr) = fj(&["simulate", "two_link", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("compiled into fjctrl"), "{stdout}");
    for row in [
        "max |e1|",
        "max |e1|, second half",
        "rms |e1|, second half",
        "max |u|",
        "final |r̃1|",
        "final |x̃2|",
        "decay rate of |e1|",
    ] {
        assert!(stdout.contains(row), "summary lacks `{row}`:\n{stdout}");
    }
    let csv = std::fs::read_to_string(dir.join("two_link.csv")).expect("csv written");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with(
            "t,q1_0,q1_1,dq1_0,dq1_1,x1_0,x1_1,x2_0,x2_1,q1d_0,q1d_1,u_0,u_1,p1_0,p1_1,p2_0,p2_1"
        ),
        "{header}"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(
        rows.len(),
        1001,
        "one row per 0.01 s over 10 s, t = 0 included"
    );
    let cols = header.split(',').count();
    assert!(rows.iter().all(|r| r.split(',').count() == cols));
    assert!(
        rows[0].starts_with("0,0.5,0.5,1,1,0.5,0.5,1,1,"),
        "{}",
        rows[0]
    );
    for f in [
        "two_link_position.png",
        "two_link_velocity.png",
        "two_link_torque.png",
    ] {
        assert_png(&dir.join(f), fj::figures::WIDTH, 15_000);
    }
}

#[test]
fn compare_observers_writes_figure_4() {
    let dir = out_dir("observers");
    let (ok, stdout, stderr) = fj(&[
        "simulate",
        "one_link",
        "--compare-observers",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("kd = 10"), "{stdout}");
    assert!(
        stdout.contains("linear observer") && stdout.contains("nonlinear observer"),
        "{stdout}"
    );
    assert!(stdout.contains("only be simulated"), "{stdout}");
    assert_png(
        &dir.join("one_link_observers.png"),
        fj::figures::WIDTH,
        15_000,
    );
}

#[test]
fn simulate_rejects_bad_options_clearly() {
    let (ok, _, stderr) = fj(&["simulate", "two_link", "--gain", "kd=-1"]);
    assert!(!ok);
    assert!(stderr.contains("finite and positive"), "{stderr}");
    let (ok, _, stderr) = fj(&["simulate", "two_link", "--gain", "kdd=1"]);
    assert!(!ok);
    assert!(stderr.contains("unknown gain `kdd`"), "{stderr}");
    let (ok, _, stderr) = fj(&["simulate", "no_such_arm"]);
    assert!(!ok);
    assert!(stderr.contains("no model `no_such_arm`"), "{stderr}");
}

#[test]
fn a_model_file_runs_interpreted_and_says_so() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/one_link.toml");
    let (ok, stdout, stderr) = fj(&["simulate", path.to_str().unwrap(), "--duration", "1"]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("interpreted"), "{stdout}");
}

/// The graph interpreter and the compiled module give the same trajectory.
#[test]
fn interpreted_and_compiled_trajectories_agree() {
    for name in ["one_link", "two_link"] {
        let c = compiled::model(name).expect("compiled in");
        let i = interpreted::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.toml")),
        )
        .expect("model file");
        assert!(i.interpreted && !c.interpreted);
        // Fixed steps, so that both runs take the same steps and differ only
        // by the rounding of two evaluation orders of the same law.
        let cfg = |m: &fjsim::SimModel| {
            let mut cfg = SimConfig::new(m);
            cfg.integrator = fjsim::Integrator::Rk4 { dt: 1e-4 };
            cfg
        };
        let tc = simulate(&c, &mut cfg(&c)).expect("compiled run");
        let ti = simulate(&i, &mut cfg(&i)).expect("interpreted run");
        assert_eq!(tc.len(), ti.len());
        let (mut dq, mut du) = (0.0f64, 0.0f64);
        // u is a sum of terms up to ~1e5 N·m early in two_link, so its
        // rounding is measured against the torque's range over the run.
        let u_range = tc.u.iter().flatten().fold(1.0f64, |m, u| m.max(u.abs()));
        for k in 0..tc.len() {
            for j in 0..tc.n {
                dq = dq.max((tc.q1[k][j] - ti.q1[k][j]).abs());
                du = du.max((tc.u[k][j] - ti.u[k][j]).abs() / u_range);
            }
        }
        eprintln!(
            "{name}: compiled vs interpreted: max |Δq1| {dq:e} rad, max |Δu| / max |u| {du:e}"
        );
        assert!(dq < 1e-9, "{name}: q1 differs by {dq}");
        assert!(du < 1e-9, "{name}: u differs by {du} (relative)");
    }
}

/// A mismatched plant (the controller keeps the model's values) tracks
/// worse but stays bounded. Measured (two_link, 10 s): second-half max |e1|
/// 2.7e-3 rad with D ×1.1, 3.4e-2 with g ×1.1, 3.8e-2 with K ×0.9, against
/// 3.5e-11 nominal.
#[test]
fn mismatched_plant_stays_bounded() {
    use fjsim::{Mismatch, Summary};
    let nominal = compiled::model("two_link").expect("compiled in");
    let nominal_e = Summary::of(&simulate(&nominal, &mut SimConfig::new(&nominal)).expect("runs"))
        .max_e1_second_half;
    for (name, f, bound) in [
        ("inertia", 1.1, 1e-2),
        ("gravity", 1.1, 0.1),
        ("stiffness", 0.9, 0.1),
    ] {
        let mut m = Mismatch::default();
        m.set(name, f).expect("valid");
        let model = compiled::model("two_link")
            .expect("compiled in")
            .with_mismatch(m);
        let s = Summary::of(&simulate(&model, &mut SimConfig::new(&model)).expect("bounded run"));
        eprintln!(
            "two_link, {name} ×{f}: second-half max |e1| = {:e}",
            s.max_e1_second_half
        );
        assert!(
            s.max_e1_second_half < bound,
            "{name} ×{f}: {}",
            s.max_e1_second_half
        );
        assert!(
            s.max_e1_second_half > 100.0 * nominal_e,
            "the mismatch reaches the plant"
        );
    }
    let mut bad = Mismatch::default();
    assert!(bad.set("mass", 1.1).is_err());
    assert!(bad.set("inertia", -1.0).is_err());
}

#[test]
fn sensor_and_torque_options_work_and_fail_clearly() {
    let (ok, out, err) = fj(&[
        "simulate",
        "two_link",
        "--duration",
        "1",
        "--rate",
        "1000",
        "--encoder-counts",
        "2^17",
        "--noise",
        "1e-5",
        "--compare-velocity",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("131072 counts/rev"), "{out}");
    assert!(
        out.contains("observers (the paper: positions only)"),
        "{out}"
    );
    assert!(out.contains("finite-difference velocities"), "{out}");
    let (ok, out, err) = fj(&[
        "simulate",
        "two_link",
        "--duration",
        "0.1",
        "--torque-limit",
        "100,50",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("torque limits [100.0, 50.0] N·m"), "{out}");
    assert!(out.contains("torque limited at"), "{out}");
    for (args, want) in [
        (
            &["simulate", "two_link", "--encoder-counts", "4096"][..],
            "give --rate too",
        ),
        (
            &[
                "simulate",
                "two_link",
                "--rate",
                "1000",
                "--encoder-counts",
                "0",
            ][..],
            "count ≥ 1",
        ),
        (
            &["simulate", "two_link", "--torque-limit", "1,2,3"][..],
            "3 values for 2 joints",
        ),
        (
            &["simulate", "two_link", "--torque-limit=-5"][..],
            "finite and > 0",
        ),
        (
            // clap reports a value outside a fixed list, with the list.
            &["simulate", "two_link", "--velocity", "magic"][..],
            "[possible values: observers, fd]",
        ),
        (
            &["mismatch", "two_link", "--spread", "1.5"][..],
            "0 ≤ spread < 1",
        ),
    ] {
        let (ok, _, err) = fj(args);
        assert!(!ok, "{args:?} must fail");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

/// Every option is read into its type before anything runs: a value
/// outside a list is refused with the list, a number with its rule, and
/// the accepted aliases still work.
#[test]
fn typed_options_refuse_bad_values_and_keep_their_aliases() {
    for (args, want) in [
        (
            &["simulate", "two_link", "--integrator", "foo"][..],
            "[possible values: dp, rk4]",
        ),
        (
            &["simulate", "two_link", "--observer-torque", "x"][..],
            "[possible values: applied, applied-keeping-v, commanded]",
        ),
        (
            &[
                "simulate",
                "panda",
                "--payload",
                "1",
                "--payload-com",
                "1,2",
            ][..],
            "expected three numbers",
        ),
        (
            &["simulate", "two_link", "--duration", "0"][..],
            "must be a positive number of seconds",
        ),
        (
            &["check", "two_link", "--rate", "abc"][..],
            "expected a rate > 0 in Hz or `none`",
        ),
        (
            &["simulate", "two_link", "--mismatch", "mass=1.1"][..],
            "unknown mismatch `mass`",
        ),
        (
            &["tune", "one_link", "--encoder-counts", "2^17"][..],
            "required arguments were not provided:\n  --track <EVALUATIONS>",
        ),
    ] {
        let (ok, out, err) = fj(args);
        assert!(!ok, "{args:?} must fail");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} ran before refusing: {out}");
    }
    for alias in ["observer", "finite-difference"] {
        let args = [
            "simulate",
            "two_link",
            "--duration",
            "0.02",
            "--rate",
            "1000",
            "--velocity",
            alias,
        ];
        let (ok, out, err) = fj(&args);
        assert!(ok, "{args:?}: {err}");
        assert!(out.contains("sampled data at 1000 Hz"), "{out}");
    }
}

#[test]
fn mismatch_sweep_prints_its_table() {
    let (ok, out, err) = fj(&[
        "mismatch",
        "one_link",
        "--runs",
        "2",
        "--spread",
        "0.1",
        "--duration",
        "2",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("34 runs (32 corners"), "{out}");
    assert!(out.contains("stopped with an error: 0"), "{out}");
    assert!(out.contains("worst run #"), "{out}");
}

/// `fj mismatch` runs the gains it is given: two_link at 1 kHz at the 32
/// corners of ±10 % mismatch tracks at 16 with the paper's gains and at all
/// 32 with `[presets.tuned]` (which `fj tune two_link --mismatch 0.1` found).
#[test]
fn mismatch_sweep_takes_a_preset_and_gains() {
    let sweep = |extra: &[&str]| {
        let mut args = vec![
            "mismatch", "two_link", "--rate", "1000", "--runs", "0", "--spread", "0.1",
        ];
        args.extend_from_slice(extra);
        let (ok, out, err) = fj(&args);
        assert!(ok, "{args:?}: {err}");
        out
    };
    let tracking = "tracking (second-half max |e1| ≤ 0.05 rad)";
    let paper = sweep(&[]);
    assert!(paper.contains(&format!("{tracking}: 16 of 32")), "{paper}");
    let tuned = sweep(&["--gains", "tuned"]);
    assert!(tuned.contains(&format!("{tracking}: 32 of 32")), "{tuned}");
    // --gain applies on top of the preset: the tuned set with the paper's
    // kd = 15 holds only 16 corners again (measured).
    let changed = sweep(&["--gains", "tuned", "--gain", "kd=15"]);
    assert!(
        changed.contains(&format!("{tracking}: 16 of 32")),
        "{changed}"
    );
    let (ok, _, err) = fj(&["mismatch", "two_link", "--gains", "fast"]);
    assert!(!ok && err.contains("fast"), "{err}");
}

#[test]
fn a_diverging_run_writes_what_it_has_and_says_what_diverged() {
    // two_link sampled at 300 Hz (its lowest stable rate is ≈ 331 Hz):
    // measured, joint 1's torque passes 1e12 at the sample t = 0.13 s.
    let dir = out_dir("two_link_300hz");
    let (ok, stdout, stderr) = fj(&[
        "simulate",
        "two_link",
        "--rate",
        "300",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok, "a diverging run must fail:\n{stdout}");
    for needle in [
        "the simulation diverged at t ≈ 0.130 s",
        "u (torque, N·m) of joint 1 reached",
        "beyond the divergence bound ±1e12",
        "`fj check two_link --rate 300`",
    ] {
        assert!(stderr.contains(needle), "no `{needle}` in:\n{stderr}");
    }
    assert!(
        stdout.contains("stopped early; 13 output samples recorded over 0.120 s"),
        "{stdout}"
    );
    // The CSV and figures up to the divergence.
    let csv = std::fs::read_to_string(dir.join("two_link.csv")).expect("csv written");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 13, "t = 0 … 0.12 s");
    assert!(
        rows.last().unwrap().starts_with("0.12,"),
        "{:?}",
        rows.last()
    );
    for f in [
        "two_link_position.png",
        "two_link_velocity.png",
        "two_link_torque.png",
    ] {
        assert_png(&dir.join(f), fj::figures::WIDTH, 10_000);
    }
    // The command it points at agrees: unstable at that rate.
    let (ok, check, stderr) = fj(&["check", "two_link", "--rate", "300"]);
    assert!(ok, "{stderr}");
    assert!(check.contains("locally unstable at 300 Hz"), "{check}");
}

/// `--gains NAME` runs a model file's `[presets.NAME]`; an unknown preset
/// is refused with the names there are.
#[test]
fn gain_presets_by_name() {
    let (ok, paper, err) = fj(&["simulate", "two_link", "--rate", "1000"]);
    assert!(ok, "{err}");
    let (ok, tuned, err) = fj(&["simulate", "two_link", "--rate", "1000", "--gains", "tuned"]);
    assert!(ok, "{err}");
    // Measured: decay rate 4.79 /s with the paper's gains, 8.90 /s tuned.
    let rate = |out: &str| -> f64 {
        out.lines()
            .find_map(|l| l.strip_prefix("decay rate of |e1|"))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    };
    assert!(rate(&paper) > 4.5 && rate(&paper) < 5.1, "{paper}");
    assert!(rate(&tuned) > 8.0, "{tuned}");
    let (ok, _, err) = fj(&["simulate", "two_link", "--gains", "fast"]);
    assert!(!ok);
    assert!(
        err.contains("--gains fast: `two_link` has no preset `fast` (presets: tuned)"),
        "{err}"
    );
    let (ok, _, err) = fj(&["check", "panda", "--gains", "tuned"]);
    assert!(!ok);
    assert!(
        err.contains("`panda` has no preset `tuned` (presets: paper, real_drive)"),
        "{err}"
    );
    let (ok, _, err) = fj(&["simulate", "fjgen/tests/models/four_r.toml", "--gains", "x"]);
    assert!(!ok);
    assert!(
        err.contains("its file has no [presets.NAME] table"),
        "{err}"
    );
}

/// `fj simulate --trajectory FILE`: a planner's CSV of waypoints drives the
/// run (the two-link arm at 1 kHz, positions only, irregular times), and a
/// broken file is refused with file:line:col and nothing run.
#[test]
fn simulate_tracks_a_waypoint_csv_and_refuses_a_broken_one() {
    let dir = out_dir("trajectory");
    let good = dir.join("moves.csv");
    std::fs::write(
        &good,
        "# from a planner\nt,q_0,q_1\n0.0,0.2,-0.3\n0.7,0.5,-0.1\n1.1,0.4,0.3\n2.0,-0.1,0.2\n2.6,0.0,0.0\n",
    )
    .unwrap();
    let g = good.to_str().unwrap();
    let (ok, stdout, stderr) = fj(&["simulate", "two_link", "--rate", "1000", "--trajectory", g]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("reference: 5 waypoints from"), "{stdout}");
    assert!(
        stdout.contains("over 3.600 s"),
        "ends 1 s after the last waypoint:\n{stdout}"
    );
    let second_half: f64 = stdout
        .lines()
        .find(|l| l.starts_with("max |e1|, second half"))
        .and_then(|l| l.split_whitespace().nth(4))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no second-half line:\n{stdout}"));
    assert!(second_half < 1e-3, "{second_half:e} rad\n{stdout}");

    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "t,q_0,q_1\n0.0,0.2,-0.3\n0.0,0.5,-0.1\n").unwrap();
    let b = bad.to_str().unwrap();
    let (ok, stdout, stderr) = fj(&["simulate", "two_link", "--trajectory", b]);
    assert!(!ok, "{stdout}");
    let want = format!("{b}:3:1: time 0.0 is not after the previous row's (0.0, line 2)");
    assert!(stderr.contains(&want), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let (ok, _, stderr) = fj(&["simulate", "panda", "--trajectory", b]);
    assert!(
        !ok && stderr.contains(":1:1: 3 columns, expected 8"),
        "{stderr}"
    );
}

#[test]
fn simulate_reads_a_ros_joint_trajectory_and_retimes_it_to_the_models_limits() {
    let dir = out_dir("ros_trajectory");
    let point = |q: [f64; 7], sec: u32, nanosec: u32| {
        format!(
            r#"{{"positions": {q:?}, "velocities": [], "accelerations": [], "effort": [],
                "time_from_start": {{"sec": {sec}, "nanosec": {nanosec}}}}}"#
        )
    };
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let mut bent = ready;
    bent[0] += 0.8;
    bent[3] += 0.6;
    // 0.4 s for 0.8 rad: faster than Franka's velocity limit allows.
    let json = format!(
        r#"{{"joint_names": ["j1","j2","j3","j4","j5","j6","j7"], "points": [{}, {}, {}]}}"#,
        point(ready, 0, 0),
        point(bent, 0, 400_000_000),
        point(ready, 1, 0)
    );
    let file = dir.join("moves.json");
    std::fs::write(&file, json).unwrap();
    let f = file.to_str().unwrap();
    let (ok, stdout, stderr) = fj(&[
        "simulate",
        "panda",
        "--rate",
        "1000",
        "--trajectory",
        f,
        "--retime",
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("retimed to the model's velocity"))
        .unwrap_or_else(|| panic!("no retime line:\n{stdout}"));
    // The planner's 1 s is too fast (limit ratio above 1), so the retimed
    // path takes longer.
    let numbers: Vec<f64> = line
        .split([' ', ';', ')'])
        .filter_map(|w| w.parse().ok())
        .collect();
    let [new, old, ratio, ..] = numbers[..] else {
        panic!("{line}")
    };
    assert!(old == 1.0 && new > 1.0, "{line}");
    let second_half: f64 = stdout
        .lines()
        .find(|l| l.starts_with("max |e1|, second half"))
        .and_then(|l| l.split_whitespace().nth(4))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no second-half line:\n{stdout}"));
    assert!(second_half < 1e-4, "{second_half:e} rad\n{stdout}");
    assert!(ratio > 1.0, "{line}");

    let (ok, _, stderr) = fj(&["simulate", "two_link", "--trajectory", f, "--retime"]);
    assert!(
        !ok && stderr.contains("joint_names has 7 names, expected 2"),
        "{stderr}"
    );
    let two = dir.join("two.json");
    std::fs::write(
        &two,
        r#"{"points": [{"positions": [0, 0], "time_from_start": 0},
                       {"positions": [0.3, 0.1], "time_from_start": 2}]}"#,
    )
    .unwrap();
    let (ok, _, stderr) = fj(&[
        "simulate",
        "two_link",
        "--trajectory",
        two.to_str().unwrap(),
        "--retime",
    ]);
    assert!(
        !ok && stderr.contains("model `two_link` has no motion limits for --retime"),
        "{stderr}"
    );
}

/// A compiled model whose file changed since the build (as `fj identify
/// --write` changes K) is not used stale: `fj simulate two_link` run
/// beside a `models/two_link.toml` with another K interprets that file,
/// says so, and gives that arm's run; the unchanged file keeps the
/// compiled model.
#[test]
fn a_model_file_changed_since_the_build_is_used_not_the_stale_compiled_one() {
    let dir = support::scratch("cli", "stale");
    std::fs::create_dir_all(dir.join("models")).unwrap();
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/two_link.toml"))
            .unwrap();
    let run = |text: &str| {
        std::fs::write(dir.join("models/two_link.toml"), text).unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_fj"))
            .args(["simulate", "two_link", "--duration", "1"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success());
        (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (out, err) = run(&text);
    assert!(out.contains("compiled into fjctrl"), "{out}");
    assert!(!err.contains("differs"), "{err}");
    let stiffer = text.replace("stiffness = [10.0, 5.0]", "stiffness = [12.0, 5.0]");
    assert_ne!(stiffer, text);
    let (out2, err) = run(&stiffer);
    assert!(
        err.contains("differs from the two_link compiled in (stiffness): using the file"),
        "{err}"
    );
    assert!(out2.contains("interpreted from the model file"), "{out2}");
    let max_e1 = |o: &str| {
        o.lines()
            .find(|l| l.starts_with("max |e1|, second half"))
            .unwrap_or_else(|| panic!("{o}"))
            .to_string()
    };
    assert_ne!(max_e1(&out), max_e1(&out2));
}
