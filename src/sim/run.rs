//! Closed-loop simulation of a [`SimModel`]: the plant of eqs 1–2 under the
//! model's law, in continuous time or as a sampled-data loop.
//!
//! Plant (`docs/control-law.md`, eqs 1–2):
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! q̈1 is found with a Cholesky factorisation of D(q1); a D that is not
//! positive definite at a reached state stops the run with
//! [`SimError::NotPositiveDefinite`].
//!
//! * [`Mode::Continuous`]: the state `[q1, q̇1, x1, x2, p1, p2]` is
//!   integrated as one ODE, the law evaluated inside the derivative with the
//!   reference at the same t.
//! * [`Mode::Sampled`]: at t_k = k / rate the law reads exact samples of q1
//!   and x1 and the reference at t_k; u is held until t_{k+1} (zero-order
//!   hold) while the plant `[q1, q̇1, x1, x2]` is integrated, and p1, p2
//!   advance by forward Euler, `p ← p + ṗ / rate` — what
//!   `fjctrl::Controller::step` does.
//!
//! Both start the observers as `docs/control-law.md` pins
//! (`fjctrl::Controller::reset`):
//! `p1(0) = (λ1 e1(0) − q̇1d(0)) − l1 e1(0)`, `p2(0) = −l2 x1(0)`.

use std::fmt;
use std::io::{self, Write};

use fjctrl::{Gains, Sample};
use nalgebra::{DMatrix, DVector};

use super::integrate::{Dp5, DpOptions, IntegrateError, Rk4, Stats};
use super::{Inputs, Output, SimModel};

/// A state component beyond this magnitude counts as divergence.
pub const DIVERGENCE_LIMIT: f64 = 1e12;

/// How the ODE is integrated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4) ([`Dp5`]), stepping to each output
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
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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
    /// two_link (see README).
    NonlinearOppositeSign,
}

/// The position sensors of a sampled-data run: what the controller reads
/// instead of the exact q1 and x1 (only with [`Mode::Sampled`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensors {
    /// Encoder resolution on both q1 and x1, counts per revolution: a
    /// reading is the nearest multiple of 2π / counts. `None`: exact.
    pub encoder_counts: Option<f64>,
    /// Standard deviation of additive Gaussian noise on every position
    /// reading (after quantization), rad; 0: none.
    pub noise_std: f64,
    /// Seed of the noise (ChaCha8, so the same seed gives the same run on
    /// every platform).
    pub seed: u64,
}

impl Sensors {
    /// True when the controller reads exact positions.
    pub fn is_exact(&self) -> bool {
        self.encoder_counts.is_none() && self.noise_std == 0.0
    }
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

/// What drives the actuator observer (eq 24) on a joint whose torque is
/// clipped by a limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObserverTorque {
    /// What `fjctrl::Controller::step` does: the torque actually applied,
    /// with the auxiliary signal v left out of ṗ2 — eq 24 becomes the plain
    /// observer `ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u_applied`, whose
    /// error obeys `x̃̇2 = −(l2 + J⁻¹B) x̃2` whatever the torque.
    #[default]
    Applied,
    /// The applied torque in eq 24 as printed, v kept. v = z1 + (k1 + l2) z2
    /// is cancelled inside u (eq 28); with u frozen at a limit its
    /// `(k1 + l2) x̂2` is positive feedback on x̂2 at rate ≈ k1 − J⁻¹B
    /// (352 /s on two_link's joint 1): shown to diverge.
    AppliedKeepingV,
    /// The torque the law commanded, before the limit: x̂2 follows an
    /// actuator that does not exist.
    Commanded,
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
            gains: model.gains,
            observer: ObserverKind::Linear,
            torque_limits: model.torque_limits.clone(),
            observer_torque: ObserverTorque::Applied,
            sensors: Sensors::default(),
            velocity: VelocitySource::Observers,
            progress: None,
        }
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
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// Work counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    /// The integrator's accepted / rejected steps and right-hand-side evaluations.
    pub integrator: Stats,
    /// Evaluations of the control law (inside the derivative, at samples
    /// and at output times).
    pub law_evaluations: usize,
    /// Controller samples taken (sampled mode; 0 in continuous mode).
    pub samples: usize,
    /// Law evaluations (sampled: samples; continuous: output times) at
    /// which a torque limit clipped some joint's torque.
    pub saturated: usize,
}

/// A simulated run, sampled at `t`. Every per-sample field is indexed
/// `[sample][joint]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Number of joints.
    pub n: usize,
    /// Output times, s: `k · output_step`, from 0.
    pub t: Vec<f64>,
    /// Link positions q1.
    pub q1: Vec<Vec<f64>>,
    /// Link velocities q̇1.
    pub dq1: Vec<Vec<f64>>,
    /// Actuator positions x1.
    pub x1: Vec<Vec<f64>>,
    /// Actuator velocities x2.
    pub x2: Vec<Vec<f64>>,
    /// Reference q1d.
    pub q1d: Vec<Vec<f64>>,
    /// Reference velocity q̇1d.
    pub dq1d: Vec<Vec<f64>>,
    /// Tracking error e1 = q1 − q1d.
    pub e1: Vec<Vec<f64>>,
    /// Torque u applied at that time (sampled mode: the value held).
    pub u: Vec<Vec<f64>>,
    /// Observer state p1 (sampled mode: the value the last sample used).
    pub p1: Vec<Vec<f64>>,
    /// Observer state p2 (sampled mode: the value the last sample used).
    pub p2: Vec<Vec<f64>>,
    /// r̃1 = r1 − r̂1 with the true r1 = q̇1 − q̇1d + λ1 e1 and the
    /// observer's r̂1 = p1 + l1 e1 (sampled mode: the r̂1 the controller
    /// formed at its last sample, from p1 and the sampled q1, held).
    pub r1_tilde: Vec<Vec<f64>>,
    /// x̃2 = x2 − x̂2 with x̂2 = p2 + l2 x1 (sampled mode: formed at the last
    /// sample and held, like r̂1).
    pub x2_tilde: Vec<Vec<f64>>,
    /// Work counters.
    pub stats: RunStats,
    /// True when the model's law was interpreted rather than compiled.
    pub interpreted: bool,
}

