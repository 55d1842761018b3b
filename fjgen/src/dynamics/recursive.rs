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

use crate::model::chain::Chain;
use crate::sym::{Graph, Id};

use super::kinematic::{M3, axis_rotation, mul_cm, mul_mc};

type V3 = [Id; 3];

/// A spatial motion or force vector: angular part, linear part.
#[derive(Clone, Copy)]
struct Sv {
    ang: V3,
    lin: V3,
}

struct Ops<'g> {
    g: &'g mut Graph,
}

impl Ops<'_> {
    fn c3(&mut self, v: &Vector3<f64>) -> V3 {
        [self.g.num(v[0]), self.g.num(v[1]), self.g.num(v[2])]
    }
    fn add(&mut self, a: &V3, b: &V3) -> V3 {
        [
            self.g.add(a[0], b[0]),
            self.g.add(a[1], b[1]),
            self.g.add(a[2], b[2]),
        ]
    }
    fn sub(&mut self, a: &V3, b: &V3) -> V3 {
        [
            self.g.sub(a[0], b[0]),
            self.g.sub(a[1], b[1]),
            self.g.sub(a[2], b[2]),
        ]
    }
    fn scale(&mut self, c: f64, a: &V3) -> V3 {
        [
            self.g.scale(c, a[0]),
            self.g.scale(c, a[1]),
            self.g.scale(c, a[2]),
        ]
    }
    fn mul_s(&mut self, s: Id, a: &V3) -> V3 {
        [
            self.g.mul(s, a[0]),
            self.g.mul(s, a[1]),
            self.g.mul(s, a[2]),
        ]
    }
    fn cross(&mut self, a: &V3, b: &V3) -> V3 {
        let mut c = |i: usize, j: usize| {
            let x = self.g.mul(a[i], b[j]);
            let y = self.g.mul(a[j], b[i]);
            self.g.sub(x, y)
        };
        [c(1, 2), c(2, 0), c(0, 1)]
    }
    /// `M v` (`transpose`: `Mᵀ v`).
    fn mv(&mut self, m: &M3, v: &V3, transpose: bool) -> V3 {
        let mut out = *v;
        for (r, o) in out.iter_mut().enumerate() {
            let t: Vec<Id> = (0..3)
                .map(|k| {
                    let e = if transpose { m[k][r] } else { m[r][k] };
                    self.g.mul(e, v[k])
                })
                .collect();
            *o = self.g.sum(t);
        }
        out
    }
    /// `M v` for a constant `M`.
    fn cmv(&mut self, m: &Matrix3<f64>, v: &V3) -> V3 {
        let mut out = *v;
        for (r, o) in out.iter_mut().enumerate() {
            let t: Vec<Id> = (0..3).map(|k| self.g.scale(m[(r, k)], v[k])).collect();
            *o = self.g.sum(t);
        }
        out
    }
    fn sv_add(&mut self, a: &Sv, b: &Sv) -> Sv {
        Sv {
            ang: self.add(&a.ang, &b.ang),
            lin: self.add(&a.lin, &b.lin),
        }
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
    fn motion(&self, o: &mut Ops, m: &Sv) -> Sv {
        let ang = o.mv(&self.rot, &m.ang, true);
        let rw = o.cross(&self.r, &m.ang);
        let d = o.sub(&m.lin, &rw);
        let lin = o.mv(&self.rot, &d, true);
        Sv { ang, lin }
    }
    /// `Xᵀ f`: `(Eᵀn + r × Eᵀf, Eᵀf)`.
    fn force_back(&self, o: &mut Ops, f: &Sv) -> Sv {
        let lin = o.mv(&self.rot, &f.lin, false);
        let n = o.mv(&self.rot, &f.ang, false);
        let rf = o.cross(&self.r, &lin);
        let ang = o.add(&n, &rf);
        Sv { ang, lin }
    }
}

/// `v ×m u`.
fn crm(o: &mut Ops, v: &Sv, u: &Sv) -> Sv {
    let ang = o.cross(&v.ang, &u.ang);
    let a = o.cross(&v.ang, &u.lin);
    let b = o.cross(&v.lin, &u.ang);
    Sv {
        ang,
        lin: o.add(&a, &b),
    }
}

/// `v ×* f`.
fn crf(o: &mut Ops, v: &Sv, f: &Sv) -> Sv {
    let a = o.cross(&v.ang, &f.ang);
    let b = o.cross(&v.lin, &f.lin);
    Sv {
        ang: o.add(&a, &b),
        lin: o.cross(&v.ang, &f.lin),
    }
}

