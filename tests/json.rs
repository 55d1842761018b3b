//! `--json` of `fj check`, `fj tune`, `fj simulate` and `fj mismatch`: each
//! prints one JSON document and nothing else on standard output, whose key
//! paths are pinned (`tests/json_keys/*.txt`, documented in docs/json.md),
//! and whose figures are the text's; and `fj completions` and `fj man`.
//!
//! A key path is the keys from the top joined by `.`, with `[]` for the
//! elements of an array (`delay_margins[].scan[].radius`). A key whose
//! value is `null` in these runs has no deeper paths here, so the runs are
//! picked to fill most of them: an unstable sampled loop (the way forward),
//! a drive with friction and a loop delay (the friction cost, two delay
//! margins), a trajectory that fails a position limit.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde_json::Value;

mod support;
use support::fj;

fn out_dir(name: &str) -> PathBuf {
    support::scratch("json", name)
}

/// Standard output parsed as one JSON document (serde_json refuses
/// anything after it but whitespace).
fn document(args: &[&str], stdout: &str) -> Value {
    serde_json::from_str(stdout)
        .unwrap_or_else(|e| panic!("{args:?}: not one JSON document ({e}):\n{stdout}"))
}

fn paths(v: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.insert(p.clone());
                paths(x, &p, out);
            }
        }
        Value::Array(a) => {
            for x in a {
                paths(x, &format!("{prefix}[]"), out);
            }
        }
        _ => {}
    }
}

/// The key paths of `docs` together equal the pinned list `expected`
/// (one a line); on a difference, says which paths are new and which gone.
fn assert_keys(command: &str, docs: &[&Value], expected: &str) {
    let mut got = BTreeSet::new();
    for d in docs {
        paths(d, "", &mut got);
    }
    let want: BTreeSet<String> = expected
        .lines()
        .filter(|l| !l.is_empty())
        .map(str::to_owned)
        .collect();
    let new: Vec<&String> = got.difference(&want).collect();
    let gone: Vec<&String> = want.difference(&got).collect();
    assert!(
        new.is_empty() && gone.is_empty(),
        "fj {command} --json: keys not in tests/json_keys: {new:?}; keys missing: {gone:?} \
         (a schema change: update docs/json.md and tests/json_keys/{command}.txt)"
    );
}

fn f64_at(v: &Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{pointer} is not a number in {v}"))
}

