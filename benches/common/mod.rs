//! What `benches/control.rs` measures and `tests/by_hand.rs` checks: three
//! ways to get the law's outputs (u, ṗ1, ṗ2) for one model, and the seeded
//! input points.
//!
//! - **fast**: the emitted `control` (directional derivatives, generated);
//! - **explicit**: the emitted α1, α2 and explicit Jacobians of α2, combined
//!   by the formulas of `docs/control-law.md` for v, ρ2, u and ṗ2;
//! - **by hand with num-dual**: what a Rust user writes without fj — α1
//!   (eq 9) and α2 (eq 21) written once, generic over the scalar, on the
//!   model's emitted D, C, g; the directional derivatives that α2 and u need
//!   taken at run time by forward-mode dual numbers (one `Dual` pass for α2,
//!   nested `Dual<Dual64>` for u, since α2 itself holds a derivative of α1).
//!
//! Included by both targets with `mod common;` / `#[path] mod common;`.

#![allow(dead_code)] // each including target uses a different part

use fjctrl::{ArmModel, ControlOutput, Gains, LawInputs};
use num_dual::{Dual, Dual64, DualNum};

mod rnea;
pub use rnea::HandChain;

/// The tests' seeded generator (SplitMix64), shared with fjgen's tests.
#[path = "../../fjgen/tests/support/rng.rs"]
mod rng;
use rng::Rng;

/// Number of input points; a power of two so a counter wraps with a mask.
pub const POINTS: usize = 1024;

/// Relative agreement demanded between the three paths.
pub const REL: f64 = 1e-9;

/// How the by-hand path gets `D(q) a + C(q, v) w + g(q)`: [`Matrices`]
/// from the emitted D, C, g (models written as D and g), or, for a chain
/// model, [`HandChain`]: a Newton–Euler recursion written by hand — for a
/// seven-joint arm nobody writes D and the Christoffel C by hand. A trait,
/// so that each model instantiates only the one it uses (the emitted
/// seven-joint C in nested duals takes ~10 min to compile at opt-level 1).
pub trait HandDynamics<const N: usize> {
    fn dynamics<T: DualNum<Primitive = f64> + Copy + fjctrl::Real>(
        &self,
        q: &[T; N],
        a: &[T; N],
        v: &[T; N],
        w: &[T; N],
    ) -> [T; N];
}

/// The emitted D, C, g of `M`.
pub struct Matrices<M>(pub std::marker::PhantomData<M>);

impl<M> Matrices<M> {
    pub fn new() -> Self {
        Matrices(std::marker::PhantomData)
    }
}

impl<M: ArmModel<N>, const N: usize> HandDynamics<N> for Matrices<M> {
    #[inline]
    fn dynamics<T: DualNum<Primitive = f64> + Copy + fjctrl::Real>(
        &self,
        q: &[T; N],
        a: &[T; N],
        v: &[T; N],
        w: &[T; N],
    ) -> [T; N] {
        let d = M::inertia(q);
        let c = M::coriolis(q, v);
        let grav = M::gravity(q);
        std::array::from_fn(|i| {
            let mut s = grav[i];
            for j in 0..N {
                s += d[i][j] * a[j] + c[i][j] * w[j];
            }
            s
        })
    }
}

impl<const N: usize> HandDynamics<N> for HandChain {
    #[inline]
    fn dynamics<T: DualNum<Primitive = f64> + Copy + fjctrl::Real>(
        &self,
        q: &[T; N],
        a: &[T; N],
        v: &[T; N],
        w: &[T; N],
    ) -> [T; N] {
        rnea::dynamics(self, q, a, v, w)
    }
}

/// The by-hand chain of `models/<name>.toml`.
pub fn hand_chain(name: &str) -> HandChain {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.toml"));
    let model = fjgen::model::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    HandChain::new(model.chain.as_ref().expect("a chain model"))
}

// ---------------------------------------------------------------- inputs

/// [`POINTS`] seeded inputs: q1 in ±π, x1 within ±0.5 of q1, p1 and p2 in
/// ±2, the reference and its four derivatives in ±1.
pub fn points<const N: usize>(seed: u64) -> Vec<LawInputs<f64, N>> {
    let mut r = Rng::new(seed);
    let pi = std::f64::consts::PI;
    (0..POINTS)
        .map(|_| {
            let q1: [f64; N] = r.array(-pi, pi);
            let dx: [f64; N] = r.array(-0.5, 0.5);
            LawInputs {
                q1,
                x1: std::array::from_fn(|i| q1[i] + dx[i]),
                p1: r.array(-2.0, 2.0),
                p2: r.array(-2.0, 2.0),
                q1d: r.array(-1.0, 1.0),
                q1d_dot: r.array(-1.0, 1.0),
                q1d_ddot: r.array(-1.0, 1.0),
                q1d_d3: r.array(-1.0, 1.0),
                q1d_d4: r.array(-1.0, 1.0),
            }
        })
        .collect()
}

