//! `fj excite`: a trajectory that excites every joint enough for
//! [`crate::identify`] to separate K, J, B, friction and the delay, within
//! the model's position, velocity, acceleration, jerk and torque limits.
//!
//! The shape: per joint a Fourier series (Swevers et al.'s periodic
//! excitation) about a centre pose, `q_i(t) = c_i + s_i w(t) Σ_k
//! sin(h_ik ω t + φ_k) / (h_ik ω)` with `ω = 2π / period`:
//! - **interleaved harmonics**: joint i (0-based) of n gets the harmonics
//!   `h_ik = i + 1 + k n`, k = 0 … harmonics − 1, so no two joints share a
//!   frequency and over a period each joint's motion is orthogonal to the
//!   others' (the link equation's coupling through D does not alias one
//!   joint's K onto another's);
//! - **equal velocity per harmonic** (the `1 / h ω`): the acceleration,
//!   which shows J, grows with frequency while the velocity, which shows B
//!   and the Coulomb term, stays spread over all of them;
//! - **Schroeder phases** `φ_k = −π k (k − 1) / harmonics`: a low peak for
//!   the power, so the limits allow more excitation;
//! - **a C⁴ envelope** w(t) (the degree-9 smoothstep over the first and
//!   last `ramp` seconds), so the run starts and ends at rest on the
//!   centre as `fj simulate --trajectory` and a robot expect.
//!
//! The scale s_i is the largest for which the joint stays within
//! `amplitude` of its range about the centre and of its velocity,
//! acceleration and jerk limits; then the trajectory is checked with the
//! flexible-joint inverse dynamics ([`crate::feasibility`], what
//! `fj check --trajectory` runs) and every scale cut by 20 % until it is
//! feasible.

use crate::Plant;
use crate::feasibility::{self, Limits, TrajectoryCheck};
use crate::waypoints::WaypointReference;

/// How the excitation is built.
#[derive(Clone, Debug, PartialEq)]
pub struct ExciteOptions {
    /// Total time, s (ramps included).
    pub duration: f64,
    /// The fraction (0, 1] of each joint's position range about the centre
    /// and of its motion limits the excitation may reach, one value for
    /// every joint or one per joint.
    pub amplitude: Vec<f64>,
    /// The Fourier series' base period, s.
    pub period: f64,
    /// Harmonics per joint.
    pub harmonics: usize,
    /// Ramp-in and ramp-out time, s.
    pub ramp: f64,
    /// Time between waypoints, s.
    pub step: f64,
    /// The rate the torque check runs at, Hz.
    pub rate_hz: f64,
}

impl Default for ExciteOptions {
    fn default() -> Self {
        ExciteOptions {
            duration: 20.0,
            amplitude: vec![0.5],
            period: 10.0,
            harmonics: 5,
            ramp: 1.0,
            step: 0.01,
            rate_hz: 1000.0,
        }
    }
}

/// The position amplitude used when the model has no position limits, rad.
pub const UNLIMITED_RANGE: f64 = 0.5;

/// An excitation trajectory and its check.
#[derive(Clone, Debug, PartialEq)]
pub struct Excitation {
    /// The waypoints, as the CSV holds them (positions only).
    pub waypoints: WaypointReference,
    /// The centre pose, rad.
    pub centre: Vec<f64>,
    /// Each joint's harmonics (multiples of the base frequency).
    pub harmonics: Vec<Vec<usize>>,
    /// The base frequency, Hz.
    pub base_hz: f64,
    /// The scale cuts the torque check needed (each 20 %).
    pub cuts: usize,
    /// The inverse-dynamics check of the final trajectory.
    pub check: TrajectoryCheck,
    /// Per joint, the spring deflection `x1 − q1 = K⁻¹ τ` (eq 1) the
    /// trajectory asks for, rad: its RMS about its mean over the run,
    /// the part of the deflection that shows K in the motor equation
    /// ([`Excitation::deflection_note`]).
    pub deflection_rms: Vec<f64>,
}

/// Why no excitation could be built.
#[derive(Debug, thiserror::Error)]
pub enum ExciteError {
    /// Options out of range.
    #[error("{0}")]
    Options(String),
    /// The waypoints were refused.
    #[error("the excitation's waypoints: {0}")]
    Waypoints(String),
    /// The check could not run.
    #[error("{0}")]
    Check(#[from] feasibility::FeasibilityError),
    /// Still infeasible after the cuts.
    #[error(
        "no excitation within the limits: still infeasible ({0}) after scaling it down 20 times; \
         at rest the centre pose may already need more torque than a limit allows"
    )]
    Infeasible(String),
}

