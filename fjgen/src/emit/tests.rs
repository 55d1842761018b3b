use proc_macro2::TokenStream;
use quote::quote;

use super::*;
use crate::sym::{Graph, Id};

fn spec(name: &str, outputs: Vec<Id>, shape: Shape) -> FnSpec {
    FnSpec {
        name: name.to_string(),
        doc: format!("`{name}` for the tests.\n\nSecond paragraph."),
        generics: quote!(<T: Real>),
        params: quote!(x: T, y: T),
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
    s.params = quote!(x: f64);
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
