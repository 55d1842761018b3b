//! End to end: adding a model file to `models/` gives a new module
//! `fjctrl::models::<name>`, and a broken model file fails the build with its
//! rustc-style message.
//!
//! Each test copies the workspace sources (manifests, lock file, `fjcore/`,
//! `fjgen/`, `fjctrl/`, `models/`, `src/`, `docs/`, never any `target/` or `.git/`) to
//! its own scratch folder under `CARGO_TARGET_TMPDIR`, changes the models
//! there and runs the real `cargo` on it, offline. All scratch builds share
//! one target folder, `<workspace target>/e2e-target`, so the registry
//! dependencies are compiled once; the copies keep the sources' modification
//! times and always live at the same paths, so a rerun also reuses `fjgen`.
//!
//! Cargo hashes path packages by their path relative to the workspace root,
//! so the two scratch copies share `fjctrl`'s artifacts and `OUT_DIR` in the
//! shared target. Switching copies is still correct (cargo sees that the
//! rerun-if-changed paths changed and reruns the build script), but it would
//! also rerun the script, so the two tests take turns
//! ([`SCRATCH_BUILDS`]): between the two builds of the first test nothing but
//! the edit of the model file can make the build script rerun.
//!
//! Runtime, measured on 2 cores: about 2 minutes on the very first run
//! (124 s: the registry dependencies of `fjgen`, `syn` 3 and friends, are
//! compiled into `e2e-target`), then 5–11 s (the `fjctrl` builds with the
//! new models), plus a `fjgen` rebuild whenever its sources changed.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

// ----------------------------------------------------------------- scratch

/// Held for the whole of each test: one scratch workspace builds at a time.
static SCRATCH_BUILDS: Mutex<()> = Mutex::new(());

fn take_turn() -> MutexGuard<'static, ()> {
    SCRATCH_BUILDS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The workspace root (the root package's manifest folder).
fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The target folder every scratch build shares: next to `tmp/` in the
/// workspace's target folder, never the outer `debug/` (no lock contention
/// with the `cargo test` that runs us).
fn shared_target() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().unwrap_or(tmp).join("e2e-target")
}

/// Copies `src` to `dst` recursively, skipping `target/` and `.git/` and
/// keeping each file's modification time (so cargo finds an unchanged copy
/// fresh on the next run).
fn copy_tree(src: &Path, dst: &Path) {
    fs::create_dir_all(dst).unwrap_or_else(|e| panic!("create {}: {e}", dst.display()));
    for entry in fs::read_dir(src).unwrap_or_else(|e| panic!("read {}: {e}", src.display())) {
        let entry = entry.expect("directory entry");
        let name = entry.file_name();
        if name == "target" || name == ".git" {
            continue;
        }
        let from = entry.path();
        let to = dst.join(&name);
        let kind = entry.file_type().expect("file type");
        if kind.is_dir() {
            copy_tree(&from, &to);
        } else if kind.is_file() {
            copy_file(&from, &to);
        }
    }
}

fn copy_file(from: &Path, to: &Path) {
    fs::copy(from, to)
        .unwrap_or_else(|e| panic!("copy {} -> {}: {e}", from.display(), to.display()));
    let modified = fs::metadata(from).and_then(|m| m.modified());
    if let Ok(t) = modified {
        let _ = fs::File::options()
            .write(true)
            .open(to)
            .and_then(|f| f.set_modified(t));
    }
}

/// A fresh copy of the workspace at `<CARGO_TARGET_TMPDIR>/add_model/<name>`
/// with a `probe` member crate added (its `main.rs` is `probe_main`, or a
/// stub). Returns the scratch root.
fn scratch_workspace(name: &str, probe_main: Option<&str>) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("add_model")
        .join(name);
    if root.exists() {
        fs::remove_dir_all(&root).unwrap_or_else(|e| panic!("remove {}: {e}", root.display()));
    }
    fs::create_dir_all(&root).expect("create scratch root");
    let ws = workspace();
    for file in ["Cargo.toml", "Cargo.lock"] {
        copy_file(&ws.join(file), &root.join(file));
    }
    for dir in [
        "fjcore", "fjgen", "fjctrl", "fjsim", "fjc", "fjpy", "models", "src", "docs", "benches",
        "tests",
    ] {
        if ws.join(dir).is_dir() {
            copy_tree(&ws.join(dir), &root.join(dir));
        }
    }
    assert!(
        !root.join("target").exists(),
        "the scratch copy must not hold a target folder"
    );

    // Register the probe crate as a workspace member.
    let manifest = fs::read_to_string(root.join("Cargo.toml")).expect("read scratch manifest");
    assert!(
        manifest.contains("members = ["),
        "the workspace manifest lists its members as `members = [...]`"
    );
    let manifest = manifest.replacen("members = [", "members = [\"probe\", ", 1);
    fs::write(root.join("Cargo.toml"), manifest).expect("write scratch manifest");

    let probe = root.join("probe");
    fs::create_dir_all(probe.join("src")).expect("create probe");
    fs::write(
        probe.join("Cargo.toml"),
        "[package]\nname = \"probe\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n\
         [dependencies]\nfjctrl = { path = \"../fjctrl\" }\n",
    )
    .expect("write probe manifest");
    fs::write(
        probe.join("src/main.rs"),
        probe_main.unwrap_or("fn main() {}\n"),
    )
    .expect("write probe main");
    root
}

