//! The parser: an operator-precedence (Pratt-style) parser over the
//! lexer's tokens, with explicit operand and operator stacks instead of
//! recursion, and its error messages.

use super::lex::{Lexer, TokKind, Token};
use super::{BinOp, Expr, ExprKind, Func, MAX_DEPTH, MAX_HEIGHT, ParseError, Span, shorten};

pub(super) const EXPECTED_OPERAND: &str = "a number, a name, `(` or `-`";
pub(super) const EXPECTED_OP_OR_END: &str =
    "an operator (`+ - * / ^`) or the end of the expression";
pub(super) const EXPECTED_OP_OR_CLOSE: &str = "an operator (`+ - * / ^`) or `)`";
pub(super) const FUNC_LIST: &str = "`sin`, `cos`, `tan`, `exp`, `ln` and `sqrt`";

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
pub(super) struct Parser<'a> {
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
    pub(super) fn new(src: &'a str) -> Result<Self, ParseError> {
        let mut lexer = Lexer::new(src);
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

    /// Whether the input is used up (before parsing: whether it is empty).
    pub(super) fn at_end(&self) -> bool {
        self.tok.kind == TokKind::Eof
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
    pub(super) fn parse_all(&mut self) -> Result<Expr, ParseError> {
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
