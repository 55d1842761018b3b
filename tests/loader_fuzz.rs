//! Check 4 of the model-file issue: no input makes the pipeline panic.
//!
//! Three generators feed the full [`Pipeline::from_str`] (file checks,
//! lowering, physical checks and, for inputs that pass, the law):
//! arbitrary strings, structurally generated TOML documents built from the
//! format's field names with random values (expression strings from a small
//! grammar with garbage mixed in), and mutations of the shipped models.
//! Every call runs inside `catch_unwind`; an `Err` must render, starting
//! with `error:`.

use std::panic::{AssertUnwindSafe, catch_unwind};

use fjgen::generate::Pipeline;
use proptest::prelude::*;
use proptest::sample::select;

const TWO_LINK: &str = include_str!("../models/two_link.toml");
const ONE_LINK: &str = include_str!("../models/one_link.toml");

/// Runs the whole pipeline on `text`; fails the property on a panic or on a
/// report that does not render as expected.
fn no_panic(text: &str) -> Result<(), TestCaseError> {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        match Pipeline::from_str("fuzz/model.toml", text) {
            Ok(p) => {
                // The law was built; touch it so nothing is optimised away.
                let _ = p.control_outputs().len();
                None
            }
            Err(e) => Some(e.to_string()),
        }
    }));
    match outcome {
        Err(_) => Err(TestCaseError::fail(format!(
            "the pipeline panicked on:\n{text}"
        ))),
        Ok(Some(rendered)) => {
            prop_assert!(
                rendered.starts_with("error"),
                "report does not start with `error`:\n{rendered}\n--- for input:\n{text}"
            );
            Ok(())
        }
        Ok(None) => Ok(()),
    }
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

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        // Failures are reported with the input; no regression files in CI.
        failure_persistence: None,
        // Fixed seed: the same cases on every run (tests stay deterministic).
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0002 + u64::from(cases)),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn arbitrary_strings_do_not_panic(s in "\\PC{0,300}") {
        no_panic(&s)?;
    }
}

proptest! {
    #![proptest_config(config(600))]

    #[test]
    fn generated_documents_do_not_panic(doc in document()) {
        no_panic(&doc)?;
    }
}

proptest! {
    #![proptest_config(config(500))]

    #[test]
    fn mutated_two_link_does_not_panic(text in mutated(TWO_LINK)) {
        no_panic(&text)?;
    }

    #[test]
    fn mutated_one_link_does_not_panic(text in mutated(ONE_LINK)) {
        no_panic(&text)?;
    }
}

/// The generators reach every stage: some inputs pass all checks (and build
/// the law), some fail in the file checks, some in the physical checks.
#[test]
fn mutations_reach_every_stage() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;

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
