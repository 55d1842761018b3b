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

/// Longest model file accepted, in bytes (the shipped models are under
/// 5 KiB). Parsing takes memory proportional to the file (up to about 80
/// bytes per byte for a file that is one big array), so this bounds the
/// loader's memory at a few hundred MiB whatever the input.
pub const MAX_FILE_LEN: usize = 4 << 20;

/// Messages, labels, help and notes longer than this many characters are
/// shortened when rendered (they can quote names of any length).
const MAX_MESSAGE_CHARS: usize = 300;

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

    /// The message as the rendered report heads it (`error: {headline}`):
    /// shortened if it is very long.
    pub fn headline(&self) -> std::borrow::Cow<'_, str> {
        shorten(&self.message)
    }

    /// The source text under the primary span (empty if the span is empty).
    pub fn snippet(&self) -> &str {
        let span = clamp_span(&self.source, &self.span);
        &self.source[span]
    }

    /// The diagnostic, its spans moved by `map` (into the [`visible`] copy
    /// of the text).
    fn diagnostic(&self, map: &dyn Fn(usize) -> usize) -> Diagnostic<()> {
        let span = |s: &FileSpan| {
            let s = clamp_span(&self.source, s);
            map(s.start)..map(s.end)
        };
        let mut labels =
            vec![Label::primary((), span(&self.span)).with_message(shorten(&self.label))];
        for s in &self.secondary {
            labels.push(Label::secondary((), span(&s.span)).with_message(shorten(&s.message)));
        }
        let mut notes: Vec<String> = Vec::new();
        if let Some(help) = &self.help {
            notes.push(format!("help: {}", shorten(help)));
        }
        for n in &self.notes {
            notes.push(format!("note: {}", shorten(n)));
        }
        Diagnostic::error()
            .with_message(shorten(&self.message))
            .with_labels(labels)
            .with_notes(notes)
    }
}

/// True for the control characters shown as pictures: C0 except tab, line
/// feed and carriage return, and DEL.
fn is_hidden_control(b: u8) -> bool {
    matches!(b, 0x00..=0x08 | 0x0B | 0x0C | 0x0E..=0x1F | 0x7F)
}

/// `text` with each hidden control character replaced by its picture
/// (`␀` for NUL, `␡` for DEL; 3 bytes each instead of 1), and the offsets
/// of the replaced characters in `text`.
fn visible(text: &str) -> (std::borrow::Cow<'_, str>, Vec<usize>) {
    let replaced: Vec<usize> = text
        .bytes()
        .enumerate()
        .filter(|&(_, b)| is_hidden_control(b))
        .map(|(i, _)| i)
        .collect();
    if replaced.is_empty() {
        return (text.into(), replaced);
    }
    let picture = |c: char| {
        let code = if c == '\u{7f}' {
            0x2421
        } else {
            0x2400 + u32::from(c)
        };
        char::from_u32(code).unwrap_or('\u{FFFD}')
    };
    let shown: String = text
        .chars()
        .map(|c| {
            if c.is_ascii() && is_hidden_control(c as u8) {
                picture(c)
            } else {
                c
            }
        })
        .collect();
    (shown.into(), replaced)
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

/// `text` itself, or its start and end around `…` if it has more than
/// [`MAX_MESSAGE_CHARS`] characters.
fn shorten(text: &str) -> std::borrow::Cow<'_, str> {
    let count = text.chars().count();
    if count <= MAX_MESSAGE_CHARS {
        return text.into();
    }
    let head: String = text.chars().take(MAX_MESSAGE_CHARS - 60).collect();
    let tail: String = text.chars().skip(count - 40).collect();
    format!(
        "{head}…({} characters left out)…{tail}",
        count - (MAX_MESSAGE_CHARS - 20)
    )
    .into()
}

