//! Pins the size of the generated code, so that a change in the symbolic
//! engine or the law that makes it bigger — or smaller — is seen:
//!
//! - the operation count of each model's fast control path (u, ṗ1, ṗ2)
//!   must equal its pins exactly, both as the law builds it
//!   (`graph.op_counts(&control_outputs()).total()`) and as it is emitted,
//!   after partial sums and products are shared
//!   (`emitted_control_outputs()`): a regression and an unnoticed
//!   improvement both fail, with a message saying to update the pin;
//! - the operation count of every function emitted for `two_link` is an
//!   insta snapshot (a small table), so changes show in review.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use fjgen::generate::{FormulationChoice, Options, Pipeline};
use fjgen::model::Formulation;

/// (model, operations of the control path as the law builds it, as
/// emitted), measured when pinned.
const CONTROL_PATH_OPS: &[(&str, usize, usize)] = &[
    ("one_link", 87, 62),
    ("panda", 7541, 4593),
    ("planar3", 808, 504),
    ("two_link", 386, 263),
    ("two_link_waypoints", 386, 263),
];

/// The same for test models that are not shipped (path under `fjgen/`):
/// `six_r` is a six-joint standard-DH arm with twist angles of ±π/2,
/// `four_r` its first four joints.
const TEST_MODEL_OPS: &[(&str, usize, usize)] = &[
    ("tests/models/four_r.toml", 3241, 1864),
    ("tests/models/six_r.toml", 5276, 3149),
];

fn pipeline(model: &str) -> Pipeline {
    pipeline_at(&format!("../models/{model}.toml"))
}

/// The pipeline of the model file at `path`, relative to `fjgen/`.
fn pipeline_at(path: &str) -> Pipeline {
    let full = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path);
    Pipeline::from_file(&full).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The folder of models that `fjctrl`'s build script compiles in:
/// `FJ_MODELS_DIR` when set (at build time, as for that script), else the
/// workspace's `models/`.
fn compiled_models_dir() -> PathBuf {
    match option_env!("FJ_MODELS_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models"),
    }
}

/// The names of the models compiled into `fjctrl` (its `MODEL_NAMES`):
/// the `name` of every `*.toml` in [`compiled_models_dir`], sorted.
fn compiled_model_names() -> Vec<String> {
    let dir = compiled_models_dir();
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read the models folder {}: {e}", dir.display()));
    let mut names: Vec<String> = entries
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| match fjgen::model::load(&p) {
            Ok(m) => m.name,
            Err(e) => panic!("{e}"),
        })
        .collect();
    names.sort();
    names
}

/// (law, emitted) operation counts of the control path.
fn control_path_ops(p: &Pipeline) -> (usize, usize) {
    let law = p.graph.op_counts(&p.control_outputs()).total();
    let (dag, emitted) = p.emitted_control_path();
    (law, dag.op_counts(&emitted).total())
}

