//! `D(q) a + C(q, v) w + g(q)` on the graph by the recursive Newton–Euler
//! algorithm (spatial form, Featherstone 2008, ch. 5), for chain models.
//!
//! The control law needs this combination in α1 (eq 9) with `v = q̂̇1` and
//! `w = v1`, and differentiates it twice more. Built from the expanded
//! Lagrangian (D and the Christoffel C as matrices), it costs O(n³) terms
//! before differentiation; the recursion costs O(n).
//!
//! RNEA gives `D q̈ + h(q, q̇) + g` with `h(q, q̇) = C(q, q̇) q̇`, a quadratic
//! form in q̇. The Christoffel C is the symmetric bilinear form of h
//! (`C(q, v) w = Σ_ij Γ_kij v_i w_j` with Γ_kij = Γ_kji, Property P3), so
//! `C(q, v) w = ½[h(v + w) − h(v) − h(w)]`. In RNEA q̇ enters the body
//! velocities linearly and the rest only through two products of
//! velocities per body, the velocity-product acceleration `v_i ×m S_i q̇_i`
//! and the force `v_i ×* I_i v_i`; everything after them is linear. So
//! [`inverse_dynamics`] carries both velocity sets through the bodies and
//! replaces each product by its symmetric bilinear form,
//! `x × y → ½(x_v × y_w + x_w × y_v)`: one pass gives `D a + C(q, v) w + g`
//! exactly. [`inverse_dynamics_polarised`] gives the same by polarisation,
//! `C(q, v) w = ¼[h(v + w) − h(v − w)]`, in two passes (kept as an
//! independent construction to check the one-pass form against).

use nalgebra::{Matrix3, Vector3};

use super::frames::{
    self, M3, V3, add, axis_rotation, cm, cmv, cross, konst, mtv, mul_s, mv, scale,
};
use crate::model::chain::{Chain, Frame, Inertial};
use crate::sym::{Graph, Id};

/// A spatial motion or force vector: angular part, linear part.
#[derive(Clone, Copy)]
struct Sv {
    ang: V3,
    lin: V3,
}

fn sv_add(g: &mut Graph, a: &Sv, b: &Sv) -> Sv {
    Sv {
        ang: add(g, &a.ang, &b.ang),
        lin: add(g, &a.lin, &b.lin),
    }
}

/// The motion transform from body i−1 to body i: body i has orientation
/// `rot` (Eᵀ) and origin `r` in body i−1's frame.
struct Xform {
    rot: M3,
    r: V3,
}

impl Xform {
    /// `X m`: `(Eω, E(v − r × ω))`.
    fn motion(&self, g: &mut Graph, m: &Sv) -> Sv {
        let ang = mtv(g, &self.rot, &m.ang);
        let rw = cross(g, &self.r, &m.ang);
        let d = frames::sub(g, &m.lin, &rw);
        let lin = mtv(g, &self.rot, &d);
        Sv { ang, lin }
    }
    /// `Xᵀ f`: `(Eᵀn + r × Eᵀf, Eᵀf)`.
    fn force_back(&self, g: &mut Graph, f: &Sv) -> Sv {
        let lin = mv(g, &self.rot, &f.lin);
        let n = mv(g, &self.rot, &f.ang);
        let rf = cross(g, &self.r, &lin);
        let ang = add(g, &n, &rf);
        Sv { ang, lin }
    }
}

/// `v ×m u`.
fn crm(g: &mut Graph, v: &Sv, u: &Sv) -> Sv {
    let ang = cross(g, &v.ang, &u.ang);
    let a = cross(g, &v.ang, &u.lin);
    let b = cross(g, &v.lin, &u.ang);
    Sv {
        ang,
        lin: add(g, &a, &b),
    }
}

