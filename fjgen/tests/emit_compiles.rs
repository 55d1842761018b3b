//! The emitted code compiles (warning- and clippy-clean) and computes what
//! the graph says.
//!
//! Random-ish graphs are emitted twice, generic over `T: Real` and for plain
//! `f64`, into a scratch cargo project under the system temp directory
//! together with `fjctrl/src/real.rs` (included by path) and a `main` that
//! prints every output; the printed values are compared with
//! [`Tape::eval`]. The scratch project builds into `target/emit-test`.

mod support;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use fjgen::emit::{FnSpec, Shape, emit_fn, pretty};
use fjgen::sym::{Func, Graph, Id, Tape};
use quote::quote;
use support::rng::Rng;

const NSYM: usize = 4;

/// Picks an operand, biased towards recent nodes so expressions get deep.
fn pick(rng: &mut Rng, pool: &[Id]) -> Id {
    if rng.below(2) == 0 {
        pool[pool.len() - 1 - rng.below(pool.len().min(6))]
    } else {
        pool[rng.below(pool.len())]
    }
}

/// `1 + a²`: a positive denominator or base.
fn positive(g: &mut Graph, a: Id) -> Id {
    let a2 = g.powi(a, 2);
    let one = g.num(1.0);
    g.add(one, a2)
}

/// A random graph over symbols x0…x3 and `n_out` of its nodes as outputs.
fn random_graph(rng: &mut Rng, steps: usize, n_out: usize) -> (Graph, Vec<Id>) {
    let mut g = Graph::new();
    let mut pool: Vec<Id> = (0..NSYM).map(|k| g.symbol(&format!("x{k}"))).collect();
    let consts = [-2.5, -1.0, 0.5, 3.0, std::f64::consts::PI, 1e-3, -0.16];
    for _ in 0..steps {
        let a = pick(rng, &pool);
        let b = pick(rng, &pool);
        let c = consts[rng.below(consts.len())];
        let n = match rng.below(18) {
            0 => g.add(a, b),
            1 => g.sub(a, b),
            2 => g.mul(a, b),
            3 => {
                let d = positive(&mut g, b);
                g.div(a, d)
            }
            4 => g.sin(a),
            5 => g.cos(a),
            6 => g.scale(c, a),
            7 => {
                let k = g.num(c);
                let nb = g.neg(b);
                let d = pick(rng, &pool);
                g.sum([a, nb, d, k])
            }
            8 => {
                let e = [2, 3, -1, -2][rng.below(4)];
                let base = if e < 0 { positive(&mut g, a) } else { a };
                g.powi(base, e)
            }
            9 => {
                let p = positive(&mut g, a);
                let half = g.num(0.5);
                g.pow(p, half)
            }
            10 => {
                let p = positive(&mut g, a);
                g.func(Func::Sqrt, p)
            }
            11 => {
                let p = positive(&mut g, a);
                let e = g.num([1.5, -0.5, -1.5][rng.below(3)]);
                g.pow(p, e)
            }
            12 => {
                let s = g.sin(a);
                g.func(Func::Exp, s)
            }
            13 => {
                let cs = g.cos(a);
                let two = g.num(2.0);
                let p = g.add(two, cs);
                g.func(Func::Ln, p)
            }
            14 => {
                let p = positive(&mut g, a);
                let e = g.sin(b);
                g.pow(p, e)
            }
            15 => {
                let s = g.sin(a);
                let h = g.scale(0.5, s);
                g.func(Func::Tan, h)
            }
            16 => {
                // A constant base with a symbolic exponent, negated.
                let two = g.num(2.0);
                let e = g.sin(a);
                let p = g.pow(two, e);
                g.scale(-3.0, p)
            }
            _ => {
                // x · x⁻¹ stays in the graph; the emitter must not write `x / x`.
                let r = g.recip(b);
                let p = g.product([a, b, r]);
                g.sin(p)
            }
        };
        // Keep magnitudes tame: squash now and then.
        let n = if rng.below(4) == 0 { g.sin(n) } else { n };
        if g.as_const(n).is_none() {
            pool.push(n);
        }
    }
    let tail = &pool[pool.len().saturating_sub(25)..];
    let mut outs: Vec<Id> = (0..n_out).map(|_| tail[rng.below(tail.len())]).collect();
    // A symbol, a negated symbol and a constant as outputs, too.
    outs[0] = pool[1];
    let neg = g.neg(pool[2]);
    outs[1] = neg;
    outs[2] = g.num(-1.25);
    (g, outs)
}

