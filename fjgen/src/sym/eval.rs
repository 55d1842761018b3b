//! Evaluation of graph nodes at a point, generic over the scalar type.
//!
//! A [`Tape`] is the cone of a set of outputs flattened into a straight-line
//! program over value slots; it evaluates in `f64` or in any num-dual number.

use num_dual::DualNum;

use super::dag::Dag;
use super::graph::{Func, Graph, Id, Node, as_int_exponent};

/// One instruction: writes slot `i` (its position in the tape).
#[derive(Clone, Debug)]
enum Instr {
    Const(f64),
    Sym(u32),
    Add(Vec<u32>),
    Mul(Vec<u32>),
    Powi(u32, i32),
    Powf(u32, f64),
    Pow(u32, u32),
    Func(Func, u32),
}

/// A compiled straight-line program for a set of outputs.
#[derive(Clone, Debug)]
pub struct Tape {
    instrs: Vec<Instr>,
    outputs: Vec<u32>,
    symbol_count: usize,
}

impl Tape {
    /// Flattens the cone of `outputs`. Linear in the cone's size.
    pub fn new<D: Dag>(graph: &D, outputs: &[Id]) -> Tape {
        let cone = graph.cone(outputs);
        let mut slot =
            rustc_hash::FxHashMap::with_capacity_and_hasher(cone.len(), Default::default());
        let mut instrs = Vec::with_capacity(cone.len());
        for (i, &id) in cone.iter().enumerate() {
            let s = |o: &Id| -> u32 { slot[o] };
            let ins = match graph.node(id) {
                Node::Const(b) => Instr::Const(f64::from_bits(*b)),
                Node::Sym(k) => Instr::Sym(*k),
                Node::Add(ops) => Instr::Add(ops.iter().map(s).collect()),
                Node::Mul(ops) => Instr::Mul(ops.iter().map(s).collect()),
                Node::Pow(b, e) => match graph.as_const(*e) {
                    Some(ev) => match as_int_exponent(ev) {
                        Some(n) => Instr::Powi(s(b), n),
                        None => Instr::Powf(s(b), ev),
                    },
                    None => Instr::Pow(s(b), s(e)),
                },
                Node::Func(f, a) => Instr::Func(*f, s(a)),
            };
            instrs.push(ins);
            slot.insert(id, i as u32);
        }
        Tape {
            instrs,
            outputs: outputs.iter().map(|o| slot[o]).collect(),
            symbol_count: graph.symbol_count(),
        }
    }

    /// Number of instructions.
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    /// True for a tape without instructions.
    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    /// Evaluates the outputs. `symbols[k]` is the value of the graph's
    /// symbol `k` (as in [`Node::Sym`]); symbols the tape does not read may
    /// hold anything.
    ///
    /// # Panics
    /// If `symbols` is shorter than the graph's symbol table was when the tape was made.
    pub fn eval<T: DualNum<Primitive = f64> + Copy>(&self, symbols: &[T]) -> Vec<T> {
        assert!(
            symbols.len() >= self.symbol_count,
            "one value per symbol is needed"
        );
        let mut v: Vec<T> = Vec::with_capacity(self.instrs.len());
        for ins in &self.instrs {
            let x = match ins {
                Instr::Const(c) => T::from(*c),
                Instr::Sym(k) => symbols[*k as usize],
                Instr::Add(ops) => {
                    let mut acc = v[ops[0] as usize];
                    for &o in &ops[1..] {
                        acc += v[o as usize];
                    }
                    acc
                }
                Instr::Mul(ops) => {
                    let mut acc = v[ops[0] as usize];
                    for &o in &ops[1..] {
                        acc *= v[o as usize];
                    }
                    acc
                }
                Instr::Powi(b, n) => match n {
                    -1 => v[*b as usize].recip(),
                    2 => v[*b as usize] * v[*b as usize],
                    _ => v[*b as usize].powi(*n),
                },
                Instr::Powf(b, e) => v[*b as usize].powf(*e),
                Instr::Pow(b, e) => v[*b as usize].powd(v[*e as usize]),
                Instr::Func(f, a) => {
                    let a = v[*a as usize];
                    match f {
                        Func::Sin => a.sin(),
                        Func::Cos => a.cos(),
                        Func::Tan => a.tan(),
                        Func::Exp => a.exp(),
                        Func::Ln => a.ln(),
                        Func::Sqrt => a.sqrt(),
                    }
                }
            };
            v.push(x);
        }
        self.outputs.iter().map(|&o| v[o as usize]).collect()
    }
}

impl Graph {
    /// Evaluates `outputs` with the given symbol values (indexed like the
    /// graph's symbol table). For repeated evaluation build a [`Tape`] once.
    pub fn eval<T: DualNum<Primitive = f64> + Copy>(
        &self,
        outputs: &[Id],
        symbols: &[T],
    ) -> Vec<T> {
        Tape::new(self, outputs).eval(symbols)
    }
}
