//! The build-script entry point: generate a module for every model file of a
//! folder into `OUT_DIR` (the `prost-build` pattern).
//!
//! ```no_run
//! // build.rs
//! if let Err(e) = fjgen::build::compile_models("../models") {
//!     eprintln!("{e}");
//!     std::process::exit(1);
//! }
//! ```
//! and in the crate: `include!(concat!(env!("OUT_DIR"), "/models.rs"));`

use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};

use crate::generate::{self, Options, generate_file};

/// Why [`Config::compile_models`] failed. `Display` renders the report the
/// build script prints: every model error with file:line:col and the
/// source line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Neither [`Config::out_dir`] nor `OUT_DIR` says where to write.
    #[error("OUT_DIR is not set: call compile_models from a build script, or set Config::out_dir")]
    NoOutDir,
    /// The models folder could not be listed.
    #[error("cannot read the models folder `{}`: {source}", dir.display())]
    ReadModels {
        dir: PathBuf,
        source: std::io::Error,
    },
    /// A generated file could not be written.
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Some model files could not be generated: the others' modules are
    /// written, the index (`models.rs`) is not, so the build stops.
    #[error("{0}")]
    Models(ModelFailures),
}

/// The model files that could not be generated, in file order.
#[derive(Debug)]
pub struct ModelFailures(pub Vec<ModelFailure>);

/// One model file that could not be generated.
#[derive(Debug)]
pub enum ModelFailure {
    /// The file's own errors.
    Generate(generate::Error),
    /// Two files give the same model `name` (the second is not generated).
    DuplicateName {
        name: String,
        first: PathBuf,
        second: PathBuf,
    },
}

impl fmt::Display for ModelFailures {
    /// Each failure's report, a blank line after each model's; no trailing
    /// newline.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut text = String::new();
        for failure in &self.0 {
            let _ = match failure {
                ModelFailure::Generate(e) => writeln!(text, "{e}\n"),
                ModelFailure::DuplicateName {
                    name,
                    first,
                    second,
                } => writeln!(text, "error: {}", duplicate_name(name, first, second)),
            };
        }
        f.write_str(text.trim_end())
    }
}

/// One problem of a failed [`Config::compile_models`], as a build script
/// lists it: the headline of its report (the text after `error: `), and
/// where in which file it is, if it points into one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// The headline, on one line.
    pub message: String,
    /// The file, line and column of the report's `┌─ file:line:col`.
    pub at: Option<Location>,
}

/// A place in a file: 1-based line and column (in characters, as the
/// rendered report counts them). `Display` is `file:line:col`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file, as the report names it.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub col: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

/// The headline of two files giving the same model name.
fn duplicate_name(name: &str, first: &Path, second: &Path) -> String {
    format!(
        "two model files are named `{name}`: {} and {}",
        first.display(),
        second.display()
    )
}

/// A problem that points at no file, headed by the first line of `text`.
fn unplaced(text: &str) -> Problem {
    Problem {
        message: text
            .lines()
            .next()
            .unwrap_or("unknown error")
            .trim()
            .to_owned(),
        at: None,
    }
}

impl Error {
    /// Every problem, in the order of the rendered report (`Display`): one
    /// per model error, placed in its file; one for each other failure
    /// (two files with one model name, an unreadable folder, emitted code
    /// that does not parse), placed nowhere.
    pub fn problems(&self) -> Vec<Problem> {
        let problems = match self {
            Error::Models(failures) => failures.problems(),
            _ => Vec::new(),
        };
        if problems.is_empty() {
            return vec![unplaced(&self.to_string())];
        }
        problems
    }
}

impl ModelFailures {
    /// The problems of every failure, in file order ([`Error::problems`]).
    pub fn problems(&self) -> Vec<Problem> {
        let mut out = Vec::new();
        for failure in &self.0 {
            match failure {
                ModelFailure::Generate(generate::Error::Model(errors)) => {
                    out.extend(errors.iter().map(|e| {
                        let (line, col) = e.location();
                        Problem {
                            message: unplaced(&e.headline()).message,
                            at: Some(Location {
                                file: e.file.clone(),
                                line,
                                col,
                            }),
                        }
                    }));
                }
                ModelFailure::Generate(e @ generate::Error::Emit(_)) => {
                    out.push(unplaced(&e.to_string()));
                }
                ModelFailure::DuplicateName {
                    name,
                    first,
                    second,
                } => out.push(unplaced(&duplicate_name(name, first, second))),
            }
        }
        out
    }
}

