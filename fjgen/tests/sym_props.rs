//! Property tests for the symbolic engine `fjgen::sym`.
//!
//! Random expression DAGs are generated as small straight-line programs
//! ([`Prog`]): each step is one operation whose operands are *earlier*
//! steps, so a step used twice is a shared subexpression (the pool of
//! earlier subtrees). Every program is
//! - interpreted directly, without the graph: in `f64` together with a
//!   rounding-error magnitude ([`eval_mag`]), and generically over num-dual
//!   numbers ([`eval_gen`]);
//! - built into a [`Graph`] through its simplifying constructors, in one of
//!   several equivalent styles (`sum` vs `add`, `div` vs `mul`+`recip`, ...).
//!
//! Checked: simplification preserves values; first and second symbolic
//! derivatives (partial, jacobian, jvp along symbolic directions, nested jvp,
//! Hessian entries) match num-dual; substitution; expansion and
//! `provably_equal` on polynomials; linear size of derivatives; hash-consing;
//! operation counts.
//!
//! # Tolerance
//! Two values `a`, `b` agree when `|a − b| ≤ 1e−10 · max(1, |a|, |b|, M)`,
//! where `M` is a first-order *rounding-error magnitude* of the computation:
//! the sum, over all operations, of the absolute contributions that rounding
//! could perturb (for a sum it is the sum of the absolute values of the terms,
//! for a product the product of absolute values, for `f(a)` it is
//! `|f'(a)|·M(a) + |f(a)|`, ...). Without `M` the check fails for legitimate
//! reasons: simplification reorders and collects terms (`(x + y) − x → y`,
//! coefficients collected in floating point), so wherever the result is a
//! small difference of large terms the two evaluation orders differ by
//! ~1e−16 of the *terms*, not of the result. `M` is computed independently
//! for the interpreter's program and for the graph's expression (on both
//! sides the real rounding error is at most a small multiple of
//! `f64::EPSILON · M`), so `1e−10 · M` still leaves about six orders of
//! magnitude between the tolerance and any genuine error of order one.
//!
//! Points where the interpreter's value is not finite or has magnitude
//! `≥ 1e8` are skipped (the engine may extend the domain, e.g. `x·0 → 0`).

use fjgen::emit::EmitDag;
use fjgen::sym::{Dag, Func, Graph, Id, Node, OpCounts, Substitution, Tape};
use num_dual::{Dual64, DualNum, HyperDual64};
use proptest::prelude::*;
use proptest::test_runner::Config;

const TOL: f64 = 1e-10;
const HUGE: f64 = 1e8;
/// Maximum depth of a generated program (helper steps included).
const MAX_DEPTH: usize = 8;

// ---------------------------------------------------------------------------
// Programs (expression DAGs) and their generation
// ---------------------------------------------------------------------------

/// One step of a program. Operands are indices of earlier steps.
#[derive(Clone, Copy, Debug)]
enum Op {
    Num(f64),
    Var(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    /// Constant exponent (small integer or half-integer).
    PowC(usize, f64),
    /// Symbolic exponent; the base is positive by construction.
    PowS(usize, usize),
    Neg(usize),
    Sin(usize),
    Cos(usize),
    Tan(usize),
    Exp(usize),
    Ln(usize),
    Sqrt(usize),
}

impl Op {
    fn operands(self) -> Vec<usize> {
        match self {
            Op::Num(_) | Op::Var(_) => vec![],
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::PowS(a, b) => {
                vec![a, b]
            }
            Op::PowC(a, _)
            | Op::Neg(a)
            | Op::Sin(a)
            | Op::Cos(a)
            | Op::Tan(a)
            | Op::Exp(a)
            | Op::Ln(a)
            | Op::Sqrt(a) => vec![a],
        }
    }
}

/// A straight-line program; its value is the last step. `styles[i]` picks
/// how step `i` is built into the graph (all styles are mathematically equal).
#[derive(Clone, Debug)]
struct Prog {
    ops: Vec<Op>,
    styles: Vec<u8>,
    depth: Vec<usize>,
}

const CONSTS: [f64; 15] = [
    0.0, 1.0, -1.0, 2.0, -2.0, 3.0, 0.5, -0.5, 1.5, 0.1, 0.2, 0.3, 0.7, -1.3, 2.5,
];
const EXPONENTS: [f64; 13] = [
    -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0, 0.5, -0.5, 1.5, 2.5, -1.5,
];

/// Raw material of one step: (kind, operand a, operand b, parameter, style).
type Seed = (u8, u16, u16, u8, u8);

impl Prog {
    fn out(&self) -> usize {
        self.ops.len() - 1
    }

    fn push(&mut self, op: Op, style: u8) -> usize {
        let d = op
            .operands()
            .iter()
            .map(|&i| self.depth[i] + 1)
            .max()
            .unwrap_or(0);
        self.ops.push(op);
        self.styles.push(style);
        self.depth.push(d);
        self.ops.len() - 1
    }

    /// A positive-by-construction expression of step `t`.
    fn pos(&mut self, t: usize, kind: u8, style: u8) -> usize {
        match kind % 4 {
            0 => {
                let one = self.push(Op::Num(1.0), style);
                let sq = self.push(Op::Mul(t, t), style);
                self.push(Op::Add(one, sq), style)
            }
            1 => {
                let s = self.push(Op::Sin(t), style);
                self.push(Op::Exp(s), style)
            }
            2 => {
                let two = self.push(Op::Num(2.0), style);
                let c = self.push(Op::Cos(t), style);
                self.push(Op::Add(two, c), style)
            }
            _ => {
                let one = self.push(Op::Num(1.0), style);
                let sq = self.push(Op::PowC(t, 2.0), style);
                self.push(Op::Add(sq, one), style)
            }
        }
    }

