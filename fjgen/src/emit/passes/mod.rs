//! The emission passes: rewrites of one function's cone, on the emission
//! stage's own [`EmitDag`], that lower the operation count of the emitted
//! straight-line code without changing its values beyond rounding (they
//! only re-associate and factor, or apply the addition theorems):
//!
//! - [`EmitDag::expand_angle_sums`] (`angle_sums`): `sin(a + b)` and
//!   `cos(a + b)` from the sines and cosines of `a` and `b`;
//! - [`EmitDag::distribute_constants`] (`distribute`):
//!   `c·(c₁·a + c₂·b)` → `(c c₁)·a + (c c₂)·b`;
//! - [`EmitDag::factor_constant_coefficients`] (`constant_coefficients`):
//!   `c·a − c·b + d` → `c·(a − b) + d`;
//! - [`EmitDag::share_partial_sums`] (`partial_sums`): the graph's
//!   constructors flatten sums and products whole, which makes equal
//!   expressions one node but hides sharing: with `r̂1 = p1 + l1 e1` and
//!   `v1 = q̇1d − λ1 e1`, the sum `q̂̇1 = r̂1 + v1` is stored as the
//!   four-operand `p1 + l1 e1 + q̇1d − λ1 e1`, and straight-line code would
//!   add four terms where one addition of two existing values does; this
//!   pass makes every sum (product) whose operands include all operands of
//!   another sum (product) of the cone reuse that one;
//! - [`EmitDag::factor_common_factors`] (`common_factors`):
//!   `x·a + x·b + d` → `x·(a + b) + d`;
//! - [`EmitDag::extract_common_pairs`] (`common_pairs`): operand pairs that
//!   several sums (or products) share computed once.
//!
//! Every pass is one walk over the cone (`EmitDag::rewrite_cone`): the
//! nodes in id (topological) order, each rebuilt from the images of its
//! operands by the pass's rule for that node, or else as it is with its
//! operands replaced (`EmitDag::remap`). [`run`] chains them as the
//! generator does. Each pass returns a [`Rewrite`]: the new outputs and
//! the image of every node, so that the law's named quantities can be
//! followed into the emitted code.

use rustc_hash::FxHashMap as HashMap;

use super::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

mod angle_sums;
mod common_factors;
mod common_pairs;
mod constant_coefficients;
mod distribute;
mod partial_sums;

/// Old node → new node, for the nodes of a cone walked so far.
type Image = HashMap<Id, Id>;

impl EmitDag {
    /// The walk every pass makes: the nodes of `cone` (the cone of
    /// `outputs`, in id order, so operands come before their users), each
    /// mapped to the node `rule` returns for it, given the node itself and
    /// the image of every node before it; where `rule` returns `None`, to
    /// the node with its operands replaced by their images
    /// ([`EmitDag::remap`]). The new outputs are the images of `outputs`.
    fn rewrite_cone(
        &mut self,
        outputs: &[Id],
        cone: &[Id],
        mut rule: impl FnMut(&mut EmitDag, Id, Node, &Image) -> Option<Id>,
    ) -> Rewrite {
        let mut image: Image = HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in cone {
            let node = self.node(id).clone();
            let r = match rule(self, id, node, &image) {
                Some(r) => r,
                None => self.remap(id, &image),
            };
            image.insert(id, r);
        }
        Rewrite {
            outputs: outputs.iter().map(|o| image[o]).collect(),
            image,
        }
    }

    /// The node `id` with its operands replaced by their images in `image`
    /// (the node itself when none changed; constants and symbols are
    /// their own images).
    fn remap(&mut self, id: Id, image: &Image) -> Id {
        let node = match self.node(id) {
            Node::Const(_) | Node::Sym(_) => return id,
            Node::Add(ops) => Node::Add(ops.iter().map(|o| image[o]).collect()),
            Node::Mul(ops) => Node::Mul(ops.iter().map(|o| image[o]).collect()),
            Node::Pow(b, e) => Node::Pow(image[b], image[e]),
            Node::Func(f, a) => Node::Func(*f, image[a]),
        };
        if &node == self.node(id) {
            id
        } else {
            self.intern(node)
        }
    }

