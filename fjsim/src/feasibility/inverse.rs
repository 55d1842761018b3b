//! The flexible-joint inverse dynamics of a reference: the motor position
//! and torque that make the link follow `q(t)` exactly.
//!
//! From eq 1 (`D(q) q̈ + C(q, q̇) q̇ + g(q) = K (x1 − q)`) the spring torque
//! is `τ = D(q) q̈ + C(q, q̇) q̇ + g(q)` and the motor position
//! `x1 = q + K⁻¹ τ`; from eq 2 (`J ẍ1 + B ẋ1 + K (x1 − q) = u`)
//!
//! ```text
//! u = J (q̈ + K⁻¹ τ̈) + B (q̇ + K⁻¹ τ̇) + τ.
//! ```
//!
//! # τ̇ and τ̈
//! [`crate::Plant`] gives the values of D, C and g only, so τ̇ and τ̈ are
//! central differences, but along the reference's Taylor jet rather than
//! along the reference itself: with
//! `Q(s) = q + s q̇ + ½ s² q̈`, `V(s) = q̇ + s q̈ + ½ s² q⁽³⁾`,
//! `A(s) = q̈ + s q⁽³⁾ + ½ s² q⁽⁴⁾` (all at t), the function
//! `H(s) = D(Q) A + C(Q, V) V + g(Q)` agrees with `τ(t + s)` to second
//! order, so `H'(0) = τ̇(t)` and `H''(0) = τ̈(t)` exactly. H is as smooth
//! as D, C and g, whatever the reference does at a knot (its fifth
//! derivative jumps there), so a stencil never straddles a kink. The
//! stencils are the five-point ones, fourth order:
//!
//! ```text
//! τ̇ ≈ (H(−2s) − 8 H(−s) + 8 H(s) − H(2s)) / (12 s)
//! τ̈ ≈ (−H(−2s) + 16 H(−s) − 30 H(0) + 16 H(s) − H(2s)) / (12 s²)
//! ```
//!
//! with the step `s = JET_STEP / ω`, where
//! `ω = max_j max(|q̇_j|, |q̈_j|^½, |q⁽³⁾_j|^⅓, |q⁽⁴⁾_j|^¼)` (1/s, positions
//! in rad): the jet then moves every joint by at most about
//! [`JET_STEP`] rad, so the truncation error is `O(JET_STEP⁴)` and the
//! rounding error `O(ε / JET_STEP²)` relative to the terms of τ̈, whatever
//! the trajectory's speed. `s` is at most 1 s (a reference at rest: H is
//! then a polynomial of degree ≤ 4 in s, which the stencils differentiate
//! exactly). Measured against num-dual's exact derivatives of the Panda's
//! D, C, g along a sinusoid per joint (`tests.rs`): τ̇ to 4.6e-12 and τ̈
//! to 4.8e-10 of their largest values, u to 3.0e-13 (N·m per N·m).

use crate::{Plant, Sample};

/// How far (rad) the jet moves the fastest joint per difference step; see
/// the module docs.
pub const JET_STEP: f64 = 2e-3;

/// The longest difference step, s.
const MAX_STEP: f64 = 1.0;

/// The inverse dynamics at one time, per joint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InverseSample {
    /// τ = D q̈ + C q̇ + g = K (x1 − q), N·m (eq 1).
    pub tau: Vec<f64>,
    /// τ̇, N·m/s.
    pub tau_dot: Vec<f64>,
    /// τ̈, N·m/s².
    pub tau_ddot: Vec<f64>,
    /// x1 = q + K⁻¹ τ, the motor position (link side), rad.
    pub x1: Vec<f64>,
    /// ẋ1 = q̇ + K⁻¹ τ̇, rad/s.
    pub x1_dot: Vec<f64>,
    /// ẍ1 = q̈ + K⁻¹ τ̈, rad/s².
    pub x1_ddot: Vec<f64>,
    /// u = J ẍ1 + B ẋ1 + K (x1 − q), N·m (eq 2).
    pub u: Vec<f64>,
}

impl InverseSample {
    /// All zeros, for `n` joints.
    pub fn zeros(n: usize) -> InverseSample {
        let z = || vec![0.0; n];
        InverseSample {
            tau: z(),
            tau_dot: z(),
            tau_ddot: z(),
            x1: z(),
            x1_dot: z(),
            x1_ddot: z(),
            u: z(),
        }
    }

    /// Every part resized to `n` entries.
    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.tau,
            &mut self.tau_dot,
            &mut self.tau_ddot,
            &mut self.x1,
            &mut self.x1_dot,
            &mut self.x1_ddot,
            &mut self.u,
        ] {
            v.resize(n, 0.0);
        }
    }
}

/// A plant with the work buffers of the inverse dynamics: evaluating it
/// allocates nothing.
pub struct InverseDynamics<'a> {
    plant: &'a dyn Plant,
    n: usize,
    d: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// H at −2s, −s, 0, s, 2s.
    h: [Vec<f64>; 5],
}