/// `cargo <args> --offline` in the scratch workspace, into the shared target.
fn cargo(root: &Path, args: &[&str]) -> Output {
    // `--offline` first: a global flag, so it never lands after a `--`
    // among the test binaries' arguments.
    Command::new(env!("CARGO"))
        .arg("--offline")
        .args(args)
        .current_dir(root)
        .env("CARGO_TARGET_DIR", shared_target())
        .env_remove("FJ_MODELS_DIR")
        .env_remove("CARGO_BUILD_TARGET_DIR")
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap_or_else(|e| panic!("cannot run cargo: {e}"))
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

// ------------------------------------------------------------ the new model

/// A new arm, not one of the shipped models: two links carrying three point
/// masses — `m1` on link 1 at `c1` from the shoulder, `m2` (the elbow motor)
/// at the end of link 1, `m3` (the payload) at the tip of link 2. Only D and
/// g are given, so fjgen derives C by the Christoffel symbols.
const M3_PLACEHOLDER: &str = "@M3@";
const THREE_MASS: &str = r#"# Two-link planar arm carrying three point masses (written for the add_model test).
name = "three_mass"
description = "Two links, three point masses: link 1 mass, elbow motor, payload"
joints = 2

[parameters]
m1 = 1.5        # kg, on link 1 at c1
c1 = 0.2        # m
m2 = 0.8        # kg, elbow motor at the end of link 1
len1 = 0.4      # m
m3 = @M3@       # kg, payload at the tip of link 2
len2 = 0.3      # m
grav = 9.81     # m/s^2

[dynamics]
inertia = [
  ["m1*c1^2 + m2*len1^2 + m3*(len1^2 + len2^2 + 2*len1*len2*cos(q2))", "m3*(len2^2 + len1*len2*cos(q2))"],
  ["m3*len2^2"],
]
gravity = [
  "(m1*c1 + (m2 + m3)*len1)*grav*cos(q1) + m3*grav*len2*cos(q1 + q2)",
  "m3*grav*len2*cos(q1 + q2)",
]
stiffness = [60.0, 25.0]
actuator_inertia = [0.3, 0.1]
actuator_damping = [2.0, 0.8]

[gains]
lambda1 = 8.0
kd = 12.0
l1 = 100.0
k1 = 200.0
k2 = 100.0
l2 = 100.0

[scenario]
duration = 5.0
q1 = [0.2, -0.3]
x1 = [0.2, -0.3]
reference = [
  { kind = "point_to_point", from = 0.2, to = 1.0, start = 0.5, duration = 2.0 },
  { kind = "constant", value = -0.3 },
]
"#;

const STIFFNESS: [f64; 2] = [60.0, 25.0];

/// The fixed evaluation point (also written into the probe below).
const Q: [f64; 2] = [0.3, -0.7];
const QD_DDOT: [f64; 2] = [0.4, -1.1];
const QD_DOT_MOVING: [f64; 2] = [0.8, -0.5];

/// The probe: evaluates the new module at the fixed point and prints
/// `label v1 v2` lines (f64 `Debug`, which round-trips).
const PROBE_MAIN: &str = r#"use fjctrl::models::three_mass::{self as m, N, alpha1, control, coriolis};
use fjctrl::{Controller, LawInputs};

fn show(label: &str, v: &[f64]) {
    let vals: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    println!("{label} {}", vals.join(" "));
}

fn main() {
    let gains = m::DEFAULT_GAINS;
    // q1 = q1d, so e1 = 0; p1 = 0, so r̂1 = p1 + l1 e1 = 0; q̇1d = 0: at rest.
    let rest = LawInputs {
        q1: [0.3, -0.7],
        x1: [0.25, -0.6],
        p1: [0.0; N],
        p2: [0.1, -0.2],
        q1d: [0.3, -0.7],
        q1d_dot: [0.0; N],
        q1d_ddot: [0.4, -1.1],
        q1d_d3: [0.5, 0.2],
        q1d_d4: [-0.3, 0.7],
    };
    show("alpha1_rest", &alpha1(&rest, &gains));
    // Same, but the reference moves: q̂̇1 = v1 = q̇1d, so C(q1, q̇1d) q̇1d enters.
    let moving = LawInputs { q1d_dot: [0.8, -0.5], ..rest };
    show("alpha1_moving", &alpha1(&moving, &gains));
    let c = coriolis(&rest.q1, &moving.q1d_dot);
    show("coriolis", &[c[0][0], c[0][1], c[1][0], c[1][1]]);
    let out = control(&rest, &gains);
    show("u", &out.u);
    show("p1_dot", &out.p1_dot);
    show("p2_dot", &out.p2_dot);
    show("stiffness", &m::STIFFNESS);
    // The module plugs into the run-time controller.
    let mut ctl = Controller::<m::Model, N>::with_default_gains();
    let r = m::SCENARIO.reference.sample(0.0);
    ctl.reset(&m::SCENARIO.q1, &m::SCENARIO.x1, &r).expect("reset");
    let u = ctl.step(1e-3, &m::SCENARIO.q1, &m::SCENARIO.x1, &r).expect("step");
    show("step_u", &u);
    println!("name {}", m::NAME);
}
"#;

/// The hand model, independent of fjgen: D(q), g(q) and the Christoffel
/// C(q, dq) of the three-mass arm, for payload `m3`.
struct Hand {
    m3: f64,
}

impl Hand {
    const M1: f64 = 1.5;
    const C1: f64 = 0.2;
    const M2: f64 = 0.8;
    const L1: f64 = 0.4;
    const L2: f64 = 0.3;
    const G: f64 = 9.81;

    fn inertia(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let (m3, l1, l2) = (self.m3, Self::L1, Self::L2);
        let c2 = q[1].cos();
        let d11 = Self::M1 * Self::C1 * Self::C1
            + Self::M2 * l1 * l1
            + m3 * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2);
        let d12 = m3 * (l2 * l2 + l1 * l2 * c2);
        let d22 = m3 * l2 * l2;
        [[d11, d12], [d12, d22]]
    }

    fn gravity(&self, q: [f64; 2]) -> [f64; 2] {
        let tip = self.m3 * Self::G * Self::L2 * (q[0] + q[1]).cos();
        let shoulder =
            (Self::M1 * Self::C1 + (Self::M2 + self.m3) * Self::L1) * Self::G * q[0].cos();
        [shoulder + tip, tip]
    }

    /// Christoffel form: with h = −m3 l1 l2 sin q2 (= ½ ∂D11/∂q2 = ∂D12/∂q2),
    /// C = [[h dq2, h (dq1 + dq2)], [−h dq1, 0]].
    fn coriolis(&self, q: [f64; 2], dq: [f64; 2]) -> [[f64; 2]; 2] {
        let h = -self.m3 * Self::L1 * Self::L2 * q[1].sin();
        [[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]]
    }

    /// α1 at e1 = 0, r̂1 = 0 (so v1 = q̇1d = q̂̇1):
    /// q1 + K⁻¹ (D(q1) q̈1d + C(q1, q̇1d) q̇1d + g(q1)).
    fn alpha1(&self, q: [f64; 2], qd_dot: [f64; 2], qd_ddot: [f64; 2]) -> [f64; 2] {
        let d = self.inertia(q);
        let c = self.coriolis(q, qd_dot);
        let g = self.gravity(q);
        let mut a = [0.0; 2];
        for i in 0..2 {
            let torque = d[i][0] * qd_ddot[0]
                + d[i][1] * qd_ddot[1]
                + c[i][0] * qd_dot[0]
                + c[i][1] * qd_dot[1]
                + g[i];
            a[i] = q[i] + torque / STIFFNESS[i];
        }
        a
    }
}

