//! `fj check`'s gain analysis: the paper's sufficient conditions (end of
//! section 3, with (16) and (30)) evaluated for a model's gains, and the
//! practical answer, the eigenvalues of the closed loop linearised along the
//! reference.
//!
//! # The bounds (Property P1, P2, Assumptions A1, A2, and after (26), (29))
//! - `D_M ≥ ‖D(q1)‖₂`, `D_m ≥ ‖D⁻¹(q1)‖₂` (P1), `C_M ≥ ‖C(q1, x)‖₂ / ‖x‖`
//!   (P2): sampled over the joint limits box (or `[−π, π]` per joint when the
//!   model has no `[limits]`).
//! - `P_M ≥ ‖q1‖` (A2): exact, from the box's corners.
//! - `d_i ≥ ‖q1d⁽ⁱ⁾(t)‖`, i = 0..4 (A1): a dense grid over the scenario.
//! - `β1 ≥ ‖∂α1/∂q1‖₂` (after (26)) and `μ1 ≥ ‖∂α2/∂q1‖₂` (after (29)):
//!   sampled over q1 in the box, the reference at t ∈ [0, duration] and
//!   `r̂1` (so `p1 = r̂1 − l1 e1`) in the ball `‖r̂1‖ ≤ V_M`. The Jacobians
//!   are forward-mode directional derivatives on the generator's graph
//!   ([`Graph::jvp`] along a direction `w`, evaluated with `w = e_j`, one
//!   pass per column: the arithmetic of a num-dual `Dual64` pass).
//!
//! Sampled maxima are LOWER estimates of the suprema the paper needs, so a
//! certificate built from them is optimistic; [`Bound::growth`] tells how
//! much each grew from N/2 to N samples, and the best samples are refined by
//! coordinate ascent.
//!
//! # The conditions
//! `V_M` (16) is the smallest value for which the scenario's start lies in
//! the region `D_R` of (30): `V_M = d1 + ‖r1(0)‖ + λ1 ‖e1(0)‖`. Every
//! condition worsens as `V_M` grows. `γ = 1`: the printed κ2 has `−½` where
//! the derivation of V̇1 just above it has `−½γ`; they agree for γ = 1, and
//! then `σ = γ − ½ C_M V_M = 1 − ½ C_M V_M` must be positive. Each gain
//! condition is linear in η (`gain ≥ a + b η`); the certified η is the
//! smallest largest-η over the six conditions, if positive.
//!
//! `docs/control-law.md` (correction 6) notes that the paper's (14) drops
//! a `D⁻¹K z1` term, so these conditions are indicative only.
//!
//! # The practical answer
//! The 6n-state closed loop (plant q1, q̇1, x1, x2 and observers p1, p2) is
//! linearised by central differences at the operating point that tracks the
//! reference exactly (see [`operating_point`]), at equally spaced times;
//! the eigenvalues of each frozen-time Jacobian are computed. A positive
//! real part is a reliable warning; all negative is neither necessary nor
//! sufficient for stability of the time-varying loop.

use std::fmt;

use fjctrl::{Gains, Sample};
use fjgen::generate::Pipeline;
use fjgen::sym::{Graph, Id, Tape};
use nalgebra::{DMatrix, Schur, SymmetricEigen};

use crate::sim::{SimModel, closed_loop_derivative, interpreted, sampled_map};

/// γ of (15): 1, where the printed κ2 (with `−½`) and the derivation of V̇1
/// (with `−½γ`) agree.
pub const GAMMA: f64 = 1.0;

/// How hard to look.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckOptions {
    /// Random samples per sampled bound (at least 4; N/2 for the growth indicator).
    pub samples: usize,
    /// Seed of the deterministic sampler.
    pub seed: u64,
    /// Times at which the closed loop is linearised (equally spaced over the
    /// scenario, both ends included; at least 1).
    pub times: usize,
    /// Best samples refined by coordinate ascent per bound (0: none).
    pub refine: usize,
    /// Controller rate (Hz) of the sampled-data linearisation; `None`
    /// skips it. Default 1 kHz, the rate a robot runs at.
    pub rate_hz: Option<f64>,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            samples: 2000,
            seed: 1,
            times: 21,
            refine: 3,
            rate_hz: Some(1000.0),
        }
    }
}

/// A sampled bound: a lower estimate of a supremum.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    /// The reported bound: the best sample after refinement.
    pub value: f64,
    /// Max over all N random samples (before refinement).
    pub sampled: f64,
    /// Max over the first N/2 random samples.
    pub half: f64,
    /// Where `value` was attained (the sampled coordinates).
    pub at: Vec<f64>,
}

impl Bound {
    /// Relative growth of the sampled max from N/2 to N samples:
    /// `(sampled − half) / sampled` (0 when both are 0).
    pub fn growth(&self) -> f64 {
        rel(self.sampled, self.half)
    }
    /// Relative gain of the refinement over the sampled max.
    pub fn refined(&self) -> f64 {
        rel(self.value, self.sampled)
    }
    fn exact(v: f64) -> Bound {
        Bound {
            value: v,
            sampled: v,
            half: v,
            at: Vec::new(),
        }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == 0.0 { 0.0 } else { (a - b) / a.abs() }
}

/// The constants of P1, P2, A1, A2 and β1, μ1.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// The box sampled: lower joint limits.
    pub lower: Vec<f64>,
    /// Upper joint limits.
    pub upper: Vec<f64>,
    /// True when the box is the model's `[limits]`, false for the `[−π, π]` default.
    pub limits_from_model: bool,
    /// `D_M ≥ ‖D(q1)‖₂` (P1).
    pub d_max: Bound,
    /// `D_m ≥ ‖D⁻¹(q1)‖₂` (P1).
    pub d_min_inv: Bound,
    /// `C_M ≥ ‖C(q1, x)‖₂` over unit x (P2).
    pub c_max: Bound,
    /// `P_M = max ‖q1‖` over the box (A2), exact.
    pub p_max: f64,
    /// `d_0 … d_4` (A1), max over a grid of the scenario's duration.
    pub d: [f64; 5],
    /// Grid points used for `d`.
    pub d_grid: usize,
    /// `β1 ≥ ‖∂α1/∂q1‖₂` (after (26)), sampled.
    pub beta1: Bound,
    /// `μ1 ≥ ‖∂α2/∂q1‖₂` (after (29)), sampled.
    pub mu1: Bound,
    /// `λ_max^K`.
    pub lambda_k: f64,
    /// `λ_max^{J⁻¹B}`.
    pub lambda_jb: f64,
}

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
#[derive(Clone, Debug, PartialEq)]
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