impl Trajectory {
    fn with_capacity(n: usize, rows: usize, interpreted: bool) -> Self {
        let v = || Vec::with_capacity(rows);
        Trajectory {
            n,
            t: Vec::with_capacity(rows),
            q1: v(),
            dq1: v(),
            x1: v(),
            x2: v(),
            q1d: v(),
            dq1d: v(),
            e1: v(),
            u: v(),
            p1: v(),
            p2: v(),
            r1_tilde: v(),
            x2_tilde: v(),
            stats: RunStats::default(),
            interpreted,
        }
    }

    /// Number of output samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The CSV header: `t`, then for each quantity in the order q1, dq1, x1,
    /// x2, q1d, u, p1, p2, dq1d, r1_tilde, x2_tilde, e1 its columns
    /// `name_0 … name_{n−1}`: the suffix is the 0-based joint index (the
    /// Rust arrays' index), so `q1_0` is joint 1, the model file's `q1`.
    pub fn csv_header(&self) -> String {
        let mut h = String::from("t");
        for name in CSV_COLUMNS {
            for i in 0..self.n {
                h.push_str(&format!(",{name}_{i}"));
            }
        }
        h
    }

    fn columns(&self) -> [&Vec<Vec<f64>>; 12] {
        [
            &self.q1,
            &self.dq1,
            &self.x1,
            &self.x2,
            &self.q1d,
            &self.u,
            &self.p1,
            &self.p2,
            &self.dq1d,
            &self.r1_tilde,
            &self.x2_tilde,
            &self.e1,
        ]
    }

    /// Writes the header ([`Trajectory::csv_header`]) and one row per sample;
    /// numbers are Rust's shortest round-trip form of the f64.
    pub fn write_csv(&self, w: &mut impl Write) -> io::Result<()> {
        writeln!(w, "{}", self.csv_header())?;
        let cols = self.columns();
        let mut line = String::new();
        for k in 0..self.t.len() {
            line.clear();
            line.push_str(&format!("{}", self.t[k]));
            for c in cols {
                for v in &c[k] {
                    line.push(',');
                    line.push_str(&format!("{v}"));
                }
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// Column names of [`Trajectory::write_csv`], in order (each has `_i` per joint).
pub const CSV_COLUMNS: [&str; 12] = [
    "q1", "dq1", "x1", "x2", "q1d", "u", "p1", "p2", "dq1d", "r1_tilde", "x2_tilde", "e1",
];

/// Why a simulation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A state (or torque) became non-finite or exceeded 1e12 in magnitude,
    /// or the integrator ran out of steps (see [`MAX_STEPS_PER_SECOND`])
    /// while the state grew 1000-fold or beyond 1e6.
    Diverged {
        /// About when, s.
        t: f64,
    },
    /// D(q1) is not positive definite at a state reached.
    NotPositiveDefinite {
        /// When, s.
        t: f64,
        /// The link positions.
        q1: Vec<f64>,
    },
    /// The adaptive step size underflowed.
    StepSizeUnderflow {
        /// When, s.
        t: f64,
        /// The step size, s.
        h: f64,
    },
    /// The adaptive integrator used up its step budget
    /// ([`MAX_STEPS_PER_SECOND`]) on a state that is not running away: a
    /// model too stiff for it (try RK4 with a small dt).
    TooManySteps {
        /// When, s.
        t: f64,
    },
    /// The configuration or the model cannot be run.
    BadConfig(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Diverged { t } => {
                write!(f, "the simulation diverged at t ≈ {} s", round_time(*t))
            }
            SimError::NotPositiveDefinite { t, q1 } => write!(
                f,
                "D(q1) is not positive definite at t = {t} s, q1 = {q1:?}"
            ),
            SimError::StepSizeUnderflow { t, h } => {
                write!(
                    f,
                    "integrator step size underflow at t = {t} s (h = {h:e} s)"
                )
            }
            SimError::TooManySteps { t } => {
                write!(f, "integrator step limit reached at t = {t} s")
            }
            SimError::BadConfig(m) => write!(f, "cannot simulate: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

/// A time for a message: to the millisecond (the resolution of a sampled
/// run at 1 kHz, and finer than an output step), in scientific notation
/// below 1 ms.
pub fn round_time(t: f64) -> String {
    if t.abs() >= 1e-3 || t == 0.0 {
        format!("{t:.3}")
    } else {
        format!("{t:.1e}")
    }
}

/// A component of the simulated state, for saying what diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// q1, a link angle.
    LinkAngle,
    /// q̇1, a link velocity.
    LinkVelocity,
    /// x1, an actuator angle.
    ActuatorAngle,
    /// x2, an actuator velocity.
    ActuatorVelocity,
    /// p1, the link-velocity observer's state (r̂1 = p1 + l1 e1).
    ObserverP1,
    /// p2, the actuator-velocity observer's state (x̂2 = p2 + l2 x1).
    ObserverP2,
    /// u, the torque the law asks for.
    Torque,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::LinkAngle => "q1 (link angle, rad)",
            Quantity::LinkVelocity => "q̇1 (link velocity, rad/s)",
            Quantity::ActuatorAngle => "x1 (actuator angle, rad)",
            Quantity::ActuatorVelocity => "x2 (actuator velocity, rad/s)",
            Quantity::ObserverP1 => "p1 (state of the link-velocity observer, r̂1 = p1 + l1 e1)",
            Quantity::ObserverP2 => "p2 (state of the actuator-velocity observer, x̂2 = p2 + l2 x1)",
            Quantity::Torque => "u (torque, N·m)",
        })
    }
}

/// How the diverging component showed it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Passed {
    /// It became NaN or infinite.
    NotFinite,
    /// Its magnitude exceeded [`DIVERGENCE_LIMIT`].
    Limit,
    /// No component passed a bound, but the integrator could not go on
    /// (its step budget used up while the state ran away, or its next step
    /// not finite): the component is the largest one.
    Largest,
}

/// What diverged: which state of which joint passed which bound, and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Divergence {
    /// When, s (the time of the state examined).
    pub t: f64,
    /// Which state.
    pub quantity: Quantity,
    /// The joint, 0-based (joint `joint + 1` of the model file).
    pub joint: usize,
    /// Its value.
    pub value: f64,
    /// How it diverged.
    pub passed: Passed,
}

