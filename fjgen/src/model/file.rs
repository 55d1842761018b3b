//! The model file as serde reads it: the TOML schema, unvalidated, with a
//! byte span on every value that a later check might point at, and the
//! conversion of TOML and serde errors into [`ModelError`]s.
//!
//! Shapes, expressions and values are checked by the validation
//! (`model::validate`); this file only knows the schema.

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
    /// `[presets.NAME]`: other gain sets, chosen by name (`--gains NAME`).
    #[serde(default)]
    pub presets: Option<Spanned<std::collections::BTreeMap<String, Spanned<RawGains>>>>,
    #[serde(default)]
    pub limits: Option<Spanned<RawLimits>>,
    pub scenario: Spanned<RawScenario>,
    #[serde(default)]
    pub options: Option<Spanned<RawOptions>>,
}

/// `[options]`: generator choices for this model.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [options] table")]
pub struct RawOptions {
    /// Emit the explicit n×n partials of α1 and α2 (default: when small).
    #[serde(default)]
    pub explicit_partials: Option<Spanned<bool>>,
    /// `"recursive"` (default for chains) or `"lagrangian"`.
    #[serde(default)]
    pub formulation: Option<Spanned<String>>,
}

/// `[parameters]`: name → number or constant expression, in file order.
#[derive(Debug, Default)]
pub struct RawParameters(pub Vec<(Spanned<String>, Spanned<RawEntry>)>);

impl<'de> Deserialize<'de> for RawParameters {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawParameters;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a table of named numbers or expressions, e.g. `a1 = 3.31` or `I1 = \"m1*L1^2/12\"`",
                )
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    let value = map.next_value::<Spanned<RawEntry>>()?;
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
    #[serde(default)]
    pub inertia: Option<RawMatrix>,
    #[serde(default)]
    pub gravity: Option<RawVector>,
    /// A DH table instead of `inertia` and `gravity`.
    #[serde(default)]
    pub chain: Option<Spanned<RawChain>>,
    /// A URDF file instead of `inertia` and `gravity`.
    #[serde(default)]
    pub urdf: Option<Spanned<RawUrdf>>,
    #[serde(default)]
    pub coriolis: Option<RawMatrix>,
    pub stiffness: RawVector,
    pub actuator_inertia: RawVector,
    pub actuator_damping: RawVector,
}

/// `[dynamics.chain]`: a serial chain of revolute joints as a DH table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics.chain] table")]
pub struct RawChain {
    /// `"standard"` or `"modified"`.
    pub convention: Spanned<String>,
    /// Gravitational acceleration in the base frame, 3 entries (m/s²).
    pub gravity: RawVector,
    /// One per joint, base to tip.
    pub links: Spanned<Vec<Spanned<RawLink>>>,
}

/// One row of the DH table with the link's inertial data.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a link table (a, alpha, d, theta, mass, com, inertia)"
)]
pub struct RawLink {
    pub a: Spanned<RawEntry>,
    pub alpha: Spanned<RawEntry>,
    pub d: Spanned<RawEntry>,
    #[serde(default)]
    pub theta: Option<Spanned<RawEntry>>,
    pub mass: Spanned<RawEntry>,
    /// Centre of mass in the link frame, 3 entries (m).
    pub com: RawVector,
    pub inertia: Spanned<RawInertiaTensor>,
}

/// An inertia tensor about the centre of mass, in the link frame (kg m²).
/// `xx` and `yy` may be left out together when the chain is planar (every
/// joint axis parallel): then only `zz` enters D(q) (checked in validation).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "an inertia table { xx, yy, zz, xy, xz, yz }"
)]
pub struct RawInertiaTensor {
    #[serde(default)]
    pub xx: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub yy: Option<Spanned<RawEntry>>,
    pub zz: Spanned<RawEntry>,
    #[serde(default)]
    pub xy: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub xz: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub yz: Option<Spanned<RawEntry>>,
}

/// `[dynamics.urdf]`: the rigid part from a URDF file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics.urdf] table")]
pub struct RawUrdf {
    /// Path of the URDF file, relative to the model file.
    pub file: Spanned<String>,
    /// The link the chain starts from (default: the URDF's root link).
    #[serde(default)]
    pub base: Option<Spanned<String>>,
    /// The last link of the chain (default: the only leaf below `base`).
    #[serde(default)]
    pub tip: Option<Spanned<String>>,
    /// Gravitational acceleration in the base link's frame, 3 entries (m/s²).
    pub gravity: RawVector,
    /// Positions at which movable joints off the chain are locked:
    /// joint name → value (rad, or m for a prismatic joint).
    #[serde(default)]
    pub locked: Option<Spanned<RawNamedEntries>>,
}

/// A table of name → number or constant expression, in file order.
#[derive(Debug, Default)]
pub struct RawNamedEntries(pub Vec<(Spanned<String>, Spanned<RawEntry>)>);

