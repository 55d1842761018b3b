//! D(q) and g(q) of a serial chain ([`Chain`]) on the graph, from the
//! kinetic and potential energy:
//!
//! `T = ½ q̇ᵀ D(q) q̇` with `D = Σ_i m_i J_{v,i}ᵀ J_{v,i} + J_{ω,i}ᵀ R_i I_i R_iᵀ J_{ω,i}`
//! (the body Jacobians of each link's centre of mass, Spong–Hutchinson–
//! Vidyasagar ch. 7), and `g = ∂V/∂q` with `V = −Σ_i m_i g₀ · c_i(q)`.
//!
//! The forward kinematics are built once; sin and cos of each joint angle
//! are one node each, and every rotation matrix, axis and centre of mass is
//! shared by all the entries that use it.

use nalgebra::Vector3;

use super::frames::{self, M3, V3, axis_rotation, cmv, cross, dot, forward_kinematics, konst, mtv};
use crate::model::chain::Chain;
use crate::sym::{Graph, Id};

/// Expresses a direction (`point = false`) or a point given in body
/// `k − 1`'s frame in body `k`'s frame: the inverse of
/// `pre_k · Rot(u_k, q_k) · post_k`.
fn to_next_body(g: &mut Graph, chain: &Chain, rots: &[M3], k: usize, v: &V3, point: bool) -> V3 {
    let j = &chain.joints[k];
    // pre⁻¹
    let mut x = *v;
    if point {
        let t = konst(g, &j.pre.translation);
        x = frames::sub(g, &x, &t);
    }
    x = cmv(g, &j.pre.rotation.transpose(), &x);
    // Rot⁻¹
    x = mtv(g, &rots[k], &x);
    // post⁻¹
    if point {
        let t = konst(g, &j.post.translation);
        x = frames::sub(g, &x, &t);
    }
    cmv(g, &j.post.rotation.transpose(), &x)
}

/// D(q) (n×n, symmetric by construction) and g(q) of `chain`.
///
/// D is assembled from each body's Jacobian expressed in that body's own
/// frame (`J_{v,i}` columns `z_j × (c_i − o_j)`, `J_{ω,i}` columns `z_j`, all
/// in frame i), so an entry depends only on the joints between the bodies
/// involved, as it must (D never depends on q1, for instance), and the
/// graph carries no products of sines and cosines that only a trigonometric
/// identity could cancel.
#[allow(clippy::needless_range_loop)] // matrix indices read best as indices
pub fn chain_dynamics(g: &mut Graph, chain: &Chain, q: &[Id]) -> (Vec<Vec<Id>>, Vec<Id>) {
    let n = chain.joints.len();
    let rots: Vec<M3> = chain
        .joints
        .iter()
        .zip(q)
        .map(|(j, &qi)| axis_rotation(g, &j.axis, qi))
        .collect();
    // axis[j][i], origin[j][i]: joint j's axis and a point on it, in body i's
    // frame (i ≥ j).
    let mut axis: Vec<Vec<V3>> = Vec::with_capacity(n);
    let mut origin: Vec<Vec<V3>> = Vec::with_capacity(n);
    for j in 0..n {
        let jt = &chain.joints[j];
        let pr = jt.post.rotation.transpose();
        let a: Vector3<f64> = pr * jt.axis;
        let o: Vector3<f64> = -(pr * jt.post.translation);
        let mut av = vec![konst(g, &a)];
        let mut ov = vec![konst(g, &o)];
        for i in j + 1..n {
            let prev_a = *av.last().expect("nonempty");
            let prev_o = *ov.last().expect("nonempty");
            av.push(to_next_body(g, chain, &rots, i, &prev_a, false));
            ov.push(to_next_body(g, chain, &rots, i, &prev_o, true));
        }
        axis.push(av);
        origin.push(ov);
    }
    // terms[r][c]: the summands of D_rc, r ≤ c
    let mut terms: Vec<Vec<Vec<Id>>> = vec![vec![Vec::new(); n]; n];
    for i in 0..n {
        let body = &chain.joints[i].body;
        let com = konst(g, &body.com);
        let jv: Vec<V3> = (0..=i)
            .map(|j| {
                let r = frames::sub(g, &com, &origin[j][i - j]);
                cross(g, &axis[j][i - j], &r)
            })
            .collect();
        let jw: Vec<V3> = (0..=i).map(|j| axis[j][i - j]).collect();
        let iw: Vec<V3> = jw.iter().map(|w| cmv(g, &body.inertia, w)).collect();
        for r in 0..=i {
            for c in r..=i {
                let lin = dot(g, &jv[r], &jv[c]);
                let lin = g.scale(body.mass, lin);
                let ang = dot(g, &jw[r], &iw[c]);
                terms[r][c].push(lin);
                terms[r][c].push(ang);
            }
        }
    }
    let zero = g.num(0.0);
    let mut d = vec![vec![zero; n]; n];
    for r in 0..n {
        for c in r..n {
            let s = g.sum(std::mem::take(&mut terms[r][c]));
            d[r][c] = s;
            d[c][r] = s;
        }
    }
    let k = forward_kinematics(g, chain, q);
    // V = −Σ m_i g₀ · c_i; g(q) = ∂V/∂q.
    let g0 = chain.gravity;
    let mut v_terms = Vec::with_capacity(3 * n);
    for i in 0..n {
        let m = chain.joints[i].body.mass;
        for a in 0..3 {
            v_terms.push(g.scale(-m * g0[a], k.com[i][a]));
        }
    }
    let v = g.sum(v_terms);
    let gravity = g.gradient(v, q);
    (d, gravity)
}
