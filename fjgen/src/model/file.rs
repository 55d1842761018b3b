//! The model file as serde reads it: the TOML schema, unvalidated, with a
//! byte span on every value that a later check might point at, and
//! [`read`], whose TOML and serde errors become [`ModelError`]s in the
//! model file's words (`toml_errors`).
//!
//! Shapes, expressions and values are checked by the validation
//! (`model::validate`); this file only knows the schema.

use core::fmt;
use std::sync::Arc;

use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use toml::Spanned;

use super::diag::ModelError;
use toml_errors::toml_error;

mod toml_errors;

/// A matrix as written: an array of rows.
pub type RawMatrix = Spanned<Vec<Spanned<Vec<Spanned<RawEntry>>>>>;
/// A vector of expressions (or numbers), one per joint.
pub type RawVector = Spanned<Vec<Spanned<RawEntry>>>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a model file (a TOML table)")]
pub struct RawModel {
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: Option<Spanned<String>>,
    pub joints: Spanned<i64>,
    #[serde(default)]
    pub parameters: Option<Spanned<RawParameters>>,
    pub dynamics: Spanned<RawDynamics>,
    pub gains: Spanned<RawGains>,
    /// `[presets.NAME]`: other gain sets, chosen by name (`--gains NAME`).
    #[serde(default)]
    pub presets: Option<Spanned<std::collections::BTreeMap<String, Spanned<RawGains>>>>,
    #[serde(default)]
    pub limits: Option<Spanned<RawLimits>>,
    /// `[drive]`: what the real drive adds (delays, friction).
    #[serde(default)]
    pub drive: Option<Spanned<RawDrive>>,
    pub scenario: Spanned<RawScenario>,
    #[serde(default)]
    pub options: Option<Spanned<RawOptions>>,
}

/// `[options]`: generator choices for this model.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [options] table")]
pub struct RawOptions {
    /// Emit the explicit n×n partials of α1 and α2 (default: when small).
    #[serde(default)]
    pub explicit_partials: Option<Spanned<bool>>,
    /// `"recursive"` (default for chains) or `"lagrangian"`.
    #[serde(default)]
    pub formulation: Option<Spanned<String>>,
}

/// `[parameters]`: name → number or constant expression, in file order.
#[derive(Debug, Default)]
pub struct RawParameters(pub Vec<(Spanned<String>, Spanned<RawEntry>)>);

impl<'de> Deserialize<'de> for RawParameters {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawParameters;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a table of named numbers or expressions, e.g. `a1 = 3.31` or `I1 = \"m1*L1^2/12\"`",
                )
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    let value = map.next_value::<Spanned<RawEntry>>()?;
                    out.push((key, value));
                }
                // toml hands keys over sorted by name; restore file order.
                out.sort_by_key(|(k, _)| k.span().start);
                Ok(RawParameters(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// `[dynamics]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics] table")]
pub struct RawDynamics {
    #[serde(default)]
    pub inertia: Option<RawMatrix>,
    #[serde(default)]
    pub gravity: Option<RawVector>,
    /// A DH table instead of `inertia` and `gravity`.
    #[serde(default)]
    pub chain: Option<Spanned<RawChain>>,
    /// A URDF file instead of `inertia` and `gravity`.
    #[serde(default)]
    pub urdf: Option<Spanned<RawUrdf>>,
    #[serde(default)]
    pub coriolis: Option<RawMatrix>,
    pub stiffness: RawVector,
    pub actuator_inertia: RawVector,
    pub actuator_damping: RawVector,
}

/// `[dynamics.chain]`: a serial chain of revolute joints as a DH table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics.chain] table")]
pub struct RawChain {
    /// `"standard"` or `"modified"`.
    pub convention: Spanned<String>,
    /// Gravitational acceleration in the base frame, 3 entries (m/s²).
    pub gravity: RawVector,
    /// One per joint, base to tip.
    pub links: Spanned<Vec<Spanned<RawLink>>>,
}

/// One row of the DH table with the link's inertial data.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a link table (a, alpha, d, theta, mass, com, inertia)"
)]
pub struct RawLink {
    pub a: Spanned<RawEntry>,
    pub alpha: Spanned<RawEntry>,
    pub d: Spanned<RawEntry>,
    #[serde(default)]
    pub theta: Option<Spanned<RawEntry>>,
    pub mass: Spanned<RawEntry>,
    /// Centre of mass in the link frame, 3 entries (m).
    pub com: RawVector,
    pub inertia: Spanned<RawInertiaTensor>,
}

/// An inertia tensor about the centre of mass, in the link frame (kg m²).
/// `xx` and `yy` may be left out together when the chain is planar (every
/// joint axis parallel): then only `zz` enters D(q) (checked in validation).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "an inertia table { xx, yy, zz, xy, xz, yz }"
)]
pub struct RawInertiaTensor {
    #[serde(default)]
    pub xx: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub yy: Option<Spanned<RawEntry>>,
    pub zz: Spanned<RawEntry>,
    #[serde(default)]
    pub xy: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub xz: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub yz: Option<Spanned<RawEntry>>,
}

