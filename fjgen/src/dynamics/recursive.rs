//! `D(q) a + C(q, v) w + g(q)` on the graph by the recursive Newton–Euler
//! algorithm, for chain models.
//!
//! The control law needs this combination in α1 (eq 9) with `v = q̂̇1` and
//! `w = v1`, and differentiates it twice more, so every operation of it is
//! paid about five times in the control path. Built from the expanded
//! Lagrangian (D and the Christoffel C as matrices), it costs O(n³) terms
//! before differentiation; the recursion costs O(n).
//!
//! RNEA gives `D q̈ + h(q, q̇) + g` with `h(q, q̇) = C(q, q̇) q̇`, a quadratic
//! form in q̇. The Christoffel C is the symmetric bilinear form of h
//! (`C(q, v) w = Σ_ij Γ_kij v_i w_j` with Γ_kij = Γ_kji, Property P3), so
//! `C(q, v) w = ½[h(v + w) − h(v) − h(w)]`. In RNEA q̇ enters the angular
//! velocities linearly and the rest only through products of two
//! velocities; everything after them is linear. So [`inverse_dynamics`]
//! carries the angular velocities of both sets through the bodies and
//! replaces each product by its symmetric bilinear form,
//! `x_j x_k → ½(v_j w_k + v_k w_j)`: one pass gives `D a + C(q, v) w + g`
//! exactly. It is the classical (Luh–Walker–Paul) recursion, which needs
//! no linear velocities, in joint frames, with each body's six symmetric
//! products of the two angular velocities computed once and every
//! velocity-product term (centripetal, gyroscopic) a constant combination
//! of them. [`inverse_dynamics_polarised`] gives the same by polarisation,
//! `C(q, v) w = ¼[h(v + w) − h(v − w)]`, in two plain passes of the spatial
//! form (Featherstone 2008, ch. 5), an independent construction the
//! one-pass form is checked against.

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
/// `rot` (Eᵀ) and origin `r` (a constant) in body i−1's frame.
struct Xform {
    rot: M3,
    r: Vector3<f64>,
}

impl Xform {
    /// `X m`: `(Eω, E(v − r × ω))`.
    fn motion(&self, g: &mut Graph, m: &Sv) -> Sv {
        let ang = mtv(g, &self.rot, &m.ang);
        let r = konst(g, &self.r);
        let rw = cross(g, &r, &m.ang);
        let d = frames::sub(g, &m.lin, &rw);
        let lin = mtv(g, &self.rot, &d);
        Sv { ang, lin }
    }
    /// `Xᵀ f`: `(Eᵀn + r × Eᵀf, Eᵀf)`.
    fn force_back(&self, g: &mut Graph, f: &Sv) -> Sv {
        let lin = mv(g, &self.rot, &f.lin);
        let n = mv(g, &self.rot, &f.ang);
        let r = konst(g, &self.r);
        let rf = cross(g, &r, &lin);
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
            r: fixed.translation,
        });
        axes.push(Sv {
            ang: Vector3::new(zero, zero, one),
            lin: Vector3::from_element(zero),
        });
    }
    (xs, axes, bodies)
}

/// The pairs `(b, d)`, `b ≤ d`, of [`SymProducts`], in order.
const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// The symmetric products `S_bd = x_b y_d + x_d y_b` (`b < d`) and
/// `S_bb = x_b y_b` of two angular velocities, in the order of [`PAIRS`].
/// Every product of two velocities in a body's Newton–Euler terms is a
/// constant combination of these six.
type SymProducts = [Id; 6];

fn sym_products(g: &mut Graph, x: &V3, y: &V3) -> SymProducts {
    PAIRS.map(|(b, d)| {
        if b == d {
            g.mul(x[b], y[b])
        } else {
            let s = g.mul(x[b], y[d]);
            let t = g.mul(x[d], y[b]);
            g.add(s, t)
        }
    })
}

/// The coefficient of `S_bd` (see [`SymProducts`]) in
/// `Σ_bd T[b][d] (x_b y_d + x_d y_b)`, the sum over all `b, d`.
fn pair_coefficient(row: &[[f64; 3]; 3], b: usize, d: usize) -> f64 {
    if b == d {
        2.0 * row[b][b]
    } else {
        row[b][d] + row[d][b]
    }
}

