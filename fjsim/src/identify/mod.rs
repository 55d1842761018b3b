//! `fj identify`: a drive's K, J, B, friction and delay from a logged run
//! (link and motor encoder readings and the torque sent, one row per
//! control period), for the plant of eqs 1–2 with the drive of
//! `fjcore::Drive`:
//!
//! ```text
//! motor (eq 2):  J ẍ1 + B ẋ1 + Fc·tanh(ẋ1 / v) + K (x1 − q1) = u(t − τ)
//! link  (eq 1):  D(q1) q̈1 + C(q1, q̇1) q̇1 + g(q1) = K (x1 − q1) − Fl(q̇1)
//! ```
//!
//! Each joint's motor equation is linear in (J, B, Fc, K) and is solved by
//! least squares for every delay τ of a grid; the delay is the one of the
//! smallest residual over all joints together (the profile likelihood
//! with one noise variance per joint, `Σ_i log RSS_i(τ)`), each joint's own
//! best delay reported beside it. The link equation, with the model's D,
//! C and g, gives a second K per joint (with the link's viscous and
//! Coulomb friction), independent of J and B: the two K agree when the
//! model's D and g are right. Derivatives and filtering: [`filter`]. The
//! regression rows are decimated to one per 3σ of the smoother, so
//! neighbouring rows' residuals are nearly uncorrelated and the standard errors
//! (`σ² (XᵀX)⁻¹`) are not flattered by the filter's correlation.

pub mod data;
pub mod filter;
pub mod regress;
#[cfg(feature = "tune")]
pub mod write;

mod report;

pub use data::{DataError, RunData, parse_csv};
pub use report::{DEFLECTION_NOISE, LOOSE};

use crate::Plant;
use filter::{
    centred_dot, convolve, first_difference, gaussian, held_torque_weights, reading_noise,
    second_difference, smooth,
};
use regress::Design;

/// How [`identify`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// The Gaussian smoother's standard deviation, s (`None`:
    /// [`DEFAULT_SIGMA`]).
    pub sigma: Option<f64>,
    /// The largest actuation delay tried, control periods.
    pub max_delay: f64,
    /// The delay grid's step, control periods (default 1: whole periods,
    /// as a digital drive's delay is whole bus cycles; a finer grid fits
    /// a fraction, which on noisy closed-loop data is biased: docs/identify.md).
    pub delay_step: f64,
    /// The Coulomb terms' regularisation, rad/s (the model's
    /// `friction_velocity`).
    pub friction_velocity: f64,
    /// The torque limits the drive clips at, to flag saturated rows.
    pub torque_limits: Option<Vec<f64>>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            sigma: None,
            max_delay: 5.0,
            delay_step: 1.0,
            friction_velocity: fjcore::DEFAULT_FRICTION_VELOCITY,
            torque_limits: None,
        }
    }
}

/// One estimate and its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error (infinite: the data does not determine it).
    pub std_error: f64,
}

impl Estimate {
    fn of(fit: &regress::Fit, j: usize, sign: f64) -> Estimate {
        Estimate {
            value: sign * fit.beta.get(j).copied().unwrap_or(f64::NAN),
            std_error: fit.std_error.get(j).copied().unwrap_or(f64::INFINITY),
        }
    }

    /// The standard error over |value| (infinite at 0).
    pub fn relative_error(&self) -> f64 {
        self.std_error / self.value.abs()
    }
}

/// What one joint's data gives.
#[derive(Clone, Debug, PartialEq)]
pub struct JointIdentification {
    /// K from the motor equation, N·m/rad (the one written).
    pub stiffness: Estimate,
    /// K from the link equation with the model's D, C, g, N·m/rad.
    pub stiffness_link: Estimate,
    /// J, kg·m².
    pub actuator_inertia: Estimate,
    /// B (the motor's viscous friction), N·m·s/rad.
    pub actuator_damping: Estimate,
    /// The motor's Coulomb friction, N·m.
    pub motor_coulomb: Estimate,
    /// The link's Coulomb friction, N·m.
    pub link_coulomb: Estimate,
    /// The link's viscous friction, N·m·s/rad.
    pub link_viscous: Estimate,
    /// The delay this joint's motor equation alone fits best, periods.
    pub delay: f64,
    /// Its standard error from the curvature of the profile likelihood
    /// `(rows / 2) log RSS(τ)` at the best delay, periods (infinite at the
    /// grid's ends or where the curve is flat).
    pub delay_std_error: f64,
    /// The motor equation's RMS residual at the common delay, and the RMS
    /// (filtered) torque it explains, N·m.
    pub motor_residual: (f64, f64),
    /// The link equation's RMS residual and RMS link torque, N·m.
    pub link_residual: (f64, f64),
    /// The motor and link designs' condition numbers (columns scaled).
    pub condition: (f64, f64),
    /// The white noise on the link and motor readings, rad (from their
    /// fourth differences).
    pub reading_noise: (f64, f64),
    /// The filtered deflection column's noise over its mean square: the
    /// fraction by which the plain least squares would shrink K, taken
    /// out by the bias compensation ([`regress::Design::fit_compensated`]).
    pub deflection_noise: f64,
    /// What the data could not separate or where it is doubtful.
    pub notes: Vec<String>,
}