/// Configures and runs the generation of a folder of models.
#[derive(Clone, Debug)]
pub struct Config {
    options: Options,
    out_dir: Option<PathBuf>,
    emit_rerun: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            options: Options::default(),
            out_dir: None,
            emit_rerun: true,
        }
    }
}

impl Config {
    /// Default configuration: explicit partials emitted, output to `OUT_DIR`,
    /// `cargo:rerun-if-changed` lines printed.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes to this folder instead of `OUT_DIR`.
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Whether to print `cargo:rerun-if-changed` lines (on by default).
    pub fn emit_rerun_if_changed(&mut self, on: bool) -> &mut Self {
        self.emit_rerun = on;
        self
    }

    /// Generator options.
    pub fn options(&mut self, options: Options) -> &mut Self {
        self.options = options;
        self
    }

    /// Generates `<name>.rs` for every `*.toml` in `models_dir` and a
    /// `models.rs` that declares them as modules. The error's `Display` is
    /// the rendered report: every model error with file:line:col and the
    /// source line.
    pub fn compile_models(&self, models_dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, Error> {
        let dir = models_dir.as_ref();
        let out = match &self.out_dir {
            Some(d) => d.clone(),
            None => PathBuf::from(std::env::var_os("OUT_DIR").ok_or(Error::NoOutDir)?),
        };
        if self.emit_rerun {
            println!("cargo:rerun-if-changed={}", dir.display());
        }
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|source| Error::ReadModels {
                dir: dir.to_path_buf(),
                source,
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        let mut failures = Vec::new();
        let mut index = String::from("// Generated by fj: one module per model file.\n");
        let mut written = Vec::new();
        let mut names: Vec<(String, PathBuf)> = Vec::new();
        let mut with_partials: Vec<String> = Vec::new();
        let mut chains: Vec<String> = Vec::new();
        let mut explicit: Vec<String> = Vec::new();
        for f in &files {
            if self.emit_rerun {
                println!("cargo:rerun-if-changed={}", f.display());
            }
            match generate_file(f, &self.options) {
                Ok(g) => {
                    if self.emit_rerun {
                        for extra in &g.inputs {
                            println!("cargo:rerun-if-changed={}", extra.display());
                        }
                    }
                    if let Some((_, other)) = names.iter().find(|(n, _)| *n == g.name) {
                        failures.push(ModelFailure::DuplicateName {
                            name: g.name.clone(),
                            first: other.clone(),
                            second: f.clone(),
                        });
                        continue;
                    }
                    names.push((g.name.clone(), f.clone()));
                    if g.explicit_partials {
                        with_partials.push(g.name.clone());
                    }
                    if g.from_chain {
                        chains.push(g.name.clone());
                    } else {
                        explicit.push(g.name.clone());
                    }
                    let path = out.join(format!("{}.rs", g.name));
                    write_if_changed(&path, &g.code)?;
                    let _ = writeln!(
                        index,
                        "#[doc = \"The controller generated from `{}`.\"]\npub mod {} {{ include!(concat!(env!(\"OUT_DIR\"), \"/{}.rs\")); }}",
                        f.file_name()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        g.name,
                        g.name
                    );
                    written.push(path);
                }
                Err(e) => failures.push(ModelFailure::Generate(e)),
            }
        }
        if !failures.is_empty() {
            return Err(Error::Models(ModelFailures(failures)));
        }
        let list: Vec<String> = names.iter().map(|(n, _)| format!("\"{n}\"")).collect();
        let _ = writeln!(
            index,
            "/// The names of all generated models, sorted.\npub const MODEL_NAMES: &[&str] = &[{}];",
            list.join(", ")
        );
        let calls: String = names.iter().map(|(n, _)| format!(" $mac!({n});")).collect();
        let _ = writeln!(
            index,
            "/// Invokes `$mac!(name)` once per generated model module (for tests and benchmarks over every model).\n#[macro_export]\nmacro_rules! for_each_model {{ ($mac:ident) => {{{calls} }}; }}"
        );
        let calls: String = with_partials
            .iter()
            .map(|n| format!(" $mac!({n});"))
            .collect();
        let _ = writeln!(
            index,
            "/// Invokes `$mac!(name)` once per generated model module that has the explicit partials (`EXPLICIT_PARTIALS`).\n#[macro_export]\nmacro_rules! for_each_model_with_partials {{ ($mac:ident) => {{{calls} }}; }}"
        );
        for (list, mac, what) in [
            (
                &chains,
                "for_each_chain_model",
                "whose D and g come from a kinematic chain (`[dynamics.chain]` or `[dynamics.urdf]`)",
            ),
            (
                &explicit,
                "for_each_explicit_model",
                "whose D and g are written in the model file",
            ),
        ] {
            let calls: String = list.iter().map(|n| format!(" $mac!({n});")).collect();
            let _ = writeln!(
                index,
                "/// Invokes `$mac!(name)` once per generated model module {what}.\n#[macro_export]\nmacro_rules! {mac} {{ ($mac:ident) => {{{calls} }}; }}"
            );
        }
        let index_path = out.join("models.rs");
        write_if_changed(&index_path, &index)?;
        written.push(index_path);
        Ok(written)
    }
}

/// Writes only when the content differs, so unchanged models do not make
/// cargo recompile what includes them.
fn write_if_changed(path: &Path, text: &str) -> Result<(), Error> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|source| Error::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// [`Config::compile_models`] with the default configuration.
pub fn compile_models(models_dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, Error> {
    Config::new().compile_models(models_dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-link model file; `gravity` is its gravity expression.
    fn one_link(name: &str, gravity: &str) -> String {
        format!(
            "name = \"{name}\"\njoints = 1\n\n[parameters]\nmgl = 5.0\n\n[dynamics]\n\
             inertia = [[2.0]]\ngravity = [\"{gravity}\"]\nstiffness = [50.0]\n\
             actuator_inertia = [1.0]\nactuator_damping = [1.0]\n\n[gains]\nlambda1 = 5.0\n\
             kd = 10.0\nl1 = 40.0\nk1 = 30.0\nk2 = 30.0\nl2 = 40.0\n\n[scenario]\n\
             duration = 1.0\nq1 = [0.0]\nx1 = [0.0]\n\
             reference = [{{ kind = \"constant\", value = 0.5 }}]\n"
        )
    }

    /// The typed problems are those of the rendered report: each one's
    /// headline is an `error: ` line of it, each placed one is followed by
    /// its `┌─ file:line:col` (a column after a multi-byte character
    /// included), and the unplaced ones (two files with one name) too.
    #[test]
    fn problems_are_the_rendered_reports() {
        let dir = std::env::temp_dir().join(format!("fj-build-problems-{}", std::process::id()));
        let models = dir.join("models");
        std::fs::create_dir_all(&models).expect("a scratch folder");
        std::fs::create_dir_all(dir.join("out")).expect("a scratch folder");
        for (file, text) in [
            ("a.toml", one_link("twin", "mgl*sin(q1)")),
            ("b.toml", one_link("twin", "mgl*sin(q1)")),
            ("c.toml", one_link("typo", "mgll*sin(q1) + xx*q1")),
            ("d.toml", one_link("greek", "αβ + mgl*sin(q1)")),
        ] {
            std::fs::write(models.join(file), text).expect("a model file");
        }
        let error = Config::new()
            .out_dir(dir.join("out"))
            .emit_rerun_if_changed(false)
            .compile_models(&models)
            .expect_err("broken models");
        let rendered = error.to_string();
        let problems = error.problems();
        std::fs::remove_dir_all(&dir).ok();

        let headlines: Vec<&str> = rendered
            .lines()
            .filter_map(|l| l.strip_prefix("error: "))
            .filter(|m| !m.ends_with("errors in model file"))
            .collect();
        let messages: Vec<&str> = problems.iter().map(|p| p.message.as_str()).collect();
        assert_eq!(messages, headlines);
        let placed: Vec<String> = problems
            .iter()
            .filter_map(|p| p.at.as_ref().map(Location::to_string))
            .collect();
        let arrows: Vec<&str> = rendered
            .lines()
            .filter_map(|l| l.split_once("┌─ ").map(|(_, at)| at.trim()))
            .collect();
        assert_eq!(placed, arrows);
        assert_eq!(placed.len(), 3, "{rendered}");
        assert!(
            placed.iter().any(|at| at.ends_with("d.toml:9:13")),
            "{placed:?}"
        );
        assert!(
            problems.iter().any(
                |p| p.at.is_none() && p.message.starts_with("two model files are named `twin`")
            ),
            "{messages:?}"
        );
    }

    /// A failure that is not a model's is one unplaced problem, its
    /// message the report's first line.
    #[test]
    fn an_unreadable_folder_is_one_unplaced_problem() {
        let missing = std::env::temp_dir().join(format!("fj-no-models-{}", std::process::id()));
        let error = Config::new()
            .out_dir(&missing)
            .emit_rerun_if_changed(false)
            .compile_models(&missing)
            .expect_err("no folder");
        let problems = error.problems();
        assert_eq!(problems.len(), 1);
        assert_eq!(problems[0].at, None);
        assert_eq!(problems[0].message, error.to_string());
    }
}
