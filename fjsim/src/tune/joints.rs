//! The arm joint by joint, for when the search around the pattern finds
//! nothing at the rate.
//!
//! The search of [`super::search`] moves six multipliers, one per gain, over
//! per-joint patterns whose shape is fixed (kd_i ∝ D_ii in the first guess).
//! A joint whose link-side mode √(K_i/D_ii) is fast against the rate may
//! need a shape no multiplier reaches: on a UR5-like arm the wrist link
//! (D_66 = 1.3e-4 kg·m², K = 667 N·m/rad, a 360 Hz mode) is stable with
//! margin at 1 kHz only with kd_6 some 10⁵ times its pattern value and its
//! observer gains some 10² times below theirs. So each joint is tuned alone
//! first, as a one-joint arm: its lightest D_ii along the reference, its
//! K_i, J_i, B_i, its drive and torque limit, no gravity and no coupling,
//! its own reference. Its six gains are searched globally, by seeded
//! log-uniform samples over a box wide enough for such shapes
//! ([`BOX`]), then by Nelder–Mead from the best samples. The joints'
//! gains together are the next pattern the search of the whole arm starts
//! from.
//!
//! A joint that has no gains alone is the reason the arm has none, to the
//! extent that the joint alone is the arm's hardest part: coupling and
//! gravity are left out, so it is strong evidence, not a proof.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rayon::prelude::*;

use super::TuneOptions;
use super::evaluate::{Evaluation, Judge};
use super::guess::{TimeScales, first_guess};
use super::search::{self, Candidate, Progress};
use crate::{Gains, SimModel};
use fjcore::GAIN_NAMES;

/// The sampling box: per gain (in [`GAIN_NAMES`] order: λ1, kd, l1, k1,
/// k2, l2), the range of the natural logarithm of its factor on the
/// one-joint first guess. kd reaches 10⁶ times its pattern value (a light
/// link's damping comes from kd/K_i, not from kd/D_ii); the observer gains
/// reach 10⁻⁴ times theirs and at most 4 times (the Euler bound of the
/// observers, which the judge checks first, is there).
pub const BOX: [(f64, f64); 6] = [
    (-6.9, 4.6),
    (-6.9, 13.8),
    (-9.2, 1.4),
    (-6.9, 4.6),
    (-6.9, 4.6),
    (-9.2, 1.4),
];

/// Samples drawn per joint, as a multiple of the search's evaluations: a
/// one-joint sample costs little next to an evaluation of the whole arm.
pub const SAMPLES_PER_EVALUATION: usize = 4;

/// Samples judged again at every mismatch corner: the best by their
/// nominal cost.
pub const RECHECKED: usize = 24;

/// Nelder–Mead starts per joint: the best of those, in order of cost.
pub const STARTS: usize = 3;

/// What tuning one joint alone gave.
#[derive(Clone, Debug, PartialEq)]
pub struct JointResult {
    /// The joint, 0-based.
    pub joint: usize,
    /// Its link-side mode √(K_i/D_ii) at the lightest D_ii, Hz.
    pub link_mode_hz: f64,
    /// The best one-joint gain set found (rounded), with its judgement.
    pub best: Option<Candidate>,
    /// One-joint gain sets evaluated (samples and Nelder–Mead).
    pub evaluations: usize,
}

impl JointResult {
    /// Gains that meet every constraint with the joint alone.
    pub fn feasible(&self) -> bool {
        self.best.as_ref().is_some_and(|b| b.evaluation.feasible())
    }
}

/// The joint-by-joint stage at one rate.
#[derive(Clone, Debug, PartialEq)]
pub struct JointStage {
    /// Per joint.
    pub joints: Vec<JointResult>,
    /// The arm's gains assembled from the joints' (the search's next
    /// pattern), when every joint gave a gain set.
    pub assembled: Option<Gains>,
}

impl JointStage {
    /// One-joint gain sets evaluated in all.
    pub fn evaluations(&self) -> usize {
        self.joints.iter().map(|j| j.evaluations).sum()
    }
}

