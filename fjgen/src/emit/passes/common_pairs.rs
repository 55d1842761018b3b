//! Common pairs extracted: operand pairs that several sums (or products)
//! of the cone have in common, computed once each.

use rustc_hash::FxHashMap as HashMap;

use super::Image;
use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Id, Node};

/// An n-ary node of the cone during pair extraction: its kind, a product's
/// constant (kept out of the pairing) and its operands as virtual ids
/// (cone positions, or `base + k` for the k-th extracted pair).
struct Entry {
    is_add: bool,
    constant: Option<Id>,
    ops: Vec<u32>,
}

impl EmitDag {
    /// Extracts operand pairs that several sums (or several products) of the
    /// cone have in common into one shared node each, most frequent first
    /// (greedy common-pair elimination), and returns the new outputs. Each
    /// extraction of a pair used by k nodes saves k − 1 operations; values
    /// only re-associate. Run after [`EmitDag::share_partial_sums`].
    pub fn extract_common_pairs(&mut self, outputs: &[Id]) -> Rewrite {
        use std::collections::{BTreeMap, BinaryHeap};
        let cone = self.cone(outputs);
        let pos: HashMap<Id, u32> = cone
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i as u32))
            .collect();
        let base = cone.len() as u32;
        // entries[i] is Some for the n-ary nodes of the cone.
        let mut entries: Vec<Option<Entry>> = cone
            .iter()
            .map(|&id| match self.node(id) {
                Node::Add(ops) | Node::Mul(ops) => {
                    let is_add = matches!(self.node(id), Node::Add(_));
                    let mut constant = None;
                    let mut v = Vec::with_capacity(ops.len());
                    for &o in ops.iter() {
                        if !is_add && constant.is_none() && self.as_const(o).is_some() {
                            constant = Some(o);
                        } else {
                            v.push(pos[&o]);
                        }
                    }
                    v.sort_unstable();
                    Some(Entry {
                        is_add,
                        constant,
                        ops: v,
                    })
                }
                _ => None,
            })
            .collect();
        // Pair counts, per kind; a BTreeMap keeps every choice deterministic.
        let mut count: BTreeMap<Key, usize> = BTreeMap::new();
        let mut users: HashMap<u32, Vec<usize>> = HashMap::default();
        for (e, entry) in entries.iter().enumerate() {
            let Some(entry) = entry else { continue };
            if entry.ops.windows(2).any(|w| w[0] == w[1]) {
                continue; // repeated operand: left alone
            }
            for (i, &a) in entry.ops.iter().enumerate() {
                users.entry(a).or_default().push(e);
                for &b in &entry.ops[i + 1..] {
                    *count.entry((entry.is_add, a, b)).or_insert(0) += 1;
                }
            }
        }
        let mut heap: BinaryHeap<(usize, std::cmp::Reverse<Key>)> = count
            .iter()
            .filter(|(_, c)| **c >= 2)
            .map(|(k, c)| (*c, std::cmp::Reverse(*k)))
            .collect();
        let mut pairs: Vec<Key> = Vec::new();
        // Lazy heap: a key whose count fell since it was pushed is re-pushed
        // with its current count when it surfaces (counts of existing keys
        // only fall; new keys are pushed as they grow), so the pops come in
        // the same order as with eager updates at a fraction of the pushes
        // (a product of 40 factors took 18 s here with eager updates).
        while let Some((c, std::cmp::Reverse(key))) = heap.pop() {
            let now = count.get(&key).copied().unwrap_or(0);
            if now < 2 {
                continue;
            }
            if now != c {
                heap.push((now, std::cmp::Reverse(key)));
                continue;
            }
            let (is_add, a, b) = key;
            let p = base + pairs.len() as u32;
            pairs.push(key);
            let list = users.get(&a).cloned().unwrap_or_default();
            let mut touched = Vec::new();
            for e in list {
                let Some(entry) = entries[e].as_mut() else {
                    continue;
                };
                if entry.is_add != is_add || !(entry.ops.contains(&a) && entry.ops.contains(&b)) {
                    continue;
                }
                entry.ops.retain(|&o| o != a && o != b);
                for &o in &entry.ops {
                    for (x, y) in [(a, o), (b, o)] {
                        let k = (is_add, x.min(y), x.max(y));
                        if let Some(n) = count.get_mut(&k) {
                            *n -= 1;
                        }
                    }
                    let k = (is_add, o.min(p), o.max(p));
                    *count.entry(k).or_insert(0) += 1;
                    touched.push(k);
                }
                if let Some(n) = count.get_mut(&key) {
                    *n -= 1;
                }
                entry.ops.push(p);
                entry.ops.sort_unstable();
                users.entry(p).or_default().push(e);
            }
            touched.sort_unstable();
            touched.dedup();
            for k in touched {
                let n = count[&k];
                if n >= 2 {
                    heap.push((n, std::cmp::Reverse(k)));
                }
            }
        }
        // Rebuild in cone order; pairs are built on first use.
        let mut built: Vec<Option<Id>> = vec![None; pairs.len()];
        let virt = VirtualIds {
            cone: &cone,
            base,
            pairs: &pairs,
        };
        self.rewrite_cone(outputs, &cone, |dag, id, _, new| {
            let entry = entries[pos[&id] as usize].as_mut()?;
            let ops = std::mem::take(&mut entry.ops);
            let mut new_ops: Vec<Id> = Vec::with_capacity(ops.len() + 1);
            if let Some(c) = entry.constant {
                new_ops.push(c);
            }
            for v in ops {
                new_ops.push(virt.build(dag, v, new, &mut built));
            }
            Some(if new_ops.len() == 1 {
                new_ops[0]
            } else if entry.is_add {
                dag.intern(Node::Add(new_ops.into_boxed_slice()))
            } else {
                dag.intern(Node::Mul(new_ops.into_boxed_slice()))
            })
        })
    }
}

/// A pair of one kind: (is a sum, operand, operand), operands as virtual ids.
type Key = (bool, u32, u32);

/// The virtual ids of the pair extraction: `v < base` is the cone's node
/// `cone[v]`, `base + k` the k-th extracted pair.
struct VirtualIds<'a> {
    cone: &'a [Id],
    base: u32,
    pairs: &'a [Key],
}

impl VirtualIds<'_> {
    /// The node of virtual id `v`: a cone node's image in `new`, or the
    /// pair's node, built on first use (`built[k]` for the k-th pair).
    fn build(&self, dag: &mut EmitDag, v: u32, new: &Image, built: &mut [Option<Id>]) -> Id {
        if v < self.base {
            return new[&self.cone[v as usize]];
        }
        let k = (v - self.base) as usize;
        if let Some(id) = built[k] {
            return id;
        }
        let (is_add, a, b) = self.pairs[k];
        let (na, nb) = (
            self.build(dag, a, new, built),
            self.build(dag, b, new, built),
        );
        let ops = vec![na, nb].into_boxed_slice();
        let id = dag.intern(if is_add {
            Node::Add(ops)
        } else {
            Node::Mul(ops)
        });
        built[k] = Some(id);
        id
    }
}