    /// Interprets seeds as steps. `vars` limits which variables appear.
    fn from_seeds(seeds: &[Seed], vars: &[usize]) -> Prog {
        let mut p = Prog {
            ops: Vec::new(),
            styles: Vec::new(),
            depth: Vec::new(),
        };
        for &(kind, a, b, c, style) in seeds {
            let n = p.ops.len();
            let leaf_var = Op::Var(vars[c as usize % vars.len()]);
            if n == 0 {
                p.push(leaf_var, style);
                continue;
            }
            let (a, b) = (a as usize % n, b as usize % n);
            if p.depth[a].max(p.depth[b]) + 3 > MAX_DEPTH && kind > 1 {
                p.push(leaf_var, style);
                continue;
            }
            match kind % 17 {
                0 => {
                    p.push(Op::Num(CONSTS[c as usize % CONSTS.len()]), style);
                }
                1 => {
                    p.push(leaf_var, style);
                }
                2 | 15 => {
                    p.push(Op::Add(a, b), style);
                }
                3 => {
                    p.push(Op::Sub(a, b), style);
                }
                4 | 16 => {
                    p.push(Op::Mul(a, b), style);
                }
                5 => {
                    p.push(Op::Div(a, b), style);
                }
                6 => {
                    let e = EXPONENTS[c as usize % EXPONENTS.len()];
                    // Half-integer exponents: half the time on a positive base
                    // (on a negative one both sides are NaN and the point is skipped).
                    let base = if e.fract() != 0.0 && c % 2 == 1 {
                        p.pos(a, c / 2, style)
                    } else {
                        a
                    };
                    p.push(Op::PowC(base, e), style);
                }
                7 => {
                    let base = p.pos(a, c, style);
                    p.push(Op::PowS(base, b), style);
                }
                8 => {
                    p.push(Op::Neg(a), style);
                }
                9 => {
                    p.push(Op::Sin(a), style);
                }
                10 => {
                    p.push(Op::Cos(a), style);
                }
                11 => {
                    // moderate argument: |arg| ≤ 1 (or ≤ 0.5)
                    let arg = if c % 2 == 0 {
                        p.push(Op::Sin(a), style)
                    } else {
                        let h = p.push(Op::Num(0.5), style);
                        let co = p.push(Op::Cos(a), style);
                        p.push(Op::Mul(h, co), style)
                    };
                    p.push(Op::Tan(arg), style);
                }
                12 => {
                    // bounded argument
                    let arg = if c % 2 == 0 {
                        p.push(Op::Sin(a), style)
                    } else {
                        p.push(Op::Cos(a), style)
                    };
                    p.push(Op::Exp(arg), style);
                }
                13 => {
                    let arg = p.pos(a, c, style);
                    p.push(Op::Ln(arg), style);
                }
                _ => {
                    let arg = p.pos(a, c, style);
                    p.push(Op::Sqrt(arg), style);
                }
            }
        }
        p
    }
}

fn seeds(max_len: usize) -> impl Strategy<Value = Vec<Seed>> {
    prop::collection::vec(
        (
            0u8..17,
            any::<u16>(),
            any::<u16>(),
            any::<u8>(),
            any::<u8>(),
        ),
        1..max_len,
    )
}

/// Random program over the variables x, y, z.
fn prog(max_len: usize) -> impl Strategy<Value = Prog> {
    seeds(max_len).prop_map(|s| Prog::from_seeds(&s, &[0, 1, 2]))
}

/// Random program over y and z only (for substitution into x).
fn prog_yz(max_len: usize) -> impl Strategy<Value = Prog> {
    seeds(max_len).prop_map(|s| Prog::from_seeds(&s, &[1, 2]))
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-2.0..2.0f64)
}

// ---------------------------------------------------------------------------
// Direct interpreters (no graph involved)
// ---------------------------------------------------------------------------

/// Value and rounding-error magnitude of every step (see the module docs).
fn eval_mag(p: &Prog, x: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = Vec::with_capacity(p.ops.len());
    for op in &p.ops {
        let r = match *op {
            Op::Num(c) => (c, c.abs()),
            Op::Var(k) => (x[k], x[k].abs()),
            Op::Add(a, b) => (v[a].0 + v[b].0, v[a].1 + v[b].1),
            Op::Sub(a, b) => (v[a].0 - v[b].0, v[a].1 + v[b].1),
            Op::Mul(a, b) => {
                let ((va, ma), (vb, mb)) = (v[a], v[b]);
                let r = va * vb;
                (r, ma * vb.abs() + va.abs() * mb + r.abs())
            }
            Op::Div(a, b) => {
                let ((va, ma), (vb, mb)) = (v[a], v[b]);
                let r = va / vb;
                (r, ma / vb.abs() + r.abs() * mb / vb.abs() + r.abs())
            }
            Op::PowC(a, e) => {
                let (va, ma) = v[a];
                let r = if e.fract() == 0.0 {
                    va.powi(e as i32)
                } else {
                    va.powf(e)
                };
                (r, (e * r / va).abs() * ma + r.abs())
            }
            Op::PowS(a, b) => {
                let ((va, ma), (vb, mb)) = (v[a], v[b]);
                let r = va.powf(vb);
                (
                    r,
                    (vb * r / va).abs() * ma + (va.ln() * r).abs() * mb + r.abs(),
                )
            }
            Op::Neg(a) => (-v[a].0, v[a].1),
            Op::Sin(a) => {
                let (va, ma) = v[a];
                (va.sin(), va.cos().abs() * ma + va.sin().abs())
            }
            Op::Cos(a) => {
                let (va, ma) = v[a];
                (va.cos(), va.sin().abs() * ma + va.cos().abs())
            }
            Op::Tan(a) => {
                let (va, ma) = v[a];
                let r = va.tan();
                (r, (1.0 + r * r) * ma + r.abs())
            }
            Op::Exp(a) => {
                let (va, ma) = v[a];
                let r = va.exp();
                (r, r * ma + r)
            }
            Op::Ln(a) => {
                let (va, ma) = v[a];
                let r = va.ln();
                (r, ma / va.abs() + r.abs())
            }
            Op::Sqrt(a) => {
                let (va, ma) = v[a];
                let r = va.sqrt();
                (r, ma / (2.0 * r) + r)
            }
        };
        v.push(r);
    }
    v
}

/// The same program over any num-dual number.
fn eval_gen<T: DualNum<Primitive = f64> + Copy>(p: &Prog, x: &[T]) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(p.ops.len());
    for op in &p.ops {
        let r = match *op {
            Op::Num(c) => T::from(c),
            Op::Var(k) => x[k],
            Op::Add(a, b) => v[a] + v[b],
            Op::Sub(a, b) => v[a] - v[b],
            Op::Mul(a, b) => v[a] * v[b],
            Op::Div(a, b) => v[a] / v[b],
            Op::PowC(a, e) => {
                if e.fract() == 0.0 {
                    v[a].powi(e as i32)
                } else {
                    v[a].powf(e)
                }
            }
            Op::PowS(a, b) => v[a].powd(v[b]),
            Op::Neg(a) => -v[a],
            Op::Sin(a) => v[a].sin(),
            Op::Cos(a) => v[a].cos(),
            Op::Tan(a) => v[a].tan(),
            Op::Exp(a) => v[a].exp(),
            Op::Ln(a) => v[a].ln(),
            Op::Sqrt(a) => v[a].sqrt(),
        };
        v.push(r);
    }
    v
}

