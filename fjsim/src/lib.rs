//! fjsim — the simulator of fj: a flexible-joint arm (eqs 1–2) under its
//! generated controller, in continuous time or as a sampled-data loop;
//! sensors, mismatch and sweeps; the gain analysis of `fj check`
//! ([`check`]), its trajectory check against the arm's limits
//! ([`feasibility`]) and, with the `tune` feature, the gain search of `fj tune`
//! ([`tune`]). A library only: no command line, plotting or progress bar
//! (a search reports its progress through a callback).
//!
//! The plant and the law are reached through two object-safe traits with
//! run-time joint counts, so the same simulator runs a model compiled into
//! `fjctrl` ([`compiled`]) and one interpreted from its model file through
//! the generator's graph ([`interpreted`]).
//!
//! * [`Mode::Continuous`] ([`continuous`]): the state
//!   `[q1, q̇1, x1, x2, p1, p2]` is integrated as one ODE, the law
//!   evaluated inside the derivative with the reference at the same t.
//! * [`Mode::Sampled`] ([`sampled`]): at t_k = k / rate a
//!   [`SampledController`] — the compiled model's own `fjctrl::Controller`
//!   — reads samples of q1 and x1 (through the [`Sensors`]) and the
//!   reference at t_k; its torque is held until t_{k+1} (zero-order hold)
//!   while the plant `[q1, q̇1, x1, x2]` is integrated.
//!
//! Both start the observers as `docs/control-law.md` pins, and saturate
//! and correct ṗ2 under a torque limit, with `fjctrl::step`'s functions:
//! `p1(0) = (λ1 e1(0) − q̇1d(0)) − l1 e1(0)`, `p2(0) = −l2 x1(0)`.

pub mod check;
pub mod compiled;
pub mod config;
pub mod continuous;
pub mod controller;
pub mod drive;
mod dynamics;
pub mod error;
pub mod excite;
pub mod feasibility;
pub mod identify;
pub mod integrate;
pub mod interpreted;
pub mod json;
mod law_arm;
pub mod mismatch;
mod observer_comparison;
pub mod rates;
pub mod run;
pub mod sampled;
mod sensors;
pub mod setpoints;
pub mod stepped;
mod stepper;
pub mod summary;
pub mod sweep;
pub mod trajectory;
#[cfg(feature = "tune")]
pub mod tune;
pub mod waypoints;

pub use config::{Integrator, Log, Mode, ObserverKind, ObserverTorque, SimConfig, VelocitySource};
pub use continuous::closed_loop_derivative;
pub use controller::{ControllerSettings, LawController, SampledController};
pub use error::{DIVERGENCE_LIMIT, Divergence, Passed, Quantity, SimError, Stopped, round_time};
pub use mismatch::{Mismatch, MismatchError, ScaledPlant};
pub use rates::{lowest_stable_rate, lowest_stable_rate_in, stable_at};
pub use run::{simulate, simulate_to_stop};
pub use sampled::{LoopSettings, sampled_map, sampled_map_with};
pub use sensors::Sensors;
pub use stepper::{MAX_STEPS_PER_SECOND, MIN_STEPS_PER_INTERVAL};
pub use summary::Summary;
pub use trajectory::{CSV_COLUMNS, RunStats, Trajectory};

use std::sync::Arc;

use fjctrl::reference::Sample as _;

/// The law's gains, one value per joint ([`fjcore::Gains`]).
pub type Gains = fjcore::Gains<Vec<f64>>;

/// q1d and its four derivatives with run-time length n
/// ([`fjcore::ReferenceSample`]).
pub type Sample = fjcore::ReferenceSample<Vec<f64>>;

/// The rigid-link flexible-joint plant: D, C, g of the arm and its K, J, B.
pub trait Plant: Send + Sync {
    /// Number of joints.
    fn n(&self) -> usize;
    /// D(q), row-major n×n into `out`.
    fn inertia(&self, q: &[f64], out: &mut [f64]);
    /// C(q, w) (n×n, row-major, linear in w) into `out`.
    fn coriolis(&self, q: &[f64], w: &[f64], out: &mut [f64]);
    /// g(q) into `out`.
    fn gravity(&self, q: &[f64], out: &mut [f64]);
    /// K diagonal.
    fn stiffness(&self) -> &[f64];
    /// J diagonal.
    fn actuator_inertia(&self) -> &[f64];
    /// B diagonal.
    fn actuator_damping(&self) -> &[f64];
}