fn mat_vec<const N: usize>(m: &[[f64; N]; N], v: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| {
        let mut s = 0.0;
        for j in 0..N {
            s += m[i][j] * v[j];
        }
        s
    })
}

// ---------------------------------------------------- explicit Jacobians

/// u, ṗ1, ṗ2 from the emitted α1, α2 and the explicit Jacobians of α2, by
/// the contract's formulas (v after eq 29, ρ2, u eq 28, ṗ2 eq 24, ṗ1 eq 11).
/// The Jacobians of α1 are not needed: the emitted α2 already holds ρ1.
/// `None` for a model that does not emit the explicit partials.
#[inline]
pub fn explicit<M: ArmModel<N>, const N: usize>(
    x: &LawInputs<f64, N>,
    g: &Gains<f64, N>,
) -> Option<ControlOutput<f64, N>> {
    let (k, j, b) = (M::STIFFNESS, M::ACTUATOR_INERTIA, M::ACTUATOR_DAMPING);
    let [d_q1, d_x1, d_q1d, d_q1d_dot, d_q1d_ddot, d_q1d_d3, d_p1] = M::alpha2_partials(x, g)?;
    let a1 = M::alpha1(x, g);
    let a2 = M::alpha2(x, g);
    let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
    let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1[i] * e1[i]);
    let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1[i] * e1[i]);
    let p1_dot: [f64; N] =
        std::array::from_fn(|i| -g.l1[i] * r1_hat[i] + g.l1[i] * g.lambda1[i] * e1[i]);
    let z1: [f64; N] = std::array::from_fn(|i| x.x1[i] - a1[i]);
    let x2_hat: [f64; N] = std::array::from_fn(|i| x.p2[i] + g.l2[i] * x.x1[i]);
    let z2: [f64; N] = std::array::from_fn(|i| x2_hat[i] - a2[i]);
    let d_x1_z2 = mat_vec(&d_x1, &z2);
    let v: [f64; N] = std::array::from_fn(|i| z1[i] - d_x1_z2[i] + g.l2[i] * z2[i]);
    let terms = [
        mat_vec(&d_q1, &v1),
        mat_vec(&d_q1d, &x.q1d_dot),
        mat_vec(&d_q1d_dot, &x.q1d_ddot),
        mat_vec(&d_q1d_ddot, &x.q1d_d3),
        mat_vec(&d_q1d_d3, &x.q1d_d4),
        mat_vec(&d_p1, &p1_dot),
    ];
    let rho2: [f64; N] = std::array::from_fn(|i| {
        let mut s = (k[i] * (x.x1[i] - x.q1[i]) + b[i] * x2_hat[i]) / j[i] - v[i];
        for t in &terms {
            s += t[i];
        }
        s
    });
    let d_q1_r1 = mat_vec(&d_q1, &r1_hat);
    let d_x1_x2 = mat_vec(&d_x1, &x2_hat);
    let u: [f64; N] = std::array::from_fn(|i| {
        j[i] * (-z1[i] - g.k2[i] * z2[i] + d_q1_r1[i] + d_x1_x2[i] + rho2[i])
    });
    let p2_dot: [f64; N] = std::array::from_fn(|i| {
        k[i] / j[i] * (x.q1[i] - x.x1[i]) - (b[i] / j[i] + g.l2[i]) * x2_hat[i] + u[i] / j[i] + v[i]
    });
    Some(ControlOutput {
        u,
        p1_dot,
        p2_dot,
        v,
    })
}

// ------------------------------------------------------- by hand, num-dual

/// A value with its direction: the dual number `v + d ε`.
#[inline]
fn seed<T: DualNum<Primitive = f64> + Copy, const N: usize>(
    v: &[T; N],
    d: &[T; N],
) -> [Dual<T>; N] {
    std::array::from_fn(|i| Dual::new(v[i], d[i]))
}

#[inline]
fn constant<T: DualNum<Primitive = f64> + Copy, const N: usize>(v: &[T; N]) -> [Dual<T>; N] {
    std::array::from_fn(|i| Dual::from_re(v[i]))
}

