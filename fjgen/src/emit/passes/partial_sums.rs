//! Partial sums and products shared: every sum (product) whose operands
//! include all operands of another sum (product) of the cone reuses that
//! one (see the [`super`] documentation).

use rustc_hash::FxHashMap as HashMap;

use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

/// How many candidate sums per operand are looked at (bounds the pass on
/// very large cones; more only finds more sharing).
const MAX_CANDIDATES: usize = 48;

/// True when every element of sorted `small` occurs in sorted `big`.
fn is_subset(small: &[Id], big: &[Id]) -> bool {
    let mut it = big.iter();
    small.iter().all(|s| it.by_ref().any(|b| b == s))
}

/// Removes the elements of sorted `small` from sorted `big`.
fn remove_subset(big: &[Id], small: &[Id]) -> Vec<Id> {
    let mut out = Vec::with_capacity(big.len() - small.len());
    let mut j = 0;
    for &b in big {
        if j < small.len() && small[j] == b {
            j += 1;
        } else {
            out.push(b);
        }
    }
    out
}

/// Known n-ary nodes of one kind: their (flattened, mapped, sorted) operand
/// sets and the node that computes each.
#[derive(Default)]
struct Known {
    sets: Vec<(Vec<Id>, Id)>,
    by_operand: HashMap<Id, Vec<usize>>,
}

impl Known {
    /// Greedily replaces the largest known proper subsets of `ops` by their nodes.
    fn reduce(&self, mut ops: Vec<Id>) -> Vec<Id> {
        if ops.windows(2).any(|w| w[0] == w[1]) {
            return ops; // a repeated operand: leave as is
        }
        loop {
            let mut best: Option<usize> = None;
            for o in &ops {
                let Some(list) = self.by_operand.get(o) else {
                    continue;
                };
                for &k in list.iter().rev().take(MAX_CANDIDATES) {
                    let (set, _) = &self.sets[k];
                    let better = best.is_none_or(|b| set.len() > self.sets[b].0.len());
                    if better && set.len() >= 2 && set.len() < ops.len() && is_subset(set, &ops) {
                        best = Some(k);
                    }
                }
            }
            let Some(k) = best else { return ops };
            let (set, node) = &self.sets[k];
            let mut rest = remove_subset(&ops, set);
            rest.push(*node);
            rest.sort_unstable();
            ops = rest;
        }
    }

    fn insert(&mut self, set: Vec<Id>, node: Id) {
        let k = self.sets.len();
        for &o in &set {
            self.by_operand.entry(o).or_default().push(k);
        }
        self.sets.push((set, node));
    }
}

impl EmitDag {
    /// Rewrites the cone of `outputs` so that sums and products reuse the
    /// partial sums and products the cone already computes (see the module
    /// documentation). Returns the new outputs. Values are unchanged up to
    /// rounding; the operation count never grows.
    pub fn share_partial_sums(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        let (mut sums, mut products) = (Known::default(), Known::default());
        self.rewrite_cone(outputs, &cone, |dag, _, node, new| {
            let (is_add, ops) = match node {
                Node::Add(ops) => (true, ops),
                Node::Mul(ops) => (false, ops),
                _ => return None,
            };
            let mut mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
            mapped.sort_unstable();
            // A product's constant stays out of the sharing: `2·a·b`
            // reuses `a·b`, and is emitted with its constant first.
            let constant = if is_add {
                None
            } else {
                mapped.iter().position(|&o| dag.as_const(o).is_some())
            };
            let c = constant.map(|p| mapped.remove(p));
            let known = if is_add { &mut sums } else { &mut products };
            let mut final_ops = known.reduce(mapped.clone());
            if let Some(c) = c {
                final_ops.insert(0, c);
            }
            let nid = if final_ops.len() == 1 {
                final_ops[0]
            } else if is_add {
                dag.intern(Node::Add(final_ops.into_boxed_slice()))
            } else {
                dag.intern(Node::Mul(final_ops.into_boxed_slice()))
            };
            // Without its constant, a product is only reusable when the
            // constant is 1 (no constant at all).
            if mapped.len() >= 2 && c.is_none() {
                known.insert(mapped, nid);
            }
            Some(nid)
        })
    }
}
