//! Numerical rigid-body dynamics of a [`Chain`] in spatial (Plücker)
//! algebra, after Featherstone, *Rigid Body Dynamics Algorithms* (2008):
//! the composite-rigid-body algorithm for D(q) and the recursive
//! Newton–Euler algorithm for `D(q) q̈ + C(q, q̇) q̇ + g(q)`.
//!
//! A test oracle: it shares nothing with fjgen's symbolic derivation of
//! D and g (`fjgen::dynamics`) but the chain data, so it checks it: the two
//! must agree to rounding at any configuration. Not every test that
//! includes it uses every function.

#![allow(dead_code)]

use fjgen::model::chain::{Chain, ChainJoint};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Rotation3, Unit, Vector3, Vector6};

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// Motion transform from frame A to frame B, where B has orientation `r`
/// and origin `p` in A: `[Rᵀ 0; −Rᵀ p× Rᵀ]` on (ω, v).
fn motion_transform(r: &Matrix3<f64>, p: &Vector3<f64>) -> Matrix6<f64> {
    let e = r.transpose();
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&e);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-e * skew(p)));
    x
}

/// Spatial inertia at the body frame's origin.
fn spatial_inertia(j: &ChainJoint) -> Matrix6<f64> {
    let m = j.body.mass;
    let cx = skew(&j.body.com);
    let mut s = Matrix6::zeros();
    s.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(j.body.inertia + cx * cx.transpose() * m));
    s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(cx * m));
    s.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(cx.transpose() * m));
    s.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * m));
    s
}

fn crm(v: &Vector6<f64>) -> Matrix6<f64> {
    let w = skew(&Vector3::new(v[0], v[1], v[2]));
    let l = skew(&Vector3::new(v[3], v[4], v[5]));
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&l);
    m
}

/// Per joint at `q`: the motion transform from the previous body's frame
/// to this body's frame, and the joint's motion subspace in this body's
/// frame.
fn joint_terms(chain: &Chain, q: &[f64]) -> Vec<(Matrix6<f64>, Vector6<f64>)> {
    chain
        .joints
        .iter()
        .zip(q)
        .map(|(j, &qi)| {
            let turn = *Rotation3::from_axis_angle(&Unit::new_normalize(j.axis), qi).matrix();
            // body = prev · pre · Rot · post
            let r_joint = j.pre.rotation * turn;
            let r = r_joint * j.post.rotation;
            let p = j.pre.translation + r_joint * j.post.translation;
            let x = motion_transform(&r, &p);
            // axis through the joint frame's origin, seen from the body frame
            let w = j.post.rotation.transpose() * j.axis;
            let at = -(j.post.rotation.transpose() * j.post.translation);
            let v = at.cross(&w);
            (x, Vector6::new(w[0], w[1], w[2], v[0], v[1], v[2]))
        })
        .collect()
}

/// D(q) by the composite-rigid-body algorithm.
pub fn crba(chain: &Chain, q: &[f64]) -> DMatrix<f64> {
    let n = chain.joints.len();
    let terms = joint_terms(chain, q);
    let mut ic: Vec<Matrix6<f64>> = chain.joints.iter().map(spatial_inertia).collect();
    for i in (1..n).rev() {
        let x = &terms[i].0;
        let add = x.transpose() * ic[i] * x;
        ic[i - 1] += add;
    }
    let mut d = DMatrix::zeros(n, n);
    for i in 0..n {
        let mut f = ic[i] * terms[i].1;
        d[(i, i)] = terms[i].1.dot(&f);
        let mut j = i;
        while j > 0 {
            f = terms[j].0.transpose() * f;
            j -= 1;
            let v = terms[j].1.dot(&f);
            d[(i, j)] = v;
            d[(j, i)] = v;
        }
    }
    d
}

/// `D(q) q̈ + C(q, q̇) q̇ + g(q)` by the recursive Newton–Euler algorithm.
pub fn rnea(chain: &Chain, q: &[f64], dq: &[f64], ddq: &[f64]) -> DVector<f64> {
    let n = chain.joints.len();
    let terms = joint_terms(chain, q);
    let g0 = chain.gravity;
    let mut v = Vector6::zeros();
    // the base accelerates against gravity
    let mut a = Vector6::new(0.0, 0.0, 0.0, -g0[0], -g0[1], -g0[2]);
    let mut f: Vec<Vector6<f64>> = Vec::with_capacity(n);
    for i in 0..n {
        let (x, s) = &terms[i];
        let vj = s * dq[i];
        v = x * v + vj;
        a = x * a + s * ddq[i] + crm(&v) * vj;
        let inertia = spatial_inertia(&chain.joints[i]);
        let iv = inertia * v;
        // v ×* (I v) = −crm(v)ᵀ I v
        f.push(inertia * a - crm(&v).transpose() * iv);
    }
    let mut tau = DVector::zeros(n);
    for i in (0..n).rev() {
        tau[i] = terms[i].1.dot(&f[i]);
        if i > 0 {
            let back = terms[i].0.transpose() * f[i];
            f[i - 1] += back;
        }
    }
    tau
}

/// g(q): [`rnea`] at rest.
pub fn gravity(chain: &Chain, q: &[f64]) -> DVector<f64> {
    let z = vec![0.0; q.len()];
    rnea(chain, q, &z, &z)
}
