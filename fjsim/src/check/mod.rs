//! `fj check`'s gain analysis: the paper's sufficient conditions (end of
//! section 3, with (16) and (30)) evaluated for a model's gains, and the
//! practical answer, the eigenvalues of the closed loop linearised along the
//! reference; and the sampled-data loop's one-period map linearised the
//! same way.
//!
//! The analysis is split by idea: [`bounds`] (the sampled constants and
//! the Jacobians of α1, α2), [`certificate`] (the paper's conditions),
//! [`linearise`](mod@linearise) (the continuous closed loop), [`sampled`] (one controller
//! period), [`eigen`] (the eigenvalue helpers) and [`report`] (the text).
//!
//! # The bounds (Property P1, P2, Assumptions A1, A2, and after (26), (29))
//! - `D_M ≥ ‖D(q1)‖₂`, `D_m ≥ ‖D⁻¹(q1)‖₂` (P1), `C_M ≥ ‖C(q1, x)‖₂ / ‖x‖`
//!   (P2): sampled over the joint limits box (or `[−π, π]` per joint when the
//!   model has no `[limits]`).
//! - `P_M ≥ ‖q1‖` (A2): exact, from the box's corners.
//! - `d_i ≥ ‖q1d⁽ⁱ⁾(t)‖`, i = 0..4 (A1): a dense grid over the scenario.
//! - `β1 ≥ ‖∂α1/∂q1‖₂` (after (26)) and `μ1 ≥ ‖∂α2/∂q1‖₂` (after (29)):
//!   sampled over q1 in the box, the reference at t ∈ [0, duration] and
//!   `r̂1` (so `p1 = r̂1 − l1 e1`) in the ball `‖r̂1‖ ≤ V_M`. The Jacobians
//!   are forward-mode directional derivatives on the generator's graph
//!   ([`Graph::jvp`](fjgen::sym::Graph::jvp) along a direction `w`, evaluated with `w = e_j`, one
//!   pass per column: the arithmetic of a num-dual `Dual64` pass).
//!
//! Sampled maxima are LOWER estimates of the suprema the paper needs, so a
//! certificate built from them is optimistic; [`Bound::growth`] tells how
//! much each grew from N/2 to N samples, and the best samples are refined by
//! coordinate ascent.
//!
//! # The conditions
//! `V_M` (16) is the smallest value for which the scenario's start lies in
//! the region `D_R` of (30): `V_M = d1 + ‖r1(0)‖ + λ1 ‖e1(0)‖`. Every
//! condition worsens as `V_M` grows. `γ = 1`: the printed κ2 has `−½` where
//! the derivation of V̇1 just above it has `−½γ`; they agree for γ = 1, and
//! then `σ = γ − ½ C_M V_M = 1 − ½ C_M V_M` must be positive. Each gain
//! condition is linear in η (`gain ≥ a + b η`); the certified η is the
//! smallest largest-η over the six conditions, if positive.
//!
//! `docs/control-law.md` (correction 6) notes that the paper's (14) drops
//! a `D⁻¹K z1` term, so these conditions are indicative only.
//!
//! # The practical answer
//! The 6n-state closed loop (plant q1, q̇1, x1, x2 and observers p1, p2) is
//! linearised by central differences at the operating point that tracks the
//! reference exactly (see [`operating_point`]), at equally spaced times;
//! the eigenvalues of each frozen-time Jacobian are computed. A positive
//! real part is a reliable warning; all negative is neither necessary nor
//! sufficient for stability of the time-varying loop.

pub mod bounds;
pub mod certificate;
pub mod eigen;
pub mod linearise;
pub mod report;
pub mod sampled;
pub mod sensitivity;

use crate::Gains;
use fjgen::generate::Pipeline;

use crate::{SimError, interpreted};
use fjctrl::drive::Compensation;

pub use bounds::{Bound, Bounds, alpha_jacobians};
pub use certificate::{Certificate, Condition};
pub use linearise::{
    FrozenTime, JACOBIAN_STEP, Linearisation, Verdict, frozen_time, linearise, max_re_at,
    operating_point,
};
pub use sampled::{
    DelayMargin, SAMPLED_RK4_STEP, SampledLinearisation, SampledTime, delay_margin,
    linearise_sampled, linearise_sampled_with, sampled_radius, sampled_radius_with, sampled_time,
    sampled_time_with,
};
pub use sensitivity::{GainSensitivity, Sensitivities, sensitivities};

