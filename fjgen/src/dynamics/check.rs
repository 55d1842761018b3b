//! Physical checks of an arm: D symmetric and positive definite, a given C
//! of Christoffel form (Property P3, which the stability proof relies on).

use rand::{RngExt, SeedableRng};
use rand_xoshiro::SplitMix64;

use super::{Arm, CoriolisSource, christoffel};
use crate::model::{InertiaForm, Model, ModelError, ModelErrors};
use crate::sym::{Graph, Id, Tape};

/// Configurations sampled when a check needs numbers.
pub const SAMPLES: usize = 256;

/// Relative tolerance of numerical comparisons.
const REL_TOL: f64 = 1e-9;

/// The sampling generator: seeded SplitMix64, so that the checks and their
/// messages (which quote the failing configuration) are the same on every
/// run and platform.
fn sampler(seed: u64) -> SplitMix64 {
    SplitMix64::seed_from_u64(seed)
}

/// Joint configurations within the limits (±π where none are given): the
/// corners' midpoint, the limits themselves, then seeded random points.
pub fn sample_configurations(arm: &Arm, count: usize) -> Vec<Vec<f64>> {
    let bounds: Vec<(f64, f64)> = arm
        .limits
        .clone()
        .unwrap_or_else(|| vec![(-std::f64::consts::PI, std::f64::consts::PI); arm.n]);
    let mut out = Vec::with_capacity(count);
    out.push(bounds.iter().map(|(l, u)| 0.5 * (l + u)).collect());
    out.push(bounds.iter().map(|(l, _)| *l).collect());
    out.push(bounds.iter().map(|(_, u)| *u).collect());
    let mut rng = sampler(0x5EED_F1E7);
    while out.len() < count {
        out.push(
            bounds
                .iter()
                .map(|(l, u)| l + (u - l) * rng.random::<f64>())
                .collect(),
        );
    }
    out
}

/// Cholesky factorisation in place; `Err(k)` when the k-th pivot is not
/// positive (or not finite).
fn cholesky(a: &mut [Vec<f64>]) -> Result<(), usize> {
    let n = a.len();
    for j in 0..n {
        let d = a[j][j] - a[j][..j].iter().map(|x| x * x).sum::<f64>();
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return Err(j);
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..n {
            let s = a[i][j]
                - a[i][..j]
                    .iter()
                    .zip(&a[j][..j])
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
            a[i][j] = s / d;
        }
    }
    Ok(())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL_TOL * a.abs().max(b.abs()).max(1.0)
}

fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", parts.join(", "))
}

struct Evaluator {
    tape: Tape,
    values: Vec<f64>,
    q: Vec<usize>,
    dq: Vec<usize>,
}

impl Evaluator {
    fn new(g: &Graph, arm: &Arm, outputs: &[Id]) -> Self {
        let mut values = vec![0.0; g.symbol_count()];
        for (_, s, v) in &arm.params {
            values[g.symbol_of(*s).unwrap_or(0) as usize] = *v;
        }
        let idx = |ids: &[Id]| {
            ids.iter()
                .map(|&s| g.symbol_of(s).unwrap_or(0) as usize)
                .collect()
        };
        Evaluator {
            tape: Tape::new(g, outputs),
            values,
            q: idx(&arm.q),
            dq: idx(&arm.dq),
        }
    }

    fn eval(&mut self, q: &[f64], dq: &[f64]) -> Vec<f64> {
        for (k, &i) in self.q.iter().enumerate() {
            self.values[i] = q[k];
        }
        for (k, &i) in self.dq.iter().enumerate() {
            self.values[i] = dq[k];
        }
        self.tape.eval(&self.values)
    }
}

/// Where D's k-th diagonal entry was written: the entry, or the k-th link
/// of a chain.
fn diagonal_span(model: &Model, k: usize) -> crate::model::FileSpan {
    match &model.chain {
        Some(c) => c.joints.get(k).map_or(c.span.clone(), |j| j.span.clone()),
        None => model.inertia[k][k].span.clone(),
    }
}

