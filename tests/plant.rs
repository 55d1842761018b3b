//! `fj simulate MODEL --plant OTHER`: MODEL's controller on OTHER's arm.
//! The plant taken from another file must act exactly as the same plant
//! reached by `--mismatch` or `--delay`, and a plant of another joint
//! count is refused.

use std::path::{Path, PathBuf};

mod support;
use support::fj;

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// `models/two_link.toml` with its K scaled by `factor` and `extra`
/// appended, written as `dir/name`.
fn two_link_variant(dir: &Path, name: &str, factor: f64, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(models().join("two_link.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("stiffness = ") {
            out.push_str(&format!(
                "stiffness = [{:?}, {:?}]\n",
                10.0 * factor,
                5.0 * factor
            ));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(extra);
    let path = dir.join(name);
    std::fs::write(&path, out).unwrap();
    path
}

/// `fj simulate --json`'s document.
fn simulate(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["simulate", "--json"];
    all.extend_from_slice(args);
    let (_, stdout, stderr) = fj(&all);
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}\n{stderr}"))
}

fn f64_at(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("{pointer} in {v}"))
}

#[test]
fn a_plant_from_another_file_is_the_plant_mismatch_gives() {
    let dir = support::scratch("plant", "stiffness");
    let stiff = two_link_variant(&dir, "stiff.toml", 1.3, "");
    let stiff = stiff.to_str().unwrap();
    let run = ["two_link", "--rate", "1000", "--duration", "4"];
    let by_file = simulate(&[&run[..], &["--plant", stiff]].concat());
    let by_factor = simulate(&[&run[..], &["--mismatch", "stiffness=1.3"]].concat());
    assert_eq!(by_file["plant"], stiff, "{by_file}");
    assert_eq!(by_file["stopped"], false, "{by_file}");
    // The file's plant is interpreted and the factor's compiled: their D,
    // C, g agree to rounding, so the runs agree to far below the figure.
    for key in ["max_e1", "max_e1_second_half", "max_u"] {
        let (a, b) = (
            f64_at(&by_file, &format!("/summary/{key}")),
            f64_at(&by_factor, &format!("/summary/{key}")),
        );
        assert!((a - b).abs() <= 1e-6 * b.abs(), "{key}: {a} vs {b}");
    }
    // And the plant did change: the run on the nominal arm differs.
    let nominal = simulate(&run);
    let (a, b) = (
        f64_at(&by_file, "/summary/max_e1_second_half"),
        f64_at(&nominal, "/summary/max_e1_second_half"),
    );
    assert!((a - b).abs() > 1e-3 * b, "{a} vs nominal {b}");
}

#[test]
fn the_plants_drive_acts_and_the_controller_is_told_its_own_files() {
    let dir = support::scratch("plant", "drive");
    let delayed = two_link_variant(&dir, "delayed.toml", 1.0, "\n[drive]\ndelay = 1.0\n");
    let delayed = delayed.to_str().unwrap();
    let run = ["--rate", "1000", "--duration", "3"];
    // two_link's file has no [drive]: its controller assumes an ideal
    // drive, as `--compensation none` makes it; one period untold is past
    // two_link's delay margin (0.70 periods), so both runs diverge alike.
    let untold = simulate(&[&["two_link"][..], &run, &["--plant", delayed]].concat());
    let by_option = simulate(
        &[
            &["two_link"][..],
            &run,
            &["--delay", "1", "--compensation", "none"],
        ]
        .concat(),
    );
    assert_eq!(untold["drive"]["controller"], "ideal", "{untold}");
    assert_eq!(untold["stopped"], true, "{untold}");
    assert_eq!(by_option["stopped"], true, "{by_option}");
    let (a, b) = (f64_at(&untold, "/t_end"), f64_at(&by_option, "/t_end"));
    assert!((a - b).abs() < 0.02, "diverged at {a} s and {b} s");
    // The controller of the delayed file on the same arm is told its
    // delay and predicts over it: it tracks.
    let told = simulate(&[delayed, "--rate", "1000", "--plant", delayed]);
    assert_eq!(told["drive"]["controller"], "predicts", "{told}");
    assert_eq!(told["stopped"], false, "{told}");
    let e = f64_at(&told, "/summary/max_e1_second_half");
    assert!(e < 1e-5, "{e}");
}

#[test]
fn a_plant_of_another_joint_count_is_refused() {
    let (ok, _, stderr) = fj(&["simulate", "two_link", "--plant", "planar3"]);
    assert!(!ok);
    assert!(
        stderr.contains(
            "--plant planar3: its arm has 3 joints, the controller's model `two_link` has 2"
        ),
        "{stderr}"
    );
}
