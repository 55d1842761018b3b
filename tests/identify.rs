//! `fj excite` → `fj simulate --log measured` → `fj identify` end to end:
//! the Panda excited for 20 s, simulated at 1 kHz with 2^17-count
//! encoders, 1e-5 rad noise, a one-period delay and 0.5 N·m of motor
//! Coulomb friction, identified from a model file with K, J and B 30 %
//! off and written back into it; and the errors bad data gets.

use std::path::{Path, PathBuf};

mod support;
use support::fj;

fn out_dir(name: &str) -> PathBuf {
    support::scratch("identify", name)
}

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// The Panda's true K, J, B (models/panda.toml).
const K: [f64; 7] = [1.0e4, 1.0e4, 1.0e4, 1.0e4, 5.0e3, 5.0e3, 5.0e3];
const J: [f64; 7] = [
    0.605721456,
    0.605721456,
    0.462474144,
    0.462474144,
    0.205544064,
    0.205544064,
    0.205544064,
];
const B: [f64; 7] = [5.0, 5.0, 5.0, 5.0, 2.0, 2.0, 2.0];

/// `models/panda.toml` with K × 1.3, J × 0.7 and B × 1.3.
fn panda_off(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(models().join("panda.toml")).unwrap();
    let list = |v: &[f64], f: f64| {
        v.iter()
            .map(|x| format!("{:?}", x * f))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = String::new();
    for line in text.lines() {
        let line = if line.starts_with("stiffness = ") {
            format!("stiffness = [{}]   # a guess, 30 % high", list(&K, 1.3))
        } else if line.starts_with("actuator_inertia = ") {
            format!("actuator_inertia = [{}]", list(&J, 0.7))
        } else if line.starts_with("actuator_damping = ") {
            format!("actuator_damping = [{}]", list(&B, 1.3))
        } else {
            line.to_owned()
        };
        out.push_str(&line);
        out.push('\n');
    }
    let path = dir.join("panda_off.toml");
    std::fs::write(&path, out).unwrap();
    path
}

fn array(v: &serde_json::Value, path: &[&str]) -> Vec<f64> {
    let mut v = v;
    for p in path {
        v = &v[*p];
    }
    v.as_array()
        .unwrap_or_else(|| panic!("{path:?} is not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn panda_drive_is_identified_from_an_excited_run_and_written_into_a_model_30_percent_off() {
    let dir = out_dir("panda");
    let d = dir.to_str().unwrap();
    let excite = dir.join("excite.csv");
    let (ok, stdout, stderr) = fj(&[
        "excite",
        "panda",
        "--duration",
        "20",
        "--out",
        excite.to_str().unwrap(),
        "--encoder-counts",
        "2^17",
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("Fourier series"), "{stdout}");
    // Before the run, `fj excite` warns of the one joint whose K the
    // identification below leaves unresolved, and of no other.
    let warned: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("note: joint") && l.contains("will likely not resolve its K"))
        .collect();
    assert_eq!(warned.len(), 1, "{stdout}");
    assert!(warned[0].contains("note: joint 7:"), "{stdout}");
    // What `fj excite` wrote is within the limits for `fj check` too.
    let (ok, stdout, stderr) = fj(&[
        "check",
        "panda",
        "--trajectory",
        excite.to_str().unwrap(),
        "--no-delay-margin",
        "--times",
        "2",
        "--samples",
        "50",
    ]);
    assert!(ok, "{stdout}\n{stderr}");

    let mut args = vec!["simulate", "panda", "--integrator", "rk4", "--dt", "2.5e-4"];
    args.extend_from_slice(support::MEASURED_RUN);
    args.extend(["--trajectory", excite.to_str().unwrap(), "--out", d]);
    let (ok, stdout, stderr) = fj(&args);
    assert!(ok, "{stdout}\n{stderr}");
    let run = dir.join("panda.csv");

    let model = panda_off(&dir);
    let (ok, stdout, stderr) = fj(&[
        "identify",
        model.to_str().unwrap(),
        "--data",
        run.to_str().unwrap(),
        "--json",
        "--write",
    ]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let k = array(&v, &["stiffness", "value"]);
    let k_link = array(&v, &["stiffness", "link_equation", "value"]);
    let j = array(&v, &["actuator_inertia", "value"]);
    let b = array(&v, &["actuator_damping", "value"]);
    let fc = array(&v, &["friction", "coulomb", "value"]);
    let se = array(&v, &["stiffness", "std_error"]);
    let delay = v["delay"]["common"].as_f64().unwrap();
    eprintln!(
        "K {k:?}\nK link {k_link:?}\nJ {j:?}\nB {b:?}\nFc {fc:?}\nK se {se:?}\ndelay {delay}"
    );
    let rel = |a: f64, t: f64| (a - t).abs() / t;
    let k_written = array(&v, &["stiffness", "written", "value"]);
    for i in 0..7 {
        // Joint 7's spring deflects by 0.15 of an encoder count: its motor
        // equation's K is not resolved, and the link equation's (with the
        // model's D, g, and the deflection as its target) is written.
        if i < 6 {
            assert!(rel(k[i], K[i]) < 0.03, "K{i} = {} (true {})", k[i], K[i]);
            assert_eq!(k_written[i], k[i]);
            assert_eq!(v["stiffness"]["written"]["from"][i], "motor_equation");
        } else {
            assert_eq!(k_written[i], k_link[i]);
            assert_eq!(v["stiffness"]["written"]["from"][i], "link_equation");
        }
        assert!(
            rel(k_written[i], K[i]) < 0.03,
            "written K{i} = {} (true {})",
            k_written[i],
            K[i]
        );
        assert!(rel(j[i], J[i]) < 0.03, "J{i} = {} (true {})", j[i], J[i]);
        assert!(rel(b[i], B[i]) < 0.03, "B{i} = {} (true {})", b[i], B[i]);
        assert!(rel(fc[i], 0.5) < 0.1, "Fc{i} = {}", fc[i]);
        assert!(se[i] > 0.0 && se[i].is_finite());
    }
    assert_eq!(delay, 1.0);
    let notes = v["notes"][6].to_string();
    assert!(notes.contains("K: the spring's deflection"), "{notes}");
    assert!(notes.contains("is written instead"), "{notes}");

    // Written into the file, every comment kept; the file loads.
    let written = std::fs::read_to_string(&model).unwrap();
    assert!(
        written.starts_with("# Franka Emika Panda, seven joints"),
        "{written}"
    );
    assert!(written.contains("# a guess, 30 % high"), "{written}");
    assert!(written.contains("# fj identify:"), "{written}");
    assert!(written.contains("delay = 1.0"), "{written}");
    // The identified K, J, B (rounded to 6 digits).
    let line = |key: &str| -> Vec<f64> {
        let l = written
            .lines()
            .find(|l| l.starts_with(&format!("{key} = [")))
            .unwrap_or_else(|| panic!("{key} in {written}"));
        l[l.find('[').unwrap() + 1..l.find(']').unwrap()]
            .split(',')
            .map(|x| x.trim().parse().unwrap())
            .collect()
    };
    let (kw, jw) = (line("stiffness"), line("actuator_inertia"));
    for i in 0..7 {
        assert!(rel(kw[i], k_written[i]) < 1e-5, "{kw:?}");
        assert!(rel(jw[i], j[i]) < 1e-5, "{jw:?}");
    }
    let (ok, stdout, stderr) = fj(&[
        "check",
        model.to_str().unwrap(),
        "--rate",
        "none",
        "--no-delay-margin",
        "--times",
        "1",
        "--samples",
        "20",
    ]);
    assert!(ok, "{stdout}\n{stderr}");
}

#[test]
fn bad_data_is_refused_naming_the_column_and_line() {
    let dir = out_dir("bad");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let rows = |f: &dyn Fn(usize) -> String| {
        let mut s = String::from("t,q1_0,x1_0,u_0\n");
        for k in 0..400 {
            s.push_str(&f(k));
            s.push('\n');
        }
        s
    };
    let one_link = "one_link";
    let moving = |k: usize| (k as f64 * 0.01).sin();
    let cases: [(&str, String, &str); 4] = [
        (
            "nan.csv",
            rows(&|k| {
                let u = if k == 41 {
                    "nan".to_string()
                } else {
                    "1".to_string()
                };
                format!("{},{},{},{u}", k as f64 * 1e-3, moving(k), moving(k))
            }),
            "nan.csv:43: column u_0: NaN is not a finite number",
        ),
        (
            "back.csv",
            rows(&|k| {
                let t = if k == 99 { 0.05 } else { k as f64 * 1e-3 };
                format!("{t},{},{},1", moving(k), moving(k))
            }),
            "back.csv:101: column t: time 0.05 s is not after",
        ),
        (
            "missing.csv",
            "t,q1_0,u_0\n0,0,0\n".to_string(),
            "missing.csv:1: missing column x1_0",
        ),
        (
            "still.csv",
            rows(&|k| format!("{},0.1,0.1,1", k as f64 * 1e-3)),
            "column q1_0: no motion",
        ),
    ];
    for (name, text, expect) in cases {
        let p = write(name, &text);
        let (ok, _, stderr) = fj(&["identify", one_link, "--data", p.to_str().unwrap()]);
        assert!(!ok, "{name}");
        assert!(stderr.contains(expect), "{name}: {stderr}");
    }
}

/// The chain on the one-joint arm of the paper, whose soft spring
/// (K = 100) makes a dense excitation's snap matter: `fj excite` writes
/// its velocities and accelerations, so the torque the run takes stays
/// near the inverse dynamics' (from positions alone it reached 1.4·10⁴
/// N·m); and `--write` keeps `[dynamics]` arrays for one joint.
#[test]
fn one_link_is_identified_and_written_as_arrays() {
    let dir = out_dir("one_link");
    let d = dir.to_str().unwrap();
    let excite = dir.join("excite.csv");
    let (ok, stdout, stderr) = fj(&["excite", "one_link", "--out", excite.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("spring x1 − q1 varies by"), "{stdout}");
    let header = std::fs::read_to_string(&excite).unwrap();
    assert!(
        header.starts_with("t,q_0,dq_0,ddq_0\n"),
        "{}",
        &header[..40]
    );
    let mut args = vec!["simulate", "one_link", "--json"];
    args.extend_from_slice(support::MEASURED_RUN);
    args.extend(["--trajectory", excite.to_str().unwrap(), "--out", d]);
    let (ok, stdout, stderr) = fj(&args);
    assert!(ok, "{stdout}\n{stderr}");
    let run: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let max_u = run["summary"]["max_u"].as_f64().unwrap();
    assert!(max_u < 50.0, "max |u| {max_u} N·m");

    let text = std::fs::read_to_string(models().join("one_link.toml")).unwrap();
    let off = text
        .replace("stiffness = [100.0]", "stiffness = [130.0]")
        .replace("actuator_inertia = [1.0]", "actuator_inertia = [0.7]")
        .replace("actuator_damping = [1.0]", "actuator_damping = [1.3]");
    assert_ne!(off, text);
    let model = dir.join("one_link_off.toml");
    std::fs::write(&model, off).unwrap();
    let (ok, stdout, stderr) = fj(&[
        "identify",
        model.to_str().unwrap(),
        "--data",
        dir.join("one_link.csv").to_str().unwrap(),
        "--json",
        "--write",
    ]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rel = |path: &[&str], truth: f64| (array(&v, path)[0] - truth).abs() / truth;
    assert!(rel(&["stiffness", "value"], 100.0) < 0.03, "{v}");
    assert!(rel(&["actuator_inertia", "value"], 1.0) < 0.03, "{v}");
    assert!(rel(&["actuator_damping", "value"], 1.0) < 0.1, "{v}");
    assert!(rel(&["friction", "coulomb", "value"], 0.5) < 0.1, "{v}");
    assert_eq!(v["delay"]["common"].as_f64(), Some(1.0));
    let written = std::fs::read_to_string(&model).unwrap();
    for key in ["stiffness", "actuator_inertia", "actuator_damping"] {
        assert!(
            written.contains(&format!("{key} = [")),
            "{key} is not an array: {written}"
        );
    }
    let (ok, stdout, stderr) = fj(&[
        "check",
        model.to_str().unwrap(),
        "--rate",
        "none",
        "--no-delay-margin",
    ]);
    assert!(ok, "{stdout}\n{stderr}");
}
