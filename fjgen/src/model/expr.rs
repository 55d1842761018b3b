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

use core::fmt;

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

const EXPECTED_OPERAND: &str = "a number, a name, `(` or `-`";
const EXPECTED_OP_OR_END: &str = "an operator (`+ - * / ^`) or the end of the expression";
const EXPECTED_OP_OR_CLOSE: &str = "an operator (`+ - * / ^`) or `)`";
const FUNC_LIST: &str = "`sin`, `cos`, `tan`, `exp`, `ln` and `sqrt`";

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
    let mut parser = Parser::new(src)?;
    if parser.tok.kind == TokKind::Eof {
        return Err(ParseError::new(
            src.len()..src.len(),
            "empty expression",
            "an expression",
        ));
    }
    let expr = parser.parse_all()?;
    check_constants(src, &expr)?;
    Ok(expr)
}

/// Largest exponent (in magnitude) allowed on a base that is not a
/// constant: the derivatives of `x^p` that the controller needs have
/// coefficients like p·(p−1)·(p−2), which overflow `f64` for huge `p`.
pub const MAX_EXPONENT: f64 = 1e6;

/// Evaluates the constant parts of the tree (numbers only; names are not
/// known here) and rejects a constant that is not finite (`2^99999999`,
/// `1/0`, `ln(0)`, `sqrt(-1)`) and a huge constant exponent on a base that
/// varies (`q1^1e308`). The walk uses explicit stacks, like the parser.
fn check_constants(src: &str, root: &Expr) -> Result<(), ParseError> {
    let text = |span: &Span| shorten(src.get(span.clone()).unwrap_or(""));
    let mut todo: Vec<(&Expr, bool)> = vec![(root, false)];
    // The values of the finished nodes: `Some` for a constant.
    let mut values: Vec<Option<f64>> = Vec::new();
    while let Some((e, children_done)) = todo.pop() {
        let mut divides_by_zero = false;
        if !children_done {
            todo.push((e, true));
            match &e.kind {
                ExprKind::Num(_) | ExprKind::Ident(_) => {}
                ExprKind::Neg(a) | ExprKind::Call { arg: a, .. } => todo.push((a, false)),
                ExprKind::Binary(_, a, b) => {
                    todo.push((b, false));
                    todo.push((a, false));
                }
            }
            continue;
        }
        let value = match &e.kind {
            ExprKind::Num(x) => Some(*x),
            ExprKind::Ident(_) => None,
            ExprKind::Neg(_) => values.pop().flatten().map(|v| -v),
            ExprKind::Call { func, .. } => values.pop().flatten().map(|v| func.apply_f64(v)),
            ExprKind::Binary(op, _, rhs) => {
                let y = values.pop().flatten();
                let x = values.pop().flatten();
                if let (BinOp::Pow, None, Some(p)) = (op, x, y)
                    && p.abs() > MAX_EXPONENT
                {
                    return Err(ParseError::new(
                        rhs.span.clone(),
                        format!("exponent `{}` is too large", text(&rhs.span)),
                        format!(
                            "an exponent of at most {MAX_EXPONENT:e} in magnitude (the base varies)"
                        ),
                    )
                    .with_help(
                        "the derivatives of the power that the controller needs would overflow f64",
                    ));
                }
                divides_by_zero = *op == BinOp::Div && y == Some(0.0);
                if divides_by_zero && x.is_none() {
                    return Err(ParseError::new(
                        rhs.span.clone(),
                        format!("division by zero: `{}` is 0", text(&rhs.span)),
                        "a divisor that is not zero",
                    ));
                }
                match (x, y) {
                    (Some(x), Some(y)) => Some(match op {
                        BinOp::Add => x + y,
                        BinOp::Sub => x - y,
                        BinOp::Mul => x * y,
                        BinOp::Div => x / y,
                        BinOp::Pow => x.powf(y),
                    }),
                    _ => None,
                }
            }
        };
        if let Some(v) = value.filter(|v| !v.is_finite()) {
            let what = if v.is_nan() {
                "is not a number".to_owned()
            } else {
                format!("overflows to {}infinity", if v < 0.0 { "-" } else { "" })
            };
            let mut err = ParseError::new(
                e.span.clone(),
                format!("the constant `{}` {what}", text(&e.span)),
                "a constant that is finite in f64 (at most about 1.8e308 in magnitude)",
            );
            if divides_by_zero {
                err = err.with_help("this divides by zero");
            }
            return Err(err);
        }
        values.push(value);
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Lexer
// ---------------------------------------------------------------------------

/// Token kinds. Names carry no text: it is recovered from the span.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TokKind {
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
    fn starts_operand(self) -> bool {
        matches!(self, TokKind::Num(_) | TokKind::Ident | TokKind::LParen)
    }
}

/// A token and its byte range.
#[derive(Clone, Debug)]
struct Token {
    kind: TokKind,
    span: Span,
}

/// An on-demand lexer; `pos` always lies on a `char` boundary.
struct Lexer<'a> {
    src: &'a str,
    pos: usize,
}

impl<'a> Lexer<'a> {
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

