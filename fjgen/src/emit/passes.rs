//! The emission passes: rewrites of one function's cone, on the emission
//! stage's own [`EmitDag`], that lower the operation count of the emitted
//! straight-line code without changing its values beyond rounding (they
//! only re-associate and factor):
//!
//! - [`EmitDag::distribute_constants`]: `c·(c₁·a + c₂·b)` → `(c c₁)·a + (c c₂)·b`;
//! - [`EmitDag::factor_constant_coefficients`]: `c·a − c·b + d` → `c·(a − b) + d`;
//! - [`EmitDag::share_partial_sums`]: the graph's constructors flatten sums
//!   and products whole, which makes equal expressions one node but hides
//!   sharing: with `r̂1 = p1 + l1 e1` and `v1 = q̇1d − λ1 e1`, the sum
//!   `q̂̇1 = r̂1 + v1` is stored as the four-operand `p1 + l1 e1 + q̇1d − λ1 e1`,
//!   and straight-line code would add four terms where one addition of two
//!   existing values does; this pass makes every sum (product) whose
//!   operands include all operands of another sum (product) of the cone
//!   reuse that one;
//! - [`EmitDag::factor_common_factors`]: `x·a + x·b + d` → `x·(a + b) + d`;
//! - [`EmitDag::extract_common_pairs`]: operand pairs that several sums (or
//!   products) share computed once.
//!
//! [`run`] chains them as the generator does. Each pass returns a
//! [`Rewrite`]: the new outputs and the image of every node, so that the
//! law's named quantities can be followed into the emitted code.

use rustc_hash::FxHashMap as HashMap;

