//! The sampled-data loop: at t_k = k / rate the model's controller
//! ([`SampledController`]: the compiled `fjctrl::Controller`, or the same
//! step over a law that is not compiled in) reads the sensors' q1 and x1
//! and the reference at t_k, returns u and advances its observers; u is
//! held until t_{k+1} (zero-order hold) while the plant `[q1, q̇1, x1, x2]`
//! is integrated.
//!
//! What the simulator adds is what a bench would: sensors (quantization,
//! noise), the finite-difference velocity source (differenced readings
//! written into the observer states, so the same law reads them), and the
//! Fig. 4 comparison observer's term (which needs the true q̇1).

use std::collections::VecDeque;

use crate::Gains;
use fjctrl::{StepError, step};

use super::SimModel;
use super::config::{Integrator, Log, SimConfig, VelocitySource};
use super::controller::{self, ControllerSettings, SampledController};
use super::dynamics::Arm;
use super::error::{Quantity, SimError, Stop, check_finite, parts, stop};
use super::observer_comparison::extra_p1_dot;
use super::run::Progress;
use super::sensors::SensorModel;
use super::stepper::Stepper;
use super::trajectory::Trajectory;

/// Why the controller refused the sample at `t`: a law output (or a
/// reading) that is not finite is the loop diverging, located by
/// evaluating the law again at the same state; anything else is
/// [`SimError::Refused`].
fn refused(
    e: StepError,
    t: f64,
    dt: f64,
    ctrl: &dyn SampledController,
    reading: (&[f64], &[f64]),
    r: &crate::Sample,
) -> Stop {
    match e {
        StepError::NonFiniteOutput | StepError::NonFiniteMeasurement => {
            let out = ctrl.output(reading.0, reading.1, r);
            let (p1, p2) = ctrl.observer_states();
            let next = |p: &[f64], d: &[f64]| -> Vec<f64> {
                p.iter().zip(d).map(|(p, d)| p + dt * d).collect()
            };
            let (p1, p2) = (next(p1, &out.p1_dot), next(p2, &out.p2_dot));
            stop(
                SimError::Diverged { t },
                &[
                    (Quantity::LinkAngle, reading.0),
                    (Quantity::ActuatorAngle, reading.1),
                    (Quantity::Torque, &out.u),
                    (Quantity::ObserverP1, &p1),
                    (Quantity::ObserverP2, &p2),
                ],
            )
        }
        error => (SimError::Refused { t, error }, None),
    }
}

/// Finite-difference velocities: the observer states that make the law
/// read `r̂1 = q̇1 − q̇1d + λ1 e1` and `x̂2 = ẋ1`, with q̇1 and ẋ1 the backward
/// differences of the readings (0 at the first sample).
struct FiniteDifference {
    last: Option<(Vec<f64>, Vec<f64>)>,
}

impl FiniteDifference {
    fn states(
        &mut self,
        gains: &Gains,
        rate_hz: f64,
        reading: (&[f64], &[f64]),
        r: &crate::Sample,
    ) -> (Vec<f64>, Vec<f64>) {
        let (q, x) = reading;
        let n = q.len();
        let diff = |y: &[f64], y0: Option<&Vec<f64>>| -> Vec<f64> {
            match y0 {
                Some(y0) => y.iter().zip(y0).map(|(a, b)| (a - b) * rate_hz).collect(),
                None => vec![0.0; y.len()],
            }
        };
        let dq = diff(q, self.last.as_ref().map(|l| &l.0));
        let dx = diff(x, self.last.as_ref().map(|l| &l.1));
        let q1d: Vec<f64> = r.q1d.clone();
        let r1: Vec<f64> = (0..n)
            .map(|i| {
                let e1 = q[i] - r.q1d[i];
                dq[i] - r.q1d_dot[i] + gains.lambda1[i] * e1
            })
            .collect();
        let (mut p1, mut p2) = (vec![0.0; n], vec![0.0; n]);
        step::p1_for(gains, q, &q1d, &r1, &mut p1);
        step::p2_for(gains, x, &dx, &mut p2);
        self.last = Some((q.to_vec(), x.to_vec()));
        (p1, p2)
    }
}

