//! The recursive Newton–Euler algorithm written once by hand, generic over
//! a num-dual scalar: what a Rust user without fj would write for a chain
//! arm (D, C as matrices are not something one writes by hand for seven
//! joints). With the polarisation identity it gives
//! `D(q) a + C(q, v) w + g(q)` in two passes (see
//! `fjgen::dynamics::recursive` for the derivation; this shares no code
//! with it).

use fjgen::model::chain::Chain;
use nalgebra::{Matrix3, Vector3};
use num_dual::DualNum;

/// One joint's constants, from the model's chain.
#[derive(Clone, Debug)]
pub struct Joint {
    pre_r: Matrix3<f64>,
    pre_t: Vector3<f64>,
    axis: Vector3<f64>,
    post_r: Matrix3<f64>,
    post_t: Vector3<f64>,
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// A chain arm for the by-hand path.
#[derive(Clone, Debug)]
pub struct HandChain {
    joints: Vec<Joint>,
    gravity: Vector3<f64>,
}

impl HandChain {
    pub fn new(chain: &Chain) -> Self {
        HandChain {
            joints: chain
                .joints
                .iter()
                .map(|j| Joint {
                    pre_r: j.pre.rotation,
                    pre_t: j.pre.translation,
                    axis: j.axis,
                    post_r: j.post.rotation,
                    post_t: j.post.translation,
                    mass: j.body.mass,
                    com: j.body.com,
                    inertia: j.body.inertia,
                })
                .collect(),
            gravity: chain.gravity,
        }
    }
}

/// Products of a constant (f64) and a dual operand, which nalgebra does
/// not mix: each term is a dual times an f64.
#[inline]
fn cmv<T: DualNum<Primitive = f64> + Copy>(m: &Matrix3<f64>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::from_fn(|r, _| v[0] * m[(r, 0)] + v[1] * m[(r, 1)] + v[2] * m[(r, 2)])
}

/// `a b` for a constant `a`.
#[inline]
fn cm<T: DualNum<Primitive = f64> + Copy>(a: &Matrix3<f64>, b: &Matrix3<T>) -> Matrix3<T> {
    Matrix3::from_fn(|r, c| b[(0, c)] * a[(r, 0)] + b[(1, c)] * a[(r, 1)] + b[(2, c)] * a[(r, 2)])
}

/// `a b` for a constant `b`.
#[inline]
fn mc<T: DualNum<Primitive = f64> + Copy>(a: &Matrix3<T>, b: &Matrix3<f64>) -> Matrix3<T> {
    Matrix3::from_fn(|r, c| a[(r, 0)] * b[(0, c)] + a[(r, 1)] * b[(1, c)] + a[(r, 2)] * b[(2, c)])
}

fn konst<T: DualNum<Primitive = f64> + Copy>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::from)
}

/// A spatial vector (angular, linear).
#[derive(Clone, Copy)]
struct Sv<T> {
    w: Vector3<T>,
    v: Vector3<T>,
}