    fn text(&self, span: Span) -> &'a str {
        self.src.get(span).unwrap_or("")
    }

    /// Lexes the next token; returns `Eof` (repeatedly) at the end.
    fn next_token(&mut self) -> Result<Token, ParseError> {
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

// ---------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------

/// A pending operator or open group on the parser's explicit stack.
#[derive(Debug)]
enum Op {
    /// A binary operator and its token span.
    Binary(BinOp, Span),
    /// Unary minus starting at this offset.
    Neg(usize),
    /// Unary plus starting at this offset (it builds no node).
    Plus(usize),
    /// An open parenthesis.
    Paren(Span),
    /// An open call: function, name span, span of its `(`.
    Call(Func, Span, Span),
}

impl Op {
    /// Binding strength for reductions; `None` for group barriers.
    fn precedence(&self) -> Option<u8> {
        match self {
            Op::Binary(BinOp::Add | BinOp::Sub, _) => Some(1),
            Op::Binary(BinOp::Mul | BinOp::Div, _) => Some(2),
            Op::Neg(_) | Op::Plus(_) => Some(3),
            Op::Binary(BinOp::Pow, _) => Some(4),
            Op::Paren(_) | Op::Call(..) => None,
        }
    }

    /// Whether this entry counts towards [`MAX_DEPTH`].
    fn nests(&self) -> bool {
        !matches!(
            self,
            Op::Binary(BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div, _)
        )
    }
}

fn binary_op(kind: TokKind) -> Option<BinOp> {
    Some(match kind {
        TokKind::Plus => BinOp::Add,
        TokKind::Minus => BinOp::Sub,
        TokKind::Star => BinOp::Mul,
        TokKind::Slash => BinOp::Div,
        TokKind::Caret => BinOp::Pow,
        _ => return None,
    })
}

/// Where an operand ended, for the error about what follows it.
enum Context {
    /// At the top level: the end of input is expected.
    Top,
    /// Inside parentheses or a call whose `(` is at this span: `)` is
    /// expected.
    Group(Span),
}

/// Operator-precedence parser with one token of lookahead (`tok`).
///
/// It uses explicit operand and operator stacks instead of recursion, so
/// its own stack use is constant however the input nests; [`MAX_DEPTH`] and
/// the tree-height cap are policy limits that keep the *result* tractable.
struct Parser<'a> {
    lexer: Lexer<'a>,
    /// The current (not yet consumed) token.
    tok: Token,
    /// The most recently consumed token, if any.
    prev: Option<Token>,
    /// Operands built so far, each with its tree height.
    operands: Vec<(Expr, usize)>,
    /// Pending operators and open groups.
    ops: Vec<Op>,
    /// Number of entries of `ops` that count towards [`MAX_DEPTH`].
    depth: usize,
}

impl<'a> Parser<'a> {
    fn new(src: &'a str) -> Result<Self, ParseError> {
        let mut lexer = Lexer { src, pos: 0 };
        let tok = lexer.next_token()?;
        Ok(Parser {
            lexer,
            tok,
            prev: None,
            operands: Vec::new(),
            ops: Vec::new(),
            depth: 0,
        })
    }