/// The linearisation at one time.
#[derive(Clone, Debug, PartialEq)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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

/// Everything `fj check` reports beyond the model checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Model name.
    pub model: String,
    /// Joints.
    pub n: usize,
    /// Gains analysed.
    pub gains: Gains,
    /// Options used.
    pub options: CheckOptions,
    /// The bounds.
    pub bounds: Bounds,
    /// The paper's conditions.
    pub certificate: Certificate,
    /// The practical answer.
    pub linearisation: Linearisation,
    /// The same for the sampled-data loop at `options.rate_hz`.
    pub sampled: Option<SampledLinearisation>,
}

/// The frozen-time linearisation of one period of the sampled-data loop.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledTime {
    /// Sample time, s.
    pub t: f64,
    /// Spectral radius of ∂Φ/∂s (Φ: the state one period later).
    pub radius: f64,
    /// `|radius(h) − radius(h/10)|`: the finite-difference error.
    pub step_change_abs: f64,
}

/// The sampled-data loop linearised along the reference: at each time the
/// map Φ of one period (law on exact samples, u held, plant by RK4, p1, p2
/// by forward Euler — `fj::sim::sampled_map`, what `Controller::step` does)
/// is differentiated at the operating point; spectral radius > 1 means a
/// small error grows from one sample to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledLinearisation {
    /// Controller rate, Hz.
    pub rate_hz: f64,
    /// RK4 steps per period.
    pub substeps: usize,
    /// One per time.
    pub times: Vec<SampledTime>,
}

impl SampledLinearisation {
    /// The time with the largest spectral radius.
    pub fn worst(&self) -> &SampledTime {
        self.times
            .iter()
            .max_by(|a, b| a.radius.total_cmp(&b.radius))
            .expect("at least one time")
    }
    /// Times whose spectral radius exceeds 1 beyond 10× its step change.
    pub fn unstable_times(&self) -> usize {
        self.times
            .iter()
            .filter(|f| f.radius > 1.0 + 10.0 * f.step_change_abs)
            .count()
    }
    /// Unstable when any radius > 1, stable when all < 1 (beyond 10× the
    /// step change), otherwise undecided.
    pub fn verdict(&self) -> Verdict {
        let tol = |f: &SampledTime| 10.0 * f.step_change_abs;
        if self.unstable_times() > 0 {
            Verdict::Unstable
        } else if self.times.iter().all(|f| f.radius < 1.0 - tol(f)) {
            Verdict::Stable
        } else {
            Verdict::Undecided
        }
    }
}

/// The gains written in the model file.
pub fn model_gains(p: &Pipeline) -> Gains {
    p.model.gains
}

/// Runs the whole analysis for `gains` on a built pipeline.
pub fn check(p: &Pipeline, gains: &Gains, options: &CheckOptions) -> Result<Report, String> {
    if options.samples < 4 {
        return Err(format!(
            "--samples {}: need at least 4 samples",
            options.samples
        ));
    }
    if options.times == 0 {
        return Err("need at least one linearisation time".into());
    }
    for (name, v) in fjgen::law::GAIN_NAMES.iter().zip(gains.to_array()) {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!(
                "gain {name} = {v}: gains must be finite and positive"
            ));
        }
    }
    let model = interpreted::from_pipeline(p);
    let jac = JacobianTape::new(p)?;
    let bounds = bounds(p, &model, &jac, gains, options)?;
    let certificate = certificate(&model, &bounds, gains);
    let linearisation = linearise(&model, gains, options.times)?;
    let sampled = match options.rate_hz {
        Some(r) => Some(linearise_sampled(&model, gains, r, options.times)?),
        None => None,
    };
    Ok(Report {
        model: p.model.name.clone(),
        n: p.model.n,
        gains: *gains,
        options: *options,
        bounds,
        certificate,
        linearisation,
        sampled,
    })
}