// ---------------------------------------------------------------------------
// Graph side
// ---------------------------------------------------------------------------

fn symbols(g: &mut Graph) -> [Id; 3] {
    let s = [g.symbol("x"), g.symbol("y"), g.symbol("z")];
    for (k, &id) in s.iter().enumerate() {
        assert_eq!(g.symbol_of(id), Some(k as u32));
    }
    s
}

/// Builds every step of `p` into `g` (through the simplifying constructors,
/// in the style chosen per step) and returns the node of each step.
fn build(g: &mut Graph, syms: &[Id; 3], p: &Prog) -> Vec<Id> {
    let mut ids: Vec<Id> = Vec::with_capacity(p.ops.len());
    for (op, &style) in p.ops.iter().zip(&p.styles) {
        let s = style % 4;
        let id = match *op {
            Op::Num(c) => g.num(c),
            Op::Var(k) => syms[k],
            // style 3: one n-ary call over the operands' own operands
            Op::Add(a, b) if s == 3 => {
                let mut terms = Vec::new();
                for o in [a, b] {
                    match p.ops[o] {
                        Op::Add(c, d) => terms.extend([ids[c], ids[d]]),
                        Op::Sub(c, d) => {
                            let nd = g.neg(ids[d]);
                            terms.extend([ids[c], nd]);
                        }
                        _ => terms.push(ids[o]),
                    }
                }
                g.sum(terms)
            }
            Op::Mul(a, b) if s == 3 => {
                let mut factors = Vec::new();
                for o in [a, b] {
                    match p.ops[o] {
                        Op::Mul(c, d) => factors.extend([ids[c], ids[d]]),
                        Op::Div(c, d) => {
                            let rd = g.recip(ids[d]);
                            factors.extend([ids[c], rd]);
                        }
                        _ => factors.push(ids[o]),
                    }
                }
                g.product(factors)
            }
            Op::Add(a, b) => match s {
                0 => g.add(ids[a], ids[b]),
                1 => g.sum([ids[b], ids[a]]),
                _ => {
                    let z = g.num(0.0);
                    g.sum([ids[a], z, ids[b]])
                }
            },
            Op::Sub(a, b) => match s {
                0 => g.sub(ids[a], ids[b]),
                1 => {
                    let nb = g.neg(ids[b]);
                    g.add(nb, ids[a])
                }
                _ => {
                    let nb = g.scale(-1.0, ids[b]);
                    g.sum([ids[a], nb])
                }
            },
            Op::Mul(a, b) => match s {
                0 => g.mul(ids[a], ids[b]),
                1 => g.product([ids[b], ids[a]]),
                _ => {
                    let one = g.num(1.0);
                    g.product([ids[a], one, ids[b]])
                }
            },
            Op::Div(a, b) => match s {
                0 => g.div(ids[a], ids[b]),
                1 => {
                    let r = g.recip(ids[b]);
                    g.mul(r, ids[a])
                }
                _ => {
                    let r = g.powi(ids[b], -1);
                    g.product([ids[a], r])
                }
            },
            Op::PowC(a, e) => {
                if s == 1 && e.fract() == 0.0 {
                    g.powi(ids[a], e as i32)
                } else {
                    let e = g.num(e);
                    g.pow(ids[a], e)
                }
            }
            Op::PowS(a, b) => g.pow(ids[a], ids[b]),
            Op::Neg(a) => match s {
                0 => g.neg(ids[a]),
                1 => g.scale(-1.0, ids[a]),
                _ => {
                    let z = g.num(0.0);
                    g.sub(z, ids[a])
                }
            },
            Op::Sin(a) => {
                if s == 0 {
                    g.sin(ids[a])
                } else {
                    g.func(Func::Sin, ids[a])
                }
            }
            Op::Cos(a) => {
                if s == 0 {
                    g.cos(ids[a])
                } else {
                    g.func(Func::Cos, ids[a])
                }
            }
            Op::Tan(a) => g.func(Func::Tan, ids[a]),
            Op::Exp(a) => g.func(Func::Exp, ids[a]),
            Op::Ln(a) => g.func(Func::Ln, ids[a]),
            Op::Sqrt(a) => g.func(Func::Sqrt, ids[a]),
        };
        ids.push(id);
    }
    ids
}

/// Value and rounding-error magnitude of every node of the graph (indexed
/// by id), computed from the node structure (independent of [`Tape`]).
fn graph_mag<D: Dag>(g: &D, x: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = Vec::with_capacity(g.len());
    for node in (0..g.len()).map(|i| g.node(Id::from_index(i))) {
        let r = match node {
            Node::Const(b) => {
                let c = f64::from_bits(*b);
                (c, c.abs())
            }
            Node::Sym(k) => (x[*k as usize], x[*k as usize].abs()),
            Node::Add(ops) => ops.iter().fold((0.0, 0.0), |(s, m), o| {
                (s + v[o.index()].0, m + v[o.index()].1)
            }),
            Node::Mul(ops) => {
                let r: f64 = ops.iter().map(|o| v[o.index()].0).product();
                let mut m = (ops.len() - 1) as f64 * r.abs();
                for (i, oi) in ops.iter().enumerate() {
                    let others: f64 = ops
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != i)
                        .map(|(_, o)| v[o.index()].0.abs())
                        .product();
                    m += v[oi.index()].1 * others;
                }
                (r, m)
            }
            Node::Pow(b, e) => {
                let ((vb, mb), (ve, me)) = (v[b.index()], v[e.index()]);
                let r = vb.powf(ve);
                let me_term = if g.as_const(*e).is_some() {
                    0.0
                } else {
                    (vb.ln() * r).abs() * me
                };
                (r, (ve * r / vb).abs() * mb + me_term + r.abs())
            }
            Node::Func(f, a) => {
                let (va, ma) = v[a.index()];
                let r = f.apply_f64(va);
                let d = match f {
                    Func::Sin => va.cos().abs(),
                    Func::Cos => va.sin().abs(),
                    Func::Tan => 1.0 + r * r,
                    Func::Exp => r,
                    Func::Ln => 1.0 / va.abs(),
                    Func::Sqrt => 0.5 / r,
                };
                (r, d * ma + r.abs())
            }
        };
        v.push(r);
    }
    v
}

