//! A simulated run: the output samples, the work counters, and the CSV
//! the command line writes.

use std::io::{self, Write};

use crate::Gains;

use super::integrate::Stats;

/// Work counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    /// The integrator's accepted / rejected steps and right-hand-side evaluations.
    pub integrator: Stats,
    /// Evaluations of the control law (inside the derivative, at samples
    /// and at output times).
    pub law_evaluations: usize,
    /// Controller samples taken (sampled mode; 0 in continuous mode).
    pub samples: usize,
    /// Law evaluations (sampled: samples; continuous: output times) at
    /// which a torque limit clipped some joint's torque.
    pub saturated: usize,
}

/// A simulated run, sampled at `t`. Every per-sample field is indexed
/// `[sample][joint]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Number of joints.
    pub n: usize,
    /// Output times, s: `k · output_step`, from 0.
    pub t: Vec<f64>,
    /// Link positions q1.
    pub q1: Vec<Vec<f64>>,
    /// Link velocities q̇1.
    pub dq1: Vec<Vec<f64>>,
    /// Actuator positions x1.
    pub x1: Vec<Vec<f64>>,
    /// Actuator velocities x2.
    pub x2: Vec<Vec<f64>>,
    /// Reference q1d.
    pub q1d: Vec<Vec<f64>>,
    /// Reference velocity q̇1d.
    pub q1d_dot: Vec<Vec<f64>>,
    /// Tracking error e1 = q1 − q1d.
    pub e1: Vec<Vec<f64>>,
    /// Torque u applied at that time (sampled mode: the value held).
    pub u: Vec<Vec<f64>>,
    /// Observer state p1 (sampled mode: the value the last sample used).
    pub p1: Vec<Vec<f64>>,
    /// Observer state p2 (sampled mode: the value the last sample used).
    pub p2: Vec<Vec<f64>>,
    /// r̃1 = r1 − r̂1 with the true r1 = q̇1 − q̇1d + λ1 e1 and the
    /// observer's r̂1 = p1 + l1 e1 (sampled mode: the r̂1 the controller
    /// formed at its last sample, from p1 and the sampled q1, held).
    pub r1_tilde: Vec<Vec<f64>>,
    /// x̃2 = x2 − x̂2 with x̂2 = p2 + l2 x1 (sampled mode: formed at the last
    /// sample and held, like r̂1).
    pub x2_tilde: Vec<Vec<f64>>,
    /// Work counters.
    pub stats: RunStats,
    /// True when the model's law was interpreted rather than compiled.
    pub interpreted: bool,
}

impl Trajectory {
    pub(crate) fn with_capacity(n: usize, rows: usize, interpreted: bool) -> Self {
        let v = || Vec::with_capacity(rows);
        Trajectory {
            n,
            t: Vec::with_capacity(rows),
            q1: v(),
            dq1: v(),
            x1: v(),
            x2: v(),
            q1d: v(),
            q1d_dot: v(),
            e1: v(),
            u: v(),
            p1: v(),
            p2: v(),
            r1_tilde: v(),
            x2_tilde: v(),
            stats: RunStats::default(),
            interpreted,
        }
    }

    /// Appends one output row at `t`: the plant state `[q1, q̇1, x1, x2]`,
    /// the observer states `p` the controller holds, the torque `u`, the
    /// estimates `(r̂1, x̂2)` to compare the true r1, x2 with, and the
    /// reference `r` at `t`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn push(
        &mut self,
        t: f64,
        plant: &[f64],
        p: (&[f64], &[f64]),
        u: &[f64],
        estimates: (&[f64], &[f64]),
        r: &crate::Sample,
        gains: &Gains,
    ) {
        let n = self.n;
        let part = |k: usize| plant.get(k * n..(k + 1) * n).unwrap_or(&[]);
        let (q1, dq1, x1, x2) = (part(0), part(1), part(2), part(3));
        let (r1_hat, x2_hat) = estimates;
        let q1d: Vec<f64> = r.q1d.clone();
        let q1d_dot: Vec<f64> = r.q1d_dot.clone();
        let e1: Vec<f64> = q1.iter().zip(&q1d).map(|(q, qd)| q - qd).collect();
        // r̃1 = r1 − r̂1 with the true r1 = q̇1 − q̇1d + λ1 e1.
        let r1_tilde = dq1
            .iter()
            .zip(&q1d_dot)
            .zip(&e1)
            .zip(r1_hat)
            .zip(&gains.lambda1)
            .map(|((((dq, dqd), e), h), l)| dq - dqd + l * e - h)
            .collect();
        let x2_tilde = x2.iter().zip(x2_hat).map(|(x, h)| x - h).collect();
        self.t.push(t);
        self.q1.push(q1.to_vec());
        self.dq1.push(dq1.to_vec());
        self.x1.push(x1.to_vec());
        self.x2.push(x2.to_vec());
        self.q1d.push(q1d);
        self.q1d_dot.push(q1d_dot);
        self.u.push(u.to_vec());
        self.p1.push(p.0.to_vec());
        self.p2.push(p.1.to_vec());
        self.r1_tilde.push(r1_tilde);
        self.x2_tilde.push(x2_tilde);
        self.e1.push(e1);
    }

    /// Number of output samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The CSV header: `t`, then for each quantity in the order q1, dq1, x1,
    /// x2, q1d, u, p1, p2, q1d_dot, r1_tilde, x2_tilde, e1 its columns
    /// `name_0 … name_{n−1}`: the suffix is the 0-based joint index (the
    /// Rust arrays' index), so `q1_0` is joint 1, the model file's `q1`.
    pub fn csv_header(&self) -> String {
        let mut h = String::from("t");
        for name in CSV_COLUMNS {
            for i in 0..self.n {
                h.push_str(&format!(",{name}_{i}"));
            }
        }
        h
    }

    fn columns(&self) -> [&Vec<Vec<f64>>; 12] {
        [
            &self.q1,
            &self.dq1,
            &self.x1,
            &self.x2,
            &self.q1d,
            &self.u,
            &self.p1,
            &self.p2,
            &self.q1d_dot,
            &self.r1_tilde,
            &self.x2_tilde,
            &self.e1,
        ]
    }

    /// Writes the header ([`Trajectory::csv_header`]) and one row per sample;
    /// numbers are Rust's shortest round-trip form of the f64.
    pub fn write_csv(&self, w: &mut impl Write) -> io::Result<()> {
        writeln!(w, "{}", self.csv_header())?;
        let cols = self.columns();
        let mut line = String::new();
        for k in 0..self.t.len() {
            line.clear();
            line.push_str(&format!("{}", self.t[k]));
            for c in cols {
                for v in &c[k] {
                    line.push(',');
                    line.push_str(&format!("{v}"));
                }
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// Column names of [`Trajectory::write_csv`], in order (each has `_i` per joint).
pub const CSV_COLUMNS: [&str; 12] = [
    "q1", "dq1", "x1", "x2", "q1d", "u", "p1", "p2", "q1d_dot", "r1_tilde", "x2_tilde", "e1",
];
