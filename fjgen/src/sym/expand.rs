//! Polynomial expansion, used to decide symbolic equality.

use rustc_hash::FxHashMap as HashMap;

use super::graph::{Graph, Id, Node, as_int_exponent};

/// Expansion gives up past this many terms in one sum.
pub const MAX_EXPANDED_TERMS: usize = 20_000;

impl Graph {
    /// Expands products over sums and positive integer powers of sums
    /// (up to the 8th), recursively, inside function arguments too. The
    /// result is a sum of monomials over atoms (symbols, function
    /// applications, non-integer powers), so two polynomial expressions in
    /// those atoms are equal exactly when their expansions are one node.
    /// Returns `None` when a sum would exceed [`MAX_EXPANDED_TERMS`].
    pub fn expand(&mut self, id: Id) -> Option<Id> {
        let cone = self.cone(&[id]);
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &n in &cone {
            let node = self.node(n).clone();
            let r = match node {
                Node::Const(_) | Node::Sym(_) => n,
                Node::Add(ops) => {
                    let ops: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    self.sum(ops)
                }
                Node::Mul(ops) => {
                    let ops: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    self.expand_product(&ops)?
                }
                Node::Pow(b, e) => {
                    let (b, e) = (new[&b], new[&e]);
                    match (self.as_const(e).and_then(as_int_exponent), self.node(b)) {
                        (Some(k @ 2..=8), Node::Add(_)) => {
                            let fs = vec![b; k as usize];
                            self.expand_product(&fs)?
                        }
                        _ => self.pow(b, e),
                    }
                }
                Node::Func(f, a) => self.func(f, new[&a]),
            };
            new.insert(n, r);
        }
        Some(new[&id])
    }

    fn terms_of(&self, id: Id) -> Vec<Id> {
        match self.node(id) {
            Node::Add(ops) => ops.to_vec(),
            _ => vec![id],
        }
    }

    fn expand_product(&mut self, factors: &[Id]) -> Option<Id> {
        let mut acc: Vec<Id> = vec![self.num(1.0)];
        for &f in factors {
            let fterms = self.terms_of(f);
            if acc.len().saturating_mul(fterms.len()) > MAX_EXPANDED_TERMS {
                return None;
            }
            let mut next = Vec::with_capacity(acc.len() * fterms.len());
            for &a in &acc {
                for &t in &fterms {
                    next.push(self.mul(a, t));
                }
            }
            let s = self.sum(next);
            acc = self.terms_of(s);
        }
        Some(self.sum(acc))
    }

    /// True when `a − b` expands to zero: a proof that `a` and `b` are equal
    /// for all finite inputs. `false` means "not proven" (expressions equal
    /// only through trigonometric identities, for example, are not found).
    pub fn provably_equal(&mut self, a: Id, b: Id) -> bool {
        if a == b {
            return true;
        }
        let d = self.sub(a, b);
        self.expand(d).is_some_and(|e| self.is_zero(e))
    }
}
