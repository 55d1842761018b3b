//! `fj new` end to end: the scaffold for the test Panda-with-hand URDF is
//! deterministic, refuses to overwrite, fails at each "TODO" with the
//! right line until K, J, B are given, and once they are (by text
//! replacement, nothing else edited) `fj check` and `fj simulate` run on it
//! and its generated module compiles and computes the arm's D and g. The
//! compile builds `fjctrl`'s sources with the generated module in a
//! scratch crate (no build script, so no `fjgen` build), into
//! `<target>/scaffold-target`; about 30–60 s on 2 cores the first time.

use std::path::{Path, PathBuf};
use std::process::Command;

use fjgen::generate::{Options, Pipeline};

mod support;
use support::fj;

/// The independent numerical CRBA/RNEA that fjgen's tests check the
/// symbolic D and g against.
#[path = "../fjgen/tests/support/numeric.rs"]
mod numeric;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn hand_urdf() -> PathBuf {
    workspace().join("tests/urdf/panda_hand.urdf")
}

/// A fresh scratch folder.
fn scratch(name: &str) -> PathBuf {
    support::scratch("scaffold", name)
}

/// `fj new <name> --urdf <hand URDF> --out <dir>`; the file written.
fn new_from_urdf(name: &str, dir: &Path, extra: &[&str]) -> PathBuf {
    let urdf = hand_urdf();
    let mut args = vec![
        "new",
        name,
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    let (ok, stdout, stderr) = fj(&args);
    assert!(ok, "fj new failed: {stderr}");
    let file = dir.join(format!("{name}.toml"));
    assert!(
        stdout.contains(&format!("wrote {}", file.display())),
        "{stdout}"
    );
    file
}

/// The line (1-based) of `text` starting with `prefix`, and the column of
/// the first `"TODO"` on it.
fn todo_at(text: &str, prefix: &str) -> (usize, usize) {
    let (i, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting with {prefix:?}"));
    (i + 1, line.find("\"TODO\"").expect("a placeholder") + 1)
}

/// The Panda's K, J, B (as models/panda.toml assumes them), replacing the
/// scaffold's placeholders line by line.
fn fill_kjb(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let filled = if line.starts_with("stiffness = ") {
            "stiffness = [1.0e4, 1.0e4, 1.0e4, 1.0e4, 5.0e3, 5.0e3, 5.0e3]"
        } else if line.starts_with("actuator_inertia = ") {
            "actuator_inertia = [0.605721456, 0.605721456, 0.462474144, 0.462474144, 0.205544064, 0.205544064, 0.205544064]"
        } else if line.starts_with("actuator_damping = ") {
            "actuator_damping = [5.0, 5.0, 5.0, 5.0, 2.0, 2.0, 2.0]"
        } else {
            line
        };
        out.push_str(filled);
        out.push('\n');
    }
    out
}

#[test]
fn urdf_scaffold_is_deterministic_and_keeps_existing_files() {
    let (a, b) = (scratch("det_a"), scratch("det_b"));
    let fa = new_from_urdf("hand_arm", &a, &[]);
    let fb = new_from_urdf("hand_arm", &b, &[]);
    let text = std::fs::read_to_string(&fa).expect("written");
    assert_eq!(text, std::fs::read_to_string(&fb).expect("written"));

    // No overwrite without --force; with it, the same bytes again.
    let urdf = hand_urdf();
    let args = [
        "new",
        "hand_arm",
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
    ];
    std::fs::write(&fa, "edited by hand\n").unwrap();
    let (ok, _, stderr) = fj(&args);
    assert!(!ok);
    assert!(
        stderr.contains("exists; give --force to replace it"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&fa).unwrap(), "edited by hand\n");
    new_from_urdf("hand_arm", &a, &["--force"]);
    assert_eq!(std::fs::read_to_string(&fa).unwrap(), text);

    // The URDF by a path relative to the written file, none absolute.
    let line = text
        .lines()
        .find(|l| l.starts_with("file = "))
        .expect("file line");
    let written = line.split('"').nth(1).expect("quoted path");
    assert!(!Path::new(written).is_absolute(), "{line}");
    assert_eq!(
        a.join(written).canonicalize().unwrap(),
        urdf.canonicalize().unwrap()
    );
    assert!(!text.contains(workspace().to_str().unwrap()));
    for needle in [
        "joints = 7",
        "base = \"panda_link0\"",
        "tip = \"panda_hand\"",
        "#    4  panda_joint4  revolute    panda_link4  [-3.0718, -0.0698] rad, 87 N·m",
        "#    7  panda_joint7  revolute    panda_link7  [-2.8973, 2.8973] rad, 12 N·m",
        "#   panda_finger_joint1 (prismatic, [0, 0.04] m): at 0 m (by default), 0.015 kg into joint 7's body",
        "#   panda_finger_joint2 (prismatic, [0, 0.04] m): at 0 m (as it mimics panda_finger_joint1), 0.015 kg into joint 7's body",
        "# locked = { panda_finger_joint1 = 0.0 }",
        "# torque = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]",
        "explicit_partials = false",
        "q1 = [0.0, 0.0, 0.0, -1.5708, 0.0, 1.8675, 0.0]",
        "{ kind = \"sinusoid\", amplitude = 0.1, omega = 1.0, offset = 1.8675 },",
        "lambda1 = 9.0",
    ] {
        assert!(text.contains(needle), "scaffold lacks {needle:?}:\n{text}");
    }
}

#[test]
fn untouched_scaffold_names_each_placeholder_at_its_line() {
    let dir = scratch("untouched");
    let file = new_from_urdf("hand_arm", &dir, &[]);
    let text = std::fs::read_to_string(&file).unwrap();
    let errs = match Pipeline::from_file(&file) {
        Ok(_) => panic!("the untouched scaffold loaded"),
        Err(fjgen::generate::Error::Model(e)) => e,
        Err(e) => panic!("{e}"),
    };
    let got: Vec<(String, (usize, usize))> = errs
        .iter()
        .map(|e| (e.message.clone(), e.location()))
        .collect();
    assert_eq!(
        got,
        [
            (
                "K (`stiffness`, the joint springs) is not given yet".to_owned(),
                todo_at(&text, "stiffness = ")
            ),
            (
                "J (`actuator_inertia`, the motors' inertia) is not given yet".to_owned(),
                todo_at(&text, "actuator_inertia = ")
            ),
            (
                "B (`actuator_damping`, the motors' viscous friction) is not given yet".to_owned(),
                todo_at(&text, "actuator_damping = ")
            ),
        ]
    );
    // fj check says so at file:line:col.
    let (ok, _, stderr) = fj(&["check", file.to_str().unwrap()]);
    assert!(!ok);
    let (line, col) = todo_at(&text, "stiffness = ");
    assert!(
        stderr.contains(&format!("hand_arm.toml:{line}:{col}")),
        "{stderr}"
    );
    assert!(stderr.contains("typical: 1e3–1e4 N·m/rad"), "{stderr}");
    assert!(stderr.contains("LINK side of the gearbox"), "{stderr}");
}

#[test]
fn filled_scaffold_checks_simulates_and_compiles() {
    let dir = scratch("filled");
    let file = new_from_urdf("hand_arm", &dir, &[]);
    let text = fill_kjb(&std::fs::read_to_string(&file).unwrap());
    std::fs::write(&file, &text).unwrap();
    let path = file.to_str().unwrap();

    // (a) fj check: every model check passes and the merges are listed.
    let (ok, stdout, stderr) = fj(&[
        "check",
        path,
        "--samples",
        "8",
        "--times",
        "1",
        "--rate",
        "none",
    ]);
    assert!(ok, "{stderr}");
    for needle in [
        "hand_arm: 7 joints, all checks passed",
        "chain `panda_link0` → `panda_hand`, 7 joints",
        "merged: `panda_finger_joint1` (prismatic) locked at 0 m (the default): link `panda_leftfinger` and below, 0.015 kg, into the body of joint 7 `panda_joint7`",
        "merged: `panda_finger_joint2` (prismatic) locked at 0 m (mimics `panda_finger_joint1` with multiplier 1 and offset 0)",
        "position limits from the URDF (<limit lower upper>); torque limits from the URDF (<limit effort>)",
        "verdict: locally stable",
    ] {
        assert!(
            stdout.contains(needle),
            "fj check lacks {needle:?}:\n{stdout}"
        );
    }

    // (b) fj simulate through the interpreter: the arm tracks.
    let (ok, stdout, stderr) = fj(&["simulate", path, "--duration", "1"]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("interpreted from the model file"),
        "{stdout}"
    );
    let max_e1: f64 = stdout
        .lines()
        .find(|l| l.starts_with("max |e1| "))
        .and_then(|l| l.split_whitespace().nth(2))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no max |e1| in:\n{stdout}"));
    assert!(max_e1 < 1e-2, "max |e1| = {max_e1} rad over 1 s:\n{stdout}");

    // (c) The generated module compiles with fjctrl's sources and computes
    // the arm's D and g (against the numerical CRBA/RNEA of the chain).
    let mut p = Pipeline::from_file(&file).unwrap_or_else(|e| panic!("{e}"));
    let code = p.emit(&Options::default()).expect("emits").code;
    let chain = p.model.chain.clone().expect("a chain");
    let q = [0.3, -0.5, 0.2, -1.9, 0.4, 1.6, -0.7];
    let d = numeric::crba(&chain, &q);
    let g = numeric::gravity(&chain, &q);
    let printed = compile_and_run(&code, &q);
    assert_eq!(printed.len(), 7 + 49 + 7 + 7, "{printed:?}");
    let scale = d.abs().max();
    for i in 0..7 {
        assert!((printed[i] - g[i]).abs() <= 1e-12 * g.abs().max(), "g[{i}]");
        for j in 0..7 {
            let got = printed[7 + 7 * i + j];
            assert!((got - d[(i, j)]).abs() <= 1e-12 * scale, "D[{i}][{j}]");
        }
    }
    let limits = &printed[56..63];
    assert_eq!(limits, [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    let u = &printed[63..];
    assert!(
        u.iter()
            .zip(limits)
            .all(|(u, l)| u.is_finite() && u.abs() <= *l),
        "{u:?}"
    );
}

/// Copies every `.rs` file under `from` to the same place under `to`,
/// folders (a module's submodules) included.
fn copy_sources(from: &std::path::Path, to: &std::path::Path) {
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let dest = to.join(path.file_name().unwrap());
        if path.is_dir() {
            std::fs::create_dir_all(&dest).unwrap();
            copy_sources(&path, &dest);
        } else if path.extension().is_some_and(|e| e == "rs") {
            std::fs::copy(&path, dest).unwrap();
        }
    }
}

/// Builds `fjctrl`'s sources with `code` as `models::arm` in a scratch crate
/// and runs a `main` that prints g(q), D(q) row by row, the torque limits
/// and the first torque of the scenario, one number a line.
fn compile_and_run(code: &str, q: &[f64; 7]) -> Vec<f64> {
    let dir = scratch("compile");
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    let fjctrl = workspace().join("fjctrl/src");
    copy_sources(&fjctrl, &src);
    let lib = std::fs::read_to_string(fjctrl.join("lib.rs")).unwrap();
    let models = "include!(concat!(env!(\"OUT_DIR\"), \"/models.rs\"));";
    assert!(
        lib.contains(models),
        "fjctrl/src/lib.rs includes its models"
    );
    // The index fjgen writes beside the modules (`models.rs`), for this one
    // module: its name and `for_each_model!`, which `fjctrl::dynamic` uses.
    let lib = lib.replace(
        models,
        "#[allow(clippy::approx_constant)]\n    pub mod arm { include!(\"arm.rs\"); }\n    \
         pub const MODEL_NAMES: &[&str] = &[\"arm\"];\n    \
         macro_rules! for_each_model { ($mac:ident) => { $mac!(arm); }; }",
    );
    std::fs::write(src.join("lib.rs"), lib).unwrap();
    std::fs::write(src.join("arm.rs"), code).unwrap();
    std::fs::write(
        src.join("main.rs"),
        format!(
            "use scaffold_check::Controller;
use scaffold_check::models::arm::{{self as m, Model}};

fn main() {{
    let q: [f64; m::N] = {q:?};
    for v in m::gravity(&q) {{ println!(\"{{v:?}}\"); }}
    for row in m::inertia(&q) {{ for v in row {{ println!(\"{{v:?}}\"); }} }}
    for v in m::TORQUE_LIMITS.expect(\"torque limits\") {{ println!(\"{{v:?}}\"); }}
    let s = m::SCENARIO;
    let mut c = Controller::<Model, {{ m::N }}>::new(m::DEFAULT_GAINS);
    c.reset(&s.q1, &s.x1, &s.reference.sample(0.0)).expect(\"reset\");
    let u = c.step(1e-3, &s.q1, &s.x1, &s.reference.sample(1e-3)).expect(\"step\");
    for v in u {{ println!(\"{{v:?}}\"); }}
}}
"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("Cargo.toml"),
        format!(
            "[package]\nname = \"scaffold-check\"\nversion = \"0.0.0\"\nedition = \"2024\"\n\n\
         [features]\ndefault = [\"std\"]\nstd = []\ndual = []\n\n\
         [dependencies]\nlibm = \"0.2\"\nfjcore = {{ path = {:?} }}\n\n[workspace]\n",
            workspace().join("fjcore").display().to_string()
        ),
    )
    .unwrap();
    std::fs::copy(workspace().join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap_or(Path::new(env!("CARGO_TARGET_TMPDIR")))
        .join("scaffold-target");
    let out = Command::new(env!("CARGO"))
        .args(["run", "--offline", "--quiet", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", target)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "the generated module does not build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.parse().unwrap_or_else(|_| panic!("not a number: {l}")))
        .collect()
}

#[test]
fn dh_scaffold_fails_until_filled_then_loads() {
    let dir = scratch("dh");
    let (ok, _, stderr) = fj(&[
        "new",
        "three_dh",
        "--dh",
        "standard",
        "--joints",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let file = dir.join("three_dh.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let errs = match Pipeline::from_file(&file) {
        Err(fjgen::generate::Error::Model(e)) => e,
        _ => panic!("the untouched DH scaffold loaded"),
    };
    let messages: Vec<&str> = errs.iter().map(|e| e.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "K (`stiffness`, the joint springs) is not given yet",
            "J (`actuator_inertia`, the motors' inertia) is not given yet",
            "B (`actuator_damping`, the motors' viscous friction) is not given yet",
            "link 1 of the DH table is not given yet",
            "link 2 of the DH table is not given yet",
            "link 3 of the DH table is not given yet",
        ]
    );
    assert_eq!(
        errs.0[3].label,
        "still \"TODO\": a, alpha, d, mass, com, xx, yy, zz"
    );
    // A planar arm of three 0.4 m, 2 kg rods fills the table.
    let filled = fill_kjb(&text)
        .replace("stiffness = [1.0e4, 1.0e4, 1.0e4, 1.0e4, 5.0e3, 5.0e3, 5.0e3]", "stiffness = [1.0e3, 1.0e3, 1.0e3]")
        .replace("actuator_inertia = [0.605721456, 0.605721456, 0.462474144, 0.462474144, 0.205544064, 0.205544064, 0.205544064]", "actuator_inertia = [0.5, 0.5, 0.5]")
        .replace("actuator_damping = [5.0, 5.0, 5.0, 5.0, 2.0, 2.0, 2.0]", "actuator_damping = [2.0, 2.0, 2.0]")
        .replace("a = \"TODO\"", "a = 0.4")
        .replace("alpha = \"TODO\"", "alpha = 0.0")
        .replace("d = \"TODO\"", "d = 0.0")
        .replace("mass = \"TODO\"", "mass = 2.0")
        .replace("com = [\"TODO\", \"TODO\", \"TODO\"]", "com = [-0.2, 0.0, 0.0]")
        .replace(
            "xx = \"TODO\", yy = \"TODO\", zz = \"TODO\"",
            "xx = 0.001, yy = 0.027, zz = 0.027",
        );
    std::fs::write(&file, filled).unwrap();
    let p = Pipeline::from_file(&file).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(p.model.n, 3);
    // Stretched out along x: D11 = Σ (I_zz + m r²) about joint 1, r = 0.2, 0.6, 1.0.
    let chain = p.model.chain.as_ref().unwrap();
    let d = numeric::crba(chain, &[0.0; 3]);
    let want = 3.0 * 0.027 + 2.0 * (0.04 + 0.36 + 1.0);
    assert!((d[(0, 0)] - want).abs() < 1e-12, "{} vs {want}", d[(0, 0)]);
}

#[test]
fn bad_new_arguments_fail_clearly() {
    let dir = scratch("bad_args");
    let urdf = hand_urdf();
    let out = dir.to_str().unwrap();
    let (ok, _, stderr) = fj(&[
        "new",
        "Hand-Arm",
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        out,
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("`Hand-Arm` is not an identifier"),
        "{stderr}"
    );
    assert!(stderr.contains("try `hand_arm`"), "{stderr}");

    let (ok, _, stderr) = fj(&[
        "new",
        "arm",
        "--urdf",
        urdf.to_str().unwrap(),
        "--tip",
        "panda_fist",
        "--out",
        out,
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("error: the URDF has no link `panda_fist`"),
        "{stderr}"
    );
    assert!(stderr.contains("command line:1:"), "{stderr}");

    let (ok, _, stderr) = fj(&["new", "arm", "--out", out]);
    assert!(!ok);
    assert!(
        stderr.contains("--urdf") && stderr.contains("--dh"),
        "{stderr}"
    );
    // An unknown DH convention is refused, naming the option.
    let (ok, _, stderr) = fj(&[
        "new", "arm", "--dh", "craig2", "--joints", "3", "--out", out,
    ]);
    assert!(!ok);
    assert!(stderr.contains("--dh"), "{stderr}");
    assert!(!dir.join("arm.toml").exists());
}