/// The documented canonical form of `Add` and `Mul` operand lists: at
/// least two operands, flattened, at most one constant (first in a product),
/// the others strictly increasing by id (so no duplicates). `Err` names the
/// first offending node.
fn check_canonical(g: &Graph) -> Result<(), String> {
    for (i, node) in g.nodes().iter().enumerate() {
        let (ops, is_add) = match node {
            Node::Add(ops) => (ops, true),
            Node::Mul(ops) => (ops, false),
            _ => continue,
        };
        let bad = |why: &str| Err(format!("node %{i} ({why}): {node:?}"));
        if ops.len() < 2 {
            return bad("fewer than two operands");
        }
        let consts = ops.iter().filter(|&&o| g.as_const(o).is_some()).count();
        if consts > 1 {
            return bad("more than one constant");
        }
        let rest: &[Id] = if !is_add && consts == 1 {
            if g.as_const(ops[0]).is_none() {
                return bad("constant factor not first");
            }
            &ops[1..]
        } else {
            ops
        };
        if rest.windows(2).any(|w| w[0] >= w[1]) {
            return bad("operands not strictly increasing");
        }
        for &o in ops.iter() {
            match (g.node(o), is_add) {
                (Node::Add(_), true) => return bad("sum inside a sum"),
                (Node::Mul(_), false) => return bad("product inside a product"),
                _ => {}
            }
        }
    }
    Ok(())
}

/// `|a − b| ≤ TOL · max(1, |a|, |b|, mags...)`; non-finite magnitudes are ignored.
fn agree(a: f64, b: f64, mags: &[f64]) -> bool {
    let scale = mags
        .iter()
        .filter(|m| m.is_finite())
        .fold(1f64.max(a.abs()).max(b.abs()), |s, &m| s.max(m));
    (a - b).abs() <= TOL * scale
}

fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() < HUGE
}

fn eval1(g: &Graph, id: Id, x: &[f64]) -> f64 {
    Tape::new(g, &[id]).eval(x)[0]
}