/// A sampled-data run at `rate_hz` of `rows` output samples, recorded
/// into `tr`.
pub(crate) fn run(
    model: &SimModel,
    cfg: &SimConfig,
    rate_hz: f64,
    rows: usize,
    tr: &mut Trajectory,
    progress: &mut Progress<'_>,
) -> Result<(), Stop> {
    let n = model.plant.n();
    let g = cfg.gains.clone();
    let period = 1.0 / rate_hz;
    let sample_time = |k: usize| k as f64 / rate_hz;
    let out_time = |k: usize| k as f64 * cfg.output_step;
    let settings = ControllerSettings {
        gains: g.clone(),
        torque_limits: cfg.torque_limits.clone(),
        observer_torque: cfg.observer_torque,
        drive: cfg.controller_drive().cloned(),
        compensation: cfg.compensation,
    };
    // The drive's delays: u computed at t_k acts from t_k + delay; the
    // readings at t_k are taken at t_k − measurement_delay.
    let (delay, lag) = cfg.drive.as_ref().map_or((0.0, 0.0), |d| {
        (d.delay * period, d.measurement_delay * period)
    });
    let read_time = |k: usize| (sample_time(k) - lag).max(0.0);
    let mut pending: VecDeque<(f64, Vec<f64>)> = VecDeque::new();
    let mut spare: Vec<Vec<f64>> = Vec::new();
    let mut readings: VecDeque<(Vec<f64>, Vec<f64>)> = VecDeque::new();
    let mut next_read = 0usize;
    let mut ctrl = controller::for_model(model, &settings);
    let sc = &model.scenario;
    ctrl.reset(&sc.q1, &sc.x1, &model.reference(0.0))
        .map_err(|error| (SimError::Refused { t: 0.0, error }, None))?;
    let mut s = Vec::with_capacity(4 * n);
    for v in [&sc.q1, &sc.dq1, &sc.x1, &sc.x2] {
        s.extend_from_slice(v);
    }
    let mut arm = Arm::new(std::sync::Arc::clone(&model.plant)).with_friction(cfg.drive.as_ref());
    let mut stepper = Stepper::new(4 * n, cfg.integrator).map_err(|e| (e, None))?;
    // The torque held over the current interval, and the observer states
    // its sample read (recorded) with the estimates formed from them.
    let (mut u, mut u_next) = (vec![0.0; n], vec![0.0; n]);
    let (p1, p2) = ctrl.observer_states();
    let (mut p1_used, mut p2_used) = (p1.to_vec(), p2.to_vec());
    let (mut r1_hat, mut x2_hat) = (vec![0.0; n], vec![0.0; n]);
    let mut sensors = SensorModel::new(cfg.sensors);
    let (mut q_meas, mut x_meas) = (vec![0.0; n], vec![0.0; n]);
    let mut fd = FiniteDifference { last: None };
    // `Log::Measured`: the row written holds the readings and the torque
    // sent at the last sample in place of the plant's q1, x1 and u.
    let mut logged = vec![0.0; 4 * n];
    let mut u_sent = vec![0.0; n];
    let tol = 1e-9 * period.min(cfg.output_step);
    let mut t = 0.0;
    let (mut next_sample, mut next_out) = (0usize, 0usize);
    while next_out < rows {
        let ts = sample_time(next_sample);
        let to = out_time(next_out);
        let is_sample = ts <= to + tol;
        let is_out = to <= ts + tol;
        let mut te = if is_out { to } else { ts };
        // A torque taking effect, or a reading taken, before that.
        let apply = pending.front().map_or(f64::INFINITY, |p| p.0);
        let early = apply.min(read_time(next_read));
        let (is_sample, is_out) = if early < te - tol {
            te = early;
            (false, false)
        } else {
            (is_sample, is_out)
        };
        if te > t {
            let u_held = &u;
            let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| arm.rhs(t, x, u_held, dx);
            let r = stepper.integrate(&mut rhs, &mut t, &mut s, te);
            tr.stats.integrator = stepper.stats();
            r.map_err(|e| stop(e, &parts(n, &s, Some(ctrl.observer_states()))))?;
        }
        t = te;
        while let Some((at, _)) = pending.front()
            && *at <= te + tol
        {
            if let Some((_, held)) = pending.pop_front() {
                u.copy_from_slice(&held);
                spare.push(held);
            }
            stepper.restart();
        }
        while read_time(next_read) <= te + tol {
            // What the controller reads: positions through the sensors.
            let mut q = spare.pop().unwrap_or_else(|| vec![0.0; n]);
            let mut x = spare.pop().unwrap_or_else(|| vec![0.0; n]);
            sensors.read(&s[..n], &mut q);
            sensors.read_motor(&s[2 * n..3 * n], &mut x);
            readings.push_back((q, x));
            next_read += 1;
        }
        if is_sample {
            // The reading for this sample, and the reference at t_k = k / rate
            // exactly.
            if let Some((q, x)) = readings.pop_front() {
                q_meas.copy_from_slice(&q);
                x_meas.copy_from_slice(&x);
                spare.push(q);
                spare.push(x);
            }
            let r = model.reference(ts);
            if cfg.velocity == VelocitySource::FiniteDifference {
                let (p1, p2) = fd.states(&g, rate_hz, (&q_meas, &x_meas), &r);
                ctrl.set_observer_states(&p1, &p2);
            }
            let (p1, p2) = ctrl.observer_states();
            p1_used.copy_from_slice(p1);
            p2_used.copy_from_slice(p2);
            let q1d: Vec<f64> = r.q1d.clone();
            step::r1_hat(&g, &q_meas, &q1d, &p1_used, &mut r1_hat);
            step::x2_hat(&g, &x_meas, &p2_used, &mut x2_hat);
            tr.stats.law_evaluations += 1;
            let clipped = ctrl
                .step(period, &q_meas, &x_meas, &r, &mut u_next)
                .map_err(|e| refused(e, ts, period, &*ctrl, (&q_meas, &x_meas), &r))?;
            let dq1 = &s[n..2 * n];
            let extra = extra_p1_dot(cfg.observer, &mut arm, &g, ts, &q_meas, dq1, &p1_used, &r)
                .map_err(|e| stop(e, &parts(n, &s, Some((&p1_used, &p2_used)))))?;
            if let Some(extra) = extra {
                let (p1, p2) = ctrl.observer_states();
                let p1: Vec<f64> = p1.iter().zip(&extra).map(|(p, d)| p + period * d).collect();
                let p2 = p2.to_vec();
                ctrl.set_observer_states(&p1, &p2);
            }
            check_finite(ts, &u_next).map_err(|e| stop(e, &[(Quantity::Torque, &u_next)]))?;
            u_sent.copy_from_slice(&u_next);
            tr.stats.saturated += usize::from(clipped);
            // Finite differences overwrite the states at every sample: the
            // ones read are what can diverge.
            let (p1, p2) = match cfg.velocity {
                VelocitySource::Observers => ctrl.observer_states(),
                VelocitySource::FiniteDifference => (&p1_used[..], &p2_used[..]),
            };
            check_finite(ts, p1)
                .and_then(|()| check_finite(ts, p2))
                .map_err(|e| stop(e, &[(Quantity::ObserverP1, p1), (Quantity::ObserverP2, p2)]))?;
            if delay == 0.0 {
                u.copy_from_slice(&u_next);
            } else {
                let mut held = spare.pop().unwrap_or_else(|| vec![0.0; n]);
                held.copy_from_slice(&u_next);
                pending.push_back((ts + delay, held));
            }
            stepper.restart();
            next_sample += 1;
            tr.stats.samples += 1;
        }
        if is_out {
            let r = model.reference(to);
            let (row, torque) = match cfg.log {
                Log::Plant => (&s[..], &u[..]),
                Log::Measured => {
                    logged.copy_from_slice(&s);
                    logged[..n].copy_from_slice(&q_meas);
                    logged[2 * n..3 * n].copy_from_slice(&x_meas);
                    (&logged[..], &u_sent[..])
                }
            };
            tr.push(
                to,
                row,
                (&p1_used, &p2_used),
                torque,
                (&r1_hat, &x2_hat),
                &r,
                &g,
            );
            progress.at(to);
            next_out += 1;
        }
    }
    tr.stats.integrator = stepper.stats();
    Ok(())
}

