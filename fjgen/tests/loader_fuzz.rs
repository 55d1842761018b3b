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

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use fjgen::generate::Pipeline;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{TestError, TestRunner};

const TWO_LINK: &str = include_str!("../../models/two_link.toml");
const ONE_LINK: &str = include_str!("../../models/one_link.toml");
const PANDA_URDF_MODEL: &str = include_str!("../../tests/urdf/panda_urdf.toml");
const PANDA_URDF: &str = include_str!("../../tests/urdf/panda.urdf");

/// The file name every case is loaded as.
const FILE: &str = "fuzz/model.toml";

/// Longest time one case may take.
const TIME_LIMIT: Duration = Duration::from_secs(10);

/// Highest peak RSS of the test process.
const MEMORY_LIMIT_MIB: u64 = 2048;

/// The input of one case.
enum Input {
    Text(String),
    Bytes(Vec<u8>),
    /// A model file's text and the URDF file it names.
    Urdf(String, Vec<u8>),
}

/// At most `limit` characters of `text`, with its length.
fn preview(text: &str, limit: usize) -> String {
    if text.len() <= limit {
        return format!("{text:?}");
    }
    let mut end = limit;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{:?}... ({} bytes in all)", &text[..end], text.len())
}

fn preview_input(input: &Input) -> String {
    match input {
        Input::Text(t) => preview(t, 600),
        Input::Bytes(b) => preview(&String::from_utf8_lossy(b), 600),
        Input::Urdf(t, u) => format!(
            "model {}\nURDF {}",
            preview(t, 300),
            preview(&String::from_utf8_lossy(u), 600)
        ),
    }
}

/// True if `rendered` names `file:<line>:<col>`.
fn names_location(rendered: &str, file: &str) -> bool {
    let digits = |s: &str| s.bytes().take_while(u8::is_ascii_digit).count();
    rendered.match_indices(file).any(|(at, _)| {
        let rest = &rendered[at + file.len()..];
        let Some(rest) = rest.strip_prefix(':') else {
            return false;
        };
        let line = digits(rest);
        line > 0 && rest[line..].starts_with(':') && digits(&rest[line + 1..]) > 0
    })
}

/// Where the URDF of an [`Input::Urdf`] case is written (one file per
/// thread, so parallel tests do not share it).
fn urdf_dir() -> std::path::PathBuf {
    let thread = format!("{:?}", std::thread::current().id());
    let tag: String = thread.chars().filter(char::is_ascii_digit).collect();
    let dir = std::env::temp_dir().join(format!("fj-loader-fuzz-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    dir
}

/// Runs the whole pipeline on one input, on its own thread; fails the
/// property on a panic, on a case slower than [`TIME_LIMIT`], or on a
/// report that does not start with `error` or names no `file:line:col`.
fn check(input: Input) -> Result<(), TestCaseError> {
    // The URDF is written here, the model file named in its folder.
    let (file, urdf_file) = match &input {
        Input::Urdf(_, bytes) => {
            let dir = urdf_dir();
            let urdf = dir.join("u.urdf");
            std::fs::write(&urdf, bytes).expect("write the URDF");
            (
                dir.join("model.toml").display().to_string(),
                Some(urdf.display().to_string()),
            )
        }
        _ => (FILE.to_owned(), None),
    };
    let shown = preview_input(&input);
    let (tx, rx) = mpsc::channel();
    let worker_file = file.clone();
    let worker = std::thread::Builder::new()
        .name("fuzz-case".to_owned())
        .spawn(move || {
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                let result = match &input {
                    Input::Text(t) => Pipeline::from_str(&worker_file, t),
                    Input::Bytes(b) => Pipeline::from_bytes(&worker_file, b.clone()),
                    Input::Urdf(t, _) => Pipeline::from_str(&worker_file, t),
                };
                match result {
                    // The law was built; touch it so nothing is optimised away.
                    Ok(p) => Ok(p.control_outputs().len()),
                    Err(e) => Err(e.to_string()),
                }
            }));
            // The receiver may have given up (time limit).
            let _ = tx.send(outcome.map_err(|_| ()));
            input
        })
        .expect("spawn a thread");
    let outcome = match rx.recv_timeout(TIME_LIMIT) {
        Ok(outcome) => outcome,
        Err(_) => {
            // The thread keeps running; the test fails anyway.
            return Err(TestCaseError::fail(format!(
                "the pipeline took more than {TIME_LIMIT:?} on:\n{shown}"
            )));
        }
    };
    let input = worker
        .join()
        .map_err(|_| TestCaseError::fail("worker died"))?;
    match outcome {
        Err(()) => Err(TestCaseError::fail(format!(
            "the pipeline panicked on:\n{}",
            preview_input(&input)
        ))),
        Ok(Ok(_)) => Ok(()),
        Ok(Err(rendered)) => {
            prop_assert!(
                rendered.starts_with("error"),
                "report does not start with `error`:\n{}\n--- for input:\n{}",
                preview(&rendered, 2000),
                preview_input(&input)
            );
            let located = names_location(&rendered, &file)
                || urdf_file.is_some_and(|u| names_location(&rendered, &u));
            prop_assert!(
                located,
                "report names no `file:line:col`:\n{}\n--- for input:\n{}",
                preview(&rendered, 2000),
                preview_input(&input)
            );
            if let Input::Bytes(bytes) = &input {
                check_utf8_report(bytes, &rendered)?;
            }
            Ok(())
        }
    }
}

