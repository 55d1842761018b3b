//! The model file as serde reads it: the TOML schema, unvalidated, with a
//! byte span on every value that a later check might point at, and the
//! conversion of TOML and serde errors into [`ModelError`]s.
//!
//! Shapes, expressions and values are checked in [`super::validate`]; this
//! file only knows the schema.

use core::fmt;
use std::sync::Arc;

use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use toml::Spanned;

use super::diag::{ModelError, closest};

/// A matrix as written: an array of rows.
pub type RawMatrix = Spanned<Vec<Spanned<Vec<Spanned<RawEntry>>>>>;
/// A vector of expressions (or numbers), one per joint.
pub type RawVector = Spanned<Vec<Spanned<RawEntry>>>;
/// A vector of plain numbers, one per joint.
pub type RawNumbers = Spanned<Vec<Spanned<f64>>>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a model file (a TOML table)")]
pub struct RawModel {
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: Option<Spanned<String>>,
    pub joints: Spanned<i64>,
    #[serde(default)]
    pub parameters: Option<Spanned<RawParameters>>,
    pub dynamics: Spanned<RawDynamics>,
    pub gains: Spanned<RawGains>,
    #[serde(default)]
    pub limits: Option<Spanned<RawLimits>>,
    pub scenario: Spanned<RawScenario>,
}

/// `[parameters]`: name → number, in file order.
#[derive(Debug, Default)]
pub struct RawParameters(pub Vec<(Spanned<String>, Spanned<f64>)>);

impl<'de> Deserialize<'de> for RawParameters {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawParameters;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table of named numbers, e.g. `a1 = 3.31`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    let value = map.next_value::<Spanned<f64>>()?;
                    out.push((key, value));
                }
                // toml hands keys over sorted by name; restore file order.
                out.sort_by_key(|(k, _)| k.span().start);
                Ok(RawParameters(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// `[dynamics]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics] table")]
pub struct RawDynamics {
    pub inertia: RawMatrix,
    pub gravity: RawVector,
    #[serde(default)]
    pub coriolis: Option<RawMatrix>,
    pub stiffness: RawVector,
    pub actuator_inertia: RawVector,
    pub actuator_damping: RawVector,
}

/// `[gains]`: the paper's design constants.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [gains] table")]
pub struct RawGains {
    pub lambda1: Spanned<f64>,
    pub kd: Spanned<f64>,
    pub l1: Spanned<f64>,
    pub k1: Spanned<f64>,
    pub k2: Spanned<f64>,
    pub l2: Spanned<f64>,
}

/// `[limits]`: joint position limits.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [limits] table")]
pub struct RawLimits {
    pub lower: RawVector,
    pub upper: RawVector,
}

/// `[scenario]`: the default simulation.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [scenario] table")]
pub struct RawScenario {
    pub duration: Spanned<f64>,
    pub q1: RawNumbers,
    #[serde(default)]
    pub dq1: Option<RawNumbers>,
    pub x1: RawNumbers,
    #[serde(default)]
    pub x2: Option<RawNumbers>,
    pub reference: Spanned<Vec<Spanned<RawReference>>>,
}

/// One entry of `scenario.reference`: every field any kind may have; which
/// ones belong to which kind is checked during validation, so each misplaced
/// field can be pointed at.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a reference table, e.g. { kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 }"
)]
pub struct RawReference {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub value: Option<Spanned<f64>>,
    #[serde(default)]
    pub amplitude: Option<Spanned<f64>>,
    #[serde(default)]
    pub omega: Option<Spanned<f64>>,
    #[serde(default)]
    pub phase: Option<Spanned<f64>>,
    #[serde(default)]
    pub offset: Option<Spanned<f64>>,
    #[serde(default)]
    pub from: Option<Spanned<f64>>,
    #[serde(default)]
    pub to: Option<Spanned<f64>>,
    #[serde(default)]
    pub start: Option<Spanned<f64>>,
    #[serde(default)]
    pub duration: Option<Spanned<f64>>,
}

impl RawReference {
    /// The fields that are present, by name, in file order.
    pub fn present_fields(&self) -> Vec<(&'static str, &Spanned<f64>)> {
        let all = [
            ("value", &self.value),
            ("amplitude", &self.amplitude),
            ("omega", &self.omega),
            ("phase", &self.phase),
            ("offset", &self.offset),
            ("from", &self.from),
            ("to", &self.to),
            ("start", &self.start),
            ("duration", &self.duration),
        ];
        let mut out: Vec<_> = all
            .into_iter()
            .filter_map(|(name, v)| v.as_ref().map(|v| (name, v)))
            .collect();
        out.sort_by_key(|(_, v)| v.span().start);
        out
    }
}

/// An entry of an expression vector or matrix: a string holding an
/// expression, or a plain number.
#[derive(Debug, Clone, PartialEq)]
pub enum RawEntry {
    Text(String),
    Number(f64),
}