/// Runs every physical check of the arm of `model`; all failures are
/// reported, each pointing at the entry of the file it is about.
#[allow(clippy::needless_range_loop)] // matrix indices read best as indices
pub fn check_arm(g: &mut Graph, model: &Model, arm: &Arm) -> Result<(), ModelErrors> {
    let n = arm.n;
    let mut errors: Vec<ModelError> = Vec::new();
    let configs = sample_configurations(arm, SAMPLES);
    let mut rng = sampler(0xC0FF_EE00);
    let velocities: Vec<Vec<f64>> = configs
        .iter()
        .map(|_| (0..n).map(|_| 4.0 * rng.random::<f64>() - 2.0).collect())
        .collect();

    // D, g and C finite at the samples: a parameter value can make an
    // expression divide by zero or overflow (`q1/(a5 − 45.366)` with
    // a5 = 45.366, `q1^(1e307·a5)`), which the file checks cannot see.
    {
        let entries: Vec<(&str, usize, Option<usize>, Id)> = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| ("D", i, Some(j), arm.inertia[i][j]))
            .chain((0..n).map(|i| ("g", i, None, arm.gravity[i])))
            .chain(
                (0..n)
                    .flat_map(|i| (0..n).map(move |j| (i, j)))
                    .map(|(i, j)| ("C", i, Some(j), arm.coriolis[i][j])),
            )
            .collect();
        let ids: Vec<Id> = entries.iter().map(|e| e.3).collect();
        let mut ev = Evaluator::new(g, arm, &ids);
        let bad = configs.iter().zip(&velocities).find_map(|(q, dq)| {
            let v = ev.eval(q, dq);
            v.iter()
                .position(|x| !x.is_finite())
                .map(|k| (k, v[k], q.clone(), dq.clone()))
        });
        if let Some((k, value, q, dq)) = bad {
            let (what, i, j, _) = entries[k];
            let name = match j {
                Some(j) => format!("{what}[{}][{}]", i + 1, j + 1),
                None => format!("{what}[{}]", i + 1),
            };
            let span = match (model.chain.as_ref(), what, j) {
                (Some(c), _, _) => c.span.clone(),
                (None, "D", Some(j)) => model.inertia[i][j].span.clone(),
                (None, "g", _) => model.gravity[i].span.clone(),
                (None, _, Some(j)) => match &model.coriolis {
                    Some(c) => c[i][j].span.clone(),
                    None => model.inertia[i][j].span.clone(),
                },
                (None, _, None) => model.spans.inertia.clone(),
            };
            let at = if what == "C" {
                format!("q = {}, dq = {}", fmt_vec(&q), fmt_vec(&dq))
            } else {
                format!("q = {}", fmt_vec(&q))
            };
            errors.push(
                model
                    .error(
                        span,
                        format!("{name} is not finite with these parameter values"),
                        format!("{name} = {value} at {at}"),
                    )
                    .with_help("a parameter makes this expression divide by zero or overflow (check the [parameters] it uses)"),
            );
            return Err(ModelErrors::new(errors));
        }
    }

    // D symmetric: proven by expansion, else compared at samples.
    if model.inertia_form == InertiaForm::Full && model.chain.is_none() {
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (arm.inertia[i][j], arm.inertia[j][i]);
                if g.provably_equal(a, b) {
                    continue;
                }
                let mut ev = Evaluator::new(g, arm, &[a, b]);
                let bad = configs.iter().find_map(|q| {
                    let v = ev.eval(q, &vec![0.0; n]);
                    (!close(v[0], v[1])).then(|| (q.clone(), v))
                });
                if let Some((q, v)) = bad {
                    errors.push(
                        model
                            .error(
                                model.inertia[j][i].span.clone(),
                                format!("inertia matrix D is not symmetric: D[{}][{}] ≠ D[{}][{}]", j + 1, i + 1, i + 1, j + 1),
                                format!("D[{}][{}] = {:.6} at q = {}", j + 1, i + 1, v[1], fmt_vec(&q)),
                            )
                            .with_secondary(model.inertia[i][j].span.clone(), format!("D[{}][{}] = {:.6} there", i + 1, j + 1, v[0]))
                            .with_help("a link inertia matrix is symmetric; give the upper triangle only (rows of lengths n, n−1, …, 1) to have it mirrored"),
                    );
                }
            }
        }
    }

    // A non-symmetric D has no meaningful Christoffel form: report only that.
    let symmetric = errors.is_empty();

    // D positive definite at sampled configurations within the limits.
    if errors.is_empty() {
        let flat: Vec<Id> = arm.inertia.iter().flatten().copied().collect();
        let mut ev = Evaluator::new(g, arm, &flat);
        let zero = vec![0.0; n];
        for q in &configs {
            let v = ev.eval(q, &zero);
            let mut m: Vec<Vec<f64>> = v.chunks(n).map(<[f64]>::to_vec).collect();
            // symmetrise from the upper triangle, as the controller will see it
            for i in 0..n {
                for j in 0..i {
                    let upper = m[j][i];
                    m[i][j] = upper;
                }
            }
            if let Err(k) = cholesky(&mut m) {
                let where_ = if model.limits.is_some() {
                    "within the joint limits"
                } else {
                    "within ±π (no limits given)"
                };
                // Point at the diagonal entry whose pivot fails.
                let label = if k == 0 {
                    format!(
                        "D[1][1] = {:.6} at q = {}, but must be > 0",
                        v[0],
                        fmt_vec(q)
                    )
                } else {
                    format!(
                        "the leading {}×{} block of D, up to D[{}][{}], is not positive definite at q = {}",
                        k + 1,
                        k + 1,
                        k + 1,
                        k + 1,
                        fmt_vec(q)
                    )
                };
                errors.push(
                    model
                        .error(diagonal_span(model, k), "inertia matrix D(q) is not positive definite", label)
                        .with_note(format!(
                            "checked at {SAMPLES} configurations {where_}; the first failure is shown (Cholesky pivot {} is not positive)",
                            k + 1
                        ))
                        .with_help("D(q) must be symmetric positive definite for every reachable q (Property P1): check masses, inertias and signs"),
                );
                break;
            }
        }
    }

    // A given C must be the Christoffel form of D (Property P3).
    if symmetric
        && arm.coriolis_source == CoriolisSource::Given
        && let Some(src) = &model.coriolis
    {
        let expected = christoffel(g, &arm.inertia, &arm.q, &arm.dq);
        for k in 0..n {
            for j in 0..n {
                let (given, want) = (arm.coriolis[k][j], expected[k][j]);
                if g.provably_equal(given, want) {
                    continue;
                }
                let mut ev = Evaluator::new(g, arm, &[given, want]);
                let bad = configs.iter().zip(&velocities).find_map(|(q, dq)| {
                    let v = ev.eval(q, dq);
                    (!close(v[0], v[1])).then(|| (q.clone(), dq.clone(), v))
                });
                if let Some((q, dq, v)) = bad {
                    let formula = file_names(&g.display(want));
                    errors.push(
                        model
                            .error(
                                src[k][j].span.clone(),
                                format!("coriolis entry C[{}][{}] is not the Christoffel form of D", k + 1, j + 1),
                                format!("this is {:.6} at q = {}, dq = {}", v[0], fmt_vec(&q), fmt_vec(&dq)),
                            )
                            .with_note(format!("expected the Christoffel form C[{}][{}] = {formula}, which is {:.6} there", k + 1, j + 1, v[1]))
                            .with_note("C_kj = Σ_i ½ (∂D_kj/∂q_i + ∂D_ki/∂q_j − ∂D_ij/∂q_k) dq_i")
                            .with_help("the stability proof needs this C (Property P3); remove `coriolis` to have it derived from D"),
                    );
                }
            }
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(ModelErrors::new(errors))
    }
}