fn cfg() -> Config {
    Config {
        cases: 256,
        failure_persistence: None,
        // Fixed seed: the same cases on every run (tests stay deterministic).
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0001),
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(cfg())]

    /// Simplification never changes a value at finite points: every step of
    /// the program, built through the simplifying constructors, evaluates
    /// (via `Tape`) to the directly interpreted value.
    #[test]
    fn simplification_preserves_value(p in prog(18), pts in prop::collection::vec(point(), 3)) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let ids = build(&mut g, &syms, &p);
        let tape = Tape::new(&g, &ids);
        for x in &pts {
            let direct = eval_mag(&p, x);
            let got = tape.eval(x);
            let gm = graph_mag(&g, x);
            for (i, &id) in ids.iter().enumerate() {
                let (want, m) = direct[i];
                if !usable(want) {
                    continue;
                }
                prop_assert!(
                    agree(got[i], want, &[m, gm[id.index()].1]),
                    "step {i}: graph {} = {} but direct = {} at {:?}\nprogram: {:?}",
                    g.display(id), got[i], want, x, p.ops
                );
            }
        }
        let canon = check_canonical(&g);
        prop_assert!(canon.is_ok(), "{}", canon.unwrap_err());
    }

    /// Factoring constant coefficients, sharing partial sums, factoring
    /// shared factors and extracting common pairs before emission
    /// re-associate only: every step and its first partials evaluate as
    /// before, with no more operations.
    #[test]
    fn shared_partial_sums_preserve_values(p in prog(18), x in point()) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let mut ids = build(&mut g, &syms, &p);
        let d = g.partial(&ids, syms[0]);
        ids.extend(d);
        let before = Tape::new(&g, &ids).eval(&x);
        let ops_before = g.op_counts(&ids).total();
        let mut dag = EmitDag::from_graph(&g);
        let factored = dag.factor_constant_coefficients(&ids);
        let shared = dag.share_partial_sums(&factored.outputs);
        let shared = dag.factor_common_factors(&shared.outputs);
        let shared = dag.extract_common_pairs(&shared.outputs).outputs;
        let after = Tape::new(&dag, &shared).eval(&x);
        prop_assert!(dag.op_counts(&shared).total() <= ops_before, "sharing never adds operations");
        let gm = graph_mag(&g, &x);
        let dm = graph_mag(&dag, &x);
        for (i, (&a, &b)) in before.iter().zip(&after).enumerate() {
            if !usable(a) {
                continue;
            }
            prop_assert!(
                agree(a, b, &[gm[ids[i].index()].1, dm[shared[i].index()].1]),
                "output {i}: {} = {a} before sharing, {b} after, at {x:?}",
                g.display(ids[i])
            );
        }
    }

    /// First derivatives: `partial` (every step, every variable), `jacobian`
    /// and `jvp` along a symbolic direction, against num-dual `Dual64`
    /// evaluation of the primal, both through the graph's tape and through
    /// the direct interpreter.
    #[test]
    fn first_derivatives_match_dual(
        p in prog(16),
        dirs in [prog(6), prog(6), prog(6)],
        x in point(),
    ) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let ids = build(&mut g, &syms, &p);
        let out = ids[p.out()];
        let primal_tape = Tape::new(&g, &ids);
        let direct = eval_mag(&p, &x);

        // partial derivatives of every step
        for k in 0..3 {
            let d = g.partial(&ids, syms[k]);
            let dt = Tape::new(&g, &d).eval(&x);
            let gm = graph_mag(&g, &x);
            let mut xd = x.map(|v| Dual64::new(v, 0.0));
            xd[k].eps = 1.0;
            let via_tape = primal_tape.eval(&xd);
            let via_interp = eval_gen(&p, &xd);
            for (i, &di) in d.iter().enumerate() {
                let want = via_interp[i].eps;
                if !usable(direct[i].0) || !usable(want) {
                    continue;
                }
                let m = [gm[di.index()].1];
                prop_assert!(
                    agree(dt[i], want, &m) && agree(dt[i], via_tape[i].eps, &m),
                    "d/d{} of step {i}: {} → {} = {}, num-dual: interp {} tape {} at {:?}",
                    ["x", "y", "z"][k], g.display(ids[i]), g.display(di), dt[i],
                    want, via_tape[i].eps, x
                );
            }
        }

        // jacobian of (output, a middle step) equals the partials
        let mid = ids[p.out() / 2];
        let jac = g.jacobian(&[out, mid], &syms);
        prop_assert_eq!(jac.len(), 2);
        for (r, &f) in [out, mid].iter().enumerate() {
            prop_assert_eq!(jac[r].len(), 3);
            for k in 0..3 {
                let pk = g.partial(&[f], syms[k])[0];
                let (a, b) = (eval1(&g, jac[r][k], &x), eval1(&g, pk, &x));
                let gm = graph_mag(&g, &x);
                prop_assert!(
                    (a.is_nan() && b.is_nan()) || !usable(b)
                        || agree(a, b, &[gm[jac[r][k].index()].1, gm[pk.index()].1]),
                    "jacobian[{r}][{k}] = {a} but partial = {b}"
                );
            }
        }

        // jvp along a symbolic direction (tangents are expressions of x, y, z)
        let mut seeds = Vec::new();
        let mut tv = [0.0; 3];
        for k in 0..3 {
            let t = *build(&mut g, &syms, &dirs[k]).last().unwrap();
            seeds.push((syms[k], t));
            tv[k] = eval_mag(&dirs[k], &x).last().unwrap().0;
        }
        prop_assume!(tv.iter().all(|&t| usable(t)));
        let j = g.jvp(&ids, &seeds);
        let jt = Tape::new(&g, &j).eval(&x);
        let gm = graph_mag(&g, &x);
        let xd: Vec<Dual64> = (0..3).map(|k| Dual64::new(x[k], tv[k])).collect();
        let via_tape = primal_tape.eval(&xd);
        let via_interp = eval_gen(&p, &xd);
        for (i, &ji) in j.iter().enumerate() {
            let want = via_interp[i].eps;
            if !usable(direct[i].0) || !usable(want) {
                continue;
            }
            let m = [gm[ji.index()].1];
            prop_assert!(
                agree(jt[i], want, &m) && agree(jt[i], via_tape[i].eps, &m),
                "jvp of step {i}: {} along ({}, {}, {}) → {} = {}, num-dual: interp {} tape {} at {:?}",
                g.display(ids[i]), g.display(seeds[0].1), g.display(seeds[1].1),
                g.display(seeds[2].1), g.display(ji), jt[i], want, via_tape[i].eps, x
            );
        }
        let canon = check_canonical(&g);
        prop_assert!(canon.is_ok(), "{}", canon.unwrap_err());
    }

    /// Second derivatives: nested jvp (two directions, and one direction
    /// twice) and Hessian entries (partial of partial) against `HyperDual64`.
    ///
    /// `jvp` holds its tangent expressions fixed, but the second sweep
    /// differentiates the first result, tangent expressions included, so
    /// `jvp_w(jvp_v f) = D²f[v, w] + Df[Dv·w]`. The hyper-dual reference
    /// reproduces exactly that: with `Y = x + ε₂ w(x)` it evaluates `f` at
    /// `X = Y + ε₁ v(Y)` and reads the ε₁ε₂ part.
    #[test]
    fn second_derivatives_match_hyperdual(
        p in prog(14),
        vdir in [prog(5), prog(5), prog(5)],
        wdir in [prog(5), prog(5), prog(5)],
        x in point(),
    ) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let ids = build(&mut g, &syms, &p);
        let out = ids[p.out()];
        prop_assume!(usable(eval_mag(&p, &x)[p.out()].0));
        let primal_tape = Tape::new(&g, &[out]);
        let display_point = format!("{x:?}");

        // Hessian entries
        for i in 0..3 {
            let di = g.partial(&[out], syms[i])[0];
            for j in 0..3 {
                let h = g.partial(&[di], syms[j])[0];
                let hv = eval1(&g, h, &x);
                let mut xh = x.map(|v| HyperDual64::new(v, 0.0, 0.0, 0.0));
                xh[i].eps1 = 1.0;
                xh[j].eps2 = 1.0;
                let want = eval_gen(&p, &xh)[p.out()].eps1eps2;
                let want_tape = primal_tape.eval(&xh)[0].eps1eps2;
                if !usable(want) {
                    continue;
                }
                let m = [graph_mag(&g, &x)[h.index()].1];
                prop_assert!(
                    agree(hv, want, &m) && agree(hv, want_tape, &m),
                    "∂²/∂{i}∂{j} of {} → {} = {hv}, hyper-dual: interp {want} tape {want_tape} at {display_point}",
                    g.display(out), g.display(h)
                );
            }
        }

        // nested jvp
        let mut vs = Vec::new();
        let mut ws = Vec::new();
        for k in 0..3 {
            let v = *build(&mut g, &syms, &vdir[k]).last().unwrap();
            let w = *build(&mut g, &syms, &wdir[k]).last().unwrap();
            vs.push((syms[k], v));
            ws.push((syms[k], w));
        }
        let wval: Vec<f64> = wdir.iter().map(|d| eval_mag(d, &x).last().unwrap().0).collect();
        let vval: Vec<f64> = vdir.iter().map(|d| eval_mag(d, &x).last().unwrap().0).collect();
        prop_assume!(wval.iter().chain(&vval).all(|&t| usable(t)));
        let jv = g.jvp(&[out], &vs)[0];
        for (name, second, second_val) in [("w", &ws, &wval), ("v", &vs, &vval)] {
            let jj = g.jvp(&[jv], second)[0];
            let got = eval1(&g, jj, &x);
            // Y = x + ε₂·(second direction), X = Y + ε₁·v(Y)
            let y: Vec<HyperDual64> =
                (0..3).map(|k| HyperDual64::new(x[k], 0.0, second_val[k], 0.0)).collect();
            let e1 = HyperDual64::new(0.0, 1.0, 0.0, 0.0);
            let xh: Vec<HyperDual64> = (0..3)
                .map(|k| y[k] + e1 * *eval_gen(&vdir[k], &y).last().unwrap())
                .collect();
            let want = eval_gen(&p, &xh)[p.out()].eps1eps2;
            let want_tape = primal_tape.eval(&xh)[0].eps1eps2;
            if !usable(want) {
                continue;
            }
            let m = [graph_mag(&g, &x)[jj.index()].1];
            prop_assert!(
                agree(got, want, &m) && agree(got, want_tape, &m),
                "jvp_{name}(jvp_v f), f = {}, v = ({}, {}, {}) → {} = {got}, hyper-dual: interp {want} tape {want_tape} at {display_point}",
                g.display(out), g.display(vs[0].1), g.display(vs[1].1), g.display(vs[2].1),
                g.display(jj)
            );
        }
        let canon = check_canonical(&g);
        prop_assert!(canon.is_ok(), "{}", canon.unwrap_err());
    }

    /// substitute(x := q(y, z)) then evaluate = evaluate at x = q(y, z).
    #[test]
    fn substitution_is_evaluation(p in prog(16), q in prog_yz(8), x in point()) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let ids = build(&mut g, &syms, &p);
        let qid = *build(&mut g, &syms, &q).last().unwrap();
        let qv = eval_mag(&q, &x).last().unwrap().0;
        prop_assume!(usable(qv));
        let map: Substitution = [(syms[0], qid)].into_iter().collect();
        let subst = g.substitute(&ids, &map);
        prop_assert_eq!(subst.len(), ids.len());
        let got = Tape::new(&g, &subst).eval(&x);
        let xs = [qv, x[1], x[2]];
        let want = eval_mag(&p, &xs);
        let want_tape = Tape::new(&g, &ids).eval(&xs);
        let gm = graph_mag(&g, &x);
        let gms = graph_mag(&g, &xs);
        for i in 0..ids.len() {
            if !usable(want[i].0) {
                continue;
            }
            let m = [want[i].1, gm[subst[i].index()].1, gms[ids[i].index()].1];
            prop_assert!(
                agree(got[i], want[i].0, &m) && agree(got[i], want_tape[i], &m),
                "step {i}: {} with x := {} → {} = {}, want {} (tape {}) at {:?}",
                g.display(ids[i]), g.display(qid), g.display(subst[i]), got[i],
                want[i].0, want_tape[i], x
            );
        }
        // substituting a symbol by itself, or a symbol that does not occur, changes nothing
        let ident: Substitution = [(syms[0], syms[0])].into_iter().collect();
        prop_assert_eq!(g.substitute(&ids, &ident), ids.clone());
        let w = g.symbol("w");
        let one = g.num(1.0);
        let unused: Substitution = [(w, one)].into_iter().collect();
        prop_assert_eq!(g.substitute(&ids, &unused), ids);
        let canon = check_canonical(&g);
        prop_assert!(canon.is_ok(), "{}", canon.unwrap_err());
    }
}