/// γ of (15): 1, where the printed κ2 (with `−½`) and the derivation of V̇1
/// (with `−½γ`) agree.
pub const GAMMA: f64 = 1.0;

/// How hard to look.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CheckOptions {
    /// Random samples per sampled bound (at least 4; N/2 for the growth indicator).
    pub samples: usize,
    /// Seed of the deterministic sampler.
    pub seed: u64,
    /// Times at which the closed loop is linearised (equally spaced over the
    /// scenario, both ends included; at least 1).
    pub times: usize,
    /// Best samples refined by coordinate ascent per bound (0: none).
    pub refine: usize,
    /// Controller rate (Hz) of the sampled-data linearisation; `None`
    /// skips it. Default 1 kHz, the rate a robot runs at.
    pub rate_hz: Option<f64>,
    /// Find the delay margins at `rate_hz` ([`delay_margin`]).
    pub delay_margin: bool,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            samples: 2000,
            seed: 1,
            times: 21,
            refine: 3,
            rate_hz: Some(1000.0),
            delay_margin: true,
        }
    }
}

/// Why `fj check`'s analysis could not run. Nothing in it panics on a bad
/// request; this is what it says instead.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// Fewer than 4 samples per bound.
    #[error("--samples {0}: need at least 4 samples")]
    Samples(usize),
    /// No linearisation time.
    #[error("need at least one linearisation time")]
    NoTimes,
    /// A gain is not a finite positive number.
    #[error("gain {name} = {value}: gains must be finite and positive")]
    Gain {
        /// The gain's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A gain does not have one value per joint.
    #[error("gain {name} has {len} values; the arm has {n} joints")]
    GainLength {
        /// The gain's name.
        name: &'static str,
        /// Values given.
        len: usize,
        /// Joints.
        n: usize,
    },
    /// The sampled-data rate is not a finite positive number.
    #[error("--rate {0}: need a rate > 0 Hz")]
    Rate(f64),
    /// A point given to [`alpha_jacobians`] has the wrong number of joints.
    #[error("q1 has {q1} and r1_hat {r1_hat} entries, need {n}")]
    Length {
        /// Entries of q1.
        q1: usize,
        /// Entries of r̂1.
        r1_hat: usize,
        /// Joints.
        n: usize,
    },
    /// A law input of the graph is not a symbol (a generator bug).
    #[error("internal error: a law input is not a symbol")]
    NotASymbol,
    /// D(q1) is not finite at a sampled point.
    #[error("D(q1) is not finite at q1 = {0:?}")]
    InertiaNotFinite(Vec<f64>),
    /// D(q1) is not positive definite inside the joint limits.
    #[error(
        "D(q1) is not positive definite at q1 = {q1:?} (smallest eigenvalue {eigenvalue:e}) inside the joint limits"
    )]
    NotPositiveDefinite {
        /// Where.
        q1: Vec<f64>,
        /// D's smallest eigenvalue there.
        eigenvalue: f64,
    },
    /// C(q1, e_i) is not finite at a sampled point.
    #[error("C(q1, e_{column}) is not finite at q1 = {q1:?}")]
    CoriolisNotFinite {
        /// The direction e_i.
        column: usize,
        /// Where.
        q1: Vec<f64>,
    },
    /// A sampled bound is not finite.
    #[error("a sampled bound is not finite at {0:?}")]
    BoundNotFinite(Vec<f64>),
    /// The closed-loop vector field could not be evaluated.
    #[error("closed-loop vector field at t = {t}: {error}")]
    VectorField {
        /// Time, s.
        t: f64,
        /// Why.
        error: SimError,
    },
    /// The closed-loop vector field is not finite.
    #[error("closed-loop vector field is not finite at t = {0}")]
    VectorFieldNotFinite(f64),
    /// One period of the sampled-data loop could not be evaluated.
    #[error("sampled-data map at t = {t}: {error}")]
    SampledMap {
        /// Time, s.
        t: f64,
        /// Why.
        error: SimError,
    },
    /// One period of the sampled-data loop is not finite.
    #[error("sampled-data map is not finite at t = {0}")]
    SampledMapNotFinite(f64),
    /// A linearised loop is not finite.
    #[error("the linearised {0} is not finite")]
    JacobianNotFinite(&'static str),
    /// The eigenvalue iteration did not converge.
    #[error("the eigenvalue iteration (Schur) did not converge")]
    Eigenvalues,
    /// A linearisation of no states.
    #[error("no eigenvalues")]
    NoEigenvalues,
}

