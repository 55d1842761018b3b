//! The paper's sufficient conditions (end of section 3, with (16) and
//! (30)) evaluated with the sampled bounds, γ = 1.

use crate::Gains;

use super::{Bounds, GAMMA, norm};
use crate::SimModel;

/// One gain condition at the end of section 3, `gain ≥ required + slope·η`.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// The gain's name (`lambda1`, `kd`, `l1`, `k1`, `k2`, `l2`).
    pub gain: &'static str,
    /// The gain's value.
    pub actual: f64,
    /// The right-hand side at η = 0 (`+∞` when it cannot hold, σ ≤ 0).
    pub required: f64,
    /// The coefficient of η.
    pub slope: f64,
}

impl Condition {
    /// The largest η the condition allows (negative: it fails even at η = 0).
    pub fn eta_max(&self) -> f64 {
        if !self.required.is_finite() {
            return f64::NEG_INFINITY;
        }
        (self.actual - self.required) / self.slope
    }
    /// True when it holds for some η > 0.
    pub fn holds(&self) -> bool {
        self.eta_max() > 0.0
    }
}

/// The paper's sufficient conditions with the sampled bounds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// γ of (15).
    pub gamma: f64,
    /// `e1(0) = q1(0) − q1d(0)`, its norm.
    pub e1_0: f64,
    /// `r1(0) = q̇1(0) − q̇1d(0) + λ1 e1(0)`, its norm.
    pub r1_0: f64,
    /// V_M (16), the smallest for which the start satisfies (30).
    pub v_m: f64,
    /// Whether the start satisfies (30) with this V_M (true by construction).
    pub start_in_region: bool,
    /// `σ = γ − ½ C_M V_M`; must be > 0.
    pub sigma: f64,
    /// λ1, kd, l1, k1, k2, l2, as printed.
    pub conditions: Vec<Condition>,
    /// The certified rate: min of the conditions' largest η, when > 0 and σ > 0.
    pub eta: Option<f64>,
    /// `kd · D_m`, for the simple comparison `l1 ≥ kd·D_m`.
    pub kd_dm: f64,
}

impl Certificate {
    /// The conditions that fail for every η > 0.
    pub fn failing(&self) -> Vec<&Condition> {
        self.conditions.iter().filter(|c| !c.holds()).collect()
    }
}

/// `(‖e1(0)‖, ‖r1(0)‖, V_M)` at the scenario's start (16), (30):
/// `V_M = d1 + ‖r1(0)‖ + λ1 ‖e1(0)‖` with `d1` the max of `‖q̇1d‖` on the grid
/// — here recomputed on the same grid as [`Bounds::d`]. With per-joint
/// gains `r1 = ė1 + Λ1 e1` per joint and λ1 is the largest λ1ᵢ (so V_M
/// still bounds `‖q̇1d‖ + ‖r1‖ + ‖Λ1 e1‖`).
pub(crate) fn start(model: &SimModel, gains: &Gains) -> (f64, f64, f64) {
    let s = &model.scenario;
    let r = model.reference(0.0);
    let n = r.q1d.len();
    let lambda1 = |i: usize| gains.lambda1.get(i).copied().unwrap_or(f64::NAN);
    let e1: Vec<f64> = (0..n).map(|i| s.q1[i] - r.q1d[i]).collect();
    let r1: Vec<f64> = (0..n)
        .map(|i| s.dq1[i] - r.q1d_dot[i] + lambda1(i) * e1[i])
        .collect();
    let lambda1_max = gains.lambda1.iter().copied().fold(0.0, f64::max);
    let duration = s.duration;
    let grid = ((duration * 2000.0).ceil() as usize).clamp(2001, 200_001);
    let d1 = (0..grid)
        .map(|k| {
            norm(
                &model
                    .reference(duration * k as f64 / (grid - 1) as f64)
                    .q1d_dot,
            )
        })
        .fold(0.0, f64::max);
    let (e, rr) = (norm(&e1), norm(&r1));
    (e, rr, d1 + rr + lambda1_max * e)
}

/// The conditions at the end of section 3, exactly as printed, with γ = 1.
/// The paper states them for scalar gains: `None` when some gain differs
/// between joints.
pub(crate) fn certificate(model: &SimModel, b: &Bounds, gains: &Gains) -> Option<Certificate> {
    let g = gains.uniform()?;
    let (e1_0, r1_0, v_m) = start(model, gains);
    let (dm, dmi, cm) = (b.d_max.value, b.d_min_inv.value, b.c_max.value);
    let [d0, d1, ..] = b.d;
    let sigma = GAMMA - 0.5 * cm * v_m;
    let (l, kd) = (g.lambda1, g.kd);
    let lambda = if sigma > 0.0 {
        Condition {
            gain: "lambda1",
            actual: l,
            required: GAMMA / (2.0 * sigma),
            slope: 1.0 / sigma,
        }
    } else {
        Condition {
            gain: "lambda1",
            actual: l,
            required: f64::INFINITY,
            slope: f64::INFINITY,
        }
    };
    let conditions = vec![
        lambda,
        Condition {
            gain: "kd",
            actual: kd,
            required: 2.0 * cm * d1 + 1.0 + l * cm * v_m + l * dm + dmi * cm * v_m,
            slope: dm,
        },
        Condition {
            gain: "l1",
            actual: g.l1,
            required: l
                + kd * dmi
                + dmi * cm * d1
                + l * dmi * cm * b.p_max
                + l * dmi * cm * d0
                + 0.5 * l * dm
                + 0.5 * kd
                + 0.5 * kd * dmi
                + 0.5 * b.lambda_k * (1.0 + b.beta1.value + b.mu1.value),
            slope: 1.0,
        },
        Condition {
            gain: "k1",
            actual: g.k1,
            required: 0.5 * (1.0 + b.beta1.value),
            slope: 1.0,
        },
        Condition {
            gain: "k2",
            actual: g.k2,
            required: 0.5 * b.mu1.value,
            slope: 1.0,
        },
        Condition {
            gain: "l2",
            actual: g.l2,
            required: b.lambda_jb,
            slope: 1.0,
        },
    ];
    let eta_min = conditions
        .iter()
        .map(Condition::eta_max)
        .fold(f64::INFINITY, f64::min);
    let eta = (sigma > 0.0 && eta_min > 0.0).then_some(eta_min);
    Some(Certificate {
        gamma: GAMMA,
        e1_0,
        r1_0,
        v_m,
        start_in_region: true,
        sigma,
        conditions,
        eta,
        kd_dm: kd * dmi,
    })
}