use super::dag::{EmitDag, Rewrite};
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
    /// A power or function node with its operands replaced through `new`
    /// (the node itself when nothing changed).
    fn remap_unary(&mut self, id: Id, new: &HashMap<Id, Id>) -> Id {
        let node = match self.node(id).clone() {
            Node::Pow(b, e) => Node::Pow(new[&b], new[&e]),
            Node::Func(f, a) => Node::Func(f, new[&a]),
            other => other,
        };
        if &node == self.node(id) {
            id
        } else {
            self.intern(node)
        }
    }

    /// Rewrites the cone of `outputs` so that sums and products reuse the
    /// partial sums and products the cone already computes (see the module
    /// documentation). Returns the new outputs. Values are unchanged up to
    /// rounding; the operation count never grows.
    pub fn share_partial_sums(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        let (mut sums, mut products) = (Known::default(), Known::default());
        for &id in &cone {
            let node = self.node(id).clone();
            let r = match node {
                Node::Const(_) | Node::Sym(_) => id,
                Node::Add(ops) | Node::Mul(ops) => {
                    let is_add = matches!(self.node(id), Node::Add(_));
                    let mut mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    mapped.sort_unstable();
                    // A product's constant stays out of the sharing: `2·a·b`
                    // reuses `a·b`, and is emitted with its constant first.
                    let constant = if is_add {
                        None
                    } else {
                        mapped.iter().position(|&o| self.as_const(o).is_some())
                    };
                    let c = constant.map(|p| mapped.remove(p));
                    let known = if is_add { &mut sums } else { &mut products };
                    let reduced = known.reduce(mapped.clone());
                    let mut final_ops = reduced;
                    if let Some(c) = c {
                        final_ops.insert(0, c);
                    }
                    let nid = if final_ops.len() == 1 {
                        final_ops[0]
                    } else if is_add {
                        self.intern(Node::Add(final_ops.into_boxed_slice()))
                    } else {
                        self.intern(Node::Mul(final_ops.into_boxed_slice()))
                    };
                    if mapped.len() >= 2 {
                        // Without its constant, a product is only reusable
                        // when the constant is 1 (no constant at all).
                        let reusable = c.is_none();
                        if reusable {
                            let known = if is_add { &mut sums } else { &mut products };
                            known.insert(mapped, nid);
                        }
                    }
                    nid
                }
                Node::Pow(..) | Node::Func(..) => self.remap_unary(id, &new),
            };
            new.insert(id, r);
        }
        Rewrite {
            outputs: outputs.iter().map(|o| new[o]).collect(),
            image: new,
        }
    }
}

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
        type Key = (bool, u32, u32);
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
        let mut built: Vec<Option<Id>> = vec![None; cone.len() + pairs.len()];
        fn virt(g: &mut EmitDag, v: u32, base: u32, pairs: &[Key], built: &mut [Option<Id>]) -> Id {
            if let Some(id) = built[v as usize] {
                return id;
            }
            let (is_add, a, b) = pairs[(v - base) as usize];
            let (na, nb) = (
                virt(g, a, base, pairs, built),
                virt(g, b, base, pairs, built),
            );
            let ops = vec![na, nb].into_boxed_slice();
            let id = g.intern(if is_add {
                Node::Add(ops)
            } else {
                Node::Mul(ops)
            });
            built[v as usize] = Some(id);
            id
        }
        for (i, &id) in cone.iter().enumerate() {
            let node = self.node(id).clone();
            let r = match (&mut entries[i], node) {
                (Some(entry), _) => {
                    let ops = std::mem::take(&mut entry.ops);
                    let mut new_ops: Vec<Id> = Vec::with_capacity(ops.len() + 1);
                    if let Some(c) = entry.constant {
                        new_ops.push(c);
                    }
                    for v in ops {
                        new_ops.push(virt(self, v, base, &pairs, &mut built));
                    }
                    if new_ops.len() == 1 {
                        new_ops[0]
                    } else if entry.is_add {
                        self.intern(Node::Add(new_ops.into_boxed_slice()))
                    } else {
                        self.intern(Node::Mul(new_ops.into_boxed_slice()))
                    }
                }
                (None, Node::Pow(b, e)) => {
                    let (nb, ne) = (
                        built[pos[&b] as usize].unwrap_or(b),
                        built[pos[&e] as usize].unwrap_or(e),
                    );
                    if (nb, ne) == (b, e) {
                        id
                    } else {
                        self.intern(Node::Pow(nb, ne))
                    }
                }
                (None, Node::Func(f, a)) => {
                    let na = built[pos[&a] as usize].unwrap_or(a);
                    if na == a {
                        id
                    } else {
                        self.intern(Node::Func(f, na))
                    }
                }
                (None, _) => id,
            };
            built[i] = Some(r);
        }
        let image = cone
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, built[i].unwrap_or(id)))
            .collect();
        Rewrite {
            outputs: outputs
                .iter()
                .map(|o| built[pos[o] as usize].unwrap_or(*o))
                .collect(),
            image,
        }
    }
}

