//! Check 4 of the model-file issue, and the reliability issue's fuzz run:
//! no input makes the loader (model file, expressions, URDF) panic, hang or
//! use unbounded memory, and every rejection renders as a located report.
//!
//! Every case runs the full [`Pipeline::from_str`] (or
//! [`Pipeline::from_bytes`]: file checks, lowering, physical checks and, for
//! inputs that pass, the law) on its own thread inside `catch_unwind`, and
//! fails if it panics, takes more than [`TIME_LIMIT`], or returns a report
//! that does not start with `error` and name `file:line:col`. Each generator
//! then checks the process's peak RSS (`VmHWM`) against [`MEMORY_LIMIT`].
//!
//! Generators: arbitrary strings; structurally generated TOML documents
//! from the format's field names (expression strings from a small grammar
//! with garbage); mutations of the shipped models; and the targeted ones:
//! deep nesting (parentheses, unary minus, calls, powers 10²–10⁶ deep in an
//! expression; TOML arrays, inline tables, dotted keys and headers 10–10⁶
//! deep), huge exponents and numeric literals, enormous shapes (matrices up
//! to 2·10⁶ entries, 10⁵ parameters, joints = 10⁹), long identifiers (up to
//! 1 MB), long files (10–50 MB), raw bytes (NUL, control characters,
//! invalid UTF-8, random bytes) and mutated URDF files (bytes, lines,
//! numbers, deep XML, invalid UTF-8). A few fixed enormous inputs (a 10⁴×10⁴
//! matrix, a 50 MB file) run once in [`enormous_inputs_fail_fast`].
//!
//! # Case counts
//!
//! The default run is CI-sized (about 11 s of tests in debug on 2 cores). Set
//! `FJ_FUZZ_SCALE=k` to multiply every generator's case count by `k`
//! (e.g. `FJ_FUZZ_SCALE=400`); `FJ_FUZZ_SEED=n` changes the seed (default:
//! fixed, so runs are reproducible). Each generator prints its case count,
//! time and the peak RSS (see them with `--nocapture`). The long run:
//!
//! ```text
//! FJ_FUZZ_SCALE=... RUST_TEST_THREADS=1 cargo test --release -p fjgen --test loader_fuzz -- --nocapture
//! ```
//!
//! # The long run (recorded)
//!
//! 2026-12-12, commit 2682677 (release, one thread):
//! `FJ_FUZZ_SCALE=180 RUST_TEST_THREADS=1 cargo test --release --test
//! loader_fuzz -- --nocapture`: 13 tests passed in 22 min 51 s wall,
//! 595 080 generated cases plus the 6 fixed enormous inputs, no failure.
//!
//! | generator | cases | time |
//! |---|---:|---:|
//! | arbitrary_strings | 72 000 | 19 s |
//! | damaged_urdf | 10 800 | 304 s |
//! | deep_expressions | 18 000 | 175 s |
//! | deep_toml | 18 000 | 174 s |
//! | enormous_shapes | 10 800 | 169 s |
//! | generated_documents | 108 000 | 80 s |
//! | huge_exponents_and_literals | 54 000 | 38 s |
//! | long_files | 1 080 | 184 s |
//! | long_identifiers | 14 400 | 178 s |
//! | mutated_two_link / mutated_one_link | 90 000 / 90 000 | 23 s / 13 s |
//! | damaged_bytes / random_bytes | 54 000 / 54 000 | 4 s / 11 s |
//!
//! Peak RSS of the process 924 MiB (`/usr/bin/time`: 946 296 kB), set by
//! [`enormous_inputs_fail_fast`] building its 200 MB 10⁴×10⁴ matrix text;
//! before it the peak was 312 MiB (deep_toml). The slowest case stayed
//! under the 10 s limit. Bugs this harness found and that are fixed (see
//! `tests/bad_models/`): a URDF nested 10⁵ deep overflowed urdf-rs's stack
//! (process abort); a 5.7 MB URDF took more than 10 s and 2.2 GB; 20 MB of
//! model file took 1.6 GB to parse (files are now capped at 4 MiB);
//! constants like `2^99999999`, `1/0`, `ln(0)` and exponents like
//! `q1^1e308` were accepted and emitted as `f64::INFINITY`; a NUL in a
//! string was reported as an unclosed string and control characters were
//! copied into reports; invalid UTF-8 gave a bare I/O error.

mod bytes;
mod grammar;
mod harness;
mod mutations;
mod targeted;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, MutexGuard, mpsc};
use std::time::{Duration, Instant};

use fjgen::generate::Pipeline;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{TestError, TestRunner};

use bytes::*;
use grammar::*;
use harness::*;
use mutations::*;
use targeted::*;

