//! TOML and serde errors as [`ModelError`]s: the message in the model
//! file's words (serde speaks Rust), the span moved to where the mistake
//! is (an unclosed string's opening quote, a duplicate key's first
//! definition), and a suggestion for a misspelt field.

use std::sync::Arc;

use crate::model::diag::{ModelError, closest};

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
        "drive",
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
    &[
        "delay",
        "measurement_delay",
        "motor_coulomb",
        "link_coulomb",
        "link_viscous",
        "friction_velocity",
    ],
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

/// The [`ModelError`] of a TOML syntax error (`syntax`) or a schema error
/// (a missing, unknown or mistyped field) that serde reported: in the
/// model file's words, pointing at the place to fix, with a "did you mean"
/// where a field name is close to a known one.
pub(super) fn toml_error(
    file: &str,
    source: &Arc<str>,
    e: &toml::de::Error,
    syntax: bool,
) -> ModelError {
    let raw = e.message().trim().to_owned();
    let span = e.span().unwrap_or(0..0);
    let mut message = tidy_serde_message(&raw);
    let mut label;
    let mut help = None;
    let mut notes = Vec::new();
    let mut span = span;
    let mut secondary: Vec<(crate::model::diag::FileSpan, String)> = Vec::new();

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
fn previous_nonblank_line(source: &str, at: usize) -> Option<crate::model::diag::FileSpan> {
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
fn first_definition(source: &str, at: usize, key: &str) -> Option<crate::model::diag::FileSpan> {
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
