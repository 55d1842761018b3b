//! Constants distributed over sums whose every term carries a constant
//! coefficient.

use rustc_hash::FxHashMap as HashMap;

use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

impl EmitDag {
    /// Distributes a constant over a sum whose every term carries a
    /// constant coefficient: `c·(c₁·a + c₂·b + k)` becomes
    /// `(c c₁)·a + (c c₂)·b + c k`, one multiplication fewer (the α1 of eq 9
    /// is `K⁻¹[D a + …]`, and with constant D and g every term of the
    /// bracket is scaled already). Only a product used once, of a sum used
    /// by it alone whose terms are used by that sum alone, is rewritten, so
    /// nothing is computed twice; the terms join the sum that uses the
    /// product, like terms collected. Values only re-associate. Runs first
    /// of the arithmetic passes (after the angle sums, which only add
    /// products of sines and cosines): the passes after it factor shared
    /// coefficients back where two terms have the same one.
    pub fn distribute_constants(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        let uses = self.use_counts(outputs, &cone);
        let once = |id: &Id| uses.get(id).copied().unwrap_or(0) == 1;
        self.rewrite_cone(outputs, &cone, |dag, id, node, new| match node {
            Node::Add(ops) => {
                let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                if mapped == ops.to_vec() {
                    return Some(id);
                }
                // A distributed product used here alone joins this sum; one
                // used elsewhere too stays a sum of its own.
                let mut terms = Vec::with_capacity(mapped.len());
                for (o, &t) in ops.iter().zip(&mapped) {
                    match dag.node(t) {
                        Node::Add(inner) if once(o) && !matches!(dag.node(*o), Node::Add(_)) => {
                            terms.extend_from_slice(inner)
                        }
                        _ => terms.push(t),
                    }
                }
                Some(dag.flat_sum(&terms))
            }
            Node::Mul(ops) => match *ops {
                [k, sum] if once(&sum) => match dag.as_const(k) {
                    Some(c) if c.is_finite() => {
                        let single = once_of(&sum, dag, &uses);
                        dag.scaled_terms(c, new[&sum], &single)
                    }
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        })
    }

    /// The sum `sum` with each term multiplied by `c` into its own
    /// constant coefficient (its constant terms folded into one), or `None`
    /// if a term has no constant coefficient or is used elsewhere (`single`
    /// says which terms are used once).
    fn scaled_terms(&mut self, c: f64, sum: Id, single: &[bool]) -> Option<Id> {
        let Node::Add(terms) = self.node(sum).clone() else {
            return None;
        };
        if single.len() != terms.len() || !single.iter().all(|&s| s) {
            return None;
        }
        let mut out = Vec::with_capacity(terms.len());
        for &t in terms.iter() {
            match self.node(t).clone() {
                Node::Const(b) => {
                    let k = c * f64::from_bits(b);
                    if !k.is_finite() {
                        return None;
                    }
                    out.push(self.num(k));
                }
                Node::Mul(f) if f.len() >= 2 => {
                    // A coefficient of ±1 costs nothing (a sign): scaling
                    // it would cost a multiplication.
                    let k = self.as_const(f[0]).filter(|k| k.abs() != 1.0)?;
                    let ck = c * k;
                    if !ck.is_finite() || ck == 0.0 {
                        return None;
                    }
                    let mut g = vec![self.num(ck)];
                    g.extend_from_slice(&f[1..]);
                    out.push(self.intern(Node::Mul(g.into_boxed_slice())));
                }
                _ => return None,
            }
        }
        Some(self.flat_sum(&out))
    }
}

/// For the sum `sum` of the original cone: whether each of its terms is
/// used by it alone.
fn once_of(sum: &Id, dag: &EmitDag, uses: &HashMap<Id, usize>) -> Vec<bool> {
    match dag.node(*sum) {
        Node::Add(terms) => terms
            .iter()
            .map(|t| uses.get(t).copied().unwrap_or(0) == 1)
            .collect(),
        _ => Vec::new(),
    }
}