pub(crate) const TWO_LINK: &str = include_str!("../../../models/two_link.toml");
pub(crate) const ONE_LINK: &str = include_str!("../../../models/one_link.toml");
pub(crate) const PANDA_URDF_MODEL: &str = include_str!("../../../tests/urdf/panda_urdf.toml");
pub(crate) const PANDA_URDF: &str = include_str!("../../../tests/urdf/panda.urdf");

// ---------------------------------------------------------------------------
// The tests.

#[test]
fn arbitrary_strings_do_not_panic() {
    fuzz("arbitrary_strings", 400, "\\PC{0,300}", |s| no_panic(&s));
}

#[test]
fn generated_documents_do_not_panic() {
    fuzz("generated_documents", 600, document(), |doc| no_panic(&doc));
}

#[test]
fn mutated_models_do_not_panic() {
    fuzz("mutated_two_link", 500, mutated(TWO_LINK), |t| no_panic(&t));
    fuzz("mutated_one_link", 500, mutated(ONE_LINK), |t| no_panic(&t));
}

#[test]
fn deep_nesting_does_not_panic() {
    fuzz(
        "deep_expressions",
        100,
        (any::<usize>(), deep_expression()),
        |(k, e)| no_panic(&with_expression(TWO_LINK, k, &e)),
    );
    fuzz("deep_toml", 100, (any::<usize>(), deep_toml()), |(k, t)| {
        no_panic(&with_line(TWO_LINK, k, &t))
    });
}

#[test]
fn huge_numbers_do_not_panic() {
    fuzz(
        "huge_exponents_and_literals",
        300,
        (any::<usize>(), huge_number_expression()),
        |(k, e)| no_panic(&with_expression(TWO_LINK, k, &e)),
    );
}

/// The tests that build inputs of hundreds of MiB take turns (the test
/// harness runs tests on parallel threads), so that peak memory stays that
/// of one of them and the enormous inputs below are timed on their own.
static MEMORY_HEAVY: Mutex<()> = Mutex::new(());

fn memory_heavy() -> MutexGuard<'static, ()> {
    MEMORY_HEAVY.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn enormous_shapes_do_not_panic() {
    let _turn = memory_heavy();
    fuzz("enormous_shapes", 60, enormous_shape(), |t| no_panic(&t));
}

#[test]
fn long_identifiers_do_not_panic() {
    fuzz("long_identifiers", 80, long_identifier(), |t| no_panic(&t));
}

#[test]
fn long_files_do_not_panic() {
    let _turn = memory_heavy();
    fuzz("long_files", 6, long_file(), |t| no_panic(&t));
}

#[test]
fn raw_bytes_do_not_panic() {
    fuzz("damaged_bytes", 300, damaged_bytes(TWO_LINK), |b| {
        check(Input::Bytes(b))
    });
    fuzz(
        "random_bytes",
        300,
        proptest::collection::vec(any::<u8>(), 0..2000),
        |b| check(Input::Bytes(b)),
    );
}

#[test]
fn damaged_urdf_files_do_not_panic() {
    fuzz(
        "damaged_urdf",
        60,
        (urdf_model(), damaged_urdf()),
        |(m, u)| check(Input::Urdf(m, u)),
    );
}

/// How long any one enormous input may take to be refused.
const FAIL_FAST: Duration = Duration::from_secs(30);

/// Fixed enormous inputs, once each: refused quickly, with bounded memory.
#[test]
fn enormous_inputs_fail_fast() {
    let _turn = memory_heavy();
    type Make = Box<dyn Fn() -> String>;
    let cases: Vec<(&str, Make)> = vec![
        (
            "D 10^4 x 10^4",
            Box::new(|| {
                let mut text = matrix_text(10_000, 10_000, "0");
                text.insert_str(0, "[dynamics]\ninertia = ");
                text
            }),
        ),
        (
            "50 MB comment",
            Box::new(|| format!("# {}\n{TWO_LINK}", "x".repeat(50 << 20))),
        ),
        (
            "1 MB key",
            Box::new(|| format!("{} = 1\n{TWO_LINK}", "k".repeat(1 << 20))),
        ),
        (
            "joints = 10^9",
            Box::new(|| TWO_LINK.replacen("joints = 2", "joints = 1000000000", 1)),
        ),
        (
            "expression 10^6 parentheses deep",
            Box::new(|| {
                with_expression(
                    TWO_LINK,
                    0,
                    &format!("{}q1{}", "(".repeat(1_000_000), ")".repeat(1_000_000)),
                )
            }),
        ),
        (
            "TOML arrays 10^6 deep",
            Box::new(|| with_line(TWO_LINK, 3, &format!("x = {}", "[".repeat(1_000_000)))),
        ),
    ];
    for (name, make) in cases {
        let text = make();
        let start = Instant::now();
        let result = no_panic(&text);
        let took = start.elapsed();
        drop(text);
        eprintln!(
            "loader_fuzz enormous {name}: {:.2} s, peak RSS {} MiB",
            took.as_secs_f64(),
            peak_rss_mib()
        );
        if let Err(e) = result {
            panic!("{name}: {e}");
        }
        // A guard against super-linear work on these inputs (a 200 MB
        // document, a 10^9-joint model), not a speed measurement: in the
        // test profile on a 2-core machine the slowest case took 0.4 s
        // alone and up to 6.3 s beside the other tests of this binary.
        assert!(took < FAIL_FAST, "{name} took {took:?}");
    }
    let peak = peak_rss_mib();
    assert!(peak < MEMORY_LIMIT_MIB, "peak RSS {peak} MiB");
}