/// The C⁴ smoothstep on [0, 1] (zero first to fourth derivatives at both
/// ends).
#[cfg(test)]
fn smoothstep(x: f64) -> f64 {
    smoothstep_rates(x)[0]
}

/// The smoothstep `126 x⁵ − 420 x⁶ + 540 x⁷ − 315 x⁸ + 70 x⁹` and its
/// first two derivatives in x, held at 0 and 1 outside [0, 1].
fn smoothstep_rates(x: f64) -> [f64; 3] {
    if x <= 0.0 {
        return [0.0; 3];
    }
    if x >= 1.0 {
        return [1.0, 0.0, 0.0];
    }
    let p = |c: &[f64], lowest: i32| -> f64 {
        c.iter()
            .enumerate()
            .map(|(k, c)| c * x.powi(lowest + k as i32))
            .sum()
    };
    [
        p(&[126.0, -420.0, 540.0, -315.0, 70.0], 5),
        p(&[630.0, -2520.0, 3780.0, -2520.0, 630.0], 4),
        p(&[2520.0, -12600.0, 22680.0, -17640.0, 5040.0], 3),
    ]
}

/// An excitation about `centre` for the arm `plant` within `limits`
/// (module docs).
///
/// # Errors
/// Bad options or centre, waypoints refused, a check that cannot run, or
/// no scale that is feasible.
pub fn excite(
    plant: &dyn Plant,
    limits: &Limits,
    centre: &[f64],
    options: &ExciteOptions,
) -> Result<Excitation, ExciteError> {
    let n = plant.n();
    let o = options;
    let bad = |m: &str| Err(ExciteError::Options(m.to_owned()));
    if centre.len() != n || centre.iter().any(|c| !c.is_finite()) {
        return bad("the centre pose needs one finite position per joint");
    }
    if !(o.duration.is_finite() && o.duration > 2.0 * o.ramp && o.ramp > 0.0) {
        return bad("the duration must be longer than the two ramps (and the ramp > 0)");
    }
    if !(o.step > 0.0 && o.step <= 0.1 && o.period > 0.0 && o.period.is_finite()) {
        return bad("the waypoint step must be in (0, 0.1] s and the period > 0");
    }
    if o.harmonics == 0 || o.harmonics > 50 {
        return bad("harmonics per joint must be 1 to 50");
    }
    let amplitude: Vec<f64> = match o.amplitude[..] {
        [a] => vec![a; n],
        _ if o.amplitude.len() == n => o.amplitude.clone(),
        _ => return bad("--amplitude takes one value or one per joint"),
    };
    if amplitude.iter().any(|a| !(*a > 0.0 && *a <= 1.0)) {
        return bad("an amplitude must be in (0, 1]");
    }
    if let Some((lo, hi)) = &limits.position
        && let Some(i) = (0..n).find(|&i| !(lo[i] < centre[i] && centre[i] < hi[i]))
    {
        return Err(ExciteError::Options(format!(
            "joint {}: the centre {} rad is not inside its position limits [{}, {}]",
            i + 1,
            centre[i],
            lo[i],
            hi[i]
        )));
    }
    let w = std::f64::consts::TAU / o.period;
    let harmonics: Vec<Vec<usize>> = (0..n)
        .map(|i| (0..o.harmonics).map(|k| i + 1 + k * n).collect())
        .collect();
    let phase =
        |k: usize| -std::f64::consts::PI * (k * k.saturating_sub(1)) as f64 / o.harmonics as f64;
    let steps = (o.duration / o.step).round() as usize;
    let times: Vec<f64> = (0..=steps).map(|k| k as f64 * o.step).collect();
    // The series (envelope w(t) included, unscaled) and its first two
    // time derivatives, exactly: the CSV gives them at each waypoint, so
    // that the waypoint reference between these dense knots keeps the
    // series' jerk and snap (`fjctrl::waypoints`).
    let rates = |i: usize, t: f64| -> [f64; 3] {
        let (a, b) = (
            smoothstep_rates(t / o.ramp),
            smoothstep_rates((o.duration - t) / o.ramp),
        );
        let r = o.ramp;
        let e = [
            a[0] * b[0],
            (a[1] * b[0] - a[0] * b[1]) / r,
            (a[2] * b[0] - 2.0 * a[1] * b[1] + a[0] * b[2]) / (r * r),
        ];
        let mut f = [0.0; 3];
        for (k, &h) in harmonics[i].iter().enumerate() {
            let hw = h as f64 * w;
            let (sin, cos) = (hw * t + phase(k)).sin_cos();
            f[0] += sin / hw;
            f[1] += cos;
            f[2] -= hw * sin;
        }
        [
            e[0] * f[0],
            e[1] * f[0] + e[0] * f[1],
            e[2] * f[0] + 2.0 * e[1] * f[1] + e[0] * f[2],
        ]
    };
    // The unscaled series' first three derivatives (envelope included)
    // by differences on a fine grid, for the scales.
    let shape = |i: usize, t: f64| rates(i, t)[0];
    let fine = 1e-3_f64.min(o.step);
    let fine_steps = (o.duration / fine).round() as usize;
    let mut scale = vec![f64::INFINITY; n];
    for i in 0..n {
        let y: Vec<f64> = (0..=fine_steps)
            .map(|k| shape(i, k as f64 * fine))
            .collect();
        let peak = |d: &[f64]| d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = |d: &[f64]| -> Vec<f64> { d.windows(2).map(|p| (p[1] - p[0]) / fine).collect() };
        let (d1, ..) = (diff(&y), ());
        let d2 = diff(&d1);
        let d3 = diff(&d2);
        let range = match &limits.position {
            Some((lo, hi)) => (centre[i] - lo[i]).min(hi[i] - centre[i]),
            None => UNLIMITED_RANGE,
        };
        let mut s = amplitude[i] * range / peak(&y);
        if let Some(m) = limits.motion.as_ref().and_then(|m| m.get(i)) {
            s = s
                .min(amplitude[i] * m.velocity / peak(&d1))
                .min(amplitude[i] * m.acceleration / peak(&d2))
                .min(amplitude[i] * m.jerk / peak(&d3));
        }
        scale[i] = s;
    }
    let options = feasibility::CheckOptions {
        rate_hz: o.rate_hz,
        ..feasibility::CheckOptions::default()
    };
    let mut last = String::new();
    for cuts in 0..20 {
        let factor = 0.8f64.powi(cuts as i32);
        let mut positions = Vec::with_capacity(times.len() * n);
        let mut velocities = Vec::with_capacity(times.len() * n);
        let mut accelerations = Vec::with_capacity(times.len() * n);
        for &t in &times {
            for i in 0..n {
                let [q, dq, ddq] = rates(i, t).map(|d| factor * scale[i] * d);
                positions.push(centre[i] + q);
                velocities.push(dq);
                accelerations.push(ddq);
            }
        }
        let wp = WaypointReference::new(
            n,
            times.clone(),
            positions,
            Some(velocities),
            Some(accelerations),
        )
        .map_err(|e| ExciteError::Waypoints(e.to_string()))?;
        let check = feasibility::check_trajectory(plant, &wp, limits, &options)?;
        if check.verdict.is_feasible() {
            let deflection_rms = deflection_rms(plant, &wp);
            return Ok(Excitation {
                waypoints: wp,
                centre: centre.to_vec(),
                harmonics,
                base_hz: 1.0 / o.period,
                cuts,
                check,
                deflection_rms,
            });
        }
        last = format!("{:?}", check.verdict);
    }
    Err(ExciteError::Infeasible(last))
}