    fn text(&self, span: &Span) -> &'a str {
        self.lexer.text(span.clone())
    }

    /// Consumes the current token and returns it.
    fn advance(&mut self) -> Result<Token, ParseError> {
        let next = self.lexer.next_token()?;
        let old = core::mem::replace(&mut self.tok, next);
        self.prev = Some(old.clone());
        Ok(old)
    }

    /// Pushes an operator, failing at the current token if that nests
    /// deeper than [`MAX_DEPTH`].
    fn push_op(&mut self, op: Op) -> Result<(), ParseError> {
        if op.nests() {
            if self.depth >= MAX_DEPTH {
                return Err(ParseError::new(
                    self.tok.span.clone(),
                    format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
                    format!(
                        "at most {MAX_DEPTH} levels of parentheses, unary minus, powers and calls"
                    ),
                ));
            }
            self.depth += 1;
        }
        self.ops.push(op);
        Ok(())
    }

    /// Pops an operator, keeping `depth` in step.
    fn pop_op(&mut self) -> Option<Op> {
        let op = self.ops.pop()?;
        if op.nests() {
            self.depth = self.depth.saturating_sub(1);
        }
        Some(op)
    }

    fn pop_operand(&mut self) -> Result<(Expr, usize), ParseError> {
        // The parser's state machine guarantees an operand here; report
        // rather than panic if that is ever violated.
        self.operands.pop().ok_or_else(|| {
            ParseError::new(
                self.tok.span.clone(),
                "internal parser error",
                "an expression",
            )
        })
    }

    /// Checks the height of a node about to be built; `at` is the operator
    /// responsible.
    fn check_height(height: usize, at: Span) -> Result<usize, ParseError> {
        if height > MAX_HEIGHT {
            Err(ParseError::new(
                at,
                format!(
                    "expression is too complex (its syntax tree would be more than {MAX_HEIGHT} levels deep)"
                ),
                "a shorter expression",
            )
            .with_help("split the expression into smaller parts"))
        } else {
            Ok(height)
        }
    }

    /// Applies the operator `op` (not a group barrier) to the operands on
    /// top of the operand stack.
    fn apply(&mut self, op: Op) -> Result<(), ParseError> {
        let (operand, height) = self.pop_operand()?;
        let built = match op {
            Op::Binary(bin, op_span) => {
                let (lhs, lhs_height) = self.pop_operand()?;
                let height = Self::check_height(1 + lhs_height.max(height), op_span)?;
                let span = lhs.span.start..operand.span.end;
                let kind = ExprKind::Binary(bin, Box::new(lhs), Box::new(operand));
                (Expr { kind, span }, height)
            }
            Op::Neg(start) => {
                let height = Self::check_height(height + 1, start..start + 1)?;
                let span = start..operand.span.end;
                (
                    Expr {
                        kind: ExprKind::Neg(Box::new(operand)),
                        span,
                    },
                    height,
                )
            }
            Op::Plus(start) => {
                // Unary plus is dropped; it only widens the span.
                let mut operand = operand;
                operand.span.start = start;
                (operand, height)
            }
            Op::Paren(_) | Op::Call(..) => {
                self.operands.push((operand, height));
                return Ok(());
            }
        };
        self.operands.push(built);
        Ok(())
    }

    /// Applies pending operators binding at least as tightly as
    /// `min_precedence`, stopping at a group barrier.
    fn reduce(&mut self, min_precedence: u8) -> Result<(), ParseError> {
        while self
            .ops
            .last()
            .and_then(Op::precedence)
            .is_some_and(|p| p >= min_precedence)
        {
            if let Some(op) = self.pop_op() {
                self.apply(op)?;
            }
        }
        Ok(())
    }

    /// The innermost open group, for error messages.
    fn context(&self) -> Context {
        self.ops
            .iter()
            .rev()
            .find_map(|op| match op {
                Op::Paren(open) | Op::Call(_, _, open) => Some(Context::Group(open.clone())),
                _ => None,
            })
            .unwrap_or(Context::Top)
    }

    /// Parses the whole input (the current token is not `Eof`).
    fn parse_all(&mut self) -> Result<Expr, ParseError> {
        loop {
            // Expecting an operand: prefix operators and groups stay in
            // this state; a number or name completes an operand.
            match self.tok.kind {
                TokKind::Minus => {
                    self.push_op(Op::Neg(self.tok.span.start))?;
                    self.advance()?;
                    continue;
                }
                TokKind::Plus => {
                    self.push_op(Op::Plus(self.tok.span.start))?;
                    self.advance()?;
                    continue;
                }
                TokKind::LParen => {
                    self.push_op(Op::Paren(self.tok.span.clone()))?;
                    self.advance()?;
                    continue;
                }
                TokKind::Num(value) => {
                    let tok = self.advance()?;
                    self.operands.push((
                        Expr {
                            kind: ExprKind::Num(value),
                            span: tok.span,
                        },
                        1,
                    ));
                }
                TokKind::Ident => {
                    let tok = self.advance()?;
                    let name = self.text(&tok.span);
                    let is_call = self.tok.kind == TokKind::LParen;
                    match (Func::from_name(name), is_call) {
                        (Some(func), true) => {
                            self.open_call(func, tok.span)?;
                            continue;
                        }
                        (Some(_), false) => return Err(self.func_without_parens(name, tok.span)),
                        (None, true) => return Err(unknown_function(name, tok.span)),
                        (None, false) => {
                            let kind = ExprKind::Ident(name.to_owned());
                            self.operands.push((
                                Expr {
                                    kind,
                                    span: tok.span,
                                },
                                1,
                            ));
                        }
                    }
                }
                _ => return Err(self.expected_operand()),
            }
            // After an operand: binary operators go back to expecting an
            // operand; `)` closes groups; the end finishes.
            loop {
                if let Some(op) = binary_op(self.tok.kind) {
                    if op != BinOp::Pow {
                        // `^` is right associative and binds tighter than
                        // everything pending, so it never reduces.
                        self.reduce(if matches!(op, BinOp::Add | BinOp::Sub) {
                            1
                        } else {
                            2
                        })?;
                    }
                    self.push_op(Op::Binary(op, self.tok.span.clone()))?;
                    self.advance()?;
                    break;
                }
                match self.tok.kind {
                    TokKind::RParen => self.close_group()?,
                    TokKind::Eof => return self.finish(),
                    TokKind::Comma => {
                        return Err(
                            match self.ops.iter().rev().find(|op| op.precedence().is_none()) {
                                Some(Op::Call(func, ..)) => ParseError::new(
                                    self.tok.span.clone(),
                                    "functions take exactly one argument",
                                    EXPECTED_OP_OR_CLOSE,
                                )
                                .with_help(format!("`{}` takes a single argument", func.name())),
                                _ => self.unexpected_after_operand(self.context()),
                            },
                        );
                    }
                    _ => return Err(self.unexpected_after_operand(self.context())),
                }
            }
        }
    }

    /// Opens a call; the current token is the `(` after the name.
    fn open_call(&mut self, func: Func, func_span: Span) -> Result<(), ParseError> {
        self.push_op(Op::Call(func, func_span, self.tok.span.clone()))?;
        let open = self.advance()?;
        if self.tok.kind == TokKind::RParen {
            let name = func.name();
            return Err(ParseError::new(
                open.span.start..self.tok.span.end,
                format!("`{name}` needs an argument"),
                "an expression",
            )
            .with_help(format!("write e.g. `{name}(q1)`")));
        }
        Ok(())
    }

    /// Handles a `)` after an operand.
    fn close_group(&mut self) -> Result<(), ParseError> {
        self.reduce(0)?;
        let close_end = self.tok.span.end;
        match self.ops.last() {
            Some(Op::Paren(_) | Op::Call(..)) => {}
            _ => return Err(self.unexpected_after_operand(Context::Top)),
        }
        self.advance()?;
        let (mut inner, height) = self.pop_operand()?;
        match self.pop_op() {
            Some(Op::Call(func, func_span, _)) => {
                let height = Self::check_height(height + 1, func_span.clone())?;
                let span = func_span.start..close_end;
                let kind = ExprKind::Call {
                    func,
                    func_span,
                    arg: Box::new(inner),
                };
                self.operands.push((Expr { kind, span }, height));
            }
            Some(Op::Paren(open)) => {
                // Parentheses make no node; they widen the inner node's span.
                inner.span = open.start..close_end;
                self.operands.push((inner, height));
            }
            _ => self.operands.push((inner, height)),
        }
        Ok(())
    }

    /// Handles the end of input after an operand.
    fn finish(&mut self) -> Result<Expr, ParseError> {
        self.reduce(0)?;
        if let Some(Op::Paren(open) | Op::Call(_, _, open)) = self.ops.last() {
            return Err(ParseError::new(
                open.clone(),
                "this `(` is never closed",
                "`)`",
            ));
        }
        let (expr, _height) = self.pop_operand()?;
        Ok(expr)
    }

    /// The error when the current token cannot start an operand.
    fn expected_operand(&self) -> ParseError {
        let span = self.tok.span.clone();
        match self.tok.kind {
            TokKind::Eof => ParseError::new(span, "unexpected end of expression", EXPECTED_OPERAND),
            TokKind::RParen
                if self
                    .prev
                    .as_ref()
                    .is_some_and(|t| t.kind == TokKind::LParen) =>
            {
                ParseError::new(span, "unexpected `)`", EXPECTED_OPERAND)
                    .with_help("parentheses must contain an expression")
            }
            _ => {
                let text = self.text(&span);
                ParseError::new(span, format!("unexpected `{text}`"), EXPECTED_OPERAND)
            }
        }
    }

    /// The error when a complete operand is followed by something that is
    /// neither an operator nor what `context` allows to end it.
    fn unexpected_after_operand(&self, context: Context) -> ParseError {
        let span = self.tok.span.clone();
        let expected = match context {
            Context::Top => EXPECTED_OP_OR_END,
            Context::Group(_) => EXPECTED_OP_OR_CLOSE,
        };
        match self.tok.kind {
            TokKind::Eof => match context {
                Context::Group(open) => ParseError::new(open, "this `(` is never closed", "`)`"),
                Context::Top => ParseError::new(span, "unexpected end of expression", expected),
            },
            TokKind::RParen => {
                let err = ParseError::new(span, "unexpected `)`", expected);
                match context {
                    Context::Top => err.with_help("this `)` has no matching `(`"),
                    Context::Group(_) => err,
                }
            }
            TokKind::Comma => ParseError::new(span, "unexpected `,`", expected).with_help(
                "only function calls have an argument list, and it holds a single argument",
            ),
            kind if kind.starts_operand() => {
                let next = self.text(&span);
                let product = |text: &str, kind: TokKind| match kind {
                    TokKind::Ident if Func::from_name(text).is_some() => format!("{text}(...)"),
                    TokKind::Num(_) | TokKind::Ident => shorten(text),
                    _ => "(...)".to_owned(),
                };
                let left = match &self.prev {
                    Some(prev) => product(self.text(&prev.span), prev.kind),
                    None => "(...)".to_owned(),
                };
                let right = product(next, kind);
                ParseError::new(
                    span,
                    format!("missing operator before `{}`", shorten(next)),
                    expected,
                )
                .with_help(format!("write `{left}*{right}` for a product"))
            }
            _ => {
                let text = self.text(&span);
                ParseError::new(span, format!("unexpected `{text}`"), expected)
            }
        }
    }

    /// The error for a function name not followed by `(`.
    fn func_without_parens(&self, name: &str, span: Span) -> ParseError {
        let help = match self.tok.kind {
            TokKind::Num(_) | TokKind::Ident => {
                format!("write `{name}({})`", shorten(self.text(&self.tok.span)))
            }
            _ => format!("write `{name}(...)`"),
        };
        ParseError::new(
            span,
            format!("`{name}` is a function and needs an argument in parentheses"),
            "`(`",
        )
        .with_help(help)
    }
}

