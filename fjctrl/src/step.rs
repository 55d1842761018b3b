//! One sampled-data step of the law, over slices: the observer start, the
//! estimates, torque saturation with the applied-torque correction of ṗ2,
//! and the forward-Euler update (`docs/control-law.md`, sections 6 and 8).
//!
//! [`Controller`](crate::Controller) runs on these functions with `[f64; N]`
//! arrays; the simulator runs on them with run-time joint counts (a model
//! interpreted from its file), so both step the law the same way. Nothing
//! here allocates or panics: slices of different lengths are walked to the
//! shortest.

use fjcore::{ControlOutput, Gains, LawInputs};

/// Why a [`Controller::step`](crate::Controller::step) or
/// [`Controller::reset`](crate::Controller::reset) was refused. The
/// controller's state is left unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// A measurement (q1 or x1) is NaN or infinite.
    NonFiniteMeasurement,
    /// A reference value is NaN or infinite.
    NonFiniteReference,
    /// `dt` is not a finite positive number.
    BadTimeStep,
    /// `dt` is larger than [`Controller::max_dt`](crate::Controller::max_dt):
    /// one forward-Euler step that long would overshoot the observers' own
    /// decay (the state would be corrupted, not merely inaccurate).
    /// Re-[`Controller::reset`](crate::Controller::reset) after a stall
    /// instead.
    TimeStepTooLarge,
    /// A torque limit is not a finite positive number.
    BadTorqueLimit,
    /// The law produced a non-finite torque or state derivative.
    NonFiniteOutput,
    /// The controller's drive ([`fjcore::Drive`]) does not validate, or its
    /// loop delay is beyond [`crate::drive::MAX_DELAY`] periods.
    BadDrive,
    /// The prediction over the loop delay ([`crate::drive`]) reached a
    /// state where the model's D is not positive definite, or a
    /// non-finite one.
    PredictionFailed,
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StepError::NonFiniteMeasurement => "a measurement is not finite",
            StepError::NonFiniteReference => "a reference value is not finite",
            StepError::BadTimeStep => "the time step is not a finite positive number",
            StepError::TimeStepTooLarge => {
                "the time step is longer than the observers allow (Controller::max_dt)"
            }
            StepError::BadTorqueLimit => "a torque limit is not a finite positive number",
            StepError::NonFiniteOutput => "the control law produced a non-finite value",
            StepError::BadDrive => {
                "the drive's delays or friction are out of range (delays ≥ 0 and at most drive::MAX_DELAY periods, friction ≥ 0)"
            }
            StepError::PredictionFailed => {
                "the prediction over the loop delay reached a state the model cannot evaluate"
            }
        })
    }
}

impl core::error::Error for StepError {}

/// What drives the actuator observer (eq 24) on a joint whose torque a
/// limit clips (`docs/control-law.md`, section 8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObserverTorque {
    /// The torque actually applied, with the auxiliary signal v left out of
    /// ṗ2: eq 24 becomes the plain observer
    /// `ṗ2 = J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u_applied`, whose error
    /// obeys `x̃̇2 = −(l2 + J⁻¹B) x̃2` whatever the torque. What the
    /// controller does.
    #[default]
    Applied,
    /// Comparison only: the applied torque in eq 24 as printed, v kept.
    /// v = z1 + (k1 + l2) z2 is cancelled inside u (eq 28); with u frozen at
    /// a limit its `(k1 + l2) x̂2` is positive feedback on x̂2 at rate
    /// ≈ k1 − J⁻¹B (352 /s on two_link's joint 1): it diverges.
    AppliedKeepingV,
    /// Comparison only: the torque the law commanded, before the limit: x̂2
    /// follows an actuator that does not exist.
    Commanded,
}

