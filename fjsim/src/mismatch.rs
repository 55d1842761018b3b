//! Model mismatch: the simulated plant's parameters scaled against the
//! model the controller was generated from.

use std::sync::Arc;

use super::{Plant, SimModel};

/// Scale factors of the simulated plant against the model the controller
/// was generated from (model-mismatch runs); 1.0 everywhere is the model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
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
    ///
    /// # Errors
    /// A factor that is not finite and positive, or an unknown name.
    pub fn set(&mut self, name: &str, factor: f64) -> Result<(), MismatchError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(MismatchError::Factor {
                name: name.to_string(),
                factor,
            });
        }
        let slot = match name {
            "inertia" => &mut self.inertia,
            "gravity" => &mut self.gravity,
            "stiffness" => &mut self.stiffness,
            "actuator_inertia" => &mut self.actuator_inertia,
            "actuator_damping" => &mut self.actuator_damping,
            other => return Err(MismatchError::Unknown(other.to_string())),
        };
        *slot = factor;
        Ok(())
    }
}

/// A plant whose parameters are those of another scaled by a [`Mismatch`].
pub struct ScaledPlant {
    inner: Arc<dyn Plant>,
    m: Mismatch,
    stiffness: Vec<f64>,
    actuator_inertia: Vec<f64>,
    actuator_damping: Vec<f64>,
}

impl ScaledPlant {
    /// `inner` with its parameters scaled.
    pub fn new(inner: Arc<dyn Plant>, m: Mismatch) -> Self {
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

/// Why [`Mismatch::set`] refused a factor.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MismatchError {
    /// The factor is not a finite positive number.
    #[error("mismatch factor for `{name}` must be finite and positive, not {factor}")]
    Factor {
        /// The factor's name.
        name: String,
        /// The value given.
        factor: f64,
    },
    /// No factor of that name ([`Mismatch::NAMES`]).
    #[error("unknown mismatch `{0}` (one of: {names})", names = Mismatch::NAMES.join(", "))]
    Unknown(String),
}

impl SimModel {
    /// The same model with its plant's parameters scaled (the controller is
    /// unchanged: it still assumes the model's values).
    pub fn with_mismatch(mut self, m: Mismatch) -> SimModel {
        if m != Mismatch::default() {
            self.plant = Arc::new(ScaledPlant::new(self.plant, m));
        }
        self
    }
}
