//! Check 3 of the model-file issue: every file in `tests/bad_models/` has
//! exactly one mistake (described by its first comment line); running the
//! whole pipeline on it must fail with a rustc-style report pointing into
//! the file. The rendered reports are snapshotted in `tests/snapshots/`.
//!
//! Update the snapshots after an intended message change with
//! `INSTA_UPDATE=always cargo test -p fjgen --test bad_models` and review the diff.

use std::fs;
use std::path::Path;

use fjgen::generate::Pipeline;

/// The `.toml` files of `tests/bad_models/`, sorted by name.
fn bad_model_files() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_models");
    let mut out: Vec<(String, String)> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let stem = p
                .file_stem()
                .and_then(|s| s.to_str())
                .expect("UTF-8 file name")
                .to_owned();
            let text = fs::read_to_string(&p)
                .unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()));
            (stem, text)
        })
        .collect();
    out.sort();
    out
}

/// True if `s` starts with `<digits>:<digits>`.
fn starts_with_line_col(s: &str) -> bool {
    let digits = |s: &str| s.bytes().take_while(u8::is_ascii_digit).count();
    let line = digits(s);
    line > 0 && s[line..].starts_with(':') && digits(&s[line + 1..]) > 0
}

/// Every rendered error names `file:line:col`, shows a source line with a
/// caret under it, and the report starts with `error:`.
fn check_shape(file: &str, rendered: &str) {
    assert!(
        rendered.starts_with("error:"),
        "{file}: report does not start with `error:`:\n{rendered}"
    );
    // A URDF's errors point into the URDF (and name the model file's table).
    let urdf = file.replace(".toml", ".urdf");
    let located = [format!("{file}:"), format!("{urdf}:")]
        .iter()
        .any(|needle| {
            rendered
                .match_indices(needle.as_str())
                .any(|(at, _)| starts_with_line_col(&rendered[at + needle.len()..]))
        });
    assert!(
        located,
        "{file}: no `{file}:line:col` (or `{urdf}:line:col`) in:\n{rendered}"
    );
    let caret = rendered.lines().any(|l| l.contains('│') && l.contains('^'));
    assert!(caret, "{file}: no source line with a caret in:\n{rendered}");
}

#[test]
fn bad_models_are_rejected_with_located_errors() {
    let files = bad_model_files();
    assert!(files.len() >= 30, "only {} bad models", files.len());
    for (name, text) in &files {
        assert!(
            text.starts_with("# BAD: "),
            "{name}.toml must start with a `# BAD: ...` comment saying what is wrong"
        );
        let file = format!("tests/bad_models/{name}.toml");
        let rendered = match Pipeline::from_str(&file, text) {
            Ok(_) => panic!("{file} was accepted, but it has a mistake"),
            Err(e) => e.to_string(),
        };
        check_shape(&file, &rendered);
        insta::with_settings!({
            description => text.lines().next().unwrap_or_default(),
            omit_expression => true,
        }, {
            insta::assert_snapshot!(name.as_str(), rendered);
        });
    }
}

/// Each file has exactly one mistake: one error, except where a single
/// mistake is reported at several places (none at the moment).
#[test]
fn bad_models_have_one_error_each() {
    for (name, text) in bad_model_files() {
        let file = format!("tests/bad_models/{name}.toml");
        if let Err(e) = Pipeline::from_str(&file, &text) {
            let rendered = e.to_string();
            let count = rendered
                .lines()
                .filter(|l| l.starts_with("error:") && !l.ends_with("errors in model file"))
                .count();
            assert_eq!(count, 1, "{file} reports {count} errors:\n{rendered}");
        }
    }
}