/// Invalid UTF-8 must be reported at the first invalid byte.
fn check_utf8_report(bytes: &[u8], rendered: &str) -> Result<(), TestCaseError> {
    let Err(e) = std::str::from_utf8(bytes) else {
        return Ok(());
    };
    let before = String::from_utf8_lossy(&bytes[..e.valid_up_to()]);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    let at = format!("{FILE}:{line}:{col}");
    prop_assert!(
        rendered.starts_with("error: the model file is not valid UTF-8") && rendered.contains(&at),
        "invalid UTF-8 not reported at {at}:\n{}",
        preview(rendered, 2000)
    );
    Ok(())
}

fn no_panic(text: &str) -> Result<(), TestCaseError> {
    check(Input::Text(text.to_owned()))
}

/// Peak resident set size of this process, in MiB (`VmHWM`).
fn peak_rss_mib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kib| kib / 1024)
}

/// `FJ_FUZZ_SCALE` (default 1).
fn scale() -> f64 {
    std::env::var("FJ_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|k| k.is_finite() && *k > 0.0)
        .unwrap_or(1.0)
}

fn config(cases: u32) -> ProptestConfig {
    let seed = std::env::var("FJ_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or(0);
    ProptestConfig {
        cases,
        // Failures are reported with the input; no regression files in CI.
        failure_persistence: None,
        // Fixed seed: the same cases on every run (tests stay deterministic).
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0002 + u64::from(cases) + seed),
        // Inputs can be megabytes: keep shrinking short.
        max_shrink_iters: 256,
        max_shrink_time: 30_000,
        ..ProptestConfig::default()
    }
}

/// Runs `default_cases` × [`scale`] cases of `strategy` through `test`,
/// prints the count, time and peak RSS, and fails on the first failing case
/// (after shrinking) or if the peak RSS exceeds [`MEMORY_LIMIT_MIB`].
fn fuzz<S: Strategy>(
    name: &str,
    default_cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let cases = ((f64::from(default_cases) * scale()).round() as u32).max(1);
    let mut runner = TestRunner::new(config(cases));
    let start = Instant::now();
    let result = runner.run(&strategy, test);
    let peak = peak_rss_mib();
    eprintln!(
        "loader_fuzz {name}: {cases} cases in {:.1} s, peak RSS {peak} MiB",
        start.elapsed().as_secs_f64()
    );
    match result {
        Ok(()) => {}
        // The reason holds a preview of the input (the value may be huge).
        Err(TestError::Fail(reason, _)) => panic!("{name}: {reason}"),
        Err(TestError::Abort(reason)) => panic!("{name}: aborted: {reason}"),
    }
    assert!(
        peak < MEMORY_LIMIT_MIB,
        "{name}: peak RSS {peak} MiB, over {MEMORY_LIMIT_MIB} MiB"
    );
}

// ---------------------------------------------------------------------------
// Expressions: a small grammar with random garbage.

const NAMES: &[&str] = &[
    "a1",
    "a2",
    "a3",
    "a5",
    "a6",
    "mgl",
    "inertia_link",
    "q1",
    "q2",
    "q3",
    "q12",
    "dq1",
    "dq2",
    "dq9",
    "pi",
    "x",
    "sin",
    "p1",
];

const GARBAGE: &[&str] = &[
    "×", "2a3", ")", "(", "**", "^", "+", "1e999", "1e", ".", "..", "", " ", "sin()", "cos(,)",
    "é", "\\", "q", "0x10", "1_000", "#", "'", "\"",
];

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1000.0f64..1000.0).prop_map(|x| format!("{x}")),
        select(
            &[
                "0", "-0.0", "1", "-1", "1e308", "1e-308", "2.5e-3", ".5", "1e300"
            ][..]
        )
        .prop_map(str::to_owned),
    ]
}

