//! `fj tune --write`: the tuned gains into the model file's `[gains]`,
//! every other line, comment and blank kept as it was (toml_edit).

use std::path::Path;

use fjcore::GAIN_NAMES;
use toml_edit::{Array, DocumentMut, Item, Table, Value};

use crate::Gains;

/// Why the model file could not be updated.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Reading or writing the file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not TOML (the model loader would have said so first).
    #[error("{path}: not a TOML document: {source}")]
    Parse {
        /// The file.
        path: String,
        /// Why.
        source: Box<toml_edit::TomlError>,
    },
    /// `gains` is not a table.
    #[error("{0}: `gains` is not a table")]
    NotATable(String),
}

fn value(values: &[f64]) -> Value {
    match values.split_first() {
        Some((first, rest)) if rest.iter().all(|v| v == first) => Value::from(*first),
        _ => Value::Array(values.iter().copied().collect::<Array>()),
    }
}

/// `source` (a model file's text) with its `[gains]` set to `gains` and
/// `comment` (one line, without `#`) above the table header in place of
/// the comment on the header's line, if any. Keys already there keep their
/// place and any comment after them; a missing `[gains]` is added at the end.
///
/// # Errors
/// Text that is not TOML, or a `gains` that is not a table.
pub fn with_gains(
    source: &str,
    gains: &Gains,
    comment: &str,
    path: &str,
) -> Result<String, WriteError> {
    let mut doc = parse(source, path)?;
    if !doc.contains_key("gains") {
        doc.insert("gains", Item::Table(Table::new()));
    }
    let table = doc
        .get_mut("gains")
        .and_then(Item::as_table_mut)
        .ok_or_else(|| WriteError::NotATable(path.to_string()))?;
    for name in GAIN_NAMES {
        let Some(v) = gains.get(name) else { continue };
        set(table, name, value(v));
    }
    mark(table, "# fj tune", comment);
    table.decor_mut().set_suffix("");
    Ok(doc.to_string())
}

/// `source` parsed for editing.
pub(crate) fn parse(source: &str, path: &str) -> Result<DocumentMut, WriteError> {
    source.parse().map_err(|e| WriteError::Parse {
        path: path.to_string(),
        source: Box::new(e),
    })
}

/// Sets `key` in `table` to `new` in place: the key keeps its position and
/// the comments above it, the value the comment after it.
pub(crate) fn set(table: &mut Table, key: &str, mut new: Value) {
    match table.get_mut(key) {
        Some(item) => {
            if let Some(old) = item.as_value() {
                *new.decor_mut() = old.decor().clone();
            }
            *item = Item::Value(new);
        }
        None => {
            table.insert(key, Item::Value(new));
        }
    }
}

/// Puts `# comment` on the line above `table`'s header in place of an
/// earlier comment of the same tool (lines starting with `marker`), every
/// other comment above it kept; a blank line before it unless the table
/// starts the file.
pub(crate) fn mark(table: &mut Table, marker: &str, comment: &str) {
    let decor = table.decor_mut();
    let prefix = decor
        .prefix()
        .and_then(|p| p.as_str())
        .unwrap_or("")
        .to_string();
    let kept: String = prefix
        .lines()
        .filter(|l| !l.trim_start().starts_with(marker))
        .map(|l| format!("{l}\n"))
        .collect();
    let kept = if kept.is_empty() && !prefix.is_empty() {
        "\n".to_string()
    } else {
        kept
    };
    decor.set_prefix(format!("{kept}# {comment}\n"));
}

/// Rewrites the file at `path` as `edit` returns it from its text and
/// the name to show in errors.
pub(crate) fn rewrite(
    path: &Path,
    edit: impl FnOnce(&str, &str) -> Result<String, WriteError>,
) -> Result<(), WriteError> {
    let shown = path.display().to_string();
    let io = |source| WriteError::Io {
        path: shown.clone(),
        source,
    };
    let source = std::fs::read_to_string(path).map_err(io)?;
    let text = edit(&source, &shown)?;
    std::fs::write(path, text).map_err(io)
}

/// Writes `gains` into the model file at `path` ([`with_gains`]).
///
/// # Errors
/// The file cannot be read, parsed or written.
pub fn write_gains(path: &Path, gains: &Gains, comment: &str) -> Result<(), WriteError> {
    rewrite(path, |source, shown| {
        with_gains(source, gains, comment, shown)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kd: Vec<f64>) -> Gains {
        let n = kd.len();
        Gains {
            lambda1: vec![9.0; n],
            kd,
            l1: vec![120.0; n],
            k1: vec![360.0; n],
            k2: vec![180.0; n],
            l2: vec![120.0; n],
        }
    }

    #[test]
    fn writes_the_gains_and_keeps_every_other_line() {
        let src = "# my arm\nname = \"a\"   # its name\n\n[gains]                # the paper's\nlambda1 = 1.0  # slow\n# about kd\nkd = 2.0\n\n[options]\n# keep me\nx = 1\n";
        let out = with_gains(
            src,
            &gains(vec![15.0, 2.5]),
            "fj tune --rate 1000: σ = 3",
            "m.toml",
        )
        .unwrap();
        assert!(
            out.starts_with("# my arm\nname = \"a\"   # its name\n"),
            "{out}"
        );
        assert!(
            out.contains("\n# fj tune --rate 1000: σ = 3\n[gains]\n"),
            "{out}"
        );
        assert!(out.contains("lambda1 = 9.0  # slow\n"), "{out}");
        assert!(out.contains("# about kd\nkd = [15.0, 2.5]\n"), "{out}");
        assert!(out.contains("l2 = 120.0\n"), "{out}");
        assert!(out.contains("[options]\n# keep me\nx = 1\n"), "{out}");
        assert!(!out.contains("the paper's"), "{out}");
        // Writing again replaces the tune comment instead of stacking them.
        let again = with_gains(&out, &gains(vec![1.0, 1.0]), "fj tune again", "m.toml").unwrap();
        assert_eq!(again.matches("# fj tune").count(), 1, "{again}");
        assert!(again.contains("kd = 1.0\n"), "{again}");
    }

    #[test]
    fn adds_a_missing_gains_table_and_refuses_a_non_table() {
        let out = with_gains("name = \"a\"\n", &gains(vec![1.0]), "fj tune", "m.toml").unwrap();
        assert!(out.contains("[gains]\nlambda1 = 9.0\n"), "{out}");
        let err = with_gains("gains = 3\n", &gains(vec![1.0]), "fj tune", "m.toml").unwrap_err();
        assert!(matches!(err, WriteError::NotATable(_)), "{err}");
        let err = with_gains("gains = [", &gains(vec![1.0]), "fj tune", "m.toml").unwrap_err();
        assert!(
            err.to_string().starts_with("m.toml: not a TOML document"),
            "{err}"
        );
    }
}