impl Divergence {
    /// The first component of `parts` (in order) that is not finite, else
    /// the first beyond [`DIVERGENCE_LIMIT`], else the largest in magnitude;
    /// `None` when there are no components.
    pub fn locate(t: f64, parts: &[(Quantity, &[f64])]) -> Option<Divergence> {
        let at = |passed, q: Quantity, i: usize, v: f64| Divergence {
            t,
            quantity: q,
            joint: i,
            value: v,
            passed,
        };
        let all = || {
            parts
                .iter()
                .flat_map(|(q, v)| v.iter().enumerate().map(move |(i, x)| (*q, i, *x)))
        };
        if let Some((q, i, v)) = all().find(|(_, _, v)| !v.is_finite()) {
            return Some(at(Passed::NotFinite, q, i, v));
        }
        if let Some((q, i, v)) = all().find(|(_, _, v)| v.abs() > DIVERGENCE_LIMIT) {
            return Some(at(Passed::Limit, q, i, v));
        }
        all()
            .fold(None, |best: Option<(Quantity, usize, f64)>, c| match best {
                Some(b) if b.2.abs() >= c.2.abs() => Some(b),
                _ => Some(c),
            })
            .map(|(q, i, v)| at(Passed::Largest, q, i, v))
    }
}

impl Divergence {
    /// What diverged and how, without the time: `p2 (…) of joint 1
    /// reached -1.03e12, beyond the divergence bound ±1e12`.
    pub fn what(&self) -> String {
        let what = format!("{} of joint {}", self.quantity, self.joint + 1);
        match self.passed {
            Passed::NotFinite => format!("{what} became {}", self.value),
            Passed::Limit => format!(
                "{what} reached {:.2e}, beyond the divergence bound ±{DIVERGENCE_LIMIT:.0e}",
                self.value
            ),
            Passed::Largest => format!(
                "the integrator could not go on (ever shorter steps: a state running away); the largest state was {what} = {:.2e}",
                self.value
            ),
        }
    }
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at t ≈ {} s", self.what(), round_time(self.t))
    }
}

/// A run that stopped early: why, what diverged (for a divergence), and
/// the trajectory up to the last output sample before the stop.
#[derive(Clone, Debug, PartialEq)]
pub struct Stopped {
    /// Why it stopped.
    pub error: SimError,
    /// For [`SimError::Diverged`]: which state passed which bound.
    pub divergence: Option<Divergence>,
    /// The output samples recorded before the stop (empty when the
    /// configuration was refused).
    pub trajectory: Trajectory,
}

impl fmt::Display for Stopped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.error)?;
        if let Some(d) = &self.divergence {
            write!(f, ": {}", d.what())?;
        }
        Ok(())
    }
}

impl From<IntegrateError<SimError>> for SimError {
    fn from(e: IntegrateError<SimError>) -> Self {
        match e {
            IntegrateError::Rhs(e) => e,
            IntegrateError::Diverged { t } => SimError::Diverged { t },
            IntegrateError::StepSizeUnderflow { t, h } => SimError::StepSizeUnderflow { t, h },
            IntegrateError::TooManySteps { t } => SimError::TooManySteps { t },
            IntegrateError::BadArgument(m) => SimError::BadConfig(m.to_string()),
        }
    }
}

/// Step budget of the adaptive integrator between two consecutive
/// output/sample times: this many steps per simulated second, and at least
/// [`MIN_STEPS_PER_INTERVAL`]. The paper's models need about 5 000 per
/// second; a run that exhausts the budget is almost always one diverging
/// into ever faster motion (link velocities of 1e6 rad/s make the Coriolis
/// term demand ever shorter steps long before any state reaches 1e12).
pub const MAX_STEPS_PER_SECOND: f64 = 1e6;
/// Smallest step budget of one interval.
pub const MIN_STEPS_PER_INTERVAL: usize = 10_000;

/// The chosen integrator, stepping one interval at a time.
enum Stepper {
    Dp(Dp5),
    Rk(Rk4),
}

impl Stepper {
    fn new(len: usize, integrator: Integrator) -> Result<Self, SimError> {
        match integrator {
            Integrator::DormandPrince { rtol, atol } => {
                if !(rtol.is_finite() && atol.is_finite() && rtol >= 0.0 && atol >= 0.0)
                    || rtol + atol == 0.0
                {
                    return Err(SimError::BadConfig(format!(
                        "Dormand–Prince tolerances rtol = {rtol}, atol = {atol}: need finite, ≥ 0, not both 0"
                    )));
                }
                Ok(Stepper::Dp(Dp5::new(
                    len,
                    DpOptions {
                        rtol,
                        atol,
                        max_abs: DIVERGENCE_LIMIT,
                        ..DpOptions::default()
                    },
                )))
            }
            Integrator::Rk4 { dt } => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(SimError::BadConfig(format!("RK4 dt = {dt}: need > 0")));
                }
                let mut r = Rk4::new(len, dt);
                r.max_abs = DIVERGENCE_LIMIT;
                Ok(Stepper::Rk(r))
            }
        }
    }

    fn integrate<F>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut [f64],
        t_end: f64,
    ) -> Result<(), SimError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), SimError>,
    {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        match self {
            Stepper::Dp(s) => {
                let budget = ((t_end - *t) * MAX_STEPS_PER_SECOND).ceil();
                s.opts.max_steps = MIN_STEPS_PER_INTERVAL.max(budget.min(1e12) as usize);
                s.integrate(f, t, x, t_end)
            }
            Stepper::Rk(s) => s.integrate(f, t, x, t_end),
        }
        .map_err(|e| match e {
            // Out of steps with a state 1000× larger than at the interval's
            // start (or beyond 1e6): a run diverging into ever faster
            // motion, not a merely stiff one.
            IntegrateError::TooManySteps { t }
                if x.iter()
                    .any(|v| v.abs() > 1e3 * (1.0 + scale) || v.abs() > 1e6) =>
            {
                SimError::Diverged { t }
            }
            e => SimError::from(e),
        })
    }

    /// The right-hand side changes discontinuously here (new held u).
    fn restart(&mut self) {
        if let Stepper::Dp(s) = self {
            s.restart();
        }
    }

    fn stats(&self) -> Stats {
        match self {
            Stepper::Dp(s) => s.stats,
            Stepper::Rk(s) => s.stats,
        }
    }
}

