//! Is a trajectory feasible before the arm moves? The torque the motors
//! must give to follow a reference exactly (the flexible-joint inverse
//! dynamics of eqs 1–2, [`inverse`]) and the positions it passes through,
//! against the model's limits; and, when the torque is too high, how much
//! slower the same path would have to run (`fj check --trajectory`).
//!
//! # The grid
//! The reference is evaluated at every control period `1 / rate` from the
//! first waypoint (`t_0 + k / rate`), at the last waypoint and at every
//! waypoint between (a merged, sorted grid). The degree-9 segments may
//! overshoot between waypoints; the grid sees that to within one period.
//!
//! # The slow-down factor
//! Running the path c times slower puts waypoint k at `t_0 + c (t_k − t_0)`
//! ([`WaypointReference::time_scaled`]): the path is the same, the
//! derivatives shrink (q̇ by c, q̈ by c², …), and the torque at a point of
//! the path tends to the gravity torque `g(q)` that holds the arm at rest
//! there as c grows. So:
//!
//! - a position limit the path crosses is crossed at any speed, and a
//!   gravity torque over a limit is over it at any speed: neither can be
//!   fixed by slowing down ([`Verdict::PositionLimit`], [`Verdict::Gravity`]);
//! - otherwise the factor is searched for: c = 2, 4, 8, … up to
//!   [`CheckOptions::max_factor`] (default [`MAX_FACTOR`] = 100) until the
//!   scaled trajectory is feasible, then bisection between the last
//!   infeasible and the first feasible c on a grid of [`FACTOR_STEP`]
//!   (0.001), each trial a new scaled reference on its own grid of control
//!   periods. The factor reported is feasible and `c − 0.001` is not.
//!
//! With motion limits (`[limits] velocity`, `acceleration`, `jerk`) the
//! path's limit ratio r ([`fjctrl::waypoints::WaypointSlices::limit_ratio`])
//! is exact under this scaling: the path keeps them from c = r on. So the
//! search's lower end is r when r > 1, and a path within its torque limits
//! but too fast for its motion limits gets the factor r (rounded up to
//! [`FACTOR_STEP`]) if its torque stays within them there.
//!
//! At one point of the path the torque is a polynomial in 1/c
//! (`u = g + a₁/c + a₂/c² + a₃/c³ + a₄/c⁴`, the odd terms from B and from
//! τ̇), so feasibility need not be monotone in c: the bisection finds a
//! boundary between an infeasible and a feasible factor, which for the
//! usual path (inertial torque dominating, a₂) is the smallest one.

pub mod inverse;
mod report;
#[cfg(test)]
mod tests;

pub use inverse::{InverseDynamics, InverseSample, JET_STEP, inverse_dynamics};

use crate::waypoints::WaypointReference;
use crate::{Plant, Sample};

/// The control rate whose period the grid uses unless told otherwise, Hz.
pub const DEFAULT_RATE_HZ: f64 = 1000.0;

/// The largest slow-down factor searched.
pub const MAX_FACTOR: f64 = 100.0;

/// The resolution of the slow-down factor.
pub const FACTOR_STEP: f64 = 1e-3;

/// The most grid times one evaluation of a trajectory may have (a 10 s
/// trajectory at 1 kHz slowed 100 times has 10⁶; each time costs five
/// evaluations of D, C and g, some 30 µs for the Panda in the test
/// profile); a search stops at the factor that would pass it.
pub const MAX_SAMPLES: usize = 5_000_000;

/// The limits a trajectory is checked against, one entry per joint in each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Limits {
    /// |u_i| ≤ torque_i, N·m (`[limits] torque`).
    pub torque: Option<Vec<f64>>,
    /// lower_i ≤ q_i ≤ upper_i, rad (`[limits] lower`, `upper`).
    pub position: Option<(Vec<f64>, Vec<f64>)>,
    /// |q̇_i|, |q̈_i|, |q_i⁽³⁾| bounds (`[limits] velocity`, `acceleration`,
    /// `jerk`).
    pub motion: Option<Vec<fjctrl::waypoints::JointLimits>>,
}

