//! The paper's control law on the graph, in the order of
//! `docs/control-law.md` (eqs 9–11, 19, 21, 23–24, 28 and the v after 29).
//!
//! Every quantity is a graph node, a function of the law's inputs: link and
//! actuator positions `q1`, `x1`, observer states `p1`, `p2`, the reference
//! `q1d … q1d⁽⁴⁾`, and the gains, which stay symbols so that they remain
//! tunable at run time. Each gain is a positive diagonal matrix, one
//! symbol per joint (`kd_0`, `kd_1`, …; the paper's scalar gains are the
//! case of equal entries), so every gain product below is element-wise.
//! Physical parameters are folded in as constants.

use fjcore::{ControlOutput, Gains, LawInputs};

use crate::dynamics::{Arm, NumericArm};
use crate::model::Formulation;
use crate::sym::{Graph, Id};

pub use fjcore::{ALPHA1_PARTIAL_ARGS, ALPHA2_PARTIAL_ARGS, GAIN_NAMES, INPUT_NAMES, OUTPUT_NAMES};
pub use symbols::SymbolRef;

mod symbols;

/// The law's input symbols: one vector per input of [`LawInputs`], symbol
/// `{name}_{i}` for joint i (`q1_0`, `q1d_dot_1`, …).
pub type Inputs = LawInputs<Vec<Id>>;

/// The control law of one arm, every quantity a vector of graph nodes.
#[derive(Clone, Debug)]
pub struct Law {
    /// Joints.
    pub n: usize,
    /// Input symbols.
    pub inputs: Inputs,
    /// The gains' symbols, one per joint (`lambda1_0`, `kd_1`, …):
    /// run-time parameters.
    pub gains: Gains<Vec<Id>>,
    /// Link velocity symbols used by `coriolis` (not a controller input).
    pub dq1: Vec<Id>,
    /// What each symbol of the graph stands for, by symbol index (as
    /// [`Law::symbol_ref`] reads it).
    pub symbols: Vec<Option<SymbolRef>>,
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

/// The seeds of a derivative along a motion of the law's arguments: the
/// reference along its own derivatives (`q1d ← q̇1d`, …, up to
/// `q1d⁽ᵏ⁾ ← q1d⁽ᵏ⁺¹⁾` with k = `orders`: 3 for α1's arguments, 4 for
/// α2's), p1 along `p1_rate`, q1 along `q1_rate`.
fn motion(x: &Inputs, orders: usize, p1_rate: &[Id], q1_rate: &[Id]) -> Vec<(Id, Id)> {
    let reference = [&x.q1d, &x.q1d_dot, &x.q1d_ddot, &x.q1d_d3, &x.q1d_d4];
    let mut pairs: Vec<(&[Id], &[Id])> = reference
        .windows(2)
        .take(orders)
        .map(|w| (w[0].as_slice(), w[1].as_slice()))
        .collect();
    pairs.push((&x.p1, p1_rate));
    pairs.push((&x.q1, q1_rate));
    seeds(&pairs)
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
        };
        let gains = Gains::from_array(GAIN_NAMES.map(|name| vec_syms(g, name, n)));
        let Gains {
            lambda1,
            kd,
            l1,
            k1,
            k2,
            l2,
        } = &gains;
        let x = &inputs;
        let k_inv: Vec<f64> = arm.stiffness.iter().map(|k| 1.0 / k).collect();
        let j_inv: Vec<f64> = arm.actuator_inertia.iter().map(|j| 1.0 / j).collect();
        let j_inv_k: Vec<f64> = (0..n).map(|i| j_inv[i] * arm.stiffness[i]).collect();
        let j_inv_b: Vec<f64> = (0..n).map(|i| j_inv[i] * arm.actuator_damping[i]).collect();