/// The result of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// The control rate of the log, Hz (1 / the median step).
    pub rate_hz: f64,
    /// Samples in the log.
    pub samples: usize,
    /// Regression rows used per joint (after the ends and decimation).
    pub rows: usize,
    /// The smoother's standard deviation, samples.
    pub sigma: f64,
    /// Its half window (⌈4σ⌉), samples.
    pub half_window: usize,
    /// The actuation delay of the smallest residual over all joints,
    /// control periods.
    pub delay: f64,
    /// Its standard error (as [`JointIdentification::delay_std_error`],
    /// over all joints' likelihood), periods.
    pub delay_std_error: f64,
    /// Each delay tried and its `Σ_i log RSS_i` (the curve the delay
    /// minimises).
    pub delay_curve: Vec<(f64, f64)>,
    /// Per joint.
    pub joints: Vec<JointIdentification>,
}

/// Why a run cannot be identified.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// The data has another number of joints than the model.
    #[error("the data has {data} joints, the model {model}")]
    Joints {
        /// Joints in the data.
        data: usize,
        /// Joints of the model.
        model: usize,
    },
    /// A joint that does not move.
    #[error(
        "column {column}: no motion (it spans {range:.3e} rad over lines {first}–{last}): \
         K, J, B and friction need the joint excited (`fj excite`)"
    )]
    NoMotion {
        /// The column.
        column: String,
        /// Its range, rad.
        range: f64,
        /// First and last line of the run.
        first: usize,
        /// Last line.
        last: usize,
    },
    /// Too short for the filter and the delay grid.
    #[error(
        "{samples} samples: the filter ({half_window} each side) and the delays up to {max_delay} periods need at least {need}"
    )]
    TooShort {
        /// Samples in the log.
        samples: usize,
        /// The smoother's half window.
        half_window: usize,
        /// The largest delay tried.
        max_delay: f64,
        /// Samples needed.
        need: usize,
    },
    /// Options out of range.
    #[error("{0}")]
    Options(String),
    /// The model's dynamics gave a value that is not finite.
    #[error("the model's D, C or g is not finite at line {line} of the data")]
    NotFinite {
        /// Line of the data.
        line: usize,
    },
}

/// The smoother's default standard deviation, s: a Gaussian of 10 ms
/// passes the excitation's few hertz (98 % at 3.5 Hz) and the springs'
/// first tens (45 % at 20 Hz) and stops the encoder noise (0.7 % at 50 Hz).
pub const DEFAULT_SIGMA: f64 = 0.01;

/// The smallest span of a position column that counts as motion, rad.
pub const MIN_MOTION: f64 = 1e-3;

