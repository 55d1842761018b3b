//! The controller's side of a real drive ([`fjcore::Drive`]): what it can
//! know of the delay and friction between its torque and the arm, and how
//! a step uses it. Slice-based and allocation-free, like [`crate::step`],
//! so the compiled [`crate::Controller`] and the simulator's stepper over
//! an interpreted law run the same arithmetic.
//!
//! With a loop delay `L = delay + measurement_delay > 0` (control
//! periods) the torque u_j computed at t_j acts on
//! `[t_j + delay·T, t_{j+1} + delay·T)`, and the readings at t_k are the
//! arm's at `s = t_k − measurement_delay·T`. A delayed step
//! ([`delayed_step`]):
//!
//! 1. **predicts** (optional, [`Compensation::predict`]): the estimated
//!    state `(q1, q̂̇1, x1, x̂2)` at s is integrated over the L periods to
//!    the instant the new torque takes effect, `t_k + delay·T`, by RK4 on
//!    the model's eqs 1–2 (with the drive's friction), in steps that
//!    advance the fastest spring mode by at most [`PREDICTION_STEP_PHASE`]
//!    (at most [`MAX_PREDICTION_STEPS`] per period), under the torques
//!    already sent
//!    ([`TorqueHistory`]); the reference is taken to that instant by its
//!    Taylor series ([`extrapolate`]). The law is evaluated there.
//!    Without prediction the law reads the readings and the reference as
//!    given.
//! 2. adds the friction feed-forward (optional,
//!    [`Compensation::friction_feedforward`]): `F_motor(x̂2)`, the model
//!    file's motor Coulomb friction at the estimated motor velocity.
//! 3. clamps u to the torque limits and records it.
//! 4. advances the observers over T by forward Euler **with the torque that
//!    acts on the measured interval** `[s, s + T)` (its average where the
//!    torque changes inside it) instead of the one just computed: the
//!    plain observers `ṗ1 = −l1 r̂1 + l1 λ1 e1` (eq 11) and
//!    `ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹(u_acting − F_motor(x̂2))`
//!    (eq 24 without v, whose error obeys `x̃̇2 = −(l2 + J⁻¹B) x̃2` whatever
//!    the torque, as on a clipped joint). v cancels terms of the torque
//!    computed now, which a delayed torque no longer cancels. Measured at
//!    1 kHz told one period (`fj check <model> --delay 1 --times 3`):
//!    without v the loop stays stable up to a plant delay of 4.48 periods
//!    on two_link, 4.05 on planar3 and 1.81 on the Panda; keeping v (as
//!    the law gave it at the predicted state) it does only up to 1.11,
//!    2.20 and 1.61, for tracking at the told delay that is a few 1e-6 rad
//!    better (one_link 4.4e-6 against 7.0e-6 rad). The margin for a delay
//!    that is not quite what the controller was told matters more.
//!    The reference the observers read is the one at s ([`extrapolate`]
//!    by −measurement_delay).
//!
//! With `L = 0` a step is [`crate::step::step`], unchanged, plus the
//! optional feed-forward.

use fjcore::{Drive, Gains, LawInputs, ReferenceSample};

use crate::step::{self, StepError, Stepped};

/// The longest loop delay a controller compensates, in control periods
/// (the torques it keeps: [`TorqueHistory`]).
pub const MAX_DELAY: usize = 8;

/// Per-joint scratch a [`delayed_step`] needs, in f64 per joint.
pub const SCRATCH_PER_JOINT: usize = 44;

/// What a step does about its drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Compensation {
    /// Evaluate the law at the state predicted one loop delay ahead.
    pub predict: bool,
    /// Add the drive's motor Coulomb friction at x̂2 to u.
    pub friction_feedforward: bool,
}

impl Default for Compensation {
    /// Both on: each only acts on what the controller's drive says (a
    /// loop delay to predict over, a motor friction to add), and each is
    /// what keeps the Panda's shipped gains tracking under it (one period
    /// of delay: 4.2e-1 rad without prediction, 2.4e-6 with; 0.5 N·m motor
    /// Coulomb: 3.0e-4 rad without the feed-forward, 1.9e-6 with;
    /// `docs/control-law.md`, "Real drives").
    fn default() -> Self {
        Compensation {
            predict: true,
            friction_feedforward: true,
        }
    }
}

/// Regularised Coulomb friction `coulomb · tanh(w / velocity)`
/// ([`fjcore::Drive`]).
pub fn coulomb(coulomb: f64, w: f64, velocity: f64) -> f64 {
    if coulomb == 0.0 {
        return 0.0;
    }
    coulomb * libm::tanh(w / velocity)
}