/// Decodes a file read as bytes. Invalid UTF-8 is an error pointing at the
/// first invalid byte (`file:line:col`, the line shown with the invalid
/// bytes replaced by `\u{FFFD}`); `what` names the file in the message
/// (`"model file"`, `"URDF file"`).
pub fn decode_utf8(file: &str, bytes: Vec<u8>, what: &str) -> Result<String, ModelErrors> {
    let e = match String::from_utf8(bytes) {
        Ok(text) => return Ok(text),
        Err(e) => e,
    };
    let utf8 = e.utf8_error();
    let at = utf8.valid_up_to();
    let bytes = e.into_bytes();
    let bad_len = utf8.error_len().unwrap_or(bytes.len() - at);
    let shown: Vec<String> = bytes[at..at + bad_len]
        .iter()
        .map(|b| format!("0x{b:02X}"))
        .collect();
    // The lossy text equals the file up to `at`; the bad bytes become one
    // U+FFFD (3 bytes) there.
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let (line, col) = {
        let before = &text[..at];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (
            before.matches('\n').count() + 1,
            before[line_start..].chars().count() + 1,
        )
    };
    Err(ModelError::new(
        file,
        Arc::from(text),
        at..at + '\u{FFFD}'.len_utf8(),
        format!("the {what} is not valid UTF-8"),
        format!(
            "invalid byte{} {}",
            if shown.len() == 1 { "" } else { "s" },
            shown.join(" ")
        ),
    )
    .with_note(format!(
        "the first invalid byte is byte {} of the file (line {line}, column {col})",
        at + 1
    ))
    .with_help(format!("save the {what} as UTF-8 text"))
    .into())
}

/// Checks that apply to the whole text of a model file before it is
/// parsed: at most [`MAX_FILE_LEN`] bytes, and no control characters
/// (TOML allows none but tab and line ends, in strings and comments too;
/// the parser would report a NUL in a string as an unclosed string, and
/// the report would copy it, or an ESC, to the terminal).
pub fn check_source(file: &str, source: &Arc<str>) -> Result<(), ModelErrors> {
    if source.len() > MAX_FILE_LEN {
        return Err(too_large(file, source.as_bytes(), source.len() as u64).into());
    }
    let bytes = source.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        // A carriage return not before a line feed is left to the TOML
        // parser, which reports it well.
        if is_hidden_control(b) {
            let name = control_name(b);
            return Err(ModelError::new(
                file,
                source.clone(),
                i..i + 1,
                format!("control character U+{b:04X} ({name}) in the model file"),
                "here",
            )
            .with_help("remove it; in a string, write it as an escape such as `\\u0000`")
            .with_note(
                "TOML allows no control characters other than tab and line ends, in strings and comments too",
            )
            .into());
        }
    }
    Ok(())
}

/// The error for a model file of `len` bytes, more than [`MAX_FILE_LEN`];
/// `start` is (at least) the beginning of the file, for the line shown.
pub fn too_large(file: &str, start: &[u8], len: u64) -> ModelError {
    let start = String::from_utf8_lossy(&start[..start.len().min(200)]);
    let first_line = start.find('\n').unwrap_or(start.len());
    ModelError::new(
        file,
        Arc::from(start.as_ref()),
        0..first_line.min(1),
        format!("the model file is too large ({len} bytes; at most {MAX_FILE_LEN})"),
        "the file starts here",
    )
    .with_note("model files describe one arm of at most 7 joints; they are a few KiB")
}

