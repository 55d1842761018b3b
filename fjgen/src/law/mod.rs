//! The paper's control law on the graph, in the order of
//! `docs/control-law.md` (eqs 9–11, 19, 21, 23–24, 28 and the v after 29).
//!
//! Every quantity is a graph node, a function of the law's inputs: link and
//! actuator positions `q1`, `x1`, observer states `p1`, `p2`, the reference
//! `q1d … q1d⁽⁴⁾`, and the gains, which stay symbols so that they remain
//! tunable at run time. Physical parameters are folded in as constants.

use crate::dynamics::{Arm, NumericArm};
use crate::model::Formulation;
use crate::sym::{Graph, Id};

/// The law's input symbols.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// Measured link positions.
    pub q1: Vec<Id>,
    /// Measured actuator positions.
    pub x1: Vec<Id>,
    /// Link velocity observer state (eq 10).
    pub p1: Vec<Id>,
    /// Actuator velocity observer state (eq 23).
    pub p2: Vec<Id>,
    /// Reference and its derivatives: `q1d, q̇1d, q̈1d, q1d⁽³⁾, q1d⁽⁴⁾`.
    pub q1d: Vec<Id>,
    /// `q̇1d`.
    pub q1d_dot: Vec<Id>,
    /// `q̈1d`.
    pub q1d_ddot: Vec<Id>,
    /// `q1d⁽³⁾`.
    pub q1d_d3: Vec<Id>,
    /// `q1d⁽⁴⁾`.
    pub q1d_d4: Vec<Id>,
    /// Gains `λ1, kd, l1, k1, k2, l2`, in that order.
    pub gains: [Id; 6],
}

/// Names of the gains, in [`Inputs::gains`] order.
pub const GAIN_NAMES: [&str; 6] = ["lambda1", "kd", "l1", "k1", "k2", "l2"];

/// The arguments of α1's explicit partials, in order (`dalpha1_dq1`, …;
/// the order of `fjctrl::ArmModel::alpha1_partials`).
pub const ALPHA1_PARTIAL_ARGS: [&str; 5] = ["q1", "q1d", "q1d_dot", "q1d_ddot", "p1"];

/// The arguments of α2's explicit partials, in order (`dalpha2_dq1`, …).
pub const ALPHA2_PARTIAL_ARGS: [&str; 7] =
    ["q1", "x1", "q1d", "q1d_dot", "q1d_ddot", "q1d_d3", "p1"];

