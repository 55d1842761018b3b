//! Reference trajectories `q1d(t)` for the tracking controllers.
//!
//! The position-only backstepping law for a flexible-joint arm needs the
//! link-side reference together with its first four time derivatives
//! (`q1d`, `q̇1d`, `q̈1d`, `q1d⁽³⁾`, `q1d⁽⁴⁾`). Every trajectory in this module
//! therefore returns all five quantities in closed form — no numerical
//! differentiation is involved.
//!
//! Everything here is allocation-free, panic-free and usable in `#![no_std]`
//! builds: transcendental functions come from [`libm`].
//!
//! # Example
//! ```
//! use fjctrl::reference::{JointReference, Reference, Sample};
//!
//! let r = Reference::new([
//!     JointReference::Sinusoid { amplitude: 0.5, omega: 2.0, phase: 0.0, offset: 0.1 },
//!     JointReference::PointToPoint { from: 0.0, to: 1.0, start: 0.5, duration: 2.0 },
//! ]);
//! assert!(r.validate().is_ok());
//! let s = r.sample(1.0);
//! let _ = (s.q1d, s.q1d_dot, s.q1d_ddot, s.q1d_d3, s.q1d_d4);
//! ```

pub use fjcore::{JointReference, ReferenceError, ReferenceSample};

/// Coefficients of `s(τ)`, ascending powers `τ⁰ … τ⁹`.
const S0: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
/// Coefficients of `s'(τ)`, ascending powers `τ⁰ … τ⁸`.
const S1: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 630.0, -2520.0, 3780.0, -2520.0, 630.0];
/// Coefficients of `s''(τ)`, ascending powers `τ⁰ … τ⁷`.
const S2: [f64; 8] = [
    0.0, 0.0, 0.0, 2520.0, -12_600.0, 22_680.0, -17_640.0, 5040.0,
];
/// Coefficients of `s'''(τ)`, ascending powers `τ⁰ … τ⁶`.
const S3: [f64; 7] = [0.0, 0.0, 7560.0, -50_400.0, 113_400.0, -105_840.0, 35_280.0];
/// Coefficients of `s''''(τ)`, ascending powers `τ⁰ … τ⁵`.
const S4: [f64; 6] = [0.0, 15_120.0, -151_200.0, 453_600.0, -529_200.0, 211_680.0];

/// Evaluates the polynomial with ascending coefficients `c` at `x` by Horner's rule.
#[inline]
fn horner(c: &[f64], x: f64) -> f64 {
    let mut acc = 0.0;
    for &ck in c.iter().rev() {
        acc = acc * x + ck;
    }
    acc
}

/// Sampling a reference: its value and first four time derivatives.
pub trait Sample {
    /// The reference and its first four time derivatives at time `t` (s).
    ///
    /// Never panics and never allocates. Parameters that fail
    /// [`JointReference::validate`] give unspecified (possibly non-finite)
    /// numbers, and a NaN `t` yields NaN for time-varying references.
    fn sample(&self, t: f64) -> ReferenceSample<f64>;
}

impl Sample for JointReference {
    fn sample(&self, t: f64) -> ReferenceSample<f64> {
        match *self {
            JointReference::Sinusoid {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                let theta = omega * t + phase;
                let (s, c) = (libm::sin(theta), libm::cos(theta));
                let a1 = amplitude * omega;
                let a2 = a1 * omega;
                let a3 = a2 * omega;
                let a4 = a3 * omega;
                ReferenceSample {
                    q1d: offset + amplitude * s,
                    q1d_dot: a1 * c,
                    q1d_ddot: -a2 * s,
                    q1d_d3: -a3 * c,
                    q1d_d4: a4 * s,
                }
            }
            JointReference::PointToPoint {
                from,
                to,
                start,
                duration,
            } => {
                let tau = (t - start) / duration;
                if tau <= 0.0 {
                    ReferenceSample {
                        q1d: from,
                        ..ReferenceSample::default()
                    }
                } else if tau >= 1.0 {
                    ReferenceSample {
                        q1d: to,
                        ..ReferenceSample::default()
                    }
                } else {
                    // Chain rule: d^k/dt^k [from + Δ s(τ)] = Δ / duration^k · s^(k)(τ).
                    let inv = 1.0 / duration;
                    let k0 = to - from;
                    let k1 = k0 * inv;
                    let k2 = k1 * inv;
                    let k3 = k2 * inv;
                    let k4 = k3 * inv;
                    ReferenceSample {
                        q1d: from + k0 * horner(&S0, tau),
                        q1d_dot: k1 * horner(&S1, tau),
                        q1d_ddot: k2 * horner(&S2, tau),
                        q1d_d3: k3 * horner(&S3, tau),
                        q1d_d4: k4 * horner(&S4, tau),
                    }
                }
            }
            JointReference::Constant { value } => ReferenceSample {
                q1d: value,
                ..ReferenceSample::default()
            },
        }
    }
}

/// The reference of an n-joint arm: one [`JointReference`] per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<const N: usize> {
    /// Per-joint references, indexed by joint.
    pub joints: [JointReference; N],
}

impl<const N: usize> Reference<N> {
    /// Builds a reference from one [`JointReference`] per joint.
    #[must_use]
    pub const fn new(joints: [JointReference; N]) -> Self {
        Self { joints }
    }

    /// All joints the same sinusoid.
    ///
    /// Each joint follows `offset + amplitude * sin(omega * t + phase)`.
    #[must_use]
    pub const fn sinusoid_all(amplitude: f64, omega: f64, phase: f64, offset: f64) -> Self {
        Self {
            joints: [JointReference::Sinusoid {
                amplitude,
                omega,
                phase,
                offset,
            }; N],
        }
    }

    /// Evaluates every joint's reference and its first four derivatives at time `t` (s).
    #[must_use]
    pub fn sample(&self, t: f64) -> ReferenceSample<[f64; N]> {
        let mut out = ReferenceSample::<f64>::default().per_joint::<N>();
        self.sample_into(t, &mut out);
        out
    }

    /// [`Reference::sample`] into `out` (any per-joint storage; joints past
    /// the shorter of the two are left alone).
    pub fn sample_into<V: AsMut<[f64]>>(&self, t: f64, out: &mut ReferenceSample<V>) {
        for (i, joint) in self.joints.iter().enumerate() {
            out.set_joint(i, joint.sample(t));
        }
    }

    /// Validates every joint (see [`JointReference::validate`]).
    ///
    /// # Errors
    /// `(joint index, what is wrong)` for the first joint that fails.
    pub fn validate(&self) -> Result<(), (usize, ReferenceError)> {
        for (i, joint) in self.joints.iter().enumerate() {
            joint.validate().map_err(|e| (i, e))?;
        }
        Ok(())
    }
}

impl<const N: usize> AsRef<[JointReference]> for Reference<N> {
    fn as_ref(&self) -> &[JointReference] {
        &self.joints
    }
}

#[cfg(test)]
mod tests;
