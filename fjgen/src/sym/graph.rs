//! The hash-consed expression graph and its simplifying constructors.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;
use std::fmt;

use super::dag::Dag;

/// A node of the graph. Ids are dense and increase with creation, and every
/// node refers only to nodes created before it, so ascending id order is a
/// topological order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(u32);

/// What [`Graph::substitute`] replaces: symbol node → replacement.
pub type Substitution = HashMap<Id, Id>;

impl Id {
    /// Position of the node in the graph.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The id of the node at position `i` of a [`crate::sym::Dag`].
    pub fn from_index(i: usize) -> Id {
        Id(u32::try_from(i).expect("expression graph exceeds 2^32 nodes"))
    }
}

impl fmt::Display for Id {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "%{}", self.0)
    }
}

/// Elementary functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Sqrt,
}

impl Func {
    /// All functions, in a fixed order.
    pub const ALL: [Func; 6] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Exp,
        Func::Ln,
        Func::Sqrt,
    ];

    /// The name used in model files and in emitted code.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sqrt => "sqrt",
        }
    }

    /// The function of that name (`"sin"`, …; case-sensitive).
    #[must_use]
    pub fn from_name(s: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == s)
    }

    /// Evaluates the function on an `f64` (used for constant folding).
    pub fn apply_f64(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Sqrt => x.sqrt(),
        }
    }
}

/// One node. Operand lists of `Add` and `Mul` are canonical: flattened (no
/// `Add` inside an `Add`, no `Mul` inside a `Mul`), at least two operands,
/// sorted by id, at most one constant, equal terms (factors) collected.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A finite or non-finite `f64`, stored by its bits (`-0.0` is stored as `0.0`).
    Const(u64),
    /// A named input, by index into the graph's symbol table.
    Sym(u32),
    /// Sum of the operands.
    Add(Box<[Id]>),
    /// Product of the operands.
    Mul(Box<[Id]>),
    /// `base ^ exponent`.
    Pow(Id, Id),
    /// An elementary function.
    Func(Func, Id),
}

/// A hash-consed expression DAG: structurally equal expressions are one node.
/// Every node is canonical (see [`Node`]); the emission stage rewrites
/// cones into a structure of its own, never into the graph.
///
/// All constructors simplify; see the module documentation of
/// [`crate::sym`] for exactly what.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
    symbols: Vec<String>,
    symbol_index: HashMap<String, Id>,
}

/// Exponents up to this magnitude are treated as integers (`powi`).
pub(crate) const MAX_INT_EXP: f64 = 1024.0;

