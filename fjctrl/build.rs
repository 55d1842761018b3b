//! Generates one controller module per model file in `../models` (or in
//! the folder named by the `FJ_MODELS_DIR` environment variable).

use std::path::PathBuf;

use fjgen::build::{Location, Problem};

fn main() {
    println!("cargo:rerun-if-env-changed=FJ_MODELS_DIR");
    let dir = match std::env::var_os("FJ_MODELS_DIR") {
        Some(d) => PathBuf::from(d),
        None => {
            let manifest = std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| ".".into());
            PathBuf::from(manifest).join("..").join("models")
        }
    };
    // Not canonicalised: cargo keeps a rerun-if-changed path under the
    // package folder (`…/fjctrl/../models`) relative to the package, which
    // copies of the workspace sharing one target folder rely on
    // (tests/add_model.rs); a canonical `…/models` would be stored absolute.
    if let Err(e) = fjgen::build::compile_models(&dir) {
        report(&dir.display().to_string(), &e.problems(), &e.to_string());
        std::process::exit(1);
    }
}

/// Most problems listed per file in the `cargo::error` summary (the full
/// report below has all of them).
const SUMMARY_PER_FILE: usize = 5;

/// Reports a failed generation so that it is easy to find in cargo's
/// output. Cargo prints `cargo::error=` lines first and prominently (as
/// `error: fjctrl@…: …`, before "failed to run custom build command"):
/// one line naming each bad file, then one `file:line:col: message` line
/// per problem (`problems`, in report order). The full `rendered` report
/// (source lines, carets, help) goes to stderr, which cargo shows under
/// `--- stderr`, headed by the same plain line. The exit status 1 makes
/// cargo show that stderr (with `cargo::error` lines alone it would not).
fn report(dir: &str, problems: &[Problem], rendered: &str) {
    let mut files: Vec<&str> = Vec::new();
    for problem in problems {
        if let Some(at) = &problem.at
            && !files.contains(&at.file.as_str())
        {
            files.push(&at.file);
        }
    }
    let headline = |file: &str, count: usize| {
        format!(
            "model file `{file}` is invalid: fj could not generate its controller ({count} problem{})",
            if count == 1 { "" } else { "s" }
        )
    };
    let mut first_lines = Vec::new();
    for file in &files {
        let mine: Vec<(&str, &Location)> = problems
            .iter()
            .filter_map(|p| Some((p.message.as_str(), p.at.as_ref()?)))
            .filter(|(_, at)| at.file == *file)
            .collect();
        first_lines.push(headline(file, mine.len()));
        println!("cargo::error={}", headline(file, mine.len()));
        for (message, at) in mine.iter().take(SUMMARY_PER_FILE) {
            println!("cargo::error={at}: {message}");
        }
        if mine.len() > SUMMARY_PER_FILE {
            println!(
                "cargo::error=… and {} more in `{file}`",
                mine.len() - SUMMARY_PER_FILE
            );
        }
    }
    if files.is_empty() {
        first_lines.push(format!(
            "fj could not generate the controllers of the models in `{dir}`"
        ));
        println!("cargo::error={}", first_lines[0]);
    }
    // Problems that point at no file (two files with one name, an
    // unreadable folder).
    for problem in problems.iter().filter(|p| p.at.is_none()) {
        println!("cargo::error={}", problem.message);
    }
    println!(
        "cargo::error=the full report (source lines, carets, help) is under `--- stderr` below"
    );
    for l in &first_lines {
        eprintln!("error: {l}");
    }
    eprintln!("\n{rendered}");
}