/// SplitMix64: a small deterministic generator (no dependency, same
/// sequence on every platform).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The reference of a model at t: `[q1d, q̇1d, q̈1d, q1d⁽³⁾, q1d⁽⁴⁾]`, each n long.
fn reference(model: &SimModel, t: f64) -> [Vec<f64>; 5] {
    let mut r: [Vec<f64>; 5] = Default::default();
    for j in &model.scenario.reference {
        let s = j.sample(t);
        r[0].push(s.q);
        r[1].push(s.dq);
        r[2].push(s.ddq);
        r[3].push(s.d3q);
        r[4].push(s.d4q);
    }
    r
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `∂α1/∂q1 · w` and `∂α2/∂q1 · w` on the graph, with the symbol slots of
/// their arguments.
struct JacobianTape {
    n: usize,
    tape: Tape,
    symbols: usize,
    q1: Vec<usize>,
    x1: Vec<usize>,
    p1: Vec<usize>,
    reference: [Vec<usize>; 5],
    gains: [usize; 6],
    w: Vec<usize>,
}

impl JacobianTape {
    fn new(p: &Pipeline) -> Result<JacobianTape, String> {
        let n = p.law.n;
        let mut g: Graph = p.graph.clone();
        let x = &p.law.inputs;
        let w: Vec<Id> = (0..n)
            .map(|i| g.symbol(&format!("__certify_direction_{i}")))
            .collect();
        let seeds: Vec<(Id, Id)> = x.q1.iter().copied().zip(w.iter().copied()).collect();
        let j1 = g.jvp(&p.law.alpha1, &seeds);
        let j2 = g.jvp(&p.law.alpha2, &seeds);
        let outs: Vec<Id> = j1.into_iter().chain(j2).collect();
        let tape = Tape::new(&g, &outs);
        let slot = |id: Id| -> Result<usize, String> {
            g.symbol_of(id)
                .map(|s| s as usize)
                .ok_or_else(|| "internal error: a law input is not a symbol".to_string())
        };
        let slots = |ids: &[Id]| ids.iter().map(|&i| slot(i)).collect::<Result<Vec<_>, _>>();
        Ok(JacobianTape {
            n,
            tape,
            symbols: g.symbol_count(),
            q1: slots(&x.q1)?,
            x1: slots(&x.x1)?,
            p1: slots(&x.p1)?,
            reference: [
                slots(&x.q1d)?,
                slots(&x.q1d_dot)?,
                slots(&x.q1d_ddot)?,
                slots(&x.q1d_d3)?,
                slots(&x.q1d_d4)?,
            ],
            gains: {
                let [a, b, c, d, e, f] = p.law.gains.to_array();
                [slot(a)?, slot(b)?, slot(c)?, slot(d)?, slot(e)?, slot(f)?]
            },
            w: slots(&w)?,
        })
    }

    /// `(∂α1/∂q1, ∂α2/∂q1)` at q1, the reference `r`, p1 (x1 = q1: ∂α2/∂q1
    /// does not depend on x1).
    fn jacobians(
        &self,
        q1: &[f64],
        r: &[Vec<f64>; 5],
        p1: &[f64],
        gains: &Gains,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n;
        let mut v = vec![0.0; self.symbols];
        for i in 0..n {
            v[self.q1[i]] = q1[i];
            v[self.x1[i]] = q1[i];
            v[self.p1[i]] = p1[i];
            for k in 0..5 {
                v[self.reference[k][i]] = r[k][i];
            }
        }
        for (s, g) in self.gains.iter().zip(gains.to_array()) {
            v[*s] = g;
        }
        let mut a1 = DMatrix::zeros(n, n);
        let mut a2 = DMatrix::zeros(n, n);
        for j in 0..n {
            for i in 0..n {
                v[self.w[i]] = if i == j { 1.0 } else { 0.0 };
            }
            let out = self.tape.eval(&v);
            for i in 0..n {
                a1[(i, j)] = out[i];
                a2[(i, j)] = out[n + i];
            }
        }
        (a1, a2)
    }
}

/// `(∂α1/∂q1, ∂α2/∂q1)` (eqs 9, 21) at `q1`, the scenario's reference at
/// `t` and `r̂1` (so `p1 = r̂1 − l1 e1`, (10)): the Jacobians that β1 (after
/// (26)) and μ1 (after (29)) bound, exactly as [`check`] samples them.
pub fn alpha_jacobians(
    p: &Pipeline,
    gains: &Gains,
    q1: &[f64],
    t: f64,
    r1_hat: &[f64],
) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
    let n = p.law.n;
    if q1.len() != n || r1_hat.len() != n {
        return Err(format!(
            "q1 has {} and r1_hat {} entries, need {n}",
            q1.len(),
            r1_hat.len()
        ));
    }
    let model = interpreted::from_pipeline(p);
    let r = reference(&model, t);
    let p1: Vec<f64> = (0..n)
        .map(|i| r1_hat[i] - gains.l1 * (q1[i] - r[0][i]))
        .collect();
    Ok(JacobianTape::new(p)?.jacobians(q1, &r, &p1, gains))
}

fn spectral_norm(m: &DMatrix<f64>) -> f64 {
    if m.iter().any(|x| !x.is_finite()) {
        return f64::NAN;
    }
    m.clone()
        .singular_values()
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// `max over unit x of ‖Σ x_i C_i‖₂`: the spectral norm of the 3-tensor
/// `C_i = C(q, e_i)`, by alternating maximisation (higher-order power
/// method) from the largest slice and from the all-ones direction. A local
/// maximum, so a lower estimate like the sampling around it.
fn tensor_norm(cs: &[DMatrix<f64>]) -> f64 {
    let n = cs.len();
    let slice_norms: Vec<f64> = cs.iter().map(spectral_norm).collect();
    let best = slice_norms.iter().copied().fold(0.0, f64::max);
    if best == 0.0 || n == 1 {
        return best;
    }
    let imax = slice_norms
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let mut starts = vec![vec![0.0; n], vec![1.0 / (n as f64).sqrt(); n]];
    starts[0][imax] = 1.0;
    let mut result = best;
    for mut x in starts {
        let mut last = 0.0;
        for _ in 0..50 {
            let mut a = DMatrix::zeros(n, n);
            for (xi, c) in x.iter().zip(cs) {
                a += c * *xi;
            }
            let svd = a.svd(true, true);
            let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
                break;
            };
            let k = svd
                .singular_values
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, _)| i)
                .unwrap_or(0);
            let s = svd.singular_values[k];
            result = result.max(s);
            let uu = u.column(k);
            let vv = vt.row(k).transpose();
            let mut nx: Vec<f64> = cs.iter().map(|c| uu.dot(&(c * &vv))).collect();
            let l = norm(&nx);
            if l == 0.0 || (s - last).abs() <= 1e-13 * s {
                break;
            }
            nx.iter_mut().for_each(|v| *v /= l);
            x = nx;
            last = s;
        }
    }
    result
}

