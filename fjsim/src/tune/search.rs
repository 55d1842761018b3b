//! The search: Nelder–Mead (argmin) over the logarithms of six gain
//! multipliers, one per gain (λ1, kd, l1, k1, k2, l2), each scaling that
//! gain's per-joint pattern; restarted from the best point with seeded
//! perturbations until the evaluation budget is spent.
//!
//! The mismatch corners enter lazily: a gain set that would become the best
//! is checked at every corner at its worst nominal time, and a corner that
//! fails joins the corners every later gain set is checked at.

use std::sync::Mutex;
use std::time::Instant;

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use fjcore::GAIN_NAMES;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};

use super::evaluate::{CORNER_MARGIN_FRACTION, Evaluation, Judge};
use crate::Gains;

/// Search coordinates: one log-multiplier per gain.
pub const DIMENSIONS: usize = 6;

/// Each log-multiplier stays within ±this of the pattern (a factor e⁶ ≈ 400).
pub const THETA_BOUND: f64 = 6.0;

/// The cost of a point not evaluated because the budget is spent: above
/// every evaluated cost.
const OUT_OF_BUDGET: f64 = 1e9;

/// The largest cost of a feasible gain set under a second objective:
/// below every infeasible one's (> 1).
const OBJECTIVE_CEILING: f64 = 0.99;

/// Nelder–Mead iterations per start.
const ITERATIONS_PER_START: u64 = 60;

/// A gain set the search evaluated, with its judgement.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Search coordinates.
    pub theta: Vec<f64>,
    /// The gains.
    pub gains: Gains,
    /// Their evaluation.
    pub evaluation: Evaluation,
    /// The search's cost of it.
    pub cost: f64,
}

/// Where the search stands; shared with the cost function.
#[derive(Debug, Default)]
struct State {
    evaluations: usize,
    active: Vec<usize>,
    run_corners: Vec<usize>,
    best: Option<Candidate>,
    out_of_budget: bool,
}

/// How a search went.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The lowest-cost gain set (feasible if any was).
    pub best: Option<Candidate>,
    /// Gain sets evaluated.
    pub evaluations: usize,
    /// The corners whose radius failed some candidate.
    pub active_corners: Vec<usize>,
    /// The corners whose runs are checked.
    pub run_corners: Vec<usize>,
    /// The wall-clock budget ended the search before its evaluations did.
    pub stopped_by_time: bool,
}

/// Progress of a search: evaluations done of the budget, and σ of the best
/// feasible gain set so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Gain sets evaluated.
    pub done: usize,
    /// The evaluation budget.
    pub budget: usize,
    /// σ of the best gain set, if it is feasible.
    pub sigma: Option<f64>,
}

/// A second objective for gain sets that meet every constraint: their
/// cost, below 1 (the cost of every gain set that fails one), in place of
/// `−σ / rate` ([`super::track`]).
pub type Objective<'a> = &'a (dyn Fn(&Gains) -> f64 + Sync);

/// A second objective and the least σ, 1/s, a gain set must keep for it to
/// count (below it the gain set costs as one failing a constraint).
#[derive(Clone, Copy)]
pub struct Second<'a> {
    /// The cost of a feasible gain set.
    pub objective: Objective<'a>,
    /// The least decay rate, 1/s.
    pub sigma_floor: f64,
}

/// One search over the log-multipliers of `base`.
pub struct Search<'a> {
    judge: &'a Judge<'a>,
    base: Gains,
    budget: usize,
    deadline: Option<Instant>,
    progress: &'a (dyn Fn(Progress) + Sync),
    objective: Option<Second<'a>>,
    state: Mutex<State>,
}

/// The gains at `theta`: `base_g,i · e^θ_g`, each θ within ±[`THETA_BOUND`].
pub fn gains_at(base: &Gains, theta: &[f64]) -> Gains {
    scaled(
        base,
        theta.iter().map(|th| th.clamp(-THETA_BOUND, THETA_BOUND)),
    )
}

/// `base` with gain g (in [`GAIN_NAMES`] order) scaled by `e^θ_g`, θ as given.
pub fn scaled(base: &Gains, theta: impl IntoIterator<Item = f64>) -> Gains {
    let mut g = base.clone();
    for (name, th) in GAIN_NAMES.iter().zip(theta) {
        let f = th.exp();
        g.get_mut(name).into_iter().flatten().for_each(|v| *v *= f);
    }
    g
}

impl<'a> Search<'a> {
    /// A search around `base` with `budget` evaluations, stopping early at
    /// `deadline`, starting with the corners `active` (their radius is
    /// checked) and `run_corners` (their runs are).
    pub fn new(
        judge: &'a Judge<'a>,
        base: Gains,
        budget: usize,
        deadline: Option<Instant>,
        (active, run_corners): (Vec<usize>, Vec<usize>),
        progress: &'a (dyn Fn(Progress) + Sync),
    ) -> Self {
        Search {
            judge,
            base,
            budget,
            deadline,
            progress,
            objective: None,
            state: Mutex::new(State {
                active,
                run_corners,
                ..State::default()
            }),
        }
    }