/// `[dynamics.urdf]`: the rigid part from a URDF file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [dynamics.urdf] table")]
pub struct RawUrdf {
    /// Path of the URDF file, relative to the model file.
    pub file: Spanned<String>,
    /// The link the chain starts from (default: the URDF's root link).
    #[serde(default)]
    pub base: Option<Spanned<String>>,
    /// The last link of the chain (default: the only leaf below `base`).
    #[serde(default)]
    pub tip: Option<Spanned<String>>,
    /// Gravitational acceleration in the base link's frame, 3 entries (m/s²).
    pub gravity: RawVector,
    /// Positions at which movable joints off the chain are locked:
    /// joint name → value (rad, or m for a prismatic joint).
    #[serde(default)]
    pub locked: Option<Spanned<RawNamedEntries>>,
}

/// A table of name → number or constant expression, in file order.
#[derive(Debug, Default)]
pub struct RawNamedEntries(pub Vec<(Spanned<String>, Spanned<RawEntry>)>);

impl<'de> Deserialize<'de> for RawNamedEntries {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawNamedEntries;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table of joint names and values, e.g. `{ finger_joint = 0.04 }`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    let value = map.next_value::<Spanned<RawEntry>>()?;
                    out.push((key, value));
                }
                out.sort_by_key(|(k, _)| k.span().start);
                Ok(RawNamedEntries(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// `[gains]`: the paper's design constants.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [gains] table")]
pub struct RawGains {
    pub lambda1: Spanned<RawGain>,
    pub kd: Spanned<RawGain>,
    pub l1: Spanned<RawGain>,
    pub k1: Spanned<RawGain>,
    pub k2: Spanned<RawGain>,
    pub l2: Spanned<RawGain>,
}

/// One gain as written: a number (the same on every joint) or an array
/// with one number per joint.
#[derive(Debug, Clone, PartialEq)]
pub enum RawGain {
    One(f64),
    PerJoint(Vec<Spanned<f64>>),
}

impl<'de> Deserialize<'de> for RawGain {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawGain;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number (every joint) or an array of numbers (one per joint)")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawGain, E> {
                Ok(RawGain::One(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawGain, E> {
                Ok(RawGain::One(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawGain, E> {
                Ok(RawGain::One(v))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<RawGain, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element::<Spanned<f64>>()? {
                    out.push(v);
                }
                Ok(RawGain::PerJoint(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[limits]`: joint position limits (`lower` and `upper`, together),
/// actuator torque limits (`torque`, symmetric: |u_i| ≤ torque_i) and
/// motion limits for time scaling (`velocity`, `acceleration`, `jerk`,
/// together).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [limits] table")]
pub struct RawLimits {
    #[serde(default)]
    pub lower: Option<RawVector>,
    #[serde(default)]
    pub upper: Option<RawVector>,
    #[serde(default)]
    pub torque: Option<RawVector>,
    #[serde(default)]
    pub velocity: Option<RawVector>,
    #[serde(default)]
    pub acceleration: Option<RawVector>,
    #[serde(default)]
    pub jerk: Option<RawVector>,
}

/// `[drive]`: what the real drive adds to the plant (see
/// [`fjcore::Drive`]). Every key is optional; every number may be a
/// constant expression.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [drive] table")]
pub struct RawDrive {
    #[serde(default)]
    pub delay: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub measurement_delay: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub motor_coulomb: Option<Spanned<RawJointValues>>,
    #[serde(default)]
    pub link_coulomb: Option<Spanned<RawJointValues>>,
    #[serde(default)]
    pub link_viscous: Option<Spanned<RawJointValues>>,
    #[serde(default)]
    pub friction_velocity: Option<Spanned<RawEntry>>,
}

impl RawDrive {
    /// The per-joint fields by name ([`fjcore::DRIVE_FRICTION_NAMES`]).
    pub fn friction_fields(&self) -> [(&'static str, Option<&Spanned<RawJointValues>>); 3] {
        let [m, lc, lv] = fjcore::DRIVE_FRICTION_NAMES;
        [
            (m, self.motor_coulomb.as_ref()),
            (lc, self.link_coulomb.as_ref()),
            (lv, self.link_viscous.as_ref()),
        ]
    }
}

/// A per-joint constant as written: one entry (the same on every joint)
/// or an array with one entry per joint; entries are numbers or constant
/// expressions.
#[derive(Debug, Clone, PartialEq)]
pub enum RawJointValues {
    One(RawEntry),
    PerJoint(Vec<Spanned<RawEntry>>),
}

impl<'de> Deserialize<'de> for RawJointValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawJointValues;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a number or expression (every joint) or an array of them (one per joint)",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawJointValues, E> {
                Ok(RawJointValues::One(RawEntry::Text(v.to_owned())))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<RawJointValues, E> {
                Ok(RawJointValues::One(RawEntry::Text(v)))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawJointValues, E> {
                Ok(RawJointValues::One(RawEntry::Number(v as f64)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawJointValues, E> {
                Ok(RawJointValues::One(RawEntry::Number(v as f64)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawJointValues, E> {
                Ok(RawJointValues::One(RawEntry::Number(v)))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<RawJointValues, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element::<Spanned<RawEntry>>()? {
                    out.push(v);
                }
                Ok(RawJointValues::PerJoint(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[scenario]`: the default simulation. Every number may be a constant
/// expression (of `pi` and the parameters).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [scenario] table")]
pub struct RawScenario {
    pub duration: Spanned<RawEntry>,
    pub q1: RawVector,
    #[serde(default)]
    pub dq1: Option<RawVector>,
    pub x1: RawVector,
    #[serde(default)]
    pub x2: Option<RawVector>,
    /// One reference per joint; or, instead, `waypoints`.
    #[serde(default)]
    pub reference: Option<Spanned<Vec<Spanned<RawReference>>>>,
    /// A planner's trajectory: a CSV or ROS JSON file beside the model
    /// file, or the waypoints inline.
    #[serde(default)]
    pub waypoints: Option<Spanned<RawWaypoints>>,
}

/// `scenario.waypoints`: a file name (CSV `t,q_0,…`, or a ROS
/// JointTrajectory when it ends in `.json`), relative to the model file,
/// or a list of waypoint tables.
#[derive(Debug)]
pub enum RawWaypoints {
    File(String),
    Inline(Vec<Spanned<RawWaypoint>>),
}

impl<'de> Deserialize<'de> for RawWaypoints {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawWaypoints;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a file name (e.g. \"waypoints.csv\") or a list of waypoints \
                     (e.g. [{ t = 0.0, q = [0.0, 0.0] }, { t = 1.0, q = [0.5, 0.2] }])",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawWaypoints, E> {
                Ok(RawWaypoints::File(v.to_owned()))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<RawWaypoints, A::Error> {
                let mut out = Vec::new();
                while let Some(w) = seq.next_element()? {
                    out.push(w);
                }
                Ok(RawWaypoints::Inline(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// One inline waypoint: its time, the joint positions and optionally
/// velocities and accelerations (numbers or constant expressions).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a waypoint table, e.g. { t = 0.5, q = [0.1, 0.2] } (optional `dq`, `ddq`)"
)]
pub struct RawWaypoint {
    pub t: Spanned<RawEntry>,
    pub q: RawVector,
    #[serde(default)]
    pub dq: Option<RawVector>,
    #[serde(default)]
    pub ddq: Option<RawVector>,
}

/// One entry of `scenario.reference`: every field any kind may have; which
/// ones belong to which kind is checked during validation, so each misplaced
/// field can be pointed at. Values are numbers or constant expressions.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a reference table, e.g. { kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 }"
)]
pub struct RawReference {
    pub kind: Spanned<String>,
    #[serde(default)]
    pub value: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub amplitude: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub omega: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub phase: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub offset: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub from: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub to: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub start: Option<Spanned<RawEntry>>,
    #[serde(default)]
    pub duration: Option<Spanned<RawEntry>>,
}

impl RawReference {
    /// The fields that are present, by name, in file order.
    pub fn present_fields(&self) -> Vec<(&'static str, &Spanned<RawEntry>)> {
        let all = [
            ("value", &self.value),
            ("amplitude", &self.amplitude),
            ("omega", &self.omega),
            ("phase", &self.phase),
            ("offset", &self.offset),
            ("from", &self.from),
            ("to", &self.to),
            ("start", &self.start),
            ("duration", &self.duration),
        ];
        let mut out: Vec<_> = all
            .into_iter()
            .filter_map(|(name, v)| v.as_ref().map(|v| (name, v)))
            .collect();
        out.sort_by_key(|(_, v)| v.span().start);
        out
    }
}

/// An entry of an expression vector or matrix: a string holding an
/// expression, or a plain number.
#[derive(Debug, Clone, PartialEq)]
pub enum RawEntry {
    Text(String),
    Number(f64),
}

impl<'de> Deserialize<'de> for RawEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = RawEntry;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an expression string (e.g. \"a1*cos(q2)\") or a number")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawEntry, E> {
                Ok(RawEntry::Text(v.to_owned()))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<RawEntry, E> {
                Ok(RawEntry::Text(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawEntry, E> {
                Ok(RawEntry::Number(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Reads the file. The first TOML syntax error (by position) is reported (the parser's
/// recovery after an unclosed string or array produces a cascade of
/// spurious errors); a schema error (missing or unknown field, wrong type)
/// stops at the first one, as serde does.
pub fn read(file: &str, source: &Arc<str>) -> Result<RawModel, Vec<ModelError>> {
    // Size (bounds the parser's memory) and control characters first.
    super::diag::check_source(file, source).map_err(|e| e.0)?;
    let (_, syntax) = toml::de::DeTable::parse_recoverable(source);
    if let Some(first) = syntax
        .iter()
        .min_by_key(|e| e.span().map_or(0, |s| s.start))
    {
        let mut e = toml_error(file, source, first, true);
        if syntax.len() > 1 {
            e.notes.push(
                "later syntax errors are not shown: they often follow from this one".to_owned(),
            );
        }
        return Err(vec![e]);
    }
    toml::from_str::<RawModel>(source).map_err(|e| vec![toml_error(file, source, &e, false)])
}