impl<'de> Deserialize<'de> for RawNamedEntries {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawNamedEntries;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table of joint names and values, e.g. `{ finger_joint = 0.04 }`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    let value = map.next_value::<Spanned<RawEntry>>()?;
                    out.push((key, value));
                }
                out.sort_by_key(|(k, _)| k.span().start);
                Ok(RawNamedEntries(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// `[gains]`: the paper's design constants.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [gains] table")]
pub struct RawGains {
    pub lambda1: Spanned<RawGain>,
    pub kd: Spanned<RawGain>,
    pub l1: Spanned<RawGain>,
    pub k1: Spanned<RawGain>,
    pub k2: Spanned<RawGain>,
    pub l2: Spanned<RawGain>,
}

/// One gain as written: a number (the same on every joint) or an array
/// with one number per joint.
#[derive(Debug, Clone, PartialEq)]
pub enum RawGain {
    One(f64),
    PerJoint(Vec<Spanned<f64>>),
}

impl<'de> Deserialize<'de> for RawGain {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawGain;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number (every joint) or an array of numbers (one per joint)")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawGain, E> {
                Ok(RawGain::One(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawGain, E> {
                Ok(RawGain::One(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawGain, E> {
                Ok(RawGain::One(v))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<RawGain, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element::<Spanned<f64>>()? {
                    out.push(v);
                }
                Ok(RawGain::PerJoint(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[limits]`: joint position limits (`lower` and `upper`, together) and
/// actuator torque limits (`torque`, symmetric: |u_i| ≤ torque_i).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [limits] table")]
pub struct RawLimits {
    #[serde(default)]
    pub lower: Option<RawVector>,
    #[serde(default)]
    pub upper: Option<RawVector>,
    #[serde(default)]
    pub torque: Option<RawVector>,
}

/// `[scenario]`: the default simulation. Every number may be a constant
/// expression (of `pi` and the parameters).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [scenario] table")]
pub struct RawScenario {
    pub duration: Spanned<RawEntry>,
    pub q1: RawVector,
    #[serde(default)]
    pub dq1: Option<RawVector>,
    pub x1: RawVector,
    #[serde(default)]
    pub x2: Option<RawVector>,
    pub reference: Spanned<Vec<Spanned<RawReference>>>,
}

/// One entry of `scenario.reference`: every field any kind may have; which
/// ones belong to which kind is checked during validation, so each misplaced
/// field can be pointed at. Values are numbers or constant expressions.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a reference table, e.g. { kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 }"
)]
pub struct RawReference {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub value: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub amplitude: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub omega: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub phase: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub offset: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub from: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub to: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub start: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub duration: Option<Spanned<RawEntry>>,
}

impl RawReference {
    /// The fields that are present, by name, in file order.
    pub fn present_fields(&self) -> Vec<(&'static str, &Spanned<RawEntry>)> {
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

/// Reads the file. The first TOML syntax error (by position) is reported (the parser's
/// recovery after an unclosed string or array produces a cascade of
/// spurious errors); a schema error (missing or unknown field, wrong type)
/// stops at the first one, as serde does.
pub fn read(file: &str, source: &Arc<str>) -> Result<RawModel, Vec<ModelError>> {
    // Size (bounds the parser's memory) and control characters first.
    super::diag::check_source(file, source).map_err(|e| e.0)?;
    let (_, syntax) = toml::de::DeTable::parse_recoverable(source);
    if let Some(first) = syntax
        .iter()
        .min_by_key(|e| e.span().map_or(0, |s| s.start))
    {
        let mut e = toml_error(file, source, first, true);
        if syntax.len() > 1 {
            e.notes.push(
                "later syntax errors are not shown: they often follow from this one".to_owned(),
            );
        }
        return Err(vec![e]);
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
        "presets",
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
    &fjcore::GAIN_NAMES,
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
    let mut label;
    let mut help = None;
    let mut notes = Vec::new();
    let mut span = span;
    let mut secondary: Vec<(super::diag::FileSpan, String)> = Vec::new();

    if syntax {
        // toml_parser messages: "invalid ..." / "extra ..." / "expected ...";
        // the first line is the headline.
        let mut lines = raw.lines();
        let head = lines.next().unwrap_or("invalid TOML").to_owned();
        message = format!("TOML syntax: {head}");
        label = head.clone();
        notes.extend(
            lines
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(String::from),
        );
        // Keep the caret on one line: a span running into the next line
        // renders as a confusing multi-line box.
        if let Some(nl) = source.get(span.clone()).and_then(|t| t.find('\n')) {
            span = span.start..span.start + nl;
        }
        let line_end = source[span.start.min(source.len())..]
            .find('\n')
            .map_or(source.len(), |i| span.start + i);
        let rest_of_line = source.get(span.start..line_end).unwrap_or("").trim();
        if head.starts_with("duplicate key") {
            let key = source
                .get(span.clone())
                .unwrap_or("")
                .trim()
                .trim_matches(['"', '\'']);
            message = format!("TOML syntax: duplicate key `{key}`");
            label = format!("`{key}` is already set in this table");
            if let Some(first) = first_definition(source, span.start, key) {
                secondary.push((first, "first set here".to_owned()));
            }
            help = Some("a key may appear only once per table: remove one of the two".to_owned());
        } else if head.starts_with("string values must be quoted")
            && (rest_of_line.is_empty() || rest_of_line.starts_with('#'))
            && source[..span.start].trim_end().ends_with('=')
        {
            message = "TOML syntax: missing value after `=`".to_owned();
            label = "expected a value here".to_owned();
            help = Some(
                "give a number (`0.16`), an expression string (`\"a1*cos(q2)\"`) or an array (`[1.0, 2.0]`)"
                    .to_owned(),
            );
            notes.clear();
        } else if head.starts_with("string values must be quoted") {
            help = Some("quote it: expressions are TOML strings, e.g. `\"a1*cos(q2)\"`".to_owned());
        } else if head.starts_with("invalid basic string")
            || head.starts_with("invalid literal string")
        {
            message = "TOML syntax: unterminated string".to_owned();
            label = "the string is still open at the end of this line".to_owned();
            if let Some(open) = unclosed_quote(source, span.start) {
                secondary.push((
                    span.clone(),
                    "the line ends without a closing quote".to_owned(),
                ));
                span = open..open + 1;
                label = "this string is never closed".to_owned();
            }
            help = Some(
                "close the string on the same line (`\"\"\"...\"\"\"` spans several lines)"
                    .to_owned(),
            );
        } else if head.starts_with("missing comma between array elements")
            && starts_line(source, span.start)
            && looks_like_key_or_table(rest_of_line)
        {
            message = "TOML syntax: unclosed array (missing `]`)".to_owned();
            label = "a new key or table inside an array".to_owned();
            if let Some(prev) = previous_nonblank_line(source, span.start) {
                secondary.push((prev, "the array is still open after this line".to_owned()));
            }
            help = Some("close the array with `]`".to_owned());
        }
        if span.is_empty() && span.start < source.len() && source.as_bytes()[span.start] != b'\n' {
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
    for (span, message) in secondary {
        err = err.with_secondary(span, message);
    }
    err
}

/// The byte offset of the quote opening a string still open at the end of
/// the line that contains `at` (comments and closed strings skipped).
fn unclosed_quote(source: &str, at: usize) -> Option<usize> {
    let before = source.get(..at)?;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let end = source[start..]
        .find('\n')
        .map_or(source.len(), |i| start + i);
    let mut open: Option<(usize, char)> = None;
    let mut escaped = false;
    for (i, c) in source[start..end].char_indices() {
        match open {
            None if c == '#' => break,
            None if c == '"' || c == '\'' => open = Some((start + i, c)),
            None => {}
            Some((_, '"')) if escaped => escaped = false,
            Some((_, '"')) if c == '\\' => escaped = true,
            Some((_, q)) if c == q => open = None,
            Some(_) => {}
        }
    }
    open.map(|(i, _)| i)
}

/// True if only whitespace precedes byte `at` on its line.
fn starts_line(source: &str, at: usize) -> bool {
    let before = source.get(..at).unwrap_or("");
    before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .trim()
        .is_empty()
}

/// `key = ...`, `"key" = ...` or `[table]`: a line that cannot be inside an array.
fn looks_like_key_or_table(line: &str) -> bool {
    line.starts_with('[') && !line.starts_with("[\"") && !line.starts_with("['")
        || line.split_once('=').is_some_and(|(k, _)| {
            let k = k.trim();
            !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\''))
        })
}

/// The trimmed text of the last non-blank line before the line of `at`.
fn previous_nonblank_line(source: &str, at: usize) -> Option<super::diag::FileSpan> {
    let before = source.get(..at)?;
    let mut end = before.rfind('\n')?;
    loop {
        let start = before[..end].rfind('\n').map_or(0, |i| i + 1);
        let line = &before[start..end];
        let trimmed = line.trim();
        if !trimmed.is_empty() && !trimmed.starts_with('#') {
            let lead = line.len() - line.trim_start().len();
            return Some(start + lead..start + lead + trimmed.len());
        }
        if start == 0 {
            return None;
        }
        end = start - 1;
    }
}

/// Where `key` was first set in the table that contains byte `at`: the
/// nearest earlier line of the form `key = ...` after the table's header.
fn first_definition(source: &str, at: usize, key: &str) -> Option<super::diag::FileSpan> {
    if key.is_empty() {
        return None;
    }
    let before = source.get(..at)?;
    let mut found = None;
    let mut offset = 0;
    for line in before.split_inclusive('\n') {
        let trimmed = line.trim_start();
        let lead = line.len() - trimmed.len();
        if trimmed.starts_with('[') {
            found = None;
        } else if let Some((k, _)) = trimmed.split_once('=') {
            let k = k.trim_end();
            if k.trim_matches(['"', '\'']) == key && found.is_none() {
                found = Some(offset + lead..offset + lead + k.len());
            }
        }
        offset += line.len();
    }
    found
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