// ---------------------------------------------------------------------------
// Polynomials: expand and provably_equal
// ---------------------------------------------------------------------------

/// Polynomial programs: integer constants, x/y/z, +, −, ·, negation and
/// powers 2 and 3; total degree at most 10 (so expansions stay well below
/// `MAX_EXPANDED_TERMS` and integer coefficients stay exact).
#[derive(Clone, Debug)]
struct Poly {
    ops: Vec<Op>,
    degree: Vec<u32>,
}

fn poly_from_seeds(seeds: &[Seed]) -> Poly {
    let mut p = Poly {
        ops: Vec::new(),
        degree: Vec::new(),
    };
    for &(kind, a, b, c, _) in seeds {
        let n = p.ops.len();
        let var = Op::Var(c as usize % 3);
        if n == 0 {
            p.ops.push(var);
            p.degree.push(1);
            continue;
        }
        let (a, b) = (a as usize % n, b as usize % n);
        let (da, db) = (p.degree[a], p.degree[b]);
        let (op, d) = match kind % 8 {
            0 => (Op::Num(f64::from(c % 7) - 3.0), 0),
            1 => (var, 1),
            2 => (Op::Add(a, b), da.max(db)),
            3 => (Op::Sub(a, b), da.max(db)),
            4 | 5 => (Op::Mul(a, b), da + db),
            6 => {
                let e = 2 + u32::from(c % 2);
                (Op::PowC(a, f64::from(e)), da * e)
            }
            _ => (Op::Neg(a), da),
        };
        if d > 10 {
            p.ops.push(var);
            p.degree.push(1);
        } else {
            p.ops.push(op);
            p.degree.push(d);
        }
    }
    p
}

fn poly() -> impl Strategy<Value = Poly> {
    seeds(14).prop_map(|s| poly_from_seeds(&s))
}

fn build_poly(g: &mut Graph, syms: &[Id; 3], p: &Poly) -> Vec<Id> {
    let styles = vec![0u8; p.ops.len()];
    let prog = Prog {
        ops: p.ops.clone(),
        styles,
        depth: vec![0; p.ops.len()],
    };
    build(g, syms, &prog)
}

/// The same polynomial built differently: commuted operands, subtraction as
/// addition of a negation, powers as repeated products, and products
/// distributed over sums whenever an operand is a sum step.
fn build_poly_rearranged(g: &mut Graph, syms: &[Id; 3], p: &Poly) -> Vec<Id> {
    let mut ids: Vec<Id> = Vec::with_capacity(p.ops.len());
    for op in &p.ops {
        let id = match *op {
            Op::Num(c) => g.num(c),
            Op::Var(k) => syms[k],
            Op::Add(a, b) => g.sum([ids[b], ids[a]]),
            Op::Sub(a, b) => {
                let m1 = g.num(-1.0);
                let nb = g.product([ids[b], m1]);
                g.sum([nb, ids[a]])
            }
            Op::Mul(a, b) => match (p.ops[a], p.ops[b]) {
                (_, Op::Add(c, d)) => {
                    let l = g.mul(ids[c], ids[a]);
                    let r = g.mul(ids[a], ids[d]);
                    g.add(r, l)
                }
                (Op::Add(c, d), _) => {
                    let l = g.mul(ids[b], ids[c]);
                    let r = g.mul(ids[d], ids[b]);
                    g.sum([l, r])
                }
                _ => g.product([ids[b], ids[a]]),
            },
            Op::PowC(a, e) => {
                let sq = g.mul(ids[a], ids[a]);
                if e == 2.0 { sq } else { g.mul(sq, ids[a]) }
            }
            Op::Neg(a) => {
                let z = g.num(0.0);
                g.sub(z, ids[a])
            }
            _ => unreachable!("not a polynomial step"),
        };
        ids.push(id);
    }
    ids
}