/// `v ×* f`.
fn crf(g: &mut Graph, v: &Sv, f: &Sv) -> Sv {
    let a = cross(g, &v.ang, &f.ang);
    let b = cross(g, &v.lin, &f.lin);
    Sv {
        ang: add(g, &a, &b),
        lin: cross(g, &v.ang, &f.lin),
    }
}

/// Spatial inertia times a motion vector: with the centre-of-mass
/// velocity `vc = v + ω × c`, `I (ω, v) = (I_c ω + m c × vc, m vc)`.
fn inertia_times(g: &mut Graph, mass: f64, com: &V3, ic: &Matrix3<f64>, m: &Sv) -> Sv {
    let wc = cross(g, &m.ang, com);
    let vc = add(g, &m.lin, &wc);
    let icw = cmv(g, ic, &m.ang);
    let cvc = cross(g, com, &vc);
    let cvc = scale(g, mass, &cvc);
    Sv {
        ang: add(g, &icw, &cvc),
        lin: scale(g, mass, &vc),
    }
}

/// One RNEA pass: `D q̈ + h(q, q̇) + [g]` (gravity only if `gravity`).
/// `qdd = None` means q̈ = 0.
#[allow(clippy::too_many_arguments)]
fn pass(
    g: &mut Graph,
    chain: &Chain,
    xs: &[Xform],
    axes: &[Sv],
    bodies: &[Inertial],
    qd: &[Id],
    qdd: Option<&[Id]>,
    gravity: bool,
) -> Vec<Id> {
    let n = xs.len();
    let zero = g.num(0.0);
    let z3 = Vector3::from_element(zero);
    let mut v = Sv { ang: z3, lin: z3 };
    let g0 = if gravity {
        -chain.gravity
    } else {
        Vector3::zeros()
    };
    let mut a = Sv {
        ang: z3,
        lin: konst(g, &g0),
    };
    let mut f: Vec<Sv> = Vec::with_capacity(n);
    for i in 0..n {
        let s = axes[i];
        let vj = Sv {
            ang: mul_s(g, qd[i], &s.ang),
            lin: mul_s(g, qd[i], &s.lin),
        };
        let xv = xs[i].motion(g, &v);
        v = sv_add(g, &xv, &vj);
        let xa = xs[i].motion(g, &a);
        let cor = crm(g, &v, &vj);
        a = sv_add(g, &xa, &cor);
        if let Some(qdd) = qdd {
            let sa = Sv {
                ang: mul_s(g, qdd[i], &s.ang),
                lin: mul_s(g, qdd[i], &s.lin),
            };
            a = sv_add(g, &a, &sa);
        }
        let body = &bodies[i];
        let com = konst(g, &body.com);
        let ia = inertia_times(g, body.mass, &com, &body.inertia, &a);
        let iv = inertia_times(g, body.mass, &com, &body.inertia, &v);
        let vf = crf(g, &v, &iv);
        f.push(sv_add(g, &ia, &vf));
    }
    backward(g, xs, axes, f)
}

/// A constant rotation that takes z to the unit vector `u`: a signed
/// permutation (exact) when `u` is a coordinate axis, otherwise any
/// orthonormal frame whose third column is `u`.
fn z_to(u: &Vector3<f64>) -> Matrix3<f64> {
    let unit = |k: usize| {
        u.iter()
            .enumerate()
            .all(|(j, &x)| (j == k) == (x.abs() == 1.0))
    };
    if unit(2) {
        let s = u[2];
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, s);
    }
    if unit(0) {
        let s = u[0];
        return Matrix3::new(0.0, 0.0, s, 1.0, 0.0, 0.0, 0.0, s, 0.0);
    }
    if unit(1) {
        let s = u[1];
        return Matrix3::new(0.0, s, 0.0, 0.0, 0.0, s, 1.0, 0.0, 0.0);
    }
    let k = (0..3)
        .min_by(|&i, &j| u[i].abs().total_cmp(&u[j].abs()))
        .unwrap_or(0);
    let x = Vector3::ith(k, 1.0).cross(u).normalize();
    let y = u.cross(&x);
    Matrix3::from_columns(&[x, y, *u])
}