/// Per joint, the RMS about its mean of the spring deflection `K⁻¹ τ`
/// along `wp`, τ by the inverse dynamics at the waypoint times.
fn deflection_rms(plant: &dyn Plant, wp: &WaypointReference) -> Vec<f64> {
    let n = plant.n();
    let Some(slices) = wp.slices() else {
        return vec![f64::NAN; n];
    };
    let k = plant.stiffness();
    let mut inverse = feasibility::InverseDynamics::new(plant);
    let mut r = crate::Sample::default().map(|_: Vec<f64>| vec![0.0; n]);
    let mut out = feasibility::InverseSample::zeros(n);
    let (mut sum, mut sum2) = (vec![0.0; n], vec![0.0; n]);
    let times = wp.times();
    for &t in times {
        for j in 0..n {
            r.set_joint(
                j,
                fjcore::ReferenceSample::from_array(slices.sample_joint(t, j)),
            );
        }
        inverse.eval(&r, &mut out);
        for j in 0..n {
            let d = out.tau[j] / k[j];
            sum[j] += d;
            sum2[j] += d * d;
        }
    }
    let m = times.len() as f64;
    (0..n)
        .map(|j| (sum2[j] / m - (sum[j] / m).powi(2)).max(0.0).sqrt())
        .collect()
}

