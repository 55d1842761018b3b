//! Lexer and parser for the arithmetic expression strings found in robot
//! model files, e.g. `"a1 + 2*a3*cos(q2)"` or
//! `"-m*g*l*sin(q1)^2 / (1 + dq1^2)"`.
//!
//! # Grammar
//!
//! ```text
//! expr    := product (("+" | "-") product)*          left associative
//! product := unary (("*" | "/") unary)*               left associative
//! unary   := ("-" | "+") unary | power                prefix, may repeat
//! power   := primary (("^" | "**") unary)?            right associative
//! primary := number | name | func "(" expr ")" | "(" expr ")"
//! ```
//!
//! * Whitespace (space, tab, newline, carriage return, form feed) between
//!   tokens is ignored.
//! * Numbers: `1`, `1.5`, `.5`, `2.`, `1e-3`, `2.5E+2`; they must be finite.
//! * Names: `[A-Za-z_][A-Za-z0-9_]*`, at most 128 characters. Names are not
//!   resolved here (parameters, joint variables, `pi`, ... are all
//!   [`ExprKind::Ident`]).
//! * Functions: see [`Func`]; exactly one argument.
//! * Implicit multiplication (`2x`, `2 x`, `(a)(b)`) is an error.
//!
//! So `-x^2` is `-(x^2)`, `2^-x` is `2^(-x)` and `a^b^c` is `a^(b^c)`.
//!
//! # Spans
//!
//! Spans are byte ranges into the expression string (not the model file)
//! and always lie on `char` boundaries. Every node's span covers all of its
//! source text:
//!
//! * a [`ExprKind::Binary`] spans from its left operand's start to its right
//!   operand's end;
//! * a [`ExprKind::Neg`] spans from the `-` to its operand's end;
//! * a [`ExprKind::Call`] spans from the function name through the `)`;
//! * parentheses and unary plus produce no node of their own; instead they
//!   *widen* the span of the node they wrap, so in `(a+b)*c` the `a+b` node
//!   spans `(a+b)` and in `+x` the `x` node spans `+x`.
//!
//! # Limits
//!
//! Parsing is a single left-to-right pass (O(n) time) and never panics. It
//! is an operator-precedence (Pratt-style) parser driven by explicit
//! operand/operator stacks rather than recursion, so its own stack use does
//! not grow with nesting, even in unoptimised builds on small threads.
//! Input longer than [`MAX_LEN`] bytes is rejected, as is nesting (through
//! parentheses, unary operators, `^` and calls) deeper than [`MAX_DEPTH`]
//! levels. In addition, the height of the resulting syntax tree is capped
//! (at 1000 levels), so that long chains such as `a+a+a+...` cannot produce
//! trees whose recursive drop, clone, comparison or printing could overflow
//! the stack.
//!
//! Constant parts (numbers only; names are resolved later) are evaluated:
//! one that is not finite (`2^99999999`, `1/0`, `ln(0)`) is an error at
//! that sub-expression, as is a division by a constant zero (`q1/(2-2)`)
//! and a constant exponent larger than
//! [`MAX_EXPONENT`] in magnitude on a base that varies (`q1^1e308`).

mod eval;
mod lex;
mod parse;
#[cfg(test)]
mod tests;

use core::fmt;

pub use eval::{EvalError, eval_f64};

/// Byte range within the expression string (not the file).
pub type Span = core::ops::Range<usize>;

/// A node of the expression syntax tree, with the source range it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What kind of node this is.
    pub kind: ExprKind,
    /// The byte range of the node's full source text (see the module docs
    /// for how parentheses and unary plus are treated).
    pub span: Span,
}

/// The different kinds of expression nodes.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A finite, non-negative number literal (a leading `-` is a [`ExprKind::Neg`]).
    Num(f64),
    /// A name: parameter names, joint variables `q1`.., `dq1`.., constants
    /// like `pi`. Resolved later, not here.
    Ident(String),
    /// Unary minus.
    Neg(Box<Expr>),
    /// A binary operation `lhs op rhs`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// A call of a built-in function with its single argument.
    Call {
        /// The function called.
        func: Func,
        /// The byte range of the function name.
        func_span: Span,
        /// The argument (its span excludes the call's parentheses).
        arg: Box<Expr>,
    },
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^` (also written `**`)
    Pow,
}

/// The built-in functions, each taking exactly one argument: the symbolic
/// engine's own [`crate::sym::Func`], so a parsed call lowers without a
/// translation table.
pub use crate::sym::Func;

/// A syntax error in an expression string.
#[derive(Clone, Debug, PartialEq)]
pub struct ParseError {
    /// Where: a byte range in the expression string, on `char` boundaries.
    /// It may be empty at the end of input (`len..len`).
    pub span: Span,
    /// What is wrong, e.g. "unexpected `)`".
    pub message: String,
    /// What was expected, e.g. "a number, a name, `(` or `-`".
    pub expected: String,
    /// An optional hint, e.g. "did you mean `sin`?".
    pub help: Option<String>,
}

impl ParseError {
    fn new(span: Span, message: impl Into<String>, expected: impl Into<String>) -> Self {
        ParseError {
            span,
            message: message.into(),
            expected: expected.into(),
            help: None,
        }
    }

    fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ParseError {}

/// Nesting limit: parentheses, unary minus/plus, powers and calls each add
/// one level.
pub const MAX_DEPTH: usize = 200;

/// Longer expression strings (in bytes) are rejected.
pub const MAX_LEN: usize = 100_000;

/// Longest allowed name, in bytes (names are ASCII).
const MAX_NAME_LEN: usize = 128;

/// Cap on the height of the produced tree (chains like `a+a+...` grow it
/// without nesting).
const MAX_HEIGHT: usize = 1_000;

/// Largest exponent (in magnitude) allowed on a base that is not a
/// constant: the derivatives of `x^p` that the controller needs have
/// coefficients like p·(p−1)·(p−2), which overflow `f64` for huge `p`.
pub const MAX_EXPONENT: f64 = 1e6;

/// Parses an expression string into a syntax tree.
///
/// # Errors
///
/// Returns the first syntax error found (scanning left to right); see the
/// module docs for the grammar and limits.
pub fn parse(src: &str) -> Result<Expr, ParseError> {
    if src.len() > MAX_LEN {
        return Err(ParseError::new(
            0..0,
            "expression is too long",
            format!("an expression of at most {MAX_LEN} bytes"),
        ));
    }
    let mut parser = parse::Parser::new(src)?;
    if parser.at_end() {
        return Err(ParseError::new(
            src.len()..src.len(),
            "empty expression",
            "an expression",
        ));
    }
    let expr = parser.parse_all()?;
    eval::check_constants(src, &expr)?;
    Ok(expr)
}

/// Shortens long source text for use inside messages.
fn shorten(text: &str) -> String {
    const LIMIT: usize = 24;
    if text.len() <= LIMIT {
        return text.to_owned();
    }
    let mut end = LIMIT;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", text.get(..end).unwrap_or(""))
}