    /// The same search minimising `second`'s objective over the gain sets
    /// that meet every constraint and keep its σ floor.
    pub fn with_objective(mut self, second: Second<'a>) -> Self {
        self.objective = Some(second);
        self
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Evaluates the gains at `theta`, keeping the best; `None` when the
    /// budget is spent (nothing is evaluated then).
    pub fn evaluate(&self, theta: &[f64]) -> Option<f64> {
        let (active, run_corners) = {
            let mut s = self.state();
            let late = self.deadline.is_some_and(|d| Instant::now() >= d);
            if s.evaluations >= self.budget || late {
                s.out_of_budget |= late && s.evaluations < self.budget;
                return None;
            }
            s.evaluations += 1;
            (s.active.clone(), s.run_corners.clone())
        };
        let gains = gains_at(&self.base, theta);
        let limits = self.judge.torque_limits.as_deref();
        let rate = self.judge.rate_hz;
        let mut evaluation = self.judge.evaluate(&gains, &active, &run_corners);
        let mut cost = evaluation.cost(rate, limits);
        // With a second objective every feasible gain set may become the
        // best, whatever its σ.
        let improves = self.objective.is_some() || {
            let s = self.state();
            s.best.as_ref().is_none_or(|b| cost < b.cost)
        };
        if improves && evaluation.feasible() && !self.judge.corners.is_empty() {
            // Every corner at the nominal worst time before it counts as best.
            let t = evaluation.radius.map_or(0.0, |r| r.1);
            let all: Vec<usize> = (0..self.judge.corners.len()).collect();
            match self.judge.worst_corner(&gains, &all, &[t]) {
                Ok(Some((r, c))) => {
                    let required = CORNER_MARGIN_FRACTION * self.judge.margin;
                    let deficit = (required + rate * r.ln()).max(0.0) / self.judge.margin;
                    if deficit > 0.0 {
                        let mut s = self.state();
                        if !s.active.contains(&c) {
                            s.active.push(c);
                        }
                        evaluation.corner = Some((r, c));
                        evaluation.fail(2, deficit);
                        cost = evaluation.cost(rate, limits);
                    } else if evaluation.corner.is_none_or(|w| r > w.0) {
                        evaluation.corner = Some((r, c));
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    evaluation.error = Some(e.to_string());
                    cost = evaluation.cost(rate, limits);
                }
            }
        }
        if let Some(second) = self.objective
            && evaluation.feasible()
        {
            cost = if evaluation.sigma >= second.sigma_floor {
                (second.objective)(&gains).min(OBJECTIVE_CEILING)
            } else {
                let short = (second.sigma_floor - evaluation.sigma) / second.sigma_floor;
                1.0 + short
            };
        }
        let mut s = self.state();
        if s.best.as_ref().is_none_or(|b| cost < b.cost) {
            s.best = Some(Candidate {
                theta: theta.to_vec(),
                gains,
                evaluation,
                cost,
            });
        }
        let sigma = s
            .best
            .as_ref()
            .filter(|b| b.evaluation.feasible())
            .map(|b| b.evaluation.sigma);
        (self.progress)(Progress {
            done: s.evaluations,
            budget: self.budget,
            sigma,
        });
        Some(cost)
    }

    /// Runs Nelder–Mead from `start` (the origin: `base` itself), then
    /// restarts around the best point with perturbations drawn from `seed`,
    /// until the budget is spent.
    pub fn run(self, start: &[f64], seed: u64) -> Outcome {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let Ok(unit) = Uniform::new(-0.5, 0.5) else {
            return self.finish();
        };
        let mut centre = start.to_vec();
        let mut step = std::f64::consts::LN_2;
        loop {
            let mut simplex = vec![centre.clone()];
            for i in 0..DIMENSIONS {
                let mut p = centre.clone();
                let sign = if unit.sample(&mut rng) >= 0.0 {
                    1.0
                } else {
                    -1.0
                };
                p[i] += sign * step;
                simplex.push(p);
            }
            let solver = match NelderMead::new(simplex).with_sd_tolerance(1e-4) {
                Ok(s) => s,
                Err(_) => break,
            };
            let remaining = {
                let s = self.state();
                self.budget.saturating_sub(s.evaluations)
            };
            if remaining <= DIMENSIONS {
                break;
            }
            let problem = Cost { search: &self };
            // Past the budget the cost is a constant the simplex moves away
            // from, and the iterations end soon after; the best point is
            // kept in the state either way, and argmin's own errors (none
            // expected: the cost never fails) end the search the same way.
            let iterations = ITERATIONS_PER_START.min(remaining as u64);
            let _ = Executor::new(problem, solver)
                .configure(|s| s.max_iters(iterations))
                .run();
            let s = self.state();
            if s.evaluations >= self.budget || s.out_of_budget {
                break;
            }
            if let Some(b) = &s.best {
                centre = b.theta.clone();
            }
            drop(s);
            for c in centre.iter_mut() {
                *c += 0.25 * unit.sample(&mut rng);
            }
            step = 0.35;
        }
        self.finish()
    }

    fn finish(self) -> Outcome {
        let s = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        Outcome {
            best: s.best,
            evaluations: s.evaluations,
            active_corners: s.active,
            run_corners: s.run_corners,
            stopped_by_time: s.out_of_budget,
        }
    }
}

struct Cost<'s, 'a> {
    search: &'s Search<'a>,
}

impl CostFunction for Cost<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, theta: &Self::Param) -> Result<f64, ArgminError> {
        Ok(self.search.evaluate(theta).unwrap_or(OUT_OF_BUDGET))
    }
}
