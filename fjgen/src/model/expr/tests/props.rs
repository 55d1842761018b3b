//! Properties: no input makes the parser panic, and printing a tree fully
//! parenthesised parses back to it.

use super::super::eval::check_constants;
use super::*;
use proptest::prelude::*;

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
