//! The recursive Newton–Euler algorithm written once by hand, generic over
//! a num-dual scalar: what a Rust user without fj would write for a chain
//! arm (D, C as matrices are not something one writes by hand for seven
//! joints). With the polarisation identity it gives
//! `D(q) a + C(q, v) w + g(q)` in two passes (see
//! `fjgen::dynamics::recursive` for the derivation; this shares no code
//! with it).

use fjgen::model::chain::Chain;
use num_dual::DualNum;

type M3 = [[f64; 3]; 3];

/// One joint's constants, from the model's chain.
#[derive(Clone, Debug)]
pub struct Joint {
    pre_r: M3,
    pre_t: [f64; 3],
    axis: [f64; 3],
    post_r: M3,
    post_t: [f64; 3],
    mass: f64,
    com: [f64; 3],
    inertia: M3,
}

/// A chain arm for the by-hand path.
#[derive(Clone, Debug)]
pub struct HandChain {
    joints: Vec<Joint>,
    gravity: [f64; 3],
}

fn m3(m: &nalgebra::Matrix3<f64>) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

impl HandChain {
    pub fn new(chain: &Chain) -> Self {
        HandChain {
            joints: chain
                .joints
                .iter()
                .map(|j| Joint {
                    pre_r: m3(&j.pre.rotation),
                    pre_t: v3(&j.pre.translation),
                    axis: v3(&j.axis),
                    post_r: m3(&j.post.rotation),
                    post_t: v3(&j.post.translation),
                    mass: j.body.mass,
                    com: v3(&j.body.com),
                    inertia: m3(&j.body.inertia),
                })
                .collect(),
            gravity: v3(&chain.gravity),
        }
    }
}

#[inline]
fn cross<T: DualNum<Primitive = f64> + Copy>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn add<T: DualNum<Primitive = f64> + Copy>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn sub<T: DualNum<Primitive = f64> + Copy>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn scale<T: DualNum<Primitive = f64> + Copy>(a: &[T; 3], s: T) -> [T; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `M v` (`t`: `Mᵀ v`) for a matrix of scalars.
#[inline]
fn mv<T: DualNum<Primitive = f64> + Copy>(m: &[[T; 3]; 3], v: &[T; 3], t: bool) -> [T; 3] {
    std::array::from_fn(|r| {
        let e = |k: usize| if t { m[k][r] } else { m[r][k] };
        e(0) * v[0] + e(1) * v[1] + e(2) * v[2]
    })
}

/// `M v` for a constant matrix.
#[inline]
fn cmv<T: DualNum<Primitive = f64> + Copy>(m: &M3, v: &[T; 3]) -> [T; 3] {
    std::array::from_fn(|r| v[0] * m[r][0] + v[1] * m[r][1] + v[2] * m[r][2])
}

fn konst<T: DualNum<Primitive = f64> + Copy>(v: &[f64; 3]) -> [T; 3] {
    v.map(T::from)
}

/// A spatial vector (angular, linear).
#[derive(Clone, Copy)]
struct Sv<T> {
    w: [T; 3],
    v: [T; 3],
}

impl<T: DualNum<Primitive = f64> + Copy> Sv<T> {
    fn add(&self, o: &Sv<T>) -> Sv<T> {
        Sv {
            w: add(&self.w, &o.w),
            v: add(&self.v, &o.v),
        }
    }
    fn scale(&self, s: T) -> Sv<T> {
        Sv {
            w: scale(&self.w, s),
            v: scale(&self.v, s),
        }
    }
}

/// Per joint: body orientation in the parent `r`, origin `p`, and the
/// joint's motion subspace in the body frame.
struct Link<T> {
    r: [[T; 3]; 3],
    p: [T; 3],
    s: Sv<T>,
}

fn links<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    arm: &HandChain,
    q: &[T; N],
) -> [Link<T>; N] {
    std::array::from_fn(|i| {
        let (j, qi) = (&arm.joints[i], q[i]);
        {
            let (c, s) = (qi.cos(), qi.sin());
            let u = j.axis;
            // Rot(u, q) = c (I − uuᵀ) + s [u]× + uuᵀ
            let ux = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]];
            let rot: [[T; 3]; 3] = std::array::from_fn(|a| {
                std::array::from_fn(|b| {
                    let uu = u[a] * u[b];
                    let id = if a == b { 1.0 } else { 0.0 };
                    c * (id - uu) + s * ux[a][b] + uu
                })
            });
            // joint_rot = pre_r · rot, body r = joint_rot · post_r
            let jr: [[T; 3]; 3] = std::array::from_fn(|a| {
                std::array::from_fn(|b| {
                    rot[0][b] * j.pre_r[a][0]
                        + rot[1][b] * j.pre_r[a][1]
                        + rot[2][b] * j.pre_r[a][2]
                })
            });
            let r: [[T; 3]; 3] = std::array::from_fn(|a| {
                std::array::from_fn(|b| {
                    jr[a][0] * j.post_r[0][b]
                        + jr[a][1] * j.post_r[1][b]
                        + jr[a][2] * j.post_r[2][b]
                })
            });
            let p = add(&konst(&j.pre_t), &mv(&jr, &konst(&j.post_t), false));
            // axis and a point on it in the body frame
            let pr_t = |x: &[f64; 3]| -> [f64; 3] {
                std::array::from_fn(|a| {
                    j.post_r[0][a] * x[0] + j.post_r[1][a] * x[1] + j.post_r[2][a] * x[2]
                })
            };
            let w = pr_t(&u);
            let at = pr_t(&j.post_t).map(|x| -x);
            let lin = [
                at[1] * w[2] - at[2] * w[1],
                at[2] * w[0] - at[0] * w[2],
                at[0] * w[1] - at[1] * w[0],
            ];
            Link {
                r,
                p,
                s: Sv {
                    w: konst(&w),
                    v: konst(&lin),
                },
            }
        }
    })
}

