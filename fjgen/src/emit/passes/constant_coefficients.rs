//! Constant coefficients factored out of sums: `c·a − c·b + d` →
//! `c·(a − b) + d`.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;

use super::Image;
use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

impl EmitDag {
    /// Factors constant coefficients out of sums: `c·a − c·b + c·d + e`
    /// becomes `c·(a − b + d) + e` when at least two terms share `|c|`,
    /// saving one multiplication per extra term. Values only re-associate.
    /// Run before [`EmitDag::share_partial_sums`].
    pub fn factor_constant_coefficients(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        // A term used elsewhere too stays as it is: factoring it would
        // compute its product twice.
        let uses = self.use_counts(outputs, &cone);
        self.rewrite_cone(outputs, &cone, |dag, id, node, new| match node {
            Node::Add(ops) => Some(dag.constant_factored(id, &ops, new, &uses)),
            _ => None,
        })
    }

    /// The sum `id` (operands `ops`, images so far `new`) with the terms
    /// used by it alone (`uses`) that share a coefficient `|c|` factored.
    fn constant_factored(
        &mut self,
        id: Id,
        ops: &[Id],
        new: &Image,
        uses: &HashMap<Id, usize>,
    ) -> Id {
        let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
        // |c| (by bits) → terms (sign, rest of the product)
        let mut groups: BTreeMap<u64, Vec<(bool, Vec<Id>)>> = BTreeMap::new();
        let mut others: Vec<Id> = Vec::new();
        for (&orig, &t) in ops.iter().zip(&mapped) {
            if uses.get(&orig).copied().unwrap_or(0) != 1 {
                others.push(t);
                continue;
            }
            match self.node(t) {
                Node::Mul(f) if f.len() >= 2 => match self.as_const(f[0]) {
                    Some(c) if c.abs() != 1.0 && c.is_finite() && c != 0.0 => {
                        groups
                            .entry(c.abs().to_bits())
                            .or_default()
                            .push((c < 0.0, f[1..].to_vec()));
                    }
                    _ => others.push(t),
                },
                _ => others.push(t),
            }
        }
        let mut changed = false;
        for (bits, terms) in groups {
            let c = f64::from_bits(bits);
            if terms.len() < 2 {
                let (neg, rest) = &terms[0];
                let k = self.num(if *neg { -c } else { c });
                let mut f = vec![k];
                f.extend(rest);
                others.push(self.intern(Node::Mul(f.into_boxed_slice())));
                continue;
            }
            changed = true;
            let m1 = self.num(-1.0);
            let inner: Vec<Id> = terms
                .into_iter()
                .map(|(neg, rest)| {
                    let base = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.intern(Node::Mul(rest.into_boxed_slice()))
                    };
                    if neg {
                        self.intern(Node::Mul(vec![m1, base].into_boxed_slice()))
                    } else {
                        base
                    }
                })
                .collect();
            let sum = self.intern(Node::Add(inner.into_boxed_slice()));
            let k = self.num(c);
            others.push(self.intern(Node::Mul(vec![k, sum].into_boxed_slice())));
        }
        if !changed && mapped == ops.to_vec() {
            id
        } else if !changed {
            self.intern(Node::Add(mapped.into_boxed_slice()))
        } else if others.len() == 1 {
            others[0]
        } else {
            others.sort_unstable();
            self.intern(Node::Add(others.into_boxed_slice()))
        }
    }
}
