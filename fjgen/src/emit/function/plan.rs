//! Which nodes of a function's cone are bound by a `let` and under what
//! name, and the `let`s in emission order (see [`crate::emit`]: named
//! quantities, shared nodes, deep expressions, `sin_cos` pairs).

use std::collections::BTreeMap;

use proc_macro2::Ident;
use quote::format_ident;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::MAX_INLINE_DEPTH;
use crate::sym::{Dag, Func, Id, Node};

/// One `let` statement.
#[derive(Debug)]
pub(super) enum Let {
    /// `let tK = <node>;`
    Single(Id, Ident),
    /// `let (sK, cK) = <arg>.sin_cos();`, binding the nodes `ids` (sine, cosine).
    SinCos {
        arg: Id,
        ids: (Id, Id),
        sin: Ident,
        cos: Ident,
    },
}

/// Which nodes get a name, and the `let`s in emission order.
pub(super) struct Plan {
    /// The cone of the outputs, in id order.
    pub(super) cone: Vec<Id>,
    /// Bound nodes → their names (lookup only).
    pub(super) names: HashMap<Id, Ident>,
    /// The `let`s, in emission order.
    pub(super) lets: Vec<Let>,
}

impl Plan {
    /// The plan of the function returning `outputs` of `graph`; the nodes
    /// of `preferred` are bound under those names.
    pub(super) fn new<D: Dag>(graph: &D, outputs: &[Id], preferred: &HashMap<Id, String>) -> Plan {
        let cone = graph.cone(outputs);
        let mut uses: HashMap<Id, usize> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            graph.for_each_operand(id, |o| *uses.entry(o).or_insert(0) += 1);
        }
        for &o in outputs {
            *uses.entry(o).or_insert(0) += 1;
        }

        // sin and cos of one argument: computed together, the argument read once.
        let mut trig: BTreeMap<Id, (Option<Id>, Option<Id>)> = BTreeMap::new();
        for &id in &cone {
            match graph.node(id) {
                Node::Func(Func::Sin, a) => trig.entry(*a).or_default().0 = Some(id),
                Node::Func(Func::Cos, a) => trig.entry(*a).or_default().1 = Some(id),
                _ => {}
            }
        }
        let mut pair_of: HashMap<Id, (Id, Id, Id)> = HashMap::default();
        for (&arg, &(s, c)) in &trig {
            if let (Some(s), Some(c)) = (s, c) {
                pair_of.insert(s, (arg, s, c));
                pair_of.insert(c, (arg, s, c));
                *uses.get_mut(&arg).expect("argument is in the cone") -= 1;
            }
        }

        let is_output: HashSet<Id> = outputs.iter().copied().collect();
        let mut names: HashMap<Id, Ident> = HashMap::default();
        let mut depth: HashMap<Id, usize> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        let mut lets = Vec::new();
        for &id in &cone {
            if matches!(graph.node(id), Node::Const(_) | Node::Sym(_)) || names.contains_key(&id) {
                continue;
            }
            if let Some(&(arg, s, c)) = pair_of.get(&id) {
                let k = lets.len();
                let (sin, cos) = (format_ident!("s{k}"), format_ident!("c{k}"));
                names.insert(s, sin.clone());
                names.insert(c, cos.clone());
                lets.push(Let::SinCos {
                    arg,
                    ids: (s, c),
                    sin,
                    cos,
                });
                continue;
            }
            let mut d = 0;
            graph.for_each_operand(id, |o| d = d.max(depth.get(&o).copied().unwrap_or(0)));
            let d = d + 1;
            // `-x` of a name or symbol costs nothing worth a name: it is
            // usually absorbed (`a - x`).
            let cheap_negation = matches!(graph.node(id), Node::Mul(ops)
                if ops.len() == 2
                    && graph.as_const(ops[0]) == Some(-1.0)
                    && (names.contains_key(&ops[1]) || graph.symbol_of(ops[1]).is_some()));
            let shared = uses.get(&id).copied().unwrap_or(0) >= 2 && !cheap_negation;
            if let Some(name) = preferred.get(&id) {
                let name = format_ident!("{}", name);
                names.insert(id, name.clone());
                lets.push(Let::Single(id, name));
            } else if shared || (d > MAX_INLINE_DEPTH && !is_output.contains(&id)) {
                let name = format_ident!("t{}", lets.len());
                names.insert(id, name.clone());
                lets.push(Let::Single(id, name));
            } else {
                depth.insert(id, d);
            }
        }
        Plan { cone, names, lets }
    }
}