/// How a step runs. The default is what a real-time controller does; the
/// other settings exist so that a simulation can show what the
/// alternatives do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOptions {
    /// What drives the actuator observer on a clipped joint.
    pub observer_torque: ObserverTorque,
    /// Accept a `dt` beyond the observers' forward-Euler bound
    /// ([`max_dt`]) instead of refusing it with
    /// [`StepError::TimeStepTooLarge`]: the simulator does, to show how a
    /// loop sampled too slowly diverges.
    pub allow_long_steps: bool,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stepped<V> {
    /// The law's outputs as the observers were advanced with them: `u` is
    /// the torque applied (clamped to the limits), `p2_dot` the ṗ2 used
    /// (moved to the applied torque on a clipped joint, see
    /// [`limit_torque`]).
    pub output: ControlOutput<V>,
    /// Whether a limit clipped some joint's torque.
    pub clipped: bool,
}

/// The link-velocity observer's state that gives the estimate `r̂1`, eq 10
/// solved for p1: `p1 = r̂1 − l1 (q1 − q1d)`.
pub fn p1_for<G: AsRef<[f64]>>(
    gains: &Gains<G>,
    q1: &[f64],
    q1d: &[f64],
    r1_hat: &[f64],
    p1: &mut [f64],
) {
    let l1 = gains.l1.as_ref();
    for ((((p, q), qd), r), l1) in p1.iter_mut().zip(q1).zip(q1d).zip(r1_hat).zip(l1) {
        *p = r - l1 * (q - qd);
    }
}

/// The actuator-velocity observer's state that gives the estimate `x̂2`,
/// eq 23 solved for p2: `p2 = x̂2 − l2 x1`.
pub fn p2_for<G: AsRef<[f64]>>(gains: &Gains<G>, x1: &[f64], x2_hat: &[f64], p2: &mut [f64]) {
    let l2 = gains.l2.as_ref();
    for (((p, x), v), l2) in p2.iter_mut().zip(x1).zip(x2_hat).zip(l2) {
        *p = v - l2 * x;
    }
}

/// The observers' start from the first measurement, assuming the arm is at
/// rest (`docs/control-law.md`, "Observer start"): `q̂̇1(0) = 0` gives
/// `r̂1(0) = λ1 e1(0) − q̇1d(0)`, so `p1(0) = r̂1(0) − l1 e1(0)`; `x̂2(0) = 0`
/// gives `p2(0) = −l2 x1(0)`.
pub fn observer_start<G: AsRef<[f64]>>(
    gains: &Gains<G>,
    q1: &[f64],
    x1: &[f64],
    q1d: &[f64],
    q1d_dot: &[f64],
    p1: &mut [f64],
    p2: &mut [f64],
) {
    let g = gains.as_ref::<[f64]>();
    let joints = p1.iter_mut().zip(q1).zip(q1d).zip(q1d_dot);
    for ((((p, q), qd), qd_dot), (lambda1, l1)) in joints.zip(g.lambda1.iter().zip(g.l1)) {
        let e1 = q - qd;
        let r1_hat = lambda1 * e1 - qd_dot;
        *p = r1_hat - l1 * e1;
    }
    for ((p, x), l2) in p2.iter_mut().zip(x1).zip(g.l2) {
        *p = -l2 * x;
    }
}

/// The link-velocity observer's estimate (eq 10): `r̂1 = p1 + l1 (q1 − q1d)`.
pub fn r1_hat<G: AsRef<[f64]>>(
    gains: &Gains<G>,
    q1: &[f64],
    q1d: &[f64],
    p1: &[f64],
    r1_hat: &mut [f64],
) {
    let l1 = gains.l1.as_ref();
    for ((((r, p), q), qd), l1) in r1_hat.iter_mut().zip(p1).zip(q1).zip(q1d).zip(l1) {
        *r = p + l1 * (q - qd);
    }
}

/// The actuator-velocity observer's estimate (eq 23): `x̂2 = p2 + l2 x1`.
pub fn x2_hat<G: AsRef<[f64]>>(gains: &Gains<G>, x1: &[f64], p2: &[f64], x2_hat: &mut [f64]) {
    let l2 = gains.l2.as_ref();
    for (((v, p), x), l2) in x2_hat.iter_mut().zip(p2).zip(x1).zip(l2) {
        *v = p + l2 * x;
    }
}