/// The loop delay `delay + measurement_delay` of a drive, control periods.
pub fn loop_delay<V>(drive: &Drive<V>) -> f64 {
    drive.delay + drive.measurement_delay
}

/// The torques sent in the last [`MAX_DELAY`] steps, newest first, over
/// caller storage of `MAX_DELAY · n` values: entry m − 1 is u_{k−m}. Before
/// the first steps the entries are 0 (the drive applied nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueHistory<S> {
    /// `MAX_DELAY` rows of n, newest first.
    pub torques: S,
}

impl<S: AsRef<[f64]>> TorqueHistory<S> {
    /// u_{k−m} (m ≥ 1), n values.
    pub fn sent(&self, m: usize, n: usize) -> &[f64] {
        let t = self.torques.as_ref();
        &t[(m - 1) * n..m * n]
    }
}

impl<S: AsMut<[f64]>> TorqueHistory<S> {
    /// Records u as the newest torque.
    pub fn push(&mut self, u: &[f64]) {
        let n = u.len();
        let t = self.torques.as_mut();
        t.copy_within(..(MAX_DELAY - 1) * n, n);
        t[..n].copy_from_slice(u);
    }

    /// Forgets every torque (all 0).
    pub fn clear(&mut self) {
        self.torques.as_mut().fill(0.0);
    }
}

/// `r` taken `tau` seconds ahead (behind, for tau < 0) by its Taylor
/// series: q1d to fourth order, q̇1d to third, …, q1d⁽⁴⁾ held.
pub fn extrapolate<V: AsRef<[f64]>, W: AsMut<[f64]>>(
    r: &ReferenceSample<V>,
    tau: f64,
    out: &mut ReferenceSample<W>,
) {
    let parts = r.as_ref::<[f64]>().to_array();
    let outs = out.as_mut::<[f64]>().to_array();
    for (order, o) in outs.into_iter().enumerate() {
        for (i, o) in o.iter_mut().enumerate() {
            // Σ_j part_{order+j} τ^j / j!, highest term first.
            let mut acc = 0.0;
            for j in (order..5).rev() {
                acc = acc * tau / (j - order + 1) as f64 + parts[j][i];
            }
            *o = acc;
        }
    }
}

/// The link dynamics a prediction integrates: the controller's model of
/// eq 1, with what changes slowly over a loop delay held at its start.
/// Over a few milliseconds D(q1), C(q1, q̇1) q̇1 and g(q1) barely move
/// while the spring force K (q1 − x1) (the fast part, which the
/// prediction steps resolve) does; holding them is what keeps a prediction
/// to one evaluation of the model and one factorisation of D, however many
/// steps it takes.
pub trait LinkDynamics {
    /// Evaluates the model at (q1, q̇1) and keeps the Cholesky factor of
    /// D(q1) and `h = C(q1, q̇1) q̇1 + g(q1)`; D's diagonal goes to `diag`.
    /// False when D is not positive definite or a value is not finite.
    fn freeze(&mut self, q1: &[f64], dq1: &[f64], diag: &mut [f64]) -> bool;
    /// `q̈1 = D⁻¹ (f − h)` with the kept D and h, into `ddq1`.
    fn frozen_accel(&self, f: &[f64], ddq1: &mut [f64]);
}

/// Factorises a symmetric positive definite n×n `a` (row-major) in place:
/// its lower triangle becomes the Cholesky factor L (the upper is left as
/// it was). False when a diagonal of L is not a positive number.
pub fn cholesky_factor(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d.is_finite() && d > 0.0) {
            return false;
        }
        let l = libm::sqrt(d);
        a[j * n + j] = l;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / l;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place (`b` becomes x) with the factor L that
