//! Waypoint trajectories: a reference through a planner's points, continuous
//! to the fourth derivative.
//!
//! The law differentiates q1d up to q1d⁽⁴⁾ (eq 9 to eq 28), so a reference
//! whose third or fourth derivative jumps (piecewise linear, cubic, quintic)
//! turns every knot into a torque spike. [`Waypoints`] passes through
//! times `t_k` and positions `q_k` (and velocities and accelerations where
//! given) with one polynomial of degree 9 per segment, fixed by the
//! position and its first four derivatives at both ends. Neighbouring
//! segments share those five values at their common knot, so the whole
//! trajectory is continuous to the fourth derivative (C⁴).
//!
//! At each knot, per joint:
//! - the position is the waypoint's;
//! - the velocity and acceleration are the waypoint's when given; else, at
//!   the first and last knot, zero (the arm starts and ends at rest); else
//!   those of the parabola through the knot and its two neighbours:
//!   `v_k = (h_k m_(k−1) + h_(k−1) m_k) / (h_(k−1) + h_k)` and
//!   `a_k = 2 (m_k − m_(k−1)) / (h_(k−1) + h_k)`, with `h` the segment
//!   lengths and `m` the segment slopes;
//! - jerk and snap are zero at the first and last knot and where no
//!   accelerations are given; where they are, those of the parabola
//!   through the given accelerations of the knot and its two neighbours
//!   (the same formulas, with accelerations for positions).
//!
//! Jerk and snap matter for dense waypoints. Held at zero at every knot,
//! each segment must make its whole change of acceleration with a jerk
//! that starts and ends at zero, and the snap, which the law feeds into
//! the torque (eq 28 through α2's derivatives), swings by about 8 q⁽³⁾/h
//! between knots h apart; estimating the velocity and acceleration from
//! positions alone adds more. On `0.1 sin(π t)` sampled every 10 ms
//! (true snap 9.7 rad/s⁴) the snap's largest error is 1.6·10⁴ from
//! positions alone, 2.5·10³ with the exact velocities and accelerations
//! given and jerk and snap zero, and 0.41 with them given and jerk and
//! snap estimated as here. So a planner's dense samples should come with
//! velocities and accelerations (`fj excite` writes them). From positions
//! alone, the parabola through the estimated accelerations does not help
//! (1.8·10⁴: the velocity estimate's error dominates); the quartic through
//! five knots would (3.1), but is not used: it couples each segment to
//! two neighbours on each side, which the time scaling's segment-by-segment
//! sweeps ([`timing`]) do not settle.
//!
//! So the trajectory reproduces a quadratic motion exactly, and between
//! knots it may overshoot where the waypoints turn sharply (a parabola's
//! derivatives, not a shape-preserving estimate). Before the first knot it
//! holds the first position, after the last the last position, both with
//! zero derivatives: continuous there when the end velocities and
//! accelerations are zero, as they are unless given.
//!
//! The waypoints are the caller's slices: nothing is copied or allocated,
//! construction checks them once, and [`Waypoints::sample`] is a binary
//! search and one polynomial per joint, usable in `#![no_std]` builds and
//! at 1 kHz. Where the planner gives no times, or times the arm cannot
//! follow, [`timing::time_scale`] picks them from per-joint velocity,
//! acceleration and jerk limits.

use crate::reference::ReferenceSample;

pub mod timing;

pub use fjcore::WaypointError;
pub use timing::{JointLimits, time_scale};

/// Coefficients of the degree-9 segment on `τ ∈ [0, 1]` above the Taylor
/// part of its start: `c_(5+i) = Σ_j INV[i][j] r_j`, where `r_j` is the
/// end's j-th derivative (in τ) minus the Taylor part's. The inverse of
/// `M[j][i] = (5+i)! / (5+i−j)!`, the j-th derivative of `τ^(5+i)` at 1.
const INV: [[f64; 5]; 5] = [
    [126.0, -56.0, 10.5, -1.0, 1.0 / 24.0],
    [-420.0, 196.0, -38.5, 23.0 / 6.0, -1.0 / 6.0],
    [540.0, -260.0, 53.0, -5.5, 0.25],
    [-315.0, 155.0, -32.5, 3.5, -1.0 / 6.0],
    [70.0, -35.0, 7.5, -5.0 / 6.0, 1.0 / 24.0],
];

/// A C⁴ trajectory through waypoints (see the module docs), over the
/// caller's slices, for `N` joints known at compile time.
#[derive(Clone, Copy, Debug)]
pub struct Waypoints<'a, const N: usize> {
    slices: WaypointSlices<'a>,
}

