//! Reference trajectories `q1d(t)`: what each joint's reference is and
//! when one is valid, and [`ReferenceSample`], the one shape of a sample
//! (q1d and its four derivatives). Sampling a trajectory is
//! `fjctrl::reference`'s.

use core::fmt;

/// Largest magnitude of the fourth derivative of the point-to-point shape
/// `s(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹` on `[0, 1]` is below this
/// bound: a reference whose fourth derivative would overflow is refused.
pub const S4_ABS_BOUND: f64 = 1.0e3;

/// One joint's reference trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointReference {
    /// q(t) = offset + amplitude · sin(omega · t + phase); omega in rad/s.
    Sinusoid {
        /// Amplitude of the oscillation (same unit as `q`).
        amplitude: f64,
        /// Angular frequency in rad/s.
        omega: f64,
        /// Phase in rad.
        phase: f64,
        /// Constant offset added to the oscillation.
        offset: f64,
    },
    /// Rest-to-rest motion from `from` to `to`, starting at time `start`,
    /// lasting `duration` > 0 s, shaped by the degree-9 polynomial
    /// s(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹ (τ = (t − start)/duration
    /// ∈ [0, 1]), whose derivatives 1..4 vanish at both ends, so the fourth
    /// derivative is continuous everywhere. Holds `from` before `start` and
    /// `to` after the end.
    PointToPoint {
        /// Position held before `start`.
        from: f64,
        /// Position held after `start + duration`.
        to: f64,
        /// Time at which the motion begins, in s.
        start: f64,
        /// Length of the motion in s; must be > 0.
        duration: f64,
    },
    /// Constant set point.
    Constant {
        /// The position held at all times.
        value: f64,
    },
}

/// Names of a reference sample's parts, in [`ReferenceSample::fields`]
/// order: q1d and its first four time derivatives, spelled as the law's
/// inputs ([`crate::INPUT_NAMES`]) spell them.
pub const REFERENCE_NAMES: [&str; 5] = ["q1d", "q1d_dot", "q1d_ddot", "q1d_d3", "q1d_d4"];

/// The reference q1d and its first four time derivatives at one instant,
/// what the law reads of the reference (eq 9 to eq 28 differentiate q1d up
/// to q1d⁽⁴⁾). One `V` each: `f64` for one joint, `[f64; N]` in the
/// controller, `Vec<f64>` in the simulator and the Python module, `&[f64]`
/// at a run-time boundary. `repr(C)`, as [`crate::LawInputs`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(C)]
pub struct ReferenceSample<V> {
    /// The reference position q1d.
    pub q1d: V,
    /// q̇1d.
    pub q1d_dot: V,
    /// q̈1d.
    pub q1d_ddot: V,
    /// q1d⁽³⁾.
    pub q1d_d3: V,
    /// q1d⁽⁴⁾.
    pub q1d_d4: V,
}

impl<V> ReferenceSample<V> {
    /// From the parts in [`REFERENCE_NAMES`] order.
    pub fn from_array([q1d, q1d_dot, q1d_ddot, q1d_d3, q1d_d4]: [V; 5]) -> Self {
        ReferenceSample {
            q1d,
            q1d_dot,
            q1d_ddot,
            q1d_d3,
            q1d_d4,
        }
    }

    /// The parts in [`REFERENCE_NAMES`] order.
    pub fn to_array(self) -> [V; 5] {
        [
            self.q1d,
            self.q1d_dot,
            self.q1d_ddot,
            self.q1d_d3,
            self.q1d_d4,
        ]
    }

    /// `(name, part)` for each part, in [`REFERENCE_NAMES`] order.
    pub fn fields(&self) -> [(&'static str, &V); 5] {
        [
            ("q1d", &self.q1d),
            ("q1d_dot", &self.q1d_dot),
            ("q1d_ddot", &self.q1d_ddot),
            ("q1d_d3", &self.q1d_d3),
            ("q1d_d4", &self.q1d_d4),
        ]
    }

    /// Each part mapped through `f`.
    pub fn map<W>(self, f: impl FnMut(V) -> W) -> ReferenceSample<W> {
        ReferenceSample::from_array(self.to_array().map(f))
    }

    /// Each part by reference.
    pub fn as_ref<E: ?Sized>(&self) -> ReferenceSample<&E>
    where
        V: AsRef<E>,
    {
        ReferenceSample {
            q1d: self.q1d.as_ref(),
            q1d_dot: self.q1d_dot.as_ref(),
            q1d_ddot: self.q1d_ddot.as_ref(),
            q1d_d3: self.q1d_d3.as_ref(),
            q1d_d4: self.q1d_d4.as_ref(),
        }
    }

    /// Each part by mutable reference.
    pub fn as_mut<E: ?Sized>(&mut self) -> ReferenceSample<&mut E>
    where
        V: AsMut<E>,
    {
        ReferenceSample {
            q1d: self.q1d.as_mut(),
            q1d_dot: self.q1d_dot.as_mut(),
            q1d_ddot: self.q1d_ddot.as_mut(),
            q1d_d3: self.q1d_d3.as_mut(),
            q1d_d4: self.q1d_d4.as_mut(),
        }
    }
}

impl<T: Copy> ReferenceSample<T> {
    /// The same sample on each of `N` joints.
    pub fn per_joint<const N: usize>(self) -> ReferenceSample<[T; N]> {
        self.map(|v| [v; N])
    }
}

impl<V: AsMut<[f64]>> ReferenceSample<V> {
    /// Sets joint `i`'s entries to `s` (nothing past the last joint).
    pub fn set_joint(&mut self, i: usize, s: ReferenceSample<f64>) {
        let parts = self.as_mut::<[f64]>().to_array();
        for (part, value) in parts.into_iter().zip(s.to_array()) {
            if let Some(slot) = part.get_mut(i) {
                *slot = value;
            }
        }
    }
}

/// Why a [`JointReference`] cannot be tracked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceError {
    /// A parameter is NaN or infinite.
    NotFinite {
        /// The parameter (`"omega"`, `"duration"`, …).
        field: &'static str,
    },
    /// A point-to-point `duration` is not > 0.
    DurationNotPositive,
    /// A point-to-point end time `start + duration` overflows.
    EndOverflows,
    /// The fourth derivative (which the law reads) would overflow: a huge
    /// amplitude with a huge `omega`, or a move too short for its size.
    DerivativesOverflow {
        /// The parameter that makes it so (`"omega"` or `"duration"`).
        field: &'static str,
    },
}