/// Estimates each joint's K, J, B, friction and the actuation delay from
/// `data` on the arm `plant` (its D, C, g; module docs).
///
/// # Errors
/// Another joint count, a joint that does not move, a run too short for
/// the filter and delays, bad options, a non-finite model value.
pub fn identify(
    plant: &dyn Plant,
    data: &RunData,
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let n = plant.n();
    if data.n != n {
        return Err(IdentifyError::Joints {
            data: data.n,
            model: n,
        });
    }
    if !(options.max_delay.is_finite()
        && options.max_delay >= 0.0
        && options.max_delay <= 100.0
        && options.delay_step.is_finite()
        && options.delay_step > 0.0
        && options.friction_velocity.is_finite()
        && options.friction_velocity > 0.0)
    {
        return Err(IdentifyError::Options(
            "need 0 ≤ max delay ≤ 100 periods, a delay step > 0 and a friction velocity > 0".into(),
        ));
    }
    let len = data.t.len();
    let period = data.median_step();
    let sigma = options.sigma.unwrap_or(DEFAULT_SIGMA) / period;
    if !(sigma.is_finite() && (0.5..=1000.0).contains(&sigma)) {
        return Err(IdentifyError::Options(format!(
            "the smoother's σ is {sigma} samples: need 0.5 to 1000"
        )));
    }
    let c = gaussian(sigma);
    let m = c.len() / 2;
    let shift = options.max_delay.floor() as usize + 2;
    // Valid rows: the link torque is filtered twice (q smoothed, then its
    // torque), the delayed torque reaches `shift` samples back.
    let start = 2 * m + 2 + shift;
    let end = len.saturating_sub(2 * m + 2);
    let need = 2 * (2 * m + 2) + shift + 20 * m;
    let (first, last) = (
        data.lines.first().copied().unwrap_or(0),
        data.lines.last().copied().unwrap_or(0),
    );
    let col = |rows: &[Vec<f64>], i: usize| -> Vec<f64> {
        rows.iter()
            .map(|r| r.get(i).copied().unwrap_or(f64::NAN))
            .collect()
    };
    for i in 0..n {
        for (name, c) in [("q1", col(&data.q1, i)), ("x1", col(&data.x1, i))] {
            let (lo, hi) = c
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            if hi - lo < MIN_MOTION {
                return Err(IdentifyError::NoMotion {
                    column: format!("{name}_{i}"),
                    range: hi - lo,
                    first,
                    last,
                });
            }
        }
    }
    if end <= start || len < need {
        return Err(IdentifyError::TooShort {
            samples: len,
            half_window: m,
            max_delay: options.max_delay,
            need,
        });
    }
    let row_step = (3.0 * sigma).round().max(1.0) as usize;
    let rows: Vec<usize> = (start..end).step_by(row_step).collect();
    let pick = |y: &[f64]| -> Vec<f64> { rows.iter().map(|&k| y[k]).collect() };
    let v = options.friction_velocity;

    // The link torque D(q̄) q̄̈ + C(q̄, q̄̇) q̄̇ + g(q̄) at every sample, from
    // the smoothed link positions q̄.
    let q_s: Vec<Vec<f64>> = (0..n).map(|i| smooth(&col(&data.q1, i), &c)).collect();
    let dq: Vec<Vec<f64>> = q_s.iter().map(|q| first_difference(q, period)).collect();
    let ddq: Vec<Vec<f64>> = q_s.iter().map(|q| second_difference(q, period)).collect();
    let mut tau = vec![vec![f64::NAN; len]; n];
    let (mut dm, mut cm, mut g) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n]);
    let (mut qk, mut dqk) = (vec![0.0; n], vec![0.0; n]);
    for k in (m + 1)..(len - m - 1) {
        for i in 0..n {
            qk[i] = q_s[i][k];
            dqk[i] = dq[i][k];
        }
        plant.inertia(&qk, &mut dm);
        plant.coriolis(&qk, &dqk, &mut cm);
        plant.gravity(&qk, &mut g);
        for i in 0..n {
            let mut s = g[i];
            for j in 0..n {
                s += dm[i * n + j] * ddq[j][k] + cm[i * n + j] * dqk[j];
            }
            if !s.is_finite() {
                return Err(IdentifyError::NotFinite {
                    line: data.lines.get(k).copied().unwrap_or(0),
                });
            }
            tau[i][k] = s;
        }
    }

    // The kernels each motor column applies to the raw readings: the
    // noise covariance of one row (errors in variables).
    let kdd: Vec<f64> = convolve(&c, &[1.0, -2.0, 1.0])
        .iter()
        .map(|v| v / (period * period))
        .collect();
    let kd: Vec<f64> = convolve(&c, &[-1.0, 0.0, 1.0])
        .iter()
        .map(|v| v / (2.0 * period))
        .collect();
    let (dd_dd, d_d, c_c, dd_c) = (
        centred_dot(&kdd, &kdd),
        centred_dot(&kd, &kd),
        centred_dot(&c, &c),
        centred_dot(&kdd, &c),
    );
    struct Prepared {
        noise: nalgebra::DMatrix<f64>,
        sigma: (f64, f64),
        motor: Option<Design>,
        link: Option<Design>,
        lu: Vec<f64>,
        ldefl: Vec<f64>,
        saturated: usize,
    }
    let mut prepared = Vec::with_capacity(n);
    for i in 0..n {
        let (q, x, u) = (col(&data.q1, i), col(&data.x1, i), col(&data.u, i));
        let defl: Vec<f64> = x.iter().zip(&q).map(|(x, q)| x - q).collect();
        let dx = first_difference(&x, period);
        let ldx = smooth(&dx, &c);
        // The Coulomb term at the unfiltered velocity: the closed loop's
        // torque chatter moves the motor back and forth across 0 faster
        // than the smoother sees, and the friction follows those crossings.
        let ltanh = smooth(&dx.iter().map(|w| (w / v).tanh()).collect::<Vec<_>>(), &c);
        let lddx = smooth(&second_difference(&x, period), &c);
        let ldefl = smooth(&defl, &c);
        let motor = Design::new(&[pick(&lddx), pick(&ldx), pick(&ltanh), pick(&ldefl)]);
        let ldq = smooth(&dq[i], &c);
        let ltanh_q = smooth(
            &dq[i].iter().map(|w| (w / v).tanh()).collect::<Vec<_>>(),
            &c,
        );
        let ltau = pick(&smooth(&tau[i], &c));
        let link = Design::new(&[ltau, pick(&ldq), pick(&ltanh_q)]);
        let saturated = options
            .torque_limits
            .as_ref()
            .and_then(|l| l.get(i))
            .map_or(0, |lim| {
                u.iter().filter(|v| v.abs() >= lim * (1.0 - 1e-6)).count()
            });
        let (sq, sx) = (reading_noise(&q), reading_noise(&x));
        let mut noise = nalgebra::DMatrix::zeros(4, 4);
        noise[(0, 0)] = sx * sx * dd_dd;
        noise[(1, 1)] = sx * sx * d_d;
        noise[(3, 3)] = (sx * sx + sq * sq) * c_c;
        noise[(0, 3)] = sx * sx * dd_c;
        noise[(3, 0)] = sx * sx * dd_c;
        prepared.push(Prepared {
            noise,
            sigma: (sq, sx),
            motor,
            link,
            lu: smooth(&u, &c),
            ldefl: pick(&ldefl),
            saturated,
        });
    }

    // The delay grid.
    let target = |lu: &[f64], d: f64| -> Vec<f64> {
        let (md, w) = held_torque_weights(d);
        rows.iter()
            .map(|&k| w[0] * lu[k - md] + w[1] * lu[k - md - 1] + w[2] * lu[k - md - 2])
            .collect()
    };
    let steps = (options.max_delay / options.delay_step).floor() as usize;
    let delays: Vec<f64> = (0..=steps).map(|s| s as f64 * options.delay_step).collect();
    let mut per_joint_rss = vec![Vec::with_capacity(delays.len()); n];
    for &d in &delays {
        for (i, p) in prepared.iter().enumerate() {
            let rss = p.motor.as_ref().map_or(f64::NAN, |des| {
                let f = des.fit_compensated(&target(&p.lu, d), &p.noise);
                f.rms_residual * f.rms_residual
            });
            per_joint_rss[i].push(rss);
        }
    }
    let curve: Vec<(f64, f64)> = delays
        .iter()
        .enumerate()
        .map(|(s, &d)| {
            let total = per_joint_rss
                .iter()
                .map(|r| r[s].max(f64::MIN_POSITIVE).ln())
                .sum::<f64>();
            (d, total)
        })
        .collect();
    let argmin = |v: &mut dyn Iterator<Item = (f64, f64)>| {
        v.filter(|(_, r)| r.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0.0, |(d, _)| d)
    };
    let delay = argmin(&mut curve.iter().copied());
    let half_rows = rows.len() as f64 / 2.0;
    let total: Vec<f64> = curve.iter().map(|c| half_rows * c.1).collect();
    let delay_std_error = curvature_error(&total, options.delay_step);

    let mut joints = Vec::with_capacity(n);
    for (i, p) in prepared.iter().enumerate() {
        let own = argmin(&mut delays.iter().copied().zip(per_joint_rss[i].iter().copied()));
        let nll: Vec<f64> = per_joint_rss[i]
            .iter()
            .map(|r| half_rows * r.max(f64::MIN_POSITIVE).ln())
            .collect();
        let none = regress::Fit {
            beta: vec![f64::NAN; 4],
            std_error: vec![f64::INFINITY; 4],
            rms_residual: f64::NAN,
            rms_target: f64::NAN,
        };
        let mf = p.motor.as_ref().map_or_else(
            || none.clone(),
            |d| d.fit_compensated(&target(&p.lu, delay), &p.noise),
        );
        let link = p
            .link
            .as_ref()
            .map_or_else(|| none.clone(), |d| d.fit(&p.ldefl));
        let lf = LinkFit::of(&link);
        let mut j = JointIdentification {
            actuator_inertia: Estimate::of(&mf, 0, 1.0),
            actuator_damping: Estimate::of(&mf, 1, 1.0),
            motor_coulomb: Estimate::of(&mf, 2, 1.0),
            stiffness: Estimate::of(&mf, 3, 1.0),
            stiffness_link: lf.stiffness,
            link_viscous: lf.viscous,
            link_coulomb: lf.coulomb,
            delay: own,
            delay_std_error: curvature_error(&nll, options.delay_step),
            motor_residual: (mf.rms_residual, mf.rms_target),
            link_residual: lf.residual,
            condition: (
                p.motor.as_ref().map_or(f64::INFINITY, Design::condition),
                p.link.as_ref().map_or(f64::INFINITY, Design::condition),
            ),
            reading_noise: p.sigma,
            deflection_noise: p
                .motor
                .as_ref()
                .map_or(f64::INFINITY, |d| p.noise[(3, 3)] / d.mean_square(3)),
            notes: Vec::new(),
        };
        j.notes = report::notes(&j, p.saturated, len);
        joints.push(j);
    }
    Ok(Identification {
        rate_hz: 1.0 / period,
        samples: len,
        rows: rows.len(),
        sigma,
        half_window: m,
        delay,
        delay_std_error,
        delay_curve: curve,
        joints,
    })
}