        // The link side: filtered-error observer and α1.
        let e1 = g.vsub(&x.q1, &x.q1d); // e1 = q1 − q1d
        let l1_e1 = g.vmul(l1, &e1);
        let r1_hat = g.vadd(&x.p1, &l1_e1); // r̂1 = p1 + l1 e1 (10)
        let lambda1_e1 = g.vmul(lambda1, &e1);
        let v1 = g.vsub(&x.q1d_dot, &lambda1_e1); // v1 = q̇1d − λ1 e1
        let q1_dot_hat = g.vadd(&r1_hat, &v1); // q̂̇1 = r̂1 + v1
        // a = q̈1d − λ1 r̂1 + λ1² e1 (9, correction 1), built as
        // q̈1d − λ1 (r̂1 − λ1 e1): that is v1's derivative along the estimated
        // motion (ė1 = r̂1 − λ1 e1, below), so α1 and its sweeps share one
        // node where two equal sums would both be computed.
        let de_est = g.vsub(&r1_hat, &lambda1_e1);
        let lambda1_de = g.vmul(lambda1, &de_est);
        let dv_est = g.vsub(&x.q1d_ddot, &lambda1_de);
        let a = &dv_est;
        // D(q1) a + C(q1, q̂̇1) v1 + g(q1)
        let dynamics: Vec<Id> = match (&arm.chain, arm.formulation) {
            (Some(chain), Formulation::Recursive) => {
                // One Newton–Euler pass carrying both velocity sets.
                crate::dynamics::recursive::inverse_dynamics(g, chain, &x.q1, a, &q1_dot_hat, &v1)
            }
            _ => {
                // C(q1, q̂̇1): the velocity symbols substituted by the estimate.
                let c_flat: Vec<Id> = numeric.coriolis.iter().flatten().copied().collect();
                let map = arm
                    .dq
                    .iter()
                    .copied()
                    .zip(q1_dot_hat.iter().copied())
                    .collect();
                let c_hat: Vec<Vec<Id>> = g
                    .substitute(&c_flat, &map)
                    .chunks(n.max(1))
                    .map(<[Id]>::to_vec)
                    .collect();
                let d_a = g.matvec(&numeric.inertia, a);
                let c_v1 = g.matvec(&c_hat, &v1);
                g.vsum(&[&d_a, &c_v1, &numeric.gravity])
            }
        };
        let kd_r1 = g.vmul(kd, &r1_hat);
        let bracket = g.vsub(&dynamics, &kd_r1);
        let k_inv_bracket = g.vscale(&k_inv, &bracket);
        let alpha1 = g.vadd(&x.q1, &k_inv_bracket); // α1 = q1 + K⁻¹[…] (9)
        // ṗ1 = −l1 r̂1 + l1 λ1 e1 (11), built as −l1 (r̂1 − λ1 e1) = −l1 ė1
        // with ė1 along the estimated motion (below).
        let l1_de = g.vmul(l1, &de_est);
        let p1_dot = g.vneg(&l1_de);
        let l1_r1 = g.vmul(l1, &r1_hat);
        let z1 = g.vsub(&x.x1, &alpha1); // z1 = x1 − α1

        // Tangents of e1, r̂1, v1, q̂̇1 along the two kinds of direction the
        // law differentiates in (exact; the simplifier alone would leave
        // their cancellations as sums of products):
        // * ρ1, ρ2 (q1 ← v1, p1 ← ṗ1, the reference one derivative up):
        //   ė1 = v1 − q̇1d = −λ1 e1, r̂1' = ṗ1 − l1 λ1 e1 = −l1 r̂1,
        //   v1' = q̈1d + λ1² e1, q̂̇1' = r̂1' + v1';
        // * along the estimated motion (q1 ← q̂̇1 = r̂1 + v1, the rest as
        //   above): ė1 = r̂1 − λ1 e1, r̂1' = ṗ1 + l1 ė1 = 0 (eqs 10–11),
        //   v1' = q̂̇1' = q̈1d − λ1 ė1.
        let lambda1_sq = g.vmul(lambda1, lambda1);
        let de_rho = g.vneg(&lambda1_e1);
        let dr_rho = g.vneg(&l1_r1);
        let lambda1_sq_e1 = g.vmul(&lambda1_sq, &e1);
        let dv_rho = g.vadd(&x.q1d_ddot, &lambda1_sq_e1);
        let dq_rho = g.vadd(&dr_rho, &dv_rho);
        let zero = g.num(0.0);
        let known_rho = seeds(&[
            (&e1, &de_rho),
            (&r1_hat, &dr_rho),
            (&v1, &dv_rho),
            (&q1_dot_hat, &dq_rho),
        ]);
        let known_est = seeds(&[
            (&e1, &de_est),
            (&r1_hat, &vec![zero; n]),
            (&v1, &dv_est),
            (&q1_dot_hat, &dv_est),
        ]);

        // ρ1 = ∂α1/∂q1 v1 + ∂α1/∂q1d q̇1d + ∂α1/∂q̇1d q̈1d + ∂α1/∂q̈1d q1d⁽³⁾
        //      + ∂α1/∂p1 ṗ1 (19)
        let s = motion(x, 3, &p1_dot, &v1);
        let rho1 = g.jvp_known(&alpha1, &s, &known_rho);
        // ∂α1/∂q1 r̂1 + ρ1: the same derivative along q̂̇1 = r̂1 + v1, one sweep.
        // Along the estimated motion ṗ1 = −l1 ė1 exactly (r̂1' = ṗ1 + l1 ė1
        // = 0, eqs 10–11). ṗ1 is built in that form rather than as eq 11's
        // sum, which lets the sweeps cancel r̂1's tangent wherever
        // r̂1 = p1 + l1 e1 was flattened into a larger sum (q̂̇1 + q̂̇1',
        // r̂1 − λ1 e1, …), where the known tangent of the r̂1 node cannot reach.
        let s = motion(x, 3, &p1_dot, &q1_dot_hat);
        let dalpha1_along = g.jvp_known(&alpha1, &s, &known_est);
        let k1_z1 = g.vmul(k1, &z1);
        let alpha2 = {
            // α2 = −r̂1 − k1 z1 + ∂α1/∂q1 r̂1 + ρ1 (21)
            let minus_r1 = g.vneg(&r1_hat);
            let s = g.vsub(&minus_r1, &k1_z1);
            g.vadd(&s, &dalpha1_along)
        };