fn motion<T: DualNum<Primitive = f64> + Copy>(l: &Link<T>, m: &Sv<T>) -> Sv<T> {
    Sv {
        w: mv(&l.r, &m.w, true),
        v: mv(&l.r, &sub(&m.v, &cross(&l.p, &m.w)), true),
    }
}

fn force_back<T: DualNum<Primitive = f64> + Copy>(l: &Link<T>, f: &Sv<T>) -> Sv<T> {
    let lin = mv(&l.r, &f.v, false);
    Sv {
        w: add(&mv(&l.r, &f.w, false), &cross(&l.p, &lin)),
        v: lin,
    }
}

fn inertia_times<T: DualNum<Primitive = f64> + Copy>(j: &Joint, m: &Sv<T>) -> Sv<T> {
    let com = konst(&j.com);
    let vc = add(&m.v, &cross(&m.w, &com));
    Sv {
        w: add(
            &cmv(&j.inertia, &m.w),
            &scale(&cross(&com, &vc), T::from(j.mass)),
        ),
        v: scale(&vc, T::from(j.mass)),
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
    let z = [T::zero(); 3];
    let mut v = Sv { w: z, v: z };
    let mut a = Sv {
        w: z,
        v: if gravity {
            konst(&arm.gravity.map(|g| -g))
        } else {
            z
        },
    };
    let mut f: [Sv<T>; N] = [Sv { w: z, v: z }; N];
    for i in 0..n {
        let vj = ls[i].s.scale(qd[i]);
        v = motion(&ls[i], &v).add(&vj);
        let cor = Sv {
            w: cross(&v.w, &vj.w),
            v: add(&cross(&v.w, &vj.v), &cross(&v.v, &vj.w)),
        };
        a = motion(&ls[i], &a).add(&cor);
        if let Some(qdd) = qdd {
            a = a.add(&ls[i].s.scale(qdd[i]));
        }
        let iv = inertia_times(&arm.joints[i], &v);
        let vf = Sv {
            w: add(&cross(&v.w, &iv.w), &cross(&v.v, &iv.v)),
            v: cross(&v.w, &iv.v),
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