/// The link equation's estimates from its fit for the deflection.
///
/// Eq 1 with the link's friction, `K (x1 − q1) − Fl(q̇1) = τ` (τ = D q̈1 +
/// C q̇1 + g from the model), is fitted as `x1 − q1 = τ / K + (lv / K) q̇1 +
/// (lc / K) tanh(q̇1 / v)`: every regressor comes from the smoothed link
/// positions alone, and the deflection's reading noise (on a stiff, light
/// joint as large as the deflection itself) sits in the target, where it
/// costs precision, not bias. Fitted the other way round (τ on the
/// deflection) that noise attenuated the Panda's joint 7 K by 26 % (a
/// deflection of 0.15 encoder counts RMS).
struct LinkFit {
    stiffness: Estimate,
    viscous: Estimate,
    coulomb: Estimate,
    /// (RMS residual, RMS target) in N·m: the deflection's, times K.
    residual: (f64, f64),
}

impl LinkFit {
    fn of(fit: &regress::Fit) -> LinkFit {
        let b = |j: usize| Estimate::of(fit, j, 1.0);
        let inv = b(0);
        let k = 1.0 / inv.value;
        // Delta method: K = 1/a, l = b·K.
        let stiffness = Estimate {
            value: k,
            std_error: inv.std_error * k * k,
        };
        let scaled = |e: Estimate| Estimate {
            value: e.value * k,
            std_error: (e.std_error * k).hypot(e.value * stiffness.std_error),
        };
        LinkFit {
            stiffness,
            viscous: scaled(b(1)),
            coulomb: scaled(b(2)),
            residual: (fit.rms_residual * k.abs(), fit.rms_target * k.abs()),
        }
    }
}

/// The standard error `1 / sqrt(f'')` of the minimum of a negative log
/// likelihood `f` sampled every `step`: infinite at an end of the grid or
/// where `f` is not convex there.
fn curvature_error(f: &[f64], step: f64) -> f64 {
    let Some(k) = f
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, _)| k)
    else {
        return f64::INFINITY;
    };
    if k == 0 || k + 1 >= f.len() {
        return f64::INFINITY;
    }
    let c = (f[k + 1] - 2.0 * f[k] + f[k - 1]) / (step * step);
    if c > 0.0 {
        1.0 / c.sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests;