/// Well-formed expressions of the symbols a two-joint model declares.
fn clean_expression() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        (0.1f64..10.0).prop_map(|x| format!("{x:.3}")),
        select(&["a1", "a2", "a3", "mgl", "q1", "q2", "pi"][..]).prop_map(str::to_owned),
    ];
    leaf.prop_recursive(2, 8, 2, |inner| {
        prop_oneof![
            (
                inner.clone(),
                select(&[" + ", " - ", "*", "/"][..]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("{a}{op}{b}")),
            (select(&["sin", "cos", "exp"][..]), inner).prop_map(|(f, a)| format!("{f}({a})")),
        ]
    })
}

fn expression() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => number(),
        4 => select(NAMES).prop_map(str::to_owned),
        1 => select(GARBAGE).prop_map(str::to_owned),
    ];
    leaf.prop_recursive(3, 16, 2, |inner| {
        prop_oneof![
            (
                inner.clone(),
                select(&[" + ", " - ", "*", "/", "^", "**", " ", " × "][..]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("{a}{op}{b}")),
            (
                select(&["sin", "cos", "tan", "exp", "ln", "sqrt", "cosine", ""][..]),
                inner.clone()
            )
                .prop_map(|(f, a)| format!("{f}({a})")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.prop_map(|a| format!("({a}")),
        ]
    })
}

// ---------------------------------------------------------------------------
// Structural TOML documents.

/// A TOML string literal of `s` (escaped so the document stays valid TOML
/// as far as strings go).
fn toml_string(s: &str) -> String {
    format!("{s:?}")
}

/// A TOML number: finite or not, integer or float.
fn toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-1000.0f64..1000.0).prop_map(|x| format!("{x:?}")),
        1 => select(&["0", "-0.0", "1", "-1", "1e308", "1e-308", "2.5e-3", "nan", "inf", "-inf", "+nan", "7", "8"][..])
            .prop_map(str::to_owned),
    ]
}

/// An entry of an expression field: a number or an expression string.
fn entry() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => toml_number(),
        1 => expression().prop_map(|e| toml_string(&e)),
        2 => clean_expression().prop_map(|e| toml_string(&e)),
    ]
}

/// Mostly `n`, sometimes another small length.
fn len_near(n: usize) -> impl Strategy<Value = usize> {
    prop_oneof![9 => Just(n), 1 => 0..n + 2]
}

/// An array of about `n` items.
fn sized_array(item: BoxedStrategy<String>, n: usize) -> impl Strategy<Value = String> {
    len_near(n).prop_flat_map(move |len| array_of(item.clone(), len..len + 1))
}

/// A full or upper-triangle n×n matrix, sometimes misshapen.
fn sized_matrix(n: usize) -> impl Strategy<Value = String> {
    (any::<bool>(), len_near(n)).prop_flat_map(move |(upper, rows)| {
        let rows: Vec<_> = (0..rows)
            .map(|i| {
                let want = if upper { n.saturating_sub(i).max(1) } else { n };
                len_near(want).prop_flat_map(|len| array_of(entry(), len..len + 1))
            })
            .collect();
        rows.prop_map(|r| format!("[{}]", r.join(", ")))
    })
}

/// Any scalar TOML value (for values of the wrong type).
fn scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => entry(),
        1 => select(&["true", "\"two\"", "1979-05-27", "''"][..]).prop_map(str::to_owned),
    ]
}

fn array_of<S: Strategy<Value = String>>(
    item: S,
    len: std::ops::Range<usize>,
) -> impl Strategy<Value = String> {
    proptest::collection::vec(item, len).prop_map(|v| format!("[{}]", v.join(", ")))
}

fn matrix() -> impl Strategy<Value = String> {
    proptest::collection::vec(array_of(entry(), 1..4), 0..4)
        .prop_map(|rows| format!("[{}]", rows.join(", ")))
}

const REFERENCE_KEYS: &[&str] = &[
    "value",
    "amplitude",
    "omega",
    "phase",
    "offset",
    "from",
    "to",
    "start",
    "duration",
];

fn reference() -> impl Strategy<Value = String> {
    (
        select(&["constant", "sinusoid", "point_to_point", "sinusiod", "ramp"][..]),
        proptest::collection::vec((select(REFERENCE_KEYS), toml_number()), 0..5),
    )
        .prop_map(|(kind, fields)| {
            let mut parts = vec![format!("kind = \"{kind}\"")];
            let mut seen = Vec::new();
            for (k, v) in fields {
                if !seen.contains(&k) {
                    seen.push(k);
                    parts.push(format!("{k} = {v}"));
                }
            }
            format!("{{ {} }}", parts.join(", "))
        })
}