impl<'a, const N: usize> Waypoints<'a, N> {
    /// The trajectory through `positions[k]` at `times[k]`, with the
    /// velocities and accelerations where given (one entry per time each).
    ///
    /// # Errors
    /// Fewer than two waypoints, slices of different lengths, a value that
    /// is not finite, or times that do not increase strictly.
    pub fn new(
        times: &'a [f64],
        positions: &'a [[f64; N]],
        velocities: Option<&'a [[f64; N]]>,
        accelerations: Option<&'a [[f64; N]]>,
    ) -> Result<Self, WaypointError> {
        for (field, values) in [
            ("positions", Some(positions)),
            ("velocities", velocities),
            ("accelerations", accelerations),
        ] {
            if let Some(v) = values
                && v.len() != times.len()
                && times.len() >= 2
            {
                return Err(WaypointError::Length {
                    field,
                    found: v.len(),
                    expected: times.len(),
                });
            }
        }
        let slices = WaypointSlices::new(
            N,
            times,
            positions.as_flattened(),
            velocities.map(<[[f64; N]]>::as_flattened),
            accelerations.map(<[[f64; N]]>::as_flattened),
        )?;
        Ok(Waypoints { slices })
    }

    /// The first waypoint's time, s.
    pub fn start(&self) -> f64 {
        self.slices.start()
    }

    /// The last waypoint's time, s.
    pub fn end(&self) -> f64 {
        self.slices.end()
    }

    /// Waypoints.
    pub fn len(&self) -> usize {
        self.slices.len()
    }

    /// Never: a trajectory has at least two waypoints.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The reference and its four derivatives at `t`.
    pub fn sample(&self, t: f64) -> ReferenceSample<[f64; N]> {
        let mut out = ReferenceSample {
            q1d: [0.0; N],
            q1d_dot: [0.0; N],
            q1d_ddot: [0.0; N],
            q1d_d3: [0.0; N],
            q1d_d4: [0.0; N],
        };
        for j in 0..N {
            let d = self.slices.sample_joint(t, j);
            out.q1d[j] = d[0];
            out.q1d_dot[j] = d[1];
            out.q1d_ddot[j] = d[2];
            out.q1d_d3[j] = d[3];
            out.q1d_d4[j] = d[4];
        }
        out
    }
}

/// The same trajectory for `n` joints known at run time, over flat slices:
/// waypoint k's value of joint j at `k·n + j`.
#[derive(Clone, Copy, Debug)]
pub struct WaypointSlices<'a> {
    n: usize,
    times: &'a [f64],
    positions: &'a [f64],
    velocities: Option<&'a [f64]>,
    accelerations: Option<&'a [f64]>,
}

impl<'a> WaypointSlices<'a> {
    /// The trajectory of `n` joints through `positions[k·n..(k+1)·n]` at
    /// `times[k]`, with the velocities and accelerations where given.
    ///
    /// # Errors
    /// As [`Waypoints::new`]; a length error counts flat entries.
    pub fn new(
        n: usize,
        times: &'a [f64],
        positions: &'a [f64],
        velocities: Option<&'a [f64]>,
        accelerations: Option<&'a [f64]>,
    ) -> Result<Self, WaypointError> {
        fjcore::check_waypoints(n, times, positions, velocities, accelerations)?;
        Ok(WaypointSlices {
            n,
            times,
            positions,
            velocities,
            accelerations,
        })
    }

    /// The trajectory over data that [`WaypointSlices::new`] accepted
    /// before (a copy kept by a handle, say), without checking it again:
    /// O(1) instead of a pass over the data. Data `new` would refuse gives
    /// unspecified numbers (NaN among them), never a panic.
    pub fn new_unchecked(
        n: usize,
        times: &'a [f64],
        positions: &'a [f64],
        velocities: Option<&'a [f64]>,
        accelerations: Option<&'a [f64]>,
    ) -> Self {
        WaypointSlices {
            n,
            times,
            positions,
            velocities,
            accelerations,
        }
    }

    /// Joints.
    pub fn joints(&self) -> usize {
        self.n
    }

    /// The first waypoint's time, s (NaN for data `new` did not check
    /// that has none).
    pub fn start(&self) -> f64 {
        self.times.first().copied().unwrap_or(f64::NAN)
    }

    /// The last waypoint's time, s (NaN as for [`WaypointSlices::start`]).
    pub fn end(&self) -> f64 {
        self.times.last().copied().unwrap_or(f64::NAN)
    }

    /// Waypoints.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Never: a trajectory has at least two waypoints.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Joint `j`'s reference and its four derivatives at `t` (zeros for a
    /// joint past `n`).
    pub fn sample_joint(&self, t: f64, j: usize) -> [f64; 5] {
        if j >= self.n {
            return [0.0; 5];
        }
        let (Some(&first), Some(&end)) = (self.times.first(), self.times.last()) else {
            return [f64::NAN; 5];
        };
        let last = self.times.len() - 1;
        // Outside the waypoints (and for a NaN time): the end held at rest.
        if t.is_nan() || t < first {
            return [self.position(0, j), 0.0, 0.0, 0.0, 0.0];
        }
        if t >= end {
            return [self.position(last, j), 0.0, 0.0, 0.0, 0.0];
        }
        // The segment [t_k, t_(k+1)) holding t: t_0 ≤ t < t_last here (the
        // clamp only matters for data `new` did not check).
        let k = (self.times.partition_point(|&tk| tk <= t))
            .saturating_sub(1)
            .min(last.saturating_sub(1));
        let (t0, t1) = (self.time(k), self.time(k + 1));
        let h = t1 - t0;
        let c = segment(&self.knot(k, j), &self.knot(k + 1, j), h);
        let d = evaluate(&c, (t - t0) / h);
        [
            d[0],
            d[1] / h,
            d[2] / (h * h),
            d[3] / (h * h * h),
            d[4] / (h * h * h * h),
        ]
    }

