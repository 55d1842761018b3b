//! File-level errors: one [`ModelError`] per problem, rendered like rustc
//! (file:line:col, the source line, a caret under the span, a label, and
//! `= help:` / `= note:` lines) by codespan-reporting, without colour so the
//! text is deterministic and snapshot-friendly.

use core::fmt;
use core::ops::Range;
use std::sync::Arc;

use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, Config};

/// A byte range within the model file.
pub type FileSpan = Range<usize>;

/// At most this many errors are reported for one file.
pub const MAX_ERRORS: usize = 20;

/// A secondary label: another place in the file that explains the error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecondaryLabel {
    pub span: FileSpan,
    pub message: String,
}

/// One error in a model file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError {
    /// The file name as given to the loader (shown as `file:line:col`).
    pub file: String,
    /// The full text of the file (shared between all errors of one file).
    pub source: Arc<str>,
    /// Byte range in the file that the error points at.
    pub span: FileSpan,
    /// What is wrong (the headline).
    pub message: String,
    /// Text under the caret: what was found / what was expected.
    pub label: String,
    /// Further places in the file worth pointing at.
    pub secondary: Vec<SecondaryLabel>,
    /// A suggested fix, rendered as `= help: ...`.
    pub help: Option<String>,
    /// Extra explanations, each rendered as `= note: ...`.
    pub notes: Vec<String>,
}

impl ModelError {
    /// A new error with no secondary labels, help or notes.
    pub fn new(
        file: impl Into<String>,
        source: Arc<str>,
        span: FileSpan,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> Self {
        ModelError {
            file: file.into(),
            source,
            span,
            message: message.into(),
            label: label.into(),
            secondary: Vec::new(),
            help: None,
            notes: Vec::new(),
        }
    }

    /// Adds `= help: ...`.
    #[must_use]
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// Adds `= help: ...` if there is one.
    #[must_use]
    pub fn with_help_opt(mut self, help: Option<String>) -> Self {
        if help.is_some() {
            self.help = help;
        }
        self
    }

    /// Adds a `= note: ...` line.
    #[must_use]
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// Adds a secondary label at another place in the file.
    #[must_use]
    pub fn with_secondary(mut self, span: FileSpan, message: impl Into<String>) -> Self {
        self.secondary.push(SecondaryLabel {
            span,
            message: message.into(),
        });
        self
    }

    /// 1-based (line, column) of the start of the primary span; the column
    /// counts characters, as in the rendered `file:line:col`.
    pub fn location(&self) -> (usize, usize) {
        let start = clamp_span(&self.source, &self.span).start;
        let before = &self.source[..start];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        (line, col)
    }

    /// The source text under the primary span (empty if the span is empty).
    pub fn snippet(&self) -> &str {
        let span = clamp_span(&self.source, &self.span);
        &self.source[span]
    }

    fn diagnostic(&self) -> Diagnostic<()> {
        let mut labels = vec![
            Label::primary((), clamp_span(&self.source, &self.span)).with_message(&self.label),
        ];
        for s in &self.secondary {
            labels.push(
                Label::secondary((), clamp_span(&self.source, &s.span)).with_message(&s.message),
            );
        }
        let mut notes: Vec<String> = Vec::new();
        if let Some(help) = &self.help {
            notes.push(format!("help: {help}"));
        }
        for n in &self.notes {
            notes.push(format!("note: {n}"));
        }
        Diagnostic::error()
            .with_message(&self.message)
            .with_labels(labels)
            .with_notes(notes)
    }
}

/// Keeps a span inside the text and on character boundaries, so rendering
/// never fails whatever span a caller passes.
fn clamp_span(text: &str, span: &FileSpan) -> FileSpan {
    let fix = |mut i: usize| {
        i = i.min(text.len());
        while !text.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let start = fix(span.start);
    let end = fix(span.end.max(span.start)).max(start);
    start..end
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = SimpleFile::new(self.file.as_str(), &*self.source);
        match term::emit_into_string(&Config::default(), &file, &self.diagnostic()) {
            Ok(text) => f.write_str(text.trim_end_matches('\n')),
            // Cannot happen with a clamped span; fall back to a one-liner.
            Err(_) => {
                let (line, col) = self.location();
                write!(
                    f,
                    "error: {}\n  --> {}:{line}:{col}",
                    self.message, self.file
                )
            }
        }
    }
}

impl std::error::Error for ModelError {}

/// All errors found in one model file, sorted by position (at most
/// [`MAX_ERRORS`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelErrors(pub Vec<ModelError>);

impl ModelErrors {
    /// Sorts by position, drops exact duplicates and caps at [`MAX_ERRORS`].
    pub fn new(mut errors: Vec<ModelError>) -> Self {
        errors.sort_by_key(|e| (e.span.start, e.span.end));
        errors.dedup_by(|a, b| a.span == b.span && a.message == b.message);
        errors.truncate(MAX_ERRORS);
        ModelErrors(errors)
    }

