use proc_macro2::TokenStream;
use quote::quote;

use super::*;
use crate::sym::{Graph, Id, Tape};

fn spec(name: &str, outputs: Vec<Id>, shape: Shape) -> FnSpec {
    FnSpec {
        name: name.to_string(),
        doc: format!("`{name}` for the tests.\n\nSecond paragraph."),
        generics: quote!(<T: Real>),
        params: vec![("x".to_string(), quote!(T)), ("y".to_string(), quote!(T))],
        ret: match &shape {
            Shape::Scalar => quote!(T),
            Shape::Vector(n) => {
                let n = proc_macro2::Literal::usize_unsuffixed(*n);
                quote!([T; #n])
            }
            Shape::Matrix(r, c) => {
                let r = proc_macro2::Literal::usize_unsuffixed(*r);
                let c = proc_macro2::Literal::usize_unsuffixed(*c);
                quote!([[T; #c]; #r])
            }
            Shape::Struct { path, .. } => quote!(#path<T>),
        },
        scalar: quote!(T),
        outputs,
        shape,
        inline: false,
        names: Default::default(),
        factor_names: Default::default(),
        constants: Default::default(),
    }
}

fn by_name(g: &Graph) -> impl Fn(u32) -> TokenStream + '_ {
    move |k| {
        let name = proc_macro2::Ident::new(g.symbol_name(k), proc_macro2::Span::call_site());
        quote!(#name)
    }
}

fn emit_text(g: &Graph, s: &FnSpec) -> String {
    pretty(emit_fn(g, s, &by_name(g))).expect("emitted code parses")
}

/// f(x, y) = sin(x)·y + sin(x)² − 3y/x + cos(x)
fn example() -> (Graph, Id) {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let s = g.sin(x);
    let c = g.cos(x);
    let sy = g.mul(s, y);
    let s2 = g.powi(s, 2);
    let y3 = g.scale(3.0, y);
    let q = g.div(y3, x);
    let f = g.sum([sy, s2, c]);
    let f = g.sub(f, q);
    (g, f)
}

#[test]
fn snapshot_small_function() {
    let (g, f) = example();
    let text = emit_text(&g, &spec("f", vec![f], Shape::Scalar));
    insta::assert_snapshot!(text);
}

#[test]
fn snapshot_shapes_and_operators() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let xy = g.mul(x, y);
    let e = g.func(crate::sym::Func::Exp, xy); // shared: used twice
    let neg = g.neg(x);
    let ny = g.scale(-2.0, y);
    let all_neg = g.add(neg, ny); // -x - y * 2.0
    let k = g.num(-4.0);
    let diff = g.sum([neg, e, k]); // e - x - 4.0
    let inv = g.recip(y); // y.recip()
    let one = g.num(1.5); // constant output
    let half = g.num(0.5);
    let sq = g.pow(xy, half); // (x * y).sqrt()
    let xp = g.powi(x, 3);
    let yinv2 = g.powi(y, -2);
    let r = g.product([xp, yinv2, e]); // x.powi(3) * e / (y * y)
    let d = g.sum([x, y]);
    let dd = g.powi(d, -1);
    let r2 = g.product([x, dd, inv]); // x / ((x + y) * y)
    let pd = g.pow(x, y); // x.powd(y)
    let m = g.scale(-1.0, e);
    let pd2 = g.product([m, pd]);
    let outs = vec![all_neg, diff, inv, one, sq, r, r2, pd2];
    let shape = Shape::Struct {
        path: quote!(Out),
        fields: vec![
            ("a".into(), Shape::Vector(2)),
            ("b".into(), Shape::Matrix(2, 2)),
            ("c".into(), Shape::Scalar),
            ("d".into(), Shape::Scalar),
        ],
    };
    let mut s = spec("shapes", outs, shape);
    s.inline = true;
    insta::assert_snapshot!(emit_text(&g, &s));
}

#[test]
fn plain_f64_constants() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let two = g.num(2.0);
    let p = g.pow(two, x);
    let m = g.scale(-3.0, p);
    let pi = g.num(std::f64::consts::PI);
    let tiny = g.num(1e-5);
    let t = g.mul(tiny, x);
    let nan = g.num(f64::NAN);
    let mut s = spec("consts", vec![m, pi, t, nan], Shape::Vector(4));
    s.generics = TokenStream::new();
    s.params = vec![("x".to_string(), quote!(f64))];
    s.ret = quote!([f64; 4]);
    s.scalar = quote!(f64);
    let text = emit_text(&g, &s);
    assert!(text.contains("-(2.0_f64.powd(x)) * 3.0"), "{text}");
    assert!(text.contains("core::f64::consts::PI"), "{text}");
    assert!(text.contains("x * 1e-5"), "{text}");
    assert!(text.contains("f64::NAN"), "{text}");
}

#[test]
fn deterministic_and_stats() {
    let (g, f) = example();
    let s = spec("f", vec![f], Shape::Scalar);
    let a = emit_text(&g, &s);
    let b = emit_text(&g.clone(), &s);
    assert_eq!(a, b);
    let st = fn_stats(&g, &s);
    assert_eq!(st.lets, a.matches("let ").count());
    assert_eq!(st.ops, g.op_counts(&[f]));
}

#[test]
fn deep_chains_are_split() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let mut e = x;
    for i in 0..40 {
        e = g.sin(e);
        let c = g.num(f64::from(i) + 0.5);
        e = g.add(e, c);
    }
    let s = spec("deep", vec![e], Shape::Scalar);
    let st = fn_stats(&g, &s);
    assert!(st.lets >= 80 / MAX_INLINE_DEPTH, "{st:?}");
    // Every line stays short.
    let text = emit_text(&g, &s);
    assert!(text.lines().all(|l| l.len() < 120), "{text}");
}

#[test]
fn non_path_symbols_are_parenthesised() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let s = g.sin(x);
    let sp = spec("f", vec![s], Shape::Scalar);
    let text = pretty(emit_fn(&g, &sp, &|_| quote!(a + b))).unwrap();
    assert!(text.contains("(a + b).sin()"), "{text}");
}

#[test]
#[should_panic(expected = "does not match")]
fn shape_mismatch_panics() {
    let (g, f) = example();
    emit_fn(&g, &spec("f", vec![f], Shape::Vector(2)), &by_name(&g));
}

// ------------------------------------------------------------ the passes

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
    let mut dag = EmitDag::from_graph(&g);
    let shared = dag.share_partial_sums(&outs).outputs;
    let after = dag.op_counts(&shared).total();
    // q̂ needs one addition of r̂ and v1 instead of three; l·e·lam one
    // multiplication instead of two; and −lam·e, then used only by v1,
    // becomes a subtraction there instead of a negation.
    assert_eq!((before, after), (10, 6), "{before} → {after}");
    let x: [f64; 5] = [0.3, -1.7, 2.1, 0.9, 4.0];
    let a = g.eval(&outs, &x);
    let b = Tape::new(&dag, &shared).eval(&x);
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
    let mut dag = EmitDag::from_graph(&g);
    let shared = dag.extract_common_pairs(&outs).outputs;
    // a·b and a + b computed once each: 1 + 2 multiplications, 1 + 2 additions.
    assert_eq!(dag.op_counts(&shared).total(), 6);
    let x: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    assert_eq!(g.eval(&outs, &x), Tape::new(&dag, &shared).eval(&x));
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
    let mut dag = EmitDag::from_graph(&g);
    let f = dag.factor_constant_coefficients(&[s]).outputs;
    // 0.16(a − bc) + 0.32c + d: one multiplication fewer
    assert_eq!(dag.op_counts(&f).total(), 6);
    let x: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    let (u, v) = (g.eval(&[s], &x)[0], Tape::new(&dag, &f).eval(&x)[0]);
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
    let mut dag = EmitDag::from_graph(&g);
    let f = dag.factor_common_factors(&[s]).outputs;
    // x(a + bc − c) + b: two multiplications fewer
    assert_eq!(dag.op_counts(&f).total(), before - 2);
    let v: [f64; 4] = [1.5, -2.0, 0.25, 3.0];
    let (u, w) = (g.eval(&[s], &v)[0], Tape::new(&dag, &f).eval(&v)[0]);
    assert!((u - w).abs() <= 1e-15 * u.abs().max(1.0), "{u} vs {w}");
    // all terms negated: the sign comes out with the factor
    let (na, nb) = (g.neg(xa), g.neg(xbc));
    let s2 = g.sum([na, nb, c]);
    let before = g.op_counts(&[s2]).total();
    let mut dag = EmitDag::from_graph(&g);
    let f2 = dag.factor_common_factors(&[s2]).outputs;
    assert_eq!(dag.op_counts(&f2).total(), before - 1);
    let (u, w) = (g.eval(&[s2], &v)[0], Tape::new(&dag, &f2).eval(&v)[0]);
    assert!((u - w).abs() <= 1e-15 * u.abs().max(1.0), "{u} vs {w}");
}

#[test]
fn sines_and_cosines_of_angle_sums_come_from_their_parts() {
    let mut g = Graph::new();
    let [a, b, c] = ["a", "b", "c"].map(|s| g.symbol(s));
    let ab = g.add(a, b);
    let abc = g.sum([a, b, c]);
    let ac = g.add(a, c);
    let mut outs: Vec<Id> = Vec::new();
    for x in [a, b, c, ab, abc] {
        outs.extend([g.sin(x), g.cos(x)]);
    }
    outs.push(g.sin(ac));
    let before = g.op_counts(&outs);
    let mut dag = EmitDag::from_graph(&g);
    let rewritten = dag.expand_angle_sums(&outs).outputs;
    let after = dag.op_counts(&rewritten);
    // a + b from a and b; a + b + c from (a + b) and c, whose own call is
    // kept (the pass runs once); a + c from a and c.
    assert_eq!((before.sin_cos, after.sin_cos), (6, 4));
    let x: [f64; 3] = [0.7, -2.3, 1.9];
    let (u, w) = (g.eval(&outs, &x), Tape::new(&dag, &rewritten).eval(&x));
    for (u, w) in u.iter().zip(&w) {
        assert!((u - w).abs() <= 4e-16, "{u} vs {w}");
    }
    // Without both the sine and the cosine of a part nothing is rewritten.
    let mut g = Graph::new();
    let [a, b] = ["a", "b"].map(|s| g.symbol(s));
    let ab = g.add(a, b);
    let outs = [g.sin(a), g.cos(a), g.sin(b), g.sin(ab), g.cos(ab)];
    let mut dag = EmitDag::from_graph(&g);
    let same = dag.expand_angle_sums(&outs).outputs;
    assert_eq!(same, outs);
}
