//! Read access to a DAG of [`Node`]s: the canonical [`Graph`], and the
//! emission stage's rewrites of it (`crate::emit::EmitDag`), share one set
//! of walks — cones, operation counts, evaluation.

use rustc_hash::FxHashSet as HashSet;

use super::graph::{Id, Node};

/// A DAG whose nodes refer only to earlier ids (ascending id order is a
/// topological order) and whose symbols are indices into a name table.
pub trait Dag {
    /// The node behind an id.
    fn node(&self, id: Id) -> &Node;

    /// Number of nodes (ids are `0..len`).
    fn len(&self) -> usize;

    /// True when there is no node.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Name of the symbol with index `s` (as stored in [`Node::Sym`]).
    fn symbol_name(&self, s: u32) -> &str;

    /// Number of symbols (the length of a value vector for evaluation).
    fn symbol_count(&self) -> usize;

    /// The value of a constant node.
    fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(*b)),
            _ => None,
        }
    }

    /// The symbol index of a symbol node.
    fn symbol_of(&self, id: Id) -> Option<u32> {
        match self.node(id) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    /// Calls `f` on each operand of a node.
    fn for_each_operand(&self, id: Id, mut f: impl FnMut(Id)) {
        match self.node(id) {
            Node::Const(_) | Node::Sym(_) => {}
            Node::Add(ops) | Node::Mul(ops) => ops.iter().for_each(|&o| f(o)),
            Node::Pow(b, e) => {
                f(*b);
                f(*e);
            }
            Node::Func(_, a) => f(*a),
        }
    }

    /// The nodes that `outputs` depend on (including themselves), in
    /// ascending (topological) order.
    fn cone(&self, outputs: &[Id]) -> Vec<Id> {
        let mut seen = HashSet::default();
        let mut stack: Vec<Id> = outputs.to_vec();
        let mut out = Vec::new();
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            out.push(id);
            self.for_each_operand(id, |o| stack.push(o));
        }
        out.sort_unstable();
        out
    }
}
