//! `D(q) a + C(q, v) w + g(q)` on the graph by the recursive Newton–Euler
//! algorithm (spatial form, Featherstone 2008, ch. 5), for chain models.
//!
//! The control law needs this combination in α1 (eq 9) with `v = q̂̇1` and
//! `w = v1`, and differentiates it twice more. Built from the expanded
//! Lagrangian (D and the Christoffel C as matrices), it costs O(n³) terms
//! before differentiation; the recursion costs O(n).
//!
//! RNEA gives `D q̈ + h(q, q̇) + g` with `h(q, q̇) = C(q, q̇) q̇`. The Christoffel
//! C is symmetric in its two vector arguments (`C(q, v) w = C(q, w) v`,
//! Property P3's Γ_kij = Γ_kji), so by polarisation
//! `C(q, v) w = ¼ [h(v + w) − h(v − w)]`, and
//!
//! `D a + C(q, v) w + g = RNEA(q, ½(v + w), a, g₀) − RNEA(q, ½(v − w), 0, 0)`:
//! two passes, the second without gravity or acceleration.

use nalgebra::{Matrix3, Vector3};

use super::frames::{
    self, M3, V3, add, axis_rotation, cm, cmv, cross, konst, mc, mtv, mul_s, mv, scale,
};
use crate::model::chain::Chain;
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
fn pass(
    g: &mut Graph,
    chain: &Chain,
    xs: &[Xform],
    axes: &[Sv],
    qd: &[Id],
    qdd: Option<&[Id]>,
    gravity: bool,
) -> Vec<Id> {
    let n = chain.joints.len();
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
        let body = &chain.joints[i].body;
        let com = konst(g, &body.com);
        let ia = inertia_times(g, body.mass, &com, &body.inertia, &a);
        let iv = inertia_times(g, body.mass, &com, &body.inertia, &v);
        let vf = crf(g, &v, &iv);
        f.push(sv_add(g, &ia, &vf));
    }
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

/// `D(q) a + C(q, v) w + g(q)` of `chain` (C the Christoffel form), by two
/// RNEA passes and polarisation (see the module docs).
pub fn inverse_dynamics(
    g: &mut Graph,
    chain: &Chain,
    q: &[Id],
    a: &[Id],
    v: &[Id],
    w: &[Id],
) -> Vec<Id> {
    let half_sum: Vec<Id> = v
        .iter()
        .zip(w)
        .map(|(&x, &y)| {
            let s = g.add(x, y);
            g.scale(0.5, s)
        })
        .collect();
    let half_diff: Vec<Id> = v
        .iter()
        .zip(w)
        .map(|(&x, &y)| {
            let s = g.sub(x, y);
            g.scale(0.5, s)
        })
        .collect();
    inverse_dynamics_polarised(g, chain, q, a, &half_sum, &half_diff)
}

/// [`inverse_dynamics`] given `½(v + w)` and `½(v − w)` directly (the
/// caller often knows them in a simpler form than the graph would find:
/// sums are flattened, so `(r + s) − s` does not simplify to `r`).
pub fn inverse_dynamics_polarised(
    g: &mut Graph,
    chain: &Chain,
    q: &[Id],
    a: &[Id],
    half_sum: &[Id],
    half_diff: &[Id],
) -> Vec<Id> {
    let n = chain.joints.len();
    // Per joint: the transform from the previous body and the motion
    // subspace in the body frame (constants).
    let mut xs = Vec::with_capacity(n);
    let mut axes = Vec::with_capacity(n);
    for (j, &qi) in chain.joints.iter().zip(q) {
        let u = j.axis;
        // pre.R · Rot(u, q) · post.R
        let rot = axis_rotation(g, &u, qi);
        let joint_rot = cm(g, &j.pre.rotation, &rot);
        let body_rot = mc(g, &joint_rot, &j.post.rotation);
        let pre_t = konst(g, &j.pre.translation);
        let post_t = konst(g, &j.post.translation);
        let turned = mv(g, &joint_rot, &post_t);
        let r = add(g, &pre_t, &turned);
        xs.push(Xform { rot: body_rot, r });
        let pr = j.post.rotation.transpose();
        let wb = pr * u;
        let at = -(pr * j.post.translation);
        let vb = at.cross(&wb);
        axes.push(Sv {
            ang: konst(g, &wb),
            lin: konst(g, &vb),
        });
    }
    let first = pass(g, chain, &xs, &axes, half_sum, Some(a), true);
    let second = pass(g, chain, &xs, &axes, half_diff, None, false);
    first
        .iter()
        .zip(&second)
        .map(|(&x, &y)| g.sub(x, y))
        .collect()
}