/// Below this many encoder steps of RMS spring deflection, `fj identify`
/// is not expected to resolve a joint's K: its deflection is then mostly
/// quantisation. Measured on the Panda's 20 s excitation under 2^17-count
/// encoders and 1e-5 rad noise (`tests/identify.rs`): joint 5 at 0.56
/// steps gave K to 0.2 %, joint 7 at 0.15 steps left it 5 % uncertain and
/// flagged; the threshold sits between them.
pub const DEFLECTION_STEPS: f64 = 0.3;

impl Excitation {
    /// For joint `j` under encoders of `counts` per turn on q1 and x1,
    /// a warning when its RMS spring deflection is below
    /// [`DEFLECTION_STEPS`] encoder steps, else `None`.
    pub fn deflection_note(&self, j: usize, counts: f64) -> Option<String> {
        let step = std::f64::consts::TAU / counts;
        let d = *self.deflection_rms.get(j)?;
        (d < DEFLECTION_STEPS * step).then(|| {
            format!(
                "joint {}: its spring deflects by {d:.2e} rad RMS, {:.2} of an encoder step \
                 ({step:.2e} rad at {counts} counts per turn): `fj identify` will likely not resolve \
                 its K from the motor equation, only from the link equation, which relies on \
                 the model's D and g (a longer run, more of its acceleration limit, or finer \
                 encoders help)",
                j + 1,
                d / step
            )
        })
    }

    /// The CSV `fj simulate --trajectory` reads: a header
    /// `t,q_0,…,dq_0,…,ddq_0,…` and one waypoint per row, its exact
    /// velocities and accelerations after its positions (shortest
    /// round-trip numbers).
    pub fn csv(&self) -> String {
        let w = &self.waypoints;
        let n = w.joints();
        let mut s = String::from("t");
        for prefix in ["q", "dq", "ddq"] {
            for i in 0..n {
                s.push_str(&format!(",{prefix}_{i}"));
            }
        }
        s.push('\n');
        for (k, t) in w.times().iter().enumerate() {
            s.push_str(&format!("{t}"));
            let parts = [
                w.positions(k),
                w.velocities(k).unwrap_or(&[]),
                w.accelerations(k).unwrap_or(&[]),
            ];
            for v in parts.iter().flat_map(|p| p.iter()) {
                s.push_str(&format!(",{v}"));
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smoothsteps_rates_are_its_derivatives() {
        let h = 1e-6;
        for k in 1..20 {
            let x = k as f64 / 20.0;
            let [_, d1, d2] = smoothstep_rates(x);
            let n1 = (smoothstep(x + h) - smoothstep(x - h)) / (2.0 * h);
            let n2 = (smoothstep_rates(x + h)[1] - smoothstep_rates(x - h)[1]) / (2.0 * h);
            assert!((d1 - n1).abs() < 1e-6, "x = {x}: {d1} vs {n1}");
            assert!((d2 - n2).abs() < 1e-5, "x = {x}: {d2} vs {n2}");
        }
    }

    #[test]
    fn the_written_velocities_and_accelerations_are_the_positions_rates() {
        let plant = crate::compiled::model("two_link").expect("compiled").plant;
        let limits = Limits::default();
        let ex = excite(&*plant, &limits, &[0.1, 0.2], &ExciteOptions::default()).unwrap();
        let w = &ex.waypoints;
        let h = w.times()[1] - w.times()[0];
        // Central differences of the written positions against the
        // written rates, inside the run (O(h²) apart).
        for k in (5..w.times().len() - 5).step_by(97) {
            for j in 0..2 {
                let q = |k: usize| w.positions(k)[j];
                let v = (q(k + 1) - q(k - 1)) / (2.0 * h);
                let a = (q(k + 1) - 2.0 * q(k) + q(k - 1)) / (h * h);
                let (wv, wa) = (w.velocities(k).unwrap()[j], w.accelerations(k).unwrap()[j]);
                assert!(
                    (v - wv).abs() < 1e-3 * (1.0 + wv.abs()),
                    "k {k}: {v} vs {wv}"
                );
                assert!(
                    (a - wa).abs() < 1e-2 * (1.0 + wa.abs()),
                    "k {k}: {a} vs {wa}"
                );
            }
        }
        assert!(ex.csv().starts_with("t,q_0,q_1,dq_0,dq_1,ddq_0,ddq_1\n"));
    }

    #[test]
    fn the_envelope_is_flat_at_both_ends() {
        assert_eq!(smoothstep(0.0), 0.0);
        assert!((smoothstep(1.0) - 1.0).abs() < 1e-12);
        let h = 1e-3;
        assert!(smoothstep(h) < 2e-13);
        assert!((smoothstep(0.5) - 0.5).abs() < 1e-12);
    }
}
