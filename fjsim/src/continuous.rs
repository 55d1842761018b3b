//! The continuous closed loop: the plant `[q1, q̇1, x1, x2]` and the
//! observer states `[p1, p2]` integrated as one ODE (6n states), the
//! model's law evaluated inside the derivative with the reference at the
//! same t. Torque limits clamp u and correct ṗ2 by
//! [`fjctrl::step::limit_torque`], as the sampled controller does.

use crate::Gains;
use fjctrl::step;

use super::config::{ObserverKind, ObserverTorque, SimConfig};
use super::controller::{set_reference, zero_inputs};
use super::dynamics::Arm;
use super::error::{Quantity, SimError, Stop, check_finite, parts, stop};
use super::observer_comparison::extra_p1_dot;
use super::run::Progress;
use super::stepper::Stepper;
use super::trajectory::Trajectory;
use super::{Inputs, Output, SimModel};

/// The closed-loop vector field with its work buffers.
pub(crate) struct ClosedLoop<'a> {
    model: &'a SimModel,
    gains: Gains,
    observer: ObserverKind,
    torque_limits: Option<Vec<f64>>,
    observer_torque: ObserverTorque,
    arm: Arm,
    inputs: Inputs,
    n: usize,
    /// Whether the last law evaluation clipped a torque.
    clipped: bool,
    /// Law evaluations so far.
    law_evaluations: usize,
}

impl<'a> ClosedLoop<'a> {
    fn new(model: &'a SimModel, gains: Gains, observer: ObserverKind) -> Self {
        let n = model.plant.n();
        ClosedLoop {
            model,
            gains,
            observer,
            torque_limits: None,
            observer_torque: ObserverTorque::Applied,
            arm: Arm::new(std::sync::Arc::clone(&model.plant)),
            inputs: zero_inputs(n),
            n,
            clipped: false,
            law_evaluations: 0,
        }
    }

    /// The law at (t, s), s = `[q1, q̇1, x1, x2, p1, p2]`: the model's
    /// outputs, the comparison observer's term added to ṗ1 (it reads the
    /// true q̇1), then the torque limits applied.
    fn law(&mut self, t: f64, s: &[f64]) -> Result<Output, SimError> {
        let n = self.n;
        let (q1, dq1, x1) = (&s[..n], &s[n..2 * n], &s[2 * n..3 * n]);
        let (p1, p2) = (&s[4 * n..5 * n], &s[5 * n..6 * n]);
        let r = self.model.reference(t);
        set_reference(&mut self.inputs, &r);
        self.inputs.q1.copy_from_slice(q1);
        self.inputs.x1.copy_from_slice(x1);
        self.inputs.p1.copy_from_slice(p1);
        self.inputs.p2.copy_from_slice(p2);
        self.law_evaluations += 1;
        let mut out = self.model.law.control(&self.inputs, &self.gains);
        let extra = extra_p1_dot(
            self.observer,
            &mut self.arm,
            &self.gains,
            t,
            q1,
            dq1,
            p1,
            &r,
        )?;
        if let Some(extra) = extra {
            for (p, d) in out.p1_dot.iter_mut().zip(extra) {
                *p += d;
            }
        }
        self.clipped = step::limit_torque(
            &mut out,
            self.torque_limits.as_deref(),
            self.model.law.actuator_inertia(),
            self.observer_torque,
        );
        Ok(out)
    }

    /// Derivative of the closed-loop state `s` (6n) into `ds`.
    fn rhs(&mut self, t: f64, s: &[f64], ds: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let out = self.law(t, s)?;
        self.arm.rhs(t, &s[..4 * n], &out.u, &mut ds[..4 * n])?;
        ds[4 * n..5 * n].copy_from_slice(&out.p1_dot);
        ds[5 * n..6 * n].copy_from_slice(&out.p2_dot);
        Ok(())
    }
}