/// A value for a key: mostly of the type the format expects there,
/// sometimes anything.
fn value_for(key: &'static str, n: usize) -> BoxedStrategy<String> {
    let expected: BoxedStrategy<String> = match key {
        "name" => prop_oneof![
            9 => select(&["\"two_link\"", "\"arm\""][..]),
            1 => select(&["\"Two-Link\"", "\"type\"", "\"_\"", "\"\""][..]),
        ]
        .prop_map(str::to_owned)
        .boxed(),
        "description" => Just("\"fuzzed\"".to_owned()).boxed(),
        "joints" => prop_oneof![9 => Just(n as i64), 1 => -1i64..10]
            .prop_map(|n| n.to_string())
            .boxed(),
        "inertia" | "coriolis" => sized_matrix(n).boxed(),
        "reference" => sized_array(reference().boxed(), n).boxed(),
        "gravity" | "stiffness" | "actuator_inertia" | "actuator_damping" | "lower" | "upper" => {
            sized_array(entry().boxed(), n).boxed()
        }
        "q1" | "dq1" | "x1" | "x2" => sized_array(toml_number().boxed(), n).boxed(),
        _ => toml_number().boxed(),
    };
    prop_oneof![80 => expected, 1 => scalar(), 1 => matrix()].boxed()
}

/// Tables of the format with their keys; `~` marks a rare wrong key (a
/// typo or a reserved name).
const TABLES: &[(&str, &[&str])] = &[
    ("", &["name", "description", "joints", "~joint"]),
    (
        "parameters",
        &["a1", "a2", "a3", "mgl", "~pi", "~q1", "~sin", "~type"],
    ),
    (
        "dynamics",
        &[
            "inertia",
            "gravity",
            "coriolis",
            "stiffness",
            "actuator_inertia",
            "actuator_damping",
            "~stifness",
        ],
    ),
    (
        "gains",
        &["lambda1", "kd", "l1", "k1", "k2", "l2", "~lamda1"],
    ),
    ("limits", &["lower", "upper"]),
    (
        "scenario",
        &["duration", "q1", "dq1", "x1", "x2", "reference"],
    ),
    ("extra", &["~x"]),
];

fn table(index: usize, n: usize) -> impl Strategy<Value = String> {
    let (name, keys) = TABLES[index];
    // Each key present with probability 0.97 (a wrong one 0.03), in file order.
    let fields: Vec<BoxedStrategy<Option<String>>> = keys
        .iter()
        .map(|&k| {
            let (k, p) = match k.strip_prefix('~') {
                Some(typo) => (typo, 0.03),
                None => (k, 0.97),
            };
            proptest::option::weighted(p, value_for(k, n))
                .prop_map(move |v| v.map(|v| format!("{k} = {v}")))
                .boxed()
        })
        .collect();
    (proptest::bool::weighted(0.05), fields).prop_map(move |(present, fields)| {
        let body: Vec<String> = fields.into_iter().flatten().collect();
        if name.is_empty() {
            body.join("\n")
        } else if present || name != "extra" {
            format!("[{name}]\n{}", body.join("\n"))
        } else {
            String::new()
        }
    })
}

fn document() -> impl Strategy<Value = String> {
    (1usize..3).prop_flat_map(document_for)
}

fn document_for(n: usize) -> impl Strategy<Value = String> {
    let tables: Vec<_> = (0..TABLES.len()).map(|i| table(i, n)).collect();
    let keep = proptest::collection::vec(proptest::bool::weighted(0.97), TABLES.len());
    (tables, keep).prop_map(|(parts, keep)| {
        // The top level is always kept; other tables are sometimes dropped.
        parts
            .into_iter()
            .zip(keep)
            .enumerate()
            .filter(|(i, (_, keep))| *i == 0 || *keep)
            .map(|(_, (p, _))| p)
            .collect::<Vec<_>>()
            .join("\n\n")
    })
}

// ---------------------------------------------------------------------------
// Mutations of the shipped models.

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Replace the character at (an index into) the text by another.
    FlipChar(usize, char),
    /// Replace the k-th number of the file.
    Number(usize, &'static str),
    /// Replace the k-th expression string of the file.
    Expression(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        1 => (
            any::<usize>(),
            prop_oneof![
                select(&['"', '[', ']', '=', ',', '{', '}', '#', '\n', '-', '0', 'q', '×'][..]),
                any::<char>()
            ]
        )
            .prop_map(|(i, c)| Mutation::FlipChar(i, c)),
        3 => (
            any::<usize>(),
            select(&["0", "-1", "1e308", "nan", "inf", "-0.0", "1e-308", "8", "1"][..])
        )
            .prop_map(|(k, v)| Mutation::Number(k, v)),
        3 => (any::<usize>(), expression()).prop_map(|(k, e)| Mutation::Expression(k, e)),
    ]
}