/// The model with work buffers: plant accelerations and law evaluations.
struct Env<'a> {
    model: &'a SimModel,
    gains: Gains,
    observer: ObserverKind,
    torque_limits: Option<Vec<f64>>,
    observer_torque: ObserverTorque,
    /// Whether the last law evaluation clipped a torque.
    clipped: bool,
    n: usize,
    inputs: Inputs,
    d: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    law_evaluations: usize,
}

impl<'a> Env<'a> {
    fn new(model: &'a SimModel, gains: Gains, observer: ObserverKind) -> Self {
        let n = model.plant.n();
        let z = vec![0.0; n];
        Env {
            model,
            gains,
            observer,
            torque_limits: None,
            observer_torque: ObserverTorque::Applied,
            clipped: false,
            n,
            inputs: Inputs {
                q1: z.clone(),
                x1: z.clone(),
                p1: z.clone(),
                p2: z.clone(),
                q1d: z.clone(),
                q1d_dot: z.clone(),
                q1d_ddot: z.clone(),
                q1d_d3: z.clone(),
                q1d_d4: z,
            },
            d: vec![0.0; n * n],
            c: vec![0.0; n * n],
            g: vec![0.0; n],
            law_evaluations: 0,
        }
    }

    /// Fills the reference part of `inputs` at time t.
    fn reference(&mut self, t: f64) {
        for (i, r) in self.model.scenario.reference.iter().enumerate() {
            let s = r.sample(t);
            self.inputs.q1d[i] = s.q;
            self.inputs.q1d_dot[i] = s.dq;
            self.inputs.q1d_ddot[i] = s.ddq;
            self.inputs.q1d_d3[i] = s.d3q;
            self.inputs.q1d_d4[i] = s.d4q;
        }
    }

    /// The law at (t, q1, x1, p1, p2), with the Fig. 4 term added to ṗ1 for
    /// the nonlinear observer (which needs the true q̇1 `dq1`).
    fn law(
        &mut self,
        t: f64,
        q1: &[f64],
        dq1: &[f64],
        x1: &[f64],
        p1: &[f64],
        p2: &[f64],
    ) -> Result<Output, SimError> {
        self.reference(t);
        self.inputs.q1.copy_from_slice(q1);
        self.inputs.x1.copy_from_slice(x1);
        self.inputs.p1.copy_from_slice(p1);
        self.inputs.p2.copy_from_slice(p2);
        self.law_evaluations += 1;
        let mut out = self.model.law.control(&self.inputs, &self.gains);
        if matches!(
            self.observer,
            ObserverKind::Nonlinear | ObserverKind::NonlinearOppositeSign
        ) {
            let n = self.n;
            let g = self.gains;
            // r̃1 = r1 − r̂1 = (q̇1 − q̇1d + λ1 e1) − (p1 + l1 e1).
            let rt: Vec<f64> = (0..n)
                .map(|i| {
                    let e1 = q1[i] - self.inputs.q1d[i];
                    dq1[i] - self.inputs.q1d_dot[i] + g.lambda1 * e1 - (p1[i] + g.l1 * e1)
                })
                .collect();
            // w = kd r̃1 + C(q1, q̇1d) r̃1; ṗ1 −= D⁻¹ w.
            let qd_dot = self.inputs.q1d_dot.clone();
            self.model.plant.coriolis(q1, &qd_dot, &mut self.c);
            let w: Vec<f64> = (0..n)
                .map(|i| g.kd * rt[i] + (0..n).map(|j| self.c[i * n + j] * rt[j]).sum::<f64>())
                .collect();
            let dinv_w = self.solve_d(t, q1, w)?;
            let sign = if self.observer == ObserverKind::Nonlinear {
                -1.0
            } else {
                1.0
            };
            for (p, d) in out.p1_dot.iter_mut().zip(&dinv_w) {
                *p += sign * d;
            }
        }
        self.saturate(&mut out);
        Ok(out)
    }

    /// Clamps u to the torque limits; under [`ObserverTorque::Applied`]
    /// ṗ2 (eq 24, linear in u through J⁻¹u) is moved to the applied torque:
    /// `ṗ2 += J⁻¹ (u_applied − u)` with the controller's J.
    fn saturate(&mut self, out: &mut Output) {
        self.clipped = false;
        let Some(lim) = &self.torque_limits else {
            return;
        };
        let j = self.model.law.actuator_inertia();
        for i in 0..self.n {
            let u = out.u[i];
            let applied = u.clamp(-lim[i], lim[i]);
            if applied != u {
                self.clipped = true;
                match self.observer_torque {
                    ObserverTorque::Applied => out.p2_dot[i] += (applied - u) / j[i] - out.v[i],
                    ObserverTorque::AppliedKeepingV => out.p2_dot[i] += (applied - u) / j[i],
                    ObserverTorque::Commanded => {}
                }
                out.u[i] = applied;
            }
        }
    }

    /// D(q1)⁻¹ b by Cholesky. Non-finite q1 gives NaN (the integrator then
    /// rejects the step); a D that is not positive definite is an error.
    fn solve_d(&mut self, t: f64, q1: &[f64], b: Vec<f64>) -> Result<Vec<f64>, SimError> {
        let n = self.n;
        if !q1.iter().chain(&b).all(|v| v.is_finite()) {
            return Ok(vec![f64::NAN; n]);
        }
        self.model.plant.inertia(q1, &mut self.d);
        if !self.d.iter().all(|v| v.is_finite()) {
            return Ok(vec![f64::NAN; n]);
        }
        let dm = DMatrix::from_row_slice(n, n, &self.d);
        let Some(ch) = dm.cholesky() else {
            return Err(SimError::NotPositiveDefinite { t, q1: q1.to_vec() });
        };
        Ok(ch.solve(&DVector::from_vec(b)).data.into())
    }