/// Several objectives evaluated at one point of a box.
type Objectives<'a> = dyn FnMut(&[f64]) -> Result<Vec<f64>, String> + 'a;

/// Maximises `k` objectives over a box: `samples` uniform points (the first
/// half tracked separately), then coordinate ascent from the `refine` best
/// points of each objective.
fn maximise(
    lo: &[f64],
    hi: &[f64],
    k: usize,
    options: &CheckOptions,
    salt: u64,
    f: &mut Objectives,
) -> Result<Vec<Bound>, String> {
    let dim = lo.len();
    let mut rng = Rng(options.seed ^ salt.wrapping_mul(0xD1B5_4A32_D192_ED03));
    let mut best: Vec<Vec<(f64, Vec<f64>)>> = vec![Vec::new(); k];
    let mut half = vec![f64::NEG_INFINITY; k];
    let keep = options.refine.max(1);
    for s in 0..options.samples {
        let x: Vec<f64> = (0..dim)
            .map(|i| lo[i] + (hi[i] - lo[i]) * rng.unit())
            .collect();
        let v = f(&x)?;
        for j in 0..k {
            if !v[j].is_finite() {
                return Err(format!("a sampled bound is not finite at {x:?}"));
            }
            if s < options.samples / 2 {
                half[j] = half[j].max(v[j]);
            }
            let b = &mut best[j];
            if b.len() < keep || v[j] > b[b.len() - 1].0 {
                b.push((v[j], x.clone()));
                b.sort_by(|a, c| c.0.total_cmp(&a.0));
                b.truncate(keep);
            }
        }
    }
    let mut out = Vec::with_capacity(k);
    for j in 0..k {
        let sampled = best[j][0].0;
        let mut value = sampled;
        let mut at = best[j][0].1.clone();
        for (v0, x0) in best[j].iter().take(options.refine) {
            let (v, x) = ascend(lo, hi, *v0, x0.clone(), &mut |x| Ok(f(x)?[j]))?;
            if v > value {
                value = v;
                at = x;
            }
        }
        out.push(Bound {
            value,
            sampled,
            half: half[j],
            at,
        });
    }
    Ok(out)
}

/// Coordinate ascent in a box: steps of 10 % of each range, halved when a
/// full sweep brings nothing, down to 1e-4 of the range or 60 sweeps.
fn ascend(
    lo: &[f64],
    hi: &[f64],
    mut v: f64,
    mut x: Vec<f64>,
    f: &mut dyn FnMut(&[f64]) -> Result<f64, String>,
) -> Result<(f64, Vec<f64>), String> {
    let mut h: Vec<f64> = lo.iter().zip(hi).map(|(l, u)| 0.1 * (u - l)).collect();
    for _ in 0..60 {
        let mut improved = false;
        for i in 0..x.len() {
            if h[i] <= 0.0 {
                continue;
            }
            for dir in [1.0, -1.0] {
                let mut y = x.clone();
                y[i] = (x[i] + dir * h[i]).clamp(lo[i], hi[i]);
                if y[i] == x[i] {
                    continue;
                }
                let fy = f(&y)?;
                if fy.is_finite() && fy > v {
                    v = fy;
                    x = y;
                    improved = true;
                    break;
                }
            }
        }
        if !improved {
            let mut done = true;
            for (hi_, (l, u)) in h.iter_mut().zip(lo.iter().zip(hi)) {
                *hi_ *= 0.5;
                if *hi_ > 1e-4 * (u - l) {
                    done = false;
                }
            }
            if done {
                break;
            }
        }
    }
    Ok((v, x))
}