/// Absolute-value evaluation of a polynomial node: the sum of the absolute
/// values of all terms, the rounding-error scale of the expanded form.
fn poly_abs(g: &Graph, id: Id, x: &[f64]) -> f64 {
    let ax: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    let v = graph_mag(g, &ax);
    v[id.index()].0
}

proptest! {
    #![proptest_config(cfg())]

    /// expand(t) has t's value; t equals a rearranged build of itself;
    /// t does not equal t + 1.
    #[test]
    fn expand_and_provably_equal(p in poly(), x in point()) {
        let mut g = Graph::new();
        let syms = symbols(&mut g);
        let t = *build_poly(&mut g, &syms, &p).last().unwrap();
        let r = *build_poly_rearranged(&mut g, &syms, &p).last().unwrap();
        let e = g.expand(t);
        prop_assert!(e.is_some(), "expand gave up on {}", g.display(t));
        let e = e.unwrap();
        let (tv, ev) = (eval1(&g, t, &x), eval1(&g, e, &x));
        let rv = eval1(&g, r, &x);
        let direct = eval_mag(
            &Prog { ops: p.ops.clone(), styles: vec![], depth: vec![] },
            &x,
        );
        let (dv, dm) = *direct.last().unwrap();
        let m = [dm, poly_abs(&g, t, &x), poly_abs(&g, e, &x), poly_abs(&g, r, &x)];
        prop_assert!(
            agree(ev, dv, &m) && agree(tv, dv, &m) && agree(rv, dv, &m),
            "t = {} = {tv}, expanded {} = {ev}, rearranged {} = {rv}, direct {dv} at {x:?}",
            g.display(t), g.display(e), g.display(r)
        );
        prop_assert!(
            g.provably_equal(t, r),
            "not proven: {} == {}", g.display(t), g.display(r)
        );
        prop_assert!(g.provably_equal(r, t));
        let er = g.expand(r).unwrap();
        prop_assert_eq!(e, er, "expansions differ: {} vs {}", g.display(e), g.display(er));
        let one = g.num(1.0);
        let t1 = g.add(t, one);
        prop_assert!(!g.provably_equal(t, t1), "proved {} == {}", g.display(t), g.display(t1));
        prop_assert!(!g.provably_equal(t1, r));
        let canon = check_canonical(&g);
        prop_assert!(canon.is_ok(), "{}", canon.unwrap_err());
    }
}

// ---------------------------------------------------------------------------
// Deterministic tests
// ---------------------------------------------------------------------------

/// x_{k+1} = sin(x_k)·y + x_k for `steps` steps (three new nodes each).
fn chain(g: &mut Graph, steps: usize) -> (Id, Id, Id) {
    let x = g.symbol("x");
    let y = g.symbol("y");
    let mut xk = x;
    for _ in 0..steps {
        let s = g.sin(xk);
        let m = g.mul(s, y);
        xk = g.add(m, xk);
    }
    (x, y, xk)
}

/// x_{k+1} = sin(x_k·y) + cos(x_k) for `steps` steps (four new nodes each).
fn chain_nonflat(g: &mut Graph, steps: usize) -> (Id, Id, Id) {
    let x = g.symbol("x");
    let y = g.symbol("y");
    let mut xk = x;
    for _ in 0..steps {
        let m = g.mul(xk, y);
        let s = g.sin(m);
        let c = g.cos(xk);
        xk = g.add(s, c);
    }
    (x, y, xk)
}

fn total_operands(g: &Graph, outputs: &[Id]) -> usize {
    g.cone(outputs)
        .iter()
        .map(|&id| match g.node(id) {
            Node::Add(ops) | Node::Mul(ops) => ops.len(),
            Node::Pow(..) => 2,
            Node::Func(..) => 1,
            _ => 0,
        })
        .sum()
}

/// Derivatives of a 10_000-node chain add O(n) nodes.
///
/// Note (measured, not asserted): in this chain every `x_k` is a sum, and
/// `x_k + t` flattens it, so `x_k` has k operands: the node count is linear
/// but the operand count (and `op_counts`) of primal and derivative alike is
/// quadratic in the chain length (n = 10_001 nodes: the primal needs
/// 5_562_777 operations, its partial 11_125_551). `chain_nonflat` below has no nested sums
/// and is linear in every measure.
#[test]
fn derivative_size_is_linear() {
    let mut g = Graph::new();
    let (x, y, out) = chain(&mut g, 3_333);
    let n = g.len();
    assert!(n >= 10_000);

    let d = g.partial(&[out], x)[0];
    let partial_new = g.len() - n;

    // symbolic direction: (x, y) ↦ (y, x·y)
    let xy = g.mul(x, y);
    let before_jvp = g.len();
    let j = g.jvp(&[out], &[(x, y), (y, xy)])[0];
    let jvp_new = g.len() - before_jvp;

    // Measured (n = 10_001): partial adds 13_332 nodes (4/3·n: cos, product
    // and sum per step), the two-symbol jvp 16_666 (5/3·n). Bounds: c = 1.5, 2.
    assert!(
        2 * partial_new <= 3 * n,
        "partial added {partial_new} nodes to {n}"
    );
    assert!(jvp_new <= 2 * n, "jvp added {jvp_new} nodes to {n}");

    // and the results are right
    let pt = [0.3, 0.01];
    let tape = Tape::new(&g, &[out]);
    let ad = tape.eval(&[Dual64::new(pt[0], 1.0), Dual64::new(pt[1], 0.0)])[0].eps;
    let aj = tape.eval(&[Dual64::new(pt[0], pt[1]), Dual64::new(pt[1], pt[0] * pt[1])])[0].eps;
    let (dv, jv) = (eval1(&g, d, &pt), eval1(&g, j, &pt));
    assert!(agree(dv, ad, &[]), "{dv} vs {ad}");
    assert!(agree(jv, aj, &[]), "{jv} vs {aj}");

    // A chain without nested sums: linear in nodes, operands and operations,
    // to second order.
    let mut g = Graph::new();
    let (x, y, out) = chain_nonflat(&mut g, 2_500);
    let n = g.len();
    assert!(n >= 10_000);
    let (n_ops, n_opnds) = (g.op_counts(&[out]).total(), total_operands(&g, &[out]));
    let d = g.partial(&[out], x)[0];
    let partial_new = g.len() - n;
    let before = g.len();
    let dd = g.partial(&[d], y)[0];
    let second_new = g.len() - before;
    let (d_ops, dd_ops) = (g.op_counts(&[d]).total(), g.op_counts(&[dd]).total());
    let (d_opnds, dd_opnds) = (total_operands(&g, &[d]), total_operands(&g, &[dd]));
    // Measured (n = 10_002): partial adds 19_999 nodes (2·n), the second
    // partial 49_982 (5·n); operations 10_000 → 27_495 → 84_972, operands
    // 15_000 → 39_994 → 124_956. Bounds: c = 2.5 and 6 for nodes, 3 and 9
    // for operations and operands.
    assert!(
        2 * partial_new <= 5 * n,
        "partial added {partial_new} nodes to {n}"
    );
    assert!(
        second_new <= 6 * n,
        "second partial added {second_new} nodes to {n}"
    );
    assert!(
        d_ops <= 3 * n_ops && dd_ops <= 9 * n_ops,
        "ops {n_ops} → {d_ops} → {dd_ops}"
    );
    assert!(
        d_opnds <= 3 * n_opnds && dd_opnds <= 9 * n_opnds,
        "operands {n_opnds} → {d_opnds} → {dd_opnds}"
    );
    let pt = [0.3, 0.7];
    let h = Tape::new(&g, &[out]).eval(&[
        HyperDual64::new(pt[0], 1.0, 0.0, 0.0),
        HyperDual64::new(pt[1], 0.0, 1.0, 0.0),
    ])[0];
    let (dv, ddv) = (eval1(&g, d, &pt), eval1(&g, dd, &pt));
    assert!(agree(dv, h.eps1, &[]), "{dv} vs {}", h.eps1);
    assert!(agree(ddv, h.eps1eps2, &[]), "{ddv} vs {}", h.eps1eps2);
}

