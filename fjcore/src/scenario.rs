//! A model's default run: initial state and reference, over any per-joint
//! storage (`[f64; N]` and `Reference<N>` in the controller crate,
//! `Vec<f64>` and `Vec<JointReference>` in the generator and simulator).

use core::fmt;

use crate::reference::{JointReference, ReferenceError};

/// A model file's default simulation scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario<V, R> {
    /// Seconds.
    pub duration: f64,
    /// Initial link positions.
    pub q1: V,
    /// Initial link velocities.
    pub dq1: V,
    /// Initial actuator positions.
    pub x1: V,
    /// Initial actuator velocities.
    pub x2: V,
    /// Reference trajectory per joint.
    pub reference: R,
}

/// Why a [`Scenario`] cannot be run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScenarioError {
    /// `duration` is not a finite number > 0.
    Duration(f64),
    /// An initial-state vector has the wrong number of entries.
    Length {
        /// `"q1"`, `"dq1"`, `"x1"`, `"x2"` or `"reference"`.
        field: &'static str,
        /// Entries found.
        found: usize,
        /// Joints.
        expected: usize,
    },
    /// An initial-state entry is NaN or infinite.
    NotFinite {
        /// `"q1"`, `"dq1"`, `"x1"` or `"x2"`.
        field: &'static str,
        /// The joint, 0-based.
        joint: usize,
    },
    /// A joint's reference is invalid.
    Reference {
        /// The joint, 0-based.
        joint: usize,
        /// What is wrong with it.
        error: ReferenceError,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Duration(d) => {
                write!(f, "scenario duration {d} s: need a finite duration > 0")
            }
            ScenarioError::Length {
                field,
                found,
                expected,
            } => write!(
                f,
                "scenario `{field}` has {found} entries, need one per joint ({expected})"
            ),
            ScenarioError::NotFinite { field, joint } => {
                write!(f, "scenario `{field}` of joint {} is not finite", joint + 1)
            }
            ScenarioError::Reference { joint, error } => {
                write!(f, "reference of joint {}: {error}", joint + 1)
            }
        }
    }
}

impl core::error::Error for ScenarioError {}

impl<V: AsRef<[f64]>, R: AsRef<[JointReference]>> Scenario<V, R> {
    /// Checks that the scenario can be run on an arm of `n` joints: a
    /// finite duration > 0, n finite entries in each initial-state vector,
    /// one valid reference per joint ([`JointReference::validate`]).
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self, n: usize) -> Result<(), ScenarioError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(ScenarioError::Duration(self.duration));
        }
        for (field, v) in [
            ("q1", &self.q1),
            ("dq1", &self.dq1),
            ("x1", &self.x1),
            ("x2", &self.x2),
        ] {
            let v = v.as_ref();
            if v.len() != n {
                return Err(ScenarioError::Length {
                    field,
                    found: v.len(),
                    expected: n,
                });
            }
            if let Some(joint) = v.iter().position(|x| !x.is_finite()) {
                return Err(ScenarioError::NotFinite { field, joint });
            }
        }
        let refs = self.reference.as_ref();
        if refs.len() != n {
            return Err(ScenarioError::Length {
                field: "reference",
                found: refs.len(),
                expected: n,
            });
        }
        for (joint, r) in refs.iter().enumerate() {
            r.validate()
                .map_err(|error| ScenarioError::Reference { joint, error })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_checks_lengths_values_and_references() {
        let r = [JointReference::Constant { value: 0.5 }; 2];
        let ok = Scenario {
            duration: 1.0,
            q1: [0.0; 2],
            dq1: [0.0; 2],
            x1: [0.0; 2],
            x2: [0.0; 2],
            reference: r,
        };
        assert_eq!(ok.validate(2), Ok(()));
        assert_eq!(
            ok.validate(3),
            Err(ScenarioError::Length {
                field: "q1",
                found: 2,
                expected: 3
            })
        );
        let bad = Scenario {
            x1: [0.0, f64::NAN],
            ..ok
        };
        assert_eq!(
            bad.validate(2),
            Err(ScenarioError::NotFinite {
                field: "x1",
                joint: 1
            })
        );
        assert_eq!(
            Scenario {
                duration: 0.0,
                ..ok
            }
            .validate(2),
            Err(ScenarioError::Duration(0.0))
        );
        let bad_ref = Scenario {
            reference: [r[0], JointReference::Constant { value: f64::NAN }],
            ..ok
        };
        assert!(matches!(
            bad_ref.validate(2),
            Err(ScenarioError::Reference { joint: 1, .. })
        ));
    }
}
