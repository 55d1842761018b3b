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

use nalgebra::{Matrix3, Vector3};

use crate::model::chain::{Chain, Frame};
use crate::sym::{Graph, Id};

/// A 3-vector of graph nodes.
type V3 = [Id; 3];
/// A 3×3 matrix of graph nodes, row-major.
pub(super) type M3 = [[Id; 3]; 3];

/// The chain's forward kinematics on the graph, in the base frame.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Joint i's rotation axis (unit) in the base frame.
    pub axis: Vec<V3>,
    /// A point on joint i's axis, in the base frame.
    pub origin: Vec<V3>,
    /// Body i's frame orientation.
    pub rotation: Vec<M3>,
    /// Body i's frame origin.
    pub position: Vec<V3>,
    /// Body i's centre of mass.
    pub com: Vec<V3>,
}

fn mat_const(g: &mut Graph, m: &Matrix3<f64>) -> M3 {
    let mut out = [[g.num(0.0); 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, e) in row.iter_mut().enumerate() {
            *e = g.num(m[(r, c)]);
        }
    }
    out
}

/// `a · b` for a constant `a` and a symbolic `b`.
pub(super) fn mul_cm(g: &mut Graph, a: &Matrix3<f64>, b: &M3) -> M3 {
    let mut out = *b;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.scale(a[(r, k)], b[k][c])).collect();
            out[r][c] = g.sum(terms);
        }
    }
    out
}

/// `a · b` for a symbolic `a` and a constant `b`.
pub(super) fn mul_mc(g: &mut Graph, a: &M3, b: &Matrix3<f64>) -> M3 {
    let mut out = *a;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.scale(b[(k, c)], a[r][k])).collect();
            out[r][c] = g.sum(terms);
        }
    }
    out
}

fn mul_mm(g: &mut Graph, a: &M3, b: &M3) -> M3 {
    let mut out = *a;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.mul(a[r][k], b[k][c])).collect();
            out[r][c] = g.sum(terms);
        }
    }
    out
}

/// `a v` for a symbolic `a` and a constant `v`.
fn mul_mv_const(g: &mut Graph, a: &M3, v: &Vector3<f64>) -> V3 {
    let mut out = [a[0][0]; 3];
    for (r, o) in out.iter_mut().enumerate() {
        let terms: Vec<Id> = (0..3).map(|k| g.scale(v[k], a[r][k])).collect();
        *o = g.sum(terms);
    }
    out
}

fn add_v(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    [g.add(a[0], b[0]), g.add(a[1], b[1]), g.add(a[2], b[2])]
}

fn sub_v(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    [g.sub(a[0], b[0]), g.sub(a[1], b[1]), g.sub(a[2], b[2])]
}

fn cross(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    let c = |g: &mut Graph, i: usize, j: usize| {
        let x = g.mul(a[i], b[j]);
        let y = g.mul(a[j], b[i]);
        g.sub(x, y)
    };
    [c(g, 1, 2), c(g, 2, 0), c(g, 0, 1)]
}

fn dot(g: &mut Graph, a: &V3, b: &V3) -> Id {
    let t: Vec<Id> = (0..3).map(|k| g.mul(a[k], b[k])).collect();
    g.sum(t)
}

/// `Rot(u, q) = cos q (I − u uᵀ) + sin q [u]× + u uᵀ` for a constant unit `u`.
pub(super) fn axis_rotation(g: &mut Graph, u: &Vector3<f64>, q: Id) -> M3 {
    let c = g.cos(q);
    let s = g.sin(q);
    let uut = u * u.transpose();
    let cross = Matrix3::new(0.0, -u[2], u[1], u[2], 0.0, -u[0], -u[1], u[0], 0.0);
    let mut out = [[c; 3]; 3];
    for r in 0..3 {
        for k in 0..3 {
            let id = if r == k { 1.0 } else { 0.0 };
            let tc = g.scale(id - uut[(r, k)], c);
            let ts = g.scale(cross[(r, k)], s);
            let t0 = g.num(uut[(r, k)]);
            out[r][k] = g.sum([tc, ts, t0]);
        }
    }
    out
}