    /// q̈1 of eq 1 into `ddq`.
    fn link_accel(
        &mut self,
        t: f64,
        q1: &[f64],
        dq1: &[f64],
        x1: &[f64],
        ddq: &mut [f64],
    ) -> Result<(), SimError> {
        let n = self.n;
        let plant = &*self.model.plant;
        plant.coriolis(q1, dq1, &mut self.c);
        plant.gravity(q1, &mut self.g);
        let k = plant.stiffness();
        let rhs: Vec<f64> = (0..n)
            .map(|i| {
                -(0..n).map(|j| self.c[i * n + j] * dq1[j]).sum::<f64>()
                    - self.g[i]
                    - k[i] * (q1[i] - x1[i])
            })
            .collect();
        let a = self.solve_d(t, q1, rhs)?;
        ddq.copy_from_slice(&a);
        Ok(())
    }

    /// ẍ1 of eq 2.
    fn actuator_accel(&self, i: usize, q1: f64, x1: f64, x2: f64, u: f64) -> f64 {
        let p = &*self.model.plant;
        (u - p.actuator_damping()[i] * x2 - p.stiffness()[i] * (x1 - q1)) / p.actuator_inertia()[i]
    }

    /// Derivative of the plant state `[q1, q̇1, x1, x2]` under torque u.
    fn plant_rhs(&mut self, t: f64, s: &[f64], u: &[f64], ds: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let (q1, rest) = s.split_at(n);
        let (dq1, rest) = rest.split_at(n);
        let (x1, rest) = rest.split_at(n);
        let x2 = &rest[..n];
        ds[..n].copy_from_slice(dq1);
        let (_, drest) = ds.split_at_mut(n);
        let (ddq1, drest) = drest.split_at_mut(n);
        self.link_accel(t, q1, dq1, x1, ddq1)?;
        let (dx1, dx2) = drest.split_at_mut(n);
        dx1.copy_from_slice(x2);
        for i in 0..n {
            dx2[i] = self.actuator_accel(i, q1[i], x1[i], x2[i], u[i]);
        }
        Ok(())
    }

    /// Derivative of the continuous closed-loop state `[q1, q̇1, x1, x2, p1, p2]`.
    fn closed_loop_rhs(&mut self, t: f64, s: &[f64], ds: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let out = self.law(
            t,
            &s[..n],
            &s[n..2 * n],
            &s[2 * n..3 * n],
            &s[4 * n..5 * n],
            &s[5 * n..6 * n],
        )?;
        self.plant_rhs(t, &s[..4 * n], &out.u, &mut ds[..4 * n])?;
        ds[4 * n..5 * n].copy_from_slice(&out.p1_dot);
        ds[5 * n..6 * n].copy_from_slice(&out.p2_dot);
        Ok(())
    }

    /// The observer estimates r̂1 = p1 + l1 e1 and x̂2 = p2 + l2 x1 at
    /// (t, q1, x1, p1, p2).
    fn estimates(&mut self, t: f64, q1: &[f64], x1: &[f64], p1: &[f64], p2: &[f64]) -> Estimates {
        self.reference(t);
        let g = self.gains;
        let n = self.n;
        Estimates {
            r1_hat: (0..n)
                .map(|i| p1[i] + g.l1 * (q1[i] - self.inputs.q1d[i]))
                .collect(),
            x2_hat: (0..n).map(|i| p2[i] + g.l2 * x1[i]).collect(),
        }
    }

    /// Appends one output row: plant state `[q1, q̇1, x1, x2]`, observer
    /// states, torque and the estimates to compare the true r1, x2 with.
    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        tr: &mut Trajectory,
        t: f64,
        plant: &[f64],
        p1: &[f64],
        p2: &[f64],
        u: &[f64],
        est: &Estimates,
    ) {
        let n = self.n;
        self.reference(t);
        let g = self.gains;
        let q1 = &plant[..n];
        let dq1 = &plant[n..2 * n];
        let x1 = &plant[2 * n..3 * n];
        let x2 = &plant[3 * n..4 * n];
        let e1: Vec<f64> = (0..n).map(|i| q1[i] - self.inputs.q1d[i]).collect();
        tr.t.push(t);
        tr.q1.push(q1.to_vec());
        tr.dq1.push(dq1.to_vec());
        tr.x1.push(x1.to_vec());
        tr.x2.push(x2.to_vec());
        tr.q1d.push(self.inputs.q1d.clone());
        tr.dq1d.push(self.inputs.q1d_dot.clone());
        tr.u.push(u.to_vec());
        tr.p1.push(p1.to_vec());
        tr.p2.push(p2.to_vec());
        tr.r1_tilde.push(
            (0..n)
                .map(|i| dq1[i] - self.inputs.q1d_dot[i] + g.lambda1 * e1[i] - est.r1_hat[i])
                .collect(),
        );
        tr.x2_tilde
            .push((0..n).map(|i| x2[i] - est.x2_hat[i]).collect());
        tr.e1.push(e1);
    }
}

/// Observer estimates r̂1, x̂2.
struct Estimates {
    r1_hat: Vec<f64>,
    x2_hat: Vec<f64>,
}

/// [`Sensors`] with its noise generator.
struct SensorModel {
    step: Option<f64>,
    noise: Option<rand_distr::Normal<f64>>,
    rng: rand_chacha::ChaCha8Rng,
}

impl SensorModel {
    fn new(s: Sensors) -> Self {
        use rand::SeedableRng;
        SensorModel {
            step: s.encoder_counts.map(|c| std::f64::consts::TAU / c),
            // validate() has checked noise_std is finite and ≥ 0.
            noise: (s.noise_std > 0.0)
                .then(|| rand_distr::Normal::new(0.0, s.noise_std).ok())
                .flatten(),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(s.seed),
        }
    }

