//! Vector helpers on the graph: element-wise operations over per-joint
//! vectors of nodes, so that the law reads like the paper
//! (`g.vsub(&x.q1, &x.q1d)` for `e1 = q1 − q1d`). Each returns one node per
//! element, built with the simplifying constructors.

use super::graph::{Graph, Id};

impl Graph {
    /// `a + b`, element-wise.
    pub fn vadd(&mut self, a: &[Id], b: &[Id]) -> Vec<Id> {
        debug_assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(&x, &y)| self.add(x, y)).collect()
    }

    /// `a − b`, element-wise.
    pub fn vsub(&mut self, a: &[Id], b: &[Id]) -> Vec<Id> {
        debug_assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(&x, &y)| self.sub(x, y)).collect()
    }

    /// `−a`, element-wise.
    pub fn vneg(&mut self, a: &[Id]) -> Vec<Id> {
        a.iter().map(|&x| self.neg(x)).collect()
    }

    /// `diag(d) · a`: the element-wise product (a diagonal gain matrix
    /// times a vector).
    pub fn vmul(&mut self, d: &[Id], a: &[Id]) -> Vec<Id> {
        debug_assert_eq!(d.len(), a.len());
        d.iter().zip(a).map(|(&s, &x)| self.mul(s, x)).collect()
    }

    /// `diag(c) · a` for constants `c`.
    pub fn vscale(&mut self, c: &[f64], a: &[Id]) -> Vec<Id> {
        debug_assert_eq!(c.len(), a.len());
        c.iter().zip(a).map(|(&k, &x)| self.scale(k, x)).collect()
    }

    /// `M · a` for a matrix given as rows.
    pub fn matvec(&mut self, m: &[Vec<Id>], a: &[Id]) -> Vec<Id> {
        m.iter()
            .map(|row| {
                debug_assert_eq!(row.len(), a.len());
                let terms: Vec<Id> = row.iter().zip(a).map(|(&r, &x)| self.mul(r, x)).collect();
                self.sum(terms)
            })
            .collect()
    }

    /// The element-wise sum of several vectors of one length.
    pub fn vsum(&mut self, vectors: &[&[Id]]) -> Vec<Id> {
        let n = vectors.first().map_or(0, |v| v.len());
        (0..n)
            .map(|i| {
                let terms: Vec<Id> = vectors.iter().map(|v| v[i]).collect();
                self.sum(terms)
            })
            .collect()
    }
}