/// Invalid UTF-8 through [`Pipeline::from_file`], and in a URDF.
#[test]
fn invalid_utf8_files_are_located() {
    let dir = urdf_dir();
    let path = dir.join("bad.toml");
    let mut bytes = TWO_LINK.as_bytes().to_vec();
    let at = TWO_LINK.find("kd = ").expect("kd") + 5;
    bytes.splice(at..at, *b"\xff");
    std::fs::write(&path, &bytes).expect("write");
    let rendered = match Pipeline::from_file(&path) {
        Ok(_) => panic!("invalid UTF-8 accepted"),
        Err(e) => e.to_string(),
    };
    let line = TWO_LINK[..at].matches('\n').count() + 1;
    let want = format!("{}:{line}:6", path.display());
    assert!(
        rendered.starts_with("error: the model file is not valid UTF-8")
            && rendered.contains(&want),
        "{rendered}"
    );
    // A file over the size limit is refused without reading it all.
    std::fs::write(&path, "#".repeat(fjgen::model::diag::MAX_FILE_LEN + 10)).expect("write");
    let rendered = Pipeline::from_file(&path)
        .err()
        .expect("too large")
        .to_string();
    assert!(rendered.contains("too large (4194314 bytes"), "{rendered}");
    // A URDF with invalid UTF-8.
    let mut urdf = PANDA_URDF.as_bytes().to_vec();
    urdf.splice(40..40, *b"\xc0\x80");
    let model = PANDA_URDF_MODEL.replacen("file = \"panda.urdf\"", "file = \"u.urdf\"", 1);
    check(Input::Urdf(model, urdf)).unwrap_or_else(|e| panic!("{e}"));
}

/// The generators reach every stage: some inputs pass all checks (and build
/// the law), some fail in the file checks, some in the physical checks.
#[test]
fn mutations_reach_every_stage() {
    use proptest::strategy::ValueTree;

    let mut runner = TestRunner::deterministic();
    let (mut ok, mut file, mut physical) = (0, 0, 0);
    for base in [TWO_LINK, ONE_LINK] {
        let strategy = mutated(base);
        for _ in 0..200 {
            let text = strategy.new_tree(&mut runner).expect("a value").current();
            match fjgen::model::parse_str("m.toml", &text) {
                Err(_) => file += 1,
                Ok(_) => match Pipeline::from_str("m.toml", &text) {
                    Ok(_) => ok += 1,
                    Err(_) => physical += 1,
                },
            }
        }
    }
    eprintln!("mutations: {ok} built the law, {file} file errors, {physical} physical errors");
    assert!(
        ok > 0 && file > 0 && physical > 0,
        "ok {ok}, file errors {file}, physical errors {physical}"
    );
}

/// Found by the fuzz run, outside the loader: emitting the module of a
/// model whose g is a product of 40 distinct factors took 7–18 s in
/// release (Pipeline::from_str itself takes 14 ms), and `exp(exp(…))` 150
/// deep 27 s: `extract_common_pairs` pushed every decremented pair count
/// back on its heap. With a lazy heap: 2.1 s and 4.2 s in release (same
/// emitted code), ~4 s for this test in the test profile.
#[test]
fn emission_of_long_products_is_fast() {
    let product: Vec<String> = (0..40)
        .map(|i| format!("sin(q{}+{i})", i % 2 + 1))
        .collect();
    let gravity = TWO_LINK
        .lines()
        .find(|l| l.starts_with("gravity"))
        .expect("gravity line");
    let text = TWO_LINK.replacen(
        gravity,
        &format!("gravity = [\"{}\", \"0\"]", product.join("*")),
        1,
    );
    let mut p = Pipeline::from_str(FILE, &text).unwrap_or_else(|e| panic!("{e}"));
    let start = Instant::now();
    p.emit(&fjgen::generate::Options::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(start.elapsed() < TIME_LIMIT, "took {:?}", start.elapsed());
}