impl ReferenceError {
    /// The parameter the error is about.
    pub fn field(&self) -> &'static str {
        match self {
            ReferenceError::NotFinite { field } | ReferenceError::DerivativesOverflow { field } => {
                field
            }
            ReferenceError::DurationNotPositive | ReferenceError::EndOverflows => "duration",
        }
    }
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReferenceError::NotFinite { field } => write!(f, "`{field}` is not finite"),
            ReferenceError::DurationNotPositive => {
                f.write_str("point-to-point `duration` must be > 0")
            }
            ReferenceError::EndOverflows => {
                f.write_str("point-to-point end time `start + duration` overflows")
            }
            ReferenceError::DerivativesOverflow { field: "omega" } => f.write_str(
                "sinusoid derivatives overflow (amplitude · omega⁴ is not a finite number)",
            ),
            ReferenceError::DerivativesOverflow { .. } => f.write_str(
                "point-to-point derivatives overflow (`duration` too short for the move)",
            ),
        }
    }
}

impl core::error::Error for ReferenceError {}

impl JointReference {
    /// The reference's kind as model files write it.
    pub fn kind(&self) -> &'static str {
        match self {
            JointReference::Sinusoid { .. } => "sinusoid",
            JointReference::PointToPoint { .. } => "point_to_point",
            JointReference::Constant { .. } => "constant",
        }
    }

    /// Checks that the reference can be tracked: every parameter finite, a
    /// point-to-point `duration` > 0, and no derivative up to the fourth
    /// overflowing. The one validation of a reference: the model loader,
    /// the controller and the simulator all call it.
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        let finite = |field: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ReferenceError::NotFinite { field })
            }
        };
        match *self {
            JointReference::Sinusoid {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                finite("amplitude", amplitude)?;
                finite("omega", omega)?;
                finite("phase", phase)?;
                finite("offset", offset)?;
                let w = omega.abs();
                let a4 = amplitude.abs() * w * w * w * w;
                if !a4.is_finite() || !(offset.abs() + amplitude.abs()).is_finite() {
                    return Err(ReferenceError::DerivativesOverflow { field: "omega" });
                }
                Ok(())
            }
            JointReference::PointToPoint {
                from,
                to,
                start,
                duration,
            } => {
                finite("from", from)?;
                finite("to", to)?;
                finite("start", start)?;
                finite("duration", duration)?;
                if duration <= 0.0 {
                    return Err(ReferenceError::DurationNotPositive);
                }
                if !(start + duration).is_finite() {
                    return Err(ReferenceError::EndOverflows);
                }
                let inv = 1.0 / duration;
                let k4 = (to - from).abs() * inv * inv * inv * inv * S4_ABS_BOUND;
                if !k4.is_finite() {
                    return Err(ReferenceError::DerivativesOverflow { field: "duration" });
                }
                Ok(())
            }
            JointReference::Constant { value } => finite("value", value),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_rejects_what_cannot_be_tracked() {
        let sin = |amplitude, omega| JointReference::Sinusoid {
            amplitude,
            omega,
            phase: 0.0,
            offset: 0.0,
        };
        assert_eq!(sin(1.0, 2.0).validate(), Ok(()));
        assert_eq!(
            sin(f64::NAN, 1.0).validate(),
            Err(ReferenceError::NotFinite { field: "amplitude" })
        );
        assert_eq!(
            sin(1e300, 1e10).validate(),
            Err(ReferenceError::DerivativesOverflow { field: "omega" })
        );
        let p2p = |duration| JointReference::PointToPoint {
            from: 0.0,
            to: 1.0,
            start: 0.0,
            duration,
        };
        assert_eq!(p2p(2.0).validate(), Ok(()));
        assert_eq!(
            p2p(0.0).validate(),
            Err(ReferenceError::DurationNotPositive)
        );
        assert_eq!(
            p2p(1e-80).validate(),
            Err(ReferenceError::DerivativesOverflow { field: "duration" })
        );
        assert_eq!(p2p(1e-80).validate().unwrap_err().field(), "duration");
        assert_eq!(
            JointReference::Constant {
                value: f64::INFINITY
            }
            .validate(),
            Err(ReferenceError::NotFinite { field: "value" })
        );
    }
}