fn bounds(
    p: &Pipeline,
    model: &SimModel,
    jac: &JacobianTape,
    gains: &Gains,
    options: &CheckOptions,
) -> Result<Bounds, String> {
    let n = p.model.n;
    let (lower, upper, limits_from_model) = match &p.model.limits {
        Some(l) => (l.lower.clone(), l.upper.clone(), true),
        None => (
            vec![-std::f64::consts::PI; n],
            vec![std::f64::consts::PI; n],
            false,
        ),
    };
    let plant = &model.plant;
    // D_M, D_m (P1).
    let mut dbuf = vec![0.0; n * n];
    let mut fd = |q: &[f64]| -> Result<Vec<f64>, String> {
        plant.inertia(q, &mut dbuf);
        let d = DMatrix::from_row_slice(n, n, &dbuf);
        if d.iter().any(|x| !x.is_finite()) {
            return Err(format!("D(q1) is not finite at q1 = {q:?}"));
        }
        let e = SymmetricEigen::new(d).eigenvalues;
        let (lmin, lmax) = e
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if lmin <= 0.0 {
            return Err(format!(
                "D(q1) is not positive definite at q1 = {q:?} (smallest eigenvalue {lmin:e}) inside the joint limits"
            ));
        }
        Ok(vec![lmax, 1.0 / lmin])
    };
    let dv = maximise(&lower, &upper, 2, options, 1, &mut fd)?;
    // C_M (P2).
    let mut cbuf = vec![0.0; n * n];
    let mut fc = |q: &[f64]| -> Result<Vec<f64>, String> {
        let mut cs = Vec::with_capacity(n);
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            plant.coriolis(q, &e, &mut cbuf);
            if cbuf.iter().any(|x| !x.is_finite()) {
                return Err(format!("C(q1, e_{i}) is not finite at q1 = {q:?}"));
            }
            cs.push(DMatrix::from_row_slice(n, n, &cbuf));
        }
        Ok(vec![tensor_norm(&cs)])
    };
    let cv = maximise(&lower, &upper, 1, options, 2, &mut fc)?;
    // P_M (A2), exact from the corners.
    let p_max = lower
        .iter()
        .zip(&upper)
        .map(|(l, u)| (l * l).max(u * u))
        .sum::<f64>()
        .sqrt();
    // d_0..d_4 (A1) on a grid.
    let duration = model.scenario.duration;
    let d_grid = ((duration * 2000.0).ceil() as usize).clamp(2001, 200_001);
    let mut d = [0.0f64; 5];
    for k in 0..d_grid {
        let t = duration * k as f64 / (d_grid - 1) as f64;
        let r = reference(model, t);
        for i in 0..5 {
            d[i] = d[i].max(norm(&r[i]));
        }
    }
    // β1, μ1: q1 in the box, t in [0, duration], r̂1 in the ball ‖r̂1‖ ≤ V_M.
    let v_m = start(model, gains).2;
    let mut lo = lower.clone();
    let mut hi = upper.clone();
    lo.push(0.0);
    hi.push(duration);
    lo.extend(std::iter::repeat_n(-v_m, n));
    hi.extend(std::iter::repeat_n(v_m, n));
    let mut fj = |x: &[f64]| -> Result<Vec<f64>, String> {
        let q = &x[..n];
        let r = reference(model, x[n]);
        let mut r1 = x[n + 1..].to_vec();
        let l = norm(&r1);
        if l > v_m {
            r1.iter_mut().for_each(|v| *v *= v_m / l);
        }
        let p1: Vec<f64> = (0..n)
            .map(|i| r1[i] - gains.l1 * (q[i] - r[0][i]))
            .collect();
        let (a1, a2) = jac.jacobians(q, &r, &p1, gains);
        Ok(vec![spectral_norm(&a1), spectral_norm(&a2)])
    };
    let jv = maximise(&lo, &hi, 2, options, 3, &mut fj)?;
    let lambda_k = model
        .plant
        .stiffness()
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let lambda_jb = model
        .plant
        .actuator_damping()
        .iter()
        .zip(model.plant.actuator_inertia())
        .map(|(b, j)| b / j)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut dv = dv.into_iter();
    let mut jv = jv.into_iter();
    let c_max = cv.into_iter().next().unwrap_or_else(|| Bound::exact(0.0));
    Ok(Bounds {
        lower,
        upper,
        limits_from_model,
        d_max: dv.next().unwrap_or_else(|| Bound::exact(f64::NAN)),
        d_min_inv: dv.next().unwrap_or_else(|| Bound::exact(f64::NAN)),
        c_max,
        p_max,
        d,
        d_grid,
        beta1: jv.next().unwrap_or_else(|| Bound::exact(f64::NAN)),
        mu1: jv.next().unwrap_or_else(|| Bound::exact(f64::NAN)),
        lambda_k,
        lambda_jb,
    })
}

/// `(‖e1(0)‖, ‖r1(0)‖, V_M)` at the scenario's start (16), (30):
/// `V_M = d1 + ‖r1(0)‖ + λ1 ‖e1(0)‖` with `d1` the max of `‖q̇1d‖` on the grid
/// — here recomputed on the same grid as [`Bounds::d`].
fn start(model: &SimModel, gains: &Gains) -> (f64, f64, f64) {
    let s = &model.scenario;
    let r = reference(model, 0.0);
    let n = r[0].len();
    let e1: Vec<f64> = (0..n).map(|i| s.q1[i] - r[0][i]).collect();
    let r1: Vec<f64> = (0..n)
        .map(|i| s.dq1[i] - r[1][i] + gains.lambda1 * e1[i])
        .collect();
    let duration = s.duration;
    let grid = ((duration * 2000.0).ceil() as usize).clamp(2001, 200_001);
    let d1 = (0..grid)
        .map(|k| norm(&reference(model, duration * k as f64 / (grid - 1) as f64)[1]))
        .fold(0.0, f64::max);
    let (e, rr) = (norm(&e1), norm(&r1));
    (e, rr, d1 + rr + gains.lambda1 * e)
}

/// The conditions at the end of section 3, exactly as printed, with γ = 1.
fn certificate(model: &SimModel, b: &Bounds, g: &Gains) -> Certificate {
    let (e1_0, r1_0, v_m) = start(model, g);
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
    Certificate {
        gamma: GAMMA,
        e1_0,
        r1_0,
        v_m,
        start_in_region: true,
        sigma,
        conditions,
        eta,
        kd_dm: kd * dmi,
    }
}

/// The actuator position that makes the link follow the reference exactly:
/// `x1*(t) = q1d + K⁻¹(D(q1d) q̈1d + C(q1d, q̇1d) q̇1d + g(q1d))` (from (3)).
fn x1_star(model: &SimModel, t: f64) -> Vec<f64> {
    let n = model.plant.n();
    let r = reference(model, t);
    let mut d = vec![0.0; n * n];
    let mut c = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    model.plant.inertia(&r[0], &mut d);
    model.plant.coriolis(&r[0], &r[1], &mut c);
    model.plant.gravity(&r[0], &mut g);
    let k = model.plant.stiffness();
    (0..n)
        .map(|i| {
            let mut s = g[i];
            for j in 0..n {
                s += d[i * n + j] * r[2][j] + c[i * n + j] * r[1][j];
            }
            r[0][i] + s / k[i]
        })
        .collect()
}