/// The probe's output: one `label values...` line each.
fn parse(stdout: &str) -> Vec<(String, Vec<f64>)> {
    stdout
        .lines()
        .filter(|l| !l.starts_with("name "))
        .map(|l| {
            let mut words = l.split_whitespace();
            let label = words.next().unwrap_or_default().to_string();
            let vals = words
                .map(|w| {
                    w.parse::<f64>()
                        .unwrap_or_else(|e| panic!("`{w}` in `{l}` is not a number: {e}"))
                })
                .collect();
            (label, vals)
        })
        .collect()
}

fn get<'a>(out: &'a [(String, Vec<f64>)], label: &str) -> &'a [f64] {
    &out.iter()
        .find(|(l, _)| l == label)
        .unwrap_or_else(|| panic!("the probe printed no `{label}`: {out:?}"))
        .1
}

fn assert_close(label: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{label}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-10 * (1.0 + w.abs()),
            "{label}: got {got:?}, hand formula gives {want:?}"
        );
    }
}

/// Runs the probe and checks it against the hand model with payload `m3`.
fn run_probe(root: &Path, m3: f64) -> Vec<(String, Vec<f64>)> {
    let out = cargo(root, &["run", "-q", "-p", "probe"]);
    let stdout = text(&out.stdout);
    assert!(
        out.status.success(),
        "the probe did not build or run:\n{}\n{stdout}",
        text(&out.stderr)
    );
    assert!(
        stdout.lines().any(|l| l == "name three_mass"),
        "module name:\n{stdout}"
    );
    let vals = parse(&stdout);
    for (label, v) in &vals {
        assert!(
            !v.is_empty() && v.iter().all(|x| x.is_finite()),
            "`{label}` is not all finite: {v:?}"
        );
    }
    let hand = Hand { m3 };
    assert_close(
        "alpha1 at rest",
        get(&vals, "alpha1_rest"),
        &hand.alpha1(Q, [0.0; 2], QD_DDOT),
    );
    assert_close(
        "alpha1 with a moving reference",
        get(&vals, "alpha1_moving"),
        &hand.alpha1(Q, QD_DOT_MOVING, QD_DDOT),
    );
    let c = hand.coriolis(Q, QD_DOT_MOVING);
    assert_close(
        "derived coriolis",
        get(&vals, "coriolis"),
        &[c[0][0], c[0][1], c[1][0], c[1][1]],
    );
    assert_close("stiffness", get(&vals, "stiffness"), &STIFFNESS);
    vals
}

