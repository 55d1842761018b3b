//! Evaluation over f64, in one walk that serves two ends: the value of an
//! expression of the file's constants ([`eval_f64`]), and the parser's
//! check that the constant parts of a tree are finite ([`check_constants`],
//! where names are not known yet). The walk is bottom-up with explicit
//! stacks, so it never recurses however deep the tree.

use core::fmt;

use super::{BinOp, Expr, ExprKind, MAX_EXPONENT, ParseError, Span, shorten};

/// What a walk does at each node besides computing its value.
trait Visit {
    type Error;

    /// The value of a name; `None` leaves it (and what uses it) unknown.
    fn name(&self, name: &str) -> Option<f64>;

    /// Called before the node's operands, with its depth (the root's is 0).
    fn enter(&mut self, _node: &Expr, _depth: usize) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Called after the node's operands, with their values and its own.
    fn leave(
        &mut self,
        node: &Expr,
        operands: &[Option<f64>],
        value: Option<f64>,
    ) -> Result<(), Self::Error>;
}

/// The value of `root`, visiting every node left to right: a number is
/// itself, a name what [`Visit::name`] says, an operation on known
/// operands its result, and anything with an unknown operand unknown. The
/// first error of the visitor stops the walk.
fn walk<V: Visit>(root: &Expr, visit: &mut V) -> Result<Option<f64>, V::Error> {
    // (node, depth, whether its operands are done)
    let mut todo: Vec<(&Expr, usize, bool)> = vec![(root, 0, false)];
    let mut values: Vec<Option<f64>> = Vec::new();
    while let Some((e, depth, operands_done)) = todo.pop() {
        if !operands_done {
            visit.enter(e, depth)?;
            todo.push((e, depth, true));
            match &e.kind {
                ExprKind::Num(_) | ExprKind::Ident(_) => {}
                ExprKind::Neg(a) | ExprKind::Call { arg: a, .. } => {
                    todo.push((a, depth + 1, false));
                }
                ExprKind::Binary(_, a, b) => {
                    todo.push((b, depth + 1, false));
                    todo.push((a, depth + 1, false));
                }
            }
            continue;
        }
        let arity = match &e.kind {
            ExprKind::Num(_) | ExprKind::Ident(_) => 0,
            ExprKind::Neg(_) | ExprKind::Call { .. } => 1,
            ExprKind::Binary(..) => 2,
        };
        let first = values.len().saturating_sub(arity);
        let operands = &values[first..];
        let value = match (&e.kind, operands) {
            (ExprKind::Num(x), _) => Some(*x),
            (ExprKind::Ident(name), _) => visit.name(name),
            (ExprKind::Neg(_), &[a]) => a.map(|a| -a),
            (ExprKind::Call { func, .. }, &[a]) => a.map(|a| func.apply_f64(a)),
            (ExprKind::Binary(op, ..), &[Some(a), Some(b)]) => Some(match op {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
                BinOp::Pow => a.powf(b),
            }),
            _ => None,
        };
        visit.leave(e, operands, value)?;
        values.truncate(first);
        values.push(value);
    }
    Ok(values.pop().flatten())
}

/// Why [`eval_f64`] could not evaluate an expression (spans are within the
/// expression text).
#[derive(Debug, Clone, PartialEq)]
pub enum EvalError {
    /// `lookup` knows no value for this name.
    UnknownSymbol { name: String, span: Span },
    /// Deeper than [`eval_f64`] evaluates.
    TooDeep { span: Span },
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::UnknownSymbol { name, .. } => write!(f, "unknown symbol `{name}`"),
            EvalError::TooDeep { .. } => f.write_str("expression nested too deeply to evaluate"),
        }
    }
}

impl std::error::Error for EvalError {}

/// Deepest node [`eval_f64`] evaluates. Parsed trees are far shallower (see
/// the module docs of [`super`]); a tree built by hand may not be.
const MAX_EVAL_DEPTH: usize = 4096;

/// [`eval_f64`]'s visitor: `pi` and the looked-up names are known, any
/// other name is an error.
struct Values<'l, L> {
    lookup: &'l L,
}