/// A contracting ladder `a_k = ½ sin(a_{k−1}) + 0.3 a_{k−2} + 0.1 x_{k mod 4}`
/// of `steps` rungs: every rung is read twice, so each is a `let`, far
/// more than one block of lets survives in rustc's debug information
/// (3 000 overflowed its stack). Outputs: the last rung and one midway.
fn ladder(steps: usize) -> (Graph, Vec<Id>) {
    let mut g = Graph::new();
    let x: Vec<Id> = (0..NSYM).map(|k| g.symbol(&format!("x{k}"))).collect();
    let (mut prev2, mut prev) = (x[0], x[1]);
    let mut mid = prev;
    for k in 0..steps {
        let s = g.sin(prev);
        let a = g.scale(0.5, s);
        let b = g.scale(0.3, prev2);
        let c = g.scale(0.1, x[k % NSYM]);
        let next = g.sum([a, b, c]);
        (prev2, prev) = (prev, next);
        if k == steps / 2 {
            mid = next;
        }
    }
    (g, vec![prev, mid])
}

fn symbol_reader(k: u32) -> proc_macro2::TokenStream {
    let k = proc_macro2::Literal::u32_unsuffixed(k);
    quote!(x[#k])
}

fn spec(name: &str, generic: bool, outputs: Vec<Id>, shape: Shape) -> FnSpec {
    let (generics, scalar) = if generic {
        (quote!(<T: Real>), quote!(T))
    } else {
        (quote!(), quote!(f64))
    };
    let lit = proc_macro2::Literal::usize_unsuffixed;
    let ret = match &shape {
        Shape::Vector(n) => {
            let n = lit(*n);
            quote!([#scalar; #n])
        }
        Shape::Matrix(r, c) => {
            let (r, c) = (lit(*r), lit(*c));
            quote!([[#scalar; #c]; #r])
        }
        Shape::Struct { .. } => quote!(Out<#scalar>),
        Shape::Scalar => quote!(#scalar),
    };
    FnSpec {
        name: name.to_string(),
        doc: format!("Test function `{name}`."),
        generics,
        params: vec![
            ("x".to_string(), quote!(&[#scalar; 4])),
            ("unused".to_string(), quote!(#scalar)),
        ],
        ret,
        scalar,
        outputs,
        shape,
        inline: generic,
        names: Default::default(),
        factor_names: Default::default(),
        constants: Default::default(),
    }
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"),
    }
    .join("emit-test")
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("cargo runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn emitted_code_compiles_and_matches_the_tape() {
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15);
    let points: [[f64; NSYM]; 2] = [[0.3, -0.7, 1.1, 0.45], [-1.2, 0.9, 0.2, -0.35]];

    let mut items = quote!();
    let mut calls = String::new();
    let mut expected: Vec<f64> = Vec::new();
    let mut emit = |g: &Graph, s: FnSpec, flat: &str, items: &mut proc_macro2::TokenStream| {
        let tape = Tape::new(g, &s.outputs);
        for (p, x) in points.iter().enumerate() {
            expected.extend(tape.eval(x));
            writeln!(calls, "    let r = {}(&P[{p}], 0.0);", s.name).unwrap();
            writeln!(calls, "    for v in {flat} {{ println!(\"{{v:?}}\"); }}").unwrap();
        }
        items.extend(emit_fn(g, &s, &symbol_reader));
    };

    for i in 0..8 {
        let (g, outs) = random_graph(&mut rng, 120, 8);
        let n = outs.len();
        for generic in [true, false] {
            let name = format!("g{i}_{}", if generic { "generic" } else { "f64" });
            emit(
                &g,
                spec(&name, generic, outs.clone(), Shape::Vector(n)),
                "r",
                &mut items,
            );
        }
    }
    let (g, outs) = random_graph(&mut rng, 60, 6);
    emit(
        &g,
        spec("matrix", true, outs.clone(), Shape::Matrix(2, 3)),
        "r.concat()",
        &mut items,
    );
    let shape = Shape::Struct {
        path: quote!(Out),
        fields: vec![
            ("a".into(), Shape::Scalar),
            ("v".into(), Shape::Vector(2)),
            ("m".into(), Shape::Matrix(3, 1)),
        ],
    };
    emit(
        &g,
        spec("structured", false, outs.clone(), shape),
        "r.flat()",
        &mut items,
    );
    emit(
        &g,
        spec("single", true, outs[3..4].to_vec(), Shape::Scalar),
        "std::iter::once(r)",
        &mut items,
    );

    // A function longer than one block of lets, compiled with debug
    // information (`cargo run`'s dev profile): emitted in blocks.
    let (g, outs) = ladder(4 * fjgen::emit::MAX_FLAT_LETS);
    let long = spec("ladder", true, outs, Shape::Vector(2));
    assert!(fjgen::emit::fn_stats(&g, &long).lets > 3 * fjgen::emit::MAX_FLAT_LETS);
    emit(&g, long, "r", &mut items);

    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fjctrl/src/real.rs");
    let real = real.canonicalize().expect("fjctrl/src/real.rs exists");
    let real = real.to_str().unwrap();
    let pts = format!("{points:?}");
    let file = quote! {
        #![deny(warnings, clippy::all)]
        #[allow(dead_code)]
        #[path = #real]
        mod real;
        use real::Real;

        pub struct Out<T> { pub a: T, pub v: [T; 2], pub m: [[T; 1]; 3] }
        impl Out<f64> {
            fn flat(&self) -> [f64; 6] {
                [self.a, self.v[0], self.v[1], self.m[0][0], self.m[1][0], self.m[2][0]]
            }
        }
        #items
    };
    let mut src = pretty(file).expect("the emitted file parses");
    src.push_str(&format!(
        "\nconst P: [[f64; 4]; 2] = {pts};\n\nfn main() {{\n{calls}}}\n"
    ));

    let dir = std::env::temp_dir().join(format!("fj-emit-compiles-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("src")).unwrap();
    std::fs::write(
        dir.join("Cargo.toml"),
        "[package]\nname = \"emit-check\"\nversion = \"0.0.0\"\nedition = \"2024\"\n\n\
         [features]\ndefault = [\"std\"]\nstd = []\ndual = []\n\n\
         [dependencies]\nlibm = \"0.2\"\n\n[workspace]\n",
    )
    .unwrap();
    std::fs::write(dir.join("src/main.rs"), &src).unwrap();

    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = dir.join("Cargo.toml");
    let target = target_dir();
    let has_clippy = Command::new(&cargo)
        .args(["clippy", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if has_clippy {
        run(Command::new(&cargo)
            .args(["clippy", "--offline", "--quiet", "--manifest-path"])
            .arg(&manifest)
            .env("CARGO_TARGET_DIR", &target));
    }
    let stdout = run(Command::new(&cargo)
        .args(["run", "--offline", "--quiet", "--manifest-path"])
        .arg(&manifest)
        .env("CARGO_TARGET_DIR", &target));
    // FJ_EMIT_TEST_KEEP=1 keeps the scratch project for reading.
    if std::env::var_os("FJ_EMIT_TEST_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }

    let got: Vec<f64> = stdout
        .lines()
        .map(|l| l.parse().expect("a float"))
        .collect();
    assert_eq!(got.len(), expected.len());
    let mut checked = 0;
    for (i, (&a, &b)) in got.iter().zip(&expected).enumerate() {
        if a.is_nan() && b.is_nan() {
            continue;
        }
        let tol = 1e-12 * a.abs().max(b.abs()).max(1.0);
        assert!(
            (a - b).abs() <= tol,
            "value {i}: emitted {a:e}, tape {b:e}\n{src}"
        );
        checked += 1;
    }
    assert!(checked > 200, "only {checked} values compared");
}
