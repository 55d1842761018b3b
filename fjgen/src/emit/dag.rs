//! The emission stage's own DAG: a copy of the canonical [`Graph`] that the
//! emission passes ([`super::passes`]) rewrite one function's cone in; their
//! results need not be canonical (a sum may have a sum as an operand,
//! shared partial sums re-associate). The graph itself is never written to.

use rustc_hash::FxHashMap as HashMap;

use crate::sym::{Dag, Graph, Id, Node};

/// A hash-consed DAG of [`Node`]s without canonical forms: structurally
/// equal nodes are one node, and nothing is simplified.
#[derive(Clone, Debug)]
pub struct EmitDag {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
    symbols: Vec<String>,
}

/// What a rewrite made of a cone: the new outputs, and the image of every
/// node of the old cone (so named quantities can be followed through).
#[derive(Clone, Debug, Default)]
pub struct Rewrite {
    /// The outputs, in the order given.
    pub outputs: Vec<Id>,
    /// Old node → new node, for every node of the old cone.
    pub image: HashMap<Id, Id>,
}

impl Rewrite {
    /// No rewrite: every node of the cone of `outputs` is its own image.
    pub fn identity(dag: &EmitDag, outputs: &[Id]) -> Rewrite {
        Rewrite {
            outputs: outputs.to_vec(),
            image: dag.cone(outputs).into_iter().map(|i| (i, i)).collect(),
        }
    }

    /// `self` followed by `next` (a rewrite of `self`'s result).
    pub fn then(self, next: Rewrite) -> Rewrite {
        let image = self
            .image
            .into_iter()
            .map(|(old, mid)| (old, next.image.get(&mid).copied().unwrap_or(mid)))
            .collect();
        Rewrite {
            outputs: next.outputs,
            image,
        }
    }
}

impl EmitDag {
    /// A copy of `graph`: the same nodes under the same ids, so a rewrite
    /// meets the graph's nodes where it rebuilds one of them (and keeps its
    /// place in the id order, which the greedy passes break ties by), while
    /// the graph itself stays canonical and untouched.
    pub fn from_graph(graph: &Graph) -> EmitDag {
        let nodes: Vec<Node> = graph.nodes().to_vec();
        let index = nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), Id::from_index(i)))
            .collect();
        EmitDag {
            nodes,
            index,
            symbols: (0..graph.symbol_count())
                .map(|s| graph.symbol_name(s as u32).to_string())
                .collect(),
        }
    }

    /// The node as it is (structurally equal nodes are one), unsimplified.
    pub fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = Id::from_index(self.nodes.len());
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    /// A constant (`-0.0` stored as `0.0`, one NaN), as [`Graph::num`].
    pub fn num(&mut self, v: f64) -> Id {
        let v = if v == 0.0 { 0.0 } else { v };
        let bits = if v.is_nan() {
            f64::NAN.to_bits()
        } else {
            v.to_bits()
        };
        self.intern(Node::Const(bits))
    }

    /// Operation counts of the cone of `outputs` ([`crate::sym::op_counts`]).
    pub fn op_counts(&self, outputs: &[Id]) -> crate::sym::OpCounts {
        crate::sym::op_counts(self, outputs)
    }
}

impl Dag for EmitDag {
    fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn symbol_name(&self, s: u32) -> &str {
        &self.symbols[s as usize]
    }

    fn symbol_count(&self) -> usize {
        self.symbols.len()
    }
}