impl<'de> Deserialize<'de> for RawEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = RawEntry;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an expression string (e.g. \"a1*cos(q2)\") or a number")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawEntry, E> {
                Ok(RawEntry::Text(v.to_owned()))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<RawEntry, E> {
                Ok(RawEntry::Text(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Reads the file. All TOML syntax errors are reported; a schema error
/// (missing or unknown field, wrong type) stops at the first one, as serde
/// does.
pub fn read(file: &str, source: &Arc<str>) -> Result<RawModel, Vec<ModelError>> {
    let (_, syntax) = toml::de::DeTable::parse_recoverable(source);
    if !syntax.is_empty() {
        return Err(syntax
            .iter()
            .map(|e| toml_error(file, source, e, true))
            .collect());
    }
    toml::from_str::<RawModel>(source).map_err(|e| vec![toml_error(file, source, &e, false)])
}

/// Field names per table, for "did you mean" and for pointing at a table
/// when a field is missing.
const TABLE_FIELDS: &[&[&str]] = &[
    &[
        "name",
        "description",
        "joints",
        "parameters",
        "dynamics",
        "gains",
        "limits",
        "scenario",
    ],
    &[
        "inertia",
        "gravity",
        "coriolis",
        "stiffness",
        "actuator_inertia",
        "actuator_damping",
    ],
    &["lambda1", "kd", "l1", "k1", "k2", "l2"],
    &["lower", "upper"],
    &["duration", "q1", "dq1", "x1", "x2", "reference"],
    &[
        "kind",
        "value",
        "amplitude",
        "omega",
        "phase",
        "offset",
        "from",
        "to",
        "start",
        "duration",
    ],
];

fn toml_error(file: &str, source: &Arc<str>, e: &toml::de::Error, syntax: bool) -> ModelError {
    let raw = e.message().trim().to_owned();
    let span = e.span().unwrap_or(0..0);
    let mut message = tidy_serde_message(&raw);
    let label;
    let mut help = None;
    let mut notes = Vec::new();
    let mut span = span;

    if syntax {
        // toml_parser messages: "invalid ..." / "extra ..." / "expected ...";
        // the first line is the headline.
        let mut lines = raw.lines();
        let head = lines.next().unwrap_or("invalid TOML").to_owned();
        message = format!("TOML syntax: {head}");
        label = head;
        notes.extend(
            lines
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(String::from),
        );
        if span.is_empty() && span.start < source.len() {
            span = span.start..next_char_boundary(source, span.start);
        }
    } else if let Some(field) = backticked(&raw, 0).filter(|_| raw.starts_with("unknown field")) {
        let candidates: Vec<&str> = (1..).map_while(|i| backticked(&raw, i)).collect();
        message = format!("unknown field `{field}`");
        label = "not a field here".to_owned();
        if candidates.is_empty() {
            notes.push("this table has no fields".to_owned());
        } else {
            help =
                closest(field, candidates.iter().copied()).map(|c| format!("did you mean `{c}`?"));
            notes.push(format!(
                "expected one of {}",
                candidates
                    .iter()
                    .map(|c| format!("`{c}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    } else if let Some(field) = backticked(&raw, 0).filter(|_| raw.starts_with("missing field")) {
        message = format!("missing field `{field}`");
        let top = TABLE_FIELDS[0].contains(&field);
        label = if top {
            format!("`{field}` is required")
        } else {
            format!("`{field}` is required in this table")
        };
        // The span is the whole table; point at its header line instead.
        let text = source.get(span.clone()).unwrap_or("");
        let first_line = text.find('\n').unwrap_or(text.len());
        if first_line > 0 {
            span = span.start..span.start + first_line;
        } else {
            span = span.start..span.start;
        }
        if top {
            help = Some(match field {
                "name" => "add `name = \"my_arm\"` at the top of the file".to_owned(),
                "joints" => "add `joints = <number of joints>` at the top of the file".to_owned(),
                _ => format!("add a `[{field}]` table"),
            });
            // The document's span is the whole file: point at its start.
            span = 0..0;
        }
        notes.push("see docs/model-format.md for the fields of each table".to_owned());
    } else if let Some(rest) = message.strip_prefix("invalid type: ") {
        // "invalid type: string \"two\", expected an integer"
        let (found, expected) = rest
            .split_once(", expected ")
            .unwrap_or((rest, "another type"));
        label = format!("expected {expected}, found {found}");
        message = match key_before(source, span.start) {
            Some(key) => format!("wrong type for `{key}`"),
            None => "wrong type".to_owned(),
        };
    } else if let Some(rest) = message.strip_prefix("invalid value: ") {
        let (found, expected) = rest
            .split_once(", expected ")
            .unwrap_or((rest, "another value"));
        label = format!("expected {expected}, found {found}");
        message = match key_before(source, span.start) {
            Some(key) => format!("invalid value for `{key}`"),
            None => "invalid value".to_owned(),
        };
    } else {
        label = message.clone();
    }
    let mut err = ModelError::new(file, source.clone(), span, message, label);
    err.help = help;
    err.notes = notes;
    err
}

/// The key whose value starts at (or contains) byte `at`, when it is on the
/// same line: `x2 = [1.0, "1"]` → `x2`, `{ kind = 5 }` → `kind`.
fn key_before(source: &str, at: usize) -> Option<&str> {
    let prefix = source.get(..at)?;
    let line = &prefix[prefix.rfind('\n').map_or(0, |i| i + 1)..];
    let (left, _) = line.rsplit_once('=')?;
    let key = left.rsplit(['{', ',', '[']).next()?.trim();
    let ok = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\'' | ' '));
    ok.then_some(key)
}

fn next_char_boundary(s: &str, i: usize) -> usize {
    let mut j = i + 1;
    while j < s.len() && !s.is_char_boundary(j) {
        j += 1;
    }
    j.min(s.len())
}

/// The `i`-th backticked word of a serde message.
fn backticked(msg: &str, i: usize) -> Option<&str> {
    msg.split('`').nth(2 * i + 1)
}

/// serde speaks Rust; the reader of a model file speaks TOML.
fn tidy_serde_message(msg: &str) -> String {
    let mut m = msg.to_owned();
    for (from, to) in [
        ("expected f64", "expected a number"),
        ("expected i64", "expected an integer"),
        ("expected a sequence", "expected an array"),
        ("expected a map", "expected a table"),
        ("invalid type: sequence", "invalid type: array"),
        ("invalid type: map", "invalid type: table"),
        ("invalid type: floating point", "invalid type: float"),
    ] {
        m = m.replace(from, to);
    }
    m
}
