use super::*;

#[test]
fn hash_consing_and_canonical_order() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let a = g.add(x, y);
    let b = g.add(y, x);
    assert_eq!(a, b);
    let n = g.len();
    let _ = g.add(x, y);
    assert_eq!(g.len(), n, "no new node for an existing expression");
}

#[test]
fn simplifications() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let zero = g.num(0.0);
    let one = g.num(1.0);
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(x, zero), zero);
    assert_eq!(g.sub(x, x), zero);
    let nx = g.neg(x);
    assert_eq!(g.neg(nx), x);
    let xx = g.add(x, x);
    assert_eq!(g.display(xx), "2.0*x");
    let x2 = g.mul(x, x);
    assert_eq!(g.display(x2), "x^2.0");
    let three = g.num(3.0);
    let two = g.num(2.0);
    let s = g.add(three, two);
    assert_eq!(g.as_const(s), Some(5.0));
    let sx = g.sin(x);
    let t1 = g.scale(2.0, sx);
    let t2 = g.scale(3.0, sx);
    let t = g.add(t1, t2);
    assert_eq!(g.display(t), "5.0*sin(x)");
}

#[test]
fn derivative_of_product_and_chain() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let sx = g.sin(x);
    let f = g.product([x, y, sx]);
    let dfx = g.partial(&[f], x)[0];
    let v = g.eval(&[dfx], &[0.7f64, 1.3]);
    let expect = 1.3 * (0.7f64.sin() + 0.7 * 0.7f64.cos());
    assert!((v[0] - expect).abs() < 1e-14);
}

#[test]
fn christoffel_style_equality_needs_expansion() {
    let mut g = Graph::new();
    let a = g.symbol("a");
    let b = g.symbol("b");
    let c = g.symbol("c");
    let ab = g.mul(a, b);
    let ac = g.mul(a, c);
    let lhs = g.add(ab, ac);
    let bc = g.add(b, c);
    let rhs = g.mul(a, bc);
    assert_ne!(lhs, rhs);
    assert!(g.provably_equal(lhs, rhs));
    assert!(!g.provably_equal(lhs, ab));
}

/// The observer identity the law relies on: along the estimated motion
/// (q ← r̂ + v, qd ← qd', p ← ṗ) the tangent of r̂ = p + l·e is
/// ṗ + l·(r̂ − λe) = 0. Plain `jvp` leaves it as an unexpanded sum;
/// `jvp_known` with that tangent gives the same values with fewer nodes,
/// and a wrong "known" tangent shows up numerically.
#[test]
fn jvp_known_tangents_agree_with_derived_ones() {
    let mut g = Graph::new();
    let [q, qd, qd1, p, l, lam] = ["q", "qd", "qd1", "p", "l", "lam"].map(|s| g.symbol(s));
    let e = g.sub(q, qd);
    let le = g.mul(l, e);
    let r = g.add(p, le);
    let lame = g.mul(lam, e);
    let v = g.sub(qd1, lame);
    let qhat = g.add(r, v);
    let lr = g.mul(l, r);
    let llame = g.product([l, lam, e]);
    let pdot = g.sub(llame, lr);
    // Something that uses r̂ nonlinearly.
    let sr = g.sin(r);
    let f = g.mul(sr, q);
    let seeds = [(q, qhat), (qd, qd1), (p, pdot)];
    let derived = g.jvp(&[f, r], &seeds);
    let zero = g.num(0.0);
    let known = g.jvp_known(&[f, r], &seeds, &[(r, zero)]);
    assert!(g.is_zero(known[1]));
    assert!(
        !g.is_zero(derived[1]),
        "the simplifier alone does not see it"
    );
    assert!(g.provably_equal(derived[1], zero));
    let one = g.num(1.0);
    let wrong = g.jvp_known(&[f], &seeds, &[(r, one)]);
    let pts: [[f64; 6]; 2] = [
        [0.3, -0.2, 0.9, 1.1, 7.0, 3.0],
        [1.7, 0.4, -0.5, -2.0, 50.0, 10.0],
    ];
    for x in pts {
        let a = g.eval(&[derived[0], known[0], wrong[0]], &x);
        assert!((a[0] - a[1]).abs() <= 1e-12 * a[0].abs().max(1.0), "{a:?}");
        assert!((a[0] - a[2]).abs() > 1e-6, "{a:?}");
    }
}
