//! Operation counts of a set of outputs, as straight-line code would do them.

use std::fmt;

use super::graph::{Func, Graph, Id, Node, as_int_exponent};

/// Floating-point operations needed to evaluate a cone once, each shared
/// node counted once. An n-ary sum counts n−1 additions; a product n−1
/// multiplications (a factor `−1` is a negation, counted as an addition);
/// `x^−1` is a division, `x^2` a multiplication, other integer powers `powi`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    pub add: usize,
    pub mul: usize,
    pub div: usize,
    pub powi: usize,
    pub powf: usize,
    pub sin_cos: usize,
    pub tan: usize,
    pub exp_ln: usize,
    pub sqrt: usize,
}

impl OpCounts {
    /// All operations together.
    pub fn total(&self) -> usize {
        self.add
            + self.mul
            + self.div
            + self.powi
            + self.powf
            + self.sin_cos
            + self.tan
            + self.exp_ln
            + self.sqrt
    }
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ops (add {}, mul {}, div {}, powi {}, powf {}, sin/cos {}, tan {}, exp/ln {}, sqrt {})",
            self.total(),
            self.add,
            self.mul,
            self.div,
            self.powi,
            self.powf,
            self.sin_cos,
            self.tan,
            self.exp_ln,
            self.sqrt
        )
    }
}

impl Graph {
    /// Counts the operations of the cone of `outputs`.
    pub fn op_counts(&self, outputs: &[Id]) -> OpCounts {
        let mut c = OpCounts::default();
        for id in self.cone(outputs) {
            match self.node(id) {
                Node::Const(_) | Node::Sym(_) => {}
                Node::Add(ops) => c.add += ops.len() - 1,
                Node::Mul(ops) => {
                    if self.as_const(ops[0]) == Some(-1.0) {
                        c.add += 1;
                        c.mul += ops.len().saturating_sub(2);
                    } else {
                        c.mul += ops.len() - 1;
                    }
                }
                Node::Pow(_, e) => match self.as_const(*e).map(|v| (v, as_int_exponent(v))) {
                    Some((_, Some(-1))) => c.div += 1,
                    Some((_, Some(2))) => c.mul += 1,
                    Some((_, Some(_))) => c.powi += 1,
                    Some((0.5, None)) => c.sqrt += 1,
                    _ => c.powf += 1,
                },
                Node::Func(f, _) => match f {
                    Func::Sin | Func::Cos => c.sin_cos += 1,
                    Func::Tan => c.tan += 1,
                    Func::Exp | Func::Ln => c.exp_ln += 1,
                    Func::Sqrt => c.sqrt += 1,
                },
            }
        }
        c
    }
}