/// Byte ranges of the numbers outside strings and comments, and of the
/// contents of double-quoted strings.
fn tokens(text: &str) -> (Vec<std::ops::Range<usize>>, Vec<std::ops::Range<usize>>) {
    let (mut numbers, mut strings) = (Vec::new(), Vec::new());
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
                strings.push(start..i);
                i += 1;
            }
            b'0'..=b'9' | b'-' if i == 0 || !bytes[i - 1].is_ascii_alphanumeric() => {
                let start = i;
                i += 1;
                while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                    i += 1;
                }
                if bytes[start..i].iter().any(u8::is_ascii_digit) {
                    numbers.push(start..i);
                }
            }
            _ => i += 1,
        }
    }
    (numbers, strings)
}

fn mutate(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<&str> = text.split('\n').collect();
    let n = lines.len();
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i % n);
            lines.join("\n")
        }
        Mutation::DuplicateLine(i) => {
            lines.insert(i % n, lines[i % n]);
            lines.join("\n")
        }
        Mutation::SwapLines(a, b) => {
            lines.swap(a % n, b % n);
            lines.join("\n")
        }
        Mutation::FlipChar(i, c) => {
            let chars: Vec<char> = text.chars().collect();
            let at = i % chars.len().max(1);
            chars
                .iter()
                .enumerate()
                .map(|(k, &x)| if k == at { *c } else { x })
                .collect()
        }
        Mutation::Number(k, v) => {
            let (numbers, _) = tokens(text);
            match numbers.get(k % numbers.len().max(1)) {
                Some(r) => format!("{}{v}{}", &text[..r.start], &text[r.end..]),
                None => text.to_owned(),
            }
        }
        Mutation::Expression(k, e) => {
            let (_, strings) = tokens(text);
            // Keep the string valid TOML: escape what the expression holds.
            let escaped = toml_string(e);
            let escaped = &escaped[1..escaped.len() - 1];
            match strings.get(k % strings.len().max(1)) {
                Some(r) => format!("{}{escaped}{}", &text[..r.start], &text[r.end..]),
                None => text.to_owned(),
            }
        }
    }
}

fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    proptest::collection::vec(mutation(), 1..5)
        .prop_map(move |ms| ms.iter().fold(base.to_owned(), |text, m| mutate(&text, m)))
}

// ---------------------------------------------------------------------------
// Targeted generators.

/// `base` with its `k`-th (mod count) double-quoted string replaced by the
/// TOML string literal of `e`.
fn with_expression(base: &str, k: usize, e: &str) -> String {
    let (_, strings) = tokens(base);
    let escaped = toml_string(e);
    match strings.get(k % strings.len().max(1)) {
        Some(r) => format!(
            "{}{}{}",
            &base[..r.start - 1],
            escaped,
            &base[(r.end + 1).min(base.len())..]
        ),
        None => base.to_owned(),
    }
}

/// `base` with its `k`-th number replaced by `v` (any TOML text).
fn with_number(base: &str, k: usize, v: &str) -> String {
    let (numbers, _) = tokens(base);
    match numbers.get(k % numbers.len().max(1)) {
        Some(r) => format!("{}{v}{}", &base[..r.start], &base[r.end..]),
        None => base.to_owned(),
    }
}

/// `base` with `extra` inserted before its `k`-th (mod count) line.
fn with_line(base: &str, k: usize, extra: &str) -> String {
    let lines: Vec<&str> = base.split('\n').collect();
    let at = k % (lines.len() + 1);
    let mut out = String::with_capacity(base.len() + extra.len() + 1);
    for (i, l) in lines.iter().enumerate() {
        if i == at {
            out.push_str(extra);
            out.push('\n');
        }
        out.push_str(l);
        out.push('\n');
    }
    if at == lines.len() {
        out.push_str(extra);
    }
    out
}

/// A size between 10^lo and 10^hi, log-uniform.
fn log_size(lo: u32, hi: u32) -> impl Strategy<Value = usize> {
    (f64::from(lo)..f64::from(hi)).prop_map(|e| 10f64.powf(e) as usize)
}

/// Expressions nested `depth` deep in one of several ways.
fn deep_expression() -> impl Strategy<Value = String> {
    (
        0usize..7,
        log_size(2, 6),
        select(&["q1", "a1", "1", ""][..]),
    )
        .prop_map(|(how, depth, leaf)| match how {
            0 => format!("{}{leaf}{}", "(".repeat(depth), ")".repeat(depth)),
            1 => format!("{}{leaf}", "-".repeat(depth)),
            2 => format!("{}{leaf}", "-+".repeat(depth / 2)),
            3 => format!("{}{leaf}{}", "sin(".repeat(depth), ")".repeat(depth)),
            4 => format!("{}{leaf}", "q1^".repeat(depth)),
            5 => format!("{}{leaf}{}", "(-".repeat(depth / 2), ")".repeat(depth / 2)),
            // Unbalanced: opened and never closed.
            _ => format!("{}{leaf}", "(".repeat(depth)),
        })
}