    /// `times[k]`, NaN past the end.
    fn time(&self, k: usize) -> f64 {
        self.times.get(k).copied().unwrap_or(f64::NAN)
    }

    /// Waypoint k's position of joint j, NaN past the end.
    fn position(&self, k: usize, j: usize) -> f64 {
        entry(Some(self.positions), k * self.n + j).unwrap_or(f64::NAN)
    }

    /// Position and derivatives 1..4 of joint `j` at knot `k` (see the
    /// module docs).
    fn knot(&self, k: usize, j: usize) -> [f64; 5] {
        let last = self.times.len().saturating_sub(1);
        let q = self.position(k, j);
        let i = k * self.n + j;
        let (given_v, given_a) = (entry(self.velocities, i), entry(self.accelerations, i));
        if k == 0 || k >= last {
            return [q, given_v.unwrap_or(0.0), given_a.unwrap_or(0.0), 0.0, 0.0];
        }
        let t = [self.time(k - 1), self.time(k), self.time(k + 1)];
        let (v, a) = parabola(t, [self.position(k - 1, j), q, self.position(k + 1, j)]);
        let (v, a) = (given_v.unwrap_or(v), given_a.unwrap_or(a));
        // Jerk and snap from the given accelerations (given at every knot
        // or at none), else zero (module docs).
        let (jerk, snap) = match self.accelerations {
            Some(acc) => {
                let at = |k: usize| acc.get(k * self.n + j).copied().unwrap_or(f64::NAN);
                parabola(t, [at(k - 1), a, at(k + 1)])
            }
            None => (0.0, 0.0),
        };
        [q, v, a, jerk, snap]
    }
}

/// The first and second derivative at `t[1]` of the parabola through
/// `(t[i], y[i])`: `(h1 m0 + h0 m1) / (h0 + h1)` and
/// `2 (m1 − m0) / (h0 + h1)`, with `h` the two intervals and `m` the two
/// slopes.
fn parabola(t: [f64; 3], y: [f64; 3]) -> (f64, f64) {
    let (h0, h1) = (t[1] - t[0], t[2] - t[1]);
    let (m0, m1) = ((y[1] - y[0]) / h0, (y[2] - y[1]) / h1);
    ((h1 * m0 + h0 * m1) / (h0 + h1), 2.0 * (m1 - m0) / (h0 + h1))
}

/// Entry `i` of `s`, when `s` is given and holds it.
fn entry(s: Option<&[f64]>, i: usize) -> Option<f64> {
    s.and_then(|s| s.get(i)).copied()
}

/// The ten coefficients (ascending powers of τ) of the degree-9 polynomial
/// on `τ ∈ [0, 1]` with the time derivatives 0..4 `start` at τ = 0 and
/// `end` at τ = 1, over a segment `h` seconds long.
pub(crate) fn segment(start: &[f64; 5], end: &[f64; 5], h: f64) -> [f64; 10] {
    let mut c = [0.0; 10];
    // Derivative j in τ is derivative j in t times h^j.
    let mut scale = 1.0;
    let mut factorial = 1.0;
    for k in 0..5 {
        if k > 0 {
            factorial *= k as f64;
        }
        c[k] = start[k] * scale / factorial;
        scale *= h;
    }
    // What the end asks beyond the Taylor part: r_j = end_j h^j − T^(j)(1).
    let mut r = [0.0; 5];
    let mut scale = 1.0;
    for (j, rj) in r.iter_mut().enumerate() {
        let mut taylor = 0.0;
        for (k, ck) in c.iter().enumerate().take(5).skip(j) {
            taylor += ck * falling(k, j);
        }
        *rj = end[j] * scale - taylor;
        scale *= h;
    }
    for (i, row) in INV.iter().enumerate() {
        c[5 + i] = row.iter().zip(&r).map(|(m, r)| m * r).sum();
    }
    c
}

/// `k! / (k − j)!` (0 when j > k).
fn falling(k: usize, j: usize) -> f64 {
    if j > k {
        return 0.0;
    }
    ((k - j + 1)..=k).fold(1.0, |p, i| p * i as f64)
}

/// The polynomial with coefficients `c` and its derivatives 1..4 at `x`.
pub(crate) fn evaluate(c: &[f64; 10], x: f64) -> [f64; 5] {
    let mut d = [0.0; 5];
    for (j, dj) in d.iter_mut().enumerate() {
        // Horner on the j-th derivative's coefficients c_k k!/(k−j)!.
        let mut acc = 0.0;
        for k in (j..10).rev() {
            acc = acc * x + c[k] * falling(k, j);
        }
        *dj = acc;
    }
    d
}

#[cfg(test)]
mod tests;