    /// The readings of the exact positions `y` into `out`.
    fn read(&mut self, y: &[f64], out: &mut [f64]) {
        use rand_distr::Distribution;
        for (o, &v) in out.iter_mut().zip(y) {
            let q = match self.step {
                Some(d) => (v / d).round() * d,
                None => v,
            };
            *o = match &self.noise {
                Some(nd) => q + nd.sample(&mut self.rng),
                None => q,
            };
        }
    }
}

fn check_finite(t: f64, v: &[f64]) -> Result<(), SimError> {
    if v.iter()
        .all(|x| x.is_finite() && x.abs() <= DIVERGENCE_LIMIT)
    {
        Ok(())
    } else {
        Err(SimError::Diverged { t })
    }
}

fn validate(model: &SimModel, cfg: &SimConfig) -> Result<(), SimError> {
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
    if !cfg.gains.is_valid() {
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
    if let Some(c) = se.encoder_counts
        && !(c.is_finite() && c >= 1.0)
    {
        return bad(format!("encoder counts per revolution = {c}: need ≥ 1"));
    }
    if !(se.noise_std.is_finite() && se.noise_std >= 0.0) {
        return bad(format!(
            "noise standard deviation = {}: need ≥ 0",
            se.noise_std
        ));
    }
    if !sampled && !se.is_exact() {
        return bad(
            "encoder quantization and measurement noise need a sampled-data run (a rate)".into(),
        );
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

/// Reports progress at most about 100 times.
struct Progress<'a> {
    cb: Option<&'a mut Box<dyn FnMut(f64)>>,
    end: f64,
    next: f64,
}

impl Progress<'_> {
    fn at(&mut self, t: f64) {
        if let Some(cb) = self.cb.as_mut() {
            let frac = if self.end > 0.0 {
                (t / self.end).min(1.0)
            } else {
                1.0
            };
            if frac >= self.next || frac >= 1.0 {
                cb(frac);
                self.next = frac + 0.01;
            }
        }
    }
}

/// Runs the model's scenario under `cfg`. Output rows at `k · output_step`
/// for k = 0 ..= ⌊duration / output_step⌋ (with a 1e-9 relative slack).
/// [`simulate_to_stop`] also returns what a stopped run recorded.
pub fn simulate(model: &SimModel, cfg: &mut SimConfig) -> Result<Trajectory, SimError> {
    simulate_to_stop(model, cfg).map_err(|s| s.error)
}

/// [`simulate`], but a run that stops early (a divergence, an indefinite
/// D, an integrator failure) returns what it recorded up to its last
/// output sample, and for a divergence which state passed which bound.
pub fn simulate_to_stop(model: &SimModel, cfg: &mut SimConfig) -> Result<Trajectory, Box<Stopped>> {
    let mut tr = Trajectory::with_capacity(model.plant.n(), 0, model.interpreted);
    match run_into(model, cfg, &mut tr) {
        Ok(()) => Ok(tr),
        Err((error, divergence)) => Err(Box::new(Stopped {
            error,
            divergence,
            trajectory: tr,
        })),
    }
}

/// Why a run stopped, with what diverged when it did.
type Stop = (SimError, Option<Divergence>);

/// A stop for `e`; a divergence is located among `parts`.
fn stop(e: SimError, parts: &[(Quantity, &[f64])]) -> Stop {
    match e {
        SimError::Diverged { t } => (e, Divergence::locate(t, parts)),
        e => (e, None),
    }
}

/// The named parts of a plant state `[q1, q̇1, x1, x2]` and, if given,
/// the observer states.
fn parts<'a>(
    n: usize,
    plant: &'a [f64],
    p: Option<(&'a [f64], &'a [f64])>,
) -> Vec<(Quantity, &'a [f64])> {
    let mut out = vec![
        (Quantity::LinkAngle, &plant[..n]),
        (Quantity::LinkVelocity, &plant[n..2 * n]),
        (Quantity::ActuatorAngle, &plant[2 * n..3 * n]),
        (Quantity::ActuatorVelocity, &plant[3 * n..4 * n]),
    ];
    if let Some((p1, p2)) = p {
        out.push((Quantity::ObserverP1, p1));
        out.push((Quantity::ObserverP2, p2));
    }
    out
}