/// The continuous closed-loop right-hand side at time `t`: `state` is
/// `[q1, q̇1, x1, x2, p1, p2]` (6n), `out` receives its derivative, with the
/// model's scenario reference, `gains`, the paper's linear observer and no
/// torque limit — what [`super::simulate`] integrates in
/// [`super::Mode::Continuous`]. For analyses that need the vector field
/// itself (linearisation, `fj check`).
///
/// # Errors
/// `state` or `out` not 6n long ([`SimError::BadConfig`]), or a D(q1) that
/// is not positive definite.
pub fn closed_loop_derivative(
    model: &SimModel,
    gains: Gains,
    t: f64,
    state: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    check_closed_loop_len(model, state, out)?;
    ClosedLoop::new(model, gains, ObserverKind::Linear).rhs(t, state, out)
}

/// `state` and `out` of a closed-loop function hold 6n entries each.
pub(crate) fn check_closed_loop_len(
    model: &SimModel,
    state: &[f64],
    out: &[f64],
) -> Result<(), SimError> {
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

/// The observers' start for the scenario ([`fjctrl::step::observer_start`]):
/// `(p1(0), p2(0))`.
pub(crate) fn observer_start(model: &SimModel, gains: &Gains) -> (Vec<f64>, Vec<f64>) {
    let n = model.plant.n();
    let sc = &model.scenario;
    let r = model.reference(0.0);
    let q1d: Vec<f64> = r.q1d.clone();
    let q1d_dot: Vec<f64> = r.q1d_dot.clone();
    let (mut p1, mut p2) = (vec![0.0; n], vec![0.0; n]);
    step::observer_start(gains, &sc.q1, &sc.x1, &q1d, &q1d_dot, &mut p1, &mut p2);
    (p1, p2)
}

/// A continuous run of `rows` output samples, recorded into `tr`.
pub(crate) fn run(
    model: &SimModel,
    cfg: &SimConfig,
    rows: usize,
    tr: &mut Trajectory,
    progress: &mut Progress<'_>,
) -> Result<(), Stop> {
    let n = model.plant.n();
    let out_time = |k: usize| k as f64 * cfg.output_step;
    let mut cl = ClosedLoop::new(model, cfg.gains.clone(), cfg.observer);
    cl.torque_limits = cfg.torque_limits.clone();
    cl.observer_torque = cfg.observer_torque;
    let sc = &model.scenario;
    let (p1_0, p2_0) = observer_start(model, &cfg.gains);
    let mut s = Vec::with_capacity(6 * n);
    for v in [&sc.q1, &sc.dq1, &sc.x1, &sc.x2, &p1_0, &p2_0] {
        s.extend_from_slice(v);
    }
    let mut stepper = Stepper::new(6 * n, cfg.integrator).map_err(|e| (e, None))?;
    let (mut r1_hat, mut x2_hat) = (vec![0.0; n], vec![0.0; n]);
    let mut t = 0.0;
    let result: Result<(), Stop> = (|| {
        for k in 0..rows {
            let tk = out_time(k);
            let located = |e, s: &[f64]| {
                stop(
                    e,
                    &parts(n, &s[..4 * n], Some((&s[4 * n..5 * n], &s[5 * n..]))),
                )
            };
            if k > 0 {
                let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| cl.rhs(t, x, dx);
                let r = stepper.integrate(&mut rhs, &mut t, &mut s, tk);
                tr.stats.integrator = stepper.stats();
                r.map_err(|e| located(e, &s))?;
                t = tk;
            }
            let out = cl.law(tk, &s).map_err(|e| located(e, &s))?;
            check_finite(tk, &out.u).map_err(|e| stop(e, &[(Quantity::Torque, &out.u)]))?;
            tr.stats.saturated += usize::from(cl.clipped);
            let (plant, obs) = s.split_at(4 * n);
            let (p1, p2) = obs.split_at(n);
            let r = model.reference(tk);
            let q1d: Vec<f64> = r.q1d.clone();
            step::r1_hat(&cfg.gains, &plant[..n], &q1d, p1, &mut r1_hat);
            step::x2_hat(&cfg.gains, &plant[2 * n..3 * n], p2, &mut x2_hat);
            tr.push(
                tk,
                plant,
                (p1, p2),
                &out.u,
                (&r1_hat, &x2_hat),
                &r,
                &cfg.gains,
            );
            progress.at(tk);
        }
        Ok(())
    })();
    tr.stats.integrator = stepper.stats();
    tr.stats.law_evaluations = cl.law_evaluations;
    result
}