#[test]
fn adding_a_model_file_gives_a_new_module() {
    let _turn = take_turn();
    let root = scratch_workspace("new_module", Some(PROBE_MAIN));
    let model = root.join("models/three_mass.toml");
    fs::write(&model, THREE_MASS.replace(M3_PLACEHOLDER, "0.5")).expect("write the new model");

    let before = run_probe(&root, 0.5);

    // Change the payload: the build script must rerun (rerun-if-changed on
    // the file) and the module be regenerated with the new value.
    fs::write(&model, THREE_MASS.replace(M3_PLACEHOLDER, "1.25")).expect("edit the new model");
    let after = run_probe(&root, 1.25);

    for label in ["alpha1_rest", "alpha1_moving", "coriolis", "u"] {
        let (b, a) = (get(&before, label), get(&after, label));
        assert_ne!(b, a, "`{label}` did not change with the payload");
    }
}

#[test]
fn a_broken_model_fails_the_build_with_its_message() {
    let _turn = take_turn();
    let root = scratch_workspace("broken_model", None);
    let bad_line = r#"gravity = ["mgll*sin(q1)"]"#;
    let broken = format!(
        "# A one-link arm whose gravity names a parameter that does not exist.\n\
         name = \"broken_arm\"\n\
         joints = 1\n\
         \n\
         [parameters]\n\
         mgl = 5.0\n\
         \n\
         [dynamics]\n\
         inertia = [[2.0]]\n\
         {bad_line}\n\
         stiffness = [50.0]\n\
         actuator_inertia = [1.0]\n\
         actuator_damping = [1.0]\n\
         \n\
         [gains]\n\
         lambda1 = 5.0\n\
         kd = 10.0\n\
         l1 = 40.0\n\
         k1 = 30.0\n\
         k2 = 30.0\n\
         l2 = 40.0\n\
         \n\
         [scenario]\n\
         duration = 1.0\n\
         q1 = [0.0]\n\
         x1 = [0.0]\n\
         reference = [{{ kind = \"constant\", value = 0.5 }}]\n"
    );
    // Where `mgll` is, 1-based.
    let line = broken
        .lines()
        .position(|l| l == bad_line)
        .expect("bad line")
        + 1;
    let col = bad_line.find("mgll").expect("mgll") + 1;
    fs::write(root.join("models/broken_arm.toml"), &broken).expect("write the broken model");

    let out = cargo(&root, &["build", "-p", "fjctrl"]);
    let stderr = text(&out.stderr);
    assert!(
        !out.status.success(),
        "the build succeeded with a broken model:\n{stderr}"
    );
    let location = format!("broken_arm.toml:{line}:{col}");
    assert!(stderr.contains(&location), "no `{location}` in:\n{stderr}");
    assert!(
        stderr.contains(bad_line),
        "the offending source line is not shown:\n{stderr}"
    );
    assert!(
        stderr.contains("unknown symbol `mgll`"),
        "no `unknown symbol` message:\n{stderr}"
    );
    assert!(
        stderr.contains("did you mean `mgl`"),
        "no suggestion of the close parameter:\n{stderr}"
    );
    // Easy to find: cargo prints the build script's `cargo::error` lines
    // first, naming the file and the problem, before the failed command
    // and its stderr.
    let first = stderr.find("error: ").map(|i| &stderr[i..]);
    let headline = "broken_arm.toml` is invalid: fj could not generate its controller (1 problem)";
    assert!(
        first.is_some_and(|f| f.lines().next().is_some_and(|l| l.contains(headline))),
        "the first error does not name the file:\n{stderr}"
    );
    let summary = format!("{location}: unknown symbol `mgll`");
    let (at_summary, at_failed) = (
        stderr.find(&summary),
        stderr.find("failed to run custom build command"),
    );
    assert!(
        at_summary.is_some() && at_failed.is_some() && at_summary < at_failed,
        "no `{summary}` before the failed command:\n{stderr}"
    );
    assert!(
        !stderr.contains("panicked"),
        "the build script panicked:\n{stderr}"
    );
    assert!(
        !stderr.contains("RUST_BACKTRACE"),
        "a backtrace hint instead of a model error:\n{stderr}"
    );
}