#[test]
fn check_json_keys_verdicts_and_a_figure_of_the_text() {
    // Sampled at 100 Hz two_link is unstable: sensitivities and a way forward.
    let unstable = [
        "check",
        "two_link",
        "--samples",
        "10",
        "--times",
        "2",
        "--rate",
        "100",
        "--no-delay-margin",
    ];
    let (ok, text, err) = fj(&unstable);
    assert!(ok, "{err}");
    let mut args = unstable.to_vec();
    args.push("--json");
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let a = document(&args, &out);
    assert_eq!(a["sampled"]["verdict"], "unstable");
    assert_eq!(a["model_checks"]["passed"], true);
    // The text's worst spectral radius is the JSON's, to its 6 decimals.
    let radius = f64_at(&a, "/sampled/worst/radius");
    assert!(
        text.contains(&format!("(spectral radius {radius:.6} > 1 at t =")),
        "{radius}\n{text}"
    );
    let first = &a["way_forward"][0];
    let gain = first["gain"].as_str().expect("a gain name");
    assert!(
        text.contains(&format!(
            "e.g. --gain {gain}={}",
            first["suggested"].as_f64().expect("a number")
        )),
        "{first}\n{text}"
    );

    // one_link with a friction drive, a loop delay and a trajectory.
    let dir = out_dir("check");
    let model = dir.join("one_link_friction.toml");
    let file =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/one_link.toml"))
            .expect("one_link.toml");
    std::fs::write(&model, format!("{file}\n[drive]\nmotor_coulomb = 0.1\n")).expect("write");
    let csv = dir.join("one.csv");
    std::fs::write(&csv, "t,q_0\n0,0\n1,0.5\n2,0\n").expect("write");
    let args = [
        "check",
        model.to_str().expect("utf-8"),
        "--samples",
        "10",
        "--times",
        "1",
        "--delay",
        "1",
        "--trajectory",
        csv.to_str().expect("utf-8"),
        "--json",
    ];
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let b = document(&args, &out);
    assert_eq!(b["delay_margins"].as_array().map(Vec::len), Some(2), "{b}");
    assert_eq!(f64_at(&b, "/delay_margins/1/compensated_periods"), 1.0);
    assert!(f64_at(&b, "/friction_cost/with_max") > 0.0, "{b}");
    assert_eq!(b["trajectory"]["feasible"], true);
    assert_eq!(b["trajectory"]["verdict"]["kind"], "feasible");

    // An infeasible trajectory: exit code 1 as with the text, the document
    // still printed, with the verdict in it.
    let wide = dir.join("wide.csv");
    std::fs::write(&wide, "t,q_0,q_1\n0,0,0\n1,0.5,3.3\n2,0,0\n").expect("write");
    let args = [
        "check",
        "two_link",
        "--samples",
        "10",
        "--times",
        "1",
        "--no-delay-margin",
        "--trajectory",
        wide.to_str().expect("utf-8"),
        "--json",
    ];
    let (ok, out, err) = fj(&args);
    assert!(!ok, "{out}");
    assert!(err.contains("outside a position limit"), "{err}");
    let c = document(&args, &out);
    assert_eq!(c["trajectory"]["feasible"], false);
    assert_eq!(c["trajectory"]["verdict"]["kind"], "position_limit");
    assert_eq!(c["trajectory"]["verdict"]["joint"], 1);
    assert_eq!(f64_at(&c, "/trajectory/verdict/violation/value"), 3.3);

    assert_keys("check", &[&a, &b, &c], include_str!("json_keys/check.txt"));
}

#[test]
fn tune_json_keys_and_the_gains_of_the_text() {
    let base = [
        "tune",
        "one_link",
        "--evaluations",
        "12",
        "--mismatch",
        "0",
        "--no-fallback",
    ];
    let (ok, text, err) = fj(&base);
    assert!(ok, "{err}");
    let mut args = base.to_vec();
    args.push("--json");
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let d = document(&args, &out);
    assert_eq!(d["requested"]["works"], true, "{d}");
    assert_eq!(d["working_rate_hz"], 1000.0);
    // The [gains] block and σ are the text's (one seed, one result).
    let toml = d["gains_toml"].as_str().expect("gains_toml");
    assert!(text.contains(toml), "{toml}\n{text}");
    let sigma = f64_at(&d, "/requested/verification/sigma");
    assert!(
        text.contains(&format!("σ = {sigma:.3} 1/s")),
        "{sigma}\n{text}"
    );
    let rows = d["requested"]["verification"]["constraints"]
        .as_array()
        .expect("constraints");
    let keys: Vec<&str> = rows.iter().filter_map(|r| r["key"].as_str()).collect();
    assert_eq!(
        keys,
        [
            "euler_factor",
            "sampled_radius",
            "continuous_max_re",
            "clipped_fraction",
            "peak_torque_ratio",
            "late_e1"
        ]
    );
    assert!(rows.iter().all(|r| r["met"] == true), "{rows:?}");
    // The tracking stage's keys, under 2^17-count encoders.
    args.extend(["--track", "12", "--encoder-counts", "2^17"]);
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let t = document(&args, &out);
    assert_eq!(t["options"]["track_evaluations"], 12, "{t}");
    let stage = &t["requested"]["track"];
    assert!(stage["from_score"].as_f64().is_some(), "{stage}");
    assert_keys("tune", &[&d, &t], include_str!("json_keys/tune.txt"));
}

