//! What to simulate and how: integrator, continuous or sampled-data
//! control, observer variants, sensors and torque limits, and the checks a
//! configuration must pass before a run.

use std::fmt;

use crate::Gains;
use fjcore::Drive;
use fjctrl::drive::{Compensation, MAX_DELAY, loop_delay};

pub use fjctrl::ObserverTorque;

use super::SimModel;
use super::error::SimError;
pub use super::sensors::Sensors;

/// How the ODE is integrated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4) ([`Dp5`](super::integrate::Dp5)), stepping to each output
    /// (and, sampled, each controller sample) time exactly.
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// Classical RK4 with steps of at most `dt` (each interval between
    /// output/sample times is cut into equal steps ≤ dt).
    Rk4 {
        /// Largest step, s.
        dt: f64,
    },
}

impl Default for Integrator {
    /// Dormand–Prince with rtol = 1e-8, atol = 1e-10. Measured
    /// (tests/sim.rs): over the paper's 10 s scenarios it agrees with a 10×
    /// tighter run to 6e-13 rad (one_link) and 2e-11 rad (two_link) in q1,
    /// and with RK4 at dt = 1e-4 s to 6e-13 and 1.2e-10 rad.
    fn default() -> Self {
        Integrator::DormandPrince {
            rtol: 1e-8,
            atol: 1e-10,
        }
    }
}

/// Continuous-time or sampled-data control.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Mode {
    /// Plant and controller states integrated together.
    #[default]
    Continuous,
    /// The controller runs at `rate_hz` with a zero-order hold on u and
    /// forward-Euler observer updates.
    Sampled {
        /// Controller rate, Hz.
        rate_hz: f64,
    },
}

/// Which link-velocity observer runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObserverKind {
    /// The paper's linear observer, eq 11 (what the generated law computes).
    #[default]
    Linear,
    /// The Fig. 4 comparison: eq 11 plus `−kd D⁻¹(q1) r̃1 − D⁻¹(q1) C(q1, q̇1d) r̃1`,
    /// with `r̃1 = r1 − r̂1` and the TRUE `r1 = q̇1 − q̇1d + λ1 e1`. Not
    /// realisable on hardware (r1 needs q̇1); only a simulation can run it.
    Nonlinear,
    /// The same term with the opposite sign (`+kd D⁻¹ r̃1 + D⁻¹ C(q1, q̇1d) r̃1`
    /// added to ṗ1): the sign that cancels the `kd D⁻¹ r̃1` of eq 14's r̃1
    /// dynamics instead of doubling it. Not the contract's reading of the
    /// paper; run alongside it because the contract's sign destabilises
    /// two_link (docs/testing.md, "The paper's two cases").
    NonlinearOppositeSign,
}

/// Where the velocities the law uses come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocitySource {
    /// The paper's observers (eqs 10–11, 23–24) from positions only.
    #[default]
    Observers,
    /// The naive alternative the paper exists to beat: q̇1 and ẋ1 by
    /// backward differences of the (sampled, quantized, noisy) positions,
    /// `(y_k − y_{k−1}) · rate` (0 at the first sample: the arm is assumed
    /// at rest, as the observers are), fed to the same law in place of the
    /// observer estimates: `r̂1 = q̇1 − q̇1d + λ1 e1`, `x̂2 = ẋ1` (a
    /// full-state backstepping law with measured velocities). Sampled mode only.
    FiniteDifference,
}

/// What a run's trajectory records in its `q1`, `x1` and `u` columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Log {
    /// The plant's exact q1 and x1 and the torque acting on it at the
    /// output time (with a delayed drive, a torque sent earlier).
    #[default]
    Plant,
    /// What a robot's log holds (sampled mode): q1 and x1 as the
    /// controller read them at its last sample (quantised, noisy, lagged
    /// by the measurement delay) and the torque it sent there (before the
    /// drive's delay); `e1` and `r1_tilde` are formed from those q1, the
    /// other columns stay the plant's. The input of
    /// `fjsim::identify` when the data comes from the simulator.
    Measured,
}

/// What to simulate and how.
pub struct SimConfig {
    /// Simulated time, s (the last output is at the largest multiple of
    /// `output_step` not above it).
    pub duration: f64,
    /// Time between output samples, s (default 0.01).
    pub output_step: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Continuous or sampled-data control.
    pub mode: Mode,
    /// Gains of the law.
    pub gains: Gains,
    /// Link velocity observer.
    pub observer: ObserverKind,
    /// Per-joint torque limits (|u_i| ≤ limit_i; default: the model's
    /// `[limits] torque`); the applied torque is the law's clamped.
    pub torque_limits: Option<Vec<f64>>,
    /// Which torque the actuator observer is fed under a limit.
    pub observer_torque: ObserverTorque,
    /// Position sensors (sampled mode only).
    pub sensors: Sensors,
    /// Observers or finite differences (sampled mode only).
    pub velocity: VelocitySource,
    /// The real drive between the controller and the arm
    /// ([`fjcore::Drive`]; default: the model file's `[drive]`): its
    /// friction acts on the plant in both modes, its delays on the
    /// sampled-data loop. `None`: ideal.
    pub drive: Option<Drive<Vec<f64>>>,
    /// What the controller assumes of its drive: `None` (the default)
    /// gives it [`SimConfig::drive`], the drive it has; `Some` another (an
    /// ideal one: a controller that knows nothing of its drive).
    pub controller_drive: Option<Drive<Vec<f64>>>,
    /// What the controller's step does about its drive.
    pub compensation: Compensation,
    /// What a sampled run's trajectory records in `q1`, `x1` and `u`: the
    /// plant's state and the torque acting (the default), or what a robot
    /// logs (the readings and the torque sent).
    pub log: Log,
    /// Called with the fraction of simulated time done (0..=1), about every
    /// 1 %, the last call with 1.0 at the final output sample.
    pub progress: Option<Box<dyn FnMut(f64)>>,
}