/// The longest time step a controller accepts, s:
/// `1 / max_i max(l1_i, l2_i + B_i/J_i)`. p1's own dynamics are
/// `ṗ1 = −l1 p1 + …` (eq 11 with r̂1 = p1 + l1 e1) and p2's
/// `ṗ2 = −(l2 + J⁻¹B) p2 + …` (eq 24 with x̂2 = p2 + l2 x1), so a forward
/// Euler step multiplies their own mode by `1 − dt·l`: beyond this dt the
/// factor turns negative (the estimate overshoots every step) and at twice
/// it the observer diverges whatever the arm does. 0 when no rate is
/// positive; NaN gains give NaN.
pub fn max_dt<G: AsRef<[f64]>>(
    gains: &Gains<G>,
    actuator_inertia: &[f64],
    actuator_damping: &[f64],
) -> f64 {
    let g = gains.as_ref::<[f64]>();
    let mut fastest = 0.0f64;
    let joints =
        g.l1.iter()
            .zip(g.l2)
            .zip(actuator_inertia.iter().zip(actuator_damping));
    for ((l1, l2), (j, b)) in joints {
        for rate in [*l1, l2 + b / j] {
            if rate.is_nan() {
                return f64::NAN;
            }
            fastest = fastest.max(rate);
        }
    }
    if fastest > 0.0 { 1.0 / fastest } else { 0.0 }
}

/// `u` clamped to `[−limit, limit]` (a NaN stays NaN).
fn clamp(u: f64, limit: f64) -> f64 {
    if u > limit {
        limit
    } else if u < -limit {
        -limit
    } else {
        u
    }
}

/// Clamps `u` to `[−limit_i, limit_i]` per joint in place (unchanged
/// without limits; a NaN stays NaN). True when some joint was clipped.
pub fn saturate(u: &mut [f64], limits: Option<&[f64]>) -> bool {
    let mut clipped = false;
    for (x, l) in u.iter_mut().zip(limits.unwrap_or(&[])) {
        let applied = clamp(*x, *l);
        if applied != *x && !x.is_nan() {
            *x = applied;
            clipped = true;
        }
    }
    clipped
}

/// Applies the torque limits to the law's outputs: `u` is clamped per joint
/// and, on a clipped joint, ṗ2 is moved as `feed` says (eq 24 is linear in
/// u through J⁻¹u, with `J` the controller's `actuator_inertia`):
///
/// - [`ObserverTorque::Applied`]: `ṗ2 += J⁻¹(u_applied − u) − v`;
/// - [`ObserverTorque::AppliedKeepingV`]: `ṗ2 += J⁻¹(u_applied − u)`;
/// - [`ObserverTorque::Commanded`]: ṗ2 unchanged.
///
/// True when some joint was clipped.
pub fn limit_torque<V: AsRef<[f64]> + AsMut<[f64]>>(
    out: &mut ControlOutput<V>,
    limits: Option<&[f64]>,
    actuator_inertia: &[f64],
    feed: ObserverTorque,
) -> bool {
    let Some(lim) = limits else {
        return false;
    };
    let ControlOutput { u, p2_dot, v, .. } = out;
    let mut clipped = false;
    let joints = u
        .as_mut()
        .iter_mut()
        .zip(p2_dot.as_mut())
        .zip(v.as_ref())
        .zip(lim.iter().zip(actuator_inertia));
    for (((u, p2_dot), v), (lim, j)) in joints {
        let commanded = *u;
        let applied = clamp(commanded, *lim);
        if applied == commanded || commanded.is_nan() {
            continue;
        }
        clipped = true;
        match feed {
            ObserverTorque::Applied => *p2_dot += (applied - commanded) / j - v,
            ObserverTorque::AppliedKeepingV => *p2_dot += (applied - commanded) / j,
            ObserverTorque::Commanded => {}
        }
        *u = applied;
    }
    clipped
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Checks what a step or a start reads: q1 and x1 finite
/// ([`StepError::NonFiniteMeasurement`]), then the reference q1d … q1d⁽⁴⁾
/// ([`StepError::NonFiniteReference`]). The observer states are not read.
pub fn check_inputs<X: AsRef<[f64]>>(x: &LawInputs<X>) -> Result<(), StepError> {
    if !all_finite(x.q1.as_ref()) || !all_finite(x.x1.as_ref()) {
        return Err(StepError::NonFiniteMeasurement);
    }
    let reference = [&x.q1d, &x.q1d_dot, &x.q1d_ddot, &x.q1d_d3, &x.q1d_d4];
    if !reference.iter().all(|r| all_finite(r.as_ref())) {
        return Err(StepError::NonFiniteReference);
    }
    Ok(())
}

/// Checks a step's period against its bound and its torque limits:
/// [`StepError::BadTimeStep`], [`StepError::TimeStepTooLarge`] (also for a
/// NaN bound), then [`StepError::BadTorqueLimit`].
pub fn check_step(dt: f64, max_dt: Option<f64>, limits: Option<&[f64]>) -> Result<(), StepError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(StepError::BadTimeStep);
    }
    if let Some(max_dt) = max_dt
        && (dt > max_dt || max_dt.is_nan())
    {
        return Err(StepError::TimeStepTooLarge);
    }
    if let Some(lim) = limits
        && !lim.iter().all(|l| l.is_finite() && *l > 0.0)
    {
        return Err(StepError::BadTorqueLimit);
    }
    Ok(())
}