#[test]
fn simulate_json_keys_and_the_summary_of_the_text() {
    let dir = out_dir("simulate");
    let csv = dir.join("path.csv");
    std::fs::write(&csv, "t,q_0,q_1\n0,0,0\n1,0.2,0.1\n2,0.3,0.2\n").expect("write");
    let base = [
        "simulate",
        "two_link",
        "--trajectory",
        csv.to_str().expect("utf-8"),
        "--rate",
        "1000",
        "--noise",
        "1e-5",
        "--delay",
        "1",
        "--mismatch",
        "inertia=1.1",
        "--torque-limit",
        "50",
        "--duration",
        "1",
        "--out",
        dir.to_str().expect("utf-8"),
    ];
    let (ok, text, err) = fj(&base);
    assert!(ok, "{err}");
    let mut args = base.to_vec();
    args.push("--json");
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let d = document(&args, &out);
    assert_eq!(d["mode"]["kind"], "sampled");
    assert_eq!(d["reference"]["waypoints"], 3);
    assert_eq!(d["stopped"], false);
    assert_eq!(d["written"].as_array().map(Vec::len), Some(4), "{d}");
    // The text's max |e1| (4 significant digits) is the JSON's.
    let max_e1 = f64_at(&d, "/summary/max_e1");
    let row = text
        .lines()
        .find(|l| l.starts_with("max |e1| "))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(row.contains(&format!("{max_e1:.4e}")), "{max_e1}\n{row}");
    assert_keys("simulate", &[&d], include_str!("json_keys/simulate.txt"));

    // The comparisons have no document: refused by the grammar.
    let (ok, _, err) = fj(&["simulate", "two_link", "--compare-observers", "--json"]);
    assert!(!ok && err.contains("--json"), "{err}");
}

#[test]
fn mismatch_json_keys_and_the_table() {
    let base = [
        "mismatch",
        "one_link",
        "--runs",
        "2",
        "--spread",
        "0.1",
        "--duration",
        "2",
    ];
    let (ok, text, err) = fj(&base);
    assert!(ok, "{err}");
    let mut args = base.to_vec();
    args.push("--json");
    let (ok, out, err) = fj(&args);
    assert!(ok, "{err}");
    let d = document(&args, &out);
    assert_eq!(d["runs"].as_array().map(Vec::len), Some(34));
    assert_eq!(d["stats"]["runs"], 34);
    let tracking = d["stats"]["tracking"].as_u64().expect("tracking");
    assert!(
        text.contains(&format!("rad): {tracking} of 34; stopped with an error: 0")),
        "{tracking}\n{text}"
    );
    let p90 = f64_at(&d, "/stats/max_e1_second_half/p90");
    assert!(text.contains(&format!("{p90:.3e}")), "{p90}\n{text}");
    assert_keys("mismatch", &[&d], include_str!("json_keys/mismatch.txt"));
}

#[test]
fn completions_and_man_page_come_from_the_grammar() {
    let (ok, bash, err) = fj(&["completions", "bash"]);
    assert!(ok, "{err}");
    assert!(bash.contains("complete -F"), "{bash}");
    for word in ["simulate", "mismatch", "--json", "--trajectory"] {
        assert!(bash.contains(word), "{word} not in the bash completion");
    }
    let (ok, zsh, err) = fj(&["completions", "zsh"]);
    assert!(ok && zsh.contains("#compdef fj"), "{err}");
    let (ok, _, err) = fj(&["completions", "tcsh"]);
    assert!(!ok && err.contains("tcsh"), "{err}");

    let (ok, man, err) = fj(&["man"]);
    assert!(ok, "{err}");
    assert!(man.contains(".TH fj 1"), "{man}");
    assert!(man.contains("check"), "{man}");
    let dir = out_dir("man");
    let (ok, _, err) = fj(&["man", "--out", dir.to_str().expect("utf-8")]);
    assert!(ok, "{err}");
    let check = std::fs::read_to_string(dir.join("fj-check.1")).expect("fj-check.1");
    assert!(check.contains(".TH fj-check 1"), "{check}");
    assert!(check.contains("trajectory"), "{check}");
}