impl Limits {
    /// The limits of a model file (from its `[limits]` table or its URDF).
    pub fn of_model(m: &fjgen::model::Model) -> Limits {
        Limits {
            torque: m.torque_limits.clone(),
            position: m
                .limits
                .as_ref()
                .map(|l| (l.lower.clone(), l.upper.clone())),
            motion: m.motion_limits.as_ref().map(|l| {
                (0..l.velocity.len())
                    .map(|i| fjctrl::waypoints::JointLimits {
                        velocity: l.velocity[i],
                        acceleration: l.acceleration[i],
                        jerk: l.jerk[i],
                    })
                    .collect()
            }),
        }
    }
}

/// How the trajectory is checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckOptions {
    /// The control rate, Hz: the grid is every period `1 / rate_hz`.
    pub rate_hz: f64,
    /// The largest slow-down factor searched (≥ 1).
    pub max_factor: f64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            rate_hz: DEFAULT_RATE_HZ,
            max_factor: MAX_FACTOR,
        }
    }
}

/// Why a trajectory could not be checked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeasibilityError {
    /// The trajectory has another number of joints than the plant.
    #[error("the trajectory has {trajectory} joints, the model {model}")]
    Joints {
        /// The trajectory's joints.
        trajectory: usize,
        /// The model's.
        model: usize,
    },
    /// A limit has another number of entries than the plant has joints,
    /// or one that is not a number (a torque limit must be > 0, a lower
    /// position limit below its upper one).
    #[error("{what}: {found} entries, expected {expected} (one per joint), each a number {rule}")]
    Limit {
        /// `"torque limits"` or `"position limits"`.
        what: &'static str,
        /// Entries found.
        found: usize,
        /// The joints.
        expected: usize,
        /// What each entry must be.
        rule: &'static str,
    },
    /// The rate is not a finite number > 0, or the cap not ≥ 1.
    #[error("{0}")]
    Options(&'static str),
    /// The grid would have more than [`MAX_SAMPLES`] times.
    #[error(
        "checking {duration} s every 1/{rate_hz} s takes {samples} times, more than {max}: lower the rate",
        max = MAX_SAMPLES
    )]
    TooManySamples {
        /// The trajectory's duration, s.
        duration: f64,
        /// The rate, Hz.
        rate_hz: f64,
        /// Grid times it would take.
        samples: usize,
    },
    /// The plant gave a value that is not a number along the reference.
    #[error("the inverse dynamics of joint {} is not a finite number at t = {t} s", joint + 1)]
    NotFinite {
        /// Joint, 0-based.
        joint: usize,
        /// When, s.
        t: f64,
    },
}

/// The largest magnitude of a quantity over the grid, and where.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Peak {
    /// The value there (signed), in the quantity's unit.
    pub value: f64,
    /// When, s.
    pub t: f64,
}

impl Peak {
    fn add(&mut self, value: f64, t: f64) {
        if value.abs() > self.value.abs() {
            *self = Peak { value, t };
        }
    }
}

/// Where a joint leaves its position limits.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PositionViolation {
    /// The position furthest outside, rad.
    pub value: f64,
    /// When, s.
    pub t: f64,
    /// The limit it is beyond there (lower or upper), rad.
    pub limit: f64,
    /// The first and last grid time outside, s.
    pub span: (f64, f64),
}