impl<'a> InverseDynamics<'a> {
    /// The inverse dynamics of `plant`.
    pub fn new(plant: &'a dyn Plant) -> Self {
        let n = plant.n();
        InverseDynamics {
            plant,
            n,
            d: vec![0.0; n * n],
            c: vec![0.0; n * n],
            g: vec![0.0; n],
            q: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            h: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// Joints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The plant.
    pub fn plant(&self) -> &'a dyn Plant {
        self.plant
    }

    /// `D(q) a + C(q, v) v + g(q)` into `out`, from the buffers q, v, a.
    fn tau_into(&mut self, out_index: usize) {
        let n = self.n;
        self.plant.inertia(&self.q, &mut self.d);
        self.plant.coriolis(&self.q, &self.v, &mut self.c);
        self.plant.gravity(&self.q, &mut self.g);
        let rows = self.d.chunks_exact(n).zip(self.c.chunks_exact(n));
        for ((out, (d, c)), g) in self.h[out_index].iter_mut().zip(rows).zip(&self.g) {
            let da: f64 = d.iter().zip(&self.a).map(|(d, a)| d * a).sum();
            let cv: f64 = c.iter().zip(&self.v).map(|(c, v)| c * v).sum();
            *out = da + cv + g;
        }
    }

    /// g(q) into `out` (the torque that holds the arm at rest at q).
    pub fn gravity(&self, q: &[f64], out: &mut [f64]) {
        self.plant.gravity(q, out);
    }

    /// The inverse dynamics of the reference sample `r` (its q1d and four
    /// derivatives, one entry per joint) into `out`. Non-finite inputs or
    /// plant values give non-finite outputs.
    pub fn eval(&mut self, r: &Sample, out: &mut InverseSample) {
        let n = self.n;
        out.resize(n);
        let omega = (0..n)
            .map(|j| {
                let at = |v: &Vec<f64>| v.get(j).copied().unwrap_or(f64::NAN).abs();
                at(&r.q1d_dot)
                    .max(at(&r.q1d_ddot).sqrt())
                    .max(at(&r.q1d_d3).cbrt())
                    .max(at(&r.q1d_d4).sqrt().sqrt())
            })
            .fold(0.0, f64::max);
        let s = if omega > JET_STEP / MAX_STEP {
            JET_STEP / omega
        } else {
            MAX_STEP
        };
        for (k, m) in [-2.0, -1.0, 0.0, 1.0, 2.0].into_iter().enumerate() {
            let sk = m * s;
            let half = 0.5 * sk * sk;
            for j in 0..n {
                let at = |v: &Vec<f64>| v.get(j).copied().unwrap_or(f64::NAN);
                let (q, dq, ddq, d3, d4) = (
                    at(&r.q1d),
                    at(&r.q1d_dot),
                    at(&r.q1d_ddot),
                    at(&r.q1d_d3),
                    at(&r.q1d_d4),
                );
                self.q[j] = q + sk * dq + half * ddq;
                self.v[j] = dq + sk * ddq + half * d3;
                self.a[j] = ddq + sk * d3 + half * d4;
            }
            self.tau_into(k);
        }
        let k = self.plant.stiffness();
        let jm = self.plant.actuator_inertia();
        let b = self.plant.actuator_damping();
        let h = &self.h;
        for i in 0..n {
            // The stencils on differences from H(0): a constant H gives
            // exactly zero, and the rounding of the sums is the smallest.
            let h0 = h[2][i];
            let (dm2, dm1, dp1, dp2) = (h[0][i] - h0, h[1][i] - h0, h[3][i] - h0, h[4][i] - h0);
            let tau_dot = (8.0 * (dp1 - dm1) - (dp2 - dm2)) / (12.0 * s);
            let tau_ddot = (16.0 * (dp1 + dm1) - (dp2 + dm2)) / (12.0 * s * s);
            let at = |v: &Vec<f64>| v.get(i).copied().unwrap_or(f64::NAN);
            let x1_dot = at(&r.q1d_dot) + tau_dot / k[i];
            let x1_ddot = at(&r.q1d_ddot) + tau_ddot / k[i];
            out.tau[i] = h0;
            out.tau_dot[i] = tau_dot;
            out.tau_ddot[i] = tau_ddot;
            out.x1[i] = at(&r.q1d) + h0 / k[i];
            out.x1_dot[i] = x1_dot;
            out.x1_ddot[i] = x1_ddot;
            // K (x1 − q) is τ itself (eq 1), so it is taken as τ rather
            // than as the difference of two nearly equal positions.
            out.u[i] = jm[i] * x1_ddot + b[i] * x1_dot + h0;
        }
    }
}

/// The inverse dynamics of `plant` at the reference sample `r`
/// ([`InverseDynamics::eval`], allocating its buffers).
pub fn inverse_dynamics(plant: &dyn Plant, r: &Sample) -> InverseSample {
    let mut out = InverseSample::zeros(plant.n());
    InverseDynamics::new(plant).eval(r, &mut out);
    out
}
