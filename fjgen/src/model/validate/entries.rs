//! One entry of the file (a number or an expression string): parsing it,
//! mapping its spans into the file, checking the symbols it uses against
//! where it is written, and evaluating a constant one.

use toml::Spanned;

use super::super::SrcExpr;
use super::super::diag::{self, FileSpan};
use super::super::expr::{self, EvalError, Expr, ExprKind, eval_f64};
use super::super::file::{RawEntry, RawMatrix, RawVector};
use super::{HelpMut, MAX_JOINTS, Params, Scope, Validator};

impl Validator<'_> {
    /// A constant number of the file (a scenario or reference value): a
    /// TOML number or a constant expression of `pi` and the parameters.
    /// Returns the value and whether the file gave a plain number; a value
    /// that is not finite is reported as `what`.
    pub(in crate::model) fn const_value(
        &mut self,
        raw: &Spanned<RawEntry>,
        what: &str,
        field: &str,
        params: &Params,
    ) -> Option<(f64, bool)> {
        if let RawEntry::Number(x) = raw.get_ref() {
            let x = *x;
            return self
                .finite(&Spanned::new(raw.span(), x), what)
                .then_some((x, true));
        }
        let src = self.entry(raw, field, Scope::Constants, params, MAX_JOINTS)?;
        let lookup = |n: &str| params.values.get(n).copied();
        let v = self.eval_const(&src, &lookup)?;
        if v.is_finite() {
            Some((v, false))
        } else {
            self.err(
                src.span.clone(),
                format!("{what} is not finite"),
                format!("evaluates to {v}"),
            );
            None
        }
    }

    /// Reports a non-finite number; true if finite.
    pub(super) fn finite(&mut self, value: &Spanned<f64>, what: &str) -> bool {
        let x = *value.get_ref();
        if x.is_finite() {
            return true;
        }
        self.err(
            value.span(),
            format!("{what} is not a finite number"),
            format!("found {x}"),
        )
        .with_help_mut("use a finite number".to_owned());
        false
    }

    /// Parses and checks one entry; `None` if it has errors (reported).
    pub(in crate::model) fn entry(
        &mut self,
        raw: &Spanned<RawEntry>,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Option<SrcExpr> {
        let src = self.parse_entry(raw, field)?;
        let before = self.errors.len();
        self.check_symbols(&src, field, scope, params, n);
        (self.errors.len() == before).then_some(src)
    }

    /// Parses one entry (a number, or an expression string) without
    /// checking its symbols; `None` if it has errors (reported).
    pub(super) fn parse_entry(&mut self, raw: &Spanned<RawEntry>, field: &str) -> Option<SrcExpr> {
        let span = raw.span();
        let src = match raw.get_ref() {
            RawEntry::Number(x) => {
                let text = self.source.get(span.clone()).unwrap_or("").to_owned();
                if !x.is_finite() {
                    self.err(
                        span,
                        format!("entry of `{field}` is not a finite number"),
                        format!("found {x}"),
                    );
                    return None;
                }
                SrcExpr {
                    expr: Expr {
                        kind: ExprKind::Num(*x),
                        span: 0..text.len(),
                    },
                    text,
                    span: span.clone(),
                    content_start: Some(span.start),
                }
            }
            RawEntry::Text(text) => {
                let content_start = string_content_start(self.source, &span, text);
                match expr::parse(text) {
                    Ok(expr) => SrcExpr {
                        expr,
                        text: text.clone(),
                        span,
                        content_start,
                    },
                    Err(pe) => {
                        let tmp = SrcExpr {
                            expr: Expr {
                                kind: ExprKind::Num(0.0),
                                span: 0..0,
                            },
                            text: text.clone(),
                            span,
                            content_start,
                        };
                        let at = tmp.file_span(&pe.span);
                        let at = if at.is_empty() && content_start.is_some() {
                            // Point at one character (or the closing quote).
                            at.start..(at.start + 1).min(tmp.span.end)
                        } else {
                            at
                        };
                        let e = self.err(
                            at,
                            format!("invalid expression in `{field}`: {}", pe.message),
                            if pe.expected.is_empty() {
                                pe.message.clone()
                            } else {
                                format!("expected {}", pe.expected)
                            },
                        );
                        e.help = pe.help.clone();
                        if content_start.is_none() {
                            e.notes.push(format!("in the expression \"{text}\""));
                        }
                        return None;
                    }
                }
            }
        };
        Some(src)
    }

    pub(super) fn check_symbols(
        &mut self,
        src: &SrcExpr,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) {
        let mut stack = vec![&src.expr];
        let mut found: Vec<(&str, &expr::Span)> = Vec::new();
        while let Some(e) = stack.pop() {
            match &e.kind {
                ExprKind::Num(x) => {
                    if !x.is_finite() {
                        self.err(
                            src.file_span(&e.span),
                            format!("number in `{field}` is not finite"),
                            "too large for f64",
                        );
                    }
                }
                ExprKind::Ident(name) => found.push((name, &e.span)),
                ExprKind::Neg(a) => stack.push(a),
                ExprKind::Binary(_, a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
                ExprKind::Call { arg, .. } => stack.push(arg),
            }
        }
        for (name, span) in found {
            let at = src.file_span(span);
            if name == "pi"
                || params.names.iter().any(|p| p == name)
                || params.later.contains_key(name)
            {
                continue;
            }
            let joint = joint_index(name, "q");
            let vel = joint_index(name, "dq");
            match (joint, vel, scope) {
                (Some(i), _, Scope::Positions | Scope::Velocities)
                | (_, Some(i), Scope::Velocities)
                    if (1..=n).contains(&i) => {}
                (Some(i), _, Scope::Constants | Scope::Parameter)
                | (_, Some(i), Scope::Constants | Scope::Parameter)
                    if (1..=n).contains(&i) =>
                {
                    let help = match (scope, field) {
                        (Scope::Parameter, _) => "a parameter is a constant: use numbers, `pi` and the parameters above it".to_owned(),
                        (_, "stiffness" | "actuator_inertia" | "actuator_damping") => format!(
                            "`{field}` is a constant diagonal: use numbers, parameters and `pi` only"
                        ),
                        _ => format!(
                            "`{field}` is a constant: use numbers, parameters and `pi` only"
                        ),
                    };
                    let message = match scope {
                        Scope::Parameter => {
                            format!("parameter `{field}` must be constant, but uses `{name}`")
                        }
                        _ => format!("`{field}` must be constant, but uses `{name}`"),
                    };
                    self.err(at, message, "joint variable").with_help_mut(help);
                }
                (_, Some(i), _) if (1..=n).contains(&i) => {
                    self.err(
                        at,
                        format!("link velocity `{name}` is not allowed in `{field}`"),
                        "velocity",
                    )
                    .with_help_mut(format!(
                        "only `coriolis` may use the link velocities dq1..dq{n}"
                    ));
                }
                (Some(i), _, _) | (_, Some(i), _) => {
                    let prefix = if vel.is_some() { "dq" } else { "q" };
                    let e = self.err(
                        at,
                        format!("unknown symbol `{name}`"),
                        format!(
                            "this model has {n} joint{}: {prefix}1..{prefix}{n}",
                            if n == 1 { "" } else { "s" }
                        ),
                    );
                    if prefix == "q" && (11..=10 + n).contains(&i) {
                        e.help = Some(format!(
                            "the paper's q1{} is written `q{}` here",
                            i - 10,
                            i - 10
                        ));
                    } else {
                        e.notes
                            .push(format!("`{name}` exceeds the joint count `joints = {n}`"));
                    }
                }
                _ => {
                    let mut candidates: Vec<String> = params.names.clone();
                    candidates.push("pi".to_owned());
                    if !matches!(scope, Scope::Constants | Scope::Parameter) {
                        candidates.extend((1..=n).map(|i| format!("q{i}")));
                    }
                    if scope == Scope::Velocities {
                        candidates.extend((1..=n).map(|i| format!("dq{i}")));
                    }
                    let help = diag::closest(name, candidates.iter().map(String::as_str))
                        .map(|c| format!("did you mean `{c}`?"));
                    let label = match scope {
                        Scope::Constants => "not a parameter",
                        Scope::Parameter => "not a parameter defined above",
                        _ => "not a parameter or joint variable",
                    };
                    let e = self.err(at, format!("unknown symbol `{name}`"), label);
                    e.help = help;
                    if e.help.is_none() {
                        e.help = Some(if params.names.is_empty() {
                            "declare it in a `[parameters]` table".to_owned()
                        } else {
                            format!(
                                "declare it in `[parameters]` (known: {})",
                                params.names.join(", ")
                            )
                        });
                    }
                }
            }
        }
    }

    pub(super) fn vector_entries(
        &mut self,
        raw: &RawVector,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Vec<Option<SrcExpr>> {
        raw.get_ref()
            .iter()
            .map(|e| self.entry(e, field, scope, params, n))
            .collect()
    }

    pub(super) fn matrix_entries(
        &mut self,
        raw: &RawMatrix,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Vec<Vec<Option<SrcExpr>>> {
        raw.get_ref()
            .iter()
            .map(|row| {
                row.get_ref()
                    .iter()
                    .map(|e| self.entry(e, field, scope, params, n))
                    .collect()
            })
            .collect()
    }

    /// The value of a constant expression. An unknown name (or a parameter
    /// with a bad value) has been reported already; anything else is
    /// reported here.
    pub(in crate::model) fn eval_const(
        &mut self,
        src: &SrcExpr,
        lookup: &impl Fn(&str) -> Option<f64>,
    ) -> Option<f64> {
        match eval_f64(&src.expr, lookup) {
            Ok(v) => Some(v),
            Err(EvalError::UnknownSymbol { .. }) => None,
            Err(e @ EvalError::TooDeep { .. }) => {
                self.err(src.span.clone(), e.to_string(), "simplify this expression");
                None
            }
        }
    }

    /// A constant entry's value (numbers or expressions of parameters),
    /// reported as `field` if it is not finite.
    pub(in crate::model) fn constant(
        &mut self,
        raw: &Spanned<RawEntry>,
        field: &str,
        params: &Params,
    ) -> Option<f64> {
        let src = self.entry(raw, field, Scope::Constants, params, MAX_JOINTS)?;
        let lookup = |name: &str| params.values.get(name).copied();
        let value = self.eval_const(&src, &lookup)?;
        if value.is_finite() {
            Some(value)
        } else {
            self.err(
                src.span.clone(),
                format!("`{field}` is not finite"),
                format!("evaluates to {value}"),
            );
            None
        }
    }
}

/// Every name an expression uses, with its span in the expression text
/// (iterative: expressions may nest up to the parser's limit).
pub(super) fn identifiers(e: &Expr) -> Vec<(&str, &expr::Span)> {
    let mut out = Vec::new();
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match &e.kind {
            ExprKind::Num(_) => {}
            ExprKind::Ident(name) => out.push((name.as_str(), &e.span)),
            ExprKind::Neg(a) => stack.push(a),
            ExprKind::Binary(_, a, b) => {
                stack.push(b);
                stack.push(a);
            }
            ExprKind::Call { arg, .. } => stack.push(arg),
        }
    }
    out
}

/// 1-based line of a byte offset.
pub(super) fn line_of(source: &str, offset: usize) -> usize {
    source
        .get(..offset.min(source.len()))
        .map_or(1, |b| b.matches('\n').count() + 1)
}

/// `q7` → 7 for prefix "q"; `None` if not of that form.
fn joint_index(name: &str, prefix: &str) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 6 {
        return None;
    }
    digits.parse().ok()
}

/// Where the content of a TOML string starts in the file, if the file holds
/// the value verbatim (no escapes, no trimmed newline).
fn string_content_start(source: &str, span: &FileSpan, value: &str) -> Option<usize> {
    let raw = source.get(span.clone())?;
    let delim = if raw.starts_with("\"\"\"") || raw.starts_with("'''") {
        3
    } else if raw.starts_with('"') || raw.starts_with('\'') {
        1
    } else {
        return None;
    };
    if raw.len() < 2 * delim {
        return None;
    }
    let inner = raw.get(delim..raw.len() - delim)?;
    let mut offset = delim;
    let mut inner = inner;
    if delim == 3 {
        // TOML trims a newline right after the opening delimiter.
        if let Some(rest) = inner.strip_prefix("\r\n") {
            inner = rest;
            offset += 2;
        } else if let Some(rest) = inner.strip_prefix('\n') {
            inner = rest;
            offset += 1;
        }
    }
    (inner == value).then_some(span.start + offset)
}