/// The error for `name(` where `name` is not a function.
fn unknown_function(name: &str, span: Span) -> ParseError {
    let err = ParseError::new(
        span,
        format!("unknown function `{name}`"),
        format!("one of the functions {FUNC_LIST}"),
    );
    err.with_help(function_help(name))
}

/// A hint for an unknown function name: a close match, a note for common
/// unsupported functions, or the list of functions.
fn function_help(name: &str) -> String {
    let lower = name.to_ascii_lowercase();
    match lower.as_str() {
        "log" => return "did you mean `ln`? (`ln` is the natural logarithm)".to_owned(),
        "pow" => return "write powers as `a^b`".to_owned(),
        "asin" | "acos" | "atan" | "atan2" | "sinh" | "cosh" | "tanh" | "abs" | "sign" | "min"
        | "max" | "floor" | "ceil" | "log10" | "log2" | "sec" | "csc" | "cot" => {
            return format!("`{name}` is not supported; the available functions are {FUNC_LIST}");
        }
        _ => {}
    }
    let close = Func::ALL
        .into_iter()
        .map(|f| (strsim::osa_distance(&lower, f.name()), f))
        .filter(|&(d, f)| d <= if f.name().len() <= 3 { 1 } else { 2 })
        .min_by_key(|&(d, _)| d)
        .map(|(_, f)| f)
        .or_else(|| Func::ALL.into_iter().find(|f| lower.starts_with(f.name())));
    match close {
        Some(f) => format!("did you mean `{}`?", f.name()),
        None => format!(
            "the available functions are {FUNC_LIST}; for a product write `{}*(...)`",
            shorten(name)
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Fully parenthesised rendering; parses back to the same tree.
    fn to_sexpr(e: &Expr) -> String {
        match &e.kind {
            ExprKind::Num(v) => format!("{v}"),
            ExprKind::Ident(name) => name.clone(),
            ExprKind::Neg(inner) => format!("(-{})", to_sexpr(inner)),
            ExprKind::Binary(op, l, r) => {
                let op = match op {
                    BinOp::Add => "+",
                    BinOp::Sub => "-",
                    BinOp::Mul => "*",
                    BinOp::Div => "/",
                    BinOp::Pow => "^",
                };
                format!("({} {op} {})", to_sexpr(l), to_sexpr(r))
            }
            ExprKind::Call { func, arg, .. } => format!("{}({})", func.name(), to_sexpr(arg)),
        }
    }

    /// The tree with every span set to `0..0`.
    fn strip(e: &Expr) -> Expr {
        let kind = match &e.kind {
            ExprKind::Num(v) => ExprKind::Num(*v),
            ExprKind::Ident(n) => ExprKind::Ident(n.clone()),
            ExprKind::Neg(x) => ExprKind::Neg(Box::new(strip(x))),
            ExprKind::Binary(op, l, r) => {
                ExprKind::Binary(*op, Box::new(strip(l)), Box::new(strip(r)))
            }
            ExprKind::Call { func, arg, .. } => ExprKind::Call {
                func: *func,
                func_span: 0..0,
                arg: Box::new(strip(arg)),
            },
        };
        Expr { kind, span: 0..0 }
    }

    /// Checks that spans lie within `src` on char boundaries and children
    /// lie within their parents.
    fn check_spans(src: &str, e: &Expr) {
        assert!(
            src.get(e.span.clone()).is_some(),
            "bad span {:?} in {src:?}",
            e.span
        );
        let inside = |c: &Expr| {
            assert!(e.span.start <= c.span.start && c.span.end <= e.span.end);
            check_spans(src, c);
        };
        match &e.kind {
            ExprKind::Num(_) | ExprKind::Ident(_) => {}
            ExprKind::Neg(x) => inside(x),
            ExprKind::Binary(_, l, r) => {
                inside(l);
                inside(r);
                assert!(l.span.end <= r.span.start);
            }
            ExprKind::Call { func_span, arg, .. } => {
                assert_eq!(func_span.start, e.span.start);
                assert!(func_span.end <= arg.span.start);
                inside(arg);
            }
        }
    }

    fn sx(src: &str) -> String {
        match parse(src) {
            Ok(e) => {
                check_spans(src, &e);
                to_sexpr(&e)
            }
            Err(err) => panic!("{src:?} failed: {err:?}"),
        }
    }

    fn err(src: &str) -> ParseError {
        match parse(src) {
            Ok(e) => panic!("{src:?} unexpectedly parsed as {}", to_sexpr(&e)),
            Err(err) => {
                assert!(
                    src.get(err.span.clone()).is_some(),
                    "bad error span {:?}",
                    err.span
                );
                err
            }
        }
    }

    #[test]
    fn precedence_and_associativity() {
        let cases = [
            ("1+2*3", "(1 + (2 * 3))"),
            ("1*2+3", "((1 * 2) + 3)"),
            ("a-b-c", "((a - b) - c)"),
            ("a/b/c", "((a / b) / c)"),
            ("a/b*c", "((a / b) * c)"),
            ("a-b+c", "((a - b) + c)"),
            ("a^b^c", "(a ^ (b ^ c))"),
            ("a**b**c", "(a ^ (b ^ c))"),
            ("a^b*c", "((a ^ b) * c)"),
            ("a*b^c", "(a * (b ^ c))"),
            ("-x^2", "(-(x ^ 2))"),
            ("-2^2", "(-(2 ^ 2))"),
            ("--x", "(-(-x))"),
            ("- - -x", "(-(-(-x)))"),
            ("+x", "x"),
            ("+-+x", "(-x)"),
            ("2^-1", "(2 ^ (-1))"),
            ("2^-x^2", "(2 ^ (-(x ^ 2)))"),
            ("2^+x", "(2 ^ x)"),
            ("a^-b*c", "((a ^ (-b)) * c)"),
            ("-a*b", "((-a) * b)"),
            ("a*-b", "(a * (-b))"),
            ("a - -b", "(a - (-b))"),
            ("a--b", "(a - (-b))"),
            ("(a+b)*c", "((a + b) * c)"),
            ("((a))", "a"),
            ("sin(q1)^2", "(sin(q1) ^ 2)"),
            ("sqrt ( x )", "sqrt(x)"),
            ("exp(-x)/ln(y)", "(exp((-x)) / ln(y))"),
            ("tan(cos(x))", "tan(cos(x))"),
            ("a1 + 2*a3*cos(q2)", "(a1 + ((2 * a3) * cos(q2)))"),
            (
                "-m*g*l*sin(q1)^2 / (1 + dq1^2)",
                "(((((-m) * g) * l) * (sin(q1) ^ 2)) / (1 + (dq1 ^ 2)))",
            ),
            ("\tx\n+\r\ny ", "(x + y)"),
            ("_a_1", "_a_1"),
            ("pi", "pi"),
        ];
        for (src, want) in cases {
            assert_eq!(sx(src), want, "for {src:?}");
        }
    }

    #[test]
    fn numbers() {
        let num = |src: &str| match parse(src).map(|e| e.kind) {
            Ok(ExprKind::Num(v)) => v,
            other => panic!("{src:?}: {other:?}"),
        };
        assert_eq!(num("1"), 1.0);
        assert_eq!(num("1.5"), 1.5);
        assert_eq!(num(".5"), 0.5);
        assert_eq!(num("2."), 2.0);
        assert_eq!(num("1e-3"), 1e-3);
        assert_eq!(num("2.5E+2"), 250.0);
        assert_eq!(num("1.e2"), 100.0);
        assert_eq!(num("007"), 7.0);
        assert_eq!(num("1e-999"), 0.0);
        assert_eq!(sx("2e-3*e"), "(0.002 * e)");
    }

    #[test]
    fn spans() {
        let e = parse("a + b*c").unwrap();
        assert_eq!(e.span, 0..7);
        let ExprKind::Binary(BinOp::Add, l, r) = &e.kind else {
            panic!()
        };
        assert_eq!((l.span.clone(), r.span.clone()), (0..1, 4..7));

        let e = parse(" -x ").unwrap();
        assert_eq!(e.span, 1..3);
        let ExprKind::Neg(x) = &e.kind else { panic!() };
        assert_eq!(x.span, 2..3);

        // Parentheses widen the inner node's span.
        let e = parse("(a+b)*c").unwrap();
        assert_eq!(e.span, 0..7);
        let ExprKind::Binary(BinOp::Mul, l, _) = &e.kind else {
            panic!()
        };
        assert_eq!(l.span, 0..5);
        let ExprKind::Binary(BinOp::Add, a, _) = &l.kind else {
            panic!()
        };
        assert_eq!(a.span, 1..2);

        let e = parse("sin( q1 )^2").unwrap();
        assert_eq!(e.span, 0..11);
        let ExprKind::Binary(BinOp::Pow, call, two) = &e.kind else {
            panic!()
        };
        assert_eq!((call.span.clone(), two.span.clone()), (0..9, 10..11));
        let ExprKind::Call {
            func: Func::Sin,
            func_span,
            arg,
        } = &call.kind
        else {
            panic!()
        };
        assert_eq!((func_span.clone(), arg.span.clone()), (0..3, 5..7));

        // Unary plus is dropped but widens the span.
        assert_eq!(
            parse("+x").unwrap(),
            Expr {
                kind: ExprKind::Ident("x".into()),
                span: 0..2
            }
        );
        assert_eq!(parse("2 ** 3").unwrap().span, 0..6);
        assert_eq!(parse("  1.5e3 ").unwrap().span, 2..7);
    }

    #[test]
    fn func_names() {
        for f in Func::ALL {
            assert_eq!(Func::from_name(f.name()), Some(f));
        }
        assert_eq!(Func::from_name("Sin"), None);
        assert_eq!(Func::from_name("log"), None);
    }

    #[test]
    fn empty() {
        for src in ["", "   ", "\n\t"] {
            let e = err(src);
            assert_eq!(e.message, "empty expression");
            assert_eq!(e.expected, "an expression");
            assert_eq!(e.span, src.len()..src.len());
        }
    }

    #[test]
    fn bad_numbers() {
        let e = err("1e999");
        assert_eq!((e.message.as_str(), e.span), ("number out of range", 0..5));
        let e = err(&format!("x + {}", "9".repeat(400)));
        assert_eq!(
            (e.message.as_str(), e.span),
            ("number out of range", 4..404)
        );
        let e = err("2e+ x");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("malformed number `2e+`", 0..3)
        );
        let e = err(". 5");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("unexpected character `.`", 0..1)
        );
    }

    #[test]
    fn long_names() {
        let ok = "a".repeat(128);
        assert_eq!(sx(&ok), ok);
        let long = format!("1 + {}", "b".repeat(129));
        let e = err(&long);
        assert_eq!(e.span, 4..133);
        assert!(e.message.contains("too long"), "{}", e.message);
    }

    #[test]
    fn unknown_functions() {
        let e = err("1 + sni(x)");
        assert_eq!(e.message, "unknown function `sni`");
        assert_eq!(e.span, 4..7);
        assert_eq!(e.help.as_deref(), Some("did you mean `sin`?"));
        assert_eq!(err("coss(x)").help.as_deref(), Some("did you mean `cos`?"));
        assert_eq!(err("Sqrt(x)").help.as_deref(), Some("did you mean `sqrt`?"));
        assert_eq!(err("sine(x)").help.as_deref(), Some("did you mean `sin`?"));
        assert_eq!(
            err("cosine(x)").help.as_deref(),
            Some("did you mean `cos`?")
        );
        assert!(
            err("log(x)")
                .help
                .unwrap()
                .starts_with("did you mean `ln`?")
        );
        assert!(err("atan(x)").help.unwrap().contains("not supported"));
        let e = err("foo (x)");
        assert_eq!(e.message, "unknown function `foo`");
        let help = e.help.unwrap();
        assert!(
            help.contains("`sin`, `cos`, `tan`, `exp`, `ln` and `sqrt`"),
            "{help}"
        );
        // Short names are not "corrected" to unrelated functions.
        assert!(err("q1(x)").help.unwrap().contains("available functions"));
    }

    #[test]
    fn function_without_parens() {
        let e = err("sin q1");
        assert_eq!(
            e.message,
            "`sin` is a function and needs an argument in parentheses"
        );
        assert_eq!(e.span, 0..3);
        assert_eq!(e.help.as_deref(), Some("write `sin(q1)`"));
        let e = err("x + cos");
        assert_eq!(
            e.message,
            "`cos` is a function and needs an argument in parentheses"
        );
        assert_eq!(e.span, 4..7);
        assert_eq!(err("ln^2").span, 0..2);
    }

    #[test]
    fn call_arguments() {
        let e = err("sin(a, b)");
        assert_eq!(e.message, "functions take exactly one argument");
        assert_eq!(e.span, 5..6);
        let e = err("exp()");
        assert_eq!(e.message, "`exp` needs an argument");
        assert_eq!(e.span, 3..5);
        let e = err("sqrt(x");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("this `(` is never closed", 4..5)
        );
        let e = err("(a, b)");
        assert_eq!((e.message.as_str(), e.span), ("unexpected `,`", 2..3));
    }

    #[test]
    fn implicit_multiplication() {
        for (src, span) in [
            ("2 x", 2..3),
            ("2(x)", 1..2),
            ("(a)(b)", 3..4),
            ("x y", 2..3),
            ("2x", 1..2),
            ("(a b)", 3..4),
        ] {
            let e = err(src);
            assert!(
                e.message.starts_with("missing operator before"),
                "{src}: {}",
                e.message
            );
            assert_eq!(e.span, span, "{src}");
        }
        let e = err("2 x");
        assert_eq!(e.message, "missing operator before `x`");
        assert_eq!(
            e.expected,
            "an operator (`+ - * / ^`) or the end of the expression"
        );
        assert_eq!(e.help.as_deref(), Some("write `2*x` for a product"));
        assert_eq!(
            err("(a)(b)").help.as_deref(),
            Some("write `(...)*(...)` for a product")
        );
        assert_eq!(
            err("2 sin(x)").help.as_deref(),
            Some("write `2*sin(...)` for a product")
        );
        assert_eq!(err("sin(a b)").expected, "an operator (`+ - * / ^`) or `)`");
    }

    #[test]
    fn bad_characters() {
        let e = err("a × b");
        assert_eq!(e.message, "unexpected character `×`");
        assert_eq!(e.span, 2..4);
        assert_eq!(e.help.as_deref(), Some("write `*` for multiplication"));
        let e = err("2*π");
        assert_eq!(e.message, "unexpected character `π`");
        assert_eq!(e.span, 2..4);
        assert_eq!(e.help.as_deref(), Some("write `pi`"));
        let e = err("x\u{a0}+ y");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("unexpected character U+00A0", 1..3)
        );
        let e = err("🤖");
        assert_eq!(e.span, 0..4);
        assert_eq!(err("a = b").span, 2..3);
        assert_eq!(
            err("θ").help.as_deref(),
            Some("names may only contain ASCII letters, digits and `_`")
        );
    }

    #[test]
    fn parentheses() {
        let e = err("(a + b");
        assert_eq!(e.message, "this `(` is never closed");
        assert_eq!(e.span, 0..1);
        assert_eq!(e.expected, "`)`");
        let e = err("x * ((a + b) - c");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("this `(` is never closed", 4..5)
        );
        let e = err("a + b)");
        assert_eq!(e.message, "unexpected `)`");
        assert_eq!(e.span, 5..6);
        assert_eq!(e.expected, EXPECTED_OP_OR_END);
        let e = err(")");
        assert_eq!(
            (e.message.as_str(), e.span, e.expected.as_str()),
            ("unexpected `)`", 0..1, EXPECTED_OPERAND)
        );
        let e = err("()");
        assert_eq!((e.message.as_str(), e.span), ("unexpected `)`", 1..2));
        assert_eq!(
            e.help.as_deref(),
            Some("parentheses must contain an expression")
        );
    }

    #[test]
    fn missing_operands() {
        let e = err("a +");
        assert_eq!(e.message, "unexpected end of expression");
        assert_eq!(e.span, 3..3);
        assert_eq!(e.expected, "a number, a name, `(` or `-`");
        assert_eq!(err("x^ ").span, 3..3);
        let e = err("a * * b");
        assert_eq!((e.message.as_str(), e.span), ("unexpected `*`", 4..5));
        let e = err("a *** b");
        assert_eq!((e.message.as_str(), e.span), ("unexpected `*`", 4..5));
        assert_eq!(err("*a").span, 0..1);
        assert_eq!(err("a + ,").message, "unexpected `,`");
    }

    #[test]
    fn constants_must_be_finite() {
        let e = err("q1 + 2^99999999");
        assert_eq!(
            (e.message.as_str(), e.span.clone()),
            ("the constant `2^99999999` overflows to infinity", 5..15)
        );
        let e = err("a*(1/0)");
        assert_eq!(e.message, "the constant `(1/0)` overflows to infinity");
        assert_eq!(
            (e.span.clone(), e.help.as_deref()),
            (2..7, Some("this divides by zero"))
        );
        assert_eq!(err("1e200*1e200").span, 0..11);
        assert_eq!(
            err("-(1e300*1e300)").message,
            "the constant `(1e300*1e300)` overflows to infinity"
        );
        assert_eq!(
            err("q1 - ln(0)").message,
            "the constant `ln(0)` overflows to -infinity"
        );
        assert_eq!(
            err("sqrt(-1)").message,
            "the constant `sqrt(-1)` is not a number"
        );
        assert_eq!(err("0/0").message, "the constant `0/0` is not a number");
        // The innermost, leftmost constant that overflows is reported.
        assert_eq!(err("exp(exp(1000))").span, 4..13);
        assert_eq!(err("(2^9999)^2 + 1/0").span, 0..8);
        // Underflow and large finite values are fine; names are not known here.
        let e = err("q1/(2 - 2) + 1");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("division by zero: `(2 - 2)` is 0", 3..10)
        );
        assert_eq!(err("sin(q1)/0").span, 8..9);
        for ok in [
            "0.5^99999999",
            "1e308",
            "2^1023",
            "a/b",
            "0/a",
            "q1^1e6",
            "(q1 + 1)^-1e6",
            "2^q1",
        ] {
            assert!(parse(ok).is_ok(), "{ok}");
        }
    }

    #[test]
    fn huge_exponents_on_variables() {
        let e = err("q1^1e308");
        assert_eq!(
            (e.message.as_str(), e.span),
            ("exponent `1e308` is too large", 3..8)
        );
        assert_eq!(err("(q1+1)^(2*1e6)").span, 7..14);
        assert_eq!(err("sin(q1)^-1000001").span, 8..16);
        assert!(err("x^1e308").help.is_some());
    }

    fn nested(n: usize) -> String {
        format!("{}x{}", "(".repeat(n), ")".repeat(n))
    }

    #[test]
    fn depth_limit() {
        let too_deep = format!("expression nested too deeply (more than {MAX_DEPTH} levels)");
        assert_eq!(sx(&nested(MAX_DEPTH)), "x");
        let e = err(&nested(MAX_DEPTH + 1));
        assert_eq!((e.message.as_str(), e.span), (too_deep.as_str(), 200..201));
        let minus = |n: usize| format!("{}x", "-".repeat(n));
        assert!(parse(&minus(MAX_DEPTH)).is_ok());
        assert_eq!(err(&minus(MAX_DEPTH + 1)).message, too_deep);
        let pow = |n: usize| format!("{}x", "x^".repeat(n));
        assert!(parse(&pow(MAX_DEPTH)).is_ok());
        assert_eq!(err(&pow(MAX_DEPTH + 1)).message, too_deep);
        let calls = |n: usize| format!("{}x{}", "sin(".repeat(n), ")".repeat(n));
        assert!(parse(&calls(MAX_DEPTH)).is_ok());
        assert_eq!(err(&calls(MAX_DEPTH + 1)).message, too_deep);
        // Mixed nesting counts every level.
        assert_eq!(err(&format!("{}x", "(-".repeat(101))).message, too_deep);
    }

    #[test]
    fn small_stack_is_enough() {
        // The parser does not recurse: maximal nesting parses on a tiny stack.
        let worker = std::thread::Builder::new().stack_size(64 * 1024).spawn(|| {
            let n = MAX_DEPTH;
            [
                nested(n),
                format!("{}x", "-".repeat(n)),
                format!("{}x", "x^".repeat(n)),
                format!("{}x{}", "sin(".repeat(n), ")".repeat(n)),
            ]
            .iter()
            .all(|src| parse(src).is_ok())
        });
        assert!(worker.unwrap().join().unwrap());
    }

    #[test]
    fn huge_inputs_fail_cleanly() {
        for src in [
            nested(10_000),
            format!("{}x", "-".repeat(10_000)),
            format!("{}x", "x^".repeat(10_000)),
            format!("{}x", "2**-".repeat(10_000)),
            format!("{}x", "sin(".repeat(10_000)),
            "(".repeat(MAX_LEN),
        ] {
            let e = err(&src);
            assert!(e.message.contains("nested too deeply"), "{}", e.message);
        }
    }

    #[test]
    fn long_chains() {
        // Long, flat sums are fine up to the tree-height cap...
        let sum = vec!["a1*q1"; 900].join(" + ");
        assert!(parse(&sum).is_ok());
        // ...and beyond it fail cleanly instead of building huge trees.
        for src in [
            format!("{}a", "a+".repeat(49_999)),
            format!("{}a", "a/".repeat(49_999)),
        ] {
            assert_eq!(src.len(), MAX_LEN - 1);
            let e = err(&src);
            assert!(e.message.contains("too complex"), "{}", e.message);
        }
        let e = err(&format!("1{}", " - 2".repeat(MAX_HEIGHT)));
        assert_eq!(e.span, 4 * MAX_HEIGHT - 2..4 * MAX_HEIGHT - 1);
    }

    #[test]
    fn tallest_trees_are_usable() {
        // The height cap keeps derived (recursive) impls within a test
        // thread's stack even in unoptimised builds.
        let src = format!("{}x", "x-".repeat(MAX_HEIGHT - 1));
        let e = parse(&src).unwrap();
        let copy = e.clone();
        assert_eq!(copy, e);
        assert!(format!("{e:?}").len() > src.len());
        assert!(parse(&format!("{src}-x")).is_err());
    }

    #[test]
    fn too_long() {
        let e = err(&"x".repeat(MAX_LEN + 1));
        assert_eq!(
            (e.message.as_str(), e.span),
            ("expression is too long", 0..0)
        );
        // Exactly MAX_LEN is allowed (the name is then too long, which is a different error).
        assert!(
            err(&"x".repeat(MAX_LEN))
                .message
                .contains("name is too long")
        );
    }

    #[test]
    fn error_display() {
        let e = err("a +");
        assert_eq!(e.to_string(), "unexpected end of expression");
        let _: &dyn std::error::Error = &e;
    }

    fn leaf() -> impl Strategy<Value = Expr> {
        let num = prop_oneof![
            (0u32..1000).prop_map(f64::from),
            0.0f64..1e6,
            (1e-12f64..1e12),
        ];
        prop_oneof![
            num.prop_map(|v| Expr {
                kind: ExprKind::Num(v),
                span: 0..0
            }),
            "[a-z_][a-z0-9_]{0,6}"
                .prop_filter("function names are reserved", |s| Func::from_name(s)
                    .is_none())
                .prop_map(|s| Expr {
                    kind: ExprKind::Ident(s),
                    span: 0..0
                }),
        ]
    }

    fn arb_expr() -> impl Strategy<Value = Expr> {
        let op = prop_oneof![
            Just(BinOp::Add),
            Just(BinOp::Sub),
            Just(BinOp::Mul),
            Just(BinOp::Div),
            Just(BinOp::Pow)
        ];
        let func = proptest::sample::select(Func::ALL.to_vec());
        let tree = leaf().prop_recursive(8, 96, 2, move |inner| {
            prop_oneof![
                inner.clone().prop_map(|x| Expr {
                    kind: ExprKind::Neg(Box::new(x)),
                    span: 0..0
                }),
                (op.clone(), inner.clone(), inner.clone()).prop_map(|(op, l, r)| Expr {
                    kind: ExprKind::Binary(op, Box::new(l), Box::new(r)),
                    span: 0..0
                }),
                (func.clone(), inner).prop_map(|(func, arg)| Expr {
                    kind: ExprKind::Call {
                        func,
                        func_span: 0..0,
                        arg: Box::new(arg)
                    },
                    span: 0..0
                }),
            ]
        });
        // Trees whose constant parts overflow do not parse back.
        tree.prop_filter("constant parts must be finite", |e| {
            check_constants("", e).is_ok()
        })
    }

    /// Parses arbitrary input, checking that results are well formed.
    fn total(src: &str) {
        match parse(src) {
            Ok(e) => check_spans(src, &e),
            Err(e) => {
                assert!(
                    src.get(e.span.clone()).is_some(),
                    "bad error span {:?} for {src:?}",
                    e.span
                );
                assert!(!e.message.is_empty() && !e.expected.is_empty());
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            failure_persistence: None,
            // Fixed seed: the same cases on every run (tests stay deterministic).
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0004),
            ..ProptestConfig::default()
        })]

        #[test]
        fn never_panics_on_unicode(src in any::<String>()) {
            total(&src);
        }

        #[test]
        fn never_panics_on_chars(chars in proptest::collection::vec(any::<char>(), 0..64)) {
            total(&chars.into_iter().collect::<String>());
        }

        #[test]
        fn never_panics_on_operator_soup(src in "[-+*/^() .0-9a-z]{0,200}") {
            total(&src);
        }

        #[test]
        fn never_panics_on_token_soup(src in "(sin|cos|ln|q1|pi|e|2e|1e-3|\\.5|[-+*/^(),. \t×π]){0,80}") {
            total(&src);
        }

        #[test]
        fn parenthesised_print_round_trips(e in arb_expr()) {
            let printed = to_sexpr(&e);
            let parsed = parse(&printed).map_err(|err| TestCaseError::fail(format!("{printed}: {err:?}")))?;
            check_spans(&printed, &parsed);
            prop_assert_eq!(strip(&parsed), e);
            prop_assert_eq!(parsed.span, 0..printed.len());
        }
    }
}
