//! Sines and cosines of angle sums from those of their parts.
//!
//! A model written in joint angles often has `cos(q1 + q2)` beside
//! `cos q1` and `cos q2` (the two-link arm's g does), and differentiation
//! adds the sines: three `sin_cos` calls, each a library call with its own
//! argument reduction that costs tens of operations' time, where the third
//! follows from the other two by the addition theorems,
//! `sin(a + b) = sin a cos b + cos a sin b`,
//! `cos(a + b) = cos a cos b − sin a sin b`: four products and two sums.

use rustc_hash::FxHashMap as HashMap;

use crate::emit::dag::{EmitDag, Rewrite};
use crate::sym::{Dag, Func, Id, Node};

impl EmitDag {
    /// Rewrites `sin x` and `cos x` of the cone of `outputs` by the addition
    /// theorems where `x = a + b` (its terms exactly those of `a` and of `b`)
    /// and the cone computes both the sine and the cosine of `a` and of `b`
    /// already. Values change by rounding only. Applied once: a part that
    /// is itself such a sum keeps its own call.
    pub fn expand_angle_sums(&mut self, outputs: &[Id]) -> Rewrite {
        let cone = self.cone(outputs);
        // Each argument of a sine or cosine: (has sine, has cosine).
        let mut trig: HashMap<Id, (bool, bool)> = HashMap::default();
        for &id in &cone {
            if let Node::Func(f @ (Func::Sin | Func::Cos), a) = self.node(id) {
                let e = trig.entry(*a).or_insert((false, false));
                if *f == Func::Sin {
                    e.0 = true;
                } else {
                    e.1 = true;
                }
            }
        }
        let mut parts: Vec<Id> = trig
            .iter()
            .filter(|(_, sc)| sc.0 && sc.1)
            .map(|(&a, _)| a)
            .collect();
        parts.sort_unstable();
        let terms = |dag: &EmitDag, id: Id| -> Vec<Id> {
            let mut t = match dag.node(id) {
                Node::Add(ops) => ops.to_vec(),
                _ => vec![id],
            };
            t.sort_unstable();
            t
        };
        let mut split: HashMap<Id, (Id, Id)> = HashMap::default();
        let mut args: Vec<Id> = trig.keys().copied().collect();
        args.sort_unstable();
        for x in args {
            if !matches!(self.node(x), Node::Add(_)) {
                continue;
            }
            let whole = terms(self, x);
            let found = parts.iter().enumerate().find_map(|(k, &a)| {
                let ta = terms(self, a);
                parts[k + 1..].iter().find_map(|&b| {
                    let mut tab = ta.clone();
                    tab.extend(terms(self, b));
                    tab.sort_unstable();
                    (a != x && b != x && tab == whole).then_some((a, b))
                })
            });
            if let Some(ab) = found {
                split.insert(x, ab);
            }
        }
        self.rewrite_cone(outputs, &cone, |dag, id, node, new| match node {
            Node::Func(f @ (Func::Sin | Func::Cos), x)
                if let Some(&(a, b)) = split.get(&x)
                    && let (Some(&a), Some(&b)) = (new.get(&a), new.get(&b)) =>
            {
                let sa = dag.intern(Node::Func(Func::Sin, a));
                let ca = dag.intern(Node::Func(Func::Cos, a));
                let sb = dag.intern(Node::Func(Func::Sin, b));
                let cb = dag.intern(Node::Func(Func::Cos, b));
                let terms = if f == Func::Sin {
                    [dag.product(1.0, sa, cb), dag.product(1.0, ca, sb)]
                } else {
                    [dag.product(1.0, ca, cb), dag.product(-1.0, sa, sb)]
                };
                Some(dag.flat_sum(&terms))
            }
            Node::Add(ops) => {
                let mapped: Vec<Id> = ops.iter().map(|o| new[o]).collect();
                Some(if mapped == ops.to_vec() {
                    id
                } else {
                    dag.flat_sum(&mapped)
                })
            }
            _ => None,
        })
    }

    /// `c·x·y` in the canonical form of a product (constant first, unless 1).
    fn product(&mut self, c: f64, x: Id, y: Id) -> Id {
        let mut ops = vec![x, y];
        ops.sort_unstable();
        if c != 1.0 {
            ops.insert(0, self.num(c));
        }
        self.intern(Node::Mul(ops.into_boxed_slice()))
    }
}
