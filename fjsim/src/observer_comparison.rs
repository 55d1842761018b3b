//! The Fig. 4 comparison observer: the paper's linear link-velocity
//! observer (eq 11, what the controller runs) plus
//! `−kd D⁻¹(q1) r̃1 − D⁻¹(q1) C(q1, q̇1d) r̃1`. The term needs
//! `r̃1 = r1 − r̂1` with the true `r1 = q̇1 − q̇1d + λ1 e1`, hence the true
//! link velocity, which no controller has: only a simulation can run it,
//! so it lives here and not in `fjctrl`.

use crate::Gains;

use super::config::ObserverKind;
use super::dynamics::Arm;
use super::error::SimError;

/// What the observer `kind` adds to the law's ṗ1 at (t, q1, q̇1, p1) with
/// the reference `r`: nothing for [`ObserverKind::Linear`],
/// `∓D⁻¹(q1) (kd r̃1 + C(q1, q̇1d) r̃1)` for the nonlinear variants (minus
/// for [`ObserverKind::Nonlinear`], the sign the paper prints).
#[allow(clippy::too_many_arguments)]
pub(crate) fn extra_p1_dot(
    kind: ObserverKind,
    arm: &mut Arm,
    gains: &Gains,
    t: f64,
    q1: &[f64],
    dq1: &[f64],
    p1: &[f64],
    r: &crate::Sample,
) -> Result<Option<Vec<f64>>, SimError> {
    let sign = match kind {
        ObserverKind::Linear => return Ok(None),
        ObserverKind::Nonlinear => -1.0,
        ObserverKind::NonlinearOppositeSign => 1.0,
    };
    let n = q1.len();
    // r̃1 = r1 − r̂1 with the true r1 = q̇1 − q̇1d + λ1 e1.
    let q1d: Vec<f64> = r.q1d.clone();
    let mut r1_hat = vec![0.0; n];
    fjctrl::step::r1_hat(gains, q1, &q1d, p1, &mut r1_hat);
    let rt: Vec<f64> = (0..n)
        .map(|i| {
            let e1 = q1[i] - q1d[i];
            dq1[i] - r.q1d_dot[i] + gains.lambda1[i] * e1 - r1_hat[i]
        })
        .collect();
    // w = kd r̃1 + C(q1, q̇1d) r̃1; the term is ∓D⁻¹ w.
    let qd_dot: Vec<f64> = r.q1d_dot.clone();
    let c = arm.coriolis(q1, &qd_dot);
    let w: Vec<f64> = (0..n)
        .map(|i| gains.kd[i] * rt[i] + (0..n).map(|j| c[i * n + j] * rt[j]).sum::<f64>())
        .collect();
    let dinv_w = arm.solve_d(t, q1, w)?;
    Ok(Some(dinv_w.into_iter().map(|d| sign * d).collect()))
}
