//! fjc — the C ABI of the controllers fj generates.
//!
//! Every model compiled into `fjctrl` (one per file in `models/`) is
//! reachable from C and C++ through one set of functions with the joint
//! count N known at run time: a ros2_control controller reads the model's
//! name from its parameters, so [`fj_model_find`] by name is what it needs,
//! and the header (`include/fj.h`, generated from this file by cbindgen)
//! does not change when a model file is added.
//!
//! - **Version**: [`fj_version`] ("MAJOR.MINOR.PATCH", the workspace's version)
//!   and [`fj_version_major`] … [`fj_version_patch`], to compare with the
//!   header's `FJ_VERSION_MAJOR` … at run time.
//! - **Models**: [`fj_model_count`], [`fj_model_at`], [`fj_model_find`]
//!   give a `const FjModel*` (static, never freed); [`fj_model_name`],
//!   [`fj_model_joints`], [`fj_model_constant`] (K, J, B, limits, default
//!   gains, the scenario's initial state), and the scenario's reference
//!   q1d with its first four derivatives ([`fj_model_reference`]).
//! - **Controllers**: [`fj_controller_create`] allocates the handle once;
//!   [`fj_controller_reset`] starts the observers from the first
//!   measurement; [`fj_controller_step`] computes the torque u from the
//!   link positions q1, the motor positions x1 and the reference sample,
//!   and advances the observers p1, p2 by dt (`fjctrl::Controller::step`:
//!   the law of eq 28, observers eqs 10–11 and 23–24, forward Euler, zero-
//!   order hold). Gains and torque limits can be read and changed.
//!   [`fj_controller_set_drive`] tells it a real drive's delays and
//!   friction, [`fj_controller_set_compensation`] what it does about them
//!   (prediction over the loop delay, friction feed-forward).
//! - **Plants**: [`fj_plant_create`] and [`fj_plant_step`], the model's own
//!   flexible-joint dynamics (eqs 1–2) as fjsim integrates them (RK4, the
//!   torque held over the step), to close a loop in a test;
//!   [`fj_plant_set_drive`] adds a drive's friction and actuation delay.
//! - **Trajectories**: [`fj_trajectory_create`] copies a planner's
//!   waypoints (times, positions, and velocities and accelerations where
//!   given) into a handle; [`fj_trajectory_sample`] gives the reference
//!   through them, continuous to q1d⁽⁴⁾ (`fjctrl::waypoints`: degree-9
//!   segments), as the 5·N sample [`fj_controller_step`] takes, without
//!   allocating.
//! - **Reference filters**: [`fj_reference_filter_create`] allocates the
//!   handle once, at rest at a start, with per-joint velocity,
//!   acceleration and jerk limits; [`fj_reference_filter_set_point`] takes
//!   streamed set-points (irregular, with steps) and
//!   [`fj_reference_filter_sample`] gives a reference continuous to
//!   q1d⁽⁴⁾ within those limits (`fjctrl::reference_filter`), as the 5·N
//!   sample [`fj_controller_step`] takes; neither allocates.
//!
//! Layouts: per-joint arrays have N entries; gains are `6·N` doubles,
//! `gains[k·N + i]` is gain k (`FJ_GAIN_*`: λ1, kd, l1, k1, k2, l2) of
//! joint i; a reference sample is `5·N` doubles, `r[k·N + i]` the k-th time
//! derivative of q1d of joint i (q1d, q̇1d, q̈1d, q1d⁽³⁾, q1d⁽⁴⁾); waypoint
//! arrays are `count·N` doubles, `positions[k·N + i]` joint i at waypoint k;
//! a filter's start, limits and set-point targets are N doubles each.
//!
//! Errors: every function that can fail returns an [`FjStatus`]; on failure
//! nothing changes — neither the handle (observers, gains, limits) nor the
//! caller's output buffers — and [`fj_last_error`] describes it. The
//! last error is **thread-local** (like `errno`): it is the message of the
//! latest failed call on the calling thread, a static string, so setting it
//! allocates nothing. A set-up call whose message names where the input is
//! wrong (a waypoint's index, a filter limit's joint) makes that text once
//! and keeps it for the life of the process, as static as the others (at
//! most 256 such texts; past that, the message without the index); the
//! calls of the control loop (a step, a sample, a filter's set-point) have
//! static messages only. Pointers are checked for NULL and alignment, lengths
//! against N, numbers for finiteness; a panic would be caught at the
//! boundary ([`FjStatus::Panic`]) but none is expected: the code indexes
//! only within lengths it has checked and never unwraps.
//! [`fj_controller_step`] does not allocate (`tests/boundary.rs` counts).
//!
//! Why one run-time API and no per-model functions (`fj_two_link_step`):
//! the functions would be the same for every model but N, a user's model
//! file would change the header, and a C++ controller would still need a
//! table to pick one by its parameter. N is checked on every call instead
//! (the `n` argument), which is one comparison.