/// TOML nested `depth` deep: arrays, inline tables, dotted keys, headers.
fn deep_toml() -> impl Strategy<Value = String> {
    (0usize..8, log_size(1, 6)).prop_map(|(how, depth)| match how {
        0 => format!("x = {}1{}", "[".repeat(depth), "]".repeat(depth)),
        1 => format!("x = {}1{}", "{a=".repeat(depth), "}".repeat(depth)),
        2 => format!(
            "x = {}1{}",
            "[{a=".repeat(depth / 2),
            "}]".repeat(depth / 2)
        ),
        3 => format!("{}a = 1", "a.".repeat(depth)),
        4 => format!("[{}a]", "a.".repeat(depth)),
        5 => format!("[[{}a]]", "a.".repeat(depth)),
        // The matrix itself nested too deep, and unclosed.
        6 => format!("inertia = {}\"a1\"{}", "[".repeat(depth), "]".repeat(depth)),
        _ => format!("x = {}", "[".repeat(depth)),
    })
}

/// Huge exponents and numeric literals in expressions.
fn huge_number_expression() -> impl Strategy<Value = String> {
    let base = select(
        &[
            "q1",
            "q2",
            "a1",
            "(q1+1)",
            "(q1+q2+1)",
            "sin(q1)",
            "2",
            "10",
            "0.5",
            "(-1)",
            "0",
            "(a1+a2)",
            "exp(q1)",
        ][..],
    );
    let exponent = select(
        &[
            "1e308",
            "99999999",
            "100000",
            "1e6",
            "1000001",
            "-1e308",
            "0.5",
            "(2^20)",
            "1e-308",
            "1e400",
            "(1e300*1e300)",
            "(1/0)",
            "(0/0)",
            "1e5",
            "2^2^2^2^2",
            "-100000",
            "q1",
            "1024",
            "1023.9",
            "(-1e6)",
        ][..],
    );
    let literal = prop_oneof![
        (1usize..100_000).prop_map(|n| format!("1{}", "0".repeat(n))),
        (1usize..100_000).prop_map(|n| format!("0.{}1", "0".repeat(n))),
        (1usize..40).prop_map(|n| format!("1e{}", "9".repeat(n))),
        (1usize..40).prop_map(|n| format!("1e-{}", "9".repeat(n))),
        select(
            &[
                "1e308",
                "1.7976931348623157e308",
                "1.8e308",
                "4.9e-324",
                "1e",
                "1e+",
                "0x10"
            ][..]
        )
        .prop_map(str::to_owned),
    ];
    let power = (base, exponent, 1usize..4).prop_map(|(b, e, nest)| {
        let mut s = format!("{b}^{e}");
        for _ in 1..nest {
            s = format!("({s})^{e}");
        }
        s
    });
    let part = prop_oneof![3 => power, 1 => literal];
    (
        proptest::collection::vec(part, 1..4),
        select(&[" + ", " * ", " / ", " - "][..]),
    )
        .prop_map(|(parts, op)| parts.join(op))
}

/// Huge numbers where the file expects plain TOML numbers.
fn huge_toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        select(
            &[
                "1000000000",
                "99999999999999999999999999",
                "-1",
                "9223372036854775807",
                "9223372036854775808",
                "-9223372036854775809",
                "1e999",
                "-1e999",
                "1e308",
                "0x7fffffffffffffff",
                "0o777",
                "0b1",
                "inf",
                "nan",
                "-inf",
                "1_000_000_000",
                "4.9e-324",
                "1e-400",
                "+0",
                "-0",
            ][..]
        )
        .prop_map(str::to_owned),
        (1usize..1_000_000).prop_map(|n| "9".repeat(n)),
        (1usize..100_000).prop_map(|n| format!("1.{}e308", "9".repeat(n))),
    ]
}

/// A `rows`×`cols` matrix of `entry`.
fn matrix_text(rows: usize, cols: usize, entry: &str) -> String {
    let mut out = String::with_capacity(rows * cols * (entry.len() + 2) + 2 * rows + 2);
    out.push('[');
    for r in 0..rows {
        out.push_str(if r == 0 { "[" } else { ",\n[" });
        for c in 0..cols {
            if c > 0 {
                out.push_str(", ");
            }
            out.push_str(entry);
        }
        out.push(']');
    }
    out.push(']');
    out
}