/// What the check found for one joint at the trajectory's own times.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct JointCheck {
    /// The largest |u| (eq 2), N·m.
    pub torque: Peak,
    /// The joint's torque limit, if the model has one, N·m.
    pub torque_limit: Option<f64>,
    /// The worst |u| / limit and where (value: the ratio), if limited.
    pub torque_ratio: Option<Peak>,
    /// The first and last grid time the torque is over the limit, s.
    pub torque_over: Option<(f64, f64)>,
    /// The largest |g_i(q(t))|, the torque that holds the path at rest, N·m.
    pub gravity: Peak,
    /// The lowest and highest position, rad.
    pub position_range: (Peak, Peak),
    /// The joint's position limits (lower, upper), if the model has them.
    pub position_limits: Option<(f64, f64)>,
    /// Where the joint leaves them, if it does.
    pub position_violation: Option<PositionViolation>,
    /// The largest |q̇|, rad/s.
    pub velocity: Peak,
    /// The largest |q̈|, rad/s².
    pub acceleration: Peak,
}

/// Whether the trajectory can be run, and if not what would help.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    /// Within every limit the model gives.
    Feasible,
    /// Over a torque or motion limit; the path run `factor` times slower
    /// is within them (and `factor − FACTOR_STEP` times slower is not).
    SlowDown {
        /// The slow-down factor c (times × c from the first waypoint).
        factor: f64,
    },
    /// The path leaves a joint's position limits: no speed helps.
    PositionLimit {
        /// Joint, 0-based.
        joint: usize,
        /// Where it is furthest outside.
        violation: PositionViolation,
    },
    /// Holding the path at rest already takes more than a torque limit.
    Gravity {
        /// Joint, 0-based.
        joint: usize,
        /// When the path passes there, s.
        t: f64,
        /// The gravity torque, N·m.
        torque: f64,
        /// The joint's limit, N·m.
        limit: f64,
    },
    /// Still over its motion limits `cap` times slower (the search's cap):
    /// the path's motion-limit ratio is above it.
    MotionBeyondCap {
        /// The largest factor the search may try.
        cap: f64,
        /// The path's motion-limit ratio.
        ratio: f64,
    },
    /// Still over a torque limit `cap` times slower (the search's cap).
    BeyondCap {
        /// The largest factor tried.
        cap: f64,
        /// Joint over its limit there, 0-based.
        joint: usize,
        /// When (in the scaled trajectory's time), s.
        t: f64,
        /// The torque, N·m.
        torque: f64,
    },
}

impl Verdict {
    /// True for [`Verdict::Feasible`].
    pub fn is_feasible(&self) -> bool {
        matches!(self, Verdict::Feasible)
    }
}

/// `fj check --trajectory`'s result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrajectoryCheck {
    /// One name per joint, for the report (`joint 1`, … unless set).
    pub names: Vec<String>,
    /// Waypoints.
    pub waypoints: usize,
    /// The first and last waypoint's times, s.
    pub span: (f64, f64),
    /// The grid's rate, Hz.
    pub rate_hz: f64,
    /// Grid times evaluated at the trajectory's own times.
    pub samples: usize,
    /// Per joint, at the trajectory's own times.
    pub joints: Vec<JointCheck>,
    /// Scaled trajectories evaluated by the slow-down search.
    pub trials: usize,
    /// The path's motion-limit ratio (module docs), when the model has
    /// motion limits: above 1, it is that many times too fast for them.
    pub motion_ratio: Option<f64>,
    /// The answer.
    pub verdict: Verdict,
}

impl TrajectoryCheck {
    /// The report with these joint names (one per joint; others keep
    /// `joint i`).
    pub fn with_names(mut self, names: &[String]) -> TrajectoryCheck {
        for (n, given) in self.names.iter_mut().zip(names) {
            n.clone_from(given);
        }
        self
    }
}

/// The first grid time, over a torque limit: joint, time, torque.
type Over = (usize, f64, f64);