/// The fixed parts of a [`step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSettings<'a> {
    /// The step, s.
    pub dt: f64,
    /// The longest step accepted ([`max_dt`]); `None` accepts any.
    pub max_dt: Option<f64>,
    /// Per-joint torque limits (|u_i| ≤ limit_i), if any.
    pub torque_limits: Option<&'a [f64]>,
    /// J of the controller's model (the diagonal), for the correction of
    /// ṗ2 under a limit.
    pub actuator_inertia: &'a [f64],
    /// What drives the actuator observer on a clipped joint.
    pub observer_torque: ObserverTorque,
}

/// One sampled-data step: checks `dt`, the limits and the inputs `x`,
/// evaluates `law(x)`, applies the torque limits ([`limit_torque`]), then
/// advances the observer states over `dt` by forward Euler,
/// `p1 ← p1 + dt ṗ1`, `p2 ← p2 + dt ṗ2`, with the applied torque held
/// (zero-order hold). On error `p1` and `p2` are unchanged.
///
/// `x.p1`, `x.p2` are what the law reads and should equal `p1`, `p2`.
///
/// # Errors
/// In this order: [`StepError::BadTimeStep`], [`StepError::TimeStepTooLarge`]
/// (also for a NaN `max_dt`), [`StepError::BadTorqueLimit`], then
/// [`check_inputs`]'s, then [`StepError::NonFiniteOutput`] when u, ṗ1 or ṗ2
/// (after the limit's correction) is not finite.
pub fn step<X, V, L>(
    s: &StepSettings<'_>,
    x: &LawInputs<X>,
    p1: &mut [f64],
    p2: &mut [f64],
    law: L,
) -> Result<Stepped<V>, StepError>
where
    X: AsRef<[f64]>,
    V: AsRef<[f64]> + AsMut<[f64]>,
    L: FnOnce(&LawInputs<X>) -> ControlOutput<V>,
{
    let dt = s.dt;
    check_step(dt, s.max_dt, s.torque_limits)?;
    check_inputs(x)?;
    let mut out = law(x);
    if !all_finite(out.u.as_ref())
        || !all_finite(out.p1_dot.as_ref())
        || !all_finite(out.p2_dot.as_ref())
    {
        return Err(StepError::NonFiniteOutput);
    }
    let clipped = limit_torque(
        &mut out,
        s.torque_limits,
        s.actuator_inertia,
        s.observer_torque,
    );
    if clipped && !all_finite(out.p2_dot.as_ref()) {
        return Err(StepError::NonFiniteOutput);
    }
    euler(p1, dt, out.p1_dot.as_ref());
    euler(p2, dt, out.p2_dot.as_ref());
    Ok(Stepped {
        output: out,
        clipped,
    })
}