#[test]
fn hash_consing_rebuild_adds_nothing() {
    let build_big = |g: &mut Graph| -> Id {
        let (x, y, out) = chain(g, 1_000);
        let mut acc = out;
        for k in 0..200 {
            let c = g.num(f64::from(k) * 0.25);
            let s = g.sin(acc);
            let p = g.product([c, s, x]);
            let q = g.div(p, y);
            let e = g.num(2.0);
            let r = g.pow(q, e);
            acc = g.sub(r, acc);
        }
        acc
    };
    let mut g = Graph::new();
    let a = build_big(&mut g);
    let n = g.len();
    let b = build_big(&mut g);
    assert_eq!(a, b);
    assert_eq!(g.len(), n, "rebuilding an existing expression added nodes");
    // derivatives are hash-consed too
    let x = g.find_symbol("x").unwrap();
    let d1 = g.partial(&[a], x)[0];
    let n2 = g.len();
    let d2 = g.partial(&[b], x)[0];
    assert_eq!(d1, d2);
    assert_eq!(g.len(), n2);
}

#[test]
fn op_counts_of_a_known_expression() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let z = g.symbol("z");
    let sx = g.sin(x);
    let a = g.mul(sx, y); // 1 mul, 1 sin
    let b = g.powi(x, 2); // 1 mul
    let c = g.recip(z); // 1 div; subtracted below: 1 negation (add)
    let d = g.func(Func::Sqrt, x); // 1 sqrt
    let e = g.powi(x, 3); // 1 powi
    let f = g.func(Func::Exp, y); // 1 exp/ln
    let h = g.func(Func::Tan, z); // 1 tan
    let half = g.num(0.5);
    let k = g.pow(x, half); // 1 sqrt
    let l = g.pow(x, y); // 1 powf
    let m = g.cos(y); // 1 cos
    let mc = g.neg(c);
    let total = g.sum([a, b, mc, d, e, f, h, k, l, m]); // 9 adds (−c is a subtraction there)
    let expect = OpCounts {
        add: 9,
        mul: 2,
        div: 1,
        powi: 1,
        powf: 1,
        sin_cos: 2,
        tan: 1,
        exp_ln: 1,
        sqrt: 2,
    };
    assert_eq!(g.op_counts(&[total]), expect, "{}", g.display(total));
    assert_eq!(g.op_counts(&[total]).total(), 20);
    // shared nodes are counted once; −c as an output of its own is a negation
    assert_eq!(
        g.op_counts(&[total, a, sx, mc]),
        OpCounts { add: 10, ..expect }
    );
    // −x·y: the −1 factor is a negation (one add) plus one multiplication
    let nxy = {
        let p = g.mul(x, y);
        g.neg(p)
    };
    let c2 = g.op_counts(&[nxy]);
    assert_eq!((c2.add, c2.mul, c2.total()), (1, 1, 2));
    // 2·sin(x)·sin(x) = 2·sin(x)²: two multiplications (one is the square), one sine
    let two = g.num(2.0);
    let s2 = g.product([two, sx, sx]);
    let c3 = g.op_counts(&[s2]);
    assert_eq!(
        (c3.mul, c3.sin_cos, c3.total()),
        (2, 1, 3),
        "{}",
        g.display(s2)
    );
    // a constant or a symbol costs nothing
    assert_eq!(g.op_counts(&[x, two]).total(), 0);
}

/// Regression: terms `c·(a + b)` whose coefficients add up to exactly 1 used
/// to leave the sum `a + b` as an operand of the outer sum (`Add` inside
/// `Add`, breaking the documented canonical form, so `2(x + y) − (x + y) + z`
/// and `x + y + z` were different nodes).
#[test]
fn collected_sum_terms_are_flattened() {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let z = g.symbol("z");
    let s = g.add(x, y);
    let s2 = g.scale(2.0, s);
    let ns = g.neg(s);
    let u = g.sum([s2, ns, z]);
    let flat = g.sum([x, y, z]);
    assert_eq!(u, flat, "{} is {:?}", g.display(u), g.node(u));
    // the same with a constant and a second-level sum inside the collected one
    let two = g.num(2.0);
    let inner = g.scale(3.0, flat); // 3(x + y + z)
    let t = g.sum([inner, x, two]); // 3(x + y + z) + x + 2
    let t2 = g.scale(0.5, t);
    let t3 = g.scale(0.5, t);
    let w = g.sum([t2, t3, y]); // t + y
    let direct = g.sum([t, y]);
    assert_eq!(w, direct);
    check_canonical(&g).unwrap();
    let v = g.eval(&[w], &[1.0, 2.0, 3.0])[0];
    assert_eq!(v, 3.0 * 6.0 + 1.0 + 2.0 + 2.0);
}