/// Checks `limits` against their expected shape for `n` joints.
fn validate(n: usize, limits: &Limits, options: &CheckOptions) -> Result<(), FeasibilityError> {
    if !(options.rate_hz.is_finite() && options.rate_hz > 0.0) {
        return Err(FeasibilityError::Options(
            "the rate must be a finite number of Hz > 0",
        ));
    }
    if !(options.max_factor.is_finite() && options.max_factor >= 1.0) {
        return Err(FeasibilityError::Options(
            "the largest slow-down factor must be a finite number ≥ 1",
        ));
    }
    if let Some(t) = &limits.torque
        && (t.len() != n || !t.iter().all(|x| x.is_finite() && *x > 0.0))
    {
        return Err(FeasibilityError::Limit {
            what: "torque limits",
            found: t.len(),
            expected: n,
            rule: "> 0",
        });
    }
    if let Some((lo, hi)) = &limits.position
        && (lo.len() != n
            || hi.len() != n
            || !lo
                .iter()
                .zip(hi)
                .all(|(l, h)| !l.is_nan() && !h.is_nan() && l < h))
    {
        return Err(FeasibilityError::Limit {
            what: "position limits",
            found: lo.len().min(hi.len()),
            expected: n,
            rule: "with lower < upper",
        });
    }
    if let Some(m) = &limits.motion
        && (m.len() != n || m.iter().enumerate().any(|(j, l)| l.validate(j).is_err()))
    {
        return Err(FeasibilityError::Limit {
            what: "motion limits",
            found: m.len(),
            expected: n,
            rule: "> 0",
        });
    }
    Ok(())
}

/// The grid of `w`: every `1 / rate_hz` from its first waypoint, its last
/// waypoint and every waypoint, in increasing order, without repeats.
fn grid(w: &WaypointReference, rate_hz: f64) -> Result<Vec<f64>, FeasibilityError> {
    let times = w.times();
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let steps = ((t1 - t0) * rate_hz).floor();
    let samples = steps + 1.0 + times.len() as f64;
    if !(samples.is_finite() && samples <= MAX_SAMPLES as f64) {
        return Err(FeasibilityError::TooManySamples {
            duration: t1 - t0,
            rate_hz,
            samples: if samples.is_finite() {
                samples as usize
            } else {
                usize::MAX
            },
        });
    }
    let mut out = Vec::with_capacity(samples as usize);
    let mut knots = times.iter().copied().peekable();
    for k in 0..=(steps as usize) {
        let t = t0 + k as f64 / rate_hz;
        while let Some(&tk) = knots.peek()
            && tk <= t
        {
            out.push(tk);
            knots.next();
        }
        out.push(t);
    }
    out.extend(knots);
    // A knot on a grid time (t_0 itself, or times in whole periods)
    // appears twice; once is enough.
    out.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
    Ok(out)
}

