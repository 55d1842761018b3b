//! A tiny expression tree that knows Rust's operator precedence, so the
//! emitted code carries exactly the parentheses it needs.

use proc_macro2::{Ident, Span, TokenStream};
use quote::{ToTokens, quote};

/// Binary arithmetic operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Op {
    Add,
    Sub,
    Mul,
    Div,
}

impl Op {
    fn prec(self) -> u8 {
        match self {
            Op::Add | Op::Sub => PREC_SUM,
            Op::Mul | Op::Div => PREC_PRODUCT,
        }
    }
}

const PREC_SUM: u8 = 1;
const PREC_PRODUCT: u8 = 2;
const PREC_UNARY: u8 = 3;
const PREC_POSTFIX: u8 = 4;

/// An expression of the emitted code.
#[derive(Clone, Debug)]
pub(super) enum Expr {
    /// Anything that binds like a path, field read or call: a name, a
    /// literal, `T::from(..)`, a parenthesised group.
    Atom(TokenStream),
    /// `receiver.method(arg?)`.
    Method(Box<Expr>, &'static str, Option<Box<Expr>>),
    /// `receiver.mul_add(a, b)`, `receiver · a + b` (`Real::mul_add`).
    MulAdd(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `-x`.
    Neg(Box<Expr>),
    /// `l op r`, left-associative.
    Bin(Box<Expr>, Op, Box<Expr>),
}

impl Expr {
    /// An atom from tokens that already bind as tightly as a path.
    pub(super) fn atom(tokens: TokenStream) -> Expr {
        Expr::Atom(tokens)
    }

    /// A name, e.g. a `let` binding.
    pub(super) fn name(ident: &Ident) -> Expr {
        Expr::Atom(ident.to_token_stream())
    }

    /// `self.method()`.
    pub(super) fn call(self, method: &'static str) -> Expr {
        Expr::Method(Box::new(self), method, None)
    }

    /// `self.method(arg)`.
    pub(super) fn call_with(self, method: &'static str, arg: Expr) -> Expr {
        Expr::Method(Box::new(self), method, Some(Box::new(arg)))
    }

    /// `self.mul_add(a, b)`: `self · a + b`.
    pub(super) fn mul_add(self, a: Expr, b: Expr) -> Expr {
        Expr::MulAdd(Box::new(self), Box::new(a), Box::new(b))
    }

    /// `self op rhs`.
    pub(super) fn bin(self, op: Op, rhs: Expr) -> Expr {
        Expr::Bin(Box::new(self), op, Box::new(rhs))
    }

    /// `self * rhs`, splicing a product on the right into the chain:
    /// `a * (x * y)` becomes `a * x * y`.
    pub(super) fn times_flat(self, rhs: Expr) -> Expr {
        match rhs {
            Expr::Bin(l, Op::Mul, r) => self.times_flat(*l).bin(Op::Mul, *r),
            rhs => self.bin(Op::Mul, rhs),
        }
    }

    /// The negation, pushed onto the leftmost factor of a product or
    /// quotient (`-(a * b)` is written `-a * b`; both round identically, since
    /// negation is exact), and cancelled against an existing negation.
    pub(super) fn negated(self) -> Expr {
        match self {
            Expr::Bin(l, op @ (Op::Mul | Op::Div), r) => Expr::Bin(Box::new(l.negated()), op, r),
            Expr::Neg(x) => *x,
            // `-2.0_f64.powd(x)` is `-(2^x)`, but reads like `(-2)^x`: say so.
            e @ Expr::Method(..) if e.receiver_is_literal() => {
                Expr::Neg(Box::new(Expr::Atom(quote!((#e)))))
            }
            e => Expr::Neg(Box::new(e)),
        }
    }

    /// True for a method chain on a numeric literal, such as `2.0_f64.powd(x)`.
    fn receiver_is_literal(&self) -> bool {
        match self {
            Expr::Atom(t) => matches!(
                t.clone().into_iter().next(),
                Some(proc_macro2::TokenTree::Literal(_))
            ),
            Expr::Method(recv, ..) => recv.receiver_is_literal(),
            _ => false,
        }
    }

    fn prec(&self) -> u8 {
        match self {
            Expr::Atom(_) | Expr::Method(..) | Expr::MulAdd(..) => PREC_POSTFIX,
            Expr::Neg(_) => PREC_UNARY,
            Expr::Bin(_, op, _) => op.prec(),
        }
    }

    /// Tokens of `self`, parenthesised when it binds more loosely than `min`.
    fn tokens_at(&self, min: u8) -> TokenStream {
        let t = self.to_token_stream();
        if self.prec() < min { quote!((#t)) } else { t }
    }
}

impl ToTokens for Expr {
    fn to_tokens(&self, out: &mut TokenStream) {
        let t = match self {
            Expr::Atom(t) => t.clone(),
            Expr::Method(recv, m, arg) => {
                let recv = recv.tokens_at(PREC_POSTFIX);
                let m = Ident::new(m, Span::call_site());
                match arg {
                    Some(a) => quote!(#recv.#m(#a)),
                    None => quote!(#recv.#m()),
                }
            }
            Expr::MulAdd(recv, a, b) => {
                let recv = recv.tokens_at(PREC_POSTFIX);
                quote!(#recv.mul_add(#a, #b))
            }
            Expr::Neg(x) => {
                let x = x.tokens_at(PREC_UNARY);
                quote!(-#x)
            }
            Expr::Bin(l, op, r) => {
                let p = op.prec();
                let l = l.tokens_at(p);
                let r = r.tokens_at(p + 1);
                match op {
                    Op::Add => quote!(#l + #r),
                    Op::Sub => quote!(#l - #r),
                    Op::Mul => quote!(#l * #r),
                    Op::Div => quote!(#l / #r),
                }
            }
        };
        out.extend(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(s: &str) -> Expr {
        Expr::name(&Ident::new(s, Span::call_site()))
    }

    fn text(e: &Expr) -> String {
        e.to_token_stream().to_string()
    }

    #[test]
    fn parentheses_follow_precedence() {
        let sum = a("a").bin(Op::Add, a("b"));
        assert_eq!(text(&sum.clone().bin(Op::Mul, a("c"))), "(a + b) * c");
        assert_eq!(text(&a("c").bin(Op::Sub, sum.clone())), "c - (a + b)");
        assert_eq!(text(&sum.clone().bin(Op::Sub, a("c"))), "a + b - c");
        let prod = a("a").bin(Op::Mul, a("b"));
        assert_eq!(text(&a("c").bin(Op::Div, prod.clone())), "c / (a * b)");
        assert_eq!(text(&prod.clone().bin(Op::Div, a("c"))), "a * b / c");
        assert_eq!(text(&sum.clone().call("sin")), "(a + b) . sin ()");
        assert_eq!(text(&prod.clone().negated()), "- a * b");
        assert_eq!(text(&sum.clone().negated()), "- (a + b)");
        assert_eq!(text(&prod.negated().negated()), "a * b");
        assert_eq!(text(&a("x").negated().call("sqrt")), "(- x) . sqrt ()");
        let lit = Expr::atom(quote!(2.0_f64)).call_with("powd", a("x"));
        assert_eq!(text(&lit.negated()), "- (2.0_f64 . powd (x))");
        let fma = a("a")
            .bin(Op::Mul, a("b"))
            .mul_add(a("c").negated(), sum.clone());
        assert_eq!(text(&fma), "(a * b) . mul_add (- c , a + b)");
        assert_eq!(
            text(&a("x").mul_add(a("y"), a("z")).negated()),
            "- x . mul_add (y , z)"
        );
        let sq = a("x").bin(Op::Mul, a("x"));
        assert_eq!(text(&a("c").times_flat(sq)), "c * x * x");
    }
}