/// The run itself, recording into `tr`.
fn run_into(model: &SimModel, cfg: &mut SimConfig, tr: &mut Trajectory) -> Result<(), Stop> {
    validate(model, cfg).map_err(|e| (e, None))?;
    let n = model.plant.n();
    let rows = (cfg.duration / cfg.output_step * (1.0 + 1e-9) + 1e-9).floor() as usize + 1;
    let out_time = |k: usize| k as f64 * cfg.output_step;
    let t_last = out_time(rows - 1);
    let mut env = Env::new(model, cfg.gains, cfg.observer);
    env.torque_limits = cfg.torque_limits.clone();
    env.observer_torque = cfg.observer_torque;
    *tr = Trajectory::with_capacity(n, rows, model.interpreted);
    let mut progress = Progress {
        cb: cfg.progress.as_mut(),
        end: t_last,
        next: 0.0,
    };

    // Initial state and the contract's observer start.
    let sc = &model.scenario;
    let g = cfg.gains;
    env.reference(0.0);
    let p1_0: Vec<f64> = (0..n)
        .map(|i| {
            let e1 = sc.q1[i] - env.inputs.q1d[i];
            (g.lambda1 * e1 - env.inputs.q1d_dot[i]) - g.l1 * e1
        })
        .collect();
    let p2_0: Vec<f64> = (0..n).map(|i| -g.l2 * sc.x1[i]).collect();
    let mut plant0 = Vec::with_capacity(4 * n);
    for v in [&sc.q1, &sc.dq1, &sc.x1, &sc.x2] {
        plant0.extend_from_slice(v);
    }

    match cfg.mode {
        Mode::Continuous => {
            let mut s = plant0;
            s.extend_from_slice(&p1_0);
            s.extend_from_slice(&p2_0);
            let mut stepper = Stepper::new(6 * n, cfg.integrator).map_err(|e| (e, None))?;
            let mut t = 0.0;
            for k in 0..rows {
                let tk = out_time(k);
                if k > 0 {
                    let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| env.closed_loop_rhs(t, x, dx);
                    let r = stepper.integrate(&mut rhs, &mut t, &mut s, tk);
                    tr.stats.integrator = stepper.stats();
                    r.map_err(|e| {
                        stop(
                            e,
                            &parts(n, &s[..4 * n], Some((&s[4 * n..5 * n], &s[5 * n..]))),
                        )
                    })?;
                    t = tk;
                }
                let out = env
                    .law(
                        tk,
                        &s[..n],
                        &s[n..2 * n],
                        &s[2 * n..3 * n],
                        &s[4 * n..5 * n],
                        &s[5 * n..6 * n],
                    )
                    .map_err(|e| {
                        stop(
                            e,
                            &parts(n, &s[..4 * n], Some((&s[4 * n..5 * n], &s[5 * n..]))),
                        )
                    })?;
                check_finite(tk, &out.u).map_err(|e| stop(e, &[(Quantity::Torque, &out.u)]))?;
                tr.stats.saturated += usize::from(env.clipped);
                let (plant, obs) = s.split_at(4 * n);
                let est =
                    env.estimates(tk, &plant[..n], &plant[2 * n..3 * n], &obs[..n], &obs[n..]);
                env.record(tr, tk, plant, &obs[..n], &obs[n..], &out.u, &est);
                progress.at(tk);
            }
            tr.stats.integrator = stepper.stats();
        }
        Mode::Sampled { rate_hz } => {
            let period = 1.0 / rate_hz;
            let sample_time = |k: usize| k as f64 / rate_hz;
            let mut s = plant0;
            let (mut p1, mut p2) = (p1_0, p2_0);
            let mut stepper = Stepper::new(4 * n, cfg.integrator).map_err(|e| (e, None))?;
            let mut u = vec![0.0; n];
            // Controller state for the current hold interval: the p used by
            // the last sample (recorded) and the p for the next one.
            let (mut p1_used, mut p2_used) = (p1.clone(), p2.clone());
            let mut est = Estimates {
                r1_hat: vec![0.0; n],
                x2_hat: vec![0.0; n],
            };
            let mut sensors = SensorModel::new(cfg.sensors);
            let (mut q_meas, mut x_meas) = (vec![0.0; n], vec![0.0; n]);
            let mut last_meas: Option<(Vec<f64>, Vec<f64>)> = None;
            let tol = 1e-9 * period.min(cfg.output_step);
            let mut t = 0.0;
            let (mut next_sample, mut next_out) = (0usize, 0usize);
            while next_out < rows {
                let ts = sample_time(next_sample);
                let to = out_time(next_out);
                let is_sample = ts <= to + tol;
                let is_out = to <= ts + tol;
                let te = if is_out { to } else { ts };
                if te > t {
                    let u_held = &u;
                    let mut rhs =
                        |t: f64, x: &[f64], dx: &mut [f64]| env.plant_rhs(t, x, u_held, dx);
                    let r = stepper.integrate(&mut rhs, &mut t, &mut s, te);
                    tr.stats.integrator = stepper.stats();
                    r.map_err(|e| stop(e, &parts(n, &s, Some((&p1, &p2)))))?;
                }
                t = te;
                if is_sample {
                    // What the controller reads: positions through the
                    // sensor model.
                    sensors.read(&s[..n], &mut q_meas);
                    sensors.read(&s[2 * n..3 * n], &mut x_meas);
                    if cfg.velocity == VelocitySource::FiniteDifference {
                        // The law's r̂1 and x̂2 from differenced positions,
                        // written as the p1, p2 that give them.
                        env.reference(ts);
                        for i in 0..n {
                            let (dq, dx) = match &last_meas {
                                Some((q0, x0)) => {
                                    ((q_meas[i] - q0[i]) * rate_hz, (x_meas[i] - x0[i]) * rate_hz)
                                }
                                None => (0.0, 0.0),
                            };
                            let e1 = q_meas[i] - env.inputs.q1d[i];
                            let r1 = dq - env.inputs.q1d_dot[i] + g.lambda1 * e1;
                            p1[i] = r1 - g.l1 * e1;
                            p2[i] = dx - g.l2 * x_meas[i];
                        }
                        last_meas = Some((q_meas.clone(), x_meas.clone()));
                    }
                    // The law reads the reference at t_k = k / rate exactly.
                    let out = env
                        .law(ts, &q_meas, &s[n..2 * n], &x_meas, &p1, &p2)
                        .map_err(|e| stop(e, &parts(n, &s, Some((&p1, &p2)))))?;
                    check_finite(ts, &out.u).map_err(|e| stop(e, &[(Quantity::Torque, &out.u)]))?;
                    tr.stats.saturated += usize::from(env.clipped);
                    p1_used.copy_from_slice(&p1);
                    p2_used.copy_from_slice(&p2);
                    est = env.estimates(ts, &q_meas, &x_meas, &p1, &p2);
                    if cfg.velocity == VelocitySource::Observers {
                        for i in 0..n {
                            p1[i] += period * out.p1_dot[i];
                            p2[i] += period * out.p2_dot[i];
                        }
                    }
                    check_finite(ts, &p1)
                        .and_then(|()| check_finite(ts, &p2))
                        .map_err(|e| {
                            stop(
                                e,
                                &[(Quantity::ObserverP1, &p1), (Quantity::ObserverP2, &p2)],
                            )
                        })?;
                    u = out.u;
                    stepper.restart();
                    next_sample += 1;
                    tr.stats.samples += 1;
                }
                if is_out {
                    env.record(tr, to, &s, &p1_used, &p2_used, &u, &est);
                    progress.at(to);
                    next_out += 1;
                }
            }
            tr.stats.integrator = stepper.stats();
        }
    }
    tr.stats.law_evaluations = env.law_evaluations;
    Ok(())
}

