//! Generated text: expressions from a small grammar with garbage, and
//! TOML documents built from the format's field names.

use super::*;

// ---------------------------------------------------------------------------
// Expressions: a small grammar with random garbage.

pub(crate) const NAMES: &[&str] = &[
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

pub(crate) const GARBAGE: &[&str] = &[
    "×", "2a3", ")", "(", "**", "^", "+", "1e999", "1e", ".", "..", "", " ", "sin()", "cos(,)",
    "é", "\\", "q", "0x10", "1_000", "#", "'", "\"",
];

pub(crate) fn number() -> impl Strategy<Value = String> {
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
pub(crate) fn clean_expression() -> impl Strategy<Value = String> {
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

pub(crate) fn expression() -> impl Strategy<Value = String> {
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
pub(crate) fn toml_string(s: &str) -> String {
    format!("{s:?}")
}

/// A TOML number: finite or not, integer or float.
pub(crate) fn toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-1000.0f64..1000.0).prop_map(|x| format!("{x:?}")),
        1 => select(&["0", "-0.0", "1", "-1", "1e308", "1e-308", "2.5e-3", "nan", "inf", "-inf", "+nan", "7", "8"][..])
            .prop_map(str::to_owned),
    ]
}

/// An entry of an expression field: a number or an expression string.
pub(crate) fn entry() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => toml_number(),
        1 => expression().prop_map(|e| toml_string(&e)),
        2 => clean_expression().prop_map(|e| toml_string(&e)),
    ]
}

/// Mostly `n`, sometimes another small length.
pub(crate) fn len_near(n: usize) -> impl Strategy<Value = usize> {
    prop_oneof![9 => Just(n), 1 => 0..n + 2]
}

/// An array of about `n` items.
pub(crate) fn sized_array(item: BoxedStrategy<String>, n: usize) -> impl Strategy<Value = String> {
    len_near(n).prop_flat_map(move |len| array_of(item.clone(), len..len + 1))
}

/// A full or upper-triangle n×n matrix, sometimes misshapen.
pub(crate) fn sized_matrix(n: usize) -> impl Strategy<Value = String> {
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
pub(crate) fn scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => entry(),
        1 => select(&["true", "\"two\"", "1979-05-27", "''"][..]).prop_map(str::to_owned),
    ]
}

pub(crate) fn array_of<S: Strategy<Value = String>>(
    item: S,
    len: std::ops::Range<usize>,
) -> impl Strategy<Value = String> {
    proptest::collection::vec(item, len).prop_map(|v| format!("[{}]", v.join(", ")))
}

pub(crate) fn matrix() -> impl Strategy<Value = String> {
    proptest::collection::vec(array_of(entry(), 1..4), 0..4)
        .prop_map(|rows| format!("[{}]", rows.join(", ")))
}

pub(crate) const REFERENCE_KEYS: &[&str] = &[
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

pub(crate) fn reference() -> impl Strategy<Value = String> {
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
pub(crate) fn value_for(key: &'static str, n: usize) -> BoxedStrategy<String> {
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
pub(crate) const TABLES: &[(&str, &[&str])] = &[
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

pub(crate) fn table(index: usize, n: usize) -> impl Strategy<Value = String> {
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

pub(crate) fn document() -> impl Strategy<Value = String> {
    (1usize..3).prop_flat_map(document_for)
}

pub(crate) fn document_for(n: usize) -> impl Strategy<Value = String> {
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
