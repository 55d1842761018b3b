//! The arm on the expression graph: D(q), C(q, q̇), g(q), and the flexible
//! joints' K, J, B; Christoffel symbols; physical checks.

mod check;
pub mod frames;
pub mod lagrangian;
mod lower;
pub mod recursive;

pub use check::{SAMPLES, check_arm, sample_configurations};
pub use lower::{lower_model, param_name};

use crate::sym::{Graph, Id};

/// Where C came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoriolisSource {
    /// Given in the model file (and checked against the Christoffel form).
    Given,
    /// Derived from D by Christoffel symbols.
    Christoffel,
}

/// A rigid-link flexible-joint arm (Spong's model, eqs 1–2) on a graph.
///
/// Physical parameters are symbols of the graph (`params`), so checks are
/// exact; [`Arm::numeric`] substitutes their values.
#[derive(Clone, Debug)]
pub struct Arm {
    /// Model name.
    pub name: String,
    /// Number of joints.
    pub n: usize,
    /// Link position symbols `q1_0 … q1_{n-1}` (the paper's q1 vector).
    pub q: Vec<Id>,
    /// Link velocity symbols `dq1_0 …` (only C depends on them).
    pub dq: Vec<Id>,
    /// Link inertia D(q), n×n, row-major.
    pub inertia: Vec<Vec<Id>>,
    /// C(q, q̇), n×n, linear in q̇.
    pub coriolis: Vec<Vec<Id>>,
    /// Where `coriolis` came from.
    pub coriolis_source: CoriolisSource,
    /// Gravity vector g(q).
    pub gravity: Vec<Id>,
    /// K, the joint stiffness diagonal.
    pub stiffness: Vec<f64>,
    /// J, the actuator inertia diagonal.
    pub actuator_inertia: Vec<f64>,
    /// B, the actuator damping diagonal.
    pub actuator_damping: Vec<f64>,
    /// Physical parameters: (name, symbol, value).
    pub params: Vec<(String, Id, f64)>,
    /// Joint limits (lower, upper) per joint, if the model gives them.
    pub limits: Option<Vec<(f64, f64)>>,
    /// The kinematic chain D and g were derived from, if any.
    pub chain: Option<crate::model::chain::Chain>,
    /// How the law builds `D a + C(q, v) w + g` (recursive needs `chain`):
    /// as the model file says, else as [`crate::generate::Pipeline`]
    /// chose.
    pub formulation: crate::model::Formulation,
}

/// Name of the graph symbol of joint `i`'s link position.
pub fn q_name(i: usize) -> String {
    format!("q1_{i}")
}

/// Name of the graph symbol of joint `i`'s link velocity.
pub fn dq_name(i: usize) -> String {
    format!("dq1_{i}")
}

/// C(q, q̇) from D(q) by Christoffel symbols of the first kind (Property P3):
/// `C_kj = Σ_i ½ (∂D_kj/∂q_i + ∂D_ki/∂q_j − ∂D_ij/∂q_k) q̇_i`.
pub fn christoffel(g: &mut Graph, inertia: &[Vec<Id>], q: &[Id], dq: &[Id]) -> Vec<Vec<Id>> {
    let n = q.len();
    let flat: Vec<Id> = inertia.iter().flatten().copied().collect();
    // dd[i][k*n + j] = ∂D_kj/∂q_i
    let dd: Vec<Vec<Id>> = q.iter().map(|&qi| g.partial(&flat, qi)).collect();
    let mut c = vec![vec![g.num(0.0); n]; n];
    for k in 0..n {
        for j in 0..n {
            let mut terms = Vec::with_capacity(n);
            for i in 0..n {
                let a = dd[i][k * n + j];
                let b = dd[j][k * n + i];
                let d = dd[k][i * n + j];
                // Cancel equal derivatives by identity first: sums are
                // flattened, so `a + b − a` would not simplify afterwards.
                let s = if a == d {
                    g.scale(0.5, b)
                } else if b == d {
                    g.scale(0.5, a)
                } else {
                    let s = g.sum([a, b]);
                    let s = g.sub(s, d);
                    g.scale(0.5, s)
                };
                terms.push(g.mul(s, dq[i]));
            }
            c[k][j] = g.sum(terms);
        }
    }
    c
}

impl Arm {
    /// D, C, g with the physical parameters replaced by their values
    /// (constants folded): what the controller is generated from.
    pub fn numeric(&self, g: &mut Graph) -> NumericArm {
        let map = self
            .params
            .iter()
            .map(|(_, s, v)| (*s, g.num(*v)))
            .collect();
        let n = self.n;
        let mut outs: Vec<Id> = Vec::with_capacity(2 * n * n + n);
        outs.extend(self.inertia.iter().flatten());
        outs.extend(self.coriolis.iter().flatten());
        outs.extend(&self.gravity);
        let s = g.substitute(&outs, &map);
        let rows = |v: &[Id]| v.chunks(n).map(<[Id]>::to_vec).collect::<Vec<_>>();
        NumericArm {
            inertia: rows(&s[..n * n]),
            coriolis: rows(&s[n * n..2 * n * n]),
            gravity: s[2 * n * n..].to_vec(),
        }
    }
}

/// D, C, g with constants folded in.
#[derive(Clone, Debug)]
pub struct NumericArm {
    /// D(q).
    pub inertia: Vec<Vec<Id>>,
    /// C(q, q̇).
    pub coriolis: Vec<Vec<Id>>,
    /// g(q).
    pub gravity: Vec<Id>,
}
