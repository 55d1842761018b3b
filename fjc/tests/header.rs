//! The C header and the library cannot drift apart:
//!
//! - `include/fj.h` is what cbindgen generates from `src/lib.rs` with
//!   `cbindgen.toml`, byte for byte (`FJC_BLESS=1` rewrites it);
//! - `tests/c/abi_check.c` compiles as strict C11 against that header,
//!   links the staticlib cargo built for this test run and passes its
//!   checks on every compiled-in model (so a model file added to `models/`
//!   is exercised from C too), and the header compiles as C++17;
//! - `tests/c/trajectory_check.c` does the same for the trajectory handle:
//!   samples against values computed in C another way, bad input, and
//!   two_link tracking a trajectory;
//! - `tests/c/reference_filter_check.c` for the reference filter handle: a
//!   step within the limits to the target at rest, a re-plan without a
//!   jump, bad input that changes nothing, and two_link tracking the
//!   filtered reference of a set-point stream at 100 Hz.
//!
//! The header holds no model names: the ABI dispatches on the model at run
//! time, so adding a model never changes it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn generate() -> Vec<u8> {
    let dir = crate_dir();
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml"))
        .unwrap_or_else(|e| panic!("read cbindgen.toml: {e}"));
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .unwrap_or_else(|e| panic!("cbindgen on src/lib.rs: {e}"));
    let mut out = Vec::new();
    bindings.write(&mut out);
    out
}

#[test]
fn committed_header_is_what_cbindgen_generates() {
    let path = crate_dir().join("include/fj.h");
    let generated = generate();
    assert_eq!(generated, generate(), "cbindgen is not deterministic");
    if std::env::var_os("FJC_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap_or_else(|e| panic!("write fj.h: {e}"));
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("read fj.h: {e}"));
    if committed != generated {
        let (c, g) = (
            String::from_utf8_lossy(&committed),
            String::from_utf8_lossy(&generated),
        );
        let first = c
            .lines()
            .zip(g.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(c.lines().count().min(g.lines().count()));
        panic!(
            "fjc/include/fj.h differs from what cbindgen generates from fjc/src/lib.rs \
             (first difference at line {}: committed {:?}, generated {:?}); \
             run `FJC_BLESS=1 cargo test -p fjc --test header` and commit the header",
            first + 1,
            c.lines().nth(first),
            g.lines().nth(first)
        );
    }
}

/// The staticlib cargo built with this test: in `deps/` beside the test
/// executable (cargo writes the library there for the test profile).
fn staticlib() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps folder");
    for dir in [deps, deps.parent().expect("profile folder")] {
        let lib = dir.join("libfjc.a");
        if lib.is_file() {
            return lib;
        }
    }
    panic!("libfjc.a not found next to {}", exe.display());
}

/// Compiles `tests/c/<name>.c` as strict C11 against the header, links
/// the staticlib, runs it and checks that it prints `<name>: ok`.
fn c_program_passes(name: &str) {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let source = crate_dir().join(format!("tests/c/{name}.c"));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let build = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(crate_dir().join("include"))
        .arg(&source)
        .arg(staticlib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(
        build.status.success(),
        "compiling tests/c/{name}.c against include/fj.h failed:\n{}",
        String::from_utf8_lossy(&build.stderr)
    );
    let run = Command::new(&out)
        .output()
        .unwrap_or_else(|e| panic!("run {name}: {e}"));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{name} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains(&format!("{name}: ok")), "{stdout}");
    eprint!("{stdout}");
}

#[test]
fn c_program_compiles_against_the_header_links_and_runs() {
    c_program_passes("abi_check");
}

#[test]
fn c_trajectory_program_compiles_links_and_runs() {
    c_program_passes("trajectory_check");
}

#[test]
fn c_reference_filter_program_compiles_links_and_runs() {
    c_program_passes("reference_filter_check");
}

#[test]
fn header_compiles_as_cpp() {
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
    let out = Command::new(&cxx)
        .args([
            "-std=c++17",
            "-fsyntax-only",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-x",
            "c++",
        ])
        .arg(crate_dir().join("include/fj.h"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C++ compiler `{cxx}`: {e}"));
    assert!(
        out.status.success(),
        "include/fj.h does not compile as C++17:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