/// Enormous shapes: matrices with up to 2·10⁶ entries, long vectors,
/// many parameters, huge joint counts.
fn enormous_shape() -> impl Strategy<Value = String> {
    let dims = select(&[1usize, 2, 3, 7, 8, 100, 1000, 10_000][..]);
    let entry = select(&["0", "1.5", "\"a1\"", "\"q1*q2\"", "[]", "\"\""][..]);
    prop_oneof![
        (dims.clone(), dims.clone(), entry.clone())
            .prop_filter("at most 2e6 entries", |(r, c, _)| r * c <= 2_000_000)
            .prop_map(|(r, c, e)| {
                let d = matrix_text(r, c, e);
                TWO_LINK.replacen("inertia = [", &format!("inertia = {d}\ninertia_was = ["), 1)
            }),
        (dims.clone(), entry.clone()).prop_map(|(c, e)| {
            let g = format!("[{}]", vec![e; c].join(", "));
            TWO_LINK.replacen("gravity = [", &format!("gravity = {g}\ngravity_was = ["), 1)
        }),
        (dims.clone(), dims, entry)
            .prop_filter("at most 2e6 entries", |(r, c, _)| r * c <= 2_000_000)
            .prop_map(|(r, c, e)| {
                let m = matrix_text(r, c, e);
                TWO_LINK.replacen(
                    "coriolis = [",
                    &format!("coriolis = {m}\ncoriolis_was = ["),
                    1,
                )
            }),
        log_size(2, 5).prop_map(|n| {
            let params: String = (0..n).map(|i| format!("p{i} = {i}.5\n")).collect();
            TWO_LINK.replacen("[parameters]", &format!("[parameters]\n{params}"), 1)
        }),
        (huge_toml_number(), any::<usize>()).prop_map(|(v, k)| {
            // joints, or any other number of the file.
            if k % 3 == 0 {
                TWO_LINK.replacen("joints = 2", &format!("joints = {v}"), 1)
            } else {
                with_number(TWO_LINK, k, &v)
            }
        }),
    ]
}

/// A name of `len` characters from one of several alphabets.
fn long_name() -> impl Strategy<Value = String> {
    (
        log_size(2, 6),
        select(&["a", "a1_", "é", "Z", "_", "9"][..]),
    )
        .prop_map(|(len, unit)| {
            let mut s = unit.repeat(len / unit.chars().count() + 1);
            s.truncate(s.char_indices().nth(len).map_or(s.len(), |(i, _)| i));
            s
        })
}

/// Long identifiers everywhere a name can go.
fn long_identifier() -> impl Strategy<Value = String> {
    (long_name(), 0usize..8, any::<usize>()).prop_map(|(name, place, k)| match place {
        0 => format!("{name} = 1\n{TWO_LINK}"),
        1 => TWO_LINK.replacen("[parameters]", &format!("[parameters]\n{name} = 1.0"), 1),
        2 => with_expression(TWO_LINK, k, &format!("{name} + q1")),
        3 => TWO_LINK.replacen(
            "name = \"two_link\"",
            &format!("name = {}", toml_string(&name)),
            1,
        ),
        4 => format!("{TWO_LINK}\n[{name}]\nx = 1\n"),
        5 => TWO_LINK.replacen("kind = \"", &format!("kind = \"{name}"), 1),
        6 => TWO_LINK.replacen("[gains]", &format!("[gains]\n\"{name}\" = 1"), 1),
        _ => with_expression(TWO_LINK, k, &format!("{name}(q1)")),
    })
}

/// Long files: 10–50 MB of comments, blank lines, keys, tables or one
/// string, around a valid model (or just under the size limit).
fn long_file() -> impl Strategy<Value = String> {
    (0usize..6, 10usize..=50, any::<bool>()).prop_map(|(how, mb, just_under)| {
        let size = if just_under {
            fjgen::model::diag::MAX_FILE_LEN - TWO_LINK.len() - 64
        } else {
            mb << 20
        };
        let filler = match how {
            0 => format!("# {}\n", "x".repeat(size)),
            1 => "\n".repeat(size),
            2 => "# comment line\n".repeat(size / 15),
            3 => "[extra]\nx = 1\n".repeat(size / 15),
            4 => format!("big = \"{}\"\n", "y".repeat(size)),
            _ => format!("big = [{}]\n", "0,".repeat(size / 2)),
        };
        format!("{filler}{TWO_LINK}")
    })
}

/// Byte-level damage: NUL, control characters, invalid UTF-8, BOMs.
#[derive(Debug, Clone)]
enum ByteEdit {
    Insert(usize, Vec<u8>),
    Replace(usize, u8),
    Truncate(usize),
}

