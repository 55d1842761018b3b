//! Frames of a chain on the graph: 3-vectors and 3×3 matrices of graph
//! nodes (nalgebra's `Vector3<Id>` and `Matrix3<Id>`, so the symbolic
//! and the numeric algebra of the chain share their types), the products
//! the chain dynamics need, with a constant operand where one is known, a
//! joint's rotation `Rot(u, q)`, and the chain's forward kinematics.
//!
//! Every product adds its terms in index order, so a chain always builds
//! the same graph.

use nalgebra::{Matrix3, Vector3};

use crate::model::chain::{Chain, Frame};
use crate::sym::{Graph, Id};

/// A 3-vector of graph nodes.
pub type V3 = Vector3<Id>;
/// A 3×3 matrix of graph nodes.
pub type M3 = Matrix3<Id>;

/// The constants `v` on the graph.
pub fn konst(g: &mut Graph, v: &Vector3<f64>) -> V3 {
    Vector3::new(g.num(v[0]), g.num(v[1]), g.num(v[2]))
}

/// The constant matrix `m` on the graph.
fn konst_m(g: &mut Graph, m: &Matrix3<f64>, fill: Id) -> M3 {
    let mut out = Matrix3::from_element(fill);
    for r in 0..3 {
        for c in 0..3 {
            out[(r, c)] = g.num(m[(r, c)]);
        }
    }
    out
}

/// `a + b`.
pub fn add(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    Vector3::new(g.add(a[0], b[0]), g.add(a[1], b[1]), g.add(a[2], b[2]))
}

/// `a − b`.
pub fn sub(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    Vector3::new(g.sub(a[0], b[0]), g.sub(a[1], b[1]), g.sub(a[2], b[2]))
}

/// `c a` for a constant `c`.
pub fn scale(g: &mut Graph, c: f64, a: &V3) -> V3 {
    Vector3::new(g.scale(c, a[0]), g.scale(c, a[1]), g.scale(c, a[2]))
}

/// `s a` for a node `s`.
pub fn mul_s(g: &mut Graph, s: Id, a: &V3) -> V3 {
    Vector3::new(g.mul(s, a[0]), g.mul(s, a[1]), g.mul(s, a[2]))
}

/// `a × b`.
pub fn cross(g: &mut Graph, a: &V3, b: &V3) -> V3 {
    let mut c = |i: usize, j: usize| {
        let x = g.mul(a[i], b[j]);
        let y = g.mul(a[j], b[i]);
        g.sub(x, y)
    };
    Vector3::new(c(1, 2), c(2, 0), c(0, 1))
}

/// `a · b`.
pub fn dot(g: &mut Graph, a: &V3, b: &V3) -> Id {
    let t: Vec<Id> = (0..3).map(|k| g.mul(a[k], b[k])).collect();
    g.sum(t)
}

/// `M v`.
pub fn mv(g: &mut Graph, m: &M3, v: &V3) -> V3 {
    let mut out = *v;
    for r in 0..3 {
        let t: Vec<Id> = (0..3).map(|k| g.mul(m[(r, k)], v[k])).collect();
        out[r] = g.sum(t);
    }
    out
}

/// `Mᵀ v`.
pub fn mtv(g: &mut Graph, m: &M3, v: &V3) -> V3 {
    let mut out = *v;
    for r in 0..3 {
        let t: Vec<Id> = (0..3).map(|k| g.mul(m[(k, r)], v[k])).collect();
        out[r] = g.sum(t);
    }
    out
}

/// `M v` for a constant `M`.
pub fn cmv(g: &mut Graph, m: &Matrix3<f64>, v: &V3) -> V3 {
    let mut out = *v;
    for r in 0..3 {
        let t: Vec<Id> = (0..3).map(|k| g.scale(m[(r, k)], v[k])).collect();
        out[r] = g.sum(t);
    }
    out
}

/// `M v` for a constant `v`.
fn mcv(g: &mut Graph, m: &M3, v: &Vector3<f64>) -> V3 {
    let mut out = Vector3::from_element(m[(0, 0)]);
    for r in 0..3 {
        let t: Vec<Id> = (0..3).map(|k| g.scale(v[k], m[(r, k)])).collect();
        out[r] = g.sum(t);
    }
    out
}

/// `a b` for a constant `a`.
pub fn cm(g: &mut Graph, a: &Matrix3<f64>, b: &M3) -> M3 {
    let mut out = *b;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.scale(a[(r, k)], b[(k, c)])).collect();
            out[(r, c)] = g.sum(terms);
        }
    }
    out
}

/// `a b` for a constant `b`.
pub fn mc(g: &mut Graph, a: &M3, b: &Matrix3<f64>) -> M3 {
    let mut out = *a;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.scale(b[(k, c)], a[(r, k)])).collect();
            out[(r, c)] = g.sum(terms);
        }
    }
    out
}

/// `a b`.
fn mm(g: &mut Graph, a: &M3, b: &M3) -> M3 {
    let mut out = *a;
    for r in 0..3 {
        for c in 0..3 {
            let terms: Vec<Id> = (0..3).map(|k| g.mul(a[(r, k)], b[(k, c)])).collect();
            out[(r, c)] = g.sum(terms);
        }
    }
    out
}

/// `Rot(u, q) = cos q (I − u uᵀ) + sin q [u]× + u uᵀ` for a constant unit `u`.
pub fn axis_rotation(g: &mut Graph, u: &Vector3<f64>, q: Id) -> M3 {
    let c = g.cos(q);
    let s = g.sin(q);
    let uut = u * u.transpose();
    let cross = Matrix3::new(0.0, -u[2], u[1], u[2], 0.0, -u[0], -u[1], u[0], 0.0);
    let mut out = Matrix3::from_element(c);
    for r in 0..3 {
        for k in 0..3 {
            let id = if r == k { 1.0 } else { 0.0 };
            let tc = g.scale(id - uut[(r, k)], c);
            let ts = g.scale(cross[(r, k)], s);
            let t0 = g.num(uut[(r, k)]);
            out[(r, k)] = g.sum([tc, ts, t0]);
        }
    }
    out
}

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
    let zero = g.num(0.0);
    let mut rot = konst_m(g, &base.rotation, zero);
    let mut pos: V3 = Vector3::from_element(zero);
    for (i, j) in chain.joints.iter().enumerate() {
        // joint frame: previous body · pre
        let pre_t = mcv(g, &rot, &j.pre.translation);
        let origin = add(g, &pos, &pre_t);
        let joint_rot = mc(g, &rot, &j.pre.rotation);
        let axis = mcv(g, &joint_rot, &j.axis);
        let r = axis_rotation(g, &j.axis, q[i]);
        let turned = mm(g, &joint_rot, &r);
        // body frame: · post
        let post_t = mcv(g, &turned, &j.post.translation);
        let position = add(g, &origin, &post_t);
        let body_rot = mc(g, &turned, &j.post.rotation);
        let com_off = mcv(g, &body_rot, &j.body.com);
        let com = add(g, &position, &com_off);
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