/// What one period of [`sampled_map_with`] runs: the controller (gains,
/// the drive it assumes, what it does about it) and the plant's loop delay.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// The controller's settings (its torque limits are ignored: the
    /// linearisation is of the unsaturated loop).
    pub controller: ControllerSettings,
    /// The delay between computing a torque and the plant feeling it, in
    /// control periods (the drive's actuation and measurement delay
    /// together: for the frozen-time loop only their sum matters).
    pub plant_delay: f64,
}

impl LoopSettings {
    /// `gains`, an ideal drive on both sides: [`sampled_map`]'s loop.
    pub fn ideal(gains: Gains) -> Self {
        LoopSettings {
            controller: ControllerSettings::new(gains),
            plant_delay: 0.0,
        }
    }

    /// The controller told `drive` (compensating it as `compensation` says)
    /// over a plant with that drive's loop delay.
    pub fn told(
        gains: &Gains,
        drive: Option<&fjcore::Drive<Vec<f64>>>,
        compensation: fjctrl::drive::Compensation,
    ) -> Self {
        LoopSettings {
            controller: ControllerSettings {
                drive: drive.cloned(),
                compensation,
                ..ControllerSettings::new(gains.clone())
            },
            plant_delay: drive.map_or(0.0, fjctrl::drive::loop_delay),
        }
    }

    /// Torques the loop's state holds: the ones sent that the plant or the
    /// controller still needs, `ceil` of the larger loop delay.
    pub fn held_torques(&self) -> usize {
        let ctrl = self
            .controller
            .drive
            .as_ref()
            .map_or(0.0, fjctrl::drive::loop_delay);
        (self.plant_delay.max(ctrl) - 1e-9).ceil().max(0.0) as usize
    }
}