/// One pass over the grid of `w`. With `stop` it returns at the first
/// torque over a limit (the per-joint figures are then partial).
fn scan(
    inv: &mut InverseDynamics<'_>,
    w: &WaypointReference,
    limits: &Limits,
    rate_hz: f64,
    stop: bool,
) -> Result<(Vec<JointCheck>, usize, Option<Over>), FeasibilityError> {
    let n = inv.n();
    let times = grid(w, rate_hz)?;
    let slices = w.slices().ok_or(FeasibilityError::Joints {
        trajectory: w.joints(),
        model: n,
    })?;
    let mut joints: Vec<JointCheck> = (0..n)
        .map(|j| JointCheck {
            torque_limit: limits.torque.as_ref().map(|t| t[j]),
            position_limits: limits.position.as_ref().map(|(l, h)| (l[j], h[j])),
            position_range: (
                Peak {
                    value: f64::INFINITY,
                    t: 0.0,
                },
                Peak {
                    value: f64::NEG_INFINITY,
                    t: 0.0,
                },
            ),
            ..JointCheck::default()
        })
        .collect();
    let mut r = Sample::default().map(|_: Vec<f64>| vec![0.0; n]);
    let mut out = InverseSample::zeros(n);
    let mut g = vec![0.0; n];
    let mut first_over = None;
    for &t in &times {
        for j in 0..n {
            r.set_joint(
                j,
                fjcore::ReferenceSample::from_array(slices.sample_joint(t, j)),
            );
        }
        inv.eval(&r, &mut out);
        if !stop {
            inv.gravity(&r.q1d, &mut g);
        }
        for (j, jc) in joints.iter_mut().enumerate() {
            let u = out.u[j];
            if !u.is_finite() || (!stop && !g[j].is_finite()) {
                return Err(FeasibilityError::NotFinite { joint: j, t });
            }
            jc.torque.add(u, t);
            if let Some(limit) = jc.torque_limit {
                let ratio = u.abs() / limit;
                jc.torque_ratio.get_or_insert_default().add(ratio, t);
                if ratio > 1.0 {
                    first_over.get_or_insert((j, t, u));
                    let span = jc.torque_over.get_or_insert((t, t));
                    span.1 = t;
                }
            }
            if stop {
                continue;
            }
            let q = r.q1d[j];
            jc.gravity.add(g[j], t);
            jc.velocity.add(r.q1d_dot[j], t);
            jc.acceleration.add(r.q1d_ddot[j], t);
            if q < jc.position_range.0.value {
                jc.position_range.0 = Peak { value: q, t };
            }
            if q > jc.position_range.1.value {
                jc.position_range.1 = Peak { value: q, t };
            }
            if let Some((lo, hi)) = jc.position_limits {
                let (excess, limit) = if q < lo { (lo - q, lo) } else { (q - hi, hi) };
                if excess > 0.0 {
                    let worse = jc
                        .position_violation
                        .is_none_or(|v| excess > (v.value - v.limit).abs());
                    let span = jc.position_violation.map_or((t, t), |v| (v.span.0, t));
                    if worse {
                        jc.position_violation = Some(PositionViolation {
                            value: q,
                            t,
                            limit,
                            span,
                        });
                    } else if let Some(v) = jc.position_violation.as_mut() {
                        v.span = span;
                    }
                }
            }
        }
        if stop && first_over.is_some() {
            break;
        }
    }
    Ok((joints, times.len(), first_over))
}

/// Checks the trajectory `w` on `plant` against `limits` and, when it is
/// over a torque limit, searches the slow-down factor (module docs).
///
/// # Errors
/// `w` or `limits` do not fit the plant, the options are out of range,
/// the grid is too long ([`MAX_SAMPLES`]), or the plant gives a value that
/// is not finite on the way.
pub fn check_trajectory(
    plant: &dyn Plant,
    w: &WaypointReference,
    limits: &Limits,
    options: &CheckOptions,
) -> Result<TrajectoryCheck, FeasibilityError> {
    let n = plant.n();
    if w.joints() != n {
        return Err(FeasibilityError::Joints {
            trajectory: w.joints(),
            model: n,
        });
    }
    validate(n, limits, options)?;
    let mut inv = InverseDynamics::new(plant);
    let (joints, samples, over) = scan(&mut inv, w, limits, options.rate_hz, false)?;
    let times = w.times();
    let mut check = TrajectoryCheck {
        names: (1..=n).map(|j| format!("joint {j}")).collect(),
        waypoints: times.len(),
        span: (times[0], times[times.len() - 1]),
        rate_hz: options.rate_hz,
        samples,
        joints,
        trials: 0,
        motion_ratio: limits
            .motion
            .as_ref()
            .and_then(|m| Some(w.slices()?.limit_ratio(m))),
        verdict: Verdict::Feasible,
    };
    (check.verdict, check.trials) = verdict(&mut inv, w, limits, options, &check, over)?;
    Ok(check)
}