/// `out_a = Σ_bd T[a][b][d] (x_b y_d + x_d y_b)` for a constant tensor `T`,
/// from the symmetric products `s` of `x` and `y`: twice the symmetric
/// bilinear form of the quadratic form `Σ_bd T[a][b][d] x_b x_d`.
fn bilinear(g: &mut Graph, t: &[[[f64; 3]; 3]; 3], s: &SymProducts) -> V3 {
    let mut out = [s[0]; 3];
    for (a, row) in t.iter().enumerate() {
        let terms: Vec<Id> = PAIRS
            .iter()
            .zip(s)
            .filter_map(|(&(b, d), &sbd)| {
                let c = pair_coefficient(row, b, d);
                (c != 0.0).then(|| g.scale(c, sbd))
            })
            .collect();
        out[a] = g.sum(terms);
    }
    Vector3::new(out[0], out[1], out[2])
}

/// The non-zero coefficients of `I ω̇` and of `ω × I ω` for an inertia `I`.
fn coefficients(i: &Matrix3<f64>) -> usize {
    let gyro = gyroscopic_tensor(i);
    let pairs = gyro
        .iter()
        .flat_map(|row| PAIRS.iter().map(|&(b, d)| pair_coefficient(row, b, d)))
        .filter(|&c| c != 0.0)
        .count();
    i.iter().filter(|&&x| x != 0.0).count() + pairs
}

/// The Levi-Civita symbol.
fn eps(a: usize, b: usize, c: usize) -> f64 {
    match (a, b, c) {
        (0, 1, 2) | (1, 2, 0) | (2, 0, 1) => 1.0,
        (0, 2, 1) | (2, 1, 0) | (1, 0, 2) => -1.0,
        _ => 0.0,
    }
}

/// The tensor of `x × (x × p)` for a constant `p`:
/// `T[a][b][d] = Σ_ce ε_abc ε_cde p_e`.
fn centripetal_tensor(p: &Vector3<f64>) -> [[[f64; 3]; 3]; 3] {
    let mut t = [[[0.0; 3]; 3]; 3];
    for (a, ta) in t.iter_mut().enumerate() {
        for (b, tab) in ta.iter_mut().enumerate() {
            for (d, x) in tab.iter_mut().enumerate() {
                *x = (0..3)
                    .flat_map(|c| (0..3).map(move |e| (c, e)))
                    .map(|(c, e)| eps(a, b, c) * eps(c, d, e) * p[e])
                    .sum();
            }
        }
    }
    t
}

/// The tensor of `x × (I x)` for a constant `I`: `T[a][b][d] = Σ_c ε_abc I_cd`.
fn gyroscopic_tensor(i: &Matrix3<f64>) -> [[[f64; 3]; 3]; 3] {
    let mut t = [[[0.0; 3]; 3]; 3];
    for (a, ta) in t.iter_mut().enumerate() {
        for (b, tab) in ta.iter_mut().enumerate() {
            for (d, x) in tab.iter_mut().enumerate() {
                *x = (0..3).map(|c| eps(a, b, c) * i[(c, d)]).sum();
            }
        }
    }
    t
}

/// `a + ω̇ × p + B(p)`: the acceleration of the point at the constant
/// offset `p` from an origin with acceleration `a`, in a body with angular
/// acceleration `ω̇` and velocity products `prods`, the centripetal term
/// `B(p) = Ω × (W × p) + W × (Ω × p)` symmetrised.
fn point_acceleration(
    g: &mut Graph,
    a: &V3,
    om_dot: &V3,
    prods: &SymProducts,
    p: &Vector3<f64>,
) -> V3 {
    let pc = konst(g, p);
    let wp = cross(g, om_dot, &pc);
    let b = bilinear(g, &centripetal_tensor(p), prods);
    let sum = add(g, a, &wp);
    add(g, &sum, &b)
}

