//! The lexer: expression text to tokens, on demand.

use super::parse::EXPECTED_OPERAND;
use super::{MAX_NAME_LEN, ParseError, Span, shorten};

/// Token kinds. Names carry no text: it is recovered from the span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum TokKind {
    Num(f64),
    Ident,
    Plus,
    Minus,
    Star,
    Slash,
    /// `^` or `**`.
    Caret,
    LParen,
    RParen,
    Comma,
    Eof,
}

impl TokKind {
    /// Whether a token of this kind can start an operand (used to detect
    /// implicit multiplication).
    pub(super) fn starts_operand(self) -> bool {
        matches!(self, TokKind::Num(_) | TokKind::Ident | TokKind::LParen)
    }
}

/// A token and its byte range.
#[derive(Clone, Debug)]
pub(super) struct Token {
    pub(super) kind: TokKind,
    pub(super) span: Span,
}

/// An on-demand lexer; `pos` always lies on a `char` boundary.
pub(super) struct Lexer<'a> {
    src: &'a str,
    pos: usize,
}

impl<'a> Lexer<'a> {
    pub(super) fn new(src: &'a str) -> Self {
        Lexer { src, pos: 0 }
    }

    fn byte(&self, i: usize) -> Option<u8> {
        self.src.as_bytes().get(i).copied()
    }

    fn is_digit_at(&self, i: usize) -> bool {
        self.byte(i).is_some_and(|b| b.is_ascii_digit())
    }

    fn skip_digits(&self, mut i: usize) -> usize {
        while self.is_digit_at(i) {
            i += 1;
        }
        i
    }

    pub(super) fn text(&self, span: Span) -> &'a str {
        self.src.get(span).unwrap_or("")
    }

    /// Lexes the next token; returns `Eof` (repeatedly) at the end.
    pub(super) fn next_token(&mut self) -> Result<Token, ParseError> {
        while self.byte(self.pos).is_some_and(|b| b.is_ascii_whitespace()) {
            self.pos += 1;
        }
        let start = self.pos;
        let Some(b) = self.byte(start) else {
            return Ok(Token {
                kind: TokKind::Eof,
                span: start..start,
            });
        };
        let kind = match b {
            b'+' => TokKind::Plus,
            b'-' => TokKind::Minus,
            b'*' if self.byte(start + 1) == Some(b'*') => {
                self.pos = start + 2;
                return Ok(Token {
                    kind: TokKind::Caret,
                    span: start..start + 2,
                });
            }
            b'*' => TokKind::Star,
            b'/' => TokKind::Slash,
            b'^' => TokKind::Caret,
            b'(' => TokKind::LParen,
            b')' => TokKind::RParen,
            b',' => TokKind::Comma,
            b'0'..=b'9' => return self.number(start),
            b'.' if self.is_digit_at(start + 1) => return self.number(start),
            b'A'..=b'Z' | b'a'..=b'z' | b'_' => return self.ident(start),
            _ => return Err(self.bad_char(start)),
        };
        self.pos = start + 1;
        Ok(Token {
            kind,
            span: start..start + 1,
        })
    }

    /// `digits* ("." digits*)? ([eE] [+-]? digits+)?`, with at least one
    /// mantissa digit (guaranteed by the caller). An `e` not followed by
    /// digits (or a sign) is left alone, so `2e` lexes as `2` then `e`.
    fn number(&mut self, start: usize) -> Result<Token, ParseError> {
        let mut end = self.skip_digits(start);
        if self.byte(end) == Some(b'.') {
            end = self.skip_digits(end + 1);
        }
        if matches!(self.byte(end), Some(b'e' | b'E')) {
            let mut j = end + 1;
            let signed = matches!(self.byte(j), Some(b'+' | b'-'));
            if signed {
                j += 1;
            }
            if self.is_digit_at(j) {
                end = self.skip_digits(j);
            } else if signed {
                let text = self.text(start..j);
                return Err(ParseError::new(
                    start..j,
                    format!("malformed number `{text}`"),
                    "digits after the exponent sign",
                )
                .with_help("write an exponent like `1e-3` or `2.5e+2`"));
            }
        }
        self.pos = end;
        let span = start..end;
        let text = self.text(span.clone());
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Token {
                kind: TokKind::Num(v),
                span,
            }),
            Ok(_) => Err(ParseError::new(
                span,
                "number out of range",
                "a finite number (magnitude below about 1.8e308)",
            )),
            Err(_) => Err(ParseError::new(
                span,
                format!("invalid number `{}`", shorten(text)),
                "a number",
            )),
        }
    }

    fn ident(&mut self, start: usize) -> Result<Token, ParseError> {
        let mut end = start;
        while self
            .byte(end)
            .is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_')
        {
            end += 1;
        }
        self.pos = end;
        let span = start..end;
        if end - start > MAX_NAME_LEN {
            return Err(ParseError::new(
                span,
                format!("name is too long ({} characters)", end - start),
                format!("a name of at most {MAX_NAME_LEN} characters"),
            ));
        }
        Ok(Token {
            kind: TokKind::Ident,
            span,
        })
    }

    /// The error for a character that cannot start any token. The span
    /// covers the whole (possibly multi-byte) character.
    fn bad_char(&self, start: usize) -> ParseError {
        let ch = self
            .src
            .get(start..)
            .and_then(|rest| rest.chars().next())
            .unwrap_or('\u{FFFD}');
        let span = start..start + ch.len_utf8();
        let shown = if ch.is_control() || ch.is_whitespace() {
            format!("U+{:04X}", u32::from(ch))
        } else {
            format!("`{ch}`")
        };
        let err = ParseError::new(
            span,
            format!("unexpected character {shown}"),
            EXPECTED_OPERAND,
        );
        match char_help(ch) {
            Some(help) => err.with_help(help),
            None => err,
        }
    }
}

/// Hints for characters that people commonly type instead of ASCII syntax.
fn char_help(ch: char) -> Option<&'static str> {
    Some(match ch {
        'π' => "write `pi`",
        '×' | '·' | '⋅' | '∙' | '∗' => "write `*` for multiplication",
        '÷' | '∕' => "write `/` for division",
        '−' | '–' | '—' => "write `-` (the ASCII minus sign)",
        '²' => "write `^2`",
        '³' => "write `^3`",
        '√' => "write `sqrt(...)`",
        '[' | '{' => "use `(` for grouping",
        ']' | '}' => "use `)` for grouping",
        '.' => "a number needs a digit next to its `.`, e.g. `0.5` or `.5`",
        _ if ch.is_whitespace() => "only plain ASCII spaces, tabs and newlines may separate tokens",
        _ if ch.is_alphabetic() => "names may only contain ASCII letters, digits and `_`",
        _ => return None,
    })
}
