//! The continuous closed loop (plant q1, q̇1, x1, x2 and observers p1, p2:
//! 6n states) linearised by central differences at the operating point
//! that tracks the reference exactly, at equally spaced times; the
//! eigenvalues of each frozen-time Jacobian.

use crate::Gains;
use nalgebra::DMatrix;

use super::eigen::max_real_eigenvalue;
use super::{CheckError, norm};
use crate::{SimModel, closed_loop_derivative};

/// The linearisation at one time.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrozenTime {
    /// s.
    pub t: f64,
    /// Largest real part of the Jacobian's eigenvalues.
    pub max_re: f64,
    /// The eigenvalue with that real part: its imaginary part (≥ 0).
    pub im_at_max: f64,
    /// `‖f(t, s*) − ṡ*‖ / max(‖ṡ*‖, 1)`: how far the operating point is from a solution.
    pub residual: f64,
    /// `|max_re(h) − max_re(h/10)| / max(|max_re(h)|, 1e-9)`: the finite-difference error.
    pub step_change: f64,
    /// `|max_re(h) − max_re(h/10)|`, absolute.
    pub step_change_abs: f64,
}

/// The frozen-time linearisations along the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearisation {
    /// States: 6n.
    pub states: usize,
    /// One per time.
    pub times: Vec<FrozenTime>,
}

/// The verdict of the linearisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Some max Re λ > 0 beyond the finite-difference error.
    Unstable,
    /// Every max Re λ < 0 beyond the finite-difference error.
    Stable,
    /// Some max Re λ is within the finite-difference error of 0.
    Undecided,
}

impl Linearisation {
    /// The time with the largest real part.
    pub fn worst(&self) -> &FrozenTime {
        self.times
            .iter()
            .max_by(|a, b| a.max_re.total_cmp(&b.max_re))
            .expect("at least one time")
    }
    /// Largest residual of the operating point.
    pub fn max_residual(&self) -> f64 {
        self.times.iter().map(|f| f.residual).fold(0.0, f64::max)
    }
    /// Largest relative step change of max Re λ.
    pub fn max_step_change(&self) -> f64 {
        self.times.iter().map(|f| f.step_change).fold(0.0, f64::max)
    }
    /// Times with max Re λ > 0 beyond 10× its step change.
    pub fn unstable_times(&self) -> usize {
        self.times
            .iter()
            .filter(|f| f.max_re > 10.0 * f.step_change_abs)
            .count()
    }
    /// Unstable when any time has max Re λ > 0 (beyond 10× its step change),
    /// stable when all are < 0 so, otherwise undecided.
    pub fn verdict(&self) -> Verdict {
        let tol = |f: &FrozenTime| 10.0 * f.step_change_abs;
        if self.times.iter().any(|f| f.max_re > tol(f)) {
            Verdict::Unstable
        } else if self.times.iter().all(|f| f.max_re < -tol(f)) {
            Verdict::Stable
        } else {
            Verdict::Undecided
        }
    }
}

/// The actuator position that makes the link follow the reference exactly:
/// `x1*(t) = q1d + K⁻¹(D(q1d) q̈1d + C(q1d, q̇1d) q̇1d + g(q1d))` (from (3)).
fn x1_star(model: &SimModel, t: f64) -> Vec<f64> {
    let n = model.plant.n();
    let r = model.reference(t);
    let mut d = vec![0.0; n * n];
    let mut c = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    model.plant.inertia(&r.q1d, &mut d);
    model.plant.coriolis(&r.q1d, &r.q1d_dot, &mut c);
    model.plant.gravity(&r.q1d, &mut g);
    let k = model.plant.stiffness();
    (0..n)
        .map(|i| {
            let mut s = g[i];
            for j in 0..n {
                s += d[i * n + j] * r.q1d_ddot[j] + c[i * n + j] * r.q1d_dot[j];
            }
            r.q1d[i] + s / k[i]
        })
        .collect()
}

/// The operating point `s*(t)` and its time derivative `ṡ*(t)`, both
/// `[q1, q̇1, x1, x2, p1, p2]`: q1 = q1d, q̇1 = q̇1d, x1 = x1*(t) (see
/// `x1_star`), x2 = ẋ1*, p1 = 0 (r̂1 = r1 = 0, e1 = 0), p2 = x2 − l2 x1.
/// ẋ1* and ẍ1* by fourth-order central differences in t (h = 1e-3 and
/// 5e-3 s).
pub fn operating_point(model: &SimModel, gains: &Gains, t: f64) -> (Vec<f64>, Vec<f64>) {
    let n = model.plant.n();
    let r = model.reference(t);
    let h1 = 1e-3;
    let h2 = 5e-3;
    let at = |dt: f64| x1_star(model, t + dt);
    let x0 = at(0.0);
    let (a1, b1, c1, d1) = (at(2.0 * h1), at(h1), at(-h1), at(-2.0 * h1));
    let (a2, b2, c2, d2) = (at(2.0 * h2), at(h2), at(-h2), at(-2.0 * h2));
    let dx: Vec<f64> = (0..n)
        .map(|i| (-a1[i] + 8.0 * b1[i] - 8.0 * c1[i] + d1[i]) / (12.0 * h1))
        .collect();
    let ddx: Vec<f64> = (0..n)
        .map(|i| (-a2[i] + 16.0 * b2[i] - 30.0 * x0[i] + 16.0 * c2[i] - d2[i]) / (12.0 * h2 * h2))
        .collect();
    let mut s = Vec::with_capacity(6 * n);
    s.extend(&r.q1d);
    s.extend(&r.q1d_dot);
    s.extend(&x0);
    s.extend(&dx);
    // The observers exact: r̂1 = r1 = 0 (e1 = 0), x̂2 = x2.
    let (mut p1, mut p2) = (vec![0.0; n], vec![0.0; n]);
    fjctrl::step::p1_for(gains, &r.q1d, &r.q1d, &vec![0.0; n], &mut p1);
    fjctrl::step::p2_for(gains, &x0, &dx, &mut p2);
    s.extend(&p1);
    s.extend(&p2);
    let mut ds = Vec::with_capacity(6 * n);
    ds.extend(&r.q1d_dot);
    ds.extend(&r.q1d_ddot);
    ds.extend(&dx);
    ds.extend(&ddx);
    ds.extend(std::iter::repeat_n(0.0, n));
    ds.extend((0..n).map(|i| ddx[i] - gains.l2[i] * dx[i]));
    (s, ds)
}