/// The operating point `s*(t)` and its time derivative `ṡ*(t)`, both
/// `[q1, q̇1, x1, x2, p1, p2]`: q1 = q1d, q̇1 = q̇1d, x1 = x1*(t) (see
/// [`x1_star`]), x2 = ẋ1*, p1 = 0 (r̂1 = r1 = 0, e1 = 0), p2 = x2 − l2 x1.
/// ẋ1* and ẍ1* by fourth-order central differences in t (h = 1e-3 and
/// 5e-3 s).
pub fn operating_point(model: &SimModel, gains: &Gains, t: f64) -> (Vec<f64>, Vec<f64>) {
    let n = model.plant.n();
    let r = reference(model, t);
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
    s.extend(&r[0]);
    s.extend(&r[1]);
    s.extend(&x0);
    s.extend(&dx);
    s.extend(std::iter::repeat_n(0.0, n));
    s.extend((0..n).map(|i| dx[i] - gains.l2 * x0[i]));
    let mut ds = Vec::with_capacity(6 * n);
    ds.extend(&r[1]);
    ds.extend(&r[2]);
    ds.extend(&dx);
    ds.extend(&ddx);
    ds.extend(std::iter::repeat_n(0.0, n));
    ds.extend((0..n).map(|i| ddx[i] - gains.l2 * dx[i]));
    (s, ds)
}