impl<T: DualNum<Primitive = f64> + Copy> Sv<T> {
    fn add(&self, o: &Sv<T>) -> Sv<T> {
        Sv {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
    fn scale(&self, s: T) -> Sv<T> {
        Sv {
            w: self.w * s,
            v: self.v * s,
        }
    }
}

/// Per joint: body orientation in the parent `r`, origin `p`, and the
/// joint's motion subspace in the body frame.
struct Link<T> {
    r: Matrix3<T>,
    p: Vector3<T>,
    s: Sv<T>,
}

fn links<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    arm: &HandChain,
    q: &[T; N],
) -> [Link<T>; N] {
    std::array::from_fn(|i| {
        let (j, qi) = (&arm.joints[i], q[i]);
        let (c, s) = (qi.cos(), qi.sin());
        let u = j.axis;
        // Rot(u, q) = c (I − uuᵀ) + s [u]× + uuᵀ
        let uu = u * u.transpose();
        let ux = u.cross_matrix();
        let rot: Matrix3<T> = Matrix3::from_fn(|a, b| {
            let id = if a == b { 1.0 } else { 0.0 };
            c * (id - uu[(a, b)]) + s * ux[(a, b)] + uu[(a, b)]
        });
        // joint_rot = pre_r · rot, body r = joint_rot · post_r
        let jr = cm(&j.pre_r, &rot);
        let r = mc(&jr, &j.post_r);
        let p = konst(&j.pre_t) + jr * konst::<T>(&j.post_t);
        // axis and a point on it in the body frame
        let w = j.post_r.tr_mul(&u);
        let at = -j.post_r.tr_mul(&j.post_t);
        Link {
            r,
            p,
            s: Sv {
                w: konst(&w),
                v: konst(&at.cross(&w)),
            },
        }
    })
}

fn motion<T: DualNum<Primitive = f64> + Copy>(l: &Link<T>, m: &Sv<T>) -> Sv<T> {
    Sv {
        w: l.r.tr_mul(&m.w),
        v: l.r.tr_mul(&(m.v - l.p.cross(&m.w))),
    }
}

fn force_back<T: DualNum<Primitive = f64> + Copy>(l: &Link<T>, f: &Sv<T>) -> Sv<T> {
    let lin = l.r * f.v;
    Sv {
        w: l.r * f.w + l.p.cross(&lin),
        v: lin,
    }
}

fn inertia_times<T: DualNum<Primitive = f64> + Copy>(j: &Joint, m: &Sv<T>) -> Sv<T> {
    let com = konst(&j.com);
    let vc = m.v + m.w.cross(&com);
    Sv {
        w: cmv(&j.inertia, &m.w) + com.cross(&vc) * T::from(j.mass),
        v: vc * T::from(j.mass),
    }
}

/// One pass: `D q̈ + C(q, q̇) q̇ (+ g)`.
fn pass<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    arm: &HandChain,
    ls: &[Link<T>; N],
    qd: &[T; N],
    qdd: Option<&[T; N]>,
    gravity: bool,
    out: &mut [T; N],
) {
    let n = N;
    let z = Vector3::from_element(T::zero());
    let mut v = Sv { w: z, v: z };
    let mut a = Sv {
        w: z,
        v: if gravity { konst(&-arm.gravity) } else { z },
    };
    let mut f: [Sv<T>; N] = [Sv { w: z, v: z }; N];
    for i in 0..n {
        let vj = ls[i].s.scale(qd[i]);
        v = motion(&ls[i], &v).add(&vj);
        let cor = Sv {
            w: v.w.cross(&vj.w),
            v: v.w.cross(&vj.v) + v.v.cross(&vj.w),
        };
        a = motion(&ls[i], &a).add(&cor);
        if let Some(qdd) = qdd {
            a = a.add(&ls[i].s.scale(qdd[i]));
        }
        let iv = inertia_times(&arm.joints[i], &v);
        let vf = Sv {
            w: v.w.cross(&iv.w) + v.v.cross(&iv.v),
            v: v.w.cross(&iv.v),
        };
        f[i] = inertia_times(&arm.joints[i], &a).add(&vf);
    }
    for i in (0..n).rev() {
        let s = &ls[i].s;
        let t = (0..3).fold(T::zero(), |acc, k| {
            acc + s.w[k] * f[i].w[k] + s.v[k] * f[i].v[k]
        });
        out[i] = t;
        if i > 0 {
            let back = force_back(&ls[i], &f[i]);
            f[i - 1] = f[i - 1].add(&back);
        }
    }
}

/// `D(q) a + C(q, v) w + g(q)` by two passes:
/// `RNEA(q, ½(v + w), a, g₀) − RNEA(q, ½(v − w), 0, 0)`.
pub fn dynamics<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    arm: &HandChain,
    q: &[T; N],
    a: &[T; N],
    v: &[T; N],
    w: &[T; N],
) -> [T; N] {
    let ls = links(arm, q);
    let half_sum: [T; N] = std::array::from_fn(|i| (v[i] + w[i]) * 0.5);
    let half_diff: [T; N] = std::array::from_fn(|i| (v[i] - w[i]) * 0.5);
    let mut first = [T::zero(); N];
    let mut second = [T::zero(); N];
    pass(arm, &ls, &half_sum, Some(a), true, &mut first);
    pass(arm, &ls, &half_diff, None, false, &mut second);
    std::array::from_fn(|i| first[i] - second[i])
}