/// The verdict of a trajectory whose own pass found `check` and the first
/// torque over a limit `over`; searches the factor when one can help.
/// Returns the verdict and the scaled trajectories evaluated.
fn verdict(
    inv: &mut InverseDynamics<'_>,
    w: &WaypointReference,
    limits: &Limits,
    options: &CheckOptions,
    check: &TrajectoryCheck,
    over: Option<Over>,
) -> Result<(Verdict, usize), FeasibilityError> {
    // The worst position excursion over all joints, then the worst
    // gravity torque: both are the same at any speed.
    let position = check
        .joints
        .iter()
        .enumerate()
        .filter_map(|(j, jc)| jc.position_violation.map(|v| (j, v)))
        .max_by(|a, b| {
            let e = |v: &PositionViolation| (v.value - v.limit).abs();
            e(&a.1).total_cmp(&e(&b.1))
        });
    if let Some((joint, violation)) = position {
        return Ok((Verdict::PositionLimit { joint, violation }, 0));
    }
    let motion = check.motion_ratio.filter(|r| *r > 1.0);
    if over.is_none() && motion.is_none() {
        return Ok((Verdict::Feasible, 0));
    }
    let gravity = check
        .joints
        .iter()
        .enumerate()
        .filter_map(|(j, jc)| jc.torque_limit.map(|l| (j, jc.gravity, l)))
        .filter(|(_, g, l)| g.value.abs() > *l)
        .max_by(|a, b| (a.1.value.abs() / a.2).total_cmp(&(b.1.value.abs() / b.2)));
    if let Some((joint, g, limit)) = gravity {
        let verdict = Verdict::Gravity {
            joint,
            t: g.t,
            torque: g.value,
            limit,
        };
        return Ok((verdict, 0));
    }
    search(
        inv,
        w,
        limits,
        options,
        check.samples,
        over,
        motion.unwrap_or(1.0),
    )
}

/// The slow-down search (module docs): factors in units of
/// [`FACTOR_STEP`]; the trajectory's own (factor 1) is over a torque limit
/// at `over`, if anywhere, and any factor below `motion` (≥ 1) over a
/// motion limit. Returns the verdict and the scaled trajectories
/// evaluated.
fn search(
    inv: &mut InverseDynamics<'_>,
    w: &WaypointReference,
    limits: &Limits,
    options: &CheckOptions,
    samples: usize,
    over: Option<Over>,
    motion: f64,
) -> Result<(Verdict, usize), FeasibilityError> {
    let unit = (1.0 / FACTOR_STEP).round() as u64;
    // Below the motion ratio every factor is infeasible: the search's
    // infeasible end starts just below it (factor 1 when it is 1).
    let slowest_too_fast = ((motion * unit as f64).ceil() as u64)
        .saturating_sub(1)
        .max(unit);
    let first = if motion > 1.0 {
        slowest_too_fast + 1
    } else {
        2 * unit
    };
    // The cap, and no further than MAX_SAMPLES grid times.
    let by_samples = MAX_SAMPLES as f64 / samples.max(1) as f64;
    let cap = ((options.max_factor.min(by_samples) * unit as f64).floor() as u64).max(unit);
    let mut trials = 0;
    let mut trial = |steps: u64| -> Result<Option<Over>, FeasibilityError> {
        trials += 1;
        let scaled = w
            .time_scaled(steps as f64 / unit as f64)
            .map_err(|_| FeasibilityError::Options("the slow-down factor made times collide"))?;
        Ok(scan(inv, &scaled, limits, options.rate_hz, true)?.2)
    };
    // Doubling until feasible: lo is over a limit, hi is not.
    let (mut lo, mut last) = (slowest_too_fast, over);
    let mut next = first.min(cap);
    let mut hi = loop {
        if next <= lo {
            let cap = lo as f64 / unit as f64;
            let verdict = match last {
                Some((joint, t, torque)) => Verdict::BeyondCap {
                    cap,
                    joint,
                    t,
                    torque,
                },
                None => Verdict::MotionBeyondCap { cap, ratio: motion },
            };
            return Ok((verdict, trials));
        }
        match trial(next)? {
            None => break next,
            Some(o) => (lo, last) = (next, Some(o)),
        }
        next = (lo * 2).min(cap);
    };
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if trial(mid)?.is_none() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let factor = hi as f64 / unit as f64;
    Ok((Verdict::SlowDown { factor }, trials))
}