/// [`cholesky_factor`] left in the lower triangle of `l`.
pub fn cholesky_apply(l: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// The phase, rad, one prediction step may advance the fastest spring mode
/// by: RK4 is accurate to about 1e-3 of the mode's amplitude there (and
/// unstable beyond 2.8).
pub const PREDICTION_STEP_PHASE: f64 = 0.5;

/// The most RK4 steps a prediction takes per control period.
pub const MAX_PREDICTION_STEPS: usize = 32;

/// RK4 steps per control period of `dt` s for a prediction from `q1`: the
/// fastest spring mode `ω = max_i √(K_i / min(J_i, D_ii(q1)))` advanced by
/// at most [`PREDICTION_STEP_PHASE`] per step, between 1 and
/// [`MAX_PREDICTION_STEPS`]; `diag` is D(q1)'s diagonal.
fn prediction_steps(model: &DriveModel<'_>, dt: f64, diag: &[f64]) -> Option<usize> {
    let mut omega2 = 0.0f64;
    for (i, d) in diag.iter().enumerate() {
        let m = d.min(model.actuator_inertia[i]);
        if !(m.is_finite() && m > 0.0) {
            return None;
        }
        omega2 = omega2.max(model.stiffness[i] / m);
    }
    let steps = libm::ceil(dt * libm::sqrt(omega2) / PREDICTION_STEP_PHASE);
    Some((steps as usize).clamp(1, MAX_PREDICTION_STEPS))
}

/// The diagonal actuator model and the drive a step assumes.
#[derive(Clone, Copy, Debug)]
pub struct DriveModel<'a> {
    /// K.
    pub stiffness: &'a [f64],
    /// J.
    pub actuator_inertia: &'a [f64],
    /// B.
    pub actuator_damping: &'a [f64],
    /// The drive's delays and friction.
    pub drive: &'a Drive<&'a [f64]>,
}

impl DriveModel<'_> {
    /// `F_motor(x2)` of joint i.
    fn motor_friction(&self, i: usize, x2: f64) -> f64 {
        coulomb(
            self.drive.motor_coulomb[i],
            x2,
            self.drive.friction_velocity,
        )
    }

    /// The derivative of `y = [q1, q̇1, x1, x2]` under the torque u.
    fn rhs<A: LinkDynamics>(
        &self,
        link: &mut A,
        y: &[f64],
        u: &[f64],
        f: &mut [f64],
        dy: &mut [f64],
    ) -> bool {
        let n = u.len();
        let (q1, dq1, x1, x2) = (&y[..n], &y[n..2 * n], &y[2 * n..3 * n], &y[3 * n..]);
        let d = self.drive;
        for i in 0..n {
            let k_spring = self.stiffness[i] * (q1[i] - x1[i]);
            f[i] = -k_spring
                - coulomb(d.link_coulomb[i], dq1[i], d.friction_velocity)
                - d.link_viscous[i] * dq1[i];
            dy[3 * n + i] = (u[i] - self.actuator_damping[i] * x2[i] + k_spring
                - self.motor_friction(i, x2[i]))
                / self.actuator_inertia[i];
        }
        dy[..n].copy_from_slice(dq1);
        dy[2 * n..3 * n].copy_from_slice(x2);
        let (_, rest) = dy.split_at_mut(n);
        link.frozen_accel(f, &mut rest[..n]);
        true
    }
}

/// The stretches of `[from, to)` (periods from t_k) over which one sent
/// torque acts, with m of the torque u_{k−m} (m = 0: the one being
/// computed), in time order. `delay` is the actuation delay in periods.
pub fn for_each_stretch(delay: f64, from: f64, to: f64, mut f: impl FnMut(f64, f64, usize)) {
    let mut tau = from;
    while tau < to - 1e-12 {
        let m = libm::ceil(delay - tau - 1e-9).max(0.0);
        let end = (delay - m + 1.0).min(to);
        f(tau, end, m as usize);
        tau = end;
    }
}

/// One RK4 step of the model over `h` seconds under u.
fn rk4<A: LinkDynamics>(
    model: &DriveModel<'_>,
    link: &mut A,
    y: &mut [f64],
    u: &[f64],
    h: f64,
    scratch: &mut [f64],
) -> bool {
    let m = y.len();
    let (k1, rest) = scratch.split_at_mut(m);
    let (k2, rest) = rest.split_at_mut(m);
    let (k3, rest) = rest.split_at_mut(m);
    let (k4, rest) = rest.split_at_mut(m);
    let (tmp, rest) = rest.split_at_mut(m);
    let f = &mut rest[..u.len()];
    let mut ok = model.rhs(link, y, u, f, k1);
    for (t, (y, k)) in tmp.iter_mut().zip(y.iter().zip(k1.iter())) {
        *t = y + 0.5 * h * k;
    }
    ok &= model.rhs(link, tmp, u, f, k2);
    for (t, (y, k)) in tmp.iter_mut().zip(y.iter().zip(k2.iter())) {
        *t = y + 0.5 * h * k;
    }
    ok &= model.rhs(link, tmp, u, f, k3);
    for (t, (y, k)) in tmp.iter_mut().zip(y.iter().zip(k3.iter())) {
        *t = y + h * k;
    }
    ok &= model.rhs(link, tmp, u, f, k4);
    for i in 0..m {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    ok
}

/// The fixed parts of a [`delayed_step`].
#[derive(Clone, Copy, Debug)]
pub struct DelayedSettings<'a> {
    /// The control period T, s.
    pub dt: f64,
    /// The longest period accepted ([`step::max_dt`]); `None`: any.
    pub max_dt: Option<f64>,
    /// Per-joint torque limits, if any.
    pub torque_limits: Option<&'a [f64]>,
    /// K, J, B and the drive.
    pub model: DriveModel<'a>,
    /// What the step does about the drive.
    pub compensation: Compensation,
}