/// Per joint: the motion transform from the previous body and the joint's
/// motion subspace in its body's frame (constants).
///
/// The pass does not use the chain's body frames but *joint frames*: body
/// i's frame is placed on its joint axis, turned so that the axis is z,
/// just after the joint's rotation (`G_i = F_{i−1} · pre_i · R_i · Rz(q_i)`
/// with `R_i` taking z to the axis). The transform between neighbours is
/// then a constant one followed by `Rz(q_i)`, the origin offset is
/// constant, the motion subspace is `(e_z, 0)` and the joint torque is the
/// z component of the body's moment, which saves products in every
/// transform of the pass (for a standard-DH table the body frames put a
/// joint-dependent offset `(a cos q, a sin q, d)` into each). Each body's
/// inertial data is moved into its joint frame once, numerically.
fn joint_terms(g: &mut Graph, chain: &Chain, q: &[Id]) -> (Vec<Xform>, Vec<Sv>, Vec<Inertial>) {
    let n = chain.joints.len();
    let mut xs = Vec::with_capacity(n);
    let mut axes = Vec::with_capacity(n);
    let mut bodies = Vec::with_capacity(n);
    // From the previous joint frame to the previous body frame.
    let mut to_prev_body = Frame::identity();
    let zero = g.num(0.0);
    let one = g.num(1.0);
    for (j, &qi) in chain.joints.iter().zip(q) {
        let norm = j.axis.norm();
        let u = if norm > 0.0 {
            j.axis / norm
        } else {
            Vector3::z()
        };
        let r_axis = z_to(&u);
        let turn = Frame {
            rotation: r_axis,
            translation: Vector3::zeros(),
        };
        let fixed = to_prev_body.then(&j.pre).then(&turn);
        let unturn = Frame {
            rotation: r_axis.transpose(),
            translation: Vector3::zeros(),
        };
        let to_body = unturn.then(&j.post);
        bodies.push(j.body.transformed(&to_body));
        to_prev_body = to_body;
        let rz = axis_rotation(g, &Vector3::z(), qi);
        xs.push(Xform {
            rot: cm(g, &fixed.rotation, &rz),
            r: konst(g, &fixed.translation),
        });
        axes.push(Sv {
            ang: Vector3::new(zero, zero, one),
            lin: Vector3::from_element(zero),
        });
    }
    (xs, axes, bodies)
}

/// `s q` for a joint's motion subspace `s` and a joint rate `q`.
fn along(g: &mut Graph, s: &Sv, q: Id) -> Sv {
    Sv {
        ang: mul_s(g, q, &s.ang),
        lin: mul_s(g, q, &s.lin),
    }
}