/// Bytes a text editor or a broken encoder might leave in a file.
const NASTY: &[&[u8]] = &[
    b"\0",
    b"\x01",
    b"\x07",
    b"\x1b[31m",
    b"\x7f",
    b"\r",
    b"\x0c",
    b"\xff",
    b"\xfe\xff",
    b"\xc0\x80",
    b"\x80",
    b"\xe2\x82",
    b"\xed\xa0\x80",
    b"\xf4\x90\x80\x80",
    b"\xef\xbb\xbf",
    b"\xc3\xa9",
    b"\xe2\x80\xae",
];

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let nasty = select(NASTY).prop_map(<[u8]>::to_vec);
    prop_oneof![
        3 => (any::<usize>(), nasty).prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        2 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| ByteEdit::Replace(i, b)),
        1 => any::<usize>().prop_map(ByteEdit::Truncate),
    ]
}

fn apply_bytes(mut bytes: Vec<u8>, edits: &[ByteEdit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            ByteEdit::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            ByteEdit::Replace(i, b) => {
                if !bytes.is_empty() {
                    bytes[i % n] = *b;
                }
            }
            ByteEdit::Truncate(i) => bytes.truncate(i % n),
        }
    }
    bytes
}

fn damaged_bytes(base: &'static str) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(byte_edit(), 1..5)
        .prop_map(move |edits| apply_bytes(base.as_bytes().to_vec(), &edits))
}

/// The URDF model's URDF, damaged: bytes, lines, numbers, deep XML.
fn damaged_urdf() -> impl Strategy<Value = Vec<u8>> {
    let line_edit = (any::<usize>(), any::<usize>(), 0usize..3).prop_map(|(a, b, how)| {
        let mut lines: Vec<&str> = PANDA_URDF.split('\n').collect();
        let n = lines.len();
        match how {
            0 => {
                lines.remove(a % n);
            }
            1 => lines.insert(a % n, lines[b % n]),
            _ => lines.swap(a % n, b % n),
        }
        lines.join("\n").into_bytes()
    });
    let number = (
        any::<usize>(),
        select(
            &[
                "nan", "inf", "-1", "0", "1e308", "1e999", "", "1 2 3 4", "x", "0 0 0",
            ][..],
        ),
    )
        .prop_map(|(k, v)| with_number(PANDA_URDF, k, v).into_bytes());
    let deep = (log_size(1, 6), any::<usize>()).prop_map(|(depth, k)| {
        let nest = format!("{}{}", "<a>".repeat(depth), "</a>".repeat(depth));
        with_line(PANDA_URDF, k, &nest).into_bytes()
    });
    let entities = any::<usize>().prop_map(|k| {
        let dtd = "<!DOCTYPE robot [<!ENTITY a \"aaaaaaaaaa\"><!ENTITY b \"&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;\"><!ENTITY c \"&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;\"><!ENTITY d \"&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;\">]>";
        let text = PANDA_URDF.replacen("<robot", &format!("{dtd}\n<robot"), 1);
        with_line(&text, k, "<link name=\"&d;\"/>").into_bytes()
    });
    let long_attr = (log_size(2, 6), any::<usize>()).prop_map(|(len, k)| {
        with_line(
            PANDA_URDF,
            k,
            &format!("<link name=\"{}\"/>", "n".repeat(len)),
        )
        .into_bytes()
    });
    let bytes = proptest::collection::vec(byte_edit(), 1..4)
        .prop_map(|edits| apply_bytes(PANDA_URDF.as_bytes().to_vec(), &edits));
    prop_oneof![2 => bytes, 2 => line_edit, 2 => number, 1 => deep, 1 => entities, 1 => long_attr]
}

/// The URDF model, naming `u.urdf` (and sometimes damaged itself).
fn urdf_model() -> impl Strategy<Value = String> {
    let model = PANDA_URDF_MODEL.replacen("file = \"panda.urdf\"", "file = \"u.urdf\"", 1);
    prop_oneof![
        9 => Just(model.clone()),
        1 => (any::<usize>(), expression()).prop_map(move |(k, e)| with_expression(&model, k, &e)),
    ]
}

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

#[test]
fn enormous_shapes_do_not_panic() {
    fuzz("enormous_shapes", 60, enormous_shape(), |t| no_panic(&t));
}

#[test]
fn long_identifiers_do_not_panic() {
    fuzz("long_identifiers", 80, long_identifier(), |t| no_panic(&t));
}

#[test]
fn long_files_do_not_panic() {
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

/// Fixed enormous inputs, once each: refused quickly, with bounded memory.
#[test]
fn enormous_inputs_fail_fast() {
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
        assert!(took < Duration::from_secs(5), "{name} took {took:?}");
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