    /// How often each node is used within `cone` (an output counts twice, so
    /// it is never taken for a single-use term).
    fn use_counts(&self, outputs: &[Id], cone: &[Id]) -> HashMap<Id, usize> {
        let mut uses: HashMap<Id, usize> = HashMap::default();
        for &o in outputs {
            *uses.entry(o).or_insert(0) += 2;
        }
        for &id in cone {
            self.for_each_operand(id, |o| *uses.entry(o).or_insert(0) += 1);
        }
        uses
    }

    /// The sum of `terms` as one node in the graph's canonical form:
    /// constants folded into one, and terms that differ only in their
    /// constant coefficient collected (`2·x + 3·x` is `5·x`). The later
    /// passes rely on a sum having at most one constant and no two such
    /// terms.
    fn flat_sum(&mut self, terms: &[Id]) -> Id {
        use std::collections::BTreeMap;
        let mut constant = 0.0;
        // The non-constant factors of a term → its summed coefficient.
        let mut coefficient: BTreeMap<Vec<Id>, f64> = BTreeMap::new();
        for &t in terms {
            let (c, rest) = match self.node(t) {
                Node::Const(b) => {
                    constant += f64::from_bits(*b);
                    continue;
                }
                Node::Mul(f) => match f.first().and_then(|&k| self.as_const(k)) {
                    Some(c) => (c, f[1..].to_vec()),
                    None => (1.0, f.to_vec()),
                },
                _ => (1.0, vec![t]),
            };
            *coefficient.entry(rest).or_insert(0.0) += c;
        }
        let mut out = Vec::with_capacity(coefficient.len() + 1);
        for (rest, c) in coefficient {
            if c == 0.0 {
                continue;
            }
            out.push(if c == 1.0 && rest.len() == 1 {
                rest[0]
            } else if c == 1.0 {
                self.intern(Node::Mul(rest.into_boxed_slice()))
            } else {
                let mut f = vec![self.num(c)];
                f.extend(rest);
                self.intern(Node::Mul(f.into_boxed_slice()))
            });
        }
        if constant != 0.0 || out.is_empty() {
            out.push(self.num(constant));
        }
        if out.len() == 1 {
            return out[0];
        }
        out.sort_unstable();
        self.intern(Node::Add(out.into_boxed_slice()))
    }
}

/// The passes as emission runs them on each function: sines and cosines of
/// angle sums from those of their parts ([`EmitDag::expand_angle_sums`]),
/// constants distributed, constant coefficients factored, partial sums shared; then
/// the cheapest of three orders of the two greedy passes, which compete for
/// the same operands (factoring a shared factor out of a sum can break a
/// pair that several sums have in common, and the reverse): common pairs
/// alone; shared factors, then common pairs; common pairs, then shared
/// factors, then common pairs again.
pub fn run(dag: &mut EmitDag, outputs: &[Id]) -> Rewrite {
    let angles = dag.expand_angle_sums(outputs);
    let distributed = dag.distribute_constants(&angles.outputs);
    let factored = dag.factor_constant_coefficients(&distributed.outputs);
    let shared = dag.share_partial_sums(&factored.outputs);
    let before = angles.then(distributed).then(factored).then(shared.clone());

    let pairs = dag.extract_common_pairs(&shared.outputs);
    let factors = dag.factor_common_factors(&shared.outputs);
    let factors_pairs = dag.extract_common_pairs(&factors.outputs);
    let pairs_factors = dag.factor_common_factors(&pairs.outputs);
    let pairs_factors_pairs = dag.extract_common_pairs(&pairs_factors.outputs);
    let cost = |dag: &EmitDag, r: &Rewrite| dag.op_counts(&r.outputs).total();
    let candidates = [
        cost(dag, &pairs),
        cost(dag, &factors_pairs),
        cost(dag, &pairs_factors_pairs),
    ];
    // The first of the cheapest, so that ties keep the simpler order.
    let best = (0..3).min_by_key(|&k| candidates[k]).unwrap_or(0);
    match best {
        1 => before.then(factors).then(factors_pairs),
        2 => before
            .then(pairs)
            .then(pairs_factors)
            .then(pairs_factors_pairs),
        _ => before.then(pairs),
    }
}