/// `D(q) a + C(q, v) w + g(q)` of `chain` (C the Christoffel form) in one
/// RNEA pass that carries the body velocities of both `v` and `w` (see the
/// module docs).
///
/// With `V_i`, `W_i` the body velocities of the two sets
/// (`V_i = X_i V_{i−1} + S_i v_i`, `S_i` the joint's motion subspace), the
/// pass uses `A_i = X_i A_{i−1} + S_i a_i + ½(V_i ×m S_i w_i + W_i ×m S_i v_i)`
/// and `f_i = I_i A_i + ½(V_i ×* I_i W_i + W_i ×* I_i V_i)`, the symmetric
/// bilinear forms of RNEA's `V_i ×m S_i q̇_i` and `V_i ×* I_i V_i`; with
/// `v = w` it is RNEA. The ½ is taken once, on `w`: the pass propagates
/// `w' = ½w` and adds both products unhalved. In the velocity-product
/// acceleration `V_i` is replaced by `X_i V_{i−1}`, as `S_i ×m S_i = 0`.
pub fn inverse_dynamics(
    g: &mut Graph,
    chain: &Chain,
    q: &[Id],
    a: &[Id],
    v: &[Id],
    w: &[Id],
) -> Vec<Id> {
    let n = chain.joints.len();
    let (xs, axes, bodies) = joint_terms(g, chain, q);
    let w_half: Vec<Id> = w.iter().map(|&x| g.scale(0.5, x)).collect();
    let zero = g.num(0.0);
    let z3 = Vector3::from_element(zero);
    let mut vv = Sv { ang: z3, lin: z3 };
    let mut vw = Sv { ang: z3, lin: z3 };
    let mut acc = Sv {
        ang: z3,
        lin: konst(g, &-chain.gravity),
    };
    let mut f: Vec<Sv> = Vec::with_capacity(n);
    for i in 0..n {
        let s = axes[i];
        let sv = along(g, &s, v[i]);
        let sw = along(g, &s, w_half[i]);
        let xv = xs[i].motion(g, &vv);
        let xw = xs[i].motion(g, &vw);
        vv = sv_add(g, &xv, &sv);
        vw = sv_add(g, &xw, &sw);
        // X a + S a_i + (X v ×m S w' + X w' ×m S v)
        let xa = xs[i].motion(g, &acc);
        let sa = along(g, &s, a[i]);
        let c1 = crm(g, &xv, &sw);
        let c2 = crm(g, &xw, &sv);
        let cor = sv_add(g, &c1, &c2);
        let lin = sv_add(g, &xa, &sa);
        acc = sv_add(g, &lin, &cor);
        // I a + v ×* I w' + w' ×* I v
        let body = &bodies[i];
        let com = konst(g, &body.com);
        let ia = inertia_times(g, body.mass, &com, &body.inertia, &acc);
        let ivv = inertia_times(g, body.mass, &com, &body.inertia, &vv);
        let ivw = inertia_times(g, body.mass, &com, &body.inertia, &vw);
        let f1 = crf(g, &vv, &ivw);
        let f2 = crf(g, &vw, &ivv);
        let fv = sv_add(g, &f1, &f2);
        f.push(sv_add(g, &ia, &fv));
    }
    backward(g, &xs, &axes, f)
}

/// The backward pass: joint torques `Sᵀ f_i` from the body forces, each
/// body's force added to its parent's.
fn backward(g: &mut Graph, xs: &[Xform], axes: &[Sv], mut f: Vec<Sv>) -> Vec<Id> {
    let n = f.len();
    let zero = g.num(0.0);
    let mut tau = vec![zero; n];
    for i in (0..n).rev() {
        let s = axes[i];
        let t: Vec<Id> = (0..3)
            .flat_map(|k| [(s.ang[k], f[i].ang[k]), (s.lin[k], f[i].lin[k])])
            .map(|(x, y)| g.mul(x, y))
            .collect();
        tau[i] = g.sum(t);
        if i > 0 {
            let back = xs[i].force_back(g, &f[i]);
            f[i - 1] = sv_add(g, &f[i - 1], &back);
        }
    }
    tau
}

/// [`inverse_dynamics`] by polarisation: two RNEA passes,
/// `RNEA(q, ½(v + w), a, g₀) − RNEA(q, ½(v − w), 0, 0)`, given `½(v + w)`
/// and `½(v − w)`.
pub fn inverse_dynamics_polarised(
    g: &mut Graph,
    chain: &Chain,
    q: &[Id],
    a: &[Id],
    half_sum: &[Id],
    half_diff: &[Id],
) -> Vec<Id> {
    let (xs, axes, bodies) = joint_terms(g, chain, q);
    let first = pass(g, chain, &xs, &axes, &bodies, half_sum, Some(a), true);
    let second = pass(g, chain, &xs, &axes, &bodies, half_diff, None, false);
    first
        .iter()
        .zip(&second)
        .map(|(&x, &y)| g.sub(x, y))
        .collect()
}