/// α1 by eq (9), on the model's D, C, g, for any num-dual scalar:
/// α1 = q1 + K⁻¹ [D(q1)(q̈1d − λ1 r̂1 + λ1² e1) + C(q1, q̂̇1) v1 + g(q1) − kd r̂1].
#[inline]
pub fn alpha1_by_hand<M, H: HandDynamics<N>, T, const N: usize>(
    hand: &H,
    x: &LawInputs<T, N>,
    g: &Gains<f64, N>,
) -> [T; N]
where
    M: ArmModel<N>,
    T: DualNum<Primitive = f64> + Copy + fjctrl::Real,
{
    let e1: [T; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
    let r1_hat: [T; N] = std::array::from_fn(|i| x.p1[i] + e1[i] * g.l1[i]);
    let v1: [T; N] = std::array::from_fn(|i| x.q1d_dot[i] - e1[i] * g.lambda1[i]);
    let q1_dot_hat: [T; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
    let a: [T; N] = std::array::from_fn(|i| {
        x.q1d_ddot[i] - r1_hat[i] * g.lambda1[i] + e1[i] * (g.lambda1[i] * g.lambda1[i])
    });
    let dynamics = hand.dynamics(&x.q1, &a, &q1_dot_hat, &v1);
    std::array::from_fn(|i| x.q1[i] + (dynamics[i] - r1_hat[i] * g.kd[i]) / M::STIFFNESS[i])
}

/// (α1, α2) with α2 by eq (21): α2 = −r̂1 − k1 z1 + (∂α1/∂q1 r̂1 + ρ1), where
/// the bracket is the derivative of α1 along (q1: q̂̇1, q1d: q̇1d, q̇1d: q̈1d,
/// q̈1d: q1d⁽³⁾, p1: ṗ1) — one forward pass of α1 in `Dual<T>`.
#[inline]
pub fn alpha2_by_hand<M, H: HandDynamics<N>, T, const N: usize>(
    hand: &H,
    x: &LawInputs<T, N>,
    g: &Gains<f64, N>,
) -> ([T; N], [T; N])
where
    M: ArmModel<N>,
    T: DualNum<Primitive = f64> + Copy + fjctrl::Real,
{
    let e1: [T; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
    let r1_hat: [T; N] = std::array::from_fn(|i| x.p1[i] + e1[i] * g.l1[i]);
    let v1: [T; N] = std::array::from_fn(|i| x.q1d_dot[i] - e1[i] * g.lambda1[i]);
    let q1_dot_hat: [T; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
    let p1_dot: [T; N] =
        std::array::from_fn(|i| e1[i] * (g.l1[i] * g.lambda1[i]) - r1_hat[i] * g.l1[i]);
    let along = LawInputs {
        q1: seed(&x.q1, &q1_dot_hat),
        x1: constant(&x.x1),
        p1: seed(&x.p1, &p1_dot),
        p2: constant(&x.p2),
        q1d: seed(&x.q1d, &x.q1d_dot),
        q1d_dot: seed(&x.q1d_dot, &x.q1d_ddot),
        q1d_ddot: seed(&x.q1d_ddot, &x.q1d_d3),
        q1d_d3: constant(&x.q1d_d3),
        q1d_d4: constant(&x.q1d_d4),
    };
    let a1 = alpha1_by_hand::<M, H, Dual<T>, N>(hand, &along, g);
    let alpha1: [T; N] = std::array::from_fn(|i| a1[i].re);
    let alpha2 = std::array::from_fn(|i| -r1_hat[i] - (x.x1[i] - alpha1[i]) * g.k1[i] + a1[i].eps);
    (alpha1, alpha2)
}

/// u, ṗ1, ṗ2 by hand: α2 evaluated once in `Dual64` along (q1: q̂̇1, x1: x̂2,
/// q1d…q1d⁽³⁾: their next derivatives, p1: ṗ1) — α2's own derivative of α1
/// then runs in `Dual<Dual64>` — gives
/// w = ∂α2/∂q1 q̂̇1 + ∂α2/∂x1 x̂2 + Σ ∂α2/∂(reference) · next + ∂α2/∂p1 ṗ1, and
/// u = J(−z1 − k2 z2 − v + w) + K(x1 − q1) + B x̂2 (eq 28 with ρ2 expanded);
/// v = z1 + (k1 + l2) z2, since x1 enters α2 only through −k1 z1 (eq 21).
#[inline]
pub fn control_by_hand<M: ArmModel<N>, H: HandDynamics<N>, const N: usize>(
    hand: &H,
    x: &LawInputs<f64, N>,
    g: &Gains<f64, N>,
) -> ControlOutput<f64, N> {
    let (k, j, b) = (M::STIFFNESS, M::ACTUATOR_INERTIA, M::ACTUATOR_DAMPING);
    let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
    let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1[i] * e1[i]);
    let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1[i] * e1[i]);
    let q1_dot_hat: [f64; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
    let p1_dot: [f64; N] =
        std::array::from_fn(|i| -g.l1[i] * r1_hat[i] + g.l1[i] * g.lambda1[i] * e1[i]);
    let x2_hat: [f64; N] = std::array::from_fn(|i| x.p2[i] + g.l2[i] * x.x1[i]);
    let along: LawInputs<Dual64, N> = LawInputs {
        q1: seed(&x.q1, &q1_dot_hat),
        x1: seed(&x.x1, &x2_hat),
        p1: seed(&x.p1, &p1_dot),
        p2: constant(&x.p2),
        q1d: seed(&x.q1d, &x.q1d_dot),
        q1d_dot: seed(&x.q1d_dot, &x.q1d_ddot),
        q1d_ddot: seed(&x.q1d_ddot, &x.q1d_d3),
        q1d_d3: seed(&x.q1d_d3, &x.q1d_d4),
        q1d_d4: constant(&x.q1d_d4),
    };
    let (a1, a2) = alpha2_by_hand::<M, H, Dual64, N>(hand, &along, g);
    let z1: [f64; N] = std::array::from_fn(|i| x.x1[i] - a1[i].re);
    let z2: [f64; N] = std::array::from_fn(|i| x2_hat[i] - a2[i].re);
    let v: [f64; N] = std::array::from_fn(|i| z1[i] + (g.k1[i] + g.l2[i]) * z2[i]);
    let u: [f64; N] = std::array::from_fn(|i| {
        j[i] * (-z1[i] - g.k2[i] * z2[i] - v[i] + a2[i].eps)
            + k[i] * (x.x1[i] - x.q1[i])
            + b[i] * x2_hat[i]
    });
    let p2_dot: [f64; N] = std::array::from_fn(|i| {
        k[i] / j[i] * (x.q1[i] - x.x1[i]) - (b[i] / j[i] + g.l2[i]) * x2_hat[i] + u[i] / j[i] + v[i]
    });
    ControlOutput {
        u,
        p1_dot,
        p2_dot,
        v,
    }
}

// -------------------------------------------------------------- agreement

/// The worst relative difference |a − b| / max(|a|, |b|, 1) between the
/// outputs of two paths.
pub fn rel_diff<const N: usize>(a: &ControlOutput<f64, N>, b: &ControlOutput<f64, N>) -> f64 {
    let mut worst = 0.0f64;
    for ((_, x), (_, y)) in a.fields().into_iter().zip(b.fields()) {
        for i in 0..N {
            let d = (x[i] - y[i]).abs() / x[i].abs().max(y[i].abs()).max(1.0);
            // NaN must fail, not pass.
            worst = if d.is_nan() {
                f64::INFINITY
            } else {
                worst.max(d)
            };
        }
    }
    worst
}

/// Asserts that the explicit (where the model emits the partials) and
/// by-hand paths give the fast path's u, ṗ1, ṗ2 to [`REL`] at every point;
/// returns the worst differences (explicit — `None` without partials —,
/// by hand).
pub fn check_agreement<M: ArmModel<N>, H: HandDynamics<N>, const N: usize>(
    hand: &H,
    pts: &[LawInputs<f64, N>],
    g: &Gains<f64, N>,
) -> (Option<f64>, f64) {
    let (mut worst_e, mut worst_h) = (None::<f64>, 0.0f64);
    for x in pts {
        let fast = M::control(x, g);
        if let Some(e) = explicit::<M, N>(x, g) {
            let de = rel_diff(&fast, &e);
            assert!(
                de <= REL,
                "{}: explicit path differs from m::control by {de:e} at {x:?}\nfast {fast:?}\nexplicit {e:?}",
                M::NAME
            );
            worst_e = Some(worst_e.unwrap_or(0.0).max(de));
        }
        let h = control_by_hand::<M, H, N>(hand, x, g);
        let dh = rel_diff(&fast, &h);
        assert!(
            dh <= REL,
            "{}: by-hand num-dual path differs from m::control by {dh:e} at {x:?}\nfast {fast:?}\nby hand {h:?}",
            M::NAME
        );
        worst_h = worst_h.max(dh);
    }
    (worst_e, worst_h)
}