/// Spatial inertia times a motion vector: with the centre-of-mass
/// velocity `vc = v + ω × c`, `I (ω, v) = (I_c ω + m c × vc, m vc)`.
fn inertia_times(o: &mut Ops, mass: f64, com: &V3, ic: &Matrix3<f64>, m: &Sv) -> Sv {
    let wc = o.cross(&m.ang, com);
    let vc = o.add(&m.lin, &wc);
    let icw = o.cmv(ic, &m.ang);
    let cvc = o.cross(com, &vc);
    let cvc = o.scale(mass, &cvc);
    Sv {
        ang: o.add(&icw, &cvc),
        lin: o.scale(mass, &vc),
    }
}

/// One RNEA pass: `D q̈ + h(q, q̇) + [g]` (gravity only if `gravity`).
/// `qdd = None` means q̈ = 0.
fn pass(
    o: &mut Ops,
    chain: &Chain,
    xs: &[Xform],
    axes: &[Sv],
    qd: &[Id],
    qdd: Option<&[Id]>,
    gravity: bool,
) -> Vec<Id> {
    let n = chain.joints.len();
    let zero = o.g.num(0.0);
    let z3 = [zero; 3];
    let mut v = Sv { ang: z3, lin: z3 };
    let g0 = if gravity {
        -chain.gravity
    } else {
        Vector3::zeros()
    };
    let mut a = Sv {
        ang: z3,
        lin: o.c3(&g0),
    };
    let mut f: Vec<Sv> = Vec::with_capacity(n);
    for i in 0..n {
        let s = axes[i];
        let vj = Sv {
            ang: o.mul_s(qd[i], &s.ang),
            lin: o.mul_s(qd[i], &s.lin),
        };
        let xv = xs[i].motion(o, &v);
        v = o.sv_add(&xv, &vj);
        let xa = xs[i].motion(o, &a);
        let cor = crm(o, &v, &vj);
        a = o.sv_add(&xa, &cor);
        if let Some(qdd) = qdd {
            let sa = Sv {
                ang: o.mul_s(qdd[i], &s.ang),
                lin: o.mul_s(qdd[i], &s.lin),
            };
            a = o.sv_add(&a, &sa);
        }
        let body = &chain.joints[i].body;
        let com = o.c3(&body.com);
        let ia = inertia_times(o, body.mass, &com, &body.inertia, &a);
        let iv = inertia_times(o, body.mass, &com, &body.inertia, &v);
        let vf = crf(o, &v, &iv);
        f.push(o.sv_add(&ia, &vf));
    }
    let mut tau = vec![zero; n];
    for i in (0..n).rev() {
        let s = axes[i];
        let t: Vec<Id> = (0..3)
            .flat_map(|k| [(s.ang[k], f[i].ang[k]), (s.lin[k], f[i].lin[k])])
            .map(|(x, y)| o.g.mul(x, y))
            .collect();
        tau[i] = o.g.sum(t);
        if i > 0 {
            let back = xs[i].force_back(o, &f[i]);
            f[i - 1] = o.sv_add(&f[i - 1], &back);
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
    let mut o = Ops { g };
    // Per joint: the transform from the previous body and the motion
    // subspace in the body frame (constants).
    let mut xs = Vec::with_capacity(n);
    let mut axes = Vec::with_capacity(n);
    for (j, &qi) in chain.joints.iter().zip(q) {
        let u = j.axis;
        // pre.R · Rot(u, q) · post.R
        let rot = axis_rotation(o.g, &u, qi);
        let joint_rot = mul_cm(o.g, &j.pre.rotation, &rot);
        let body_rot = mul_mc(o.g, &joint_rot, &j.post.rotation);
        let pre_t = o.c3(&j.pre.translation);
        let post_t = o.c3(&j.post.translation);
        let turned = {
            let m = joint_rot;
            o.mv(&m, &post_t, false)
        };
        let r = o.add(&pre_t, &turned);
        xs.push(Xform { rot: body_rot, r });
        let pr = j.post.rotation.transpose();
        let wb = pr * u;
        let at = -(pr * j.post.translation);
        let vb = at.cross(&wb);
        axes.push(Sv {
            ang: o.c3(&wb),
            lin: o.c3(&vb),
        });
    }
    let first = pass(&mut o, chain, &xs, &axes, half_sum, Some(a), true);
    let second = pass(&mut o, chain, &xs, &axes, half_diff, None, false);
    first
        .iter()
        .zip(&second)
        .map(|(&x, &y)| o.g.sub(x, y))
        .collect()
}
