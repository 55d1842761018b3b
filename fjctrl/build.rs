//! Generates one controller module per model file in `../models` (or in
//! the folder named by the `FJ_MODELS_DIR` environment variable).

use std::path::PathBuf;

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
        report(&dir.display().to_string(), &e.to_string());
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
/// per problem. The full rendered report (source lines, carets, help)
/// goes to stderr, which cargo shows under `--- stderr`, headed by the
/// same plain line. The exit status 1 makes cargo show that stderr (with
/// `cargo::error` lines alone it would not).
fn report(dir: &str, rendered: &str) {
    let problems = problems(rendered);
    let mut files: Vec<&str> = Vec::new();
    for (_, at) in &problems {
        if let Some(file) = at.as_deref().map(file_of)
            && !files.contains(&file)
        {
            files.push(file);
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
        let mine: Vec<&(String, Option<String>)> = problems
            .iter()
            .filter(|(_, at)| at.as_deref().map(file_of) == Some(*file))
            .collect();
        first_lines.push(headline(file, mine.len()));
        println!("cargo::error={}", headline(file, mine.len()));
        for (message, at) in mine.iter().take(SUMMARY_PER_FILE) {
            println!("cargo::error={}: {message}", at.as_deref().unwrap_or(file));
        }
        if mine.len() > SUMMARY_PER_FILE {
            println!(
                "cargo::error=… and {} more in `{file}`",
                mine.len() - SUMMARY_PER_FILE
            );
        }
    }
    // Problems that point at no file (two files with one name, an
    // unreadable folder).
    let unplaced: Vec<&String> = problems
        .iter()
        .filter(|(_, at)| at.is_none())
        .map(|(m, _)| m)
        .collect();
    if files.is_empty() {
        first_lines.push(format!(
            "fj could not generate the controllers of the models in `{dir}`"
        ));
        println!("cargo::error={}", first_lines[0]);
    }
    for m in unplaced {
        println!("cargo::error={m}");
    }
    println!(
        "cargo::error=the full report (source lines, carets, help) is under `--- stderr` below"
    );
    for l in &first_lines {
        eprintln!("error: {l}");
    }
    eprintln!("\n{rendered}");
}

/// The problems of a rendered report: each `error: ` headline with the
/// `file:line:col` of the `┌─` line that follows it, if any (the summary
/// line `error: N errors in model file` is not a problem of its own).
fn problems(rendered: &str) -> Vec<(String, Option<String>)> {
    let mut out: Vec<(String, Option<String>)> = Vec::new();
    for line in rendered.lines() {
        if let Some(message) = line.strip_prefix("error: ") {
            if !message.ends_with("errors in model file") {
                out.push((message.trim().to_owned(), None));
            }
        } else if let Some((_, at)) = line.split_once("┌─ ")
            && let Some(last) = out.last_mut()
            && last.1.is_none()
        {
            last.1 = Some(at.trim().to_owned());
        }
    }
    if out.is_empty() {
        let first = rendered.lines().next().unwrap_or("unknown error").trim();
        out.push((first.to_owned(), None));
    }
    out
}

/// `path/to/file.toml` of `path/to/file.toml:12:3`.
fn file_of(at: &str) -> &str {
    let mut s = at;
    for _ in 0..2 {
        match s.rsplit_once(':') {
            Some((head, tail)) if !tail.is_empty() && tail.bytes().all(|b| b.is_ascii_digit()) => {
                s = head;
            }
            _ => break,
        }
    }
    s
}