/// One period of the sampled-data loop: from `state` = `[q1, q̇1, x1, x2,
/// p1, p2]` (6n) at the sample time `t`, the model's controller reads exact
/// samples and advances p1, p2 (forward Euler), u is held over
/// `[t, t + period]` while the plant is integrated by RK4 in `substeps`
/// equal steps; the state at `t + period` goes to `out`. What
/// [`super::simulate`] does in [`super::Mode::Sampled`] with exact sensors,
/// no torque limit and the linear observer (`fj check --rate` linearises
/// it).
///
/// # Errors
/// Bad lengths, period or substeps ([`SimError::BadConfig`]); a step the
/// controller refuses; a plant integration that fails.
pub fn sampled_map(
    model: &SimModel,
    gains: Gains,
    t: f64,
    period: f64,
    substeps: usize,
    state: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    sampled_map_with(
        model,
        &LoopSettings::ideal(gains),
        t,
        period,
        substeps,
        state,
        out,
    )
}

/// [`sampled_map`] over a delayed loop: `state` is `[q1, q̇1, x1, x2, p1,
/// p2, u_{k−1}, …, u_{k−H}]` ((6 + H) n, H = [`LoopSettings::held_torques`]):
/// the controller steps with those torques as the ones it sent before, the
/// plant feels `u_{k−m}` where the delay puts it (u_k itself from
/// `plant_delay` periods on), and `out` gets the state one period later
/// with u_k at the head of the torques.
///
/// # Errors
/// As [`sampled_map`]; a loop delay beyond `fjctrl::drive::MAX_DELAY`.
pub fn sampled_map_with(
    model: &SimModel,
    settings: &LoopSettings,
    t: f64,
    period: f64,
    substeps: usize,
    state: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    let n = model.plant.n();
    let held = settings.held_torques();
    let len = (6 + held) * n;
    if state.len() != len || out.len() != len {
        return Err(SimError::BadConfig(format!(
            "the loop's state has {} and out {} entries, need (6 + {held}) · {n} = {len}",
            state.len(),
            out.len()
        )));
    }
    if held > fjctrl::drive::MAX_DELAY {
        return Err(SimError::BadConfig(format!(
            "a loop delay of {held} periods: at most {}",
            fjctrl::drive::MAX_DELAY
        )));
    }
    if !(period.is_finite() && period > 0.0) || substeps == 0 {
        return Err(SimError::BadConfig(format!(
            "period = {period} s in {substeps} steps: need a period > 0 and ≥ 1 step"
        )));
    }
    let controller = ControllerSettings {
        torque_limits: None,
        ..settings.controller.clone()
    };
    let mut ctrl = controller::for_model(model, &controller);
    ctrl.set_observer_states(&state[4 * n..5 * n], &state[5 * n..6 * n]);
    let sent = &state[6 * n..];
    if held > 0 {
        let mut history = vec![0.0; fjctrl::drive::MAX_DELAY * n];
        history[..held * n].copy_from_slice(sent);
        ctrl.set_torque_history(&history);
    }
    let mut u = vec![0.0; n];
    ctrl.step(
        period,
        &state[..n],
        &state[2 * n..3 * n],
        &model.reference(t),
        &mut u,
    )
    .map_err(|error| SimError::Refused { t, error })?;
    let mut plant = state[..4 * n].to_vec();
    let mut stepper = Stepper::new(
        4 * n,
        Integrator::Rk4 {
            dt: period / substeps as f64,
        },
    )?;
    let mut arm = Arm::new(std::sync::Arc::clone(&model.plant));
    let mut tt = t;
    let mut result = Ok(());
    fjctrl::drive::for_each_stretch(settings.plant_delay, 0.0, 1.0, |a, b, m| {
        if result.is_err() {
            return;
        }
        let torque = if m == 0 {
            &u[..]
        } else {
            &sent[(m - 1) * n..m * n]
        };
        let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| arm.rhs(t, x, torque, dx);
        tt = t + a * period;
        result = stepper.integrate(&mut rhs, &mut tt, &mut plant, t + b * period);
        stepper.restart();
    });
    result?;
    out[..4 * n].copy_from_slice(&plant);
    let (p1, p2) = ctrl.observer_states();
    out[4 * n..5 * n].copy_from_slice(p1);
    out[5 * n..6 * n].copy_from_slice(p2);
    if held > 0 {
        out[6 * n..7 * n].copy_from_slice(&u);
        out[7 * n..].copy_from_slice(&sent[..(held - 1) * n]);
    }
    Ok(())
}
