//! The constants of the paper's properties and assumptions (P1, P2, A1,
//! A2) and the derivative bounds β1, μ1, as sampled maxima over the joint
//! limits (lower estimates of the suprema the paper needs), and the
//! Jacobians `∂α1/∂q1`, `∂α2/∂q1` they bound.

use crate::Gains;
use fjgen::generate::Pipeline;
use fjgen::sym::{Graph, Id, Tape};
use nalgebra::{DMatrix, SymmetricEigen};

use super::{CheckError, CheckOptions, norm};
use crate::{SimModel, interpreted};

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
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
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

/// `∂α1/∂q1 · w` and `∂α2/∂q1 · w` on the graph, with the symbol slots of
/// their arguments.
pub(crate) struct JacobianTape {
    n: usize,
    tape: Tape,
    symbols: usize,
    q1: Vec<usize>,
    x1: Vec<usize>,
    p1: Vec<usize>,
    reference: [Vec<usize>; 5],
    gains: [Vec<usize>; 6],
    w: Vec<usize>,
}

impl JacobianTape {
    pub(crate) fn new(p: &Pipeline) -> Result<JacobianTape, CheckError> {
        let n = p.law.n;
        let mut g: Graph = p.graph.clone();
        let x = &p.law.inputs;
        let w: Vec<Id> = (0..n)
            .map(|i| g.symbol(&format!("__check_direction_{i}")))
            .collect();
        let seeds: Vec<(Id, Id)> = x.q1.iter().copied().zip(w.iter().copied()).collect();
        let j1 = g.jvp(&p.law.alpha1, &seeds);
        let j2 = g.jvp(&p.law.alpha2, &seeds);
        let outs: Vec<Id> = j1.into_iter().chain(j2).collect();
        let tape = Tape::new(&g, &outs);
        let slot = |id: Id| -> Result<usize, CheckError> {
            g.symbol_of(id)
                .map(|s| s as usize)
                .ok_or(CheckError::NotASymbol)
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
                let [a, b, c, d, e, f] = p.law.gains.clone().to_array();
                [
                    slots(&a)?,
                    slots(&b)?,
                    slots(&c)?,
                    slots(&d)?,
                    slots(&e)?,
                    slots(&f)?,
                ]
            },
            w: slots(&w)?,
        })
    }

    /// `(∂α1/∂q1, ∂α2/∂q1)` at q1, the reference `r`, p1 (x1 = q1: ∂α2/∂q1
    /// does not depend on x1).
    fn jacobians(
        &self,
        q1: &[f64],
        r: &crate::Sample,
        p1: &[f64],
        gains: &Gains,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n;
        let mut v = vec![0.0; self.symbols];
        let parts = r.as_ref::<[f64]>().to_array();
        for i in 0..n {
            v[self.q1[i]] = q1[i];
            v[self.x1[i]] = q1[i];
            v[self.p1[i]] = p1[i];
            for (slots, part) in self.reference.iter().zip(parts) {
                v[slots[i]] = part[i];
            }
        }
        for (slots, values) in self.gains.iter().zip(gains.as_ref::<[f64]>().to_array()) {
            for (&s, &g) in slots.iter().zip(values) {
                v[s] = g;
            }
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
/// (26)) and μ1 (after (29)) bound, exactly as [`check`](fn@super::check) samples them.
pub fn alpha_jacobians(
    p: &Pipeline,
    gains: &Gains,
    q1: &[f64],
    t: f64,
    r1_hat: &[f64],
) -> Result<(DMatrix<f64>, DMatrix<f64>), CheckError> {
    let n = p.law.n;
    if q1.len() != n || r1_hat.len() != n {
        return Err(CheckError::Length {
            q1: q1.len(),
            r1_hat: r1_hat.len(),
            n,
        });
    }
    let model = interpreted::from_pipeline(p);
    let r = model.reference(t);
    let mut p1 = vec![0.0; n];
    fjctrl::step::p1_for(gains, q1, &r.q1d, r1_hat, &mut p1);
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
type Objectives<'a> = dyn FnMut(&[f64]) -> Result<Vec<f64>, CheckError> + 'a;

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
) -> Result<Vec<Bound>, CheckError> {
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
                return Err(CheckError::BoundNotFinite(x));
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
    f: &mut dyn FnMut(&[f64]) -> Result<f64, CheckError>,
) -> Result<(f64, Vec<f64>), CheckError> {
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

/// The bounds for `gains` over the model's joint limits (or `[−π, π]`).
pub(crate) fn bounds(
    p: &Pipeline,
    model: &SimModel,
    jac: &JacobianTape,
    gains: &Gains,
    options: &CheckOptions,
) -> Result<Bounds, CheckError> {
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
    let mut fd = |q: &[f64]| -> Result<Vec<f64>, CheckError> {
        plant.inertia(q, &mut dbuf);
        let d = DMatrix::from_row_slice(n, n, &dbuf);
        if d.iter().any(|x| !x.is_finite()) {
            return Err(CheckError::InertiaNotFinite(q.to_vec()));
        }
        let e = SymmetricEigen::new(d).eigenvalues;
        let (lmin, lmax) = e
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if lmin <= 0.0 {
            return Err(CheckError::NotPositiveDefinite {
                q1: q.to_vec(),
                eigenvalue: lmin,
            });
        }
        Ok(vec![lmax, 1.0 / lmin])
    };
    let dv = maximise(&lower, &upper, 2, options, 1, &mut fd)?;
    // C_M (P2).
    let mut cbuf = vec![0.0; n * n];
    let mut fc = |q: &[f64]| -> Result<Vec<f64>, CheckError> {
        let mut cs = Vec::with_capacity(n);
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            plant.coriolis(q, &e, &mut cbuf);
            if cbuf.iter().any(|x| !x.is_finite()) {
                return Err(CheckError::CoriolisNotFinite {
                    column: i,
                    q1: q.to_vec(),
                });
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
        let r = model.reference(t);
        for (d, part) in d.iter_mut().zip(r.to_array()) {
            *d = d.max(norm(&part));
        }
    }
    // β1, μ1: q1 in the box, t in [0, duration], r̂1 in the ball ‖r̂1‖ ≤ V_M.
    let v_m = super::certificate::start(model, gains).2;
    let mut lo = lower.clone();
    let mut hi = upper.clone();
    lo.push(0.0);
    hi.push(duration);
    lo.extend(std::iter::repeat_n(-v_m, n));
    hi.extend(std::iter::repeat_n(v_m, n));
    let mut fj = |x: &[f64]| -> Result<Vec<f64>, CheckError> {
        let q = &x[..n];
        let r = model.reference(x[n]);
        let mut r1 = x[n + 1..].to_vec();
        let l = norm(&r1);
        if l > v_m {
            r1.iter_mut().for_each(|v| *v *= v_m / l);
        }
        let mut p1 = vec![0.0; n];
        fjctrl::step::p1_for(gains, q, &r.q1d, &r1, &mut p1);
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