impl<L: Fn(&str) -> Option<f64>> Visit for Values<'_, L> {
    type Error = EvalError;

    fn name(&self, name: &str) -> Option<f64> {
        if name == "pi" {
            Some(core::f64::consts::PI)
        } else {
            (self.lookup)(name)
        }
    }

    fn enter(&mut self, node: &Expr, depth: usize) -> Result<(), EvalError> {
        if depth > MAX_EVAL_DEPTH {
            return Err(EvalError::TooDeep {
                span: node.span.clone(),
            });
        }
        Ok(())
    }

    fn leave(
        &mut self,
        node: &Expr,
        _operands: &[Option<f64>],
        value: Option<f64>,
    ) -> Result<(), EvalError> {
        match (&node.kind, value) {
            (ExprKind::Ident(name), None) => Err(EvalError::UnknownSymbol {
                name: name.clone(),
                span: node.span.clone(),
            }),
            _ => Ok(()),
        }
    }
}

/// Evaluates an expression over f64; `pi` is built in and every other name
/// is looked up. The result may be non-finite (e.g. `ln(-1)`).
pub fn eval_f64(expr: &Expr, lookup: &impl Fn(&str) -> Option<f64>) -> Result<f64, EvalError> {
    let value = walk(expr, &mut Values { lookup })?;
    // Every name was known (an unknown one stopped the walk), so every
    // node, the root included, has a value.
    Ok(value.unwrap_or(f64::NAN))
}

/// [`check_constants`]' visitor: no name is known, so only the constant
/// parts have values.
struct Constants<'s> {
    src: &'s str,
}

impl Constants<'_> {
    fn text(&self, span: &Span) -> String {
        shorten(self.src.get(span.clone()).unwrap_or(""))
    }
}

impl Visit for Constants<'_> {
    type Error = ParseError;

    fn name(&self, _name: &str) -> Option<f64> {
        None
    }

    fn leave(
        &mut self,
        node: &Expr,
        operands: &[Option<f64>],
        value: Option<f64>,
    ) -> Result<(), ParseError> {
        let mut divides_by_zero = false;
        if let (ExprKind::Binary(op, _, rhs), &[x, y]) = (&node.kind, operands) {
            if let (BinOp::Pow, None, Some(p)) = (op, x, y)
                && p.abs() > MAX_EXPONENT
            {
                return Err(ParseError::new(
                    rhs.span.clone(),
                    format!("exponent `{}` is too large", self.text(&rhs.span)),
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
                    format!("division by zero: `{}` is 0", self.text(&rhs.span)),
                    "a divisor that is not zero",
                ));
            }
        }
        if let Some(v) = value.filter(|v| !v.is_finite()) {
            let what = if v.is_nan() {
                "is not a number".to_owned()
            } else {
                format!("overflows to {}infinity", if v < 0.0 { "-" } else { "" })
            };
            let mut err = ParseError::new(
                node.span.clone(),
                format!("the constant `{}` {what}", self.text(&node.span)),
                "a constant that is finite in f64 (at most about 1.8e308 in magnitude)",
            );
            if divides_by_zero {
                err = err.with_help("this divides by zero");
            }
            return Err(err);
        }
        Ok(())
    }
}

/// Evaluates the constant parts of the tree (numbers only; names are not
/// known here) and rejects a constant that is not finite (`2^99999999`,
/// `1/0`, `ln(0)`, `sqrt(-1)`) and a huge constant exponent on a base that
/// varies (`q1^1e308`), the innermost and leftmost first.
pub(super) fn check_constants(src: &str, root: &Expr) -> Result<(), ParseError> {
    walk(root, &mut Constants { src }).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_f64_evaluates() {
        let e = super::super::parse("2*a + sqrt(4) - pi/pi").unwrap();
        let v = eval_f64(&e, &|n: &str| (n == "a").then_some(1.5)).unwrap();
        assert_eq!(v, 4.0);
        let e = super::super::parse("b").unwrap();
        assert!(eval_f64(&e, &|_: &str| None).is_err());
    }
}
