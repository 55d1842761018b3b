//! Shared factors factored out of sums: `x·a + x·b + d` → `x·(a + b) + d`.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;

use super::Image;
use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

impl EmitDag {
    /// Factors shared factors out of sums: `x·a + x·b·c + d` becomes
    /// `x·(a + b·c) + d`, saving one multiplication per extra term (the
    /// distributive law, greedily: the factor shared by most terms first,
    /// then again among the terms left). Only terms used by this sum alone
    /// are touched, so no product is computed twice. Values only
    /// re-associate. Run after [`EmitDag::factor_constant_coefficients`].
    pub fn factor_common_factors(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        // A term used elsewhere too stays as it is: factoring it would
        // compute its product twice.
        let uses = self.use_counts(outputs, &cone);
        self.rewrite_cone(outputs, &cone, |dag, id, node, new| match node {
            Node::Add(ops) => Some(dag.common_factored(id, &ops, new, &uses)),
            _ => None,
        })
    }

    /// The sum `id` (operands `ops`, images so far `new`) with the factors
    /// that terms used by it alone (`uses`) share factored out.
    fn common_factored(
        &mut self,
        id: Id,
        ops: &[Id],
        new: &Image,
        uses: &HashMap<Id, usize>,
    ) -> Id {
        let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
        // candidate terms: single-use products, as factor lists
        let mut cands: Vec<Vec<Id>> = Vec::new();
        let mut others: Vec<Id> = Vec::new();
        for (&orig, &t) in ops.iter().zip(&mapped) {
            match self.node(t) {
                Node::Mul(f) if uses.get(&orig).copied().unwrap_or(0) == 1 => {
                    cands.push(f.to_vec())
                }
                _ => others.push(t),
            }
        }
        let mut changed = false;
        loop {
            // the non-constant factor in most candidate terms
            let mut count: BTreeMap<Id, usize> = BTreeMap::new();
            for f in &cands {
                let mut seen: Vec<Id> = Vec::new();
                for &x in f {
                    if self.as_const(x).is_none() && !seen.contains(&x) {
                        seen.push(x);
                        *count.entry(x).or_insert(0) += 1;
                    }
                }
            }
            let Some((&best, &k)) = count
                .iter()
                .max_by_key(|&(&id, &k)| (k, std::cmp::Reverse(id)))
            else {
                break;
            };
            if k < 2 {
                break;
            }
            changed = true;
            let (with, without): (Vec<Vec<Id>>, Vec<Vec<Id>>) =
                cands.into_iter().partition(|f| f.contains(&best));
            cands = without;
            // Negated terms are free inside a sum (subtractions);
            // keep it so: if most of the group is negated, factor
            // the sign out too.
            let negated = |g: &EmitDag, f: &[Id]| {
                f.first()
                    .and_then(|&c| g.as_const(c))
                    .is_some_and(|c| c < 0.0)
            };
            let flip = 2 * with.iter().filter(|f| negated(self, f)).count() > with.len();
            let rests: Vec<Id> = with
                .into_iter()
                .map(|mut f| {
                    let at = f.iter().position(|&x| x == best).expect("contains");
                    f.remove(at);
                    if flip {
                        match f.first().and_then(|&c| self.as_const(c)) {
                            Some(-1.0) => {
                                f.remove(0);
                            }
                            Some(c) => f[0] = self.num(-c),
                            None => f.insert(0, self.num(-1.0)),
                        }
                    }
                    match f.len() {
                        0 => self.num(1.0),
                        1 => f[0],
                        _ => self.intern(Node::Mul(f.into_boxed_slice())),
                    }
                })
                .collect();
            let inner = self.intern(Node::Add(rests.into_boxed_slice()));
            let mut factors = vec![best, inner];
            if flip {
                factors.insert(0, self.num(-1.0));
            }
            others.push(self.intern(Node::Mul(factors.into_boxed_slice())));
        }
        if !changed {
            if mapped == ops.to_vec() {
                id
            } else {
                self.intern(Node::Add(mapped.into_boxed_slice()))
            }
        } else {
            for f in cands {
                others.push(self.intern(Node::Mul(f.into_boxed_slice())));
            }
            if others.len() == 1 {
                others[0]
            } else {
                others.sort_unstable();
                self.intern(Node::Add(others.into_boxed_slice()))
            }
        }
    }
}