/// Everything `fj check` reports beyond the model checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Model name.
    pub model: String,
    /// Joints.
    pub n: usize,
    /// Gains analysed.
    pub gains: Gains,
    /// Options used.
    pub options: CheckOptions,
    /// The bounds.
    pub bounds: Bounds,
    /// The paper's conditions; `None` for gains that differ between
    /// joints (the paper states them for scalar gains).
    pub certificate: Option<Certificate>,
    /// The practical answer.
    pub linearisation: Linearisation,
    /// The same for the sampled-data loop at `options.rate_hz`.
    pub sampled: Option<SampledLinearisation>,
    /// Which way to move the gains, when a loop is not stable.
    pub sensitivities: Option<Sensitivities>,
    /// The delay margins at `options.rate_hz` (with
    /// `options.delay_margin`): first of a controller told nothing of its
    /// drive, then, when the drive has a loop delay, of one compensating it.
    pub delay_margins: Vec<DelayMargin>,
}

/// The gains written in the model file.
pub fn model_gains(p: &Pipeline) -> Gains {
    p.model.gains.clone()
}

/// Runs the whole analysis for `gains` on a built pipeline, the controller
/// told the model file's `[drive]`.
///
/// # Errors
/// A bad request (too few samples or times, a gain that is not finite
/// and positive, a bad rate) or a model the analysis cannot evaluate
/// ([`CheckError`]).
pub fn check(p: &Pipeline, gains: &Gains, options: &CheckOptions) -> Result<Report, CheckError> {
    check_with_drive(
        p,
        gains,
        options,
        p.model.drive.as_ref(),
        Compensation::default(),
    )
}

/// [`check`] with the drive the controller assumes (its loop delay gives the
/// second delay margin) and what it does about it.
///
/// # Errors
/// As [`check`].
pub fn check_with_drive(
    p: &Pipeline,
    gains: &Gains,
    options: &CheckOptions,
    drive: Option<&fjcore::Drive<Vec<f64>>>,
    compensation: Compensation,
) -> Result<Report, CheckError> {
    if options.samples < 4 {
        return Err(CheckError::Samples(options.samples));
    }
    if options.times == 0 {
        return Err(CheckError::NoTimes);
    }
    for (name, values) in fjgen::law::GAIN_NAMES
        .iter()
        .zip(gains.as_ref::<[f64]>().to_array())
    {
        if values.len() != p.model.n {
            return Err(CheckError::GainLength {
                name,
                len: values.len(),
                n: p.model.n,
            });
        }
        if let Some(&v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(CheckError::Gain { name, value: v });
        }
    }
    let model = interpreted::from_pipeline(p);
    let jac = bounds::JacobianTape::new(p)?;
    let bounds = bounds::bounds(p, &model, &jac, gains, options)?;
    let certificate = certificate::certificate(&model, &bounds, gains);
    let linearisation = linearise(&model, gains, options.times)?;
    let sampled = match options.rate_hz {
        Some(r) => Some(linearise_sampled(&model, gains, r, options.times)?),
        None => None,
    };
    let failing = linearisation.verdict() != Verdict::Stable
        || sampled
            .as_ref()
            .is_some_and(|s| s.verdict() != Verdict::Stable);
    let sensitivities = match failing {
        true => Some(sensitivity::sensitivities(
            &model,
            gains,
            &linearisation,
            sampled.as_ref(),
        )?),
        false => None,
    };
    let mut delay_margins = Vec::new();
    if let (Some(rate), true) = (options.rate_hz, options.delay_margin) {
        delay_margins.push(delay_margin(
            &model,
            gains,
            None,
            compensation,
            rate,
            options.times,
        )?);
        if let Some(d) = drive.filter(|d| fjctrl::drive::loop_delay(*d) > 0.0) {
            delay_margins.push(delay_margin(
                &model,
                gains,
                Some(d),
                compensation,
                rate,
                options.times,
            )?);
        }
    }
    Ok(Report {
        model: p.model.name.clone(),
        n: p.model.n,
        gains: gains.clone(),
        options: *options,
        bounds,
        certificate,
        linearisation,
        sampled,
        sensitivities,
        delay_margins,
    })
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