/// Joint `i` of `arm` alone, as a one-joint arm (see the module docs).
///
/// # Errors
/// The one-joint model file does not build (its message).
pub fn joint_model(arm: &SimModel, scales: &TimeScales, i: usize) -> Result<SimModel, String> {
    let name = format!("{}_joint{}", arm.name, i + 1);
    let text = format!(
        "name = \"{name}\"\njoints = 1\n\n[dynamics]\ninertia = [[\"{d:e}\"]]\n\
         gravity = [\"0\"]\nstiffness = [{k:?}]\nactuator_inertia = [{j:?}]\n\
         actuator_damping = [{b:?}]\n\n[gains]\nlambda1 = 1.0\nkd = 1.0\nl1 = 1.0\n\
         k1 = 1.0\nk2 = 1.0\nl2 = 1.0\n\n[scenario]\nduration = 1.0\nq1 = [0.0]\n\
         x1 = [0.0]\nreference = [{{ kind = \"constant\", value = 0.0 }}]\n",
        d = scales.d_min[i],
        k = scales.stiffness[i],
        j = scales.actuator_inertia[i],
        b = scales.actuator_damping[i],
    );
    let p = fjgen::generate::Pipeline::from_str(&name, &text).map_err(|e| e.to_string())?;
    let mut m = crate::interpreted::from_pipeline(&p);
    let s = &arm.scenario;
    let pick = |v: &[f64]| vec![v.get(i).copied().unwrap_or(0.0)];
    m.scenario = crate::Scenario {
        duration: s.duration,
        q1: pick(&s.q1),
        dq1: pick(&s.dq1),
        // No gravity: the spring starts unloaded.
        x1: pick(&s.q1),
        x2: pick(&s.x2),
        reference: s.reference.get(i).cloned().into_iter().collect(),
    };
    m.waypoints = arm
        .waypoints
        .as_ref()
        .and_then(|w| w.joint(i))
        .map(std::sync::Arc::new);
    m.set_points = arm
        .set_points
        .as_ref()
        .and_then(|r| r.joint(i))
        .map(std::sync::Arc::new);
    m.torque_limits = arm.torque_limits.as_deref().map(pick);
    m.drive = arm.drive.clone().map(|d| d.map(|v| pick(&v)));
    Ok(m)
}

/// The joint-by-joint stage: every joint of `arm` tuned alone at
/// `options.rate_hz` (torque limits and the torque cap of joint i apply to
/// it), the joints in parallel.
pub fn tune_joints(
    arm: &SimModel,
    scales: &TimeScales,
    options: &TuneOptions,
    torque_cap: Option<&[f64]>,
    deadline: Option<std::time::Instant>,
) -> Result<JointStage, String> {
    let joints: Vec<JointResult> = (0..scales.n())
        .into_par_iter()
        .map(|i| tune_joint(arm, scales, i, options, torque_cap, deadline))
        .collect::<Result<_, _>>()?;
    let assembled = joints
        .iter()
        .map(|j| j.best.as_ref().map(|b| &b.gains))
        .collect::<Option<Vec<&Gains>>>()
        .map(|per_joint| {
            let mut g = arm.gains.clone();
            for name in GAIN_NAMES {
                if let Some(v) = g.get_mut(name) {
                    for (i, value) in v.iter_mut().enumerate() {
                        *value = per_joint[i].get(name).map_or(*value, |w| w[0]);
                    }
                }
            }
            g
        });
    Ok(JointStage { joints, assembled })
}