/// One forward-Euler step of an observer state: `p ← p + dt ṗ`.
pub fn euler(p: &mut [f64], dt: f64, p_dot: &[f64]) {
    for (p, d) in p.iter_mut().zip(p_dot) {
        *p += dt * d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per-joint gains, different on each joint.
    const G: Gains<[f64; 2]> = Gains {
        lambda1: [2.0, 3.0],
        kd: [3.0, 1.0],
        l1: [5.0, 6.0],
        k1: [7.0, 2.0],
        k2: [11.0, 4.0],
        l2: [13.0, 12.0],
    };

    fn inputs() -> LawInputs<[f64; 2]> {
        LawInputs {
            q1: [0.5, -0.25],
            x1: [0.75, 0.125],
            p1: [1.0, 2.0],
            p2: [-3.0, 4.0],
            q1d: [0.25, 0.5],
            q1d_dot: [1.0, -1.0],
            q1d_ddot: [0.0; 2],
            q1d_d3: [0.0; 2],
            q1d_d4: [0.0; 2],
        }
    }

    /// u = (100, −100), ṗ1 = (1, 2), ṗ2 = (3, 4), v = (0.5, 0.25).
    fn law(_: &LawInputs<[f64; 2]>) -> ControlOutput<[f64; 2]> {
        ControlOutput {
            u: [100.0, -100.0],
            p1_dot: [1.0, 2.0],
            p2_dot: [3.0, 4.0],
            v: [0.5, 0.25],
        }
    }

    fn settings(limits: Option<&[f64]>) -> StepSettings<'_> {
        StepSettings {
            dt: 0.01,
            max_dt: Some(0.05),
            torque_limits: limits,
            actuator_inertia: &[2.0, 4.0],
            observer_torque: ObserverTorque::Applied,
        }
    }

    #[test]
    fn saturation_clamps_and_says_so() {
        let mut u = [3.0, -7.0, 1.0, f64::NAN];
        assert!(saturate(&mut u, Some(&[2.0, 5.0, 1.0, 1.0])));
        assert_eq!(u[..3], [2.0, -5.0, 1.0]);
        assert!(u[3].is_nan());
        let mut u = [3.0];
        assert!(!saturate(&mut u, None));
        assert_eq!(u, [3.0]);
    }

    #[test]
    fn a_clipped_joint_moves_p2_dot_as_fed() {
        let at = |feed| {
            let mut out = law(&inputs());
            let clipped = limit_torque(&mut out, Some(&[40.0, 200.0]), &[2.0, 4.0], feed);
            assert!(clipped);
            assert_eq!(out.u, [40.0, -100.0], "joint 1 clipped, joint 2 free");
            out.p2_dot
        };
        // J⁻¹(u_applied − u) = (40 − 100) / 2 = −30 on joint 1; v = 0.5.
        assert_eq!(at(ObserverTorque::Applied), [3.0 - 30.0 - 0.5, 4.0]);
        assert_eq!(at(ObserverTorque::AppliedKeepingV), [3.0 - 30.0, 4.0]);
        assert_eq!(at(ObserverTorque::Commanded), [3.0, 4.0]);
        let mut out = law(&inputs());
        assert!(!limit_torque(
            &mut out,
            None,
            &[2.0, 4.0],
            ObserverTorque::Applied
        ));
        assert_eq!(out, law(&inputs()));
    }

    #[test]
    fn a_step_is_forward_euler_on_the_limited_outputs() {
        let x = inputs();
        let (mut p1, mut p2) = (x.p1, x.p2);
        let s = step(&settings(Some(&[40.0, 200.0])), &x, &mut p1, &mut p2, law).unwrap();
        assert!(s.clipped);
        assert_eq!(s.output.u, [40.0, -100.0]);
        assert_eq!(p1, [1.0 + 0.01 * 1.0, 2.0 + 0.01 * 2.0]);
        assert_eq!(p2, [-3.0 + 0.01 * (3.0 - 30.0 - 0.5), 4.0 + 0.01 * 4.0]);
    }

    #[test]
    fn a_refused_step_says_why_and_changes_nothing() {
        let x = inputs();
        let mut p = (x.p1, x.p2);
        let mut run = |s: &StepSettings<'_>, x: &LawInputs<[f64; 2]>| {
            step(s, x, &mut p.0, &mut p.1, law).map(|s| s.clipped)
        };
        let ok = settings(None);
        for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let s = StepSettings { dt, ..ok };
            assert_eq!(run(&s, &x), Err(StepError::BadTimeStep));
        }
        let long = StepSettings { dt: 0.06, ..ok };
        assert_eq!(run(&long, &x), Err(StepError::TimeStepTooLarge));
        let nan_bound = StepSettings {
            max_dt: Some(f64::NAN),
            ..ok
        };
        assert_eq!(run(&nan_bound, &x), Err(StepError::TimeStepTooLarge));
        let bad_limit = StepSettings {
            torque_limits: Some(&[1.0, 0.0]),
            ..ok
        };
        assert_eq!(run(&bad_limit, &x), Err(StepError::BadTorqueLimit));
        let mut bad = x;
        bad.x1[1] = f64::NAN;
        assert_eq!(run(&ok, &bad), Err(StepError::NonFiniteMeasurement));
        let mut bad = x;
        bad.q1d_d4[0] = f64::INFINITY;
        assert_eq!(run(&ok, &bad), Err(StepError::NonFiniteReference));
        assert_eq!(p, (x.p1, x.p2));
        let nan_law = |_: &LawInputs<[f64; 2]>| ControlOutput {
            p1_dot: [f64::NAN, 0.0],
            ..law(&x)
        };
        assert_eq!(
            step(&ok, &x, &mut p.0, &mut p.1, nan_law),
            Err(StepError::NonFiniteOutput)
        );
        assert_eq!(p, (x.p1, x.p2));
        // Without a bound any dt is stepped.
        let unbounded = StepSettings {
            max_dt: None,
            ..long
        };
        let stepped = step(&unbounded, &x, &mut p.0, &mut p.1, law).map(|s| s.clipped);
        assert_eq!(stepped, Ok(false));
    }

    #[test]
    fn the_start_assumes_rest_and_the_estimates_invert_it() {
        let x = inputs();
        let (mut p1, mut p2) = ([0.0; 2], [0.0; 2]);
        observer_start(&G, &x.q1, &x.x1, &x.q1d, &x.q1d_dot, &mut p1, &mut p2);
        let (mut r1, mut x2) = ([0.0; 2], [0.0; 2]);
        r1_hat(&G, &x.q1, &x.q1d, &p1, &mut r1);
        x2_hat(&G, &x.x1, &p2, &mut x2);
        for i in 0..2 {
            let e1 = x.q1[i] - x.q1d[i];
            // q̂̇1 = r̂1 + q̇1d − λ1 e1 = 0 and x̂2 = 0: at rest.
            assert!((r1[i] + x.q1d_dot[i] - G.lambda1[i] * e1).abs() < 1e-15);
            assert_eq!(x2[i], 0.0);
        }
        let (mut q1, mut q2) = ([0.0; 2], [0.0; 2]);
        p1_for(&G, &x.q1, &x.q1d, &r1, &mut q1);
        p2_for(&G, &x.x1, &x2, &mut q2);
        assert_eq!((q1, q2), (p1, p2));
        // The observers' Euler bound: 1 / max_i max(l1_i, l2_i + B_i/J_i):
        // joint 0 max(5, 13 + 3), joint 1 max(6, 12 + 1).
        assert_eq!(max_dt(&G, &[2.0, 4.0], &[6.0, 4.0]), 1.0 / 16.0);
        let nan = Gains {
            l2: [13.0, f64::NAN],
            ..G
        };
        assert!(max_dt(&nan, &[2.0, 4.0], &[6.0, 4.0]).is_nan());
    }
}