/// Builds the forward kinematics of `chain` on `g` for joint symbols `q`.
pub fn forward_kinematics(g: &mut Graph, chain: &Chain, q: &[Id]) -> Kinematics {
    let n = chain.joints.len();
    let mut k = Kinematics {
        axis: Vec::with_capacity(n),
        origin: Vec::with_capacity(n),
        rotation: Vec::with_capacity(n),
        position: Vec::with_capacity(n),
        com: Vec::with_capacity(n),
    };
    let base = Frame::identity();
    let mut rot = mat_const(g, &base.rotation);
    let zero = g.num(0.0);
    let mut pos: V3 = [zero; 3];
    for (i, j) in chain.joints.iter().enumerate() {
        // joint frame: previous body · pre
        let pre_t = mul_mv_const(g, &rot, &j.pre.translation);
        let origin = add_v(g, &pos, &pre_t);
        let joint_rot = mul_mc(g, &rot, &j.pre.rotation);
        let axis = mul_mv_const(g, &joint_rot, &j.axis);
        let r = axis_rotation(g, &j.axis, q[i]);
        let turned = mul_mm(g, &joint_rot, &r);
        // body frame: · post
        let post_t = mul_mv_const(g, &turned, &j.post.translation);
        let position = add_v(g, &origin, &post_t);
        let body_rot = mul_mc(g, &turned, &j.post.rotation);
        let com_off = mul_mv_const(g, &body_rot, &j.body.com);
        let com = add_v(g, &position, &com_off);
        k.axis.push(axis);
        k.origin.push(origin);
        k.rotation.push(body_rot);
        k.position.push(position);
        k.com.push(com);
        rot = body_rot;
        pos = position;
    }
    k
}

/// `M v` for a constant `M` and a symbolic `v`.
fn mul_const_v(g: &mut Graph, m: &Matrix3<f64>, v: &V3) -> V3 {
    let mut out = *v;
    for (r, o) in out.iter_mut().enumerate() {
        let t: Vec<Id> = (0..3).map(|k| g.scale(m[(r, k)], v[k])).collect();
        *o = g.sum(t);
    }
    out
}

/// `Rot(u, q)ᵀ v` for a constant unit `u`.
fn rot_t_v(g: &mut Graph, rot: &M3, v: &V3) -> V3 {
    let mut out = *v;
    for (r, o) in out.iter_mut().enumerate() {
        let t: Vec<Id> = (0..3).map(|k| g.mul(rot[k][r], v[k])).collect();
        *o = g.sum(t);
    }
    out
}

/// Expresses a direction (`point = false`) or a point given in body
/// `k − 1`'s frame in body `k`'s frame: the inverse of
/// `pre_k · Rot(u_k, q_k) · post_k`.
fn to_next_body(g: &mut Graph, chain: &Chain, rots: &[M3], k: usize, v: &V3, point: bool) -> V3 {
    let j = &chain.joints[k];
    let consts = |g: &mut Graph, t: &Vector3<f64>| [g.num(t[0]), g.num(t[1]), g.num(t[2])];
    // pre⁻¹
    let mut x = *v;
    if point {
        let t = consts(g, &j.pre.translation);
        x = sub_v(g, &x, &t);
    }
    x = mul_const_v(g, &j.pre.rotation.transpose(), &x);
    // Rot⁻¹
    x = rot_t_v(g, &rots[k], &x);
    // post⁻¹
    if point {
        let t = consts(g, &j.post.translation);
        x = sub_v(g, &x, &t);
    }
    mul_const_v(g, &j.post.rotation.transpose(), &x)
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
        let a = pr * jt.axis;
        let o = -(pr * jt.post.translation);
        let mut av = vec![[g.num(a[0]), g.num(a[1]), g.num(a[2])]];
        let mut ov = vec![[g.num(o[0]), g.num(o[1]), g.num(o[2])]];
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
        let com = [g.num(body.com[0]), g.num(body.com[1]), g.num(body.com[2])];
        let jv: Vec<V3> = (0..=i)
            .map(|j| {
                let r = sub_v(g, &com, &origin[j][i - j]);
                cross(g, &axis[j][i - j], &r)
            })
            .collect();
        let jw: Vec<V3> = (0..=i).map(|j| axis[j][i - j]).collect();
        let iw: Vec<V3> = jw
            .iter()
            .map(|w| mul_const_v(g, &body.inertia, w))
            .collect();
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