fn field(model: &SimModel, gains: &Gains, t: f64, s: &[f64]) -> Result<Vec<f64>, String> {
    let mut out = vec![0.0; s.len()];
    closed_loop_derivative(model, *gains, t, s, &mut out)
        .map_err(|e| format!("closed-loop vector field at t = {t}: {e}"))?;
    if out.iter().any(|x| !x.is_finite()) {
        return Err(format!("closed-loop vector field is not finite at t = {t}"));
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
) -> Result<DMatrix<f64>, String> {
    central_differences(s, rel, |y| field(model, gains, t, y))
}

/// The Jacobian of `f` at `s` by central differences, step
/// `rel · max(|s_j|, 1)` per component.
fn central_differences(
    s: &[f64],
    rel: f64,
    mut f: impl FnMut(&[f64]) -> Result<Vec<f64>, String>,
) -> Result<DMatrix<f64>, String> {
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

/// Diagonal similarity scaling by powers of 2 (Parlett–Reinsch balancing):
/// same eigenvalues, better conditioned for the QR iteration.
fn balance(a: &mut DMatrix<f64>) {
    let m = a.nrows();
    for _ in 0..100 {
        let mut done = true;
        for i in 0..m {
            let c: f64 = (0..m).filter(|&k| k != i).map(|k| a[(k, i)].abs()).sum();
            let r: f64 = (0..m).filter(|&k| k != i).map(|k| a[(i, k)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc >= rr * 2.0 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if (c + r) * 0.95 > cc + rr {
                done = false;
                for k in 0..m {
                    a[(i, k)] /= f;
                    a[(k, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Largest real part of the eigenvalues of `a` and the |imaginary part| there.
fn max_real_eigenvalue(mut a: DMatrix<f64>) -> Result<(f64, f64), String> {
    if a.iter().any(|x| !x.is_finite()) {
        return Err("the linearised closed loop is not finite".into());
    }
    balance(&mut a);
    let schur = Schur::try_new(a, f64::EPSILON, 100_000)
        .ok_or("the eigenvalue iteration (Schur) did not converge")?;
    let ev = schur.complex_eigenvalues();
    ev.iter()
        .map(|z| (z.re, z.im.abs()))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .ok_or_else(|| "no eigenvalues".to_string())
}

/// Largest modulus of the eigenvalues of `a`.
fn spectral_radius(mut a: DMatrix<f64>) -> Result<f64, String> {
    if a.iter().any(|x| !x.is_finite()) {
        return Err("the linearised sampled-data loop is not finite".into());
    }
    balance(&mut a);
    let schur = Schur::try_new(a, f64::EPSILON, 100_000)
        .ok_or("the eigenvalue iteration (Schur) did not converge")?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max))
}

/// Largest RK4 step inside one sampling period, s.
pub const SAMPLED_RK4_STEP: f64 = 1e-4;

/// `∂Φ/∂s` of one sampled period at (t, s) by central differences.
fn sampled_jacobian(
    model: &SimModel,
    gains: &Gains,
    t: f64,
    period: f64,
    substeps: usize,
    s: &[f64],
    rel: f64,
) -> Result<DMatrix<f64>, String> {
    let m = s.len();
    let map = |y: &[f64]| -> Result<Vec<f64>, String> {
        let mut out = vec![0.0; m];
        sampled_map(model, *gains, t, period, substeps, y, &mut out)
            .map_err(|e| format!("sampled-data map at t = {t}: {e}"))?;
        if out.iter().any(|x: &f64| !x.is_finite()) {
            return Err(format!("sampled-data map is not finite at t = {t}"));
        }
        Ok(out)
    };
    central_differences(s, rel, map)
}

/// The sampled-data loop at `rate_hz` linearised at `times` equally spaced
/// sample times over the scenario (see [`SampledLinearisation`]).
pub fn linearise_sampled(
    model: &SimModel,
    gains: &Gains,
    rate_hz: f64,
    times: usize,
) -> Result<SampledLinearisation, String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(format!("--rate {rate_hz}: need a rate > 0 Hz"));
    }
    if times == 0 {
        return Err("need at least one linearisation time".into());
    }
    let period = 1.0 / rate_hz;
    let substeps = ((period / SAMPLED_RK4_STEP).ceil() as usize).clamp(1, 100_000);
    let duration = model.scenario.duration;
    let mut out = Vec::with_capacity(times);
    for k in 0..times {
        let t = if times == 1 {
            0.0
        } else {
            duration * k as f64 / (times - 1) as f64
        };
        let (s, _) = operating_point(model, gains, t);
        let jac = |rel| sampled_jacobian(model, gains, t, period, substeps, &s, rel);
        let radius = spectral_radius(jac(JACOBIAN_STEP)?)?;
        let fine = spectral_radius(jac(JACOBIAN_STEP / 10.0)?)?;
        out.push(SampledTime {
            t,
            radius,
            step_change_abs: (radius - fine).abs(),
        });
    }
    Ok(SampledLinearisation {
        rate_hz,
        substeps,
        times: out,
    })
}

/// Step of the central differences, relative to `max(|s_j|, 1)`.
pub const JACOBIAN_STEP: f64 = 1e-5;

/// The frozen-time linearisations at `times` equally spaced times over the
/// scenario (both ends included).
pub fn linearise(model: &SimModel, gains: &Gains, times: usize) -> Result<Linearisation, String> {
    if times == 0 {
        return Err("need at least one linearisation time".into());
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
        let (s, ds) = operating_point(model, gains, t);
        let f = field(model, gains, t, &s)?;
        let diff: Vec<f64> = f.iter().zip(&ds).map(|(a, b)| a - b).collect();
        let residual = norm(&diff) / norm(&ds).max(1.0);
        let (max_re, im_at_max) =
            max_real_eigenvalue(jacobian(model, gains, t, &s, JACOBIAN_STEP)?)?;
        let (fine, _) = max_real_eigenvalue(jacobian(model, gains, t, &s, JACOBIAN_STEP / 10.0)?)?;
        let step_change_abs = (max_re - fine).abs();
        out.push(FrozenTime {
            t,
            max_re,
            im_at_max,
            residual,
            step_change: step_change_abs / max_re.abs().max(1e-9),
            step_change_abs,
        });
    }
    Ok(Linearisation {
        states: 6 * n,
        times: out,
    })
}

fn g4(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if x.abs() >= 1e5 || x.abs() < 1e-3 {
        format!("{x:.4e}")
    } else {
        format!("{:.5}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.bounds;
        let c = &self.certificate;
        let o = &self.options;
        let g = &self.gains;
        writeln!(
            f,
            "\ngains: lambda1 = {}, kd = {}, l1 = {}, k1 = {}, k2 = {}, l2 = {}",
            g4(g.lambda1),
            g4(g.kd),
            g4(g.l1),
            g4(g.k1),
            g4(g.k2),
            g4(g.l2)
        )?;
        writeln!(
            f,
            "\nbounds (paper P1, P2, A1, A2, after (26) and (29)) over {}:",
            if b.limits_from_model {
                "the model's joint limits"
            } else {
                "[-pi, pi] per joint (the model has no [limits])"
            }
        )?;
        writeln!(
            f,
            "  sampled with {} seeded random points (seed {}) per bound, best {} refined by coordinate ascent.",
            o.samples, o.seed, o.refine
        )?;
        writeln!(
            f,
            "  Sampled maxima are LOWER estimates of the true suprema: the certificate below is optimistic."
        )?;
        writeln!(
            f,
            "  {:<8} {:>12} {:>12} {:>12}  what",
            "bound", "value", "N/2 -> N", "refined"
        )?;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, x: &Bound, what: &str| {
            writeln!(
                f,
                "  {:<8} {:>12} {:>11.2}% {:>11.2}%  {what}",
                name,
                g4(x.value),
                100.0 * x.growth(),
                100.0 * x.refined()
            )
        };
        row(f, "D_M", &b.d_max, "max ||D(q1)||_2")?;
        row(f, "D_m", &b.d_min_inv, "max ||D(q1)^-1||_2 = 1/min eig D")?;
        row(f, "C_M", &b.c_max, "max ||C(q1, x)||_2 over unit x")?;
        row(
            f,
            "beta1",
            &b.beta1,
            "max ||d alpha1/d q1||_2 (q1 in box, t in scenario, ||r1_hat|| <= V_M)",
        )?;
        row(
            f,
            "mu1",
            &b.mu1,
            "max ||d alpha2/d q1||_2 (same domain; x1, p1, reference fixed)",
        )?;
        writeln!(f, "  {:<8} {:>12}  exact (box corners)", "P_M", g4(b.p_max))?;
        writeln!(
            f,
            "  d0..d4   {}  (grid of {} points over the scenario)",
            b.d.iter().map(|x| g4(*x)).collect::<Vec<_>>().join(", "),
            b.d_grid
        )?;
        writeln!(
            f,
            "  lambda_max^K = {}, lambda_max^(J^-1 B) = {}",
            g4(b.lambda_k),
            g4(b.lambda_jb)
        )?;
        writeln!(f, "\nthe paper's sufficient conditions (end of section 3):")?;
        writeln!(
            f,
            "  start: ||e1(0)|| = {}, ||r1(0)|| = {}; V_M = d1 + ||r1(0)|| + lambda1 ||e1(0)|| = {} (smallest V_M with the start in D_R, (30): {})",
            g4(c.e1_0),
            g4(c.r1_0),
            g4(c.v_m),
            if c.start_in_region { "holds" } else { "fails" }
        )?;
        writeln!(
            f,
            "  gamma = {} (the printed kappa2 has -1/2 where V1's derivation has -gamma/2); sigma = gamma - C_M V_M / 2 = {} ({})",
            g4(c.gamma),
            g4(c.sigma),
            if c.sigma > 0.0 { "> 0" } else { "<= 0: fails" }
        )?;
        writeln!(
            f,
            "  {:<8} {:>12} {:>12} {:>12}  {:>12}",
            "gain", "actual", "need (eta=0)", "per unit eta", "largest eta"
        )?;
        for k in &c.conditions {
            writeln!(
                f,
                "  {:<8} {:>12} {:>12} {:>12}  {:>12}{}",
                k.gain,
                g4(k.actual),
                g4(k.required),
                g4(k.slope),
                g4(k.eta_max()),
                if k.holds() { "" } else { "  FAILS" }
            )?;
        }
        writeln!(
            f,
            "  simple comparison: l1 = {} {} kd*D_m = {}",
            g4(g.l1),
            if g.l1 >= c.kd_dm { ">=" } else { "<" },
            g4(c.kd_dm)
        )?;
        match c.eta {
            Some(eta) => writeln!(
                f,
                "  certified: eta = {} (exponential rate of (30)'s V3 bound, from sampled bounds; indicative: the paper's (14) drops a D^-1 K z1 term)",
                g4(eta)
            )?,
            None => {
                let failing: Vec<&str> = c.failing().iter().map(|k| k.gain).collect();
                let mut why = Vec::new();
                if c.sigma <= 0.0 {
                    why.push("sigma <= 0".to_string());
                }
                if !failing.is_empty() {
                    why.push(format!("failing: {}", failing.join(", ")));
                }
                writeln!(
                    f,
                    "  the paper's sufficient conditions do not certify these gains ({})",
                    why.join("; ")
                )?
            }
        }
        let l = &self.linearisation;
        let w = l.worst();
        writeln!(
            f,
            "\nlinearised closed loop ({} states: plant q1, dq1, x1, x2 and observers p1, p2) along the reference at {} times:",
            l.states,
            l.times.len()
        )?;
        writeln!(
            f,
            "  {:>8} {:>14} {:>12} {:>12} {:>12}",
            "t", "max Re(eig)", "|Im| there", "residual", "h vs h/10"
        )?;
        for ft in &l.times {
            writeln!(
                f,
                "  {:>8.3} {:>14.6e} {:>12} {:>12.2e} {:>12.2e}",
                ft.t,
                ft.max_re,
                g4(ft.im_at_max),
                ft.residual,
                ft.step_change
            )?;
        }
        writeln!(
            f,
            "  operating point residual ||f(t, s*) - ds*/dt|| / max(||ds*/dt||, 1) <= {:.2e}; Jacobian step change (relative, max Re) <= {:.2e}",
            l.max_residual(),
            l.max_step_change()
        )?;
        match l.verdict() {
            Verdict::Unstable if l.unstable_times() == l.times.len() => writeln!(
                f,
                "  verdict: locally unstable along the reference (max Re lambda = {:.4e} > 0 at t = {}; > 0 at every sampled time): these gains cannot work",
                w.max_re,
                g4(w.t)
            )?,
            Verdict::Unstable => writeln!(
                f,
                "  verdict: locally unstable along the reference (max Re lambda = {:.4e} > 0 at t = {}; > 0 at {} of {} sampled times): errors grow while it is positive and decay while it is negative; unless the decay wins every period these gains cannot work, and even then small errors burst (planar3 with kd = 7, measured: 1e-13 -> 1e-7 rad in 3 s): do not rely on them",
                w.max_re,
                g4(w.t),
                l.unstable_times(),
                l.times.len()
            )?,
            Verdict::Stable => writeln!(
                f,
                "  verdict: locally stable at all sampled times (max Re lambda = {:.4e} at t = {}; frozen-time linearisation; sufficient neither for local nor global stability of the time-varying loop, but a positive value is a reliable warning)",
                w.max_re,
                g4(w.t)
            )?,
            Verdict::Undecided => writeln!(
                f,
                "  verdict: undecided (max Re lambda = {:.4e} at t = {} is within the finite-difference error of 0)",
                w.max_re,
                g4(w.t)
            )?,
        }
        if let Some(sl) = &self.sampled {
            writeln!(
                f,
                "\nsampled-data loop at {} Hz (law on exact samples, u held, observers by forward Euler: Controller::step), one period linearised along the reference at {} times (plant by RK4, {} steps per period):",
                g4(sl.rate_hz),
                sl.times.len(),
                sl.substeps
            )?;
            writeln!(
                f,
                "  {:>8} {:>16} {:>12}",
                "t", "spectral radius", "h vs h/10"
            )?;
            for ft in &sl.times {
                writeln!(
                    f,
                    "  {:>8.3} {:>16.9} {:>12.2e}",
                    ft.t, ft.radius, ft.step_change_abs
                )?;
            }
            let w = sl.worst();
            match sl.verdict() {
                Verdict::Unstable => writeln!(
                    f,
                    "  verdict: locally unstable at {} Hz (spectral radius {:.6} > 1 at t = {}; > 1 at {} of {} sampled times): sample faster or lower the gains",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t),
                    sl.unstable_times(),
                    sl.times.len()
                )?,
                Verdict::Stable => writeln!(
                    f,
                    "  verdict: locally stable at {} Hz at all sampled times (largest spectral radius {:.6} at t = {}; frozen-time, like the continuous one)",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t)
                )?,
                Verdict::Undecided => writeln!(
                    f,
                    "  verdict: undecided at {} Hz (spectral radius {:.6} at t = {} is within the finite-difference error of 1)",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t)
                )?,
            }
        }
        Ok(())
    }
}