/// The continuous closed-loop right-hand side at time `t`: `state` is
/// `[q1, q̇1, x1, x2, p1, p2]` (6n), `out` receives its derivative, with the
/// model's scenario reference, `gains` and the paper's linear observer —
/// what [`simulate`] integrates in [`Mode::Continuous`]. For analyses that
/// need the vector field itself (linearisation, `fj check`).
pub fn closed_loop_derivative(
    model: &SimModel,
    gains: Gains,
    t: f64,
    state: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    check_closed_loop_len(model, state, out)?;
    let mut env = Env::new(model, gains, ObserverKind::Linear);
    env.closed_loop_rhs(t, state, out)
}

/// `state` and `out` of a closed-loop function hold 6n entries each.
fn check_closed_loop_len(model: &SimModel, state: &[f64], out: &[f64]) -> Result<(), SimError> {
    let n = model.plant.n();
    if state.len() != 6 * n || out.len() != 6 * n {
        return Err(SimError::BadConfig(format!(
            "closed-loop state has {} entries and its image {}, need {}",
            state.len(),
            out.len(),
            6 * n
        )));
    }
    Ok(())
}

/// One period of the sampled-data loop: from `state` = `[q1, q̇1, x1, x2,
/// p1, p2]` (6n) at the sample time `t`, the law reads exact samples, u is
/// held over `[t, t + period]` while the plant is integrated by RK4 in
/// `substeps` equal steps, and p1, p2 advance by forward Euler; the state
/// at `t + period` goes to `out`. What [`simulate`] does in
/// [`Mode::Sampled`] with exact sensors, no torque limit and the linear
/// observer (`fj check --rate` linearises it).
pub fn sampled_map(
    model: &SimModel,
    gains: Gains,
    t: f64,
    period: f64,
    substeps: usize,
    state: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    let n = model.plant.n();
    check_closed_loop_len(model, state, out)?;
    if !(period.is_finite() && period > 0.0) || substeps == 0 {
        return Err(SimError::BadConfig(format!(
            "period = {period} s in {substeps} steps: need a period > 0 and ≥ 1 step"
        )));
    }
    let mut env = Env::new(model, gains, ObserverKind::Linear);
    let law = env.law(
        t,
        &state[..n],
        &state[n..2 * n],
        &state[2 * n..3 * n],
        &state[4 * n..5 * n],
        &state[5 * n..6 * n],
    )?;
    let mut plant = state[..4 * n].to_vec();
    let mut stepper = Stepper::new(
        4 * n,
        Integrator::Rk4 {
            dt: period / substeps as f64,
        },
    )?;
    let mut tt = t;
    let u = &law.u;
    let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| env.plant_rhs(t, x, u, dx);
    stepper.integrate(&mut rhs, &mut tt, &mut plant, t + period)?;
    out[..4 * n].copy_from_slice(&plant);
    for i in 0..n {
        out[4 * n + i] = state[4 * n + i] + period * law.p1_dot[i];
        out[5 * n + i] = state[5 * n + i] + period * law.p2_dot[i];
    }
    Ok(())
}

/// True when a sampled-data run of the model's scenario at `rate_hz`
/// finishes without an error and its max |e1| over the second half stays
/// below `bound` rad.
pub fn stable_at(model: &SimModel, rate_hz: f64, bound: f64, integrator: Integrator) -> bool {
    let mut cfg = SimConfig::new(model);
    cfg.mode = Mode::Sampled { rate_hz };
    cfg.integrator = integrator;
    match simulate(model, &mut cfg) {
        Ok(tr) => super::Summary::of(&tr).max_e1_second_half < bound,
        Err(_) => false,
    }
}

/// The lowest controller rate (Hz) at which the sampled-data loop of the
/// model's scenario is stable — no error (divergence) and second-half
/// max |e1| < 0.05 rad — found by bisection on log(rate) in [1, 1000] Hz to
/// 1 % (default integrator). Assumes stability is monotone in the rate over
/// that range; returns `f64::INFINITY` when 1 kHz itself is unstable and 1.0
/// when 1 Hz is stable.
pub fn lowest_stable_rate(model: &SimModel) -> f64 {
    lowest_stable_rate_in(model, 1.0, 1000.0, 0.01, 0.05, Integrator::default())
}

/// [`lowest_stable_rate`] with its range `[lo, hi]` Hz, relative
/// resolution `rel`, |e1| bound (rad) and integrator given.
pub fn lowest_stable_rate_in(
    model: &SimModel,
    lo: f64,
    hi: f64,
    rel: f64,
    bound: f64,
    integrator: Integrator,
) -> f64 {
    let stable = |r: f64| stable_at(model, r, bound, integrator);
    if !stable(hi) {
        return f64::INFINITY;
    }
    if stable(lo) {
        return lo;
    }
    let (mut lo, mut hi) = (lo, hi);
    while hi / lo > 1.0 + rel {
        let mid = (lo * hi).sqrt();
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::{SensorModel, Sensors};

    #[test]
    fn encoder_readings_are_the_nearest_count() {
        let counts = 4096.0;
        let step = std::f64::consts::TAU / counts;
        let mut s = SensorModel::new(Sensors {
            encoder_counts: Some(counts),
            ..Sensors::default()
        });
        let y: Vec<f64> = (0..1000).map(|k| -3.0 + 0.00613 * k as f64).collect();
        let mut out = vec![0.0; y.len()];
        s.read(&y, &mut out);
        for (t, r) in y.iter().zip(&out) {
            assert!((t - r).abs() <= 0.5 * step + 1e-15, "{t} read as {r}");
            let k = r / step;
            assert!((k - k.round()).abs() < 1e-9, "{r} is not a whole count");
        }
    }

    #[test]
    fn noise_has_the_asked_spread() {
        let mut s = SensorModel::new(Sensors {
            encoder_counts: None,
            noise_std: 1e-3,
            seed: 5,
        });
        let y = vec![0.25; 20_000];
        let mut out = vec![0.0; y.len()];
        s.read(&y, &mut out);
        let mean = out.iter().sum::<f64>() / out.len() as f64;
        let var = out.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / out.len() as f64;
        assert!((mean - 0.25).abs() < 5e-5, "{mean}");
        assert!((var.sqrt() - 1e-3).abs() < 3e-5, "{}", var.sqrt());
    }
}