/// Inputs of the law with run-time length n ([`fjcore::LawInputs`]).
pub type Inputs = fjcore::LawInputs<Vec<f64>>;

/// u, ṗ1, ṗ2 and v with run-time length n ([`fjcore::ControlOutput`]).
pub type Output = fjcore::ControlOutput<Vec<f64>>;

/// The control law of one model.
pub trait Law: Send + Sync {
    /// Number of joints.
    fn n(&self) -> usize;
    /// u (eq 28), ṗ1 (eq 11), ṗ2 (eq 24).
    fn control(&self, x: &Inputs, gains: &Gains) -> Output;
    /// The J the law was generated with (the controller's model, not the
    /// possibly mismatched plant's): ṗ2 moves by J⁻¹Δu when the torque is
    /// limited.
    fn actuator_inertia(&self) -> &[f64];
    /// The run-time controller that ships with this law, if it is compiled
    /// into `fjctrl` (its `fjctrl::Controller`); `None` (the default) has
    /// the simulator step the law with a [`LawController`].
    fn controller(&self, settings: &ControllerSettings) -> Option<Box<dyn SampledController>> {
        let _ = settings;
        None
    }
    /// The controller's model of the plant (its D, C, g and K, J, B), which
    /// a controller with a delayed drive predicts with; `None` (the
    /// default): a delayed step is refused with
    /// `StepError::PredictionFailed`.
    fn model_plant(&self) -> Option<Arc<dyn Plant>> {
        None
    }
}

/// A model ready to simulate: its plant, its law, defaults and how it is
/// evaluated. Cloning shares the plant and the law (they are immutable), so
/// a clone with a scaled plant ([`SimModel::with_mismatch`]) costs little.
#[derive(Clone)]
pub struct SimModel {
    /// Model name.
    pub name: String,
    /// The plant (the model's own dynamics, possibly scaled for mismatch runs).
    pub plant: Arc<dyn Plant>,
    /// The controller's law.
    pub law: Arc<dyn Law>,
    /// The model file's gains.
    pub gains: Gains,
    /// The model file's scenario.
    pub scenario: Scenario,
    /// The model file's `[limits] torque`, if any.
    pub torque_limits: Option<Vec<f64>>,
    /// The model file's `[drive]`, if any.
    pub drive: Option<fjcore::Drive<Vec<f64>>>,
    /// A reference through waypoints that replaces the scenario's
    /// per-joint shapes, if set (`fj simulate --trajectory`).
    pub waypoints: Option<Arc<waypoints::WaypointReference>>,
    /// A reference from streamed set-points through the reference filter
    /// that replaces the scenario's shapes, if set (set only with
    /// `waypoints` unset; [`SimModel::with_set_points`]).
    pub set_points: Option<Arc<setpoints::SetPointReference>>,
    /// True when the law is interpreted from the graph rather than compiled code.
    pub interpreted: bool,
}

impl SimModel {
    /// The scenario's reference and its four derivatives at `t`.
    pub fn reference(&self, t: f64) -> Sample {
        // With waypoints: one entry per joint of the plant, whatever the
        // waypoints hold (`with_waypoints` makes the two agree).
        let n = if self.waypoints.is_some() || self.set_points.is_some() {
            self.plant.n()
        } else {
            self.scenario.reference.len()
        };
        let mut out = Sample::default().map(|_: Vec<f64>| vec![0.0; n]);
        self.reference_into(t, &mut out);
        out
    }

    /// [`SimModel::reference`] into `out` (joints past its length are left
    /// out), without allocating.
    pub fn reference_into(&self, t: f64, out: &mut Sample) {
        if let Some(r) = self.set_points.as_ref() {
            for j in 0..r.joints().min(out.q1d.len()) {
                out.set_joint(j, fjcore::ReferenceSample::from_array(r.sample_joint(t, j)));
            }
            return;
        }
        if let Some(w) = self.waypoints.as_ref().and_then(|w| w.slices()) {
            for j in 0..w.joints().min(out.q1d.len()) {
                out.set_joint(j, fjcore::ReferenceSample::from_array(w.sample_joint(t, j)));
            }
            return;
        }
        for (i, r) in self.scenario.reference.iter().enumerate() {
            out.set_joint(i, r.sample(t));
        }
    }
}

/// A scenario with run-time length n: the model file's, as the generator
/// reads it ([`fjcore::Scenario`]).
pub type Scenario = fjgen::model::Scenario;
