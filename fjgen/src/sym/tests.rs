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

#[test]
fn shared_partial_sums_reuse_existing_sums_and_keep_values() {
    let mut g = Graph::new();
    let [p, l, e, qd, lam] = ["p", "l", "e", "qd", "lam"].map(|s| g.symbol(s));
    let le = g.mul(l, e);
    let r_hat = g.add(p, le); // p + l e
    let lame = g.mul(lam, e);
    let v1 = g.sub(qd, lame); // qd − lam e
    let q_hat = g.add(r_hat, v1); // flattened: p + l e + qd − lam e
    let prod = g.product([l, e, lam]); // reuses l·e
    let outs = [r_hat, v1, q_hat, prod];
    let before = g.op_counts(&outs).total();
    let shared = g.share_partial_sums(&outs);
    let after = g.op_counts(&shared).total();
    // q̂ needs one addition of r̂ and v1 instead of three; l·e·lam one
    // multiplication instead of two; and −lam·e, then used only by v1,
    // becomes a subtraction there instead of a negation.
    assert_eq!((before, after), (10, 6), "{before} → {after}");
    let x: [f64; 5] = [0.3, -1.7, 2.1, 0.9, 4.0];
    let a = g.eval(&outs, &x);
    let b = g.eval(&shared, &x);
    for (a, b) in a.iter().zip(&b) {
        assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0_f64), "{a} vs {b}");
    }
}

#[test]
fn common_pairs_are_extracted_once() {
    let mut g = Graph::new();
    let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| g.symbol(s));
    let abc = g.product([a, b, c]);
    let abd = g.product([a, b, d]);
    let s1 = g.sum([a, b, c]);
    let s2 = g.sum([a, b, d]);
    let outs = [abc, abd, s1, s2];
    assert_eq!(g.op_counts(&outs).total(), 8);
    let shared = g.extract_common_pairs(&outs);
    // a·b and a + b computed once each: 1 + 2 multiplications, 1 + 2 additions.
    assert_eq!(g.op_counts(&shared).total(), 6);
    let x: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    assert_eq!(g.eval(&outs, &x), g.eval(&shared, &x));
}

#[test]
fn constant_coefficients_are_factored_out_of_sums() {
    let mut g = Graph::new();
    let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| g.symbol(s));
    let ta = g.scale(0.16, a);
    let bc = g.mul(b, c);
    let tb = g.scale(-0.16, bc);
    let tc = g.scale(0.32, c);
    let s = g.sum([ta, tb, tc, d]); // 0.16a − 0.16bc + 0.32c + d
    assert_eq!(g.op_counts(&[s]).total(), 7);
    let f = g.factor_constant_coefficients(&[s]);
    // 0.16(a − bc) + 0.32c + d: one multiplication fewer
    assert_eq!(g.op_counts(&f).total(), 6, "{}", g.display(f[0]));
    let x: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    let (u, v) = (g.eval(&[s], &x)[0], g.eval(&f, &x)[0]);
    assert!((u - v).abs() <= 1e-15 * u.abs(), "{u} vs {v}");
}

#[test]
fn shared_factors_are_factored_out_of_sums() {
    let mut g = Graph::new();
    let [a, b, c, x] = ["a", "b", "c", "x"].map(|s| g.symbol(s));
    let xa = g.mul(x, a);
    let xbc = g.product([x, b, c]);
    let nxc = g.mul(x, c);
    let nxc = g.neg(nxc);
    let s = g.sum([xa, xbc, nxc, b]); // xa + xbc − xc + b
    let before = g.op_counts(&[s]).total();
    let f = g.factor_common_factors(&[s]);
    // x(a + bc − c) + b: two multiplications fewer
    assert_eq!(g.op_counts(&f).total(), before - 2, "{}", g.display(f[0]));
    let v: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    let (u, w) = (g.eval(&[s], &v)[0], g.eval(&f, &v)[0]);
    assert!((u - w).abs() <= 1e-15 * u.abs().max(1.0), "{u} vs {w}");
    // all terms negated: the sign comes out with the factor
    let (na, nb) = (g.neg(xa), g.neg(xbc));
    let s2 = g.sum([na, nb, c]);
    let before = g.op_counts(&[s2]).total();
    let f2 = g.factor_common_factors(&[s2]);
    assert_eq!(g.op_counts(&f2).total(), before - 1, "{}", g.display(f2[0]));
    let (u, w) = (g.eval(&[s2], &v)[0], g.eval(&f2, &v)[0]);
    assert!((u - w).abs() <= 1e-15 * u.abs().max(1.0), "{u} vs {w}");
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