fn field(model: &SimModel, gains: &Gains, t: f64, s: &[f64]) -> Result<Vec<f64>, CheckError> {
    let mut out = vec![0.0; s.len()];
    closed_loop_derivative(model, gains.clone(), t, s, &mut out)
        .map_err(|error| CheckError::VectorField { t, error })?;
    if out.iter().any(|x| !x.is_finite()) {
        return Err(CheckError::VectorFieldNotFinite(t));
    }
    Ok(out)
}

/// `∂f/∂s` at (t, s) by central differences, step `rel · max(|s_j|, 1)`.
fn jacobian(
    model: &SimModel,
    gains: &Gains,
    t: f64,
    s: &[f64],
    rel: f64,
) -> Result<DMatrix<f64>, CheckError> {
    central_differences(s, rel, |y| field(model, gains, t, y))
}

/// The Jacobian of `f` at `s` by central differences, step
/// `rel · max(|s_j|, 1)` per component.
pub(crate) fn central_differences(
    s: &[f64],
    rel: f64,
    mut f: impl FnMut(&[f64]) -> Result<Vec<f64>, CheckError>,
) -> Result<DMatrix<f64>, CheckError> {
    let m = s.len();
    let mut a = DMatrix::zeros(m, m);
    let mut y = s.to_vec();
    for j in 0..m {
        let h = rel * s[j].abs().max(1.0);
        y[j] = s[j] + h;
        let fp = f(&y)?;
        y[j] = s[j] - h;
        let fm = f(&y)?;
        y[j] = s[j];
        for i in 0..m {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok(a)
}

/// Step of the central differences, relative to `max(|s_j|, 1)`.
pub const JACOBIAN_STEP: f64 = 1e-5;

/// The frozen-time linearisations at `times` equally spaced times over the
/// scenario (both ends included).
///
/// # Errors
/// No time ([`CheckError::NoTimes`]), or a vector field or Jacobian that
/// cannot be evaluated.
pub fn linearise(
    model: &SimModel,
    gains: &Gains,
    times: usize,
) -> Result<Linearisation, CheckError> {
    if times == 0 {
        return Err(CheckError::NoTimes);
    }
    let n = model.plant.n();
    let duration = model.scenario.duration;
    let mut out = Vec::with_capacity(times);
    for k in 0..times {
        let t = if times == 1 {
            0.0
        } else {
            duration * k as f64 / (times - 1) as f64
        };
        out.push(frozen_time(model, gains, t)?);
    }
    Ok(Linearisation {
        states: 6 * n,
        times: out,
    })
}

/// The closed loop linearised at the reference's operating point at time
/// `t` (one row of [`Linearisation`]).
///
/// # Errors
/// A vector field or Jacobian that cannot be evaluated.
pub fn frozen_time(model: &SimModel, gains: &Gains, t: f64) -> Result<FrozenTime, CheckError> {
    let (s, ds) = operating_point(model, gains, t);
    let f = field(model, gains, t, &s)?;
    let diff: Vec<f64> = f.iter().zip(&ds).map(|(a, b)| a - b).collect();
    let residual = norm(&diff) / norm(&ds).max(1.0);
    let (max_re, im_at_max) = max_real_eigenvalue(jacobian(model, gains, t, &s, JACOBIAN_STEP)?)?;
    let (fine, _) = max_real_eigenvalue(jacobian(model, gains, t, &s, JACOBIAN_STEP / 10.0)?)?;
    let step_change_abs = (max_re - fine).abs();
    Ok(FrozenTime {
        t,
        max_re,
        im_at_max,
        residual,
        step_change: step_change_abs / max_re.abs().max(1e-9),
        step_change_abs,
    })
}

/// The largest real part of the closed loop's eigenvalues at the
/// reference's operating point at time `t`, from one Jacobian with step
/// [`JACOBIAN_STEP`]: [`frozen_time`] without its residual and step check,
/// for searches that evaluate many gain sets.
///
/// # Errors
/// A vector field or Jacobian that cannot be evaluated.
pub fn max_re_at(model: &SimModel, gains: &Gains, t: f64) -> Result<f64, CheckError> {
    let (s, _) = operating_point(model, gains, t);
    Ok(max_real_eigenvalue(jacobian(model, gains, t, &s, JACOBIAN_STEP)?)?.0)
}