impl SimConfig {
    /// The model's scenario and gains, continuous time, default integrator,
    /// output every 0.01 s, linear observer, no progress callback.
    pub fn new(model: &SimModel) -> Self {
        SimConfig {
            duration: model.scenario.duration,
            output_step: 0.01,
            integrator: Integrator::default(),
            mode: Mode::Continuous,
            gains: model.gains.clone(),
            observer: ObserverKind::Linear,
            torque_limits: model.torque_limits.clone(),
            observer_torque: ObserverTorque::Applied,
            sensors: Sensors::default(),
            velocity: VelocitySource::Observers,
            drive: model.drive.clone(),
            controller_drive: None,
            compensation: Compensation::default(),
            log: Log::Plant,
            progress: None,
        }
    }

    /// The drive the controller assumes ([`SimConfig::controller_drive`]).
    pub fn controller_drive(&self) -> Option<&Drive<Vec<f64>>> {
        self.controller_drive.as_ref().or(self.drive.as_ref())
    }
}

impl fmt::Debug for SimConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SimConfig")
            .field("duration", &self.duration)
            .field("output_step", &self.output_step)
            .field("integrator", &self.integrator)
            .field("mode", &self.mode)
            .field("gains", &self.gains)
            .field("observer", &self.observer)
            .field("torque_limits", &self.torque_limits)
            .field("observer_torque", &self.observer_torque)
            .field("sensors", &self.sensors)
            .field("velocity", &self.velocity)
            .field("drive", &self.drive)
            .field("controller_drive", &self.controller_drive)
            .field("compensation", &self.compensation)
            .field("log", &self.log)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// Checks that `cfg` can run on `model`: consistent joint counts, a valid
/// scenario, gains, times, rate, limits and sensor options.
pub(crate) fn validate(model: &SimModel, cfg: &SimConfig) -> Result<(), SimError> {
    let n = model.plant.n();
    let bad = |m: String| Err(SimError::BadConfig(m));
    if model.law.n() != n {
        return bad(format!("law has {} joints, plant {n}", model.law.n()));
    }
    model
        .scenario
        .validate(n)
        .map_err(|e| SimError::BadConfig(e.to_string()))?;
    let p = &*model.plant;
    for (name, v) in [
        ("stiffness", p.stiffness()),
        ("actuator inertia", p.actuator_inertia()),
        ("actuator damping", p.actuator_damping()),
    ] {
        if v.len() != n {
            return bad(format!("{name} has {} entries, need {n}", v.len()));
        }
    }
    if !p
        .actuator_inertia()
        .iter()
        .all(|j| j.is_finite() && *j > 0.0)
    {
        return bad("actuator inertia must be > 0".into());
    }
    if !cfg.gains.is_valid(model.plant.n()) {
        return bad(format!("gains must be finite and > 0: {:?}", cfg.gains));
    }
    if !(cfg.duration.is_finite() && cfg.duration >= 0.0) {
        return bad(format!("duration = {}: need finite, ≥ 0", cfg.duration));
    }
    if !(cfg.output_step.is_finite() && cfg.output_step > 0.0) {
        return bad(format!("output step = {}: need > 0", cfg.output_step));
    }
    if cfg.duration / cfg.output_step > 1e8 {
        return bad("more than 1e8 output samples".into());
    }
    if let Mode::Sampled { rate_hz } = cfg.mode
        && !(rate_hz.is_finite() && rate_hz > 0.0 && cfg.duration * rate_hz <= 1e9)
    {
        return bad(format!(
            "sample rate = {rate_hz} Hz: need > 0 (and ≤ 1e9 samples)"
        ));
    }
    if let Some(lim) = &cfg.torque_limits {
        if lim.len() != n {
            return bad(format!("{} torque limits for {n} joints", lim.len()));
        }
        if !lim.iter().all(|l| l.is_finite() && *l > 0.0) {
            return bad(format!("torque limits must be finite and > 0: {lim:?}"));
        }
    }
    if model.law.actuator_inertia().len() != n
        || !model.law.actuator_inertia().iter().all(|j| *j > 0.0)
    {
        return bad("the law's actuator inertia must have n entries > 0".into());
    }
    let sampled = matches!(cfg.mode, Mode::Sampled { .. });
    let se = &cfg.sensors;
    if let Err(e) = se.validate() {
        return bad(e);
    }
    if !sampled && !se.is_exact() {
        return bad(
            "encoder quantization and measurement noise need a sampled-data run (a rate)".into(),
        );
    }
    for (whose, d) in [
        ("the plant's", &cfg.drive),
        ("the controller's", &cfg.controller_drive),
    ] {
        let Some(d) = d else { continue };
        d.validate(n)
            .map_err(|e| SimError::BadConfig(format!("{whose} {e}")))?;
        if !sampled && loop_delay(d) > 0.0 {
            return bad(format!(
                "{whose} drive has a delay: delays need a sampled-data run (a rate)"
            ));
        }
    }
    if let Some(d) = cfg.controller_drive()
        && loop_delay(d) > MAX_DELAY as f64
    {
        return bad(format!(
            "the controller's loop delay is {} periods: it compensates at most {MAX_DELAY}",
            loop_delay(d)
        ));
    }
    if cfg.velocity == VelocitySource::FiniteDifference {
        if !sampled {
            return bad("finite-difference velocities need a sampled-data run (a rate)".into());
        }
        if cfg.observer != ObserverKind::Linear {
            return bad(
                "finite-difference velocities replace the observers: no observer variant applies"
                    .into(),
            );
        }
    }
    Ok(())
}
