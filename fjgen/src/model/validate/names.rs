//! Names: what a model or a parameter may be called.

use super::super::expr::Func;

/// Names that cannot be parameters.
pub(super) fn reserved_reason(name: &str) -> Option<&'static str> {
    let indexed = |prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    if name == "pi" {
        Some("`pi` is the built-in constant π")
    } else if Func::from_name(name).is_some() {
        Some("it is a function name")
    } else if indexed("q") {
        Some("`q<i>` names the link positions")
    } else if indexed("dq") {
        Some("`dq<i>` names the link velocities")
    } else if RUST_KEYWORDS.contains(&name) {
        Some("it is a Rust keyword")
    } else {
        None
    }
}

pub(super) const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

pub(super) fn is_identifier(s: &str, upper_ok: bool) -> bool {
    let mut bytes = s.bytes();
    let Some(first) = bytes.next() else {
        return false;
    };
    let ok_first =
        first == b'_' || first.is_ascii_lowercase() || (upper_ok && first.is_ascii_uppercase());
    ok_first
        && s != "_"
        && bytes.all(|b| {
            b == b'_'
                || b.is_ascii_lowercase()
                || b.is_ascii_digit()
                || (upper_ok && b.is_ascii_uppercase())
        })
}

/// Why `name` cannot be a model's name, if it cannot (the rule of the
/// file's `name`: an identifier `[a-z_][a-z0-9_]*`, not a Rust keyword).
pub fn name_problem(name: &str) -> Option<String> {
    if RUST_KEYWORDS.contains(&name) {
        Some(format!("`{name}` is a Rust keyword"))
    } else if !is_identifier(name, false) {
        Some(format!(
            "`{name}` is not an identifier [a-z_][a-z0-9_]* (try `{}`)",
            to_identifier(name)
        ))
    } else {
        None
    }
}

/// A snake_case identifier close to `s`.
pub(super) fn to_identifier(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) || out == "_" {
        out.insert(0, 'm');
        if out.len() > 1 && !out[1..].starts_with('_') {
            out.insert(1, '_');
        }
    }
    if RUST_KEYWORDS.contains(&out.as_str()) {
        out.push_str("_arm");
    }
    out
}