impl EmitDag {
    /// Distributes a constant over a sum whose every term carries a
    /// constant coefficient: `c·(c₁·a + c₂·b + k)` becomes
    /// `(c c₁)·a + (c c₂)·b + c k`, one multiplication fewer (the α1 of eq 9
    /// is `K⁻¹[D a + …]`, and with constant D and g every term of the
    /// bracket is scaled already). Only a product used once, of a sum used
    /// by it alone whose terms are used by that sum alone, is rewritten, so
    /// nothing is computed twice; the terms join the sum that uses the
    /// product, like terms collected. Values only re-associate. Run first: the passes after
    /// it factor shared coefficients back where two terms have the same one.
    pub fn distribute_constants(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        let uses = self.use_counts(outputs, &cone);
        let once = |id: &Id| uses.get(id).copied().unwrap_or(0) == 1;
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            let r = match self.node(id).clone() {
                Node::Const(_) | Node::Sym(_) => id,
                Node::Add(ops) => {
                    let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    if mapped == ops.to_vec() {
                        id
                    } else {
                        // A distributed product used here alone joins this
                        // sum; one used elsewhere too stays a sum of its own.
                        let mut terms = Vec::with_capacity(mapped.len());
                        for (o, &t) in ops.iter().zip(&mapped) {
                            match self.node(t) {
                                Node::Add(inner)
                                    if once(o) && !matches!(self.node(*o), Node::Add(_)) =>
                                {
                                    terms.extend_from_slice(inner)
                                }
                                _ => terms.push(t),
                            }
                        }
                        self.flat_sum(&terms)
                    }
                }
                Node::Mul(ops) => {
                    let scaled = match *ops {
                        [k, sum] if once(&sum) => match self.as_const(k) {
                            Some(c) if c.is_finite() => {
                                let single = once_of(&sum, self, &uses);
                                self.scaled_terms(c, new[&sum], &single)
                            }
                            _ => None,
                        },
                        _ => None,
                    };
                    match scaled {
                        Some(sum) => sum,
                        None => self.remap_operands(id, &new),
                    }
                }
                Node::Pow(..) | Node::Func(..) => self.remap_unary(id, &new),
            };
            new.insert(id, r);
        }
        Rewrite {
            outputs: outputs.iter().map(|o| new[o]).collect(),
            image: new,
        }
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

impl EmitDag {
    /// The sum of `terms` as one node in the graph's canonical form:
    /// constants folded into one, and terms that differ only in their
    /// constant coefficient collected (`2·x + 3·x` is `5·x`). The later
    /// passes rely on a sum having at most one constant and no two such
    /// terms.
    pub(super) fn flat_sum(&mut self, terms: &[Id]) -> Id {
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

impl EmitDag {
    /// Factors constant coefficients out of sums: `c·a − c·b + c·d + e`
    /// becomes `c·(a − b + d) + e` when at least two terms share `|c|`,
    /// saving one multiplication per extra term. Values only re-associate.
    /// Run before [`EmitDag::share_partial_sums`].
    pub fn factor_constant_coefficients(&mut self, outputs: &[Id]) -> Rewrite {
        use std::collections::BTreeMap;
        let cone = self.cone(outputs);
        // A term used elsewhere too stays as it is: factoring it would
        // compute its product twice.
        let uses = self.use_counts(outputs, &cone);
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            let node = self.node(id).clone();
            let r = match node {
                Node::Const(_) | Node::Sym(_) => id,
                Node::Add(ops) => {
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
                Node::Mul(_) | Node::Pow(..) | Node::Func(..) => self.remap_operands(id, &new),
            };
            new.insert(id, r);
        }
        Rewrite {
            outputs: outputs.iter().map(|o| new[o]).collect(),
            image: new,
        }
    }
}

impl EmitDag {
    /// Factors shared factors out of sums: `x·a + x·b·c + d` becomes
    /// `x·(a + b·c) + d`, saving one multiplication per extra term (the
    /// distributive law, greedily: the factor shared by most terms first,
    /// then again among the terms left). Only terms used by this sum alone
    /// are touched, so no product is computed twice. Values only
    /// re-associate. Run after [`EmitDag::factor_constant_coefficients`].
    pub fn factor_common_factors(&mut self, outputs: &[Id]) -> Rewrite {
        use std::collections::BTreeMap;
        let cone = self.cone(outputs);
        // A term used elsewhere too stays as it is: factoring it would
        // compute its product twice.
        let uses = self.use_counts(outputs, &cone);
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            let node = self.node(id).clone();
            let r = match node {
                Node::Const(_) | Node::Sym(_) => id,
                Node::Add(ops) => {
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
                        let flip =
                            2 * with.iter().filter(|f| negated(self, f)).count() > with.len();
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
                Node::Mul(_) | Node::Pow(..) | Node::Func(..) => self.remap_operands(id, &new),
            };
            new.insert(id, r);
        }
        Rewrite {
            outputs: outputs.iter().map(|o| new[o]).collect(),
            image: new,
        }
    }
}

impl EmitDag {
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

    /// A product, power or function node with its operands replaced by
    /// their images in `new` (the node itself if none changed).
    pub(super) fn remap_operands(&mut self, id: Id, new: &HashMap<Id, Id>) -> Id {
        match self.node(id).clone() {
            Node::Mul(ops) => {
                let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                if mapped == ops.to_vec() {
                    id
                } else {
                    self.intern(Node::Mul(mapped.into_boxed_slice()))
                }
            }
            _ => self.remap_unary(id, new),
        }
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