fn tune_joint(
    arm: &SimModel,
    scales: &TimeScales,
    i: usize,
    options: &TuneOptions,
    torque_cap: Option<&[f64]>,
    deadline: Option<std::time::Instant>,
) -> Result<JointResult, String> {
    let model = joint_model(arm, scales, i)?;
    let mut o = options.clone();
    o.torque_limits = options.torque_limits.as_ref().map(|l| vec![l[i]]);
    // The drive tune designs for (the caller's, which may replace the model
    // file's), joint i of it.
    o.drive = options
        .drive
        .clone()
        .map(|d| d.map(|v| vec![v.get(i).copied().unwrap_or(0.0)]));
    let mut judge = Judge::new(&model, &o, o.times, o.run_duration);
    judge.torque_cap = torque_cap.map(|c| vec![c[i]]);
    let limits = o.torque_limits.as_deref();
    let guess = first_guess(&TimeScales::of(&model), o.rate_hz);
    // The samples: seeded per joint, drawn in order, judged in parallel.
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed.wrapping_mul(1000).wrapping_add(i as u64));
    let count = SAMPLES_PER_EVALUATION * o.evaluations;
    let mut thetas = Vec::with_capacity(count);
    for _ in 0..count {
        let mut theta = [0.0; search::DIMENSIONS];
        for (t, (lo, hi)) in theta.iter_mut().zip(BOX) {
            *t = Uniform::new(lo, hi).map_or(0.0, |u| u.sample(&mut rng));
        }
        thetas.push(theta);
    }
    let late = || deadline.is_some_and(|d| std::time::Instant::now() >= d);
    let judged: Vec<(f64, Gains, Evaluation)> = thetas
        .par_iter()
        .filter_map(|theta| {
            if late() {
                return None;
            }
            let g = search::scaled(&guess, theta.iter().copied());
            let e = judge.evaluate(&g, &[], &[]);
            Some((e.cost(o.rate_hz, limits), g, e))
        })
        .collect();
    let mut evaluations = judged.len();
    let mut ranked: Vec<&(f64, Gains, Evaluation)> = judged.iter().collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The best samples judged again at every mismatch corner, so that the
    // starts are robust ones, not the sharp optima a light link also has.
    let all: Vec<usize> = (0..judge.corners.len()).collect();
    let mut rejudged: Vec<(f64, Gains, Evaluation)> = ranked
        .iter()
        .take(RECHECKED)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(_, g, _)| {
            let e = judge.evaluate(g, &all, &[]);
            (e.cost(o.rate_hz, limits), g.clone(), e)
        })
        .collect();
    evaluations += rejudged.len();
    rejudged.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ranked: Vec<&(f64, Gains, Evaluation)> = rejudged.iter().collect();
    let mut best: Option<Candidate> = ranked.first().map(|(c, g, e)| Candidate {
        theta: vec![0.0; search::DIMENSIONS],
        gains: g.clone(),
        evaluation: e.clone(),
        cost: *c,
    });
    let quiet = |_: Progress| {};
    for (k, (_, g, _)) in ranked.iter().take(STARTS).enumerate() {
        if late() {
            break;
        }
        let s = search::Search::new(
            &judge,
            g.clone(),
            o.evaluations,
            deadline,
            (vec![], vec![]),
            &quiet,
        );
        let outcome = s.run(&[0.0; search::DIMENSIONS], o.seed + k as u64);
        evaluations += outcome.evaluations;
        if let Some(c) = outcome.best
            && best.as_ref().is_none_or(|b| c.cost < b.cost)
        {
            best = Some(c);
        }
        if best.as_ref().is_some_and(|b| b.evaluation.feasible()) {
            break;
        }
    }
    // Rounded as the search's results are, and judged again so.
    let best = best.map(|mut b| {
        b.gains = super::rounded(&b.gains);
        b.evaluation = judge.evaluate(&b.gains, &all, &[]);
        b.cost = b.evaluation.cost(o.rate_hz, limits);
        b
    });
    Ok(JointResult {
        joint: i,
        link_mode_hz: scales.link_mode_hz(i),
        best,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_link() -> SimModel {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/two_link.toml");
        crate::interpreted::from_file(std::path::Path::new(path)).expect("two_link loads")
    }

    #[test]
    fn a_joint_alone_is_its_lightest_link_its_drive_and_its_reference() {
        let arm = two_link();
        let scales = TimeScales::of(&arm);
        for i in 0..2 {
            let m = joint_model(&arm, &scales, i).expect("the one-joint model builds");
            assert_eq!(m.plant.n(), 1);
            let (mut d, mut g) = ([0.0], [0.0]);
            m.plant.inertia(&[0.7], &mut d);
            m.plant.gravity(&[0.7], &mut g);
            assert_eq!(d[0], scales.d_min[i]);
            assert_eq!(g[0], 0.0);
            assert_eq!(m.plant.stiffness(), &[scales.stiffness[i]]);
            assert_eq!(m.plant.actuator_inertia(), &[scales.actuator_inertia[i]]);
            assert_eq!(m.plant.actuator_damping(), &[scales.actuator_damping[i]]);
            for t in [0.0, 1.3, 4.0] {
                assert_eq!(m.reference(t).q1d[0], arm.reference(t).q1d[i]);
                assert_eq!(m.reference(t).q1d_d4[0], arm.reference(t).q1d_d4[i]);
            }
            assert_eq!(m.scenario.q1, vec![arm.scenario.q1[i]]);
            assert_eq!(
                m.scenario.x1, m.scenario.q1,
                "no gravity: the spring starts unloaded"
            );
        }
    }

    #[test]
    fn assembled_gains_take_each_joint_from_its_own_search() {
        let arm = two_link();
        let scales = TimeScales::of(&arm);
        let options = TuneOptions {
            evaluations: 12,
            mismatch: 0.0,
            run_duration: 0.5,
            ..TuneOptions::default()
        };
        let stage = tune_joints(&arm, &scales, &options, None, None).expect("the stage runs");
        assert_eq!(stage.joints.len(), 2);
        let assembled = stage.assembled.as_ref().expect("both joints gave gains");
        for j in &stage.joints {
            let own = &j.best.as_ref().expect("a best set").gains;
            for name in GAIN_NAMES {
                assert_eq!(
                    assembled.get(name).unwrap()[j.joint],
                    own.get(name).unwrap()[0]
                );
            }
            assert!(j.evaluations >= SAMPLES_PER_EVALUATION * options.evaluations);
        }
        // Seeded: the same stage again.
        let again = tune_joints(&arm, &scales, &options, None, None).unwrap();
        assert_eq!(again.assembled, stage.assembled);
    }
}