/// One step of a controller whose drive has a loop delay (module docs).
/// `history` holds the torques sent before; the one returned is pushed onto
/// it. On error nothing changes.
///
/// # Errors
/// [`StepError::BadDrive`] for a drive that does not validate or a loop
/// delay beyond [`MAX_DELAY`]; [`StepError::PredictionFailed`] when the
/// model's D is not positive definite along the prediction; otherwise as
/// [`step::step`].
#[allow(clippy::too_many_arguments)]
pub fn delayed_step<G, S, V, A, L>(
    s: &DelayedSettings<'_>,
    gains: &Gains<G>,
    x: &LawInputs<&[f64]>,
    p1: &mut [f64],
    p2: &mut [f64],
    history: &mut TorqueHistory<S>,
    scratch: &mut [f64],
    link: &mut A,
    law: L,
) -> Result<Stepped<V>, StepError>
where
    G: AsRef<[f64]>,
    S: AsRef<[f64]> + AsMut<[f64]>,
    V: AsRef<[f64]> + AsMut<[f64]>,
    A: LinkDynamics,
    L: FnOnce(&LawInputs<&[f64]>) -> fjcore::ControlOutput<V>,
{
    let n = x.q1.len();
    let dt = s.dt;
    step::check_step(dt, s.max_dt, s.torque_limits)?;
    let drive = s.model.drive;
    let lag = loop_delay(drive);
    if drive.validate(n).is_err() || lag > MAX_DELAY as f64 || scratch.len() < SCRATCH_PER_JOINT * n
    {
        return Err(StepError::BadDrive);
    }
    step::check_inputs(x)?;
    let g = gains.as_ref::<[f64]>();
    let (delay, meas) = (drive.delay, drive.measurement_delay);

    // Scratch: the reference at s and at the effect (5n each), the state
    // (4n), the law's inputs (4n), the predicted state and RK4's work
    // (4n + 20n + n), the averaged torque (n).
    let (r_obs, rest) = scratch.split_at_mut(5 * n);
    let (r_eff, rest) = rest.split_at_mut(5 * n);
    let (y, rest) = rest.split_at_mut(4 * n);
    let (inputs, rest) = rest.split_at_mut(4 * n);
    let (work, rest) = rest.split_at_mut(25 * n);
    let acting = &mut rest[..n];
    let (r_obs, r_eff) = (split5(r_obs, n), split5(r_eff, n));
    let mut r_obs = ReferenceSample::from_array(r_obs);
    let mut r_eff = ReferenceSample::from_array(r_eff);
    let r_in = ReferenceSample {
        q1d: x.q1d,
        q1d_dot: x.q1d_dot,
        q1d_ddot: x.q1d_ddot,
        q1d_d3: x.q1d_d3,
        q1d_d4: x.q1d_d4,
    };
    extrapolate(&r_in, -meas * dt, &mut r_obs);

    // The estimates at s.
    for i in 0..n {
        let e1 = x.q1[i] - r_obs.q1d[i];
        let r1 = x.p1[i] + g.l1[i] * e1;
        y[i] = x.q1[i];
        y[n + i] = r1 + r_obs.q1d_dot[i] - g.lambda1[i] * e1;
        y[2 * n + i] = x.x1[i];
        y[3 * n + i] = x.p2[i] + g.l2[i] * x.x1[i];
    }
    let x2_hat_now: &[f64] = &y[3 * n..];

    // 1. The law's inputs: predicted or as read.
    let (q1_in, rest) = inputs.split_at_mut(n);
    let (x1_in, rest) = rest.split_at_mut(n);
    let (p1_in, p2_in) = rest.split_at_mut(n);
    if s.compensation.predict && lag > 0.0 {
        let (yp, rest) = work.split_at_mut(4 * n);
        yp.copy_from_slice(y);
        if !link.freeze(&y[..n], &y[n..2 * n], acting) {
            return Err(StepError::PredictionFailed);
        }
        let Some(per_period) = prediction_steps(&s.model, dt, acting) else {
            return Err(StepError::PredictionFailed);
        };
        let mut ok = true;
        for_each_stretch(delay, -meas, delay, |a, b, m| {
            let u = if m == 0 {
                None
            } else {
                Some(history.sent(m, n))
            };
            if let Some(u) = u {
                let steps = (libm::ceil((b - a) * per_period as f64) as usize).max(1);
                let h = (b - a) * dt / steps as f64;
                for _ in 0..steps {
                    ok &= rk4(&s.model, link, yp, u, h, rest);
                }
            }
        });
        if !ok || !yp.iter().all(|v| v.is_finite()) {
            return Err(StepError::PredictionFailed);
        }
        extrapolate(&r_in, delay * dt, &mut r_eff);
        for i in 0..n {
            let e1 = yp[i] - r_eff.q1d[i];
            let r1 = yp[n + i] - r_eff.q1d_dot[i] + g.lambda1[i] * e1;
            q1_in[i] = yp[i];
            x1_in[i] = yp[2 * n + i];
            p1_in[i] = r1 - g.l1[i] * e1;
            p2_in[i] = yp[3 * n + i] - g.l2[i] * yp[2 * n + i];
        }
    } else {
        r_eff
            .as_mut::<[f64]>()
            .to_array()
            .into_iter()
            .zip(r_in.to_array())
            .for_each(|(o, r)| o.copy_from_slice(r));
        q1_in.copy_from_slice(x.q1);
        x1_in.copy_from_slice(x.x1);
        p1_in.copy_from_slice(x.p1);
        p2_in.copy_from_slice(x.p2);
    }
    let law_x = LawInputs {
        q1: &*q1_in,
        x1: &*x1_in,
        p1: &*p1_in,
        p2: &*p2_in,
        q1d: &*r_eff.q1d,
        q1d_dot: &*r_eff.q1d_dot,
        q1d_ddot: &*r_eff.q1d_ddot,
        q1d_d3: &*r_eff.q1d_d3,
        q1d_d4: &*r_eff.q1d_d4,
    };
    let mut out = law(&law_x);
    if !out.u.as_ref().iter().all(|v| v.is_finite()) {
        return Err(StepError::NonFiniteOutput);
    }

    // 2.–3. Feed-forward, limits.
    if s.compensation.friction_feedforward {
        let x2_at_effect = &law_x.p2;
        for (i, u) in out.u.as_mut().iter_mut().enumerate() {
            let x2 = x2_at_effect[i] + g.l2[i] * law_x.x1[i];
            *u += s.model.motor_friction(i, x2);
        }
    }
    let clipped = step::saturate(out.u.as_mut(), s.torque_limits);

    // 4. The observers over [s, s + T) with the torque acting on it.
    acting.fill(0.0);
    let u_new = out.u.as_ref();
    for_each_stretch(delay, -meas, 1.0 - meas, |a, b, m| {
        let u = if m == 0 { u_new } else { history.sent(m, n) };
        for (acc, u) in acting.iter_mut().zip(u) {
            *acc += (b - a) * u;
        }
    });
    let (p1_dot, p2_dot) = (out.p1_dot.as_mut(), out.p2_dot.as_mut());
    for i in 0..n {
        let e1 = x.q1[i] - r_obs.q1d[i];
        let r1 = x.p1[i] + g.l1[i] * e1;
        let x2 = x2_hat_now[i];
        let (k, j, b) = (
            s.model.stiffness[i],
            s.model.actuator_inertia[i],
            s.model.actuator_damping[i],
        );
        p1_dot[i] = -g.l1[i] * r1 + g.l1[i] * g.lambda1[i] * e1;
        p2_dot[i] = (k * (x.q1[i] - x.x1[i]) - s.model.motor_friction(i, x2) + acting[i]) / j
            - (b / j + g.l2[i]) * x2;
    }
    if !p1_dot.iter().chain(p2_dot.iter()).all(|v| v.is_finite()) {
        return Err(StepError::NonFiniteOutput);
    }
    step::euler(p1, dt, p1_dot);
    step::euler(p2, dt, p2_dot);
    history.push(out.u.as_ref());
    Ok(Stepped {
        output: out,
        clipped,
    })
}

fn split5(s: &mut [f64], n: usize) -> [&mut [f64]; 5] {
    let (a, r) = s.split_at_mut(n);
    let (b, r) = r.split_at_mut(n);
    let (c, r) = r.split_at_mut(n);
    let (d, e) = r.split_at_mut(n);
    [a, b, c, d, &mut e[..n]]
}
