//! The arm's time scales and the structured first guess of `fj tune`.
//!
//! The law's loops are a cascade (docs/control-law.md): the filtered
//! tracking error r1 = ė1 + λ1 e1 (eq 8) driven by kd through the link
//! inertia (eq 22: D ṙ1 = −kd r1 + K z1 + …, a mode near −kd_i / D_ii),
//! the backstepping errors z1 (rate k1, eq 25) and z2 (rate k2, eq 30), and
//! the two observers (rates l1, eq 11, and l2 + B/J, eq 24). Sampled at
//! `rate` Hz with forward-Euler observers and a zero-order hold, every one
//! of those rates has to sit well below the rate. The guess separates them
//! by fixed factors of the rate, inner loops fastest, and scales kd per
//! joint with D_ii so that every joint's r1 mode has the same rate; the
//! search then moves each gain from there.

use crate::{Gains, SimModel};

/// Per-joint time scales of the arm along its scenario's reference.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeScales {
    /// Smallest D_ii over the reference samples, kg·m².
    pub d_min: Vec<f64>,
    /// D_ii at the reference's start, kg·m².
    pub d_start: Vec<f64>,
    /// K_i, N·m/rad.
    pub stiffness: Vec<f64>,
    /// J_i, kg·m².
    pub actuator_inertia: Vec<f64>,
    /// B_i, N·m·s/rad.
    pub actuator_damping: Vec<f64>,
}

/// Reference samples over the scenario at which D_ii is read.
const SAMPLES: usize = 41;

impl TimeScales {
    /// The time scales of `model` (its plant: D, K, J, B) along its scenario.
    pub fn of(model: &SimModel) -> TimeScales {
        let n = model.plant.n();
        let mut d = vec![0.0; n * n];
        let mut d_min = vec![f64::INFINITY; n];
        let mut d_start = vec![0.0; n];
        for k in 0..SAMPLES {
            let t = model.scenario.duration * k as f64 / (SAMPLES - 1) as f64;
            let q: Vec<f64> = model.reference(t).q1d;
            model.plant.inertia(&q, &mut d);
            for i in 0..n {
                d_min[i] = d_min[i].min(d[i * n + i]);
                if k == 0 {
                    d_start[i] = d[i * n + i];
                }
            }
        }
        TimeScales {
            d_min,
            d_start,
            stiffness: model.plant.stiffness().to_vec(),
            actuator_inertia: model.plant.actuator_inertia().to_vec(),
            actuator_damping: model.plant.actuator_damping().to_vec(),
        }
    }

    /// Joints.
    pub fn n(&self) -> usize {
        self.stiffness.len()
    }

    /// The link-side natural frequency of joint i with its motor held,
    /// `√(K_i / D_ii)` at the lightest D_ii of the reference, Hz.
    pub fn link_mode_hz(&self, i: usize) -> f64 {
        (self.stiffness[i] / self.d_min[i]).sqrt() / std::f64::consts::TAU
    }

    /// The motor-side natural frequency of joint i with its link held,
    /// `√(K_i / J_i)`, Hz.
    pub fn motor_mode_hz(&self, i: usize) -> f64 {
        (self.stiffness[i] / self.actuator_inertia[i]).sqrt() / std::f64::consts::TAU
    }

    /// The joint with the fastest link-side mode, and that mode, Hz.
    pub fn fastest_link_mode(&self) -> (usize, f64) {
        (0..self.n())
            .map(|i| (i, self.link_mode_hz(i)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0))
    }
}

/// Fractions of the rate (Hz, read as 1/s) the guess gives each loop: the
/// observers fastest, then z1 and z2, the r1 mode, and λ1 slowest.
const OBSERVER: f64 = 1.0 / 8.0;
const BACKSTEPPING: f64 = 1.0 / 6.0;
const LINK: f64 = 1.0 / 40.0;
const FILTER: f64 = 1.0 / 100.0;

/// The structured first guess at `rate_hz`: l1 = rate/8, l2 = rate/8 − B/J
/// (at least rate/16), k1 = k2 = rate/6, kd_i = (rate/40) D_ii(start),
/// λ1 = rate/100.
pub fn first_guess(ts: &TimeScales, rate_hz: f64) -> Gains {
    let n = ts.n();
    let each = |v: f64| vec![v; n];
    Gains {
        lambda1: each(FILTER * rate_hz),
        kd: ts.d_start.iter().map(|d| LINK * rate_hz * d).collect(),
        l1: each(OBSERVER * rate_hz),
        k1: each(BACKSTEPPING * rate_hz),
        k2: each(BACKSTEPPING * rate_hz),
        l2: (0..n)
            .map(|i| {
                let b_over_j = ts.actuator_damping[i] / ts.actuator_inertia[i];
                (OBSERVER * rate_hz - b_over_j).max(OBSERVER * rate_hz / 2.0)
            })
            .collect(),
    }
}
