//! Mutations of the shipped models: token- and line-level edits.

use super::*;

// ---------------------------------------------------------------------------
// Mutations of the shipped models.

#[derive(Debug, Clone)]
pub(crate) enum Mutation {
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

pub(crate) fn mutation() -> impl Strategy<Value = Mutation> {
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
pub(crate) fn tokens(text: &str) -> (Vec<std::ops::Range<usize>>, Vec<std::ops::Range<usize>>) {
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

pub(crate) fn mutate(text: &str, m: &Mutation) -> String {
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

pub(crate) fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    proptest::collection::vec(mutation(), 1..5)
        .prop_map(move |ms| ms.iter().fold(base.to_owned(), |text, m| mutate(&text, m)))
}