#[test]
fn control_path_op_counts_are_pinned() {
    let mut wrong = Vec::new();
    let shipped = CONTROL_PATH_OPS
        .iter()
        .map(|&(model, law, emitted)| (model, pipeline(model), law, emitted, "CONTROL_PATH_OPS"));
    let test_models = TEST_MODEL_OPS
        .iter()
        .map(|&(path, law, emitted)| (path, pipeline_at(path), law, emitted, "TEST_MODEL_OPS"));
    for (model, p, pinned_law, pinned_emitted, table) in shipped.chain(test_models) {
        let (law, emitted) = control_path_ops(&p);
        eprintln!(
            "{model}: control path {law} ops as built (pinned {pinned_law}), \
             {emitted} as emitted (pinned {pinned_emitted})"
        );
        for (what, now, pinned, column) in [
            ("as the law builds it", law, pinned_law, "second"),
            ("as emitted", emitted, pinned_emitted, "third"),
        ] {
            if now != pinned {
                let change = if now > pinned {
                    "REGRESSION: more"
                } else {
                    "improvement: fewer"
                };
                wrong.push(format!(
                    "{model}: the control path {what} now takes {now} ops, pinned {pinned} \
                     ({change} ops by {}). If this is intended, update the pin in \
                     fjgen/tests/op_counts.rs ({table}, {column} column) to {now}",
                    now.abs_diff(pinned)
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The pins are of the shipped models: a model a user adds has none, and
/// that is reported, not failed, so adding a model never
/// breaks the suite. Every shipped model is compiled in (a pin without its
/// model means the table is stale, or the models folder is not this
/// repository's).
#[test]
fn unpinned_models_are_reported() {
    let pinned: Vec<&str> = CONTROL_PATH_OPS.iter().map(|(m, _, _)| *m).collect();
    let compiled = compiled_model_names();
    for m in &compiled {
        if !pinned.contains(&m.as_str()) {
            // Straight to stderr, past the test harness's capture of
            // `eprintln!`, so the note shows in a passing run.
            let _ = writeln!(
                std::io::stderr(),
                "note: {m}: not a shipped model, so no op-count pin \
                 (`cargo run --release -- stats {m}` prints its counts)"
            );
        }
    }
    for m in &pinned {
        assert!(
            compiled.iter().any(|c| c == m),
            "the shipped model `{m}` is pinned in fjgen/tests/op_counts.rs but not compiled in \
             (no model of that name in {})",
            compiled_models_dir().display()
        );
    }
}

#[test]
fn two_link_emitted_function_op_counts() {
    let mut p = pipeline("two_link");
    let generated = p.emit(&Options::default()).expect("two_link emits");
    let width = generated
        .functions
        .iter()
        .map(|(name, _, _)| name.len())
        .max()
        .unwrap_or(0);
    let mut table = format!("{:<width$}  {:>5}\n", "function", "ops");
    for (name, _lets, ops) in &generated.functions {
        writeln!(table, "{name:<width$}  {:>5}", ops.total()).unwrap();
    }
    insta::assert_snapshot!("two_link_function_ops", table);
}

/// Rotation entries that are mathematically 0 stay exactly 0 in the
/// generated code: no literal of the order of cos(π/2) in f64 (6.1e-17)
/// or its products with the model's lengths and inertias, for a modified
/// DH table (the Panda) and a standard one (six_r). The same arm as URDF
/// has exact rotations too (its file's translations carry values of
/// 1.9e-17 m, written from `d·cos α` in f64: data of the file, kept).
#[test]
fn right_angles_leave_no_rounding_residue_in_the_module() {
    for path in [
        "../models/planar3.toml",
        "../models/panda.toml",
        "tests/models/six_r.toml",
    ] {
        let code = pipeline_at(path)
            .emit(&Options::default())
            .expect("emits")
            .code;
        let tiny: Vec<&str> = code
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '_'))
            .filter(|w| w.starts_with(|c: char| c.is_ascii_digit() || c == '-'))
            .filter(|w| {
                w.trim_end_matches("_f64")
                    .parse::<f64>()
                    .is_ok_and(|x| x != 0.0 && x.abs() < 1e-12)
            })
            .collect();
        assert!(
            tiny.is_empty(),
            "{path}: {} literals below 1e-12, e.g. {:?}",
            tiny.len(),
            &tiny[..tiny.len().min(5)]
        );
    }
    let urdf = pipeline_at("../tests/urdf/panda_urdf.toml");
    let chain = urdf.model.chain.as_ref().expect("a chain");
    for j in &chain.joints {
        for m in [&j.pre.rotation, &j.post.rotation] {
            assert!(
                m.iter().all(|x| [0.0, 1.0, -1.0].contains(x)),
                "{}: {m}",
                j.name
            );
        }
    }
}

/// A chain model whose file does not name a formulation gets the one with
/// the smaller control path, and the counts it compared are those of the
/// two formulations forced: skew2 (two joints, a twist of 0.7 rad) is
/// smaller Lagrangian, four_r recursive, by the emitted counts; planar3,
/// the Panda and six_r recursive, by counts as built over 2× apart. A file
/// that names one gets it.
#[test]
fn the_formulation_is_the_smaller_control_path() {
    use Formulation::{Lagrangian, Recursive};
    let forced = |path: &str, f: Formulation| -> usize {
        let full = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path);
        let text = std::fs::read_to_string(&full).expect("model file");
        assert!(!text.contains("[options]"), "{path}");
        let text = format!("{text}\n[options]\nformulation = \"{}\"\n", f.as_str());
        let p = Pipeline::from_str(path, &text).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(
            (p.arm.formulation, p.formulation),
            (f, FormulationChoice::Given)
        );
        control_path_ops(&p).1
    };
    for (path, chosen) in [
        ("tests/models/four_r.toml", Recursive),
        ("tests/models/skew2.toml", Lagrangian),
    ] {
        let p = pipeline_at(path);
        let emitted = control_path_ops(&p).1;
        let (lagrangian, recursive) = (forced(path, Lagrangian), forced(path, Recursive));
        eprintln!(
            "{path}: control path as emitted, lagrangian {lagrangian}, recursive {recursive}"
        );
        assert_eq!(
            p.formulation,
            FormulationChoice::ByEmittedOps {
                lagrangian,
                recursive
            },
            "{path}"
        );
        assert_eq!(p.arm.formulation, chosen, "{path}");
        assert_eq!(emitted, lagrangian.min(recursive), "{path}");
    }
    for path in [
        "../models/planar3.toml",
        "../models/panda.toml",
        "tests/models/six_r.toml",
    ] {
        let p = pipeline_at(path);
        assert_eq!(p.arm.formulation, Recursive, "{path}");
        let FormulationChoice::ByBuiltOps {
            lagrangian,
            recursive,
        } = p.formulation
        else {
            panic!("{path}: {:?}", p.formulation);
        };
        assert_eq!(recursive, control_path_ops(&p).0, "{path}");
        assert!(
            lagrangian > 2 * recursive,
            "{path}: {lagrangian} vs {recursive}"
        );
    }
    let p = pipeline("two_link");
    assert_eq!(
        (p.arm.formulation, p.formulation),
        (Lagrangian, FormulationChoice::Expressions)
    );
}