/// The input vectors, with their names, in a fixed order.
impl Inputs {
    /// `(name, symbols)` for each input vector.
    pub fn vectors(&self) -> [(&'static str, &[Id]); 9] {
        [
            ("q1", &self.q1),
            ("x1", &self.x1),
            ("p1", &self.p1),
            ("p2", &self.p2),
            ("q1d", &self.q1d),
            ("q1d_dot", &self.q1d_dot),
            ("q1d_ddot", &self.q1d_ddot),
            ("q1d_d3", &self.q1d_d3),
            ("q1d_d4", &self.q1d_d4),
        ]
    }

    /// The input vector of that name (`"q1"`, `"q1d_dot"`, …).
    pub fn vector(&self, name: &str) -> Option<&[Id]> {
        self.vectors()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }
}

/// The control law of one arm, every quantity a vector of graph nodes.
#[derive(Clone, Debug)]
pub struct Law {
    /// Joints.
    pub n: usize,
    /// Input symbols.
    pub inputs: Inputs,
    /// Link velocity symbols used by `coriolis` (not a controller input).
    pub dq1: Vec<Id>,
    /// D(q1), C(q1, dq1), g(q1) with constants folded.
    pub arm: NumericArm,
    /// K, J, B diagonals.
    pub stiffness: Vec<f64>,
    /// J diagonal.
    pub actuator_inertia: Vec<f64>,
    /// B diagonal.
    pub actuator_damping: Vec<f64>,
    /// K⁻¹ diagonal, as α1 (eq 9) multiplies by it.
    pub k_inv: Vec<f64>,
    /// J⁻¹K diagonal, as ρ2 multiplies by it.
    pub j_inv_k: Vec<f64>,
    /// J⁻¹B diagonal, as ρ2 multiplies by it.
    pub j_inv_b: Vec<f64>,
    /// `e1 = q1 − q1d`.
    pub e1: Vec<Id>,
    /// `r̂1 = p1 + l1 e1` (eq 10).
    pub r1_hat: Vec<Id>,
    /// `v1 = q̇1d − λ1 e1`.
    pub v1: Vec<Id>,
    /// `q̂̇1 = r̂1 + v1`.
    pub q1_dot_hat: Vec<Id>,
    /// α1 (eq 9, typo 1 corrected).
    pub alpha1: Vec<Id>,
    /// `ṗ1 = −l1 r̂1 + l1 λ1 e1` (eq 11).
    pub p1_dot: Vec<Id>,
    /// `z1 = x1 − α1`.
    pub z1: Vec<Id>,
    /// ρ1 (after eq 19).
    pub rho1: Vec<Id>,
    /// α2 (eq 21).
    pub alpha2: Vec<Id>,
    /// `x̂2 = p2 + l2 x1` (eq 23).
    pub x2_hat: Vec<Id>,
    /// `z2 = x̂2 − α2`.
    pub z2: Vec<Id>,
    /// `v = z1 − ∂α2/∂x1 z2 + l2 z2` (after eq 29).
    pub v: Vec<Id>,
    /// ρ2 (after eq 27).
    pub rho2: Vec<Id>,
    /// u (eq 28), computed with directional derivatives.
    pub u: Vec<Id>,
    /// ṗ2 (eq 24).
    pub p2_dot: Vec<Id>,
}

/// An explicit Jacobian of α1 or α2: its name (`dalpha1_dq1`), the
/// argument it is taken with respect to, and the matrix (row i, column j =
/// `∂α_i/∂arg_j`).
#[derive(Clone, Debug)]
pub struct Partial {
    /// e.g. `dalpha2_dx1`.
    pub name: String,
    /// e.g. `x1`.
    pub wrt: &'static str,
    /// Which virtual control: 1 or 2.
    pub alpha: u8,
    /// Row-major n×n.
    pub matrix: Vec<Vec<Id>>,
}

fn vec_syms(g: &mut Graph, name: &str, n: usize) -> Vec<Id> {
    (0..n).map(|i| g.symbol(&format!("{name}_{i}"))).collect()
}

/// Pairs (symbol, direction) for [`Graph::jvp`].
fn seeds(pairs: &[(&[Id], &[Id])]) -> Vec<(Id, Id)> {
    pairs
        .iter()
        .flat_map(|(s, t)| s.iter().copied().zip(t.iter().copied()))
        .collect()
}

impl Law {
    /// Builds the law for `arm` on `g`.
    pub fn build(g: &mut Graph, arm: &Arm) -> Law {
        let n = arm.n;
        let numeric = arm.numeric(g);
        let inputs = Inputs {
            q1: arm.q.clone(),
            x1: vec_syms(g, "x1", n),
            p1: vec_syms(g, "p1", n),
            p2: vec_syms(g, "p2", n),
            q1d: vec_syms(g, "q1d", n),
            q1d_dot: vec_syms(g, "q1d_dot", n),
            q1d_ddot: vec_syms(g, "q1d_ddot", n),
            q1d_d3: vec_syms(g, "q1d_d3", n),
            q1d_d4: vec_syms(g, "q1d_d4", n),
            gains: GAIN_NAMES.map(|name| g.symbol(name)),
        };
        let [lambda1, kd, l1, k1, k2, l2] = inputs.gains;
        let x = &inputs;
        let k_inv: Vec<f64> = arm.stiffness.iter().map(|k| 1.0 / k).collect();
        let j_inv: Vec<f64> = arm.actuator_inertia.iter().map(|j| 1.0 / j).collect();
        let j_inv_k: Vec<f64> = (0..n).map(|i| j_inv[i] * arm.stiffness[i]).collect();
        let j_inv_b: Vec<f64> = (0..n).map(|i| j_inv[i] * arm.actuator_damping[i]).collect();

        let e1: Vec<Id> = (0..n).map(|i| g.sub(x.q1[i], x.q1d[i])).collect();
        let r1_hat: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(l1, e1[i]);
                g.add(x.p1[i], t)
            })
            .collect();
        let v1: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(lambda1, e1[i]);
                g.sub(x.q1d_dot[i], t)
            })
            .collect();
        let q1_dot_hat: Vec<Id> = (0..n).map(|i| g.add(r1_hat[i], v1[i])).collect();

        // a = q̈1d − λ1 r̂1 + λ1² e1
        let lambda1_sq = g.powi(lambda1, 2);
        let a: Vec<Id> = (0..n)
            .map(|i| {
                let t1 = g.mul(lambda1, r1_hat[i]);
                let t2 = g.mul(lambda1_sq, e1[i]);
                let s = g.sub(x.q1d_ddot[i], t1);
                g.add(s, t2)
            })
            .collect();
        // D(q1) a + C(q1, q̂̇1) v1 + g(q1)
        let dynamics: Vec<Id> = match (&arm.chain, arm.formulation) {
            (Some(chain), Formulation::Recursive) => {
                // v = q̂̇1 = r̂1 + v1, w = v1: ½(v + w) = ½r̂1 + v1, ½(v − w) = ½r̂1.
                let half_r1: Vec<Id> = r1_hat.iter().map(|&r| g.scale(0.5, r)).collect();
                let half_sum: Vec<Id> = (0..n).map(|i| g.add(half_r1[i], v1[i])).collect();
                crate::dynamics::recursive::inverse_dynamics_polarised(
                    g, chain, &x.q1, &a, &half_sum, &half_r1,
                )
            }
            _ => {
                // C(q1, q̂̇1): substitute the velocity symbols by the estimate.
                let c_flat: Vec<Id> = numeric.coriolis.iter().flatten().copied().collect();
                let map = arm
                    .dq
                    .iter()
                    .copied()
                    .zip(q1_dot_hat.iter().copied())
                    .collect();
                let c_hat = g.substitute(&c_flat, &map);
                (0..n)
                    .map(|i| {
                        let mut terms = Vec::with_capacity(2 * n + 1);
                        for j in 0..n {
                            terms.push(g.mul(numeric.inertia[i][j], a[j]));
                            terms.push(g.mul(c_hat[i * n + j], v1[j]));
                        }
                        terms.push(numeric.gravity[i]);
                        g.sum(terms)
                    })
                    .collect()
            }
        };
        let alpha1: Vec<Id> = (0..n)
            .map(|i| {
                let mut terms = Vec::with_capacity(2);
                terms.push(dynamics[i]);
                let t = g.mul(kd, r1_hat[i]);
                terms.push(g.neg(t));
                let bracket = g.sum(terms);
                let scaled = g.scale(k_inv[i], bracket);
                g.add(x.q1[i], scaled)
            })
            .collect();
        let l1_lambda1 = g.mul(l1, lambda1);
        let p1_dot: Vec<Id> = (0..n)
            .map(|i| {
                let t1 = g.mul(l1, r1_hat[i]);
                let t2 = g.mul(l1_lambda1, e1[i]);
                g.sub(t2, t1)
            })
            .collect();
        let z1: Vec<Id> = (0..n).map(|i| g.sub(x.x1[i], alpha1[i])).collect();

        // ρ1 = ∂α1/∂q1 v1 + ∂α1/∂q1d q̇1d + ∂α1/∂q̇1d q̈1d + ∂α1/∂q̈1d q1d⁽³⁾ + ∂α1/∂p1 ṗ1
        let ref_dirs1: [(&[Id], &[Id]); 4] = [
            (&x.q1d, &x.q1d_dot),
            (&x.q1d_dot, &x.q1d_ddot),
            (&x.q1d_ddot, &x.q1d_d3),
            (&x.p1, &p1_dot),
        ];
        // Tangents of e1, r̂1, v1, q̂̇1 along the two kinds of direction the
        // law differentiates in (exact; the simplifier alone would leave
        // their cancellations as sums of products):
        // * ρ1, ρ2 (q1 ← v1, p1 ← ṗ1, the reference one derivative up):
        //   ė1 = v1 − q̇1d = −λ1 e1, r̂1' = ṗ1 − l1 λ1 e1 = −l1 r̂1,
        //   v1' = q̈1d + λ1² e1, q̂̇1' = r̂1' + v1';
        // * along the estimated motion (q1 ← q̂̇1 = r̂1 + v1, the rest as
        //   above): ė1 = r̂1 − λ1 e1, r̂1' = ṗ1 + l1 ė1 = 0 (eqs 10–11),
        //   v1' = q̂̇1' = q̈1d − λ1 ė1.
        let lambda1_sq = g.mul(lambda1, lambda1);
        let mut known_rho = Vec::with_capacity(4 * n);
        let mut known_est = Vec::with_capacity(4 * n);
        for i in 0..n {
            let de = g.mul(lambda1, e1[i]);
            let de = g.neg(de);
            let dr = g.mul(l1, r1_hat[i]);
            let dr = g.neg(dr);
            let t = g.mul(lambda1_sq, e1[i]);
            let dv = g.add(x.q1d_ddot[i], t);
            let dq = g.add(dr, dv);
            known_rho.extend([
                (e1[i], de),
                (r1_hat[i], dr),
                (v1[i], dv),
                (q1_dot_hat[i], dq),
            ]);
            let t = g.mul(lambda1, e1[i]);
            let de = g.sub(r1_hat[i], t);
            let t = g.mul(lambda1, de);
            let dv = g.sub(x.q1d_ddot[i], t);
            let zero = g.num(0.0);
            known_est.extend([
                (e1[i], de),
                (r1_hat[i], zero),
                (v1[i], dv),
                (q1_dot_hat[i], dv),
            ]);
        }
        let mut s = seeds(&ref_dirs1);
        s.extend(seeds(&[(&x.q1, &v1)]));
        let rho1 = g.jvp_known(&alpha1, &s, &known_rho);
        // ∂α1/∂q1 r̂1 + ρ1: the same derivative along q̂̇1 = r̂1 + v1, one sweep.
        let mut s = seeds(&ref_dirs1);
        s.extend(seeds(&[(&x.q1, &q1_dot_hat)]));
        let dalpha1_along = g.jvp_known(&alpha1, &s, &known_est);
        let alpha2: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(k1, z1[i]);
                let nr = g.neg(r1_hat[i]);
                let s = g.sub(nr, t);
                g.add(s, dalpha1_along[i])
            })
            .collect();

        let x2_hat: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(l2, x.x1[i]);
                g.add(x.p2[i], t)
            })
            .collect();
        let z2: Vec<Id> = (0..n).map(|i| g.sub(x2_hat[i], alpha2[i])).collect();
        // ∂α2/∂x1 z2, by a directional derivative (it simplifies to −k1 z2).
        let dalpha2_dx1_z2 = g.jvp(&alpha2, &seeds(&[(&x.x1, &z2)]));
        let v: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(l2, z2[i]);
                let s = g.sub(z1[i], dalpha2_dx1_z2[i]);
                g.add(s, t)
            })
            .collect();

        let ref_dirs2: [(&[Id], &[Id]); 5] = [
            (&x.q1d, &x.q1d_dot),
            (&x.q1d_dot, &x.q1d_ddot),
            (&x.q1d_ddot, &x.q1d_d3),
            (&x.q1d_d3, &x.q1d_d4),
            (&x.p1, &p1_dot),
        ];
        // J⁻¹K(x1 − q1) + J⁻¹B x̂2
        let actuator: Vec<Id> = (0..n)
            .map(|i| {
                let d = g.sub(x.x1[i], x.q1[i]);
                let t1 = g.scale(j_inv_k[i], d);
                let t2 = g.scale(j_inv_b[i], x2_hat[i]);
                g.add(t1, t2)
            })
            .collect();
        let mut s = seeds(&ref_dirs2);
        s.extend(seeds(&[(&x.q1, &v1)]));
        let rho2_deriv = g.jvp_known(&alpha2, &s, &known_rho);
        let rho2: Vec<Id> = (0..n)
            .map(|i| {
                let s = g.sub(actuator[i], v[i]);
                g.add(s, rho2_deriv[i])
            })
            .collect();

        // ∂α2/∂q1 r̂1 + ∂α2/∂x1 x̂2 + ρ2 = actuator − v + (derivative of α2
        // along q̂̇1, x̂2 and the reference): one sweep.
        let mut s = seeds(&ref_dirs2);
        s.extend(seeds(&[(&x.q1, &q1_dot_hat), (&x.x1, &x2_hat)]));
        let dalpha2_along = g.jvp_known(&alpha2, &s, &known_est);
        // u = J[−z1 − k2 z2 + ∂α2/∂q1 r̂1 + ∂α2/∂x1 x̂2 + ρ2] (eq 28), written
        // as J[c − v + actuator] with c = −z1 − k2 z2 + (derivative of α2
        // along the estimated motion).
        let c: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(k2, z2[i]);
                let b = g.neg(z1[i]);
                let b = g.sub(b, t);
                g.add(b, dalpha2_along[i])
            })
            .collect();
        let u: Vec<Id> = (0..n)
            .map(|i| {
                let b = g.sub(c[i], v[i]);
                let b = g.add(b, actuator[i]);
                g.scale(arm.actuator_inertia[i], b)
            })
            .collect();
        // ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u + v (eq 24) with u of
        // eq 28 substituted: J⁻¹u + v = c + J⁻¹K(x1 − q1) + J⁻¹B x̂2, so
        // ṗ2 = c − l2 x̂2 exactly. Built in that form: the actuator terms
        // and v cancel by hand rather than in floating point (the
        // simplifier does not see through the scaled sum that is u).
        // `fjctrl::Controller::step` corrects ṗ2 by J⁻¹(u_applied − u) when
        // a torque limit clips u, which is the same eq 24 either way.
        let p2_dot: Vec<Id> = (0..n)
            .map(|i| {
                let t = g.mul(l2, x2_hat[i]);
                g.sub(c[i], t)
            })
            .collect();
        Law {
            n,
            dq1: arm.dq.clone(),
            arm: numeric,
            stiffness: arm.stiffness.clone(),
            actuator_inertia: arm.actuator_inertia.clone(),
            actuator_damping: arm.actuator_damping.clone(),
            k_inv,
            j_inv_k,
            j_inv_b,
            inputs,
            e1,
            r1_hat,
            v1,
            q1_dot_hat,
            alpha1,
            p1_dot,
            z1,
            rho1,
            alpha2,
            x2_hat,
            z2,
            v,
            rho2,
            u,
            p2_dot,
        }
    }

    /// The explicit partials of α1 (with respect to each argument of
    /// [`ALPHA1_PARTIAL_ARGS`]) and α2 ([`ALPHA2_PARTIAL_ARGS`]), each an
    /// n×n Jacobian. For diagnostics, bounds and checks; the control path
    /// never forms them.
    pub fn partials(&self, g: &mut Graph) -> Vec<Partial> {
        let lists: [(u8, &[Id], &[&'static str]); 2] = [
            (1, &self.alpha1, &ALPHA1_PARTIAL_ARGS),
            (2, &self.alpha2, &ALPHA2_PARTIAL_ARGS),
        ];
        let mut out = Vec::new();
        for (alpha, of, args) in lists {
            for &wrt in args {
                let syms = self.inputs.vector(wrt).expect("a law input").to_vec();
                out.push(Partial {
                    name: format!("dalpha{alpha}_d{wrt}"),
                    wrt,
                    alpha,
                    matrix: g.jacobian(of, &syms),
                });
            }
        }
        out
    }

    /// The law's named quantities, each a vector over the joints, by the
    /// names the emitted code gives them (`e1_0`, `r1_hat_1`, …).
    pub fn named(&self) -> [(&'static str, &[Id]); 15] {
        [
            ("e1", &self.e1),
            ("r1_hat", &self.r1_hat),
            ("v1", &self.v1),
            ("q1_dot_hat", &self.q1_dot_hat),
            ("alpha1", &self.alpha1),
            ("p1_dot", &self.p1_dot),
            ("z1", &self.z1),
            ("rho1", &self.rho1),
            ("alpha2", &self.alpha2),
            ("x2_hat", &self.x2_hat),
            ("z2", &self.z2),
            ("v", &self.v),
            ("rho2", &self.rho2),
            ("u", &self.u),
            ("p2_dot", &self.p2_dot),
        ]
    }
}
