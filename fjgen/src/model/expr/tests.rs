//! The parser's tests: the grammar, spans and error messages here; the
//! limits and constant checks in [`limits`]; properties in [`props`].

mod limits;
mod props;

use super::parse::{EXPECTED_OP_OR_END, EXPECTED_OPERAND};
use super::*;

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
        ExprKind::Binary(op, l, r) => ExprKind::Binary(*op, Box::new(strip(l)), Box::new(strip(r))),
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
fn error_display() {
    let e = err("a +");
    assert_eq!(e.to_string(), "unexpected end of expression");
    let _: &dyn std::error::Error = &e;
}
