//! Exact symbolic derivatives: forward-mode directional derivatives
//! (Jacobian-vector products), partials, gradients and Jacobians.

use rustc_hash::FxHashMap as HashMap;

use super::graph::{Func, Graph, Id, Node, as_int_exponent};

impl Graph {
    /// Directional derivatives of `outputs` along a direction given by
    /// `seeds`: pairs (symbol node, tangent expression). Symbols not seeded
    /// have tangent 0. Tangent expressions are held fixed (they are the
    /// direction, not functions being differentiated), so the result is
    /// `Σ_s ∂output/∂s · tangent_s`.
    ///
    /// One forward sweep over the outputs' cone: linear in its size. The
    /// result lives in the same graph, so it can be differentiated again
    /// (nested directional derivatives, second order and beyond).
    pub fn jvp(&mut self, outputs: &[Id], seeds: &[(Id, Id)]) -> Vec<Id> {
        self.jvp_known(outputs, seeds, &[])
    }

    /// [`Graph::jvp`] with the tangents of some inner nodes given:
    /// `known` pairs (node, its tangent along this direction), used in place
    /// of the derived ones. The caller vouches that each equals what the
    /// product and chain rules would give; the point is a tangent the
    /// simplifier cannot reduce by itself (it does not distribute products
    /// over sums), such as the observer's `r̂1`, whose derivative along the
    /// estimated motion is `ṗ1 + l1 (q̂̇1 − q̇1d) = 0` identically.
    pub fn jvp_known(&mut self, outputs: &[Id], seeds: &[(Id, Id)], known: &[(Id, Id)]) -> Vec<Id> {
        let seed: HashMap<Id, Id> = seeds.iter().copied().collect();
        let known: HashMap<Id, Id> = known.iter().copied().collect();
        let cone = self.cone(outputs);
        // None: the tangent is structurally zero.
        let mut tan: HashMap<Id, Option<Id>> =
            HashMap::with_capacity_and_hasher(cone.len(), Default::default());
        for &id in &cone {
            let t = match known.get(&id) {
                Some(&k) => (!self.is_zero(k)).then_some(k),
                None => self.tangent(id, &seed, &tan),
            };
            tan.insert(id, t);
        }
        outputs
            .iter()
            .map(|o| match tan[o] {
                Some(t) => t,
                None => self.num(0.0),
            })
            .collect()
    }

    fn tangent(
        &mut self,
        id: Id,
        seed: &HashMap<Id, Id>,
        tan: &HashMap<Id, Option<Id>>,
    ) -> Option<Id> {
        let node = self.node(id).clone();
        match node {
            Node::Const(_) => None,
            Node::Sym(_) => seed.get(&id).copied().filter(|&t| !self.is_zero(t)),
            Node::Add(ops) => {
                let ts: Vec<Id> = ops.iter().filter_map(|o| tan[o]).collect();
                if ts.is_empty() {
                    None
                } else {
                    Some(self.sum(ts))
                }
            }
            Node::Mul(ops) => {
                // Product rule: Σ_i (Π_{j≠i} f_j) · df_i
                let mut terms = Vec::new();
                for (i, o) in ops.iter().enumerate() {
                    if let Some(t) = tan[o] {
                        let mut fs: Vec<Id> = Vec::with_capacity(ops.len());
                        fs.extend(
                            ops.iter()
                                .enumerate()
                                .filter(|&(j, _)| j != i)
                                .map(|(_, &f)| f),
                        );
                        fs.push(t);
                        terms.push(self.product(fs));
                    }
                }
                if terms.is_empty() {
                    None
                } else {
                    Some(self.sum(terms))
                }
            }
            Node::Pow(b, e) => {
                let (db, de) = (tan[&b], tan[&e]);
                let mut terms = Vec::new();
                if let Some(db) = db {
                    // e · b^(e−1) · db
                    let t = match self.as_const(e) {
                        Some(ev) => {
                            let em1 = match as_int_exponent(ev) {
                                Some(n) => f64::from(n - 1),
                                None => ev - 1.0,
                            };
                            let em1 = self.num(em1);
                            let p = self.pow(b, em1);
                            let c = self.num(ev);
                            self.product([c, p, db])
                        }
                        None => {
                            let one = self.num(1.0);
                            let em1 = self.sub(e, one);
                            let p = self.pow(b, em1);
                            self.product([e, p, db])
                        }
                    };
                    terms.push(t);
                }
                if let Some(de) = de {
                    // ln(b) · b^e · de
                    let l = self.func(Func::Ln, b);
                    terms.push(self.product([l, id, de]));
                }
                if terms.is_empty() {
                    None
                } else {
                    Some(self.sum(terms))
                }
            }
            Node::Func(f, a) => {
                let da = tan[&a]?;
                let d = match f {
                    Func::Sin => self.cos(a),
                    Func::Cos => {
                        let s = self.sin(a);
                        self.neg(s)
                    }
                    Func::Tan => {
                        // 1 + tan²(a): reuses the tan node
                        let sq = self.powi(id, 2);
                        let one = self.num(1.0);
                        self.add(one, sq)
                    }
                    Func::Exp => id,
                    Func::Ln => self.recip(a),
                    Func::Sqrt => {
                        let r = self.recip(id);
                        self.scale(0.5, r)
                    }
                };
                Some(self.mul(d, da))
            }
        }
    }

    /// The partial derivative `∂output/∂symbol` of each output.
    pub fn partial(&mut self, outputs: &[Id], symbol: Id) -> Vec<Id> {
        let one = self.num(1.0);
        self.jvp(outputs, &[(symbol, one)])
    }

    /// Gradient of one expression with respect to `symbols`.
    pub fn gradient(&mut self, output: Id, symbols: &[Id]) -> Vec<Id> {
        symbols
            .iter()
            .map(|&s| self.partial(&[output], s)[0])
            .collect()
    }

    /// Jacobian `∂outputs/∂symbols` as rows (one per output), computed one
    /// column (one forward sweep) per symbol.
    pub fn jacobian(&mut self, outputs: &[Id], symbols: &[Id]) -> Vec<Vec<Id>> {
        let mut rows = vec![Vec::with_capacity(symbols.len()); outputs.len()];
        for &s in symbols {
            let col = self.partial(outputs, s);
            for (row, c) in rows.iter_mut().zip(col) {
                row.push(c);
            }
        }
        rows
    }
}