        // The actuator side: observer, α2's derivatives, u.
        let l2_x1 = g.vmul(l2, &x.x1);
        let x2_hat = g.vadd(&x.p2, &l2_x1); // x̂2 = p2 + l2 x1 (23)
        let z2 = g.vsub(&x2_hat, &alpha2); // z2 = x̂2 − α2
        // ∂α2/∂x1 z2, by a directional derivative (it simplifies to −k1 z2).
        let dalpha2_dx1_z2 = g.jvp(&alpha2, &seeds(&[(&x.x1, &z2)]));
        let l2_z2 = g.vmul(l2, &z2);
        let v = {
            // v = z1 − ∂α2/∂x1 z2 + l2 z2 (after 29)
            let s = g.vsub(&z1, &dalpha2_dx1_z2);
            g.vadd(&s, &l2_z2)
        };
        let x1_q1 = g.vsub(&x.x1, &x.q1);
        let jk = g.vscale(&j_inv_k, &x1_q1);
        let jb = g.vscale(&j_inv_b, &x2_hat);
        let actuator = g.vadd(&jk, &jb); // J⁻¹K(x1 − q1) + J⁻¹B x̂2
        // ρ2 = actuator − v + ∂α2/∂q1 v1 + ∂α2/∂q1d q̇1d + ∂α2/∂q̇1d q̈1d
        //      + ∂α2/∂q̈1d q1d⁽³⁾ + ∂α2/∂q1d⁽³⁾ q1d⁽⁴⁾ + ∂α2/∂p1 ṗ1 (after 27)
        let s = motion(x, 4, &p1_dot, &v1);
        let rho2_deriv = g.jvp_known(&alpha2, &s, &known_rho);
        let rho2 = {
            let s = g.vsub(&actuator, &v);
            g.vadd(&s, &rho2_deriv)
        };
        // ∂α2/∂q1 r̂1 + ∂α2/∂x1 x̂2 + ρ2 = actuator − v + (derivative of α2
        // along q̂̇1, x̂2 and the reference): one sweep.
        let mut s = motion(x, 4, &p1_dot, &q1_dot_hat);
        s.extend(seeds(&[(&x.x1, &x2_hat)]));
        let dalpha2_along = g.jvp_known(&alpha2, &s, &known_est);
        // u = J[−z1 − k2 z2 + ∂α2/∂q1 r̂1 + ∂α2/∂x1 x̂2 + ρ2] (28), written
        // as J[c − v + actuator] with c = −z1 − k2 z2 + (derivative of α2
        // along the estimated motion).
        let k2_z2 = g.vmul(k2, &z2);
        let c = {
            let minus_z1 = g.vneg(&z1);
            let s = g.vsub(&minus_z1, &k2_z2);
            g.vadd(&s, &dalpha2_along)
        };
        let u = {
            let s = g.vsub(&c, &v);
            let s = g.vadd(&s, &actuator);
            g.vscale(&arm.actuator_inertia, &s)
        };
        // ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u + v (24) with u of
        // (28) substituted: J⁻¹u + v = c + J⁻¹K(x1 − q1) + J⁻¹B x̂2, so
        // ṗ2 = c − l2 x̂2 exactly. Built in that form: the actuator terms
        // and v cancel by hand rather than in floating point (the
        // simplifier does not see through the scaled sum that is u).
        // `fjctrl::Controller::step` corrects ṗ2 by J⁻¹(u_applied − u) when
        // a torque limit clips u, which is the same eq 24 either way.
        let l2_x2 = g.vmul(l2, &x2_hat);
        let p2_dot = g.vsub(&c, &l2_x2);
        Law {
            n,
            symbols: symbols::symbol_refs(g, &inputs, &gains, &arm.dq),
            dq1: arm.dq.clone(),
            arm: numeric,
            stiffness: arm.stiffness.clone(),
            actuator_inertia: arm.actuator_inertia.clone(),
            actuator_damping: arm.actuator_damping.clone(),
            k_inv,
            j_inv_k,
            j_inv_b,
            inputs,
            gains,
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
                let syms = self.inputs.get(wrt).expect("a law input").clone();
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

    /// What symbol `s` of the law's graph stands for: an input, a gain or
    /// a link velocity, by vector and joint; `None` for any other symbol.
    pub fn symbol_ref(&self, s: u32) -> Option<SymbolRef> {
        self.symbols.get(s as usize).copied().flatten()
    }

    /// The law's outputs u, ṗ1, ṗ2, v ([`fjcore::ControlOutput`]).
    pub fn outputs(&self) -> ControlOutput<&[Id]> {
        ControlOutput {
            u: &self.u,
            p1_dot: &self.p1_dot,
            p2_dot: &self.p2_dot,
            v: &self.v,
        }
    }

    /// The law's outputs flat, in [`fjcore::OUTPUT_NAMES`] order: the
    /// outputs of the control path.
    pub fn control_outputs(&self) -> Vec<Id> {
        self.outputs()
            .fields()
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .collect()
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
