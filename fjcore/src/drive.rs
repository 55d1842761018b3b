//! What a real drive adds to the plant of eqs 1–2: a delay between
//! computing a torque and the drive applying it, a delay on the readings,
//! and friction. A model file's `[drive]` table, the simulator's drive
//! options and the controller's compensation all use this one shape.

use core::fmt;

/// A real drive's delay and friction, over any per-joint storage
/// (`[f64; N]` in the controller crate, `Vec<f64>` in the generator and
/// simulator).
///
/// With friction the plant of eqs 1–2 becomes
///
/// ```text
/// D(q1) q̈1 + C(q1, q̇1) q̇1 + g(q1) + K (q1 − x1) + F_link(q̇1) = 0
/// J ẍ1 + B ẋ1 + K (x1 − q1) + F_motor(ẋ1)                    = u
/// F_motor,i(w) = motor_coulomb_i · tanh(w / friction_velocity)
/// F_link,i(w)  = link_coulomb_i · tanh(w / friction_velocity) + link_viscous_i · w
/// ```
///
/// every value on the link side of the gearbox, like K, J and B (B is
/// already the motor's viscous friction). The Coulomb term is regularised:
/// below `friction_velocity` it acts as a steep viscous damping
/// `coulomb / friction_velocity` instead of sticking, so a fixed- or
/// adaptive-step integrator meets a smooth right-hand side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive<V> {
    /// Actuation delay in control periods (≥ 0, whole periods plus a
    /// fraction): the torque computed at the sample t_k is applied from
    /// t_k + delay · T. A 1 kHz loop over EtherCAT, or ros2_control's
    /// read → update → write cycle, has 1.
    pub delay: f64,
    /// Measurement delay in control periods (≥ 0): the positions read at
    /// t_k are those of t_k − measurement_delay · T.
    pub measurement_delay: f64,
    /// Coulomb friction of each motor, N·m (≥ 0).
    pub motor_coulomb: V,
    /// Coulomb friction of each link joint, N·m (≥ 0).
    pub link_coulomb: V,
    /// Viscous friction of each link joint, N·m·s/rad (≥ 0).
    pub link_viscous: V,
    /// The regularisation velocity of the Coulomb terms, rad/s (> 0).
    pub friction_velocity: f64,
}

/// [`Drive::friction_velocity`] when a model file or option gives none,
/// rad/s: small against the motion of a tracking run, large enough that
/// the steepest damping it makes (`coulomb / friction_velocity`) stays
/// resolvable by the simulator's integrators.
pub const DEFAULT_FRICTION_VELOCITY: f64 = 1.0e-3;

/// The names of [`Drive`]'s per-joint fields, in declaration order.
pub const DRIVE_FRICTION_NAMES: [&str; 3] = ["motor_coulomb", "link_coulomb", "link_viscous"];

impl<V> Drive<V> {
    /// The same drive over other storage.
    pub fn map<W>(self, mut f: impl FnMut(V) -> W) -> Drive<W> {
        Drive {
            delay: self.delay,
            measurement_delay: self.measurement_delay,
            motor_coulomb: f(self.motor_coulomb),
            link_coulomb: f(self.link_coulomb),
            link_viscous: f(self.link_viscous),
            friction_velocity: self.friction_velocity,
        }
    }

    /// Each per-joint field by reference (e.g. `Drive<&[f64]>` of
    /// `Drive<[f64; N]>`).
    pub fn as_ref<E: ?Sized>(&self) -> Drive<&E>
    where
        V: AsRef<E>,
    {
        Drive {
            delay: self.delay,
            measurement_delay: self.measurement_delay,
            motor_coulomb: self.motor_coulomb.as_ref(),
            link_coulomb: self.link_coulomb.as_ref(),
            link_viscous: self.link_viscous.as_ref(),
            friction_velocity: self.friction_velocity,
        }
    }

