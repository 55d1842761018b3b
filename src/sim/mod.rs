//! The simulator: a flexible-joint arm (eqs 1–2) under its generated
//! controller, in continuous time or as a sampled-data loop.
//!
//! The plant and the law are reached through two object-safe traits with
//! run-time joint counts, so the same simulator runs a model compiled into
//! `fjctrl` ([`compiled`]) and one interpreted from its model file through
//! the generator's graph ([`interpreted`]).

pub mod compiled;
pub mod integrate;
pub mod interpreted;
pub mod run;
pub mod summary;
pub mod sweep;

pub use run::{
    Divergence, Integrator, Mode, ObserverKind, ObserverTorque, Passed, Quantity, Sensors,
    SimConfig, Stopped, Trajectory, VelocitySource, closed_loop_derivative, sampled_map, simulate,
    simulate_to_stop,
};
pub use summary::Summary;

use fjctrl::Gains;

/// The rigid-link flexible-joint plant: D, C, g of the arm and its K, J, B.
pub trait Plant {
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
pub trait Law {
    /// Number of joints.
    fn n(&self) -> usize;
    /// u (eq 28), ṗ1 (eq 11), ṗ2 (eq 24).
    fn control(&self, x: &Inputs, gains: &Gains) -> Output;
    /// The J the law was generated with (the controller's model, not the
    /// possibly mismatched plant's): ṗ2 moves by J⁻¹Δu when the torque is
    /// limited.
    fn actuator_inertia(&self) -> &[f64];
}

/// A model ready to simulate: its plant, its law, defaults and how it is
/// evaluated.
pub struct SimModel {
    /// Model name.
    pub name: String,
    /// The plant (the model's own dynamics, possibly scaled for mismatch runs).
    pub plant: Box<dyn Plant>,
    /// The controller's law.
    pub law: Box<dyn Law>,
    /// The model file's gains.
    pub gains: Gains,
    /// The model file's scenario.
    pub scenario: Scenario,
    /// The model file's `[limits] torque`, if any.
    pub torque_limits: Option<Vec<f64>>,
    /// True when the law is interpreted from the graph rather than compiled code.
    pub interpreted: bool,
}

/// A scenario with run-time length n: the model file's, as the generator
/// reads it ([`fjcore::Scenario`]).
pub type Scenario = fjgen::model::Scenario;

/// Scale factors of the simulated plant against the model the controller
/// was generated from (model-mismatch runs); 1.0 everywhere is the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mismatch {
    /// Scales D(q) and C(q, q̇) (link inertia).
    pub inertia: f64,
    /// Scales g(q) (link and payload mass in gravity).
    pub gravity: f64,
    /// Scales K.
    pub stiffness: f64,
    /// Scales J.
    pub actuator_inertia: f64,
    /// Scales B.
    pub actuator_damping: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Mismatch {
            inertia: 1.0,
            gravity: 1.0,
            stiffness: 1.0,
            actuator_inertia: 1.0,
            actuator_damping: 1.0,
        }
    }
}

impl Mismatch {
    /// Names accepted by [`Mismatch::set`].
    pub const NAMES: [&'static str; 5] = [
        "inertia",
        "gravity",
        "stiffness",
        "actuator_inertia",
        "actuator_damping",
    ];

    /// Sets one factor by name.
    pub fn set(&mut self, name: &str, factor: f64) -> Result<(), String> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(format!(
                "mismatch factor for `{name}` must be finite and positive, not {factor}"
            ));
        }
        let slot = match name {
            "inertia" => &mut self.inertia,
            "gravity" => &mut self.gravity,
            "stiffness" => &mut self.stiffness,
            "actuator_inertia" => &mut self.actuator_inertia,
            "actuator_damping" => &mut self.actuator_damping,
            other => {
                return Err(format!(
                    "unknown mismatch `{other}` (one of: {})",
                    Self::NAMES.join(", ")
                ));
            }
        };
        *slot = factor;
        Ok(())
    }
}

/// A plant whose parameters are those of another scaled by a [`Mismatch`].
pub struct ScaledPlant {
    inner: Box<dyn Plant>,
    m: Mismatch,
    stiffness: Vec<f64>,
    actuator_inertia: Vec<f64>,
    actuator_damping: Vec<f64>,
}

impl ScaledPlant {
    /// `inner` with its parameters scaled.
    pub fn new(inner: Box<dyn Plant>, m: Mismatch) -> Self {
        let scale = |v: &[f64], f: f64| v.iter().map(|x| x * f).collect();
        ScaledPlant {
            stiffness: scale(inner.stiffness(), m.stiffness),
            actuator_inertia: scale(inner.actuator_inertia(), m.actuator_inertia),
            actuator_damping: scale(inner.actuator_damping(), m.actuator_damping),
            inner,
            m,
        }
    }
}

impl Plant for ScaledPlant {
    fn n(&self) -> usize {
        self.inner.n()
    }
    fn inertia(&self, q: &[f64], out: &mut [f64]) {
        self.inner.inertia(q, out);
        out.iter_mut().for_each(|x| *x *= self.m.inertia);
    }
    fn coriolis(&self, q: &[f64], w: &[f64], out: &mut [f64]) {
        self.inner.coriolis(q, w, out);
        out.iter_mut().for_each(|x| *x *= self.m.inertia);
    }
    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        self.inner.gravity(q, out);
        out.iter_mut().for_each(|x| *x *= self.m.gravity);
    }
    fn stiffness(&self) -> &[f64] {
        &self.stiffness
    }
    fn actuator_inertia(&self) -> &[f64] {
        &self.actuator_inertia
    }
    fn actuator_damping(&self) -> &[f64] {
        &self.actuator_damping
    }
}

impl SimModel {
    /// The same model with its plant's parameters scaled (the controller is
    /// unchanged: it still assumes the model's values).
    pub fn with_mismatch(mut self, m: Mismatch) -> SimModel {
        if m != Mismatch::default() {
            self.plant = Box::new(ScaledPlant::new(self.plant, m));
        }
        self
    }
}