    pub fn iter(&self) -> core::slice::Iter<'_, ModelError> {
        self.0.iter()
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The first error (by position), if any.
    pub fn first(&self) -> Option<&ModelError> {
        self.0.first()
    }
}

impl From<ModelError> for ModelErrors {
    fn from(e: ModelError) -> Self {
        ModelErrors(vec![e])
    }
}

impl<'a> IntoIterator for &'a ModelErrors {
    type Item = &'a ModelError;
    type IntoIter = core::slice::Iter<'a, ModelError>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl fmt::Display for ModelErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("\n\n")?;
            }
            write!(f, "{e}")?;
        }
        if self.0.len() > 1 {
            write!(f, "\n\nerror: {} errors in model file", self.0.len())?;
        }
        Ok(())
    }
}

impl std::error::Error for ModelErrors {}

/// The closest candidate to `word` by Jaro–Winkler similarity, if it is
/// close enough to be a plausible typo.
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    // Ties (a6 against a1..a5) go to the nearest characters (a5).
    let byte_gap = |a: &str, b: &str| -> u32 {
        a.bytes()
            .zip(b.bytes())
            .map(|(x, y)| u32::from(x.abs_diff(y)))
            .sum()
    };
    let mut best: Option<(&str, f64, u32)> = None;
    for c in candidates {
        if c == word {
            continue;
        }
        let score = strsim::jaro_winkler(word, c);
        // Optimal string alignment: a swap of two neighbours (`mlg` for
        // `mgl`) counts as one edit.
        let lev = strsim::osa_distance(word, c);
        let plausible =
            score >= 0.8 || (lev <= 1 && word.len() > 1) || (lev <= 2 && word.len() > 4);
        let gap = byte_gap(word, c);
        if plausible && best.is_none_or(|(_, s, g)| score > s || (score == s && gap < g)) {
            best = Some((c, score, gap));
        }
    }
    best.map(|(c, ..)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(src: &str, span: FileSpan) -> ModelError {
        ModelError::new("m.toml", Arc::from(src), span, "bad thing", "here")
    }

    #[test]
    fn location_is_one_based_chars() {
        let e = err("a = 1\nbé = \"x\"\n", 12..15);
        assert_eq!(e.location(), (2, 6));
        assert_eq!(e.snippet(), "\"x\"");
    }

    #[test]
    fn renders_without_colour_with_help() {
        let e = err("joints = 9\n", 9..10)
            .with_help("use 1 to 7")
            .with_note("n is the joint count");
        let text = e.to_string();
        assert!(text.starts_with("error: bad thing"), "{text}");
        assert!(text.contains("m.toml:1:10"), "{text}");
        assert!(text.contains("joints = 9"), "{text}");
        assert!(text.contains("^ here"), "{text}");
        assert!(text.contains("= help: use 1 to 7"), "{text}");
        assert!(text.contains("= note: n is the joint count"), "{text}");
        assert!(!text.contains('\u{1b}'), "{text}");
    }

    #[test]
    fn bad_spans_do_not_panic() {
        #[allow(clippy::reversed_empty_ranges)]
        let spans = [0..0, 5..2, 100..200, 1..3];
        for span in spans {
            let e = err("é\n", span);
            let _ = e.to_string();
            let _ = e.location();
        }
        let _ = err("", 0..5).to_string();
    }

    #[test]
    fn closest_suggests_typos_only() {
        let c = ["inertia", "gravity", "stiffness"];
        assert_eq!(closest("stifness", c), Some("stiffness"));
        assert_eq!(closest("gravty", c), Some("gravity"));
        assert_eq!(closest("zzz", c), None);
        assert_eq!(closest("mlg", ["inertia_link", "mgl"]), Some("mgl"));
    }
}
