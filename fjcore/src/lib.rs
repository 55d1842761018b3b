//! fjcore — the contract the fj generator (`fjgen`), the real-time
//! controllers (`fjctrl`) and the simulator share: one definition of each.
//!
//! - [`Gains`]: the paper's design constants λ1, kd, l1, k1, k2, l2;
//! - [`LawInputs`], [`ControlOutput`]: what the law reads and returns, over
//!   any per-joint storage (`[f64; N]` in the controller, `Vec<f64>` in the
//!   simulator, vectors of graph nodes in the generator);
//! - [`ReferenceSample`]: q1d and its four derivatives at one instant, the
//!   one shape of a reference sample over any storage;
//! - [`JointReference`] and [`Scenario`]: the reference trajectories and a
//!   model's default run, each with its one validation;
//! - [`Drive`]: what a real drive adds to the plant (delays, friction);
//! - the name tables: [`GAIN_NAMES`], [`INPUT_NAMES`], [`OUTPUT_NAMES`],
//!   [`REFERENCE_NAMES`], [`ALPHA1_PARTIAL_ARGS`], [`ALPHA2_PARTIAL_ARGS`].
//!
//! `no_std`, no dependencies, nothing allocates.
#![no_std]

mod drive;
mod gains;
mod law;
mod reference;
mod scenario;
mod waypoints;

pub use drive::{DEFAULT_FRICTION_VELOCITY, DRIVE_FRICTION_NAMES, Drive, DriveError};
pub use gains::{GAIN_NAMES, Gains};
pub use law::{
    ALPHA1_PARTIAL_ARGS, ALPHA2_PARTIAL_ARGS, ControlOutput, INPUT_NAMES, LawInputs, OUTPUT_NAMES,
};
pub use reference::{
    JointReference, REFERENCE_NAMES, ReferenceError, ReferenceSample, S4_ABS_BOUND,
};
pub use scenario::{Scenario, ScenarioError};
pub use waypoints::{WaypointData, WaypointError, check_waypoints};