/// `D(q) a + C(q, v) w + g(q)` of `chain` (C the Christoffel form) in one
/// classical Newton–Euler pass that carries the angular velocities of both
/// `v` and `w` (see the module docs).
///
/// In joint frames (each body's frame on its joint axis, the axis as z, so
/// that the rotation from the previous frame is a constant one times
/// `Rz(q_i)`, called `E`, and the offset `r_i` is constant), with `Ω_i`,
/// `W_i` the angular velocities of the two sets and `ω̇_i`, `a_i` the
/// angular and the origin's linear acceleration:
/// `ω̇_i = Eᵀω̇_{i−1} + z a_i + EᵀΩ_{i−1} × z w_i + EᵀW_{i−1} × z v_i`,
/// `a_i = Eᵀ(a_{i−1} + ω̇_{i−1} × r_i + B_{i−1}(r_i))` with
/// `B(p) = Ω × (W × p) + W × (Ω × p)` and `a_{−1} = −g₀`; body i's force
/// `f_i = m (a_i + ω̇_i × c + B_i(c))` and moment about its origin
/// `n_i = I_o ω̇_i + Ω_i × I_o W_i + W_i × I_o Ω_i + m c × a_i`
/// (`I_o = I_c + m(|c|² − c cᵀ)`, the inertia about the origin), or the
/// same vector about the centre of mass plus `c × f_i`, whichever inertia
/// is sparser; then the
/// backward sums `F_i = f_i + E F_{i+1}`,
/// `N_i = n_i + E N_{i+1} + r × E F_{i+1}` and `τ_i = N_i·z`. These are
/// RNEA's terms with every product of two velocities replaced by its
/// symmetric bilinear form, so `v = w` gives RNEA. The ½ of the bilinear
/// form is taken once, on `w` (`W_i` is the angular velocity of `½w`).
pub fn inverse_dynamics(
    g: &mut Graph,
    chain: &Chain,
    q: &[Id],
    a: &[Id],
    v: &[Id],
    w: &[Id],
) -> Vec<Id> {
    let n = chain.joints.len();
    let (xs, _, bodies) = joint_terms(g, chain, q);
    let w_half: Vec<Id> = w.iter().map(|&x| g.scale(0.5, x)).collect();
    let zero = g.num(0.0);
    let z3 = Vector3::from_element(zero);
    let (mut om_v, mut om_w, mut om_dot) = (z3, z3, z3);
    let mut acc = konst(g, &-chain.gravity);
    // B_{i−1}(r_i) needs the previous body's velocity products.
    let mut prods: SymProducts = [zero; 6];
    let mut forces: Vec<(V3, V3)> = Vec::with_capacity(n);
    for i in 0..n {
        let x = &xs[i];
        // a_i = Eᵀ(a_{i−1} + ω̇_{i−1} × r + B_{i−1}(r))
        let origin = point_acceleration(g, &acc, &om_dot, &prods, &x.r);
        acc = mtv(g, &x.rot, &origin);
        // angular velocities and acceleration
        let pv = mtv(g, &x.rot, &om_v);
        let pw = mtv(g, &x.rot, &om_w);
        let pd = mtv(g, &x.rot, &om_dot);
        om_v = Vector3::new(pv[0], pv[1], g.add(pv[2], v[i]));
        om_w = Vector3::new(pw[0], pw[1], g.add(pw[2], w_half[i]));
        // Eᵀω̇ + z a_i + pv × z w_i + pw × z v_i
        let x_term = {
            let s = g.mul(pv[1], w_half[i]);
            let t = g.mul(pw[1], v[i]);
            g.sum([pd[0], s, t])
        };
        let y_term = {
            let s = g.mul(pv[0], w_half[i]);
            let t = g.mul(pw[0], v[i]);
            let st = g.add(s, t);
            g.sub(pd[1], st)
        };
        om_dot = Vector3::new(x_term, y_term, g.add(pd[2], a[i]));
        prods = sym_products(g, &om_v, &om_w);
        // body force f_i = m (a_i + ω̇_i × c + B_i(c)) and moment
        let body = &bodies[i];
        let c = body.com;
        let cc = konst(g, &c);
        let ac = point_acceleration(g, &acc, &om_dot, &prods, &c);
        let f = scale(g, body.mass, &ac);
        // The moment about the origin, `I_o ω̇ + Ω × I_o W + W × I_o Ω +
        // m c × a_i`, or about the centre of mass plus `c × f`: the same
        // vector; whichever inertia has fewer non-zero coefficients.
        let io = body.inertia + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * body.mass;
        let (inertia, lever, force) = if coefficients(&io) <= coefficients(&body.inertia) {
            (io, scale(g, body.mass, &cc), acc)
        } else {
            (body.inertia, cc, f)
        };
        let iw = cmv(g, &inertia, &om_dot);
        let gyro = bilinear(g, &gyroscopic_tensor(&inertia), &prods);
        let lf = cross(g, &lever, &force);
        let nsum = add(g, &iw, &gyro);
        let nm = add(g, &nsum, &lf);
        forces.push((f, nm));
    }
    let mut tau = vec![zero; n];
    for i in (0..n).rev() {
        let (f, nm) = forces[i];
        tau[i] = nm[2];
        if i > 0 {
            let x = &xs[i];
            let ef = mv(g, &x.rot, &f);
            let en = mv(g, &x.rot, &nm);
            let r = konst(g, &x.r);
            let rf = cross(g, &r, &ef);
            let (pf, pn) = forces[i - 1];
            let pf = add(g, &pf, &ef);
            let pn = add(g, &pn, &en);
            let pn = add(g, &pn, &rf);
            forces[i - 1] = (pf, pn);
        }
    }
    tau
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