    /// The per-joint fields by name ([`DRIVE_FRICTION_NAMES`]).
    pub fn friction_fields(&self) -> [(&'static str, &V); 3] {
        [
            (DRIVE_FRICTION_NAMES[0], &self.motor_coulomb),
            (DRIVE_FRICTION_NAMES[1], &self.link_coulomb),
            (DRIVE_FRICTION_NAMES[2], &self.link_viscous),
        ]
    }
}

impl<V: AsRef<[f64]>> Drive<V> {
    /// True when the drive has no friction on any joint.
    pub fn is_frictionless(&self) -> bool {
        self.friction_fields()
            .iter()
            .all(|(_, v)| v.as_ref().iter().all(|x| *x == 0.0))
    }

    /// Checks every value: delays finite and ≥ 0, friction finite and ≥ 0
    /// with one entry per joint, `friction_velocity` finite and > 0.
    ///
    /// # Errors
    /// The first value that is not so.
    pub fn validate(&self, joints: usize) -> Result<(), DriveError> {
        for (field, v) in [
            ("delay", self.delay),
            ("measurement_delay", self.measurement_delay),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DriveError::Value {
                    field,
                    joint: None,
                    value: v,
                });
            }
        }
        let fv = self.friction_velocity;
        if !(fv.is_finite() && fv > 0.0) {
            return Err(DriveError::Value {
                field: "friction_velocity",
                joint: None,
                value: fv,
            });
        }
        for (field, v) in self.friction_fields() {
            let v = v.as_ref();
            if v.len() != joints {
                return Err(DriveError::Length {
                    field,
                    found: v.len(),
                    expected: joints,
                });
            }
            if let Some((joint, &value)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(DriveError::Value {
                    field,
                    joint: Some(joint),
                    value,
                });
            }
        }
        Ok(())
    }
}

/// Why a [`Drive`] cannot be used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DriveError {
    /// A value out of its range.
    Value {
        /// The field's name.
        field: &'static str,
        /// The joint, 0-based, for a per-joint field.
        joint: Option<usize>,
        /// The value.
        value: f64,
    },
    /// A per-joint field with the wrong number of entries.
    Length {
        /// The field's name.
        field: &'static str,
        /// Entries found.
        found: usize,
        /// Joints.
        expected: usize,
    },
}

impl fmt::Display for DriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DriveError::Value {
                field,
                joint: Some(j),
                value,
            } => write!(
                f,
                "drive {field} of joint {} is {value}: need a finite number ≥ 0",
                j + 1
            ),
            DriveError::Value {
                field: field @ "friction_velocity",
                joint: None,
                value,
            } => write!(f, "drive {field} is {value}: need a finite number > 0"),
            DriveError::Value {
                field,
                joint: None,
                value,
            } => write!(f, "drive {field} is {value}: need a finite number ≥ 0"),
            DriveError::Length {
                field,
                found,
                expected,
            } => write!(
                f,
                "drive {field} has {found} entries: need one per joint ({expected})"
            ),
        }
    }
}

impl core::error::Error for DriveError {}

impl<const N: usize> Drive<[f64; N]> {
    /// No delay and no friction: the plant of eqs 1–2.
    pub const IDEAL: Self = Drive {
        delay: 0.0,
        measurement_delay: 0.0,
        motor_coulomb: [0.0; N],
        link_coulomb: [0.0; N],
        link_viscous: [0.0; N],
        friction_velocity: DEFAULT_FRICTION_VELOCITY,
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_field_and_joint() {
        let mut d = Drive::<[f64; 2]>::IDEAL;
        assert_eq!(d.validate(2), Ok(()));
        assert!(d.is_frictionless());
        d.link_coulomb[1] = -1.0;
        let e = d.validate(2).unwrap_err();
        assert_eq!(
            e,
            DriveError::Value {
                field: "link_coulomb",
                joint: Some(1),
                value: -1.0
            }
        );
        d.link_coulomb[1] = 0.5;
        assert!(!d.is_frictionless());
        d.delay = f64::NAN;
        assert!(matches!(
            d.validate(2),
            Err(DriveError::Value { field: "delay", .. })
        ));
        d.delay = 1.5;
        assert_eq!(
            d.validate(3),
            Err(DriveError::Length {
                field: "motor_coulomb",
                found: 2,
                expected: 3
            })
        );
    }
}