pub(crate) fn as_int_exponent(e: f64) -> Option<i32> {
    if e.fract() == 0.0 && e.abs() <= MAX_INT_EXP {
        Some(e as i32)
    } else {
        None
    }
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the graph has no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    /// All nodes in creation (topological) order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Name of the symbol with index `s` (as stored in [`Node::Sym`]).
    pub fn symbol_name(&self, s: u32) -> &str {
        &self.symbols[s as usize]
    }

    /// Number of symbols.
    pub fn symbol_count(&self) -> usize {
        self.symbols.len()
    }

    /// The symbol node of that name, if it exists.
    pub fn find_symbol(&self, name: &str) -> Option<Id> {
        self.symbol_index.get(name).copied()
    }

    /// The symbol index of a symbol node.
    pub fn symbol_of(&self, id: Id) -> Option<u32> {
        Dag::symbol_of(self, id)
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = Id(u32::try_from(self.nodes.len()).expect("expression graph exceeds 2^32 nodes"));
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    /// The symbol node named `name` (created on first use).
    pub fn symbol(&mut self, name: &str) -> Id {
        if let Some(&id) = self.symbol_index.get(name) {
            return id;
        }
        let s = self.symbols.len() as u32;
        self.symbols.push(name.to_string());
        let id = self.intern(Node::Sym(s));
        self.symbol_index.insert(name.to_string(), id);
        id
    }

    /// A constant.
    pub fn num(&mut self, v: f64) -> Id {
        let v = if v == 0.0 { 0.0 } else { v };
        let bits = if v.is_nan() {
            f64::NAN.to_bits()
        } else {
            v.to_bits()
        };
        self.intern(Node::Const(bits))
    }

    /// The value of a constant node.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        Dag::as_const(self, id)
    }

    /// True for the constant 0.
    pub fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.sum([a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.sum([a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: Id) -> Id {
        let m1 = self.num(-1.0);
        self.product([m1, a])
    }

    /// `a * b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.product([a, b])
    }

    /// `a / b`, stored as `a * b^-1`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let r = self.recip(b);
        self.product([a, r])
    }

    /// `1 / a`.
    pub fn recip(&mut self, a: Id) -> Id {
        let m1 = self.num(-1.0);
        self.pow(a, m1)
    }

    /// `a ^ n` for an integer `n`.
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        let e = self.num(f64::from(n));
        self.pow(a, e)
    }

    /// `c * a` for a constant `c`.
    pub fn scale(&mut self, c: f64, a: Id) -> Id {
        let c = self.num(c);
        self.product([c, a])
    }

    /// `sin a`.
    pub fn sin(&mut self, a: Id) -> Id {
        self.func(Func::Sin, a)
    }

    /// `cos a`.
    pub fn cos(&mut self, a: Id) -> Id {
        self.func(Func::Cos, a)
    }

    /// [`Graph::split_coef`] without interning: the rest's id if it exists
    /// (`None` if the rest was never built, so no term can equal it).
    fn split_coef_ref(&self, id: Id) -> (f64, Option<Id>) {
        if let Node::Mul(ops) = self.node(id)
            && let Some(c) = self.as_const(ops[0])
        {
            if ops.len() == 2 {
                return (c, Some(ops[1]));
            }
            let rest = Node::Mul(ops[1..].to_vec().into_boxed_slice());
            return (c, self.index.get(&rest).copied());
        }
        (1.0, Some(id))
    }

    /// Splits a term into (constant coefficient, rest): `3·x·y` → (3, x·y).
    fn split_coef(&mut self, id: Id) -> (f64, Id) {
        if let Node::Mul(ops) = self.node(id)
            && let Some(c) = self.as_const(ops[0])
        {
            let rest: Vec<Id> = ops[1..].to_vec();
            let rest = if rest.len() == 1 {
                rest[0]
            } else {
                // Still canonical: a sorted subset of a canonical operand list.
                self.intern(Node::Mul(rest.into_boxed_slice()))
            };
            return (c, rest);
        }
        (1.0, id)
    }

    /// Sum of any number of terms, canonicalised: nested sums flattened,
    /// constants folded, equal terms collected (`2x + 3x → 5x`, `x − x → 0`),
    /// zero terms dropped, operands sorted.
    pub fn sum<I: IntoIterator<Item = Id>>(&mut self, terms: I) -> Id {
        let mut constant = 0.0;
        let mut collected: BTreeMap<Id, f64> = BTreeMap::new();
        let mut stack: Vec<Id> = terms.into_iter().collect();
        stack.reverse();
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Const(b) => constant += f64::from_bits(*b),
                Node::Add(ops) => {
                    // Operands of a canonical sum are never sums themselves.
                    let ops = ops.clone();
                    for &o in ops.iter() {
                        if let Some(c) = self.as_const(o) {
                            constant += c;
                        } else {
                            let (c, base) = self.split_coef(o);
                            *collected.entry(base).or_insert(0.0) += c;
                        }
                    }
                }
                _ => {
                    let (c, base) = self.split_coef(t);
                    *collected.entry(base).or_insert(0.0) += c;
                }
            }
        }
        // A scaled sum `c·S` among terms that S's own terms meet (e.g.
        // `(a + b + x) − (a + b)`, where flattening took the first sum
        // apart): distribute c so that the equal terms cancel.
        loop {
            let mut expand: Option<(Id, f64)> = None;
            for (&base, &c) in &collected {
                if c == 0.0 || c == 1.0 {
                    continue;
                }
                // Only where every term of S cancels outright (`S − S` with S
                // taken apart by flattening): distributing then copies nothing
                // of S, which would undo its sharing elsewhere (measured: a
                // looser rule adds operations on every shipped model).
                if let Node::Add(inner) = self.node(base)
                    && 2 * inner
                        .iter()
                        .filter(|&&t| {
                            let (k, b) = self.split_coef_ref(t);
                            b.is_some_and(|b| {
                                b != base
                                    && collected.get(&b).is_some_and(|&have| {
                                        let sum = have + c * k;
                                        sum.abs() <= 1e-15 * have.abs().max((c * k).abs())
                                    })
                            })
                        })
                        .count()
                        == 2 * inner.len()
                {
                    expand = Some((base, c));
                    break;
                }
            }
            let Some((base, c)) = expand else { break };
            collected.remove(&base);
            let Node::Add(inner) = self.node(base) else {
                break;
            };
            let inner = inner.clone();
            for &o in inner.iter() {
                if let Some(k) = self.as_const(o) {
                    constant += c * k;
                } else {
                    let (k, b) = self.split_coef(o);
                    *collected.entry(b).or_insert(0.0) += c * k;
                }
            }
        }
        let mut ops: Vec<Id> = Vec::with_capacity(collected.len() + 1);
        let mut resimplify = false;
        for (base, c) in collected {
            if c == 0.0 {
                continue;
            }
            if c == 1.0 {
                // A base can be a sum (from terms `c·(a + b)`) whose
                // coefficients add up to 1: it must be flattened.
                resimplify |= matches!(self.node(base), Node::Add(_));
                ops.push(base);
            } else {
                let cid = self.num(c);
                ops.push(self.product([cid, base]));
            }
        }
        if constant != 0.0 || ops.is_empty() {
            ops.push(self.num(constant));
        }
        if resimplify {
            return self.sum(ops);
        }
        if ops.len() == 1 {
            return ops[0];
        }
        ops.sort_unstable();
        self.intern(Node::Add(ops.into_boxed_slice()))
    }

    /// Product of any number of factors, canonicalised: nested products
    /// flattened, constants folded, `x·0 → 0`, `x·1 → x`, equal bases with
    /// constant exponents of the same sign collected (`x·x → x²`,
    /// `x⁻¹·x⁻² → x⁻³`; `x·x⁻¹` is kept, since it is undefined at 0),
    /// operands sorted with the constant (if any) first.
    pub fn product<I: IntoIterator<Item = Id>>(&mut self, factors: I) -> Id {
        let mut constant = 1.0;
        // (base, exponent is positive) → exponent
        let mut collected: BTreeMap<(Id, bool), f64> = BTreeMap::new();
        let mut stack: Vec<Id> = factors.into_iter().collect();
        while let Some(f) = stack.pop() {
            match self.node(f) {
                Node::Const(b) => constant *= f64::from_bits(*b),
                Node::Mul(ops) => stack.extend(ops.iter().copied()),
                Node::Pow(b, e) => match self.as_const(*e) {
                    Some(ev) => *collected.entry((*b, ev > 0.0)).or_insert(0.0) += ev,
                    None => *collected.entry((f, true)).or_insert(0.0) += 1.0,
                },
                _ => *collected.entry((f, true)).or_insert(0.0) += 1.0,
            }
        }
        if constant == 0.0 {
            return self.num(0.0);
        }
        let mut ops: Vec<Id> = Vec::with_capacity(collected.len() + 1);
        let mut resimplify = false;
        for ((base, _), e) in collected {
            let p = if e == 1.0 {
                base
            } else {
                let eid = self.num(e);
                self.pow(base, eid)
            };
            match self.node(p) {
                Node::Const(b) => constant *= f64::from_bits(*b),
                Node::Mul(_) => {
                    resimplify = true;
                    ops.push(p);
                }
                _ => ops.push(p),
            }
        }
        if resimplify {
            let c = self.num(constant);
            ops.push(c);
            return self.product(ops);
        }
        if constant == 0.0 {
            return self.num(0.0);
        }
        ops.sort_unstable();
        if constant != 1.0 || ops.is_empty() {
            ops.insert(0, self.num(constant));
        }
        if ops.len() == 1 {
            return ops[0];
        }
        self.intern(Node::Mul(ops.into_boxed_slice()))
    }

    /// `base ^ exponent`, simplified: constants folded, `x^0 → 1`, `x^1 → x`,
    /// `1^y → 1`, `(x^a)^b → x^(ab)` for integer a and b, `(x·y)^n → x^n·y^n`
    /// for integer n.
    pub fn pow(&mut self, base: Id, exponent: Id) -> Id {
        if self.as_const(base) == Some(1.0) {
            return base;
        }
        let Some(e) = self.as_const(exponent) else {
            return self.intern(Node::Pow(base, exponent));
        };
        if e == 0.0 {
            return self.num(1.0);
        }
        if e == 1.0 {
            return base;
        }
        if let Some(b) = self.as_const(base) {
            let v = match as_int_exponent(e) {
                Some(n) => b.powi(n),
                None => b.powf(e),
            };
            return self.num(v);
        }
        if let Some(n) = as_int_exponent(e) {
            match self.node(base).clone() {
                Node::Pow(bb, be) => {
                    if let Some(bev) = self.as_const(be)
                        && as_int_exponent(bev).is_some()
                        && (bev * f64::from(n)).abs() <= MAX_INT_EXP
                    {
                        let ne = self.num(bev * f64::from(n));
                        return self.pow(bb, ne);
                    }
                }
                Node::Mul(ops) => {
                    let factors: Vec<Id> = ops.iter().map(|&o| self.pow(o, exponent)).collect();
                    return self.product(factors);
                }
                _ => {}
            }
        }
        self.intern(Node::Pow(base, exponent))
    }

    /// An elementary function, folded when its argument is a constant.
    pub fn func(&mut self, f: Func, a: Id) -> Id {
        if let Some(v) = self.as_const(a) {
            return self.num(f.apply_f64(v));
        }
        if let (Func::Ln, Node::Func(Func::Exp, inner)) = (f, self.node(a)) {
            return *inner;
        }
        self.intern(Node::Func(f, a))
    }

    /// The nodes that `outputs` depend on (including themselves), in
    /// ascending (topological) order.
    pub fn cone(&self, outputs: &[Id]) -> Vec<Id> {
        Dag::cone(self, outputs)
    }

    /// Calls `f` on each operand of a node.
    pub fn for_each_operand(&self, id: Id, f: impl FnMut(Id)) {
        Dag::for_each_operand(self, id, f)
    }

    /// Replaces symbols by expressions in `outputs` (`map`: symbol node →
    /// its replacement; collect one from pairs), simplifying as it
    /// rebuilds. Linear in the size of the outputs' cone.
    pub fn substitute(&mut self, outputs: &[Id], map: &Substitution) -> Vec<Id> {
        let cone = self.cone(outputs);
        let mut new: HashMap<Id, Id> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            let node = self.node(id).clone();
            let r = match node {
                Node::Const(_) => id,
                Node::Sym(_) => map.get(&id).copied().unwrap_or(id),
                Node::Add(ops) => {
                    let ops: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    self.sum(ops)
                }
                Node::Mul(ops) => {
                    let ops: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                    self.product(ops)
                }
                Node::Pow(b, e) => self.pow(new[&b], new[&e]),
                Node::Func(f, a) => self.func(f, new[&a]),
            };
            new.insert(id, r);
        }
        outputs.iter().map(|o| new[o]).collect()
    }

    /// Writes an expression in infix notation (shared subexpressions are
    /// repeated; meant for tests, messages and small expressions).
    pub fn display(&self, id: Id) -> String {
        let mut s = String::new();
        self.write_expr(&mut s, id, 0);
        s
    }

    fn write_expr(&self, s: &mut String, id: Id, parent_prec: u8) {
        use std::fmt::Write;
        let (prec, text) = match self.node(id) {
            Node::Const(b) => {
                let v = f64::from_bits(*b);
                (if v < 0.0 { 1 } else { 9 }, format!("{v:?}"))
            }
            Node::Sym(i) => (9, self.symbols[*i as usize].clone()),
            Node::Add(ops) => {
                let mut t = String::new();
                // constants last reads better
                let mut ordered: Vec<Id> = ops
                    .iter()
                    .copied()
                    .filter(|&o| self.as_const(o).is_none())
                    .collect();
                ordered.extend(ops.iter().copied().filter(|&o| self.as_const(o).is_some()));
                for (i, &o) in ordered.iter().enumerate() {
                    if i > 0 {
                        t.push_str(" + ");
                    }
                    self.write_expr(&mut t, o, 1);
                }
                (1, t)
            }
            Node::Mul(ops) => {
                let mut t = String::new();
                for (i, &o) in ops.iter().enumerate() {
                    if i > 0 {
                        t.push('*');
                    }
                    self.write_expr(&mut t, o, 2);
                }
                (2, t)
            }
            Node::Pow(b, e) => {
                let mut t = String::new();
                self.write_expr(&mut t, *b, 4);
                t.push('^');
                self.write_expr(&mut t, *e, 3);
                (3, t)
            }
            Node::Func(f, a) => {
                let mut t = String::new();
                write!(t, "{}(", f.name()).unwrap();
                self.write_expr(&mut t, *a, 0);
                t.push(')');
                (9, t)
            }
        };
        if prec < parent_prec || (prec == parent_prec && prec == 3) {
            s.push('(');
            s.push_str(&text);
            s.push(')');
        } else {
            s.push_str(&text);
        }
    }
}

impl Dag for Graph {
    fn node(&self, id: Id) -> &Node {
        Graph::node(self, id)
    }

    fn len(&self) -> usize {
        Graph::len(self)
    }

    fn symbol_name(&self, s: u32) -> &str {
        Graph::symbol_name(self, s)
    }

    fn symbol_count(&self) -> usize {
        Graph::symbol_count(self)
    }
}
