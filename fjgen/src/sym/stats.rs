//! Operation counts of a set of outputs, as straight-line code would do them.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::fmt;

use super::dag::Dag;
use super::graph::{Func, Graph, Id, Node, as_int_exponent};

/// Floating-point operations needed to evaluate a cone once, each shared
/// node counted once, as the emitted code does them. An n-ary sum counts n−1
/// additions (subtractions included); a product n−1 multiplications or
/// divisions; a negation counts one addition unless its only use is in a sum
/// (then it is a subtraction there); `x^−1` is a division unless its only use
/// is in a product (then it turns a multiplication into a division); `x^2` is a
/// multiplication, other integer powers `powi`; `sin a` and `cos a` of one
/// argument count one `sin_cos`.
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
    /// Counts the operations of the cone of `outputs` as the emitted code
    /// does them (see [`OpCounts`]).
    pub fn op_counts(&self, outputs: &[Id]) -> OpCounts {
        op_counts(self, outputs)
    }
}

/// Counts the operations of the cone of `outputs` in any [`Dag`] as the
/// emitted code does them (see [`OpCounts`]).
pub fn op_counts<D: Dag>(dag: &D, outputs: &[Id]) -> OpCounts {
    let cone = dag.cone(outputs);
    // A negation (reciprocal) is inlined into its user only when it has
    // exactly one use, by a sum (product); a let-bound one costs its op.
    let mut uses: HashMap<Id, (usize, bool, bool)> = HashMap::default(); // (uses, by a sum, by a product)
    for &o in outputs {
        uses.entry(o).or_insert((0, true, true)).0 += 2;
    }
    for &id in &cone {
        let is_add = matches!(dag.node(id), Node::Add(_));
        // A product that multiplies at least two values besides a −1:
        // one of its multiplications can be the division by a reciprocal.
        let is_mul = match dag.node(id) {
            Node::Mul(ops) => ops.len() - usize::from(dag.as_const(ops[0]) == Some(-1.0)) >= 2,
            _ => false,
        };
        dag.for_each_operand(id, |o| {
            let u = uses.entry(o).or_insert((0, true, true));
            u.0 += 1;
            u.1 &= is_add;
            u.2 &= is_mul;
        });
    }
    let inlined_into_sum = |id: &Id| uses.get(id).is_some_and(|&(n, s, _)| n == 1 && s);
    let inlined_into_product = |id: &Id| uses.get(id).is_some_and(|&(n, _, p)| n == 1 && p);
    let sines: HashSet<Id> = cone
        .iter()
        .filter_map(|&id| match dag.node(id) {
            Node::Func(Func::Sin, a) => Some(*a),
            _ => None,
        })
        .collect();
    let mut c = OpCounts::default();
    for &id in &cone {
        match dag.node(id) {
            Node::Const(_) | Node::Sym(_) => {}
            Node::Add(ops) => c.add += ops.len() - 1,
            Node::Mul(ops) => {
                if dag.as_const(ops[0]) == Some(-1.0) {
                    if !inlined_into_sum(&id) {
                        c.add += 1;
                    }
                    c.mul += ops.len().saturating_sub(2);
                } else {
                    c.mul += ops.len() - 1;
                }
            }
            Node::Pow(_, e) => match dag.as_const(*e).map(|v| (v, as_int_exponent(v))) {
                Some((_, Some(-1))) => {
                    if !inlined_into_product(&id) {
                        c.div += 1;
                    }
                }
                Some((_, Some(2))) => c.mul += 1,
                Some((_, Some(_))) => c.powi += 1,
                Some((0.5, None)) => c.sqrt += 1,
                _ => c.powf += 1,
            },
            Node::Func(f, a) => match f {
                Func::Sin => c.sin_cos += 1,
                Func::Cos => {
                    if !sines.contains(a) {
                        c.sin_cos += 1;
                    }
                }
                Func::Tan => c.tan += 1,
                Func::Exp | Func::Ln => c.exp_ln += 1,
                Func::Sqrt => c.sqrt += 1,
            },
        }
    }
    c
}