/// Short name of an ASCII control character.
fn control_name(b: u8) -> &'static str {
    const NAMES: [&str; 32] = [
        "NUL", "SOH", "STX", "ETX", "EOT", "ENQ", "ACK", "BEL", "BS", "TAB", "LF", "VT", "FF",
        "CR", "SO", "SI", "DLE", "DC1", "DC2", "DC3", "DC4", "NAK", "SYN", "ETB", "CAN", "EM",
        "SUB", "ESC", "FS", "GS", "RS", "US",
    ];
    NAMES.get(usize::from(b)).copied().unwrap_or("DEL")
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Control characters of the file are shown as their Unicode
        // pictures (U+2400 + c), not copied to the terminal.
        let (source, replaced) = visible(&self.source);
        let map = |offset: usize| offset + 2 * replaced.partition_point(|&p| p < offset);
        let file = SimpleFile::new(self.file.as_str(), source.as_ref());
        let diagnostic = self.diagnostic(&map);
        match term::emit_into_string(&Config::default(), &file, &diagnostic) {
            Ok(text) => f.write_str(text.trim_end_matches('\n')),
            // Cannot happen with a clamped span; fall back to a one-liner.
            Err(_) => {
                let (line, col) = self.location();
                write!(
                    f,
                    "error: {}\n  --> {}:{line}:{col}",
                    shorten(&self.message),
                    self.file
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
    fn invalid_utf8_points_at_the_first_bad_byte() {
        assert_eq!(
            decode_utf8("m.toml", b"a = 1\n".to_vec(), "model file"),
            Ok("a = 1\n".to_owned())
        );
        let first = |r: Result<String, ModelErrors>| r.expect_err("invalid").0.remove(0);
        let e = first(decode_utf8(
            "m.toml",
            b"a = 1\nb\xC3\xA9 = \"\xFF\xFE\"\n".to_vec(),
            "model file",
        ));
        assert_eq!(e.location(), (2, 7));
        let text = e.to_string();
        assert!(
            text.starts_with("error: the model file is not valid UTF-8"),
            "{text}"
        );
        assert!(text.contains("m.toml:2:7"), "{text}");
        assert!(text.contains("^ invalid byte 0xFF"), "{text}");
        assert!(
            text.contains("byte 14 of the file (line 2, column 7)"),
            "{text}"
        );
        // A sequence cut off at the end of the file.
        let e = first(decode_utf8("u.urdf", b"<a>\xE2\x82".to_vec(), "URDF file"));
        assert!(e.to_string().contains("invalid bytes 0xE2 0x82"), "{e}");
        assert!(e.to_string().contains("u.urdf:1:4"), "{e}");
    }

    #[test]
    fn control_characters_and_size() {
        let src = |s: &str| Arc::<str>::from(s);
        let first = |r: Result<(), ModelErrors>| r.expect_err("rejected").0.remove(0);
        assert_eq!(
            check_source("m.toml", &src("a = \"\t\"\r\nb = 2\n")),
            Ok(())
        );
        let e = first(check_source("m.toml", &src("a = 1\nb = \"x\u{0}\"\n")));
        assert_eq!((e.location(), e.span.clone()), ((2, 7), 12..13));
        assert!(e.message.contains("U+0000 (NUL)"), "{}", e.message);
        let e = first(check_source("m.toml", &src("# \u{1b}[31m red\n")));
        assert!(e.message.contains("U+001B (ESC)"), "{}", e.message);
        assert!(check_source("m.toml", &src("\u{7f}")).is_err());
        let big = "#".repeat(MAX_FILE_LEN + 1);
        let e = first(check_source("m.toml", &src(&big)));
        assert!(
            e.message.contains("too large (4194305 bytes"),
            "{}",
            e.message
        );
        assert!(e.source.len() <= 200 && e.to_string().contains("m.toml:1:1"));
    }

    #[test]
    fn control_characters_are_shown_as_pictures() {
        let e = err("a = \"\u{0}\u{1b}[31m\"\nb = \u{7f}2\n", 17..18);
        let text = e.to_string();
        assert!(!text.bytes().any(is_hidden_control), "{text:?}");
        let first = err("a = \"\u{0}\u{1b}[31m\"\nb = \u{7f}2\n", 5..6).to_string();
        assert!(first.contains("a = \"␀␛[31m\""), "{first}");
        assert!(first.contains("m.toml:1:6"), "{first}");
        assert!(text.contains("m.toml:2:5"), "{text}");
        assert!(text.contains("b = ␡2\n  │     ^ here"), "{text}");
    }

    #[test]
    fn long_messages_are_shortened() {
        let name = "a".repeat(1_000_000);
        let e = err("x = 1\n", 0..1).with_note(format!("unknown `{name}`"));
        let text = ModelError {
            message: format!("unknown field `{name}`"),
            ..e
        }
        .to_string();
        assert!(text.len() < 2_000, "{}", text.len());
        assert!(text.contains("characters left out"), "{text}");
        assert_eq!(shorten("short"), "short");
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