/// A graph expression in the file's names: `param.a3` → `a3`, the 0-based
/// joint symbols `q1_0`, `dq1_1` → the 1-based `q1`, `dq2`.
fn file_names(shown: &str) -> String {
    fn rename(word: &str) -> String {
        let joint = |prefix: &str| {
            word.strip_prefix(prefix)
                .and_then(|d| d.parse::<usize>().ok())
                .map(|i| i + 1)
        };
        if let Some(p) = word.strip_prefix("param.") {
            p.to_owned()
        } else if let Some(i) = joint("dq1_") {
            format!("dq{i}")
        } else if let Some(i) = joint("q1_") {
            format!("q{i}")
        } else {
            word.to_owned()
        }
    }
    let mut out = String::with_capacity(shown.len());
    let mut word = String::new();
    for c in shown.chars() {
        if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
            word.push(c);
        } else {
            out.push_str(&rename(&word));
            word.clear();
            out.push(c);
        }
    }
    out.push_str(&rename(&word));
    // `(-1.0)*x` is how the graph shows a negation.
    let out = out.replace(" + (-1.0)*", " - ").replace("((-1.0)*", "(-");
    match out.strip_prefix("(-1.0)*") {
        Some(rest) => format!("-{rest}"),
        None => out,
    }
}

impl Arm {
    /// One expression with the parameters' values substituted.
    pub fn numeric_expr(&self, g: &mut Graph, id: Id) -> Id {
        let map = self
            .params
            .iter()
            .map(|(_, s, v)| (*s, g.num(*v)))
            .collect();
        g.substitute(&[id], &map)[0]
    }
}