//!
//! The crate is an adapter: every model is reached through
//! [`fjctrl::dynamic`] (slices in and out, N at run time) and every plant
//! is fjsim's; what fjc adds is the checking of the C caller's pointers,
//! lengths and numbers, the flat layouts, the statuses and the last error.
//! By responsibility: `version`, `status` (statuses, last error, the panic guard),
//! `slices` (pointers to checked slices, the flat layouts), `model`,
//! `controller`, `plant`, `trajectory` and `reference_filter` (the
//! functions on each handle).

// cbindgen writes the functions of the header in the order it reads the
// modules, so they stay in this order (rustfmt keeps blank-line groups):
// the version, statuses, models, controllers, plants, trajectories,
// reference filters.
mod version;

mod status;

mod slices;

mod model;

mod controller;

mod plant;

mod trajectory;

mod reference_filter;

pub use controller::*;
pub use model::*;
pub use plant::*;
pub use reference_filter::*;
pub use status::*;
pub use trajectory::*;
pub use version::*;

/// Index of λ1 in a gains array (the filtered-error slope, r1 = ė1 + λ1 e1).
pub const FJ_GAIN_LAMBDA1: u32 = 0;
/// Index of kd (link damping gain of α1, eq 9).
pub const FJ_GAIN_KD: u32 = 1;
/// Index of l1 (link velocity observer gain, eqs 10–11).
pub const FJ_GAIN_L1: u32 = 2;
/// Index of k1 (z1 gain of α2, eq 21).
pub const FJ_GAIN_K1: u32 = 3;
/// Index of k2 (z2 gain of u, eq 28).
pub const FJ_GAIN_K2: u32 = 4;
/// Index of l2 (actuator velocity observer gain, eqs 23–24).
pub const FJ_GAIN_L2: u32 = 5;
/// Gains per joint: a gains array has `FJ_GAIN_COUNT * N` doubles.
pub const FJ_GAIN_COUNT: u32 = 6;
/// Reference values per joint (q1d and its first four time derivatives):
/// a reference sample has `FJ_REFERENCE_DERIVATIVES * N` doubles.
pub const FJ_REFERENCE_DERIVATIVES: u32 = 5;

/// The longest delay a drive may have, in control periods: a controller's
/// delay + measurement_delay ([`fj_controller_set_drive`]), a plant's
/// delay ([`fj_plant_set_drive`]). `fjctrl::drive::MAX_DELAY`.
pub const FJ_MAX_DELAY: u32 = 8;

const _: () = assert!(FJ_MAX_DELAY as usize == fjctrl::drive::MAX_DELAY);

/// [`fj_model_constant`]: K, the joint stiffness (N values).
pub const FJ_CONST_STIFFNESS: u32 = 0;
/// J, the actuator (motor) inertia, link side (N values).
pub const FJ_CONST_ACTUATOR_INERTIA: u32 = 1;
/// B, the actuator damping, link side (N values).
pub const FJ_CONST_ACTUATOR_DAMPING: u32 = 2;
/// The model file's torque limits |u_i| ≤ limit_i (N values; may be absent).
pub const FJ_CONST_TORQUE_LIMITS: u32 = 3;
/// Lower joint position limits (N values; may be absent).
pub const FJ_CONST_POSITION_LOWER: u32 = 4;
/// Upper joint position limits (N values; may be absent).
pub const FJ_CONST_POSITION_UPPER: u32 = 5;
/// The default gains (`FJ_GAIN_COUNT * N` values, gains layout).
pub const FJ_CONST_DEFAULT_GAINS: u32 = 6;
/// The scenario's initial link positions q1(0) (N values).
pub const FJ_CONST_INITIAL_Q1: u32 = 7;
/// The scenario's initial link velocities q̇1(0) (N values).
pub const FJ_CONST_INITIAL_DQ1: u32 = 8;
/// The scenario's initial motor positions x1(0) (N values).
pub const FJ_CONST_INITIAL_X1: u32 = 9;
/// The scenario's initial motor velocities x2(0) (N values).
pub const FJ_CONST_INITIAL_X2: u32 = 10;
