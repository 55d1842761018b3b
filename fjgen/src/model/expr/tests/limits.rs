//! Limits: constants that are not finite, huge exponents, nesting depth,
//! tree height and input length.

use super::*;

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