// ------------------------------------------------------------- large arms

/// The large arms, user-style model files kept beside the tests (never in
/// `models/`): a UR5-like six-joint standard-DH arm and an iiwa-like
/// seven-joint modified-DH arm, both with default options.
const LARGE_ARMS: [&str; 2] = ["six_dh", "seven_dh"];

fn large_arm(name: &str) -> String {
    let path = workspace()
        .join("tests/large_arms")
        .join(format!("{name}.toml"));
    fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The promise of issue "any arm, as it comes": a six- and a seven-joint
/// arm dropped into `models/` with default options, and `cargo build
/// --release` and the whole test suite pass on them. Slow (a release build
/// and the test suite of a scratch workspace), so ignored by default. CI
/// makes the same promise more cheaply: `.ci/run` copies both files into its
/// clean clone's `models/` before it builds and runs the suite once, and
/// checks the same per-model test lines.
#[test]
#[ignore = "slow: builds and tests a scratch workspace with a six- and a seven-joint arm"]
fn six_and_seven_joint_arms_build_and_pass_the_suite() {
    let _turn = take_turn();
    let root = scratch_workspace("large_arms", None);
    for name in LARGE_ARMS {
        fs::write(root.join(format!("models/{name}.toml")), large_arm(name)).expect("write arm");
    }

    let started = std::time::Instant::now();
    let out = cargo(&root, &["build", "--release", "--workspace"]);
    assert!(
        out.status.success(),
        "cargo build --release failed with the large arms:\n{}",
        text(&out.stderr)
    );
    eprintln!(
        "large arms: cargo build --release {:.0?}",
        started.elapsed()
    );

    // The suite, as a user runs it, but not this file's own scratch builds.
    let started = std::time::Instant::now();
    let out = cargo(
        &root,
        &[
            "test",
            "--workspace",
            "--no-fail-fast",
            "--",
            "--skip",
            "adding_a_model_file_gives_a_new_module",
            "--skip",
            "a_broken_model_fails_the_build_with_its_message",
        ],
    );
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(
        out.status.success(),
        "cargo test --workspace failed with the large arms:\n{stdout}\n{stderr}"
    );
    eprintln!(
        "large arms: cargo test --workspace {:.0?}",
        started.elapsed()
    );
    // The per-model checks really ran on the new arms.
    for model in LARGE_ARMS {
        for test in [
            "fast_path_equals_contract_formulas",
            "partials_equal_num_dual_derivatives",
            "alpha1_is_eq_9",
        ] {
            let line = format!("test {model}::{test} ... ok");
            assert!(stdout.contains(&line), "no `{line}` in:\n{stdout}");
        }
        let line = format!("test no_allocation::{model} ... ok");
        assert!(stdout.contains(&line), "no `{line}` in:\n{stdout}");
        let line = format!("test agreement::{model} ... ok");
        assert!(stdout.contains(&line), "no `{line}` in:\n{stdout}");
        let note = format!("{model}: not a shipped model, so no op-count pin");
        assert!(
            stderr.contains(&note) || stdout.contains(&note),
            "no `{note}`"
        );
    }
}
