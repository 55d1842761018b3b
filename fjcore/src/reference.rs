//! Reference trajectories `q1d(t)`: what each joint's reference is and
//! when one is valid. Sampling them (the values and four derivatives the
//! law needs) is `fjctrl::reference`'s.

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
