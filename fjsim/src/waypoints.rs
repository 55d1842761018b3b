//! A model's reference from waypoints instead of its scenario's per-joint
//! shapes: the run-time-n, owned form of [`fjctrl::waypoints`], which every
//! loop, check and tune of the simulator samples through
//! [`crate::SimModel::reference_into`].

use fjctrl::waypoints::{JointLimits, WaypointError, WaypointSlices};

/// Waypoints of `n` joints, owned: waypoint k's value of joint j at
/// `k·n + j`. Checked once by [`WaypointReference::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct WaypointReference {
    n: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    velocities: Option<Vec<f64>>,
    accelerations: Option<Vec<f64>>,
}

impl WaypointReference {
    /// The C⁴ trajectory of `n` joints through the waypoints (see
    /// [`fjctrl::waypoints`]).
    ///
    /// # Errors
    /// The waypoints are refused ([`WaypointError`]).
    pub fn new(
        n: usize,
        times: Vec<f64>,
        positions: Vec<f64>,
        velocities: Option<Vec<f64>>,
        accelerations: Option<Vec<f64>>,
    ) -> Result<Self, WaypointError> {
        WaypointSlices::new(
            n,
            &times,
            &positions,
            velocities.as_deref(),
            accelerations.as_deref(),
        )?;
        Ok(WaypointReference {
            n,
            times,
            positions,
            velocities,
            accelerations,
        })
    }

    /// [`WaypointReference::new`] on waypoint data (a model file's
    /// `[scenario] waypoints`, a trajectory file).
    ///
    /// # Errors
    /// As [`WaypointReference::new`].
    pub fn from_data(
        n: usize,
        data: fjcore::WaypointData<Vec<f64>>,
    ) -> Result<Self, WaypointError> {
        Self::new(
            n,
            data.times,
            data.positions,
            data.velocities,
            data.accelerations,
        )
    }

    /// The scenario reference of a model whose file gives `[scenario]
    /// waypoints` (checked by the generator, so never refused here; data
    /// that were would give no waypoint reference, never a panic).
    pub(crate) fn of_scenario(
        n: usize,
        data: Option<fjcore::WaypointData<Vec<f64>>>,
    ) -> Option<std::sync::Arc<Self>> {
        data.and_then(|d| Self::from_data(n, d).ok())
            .map(std::sync::Arc::new)
    }

    /// The same path with times picked from per-joint motion limits
    /// ([`fjctrl::waypoints::time_scale`]), starting at this one's first
    /// time. Positions only: given knot velocities and accelerations are
    /// dropped, as they belong to the old timing.
    ///
    /// # Errors
    /// `limits` has not one entry per joint, or an entry is not finite and
    /// positive.
    pub fn retimed(&self, limits: &[JointLimits]) -> Result<Self, WaypointError> {
        let mut times = vec![0.0; self.times.len()];
        fjctrl::waypoints::time_scale(self.n, self.times[0], &self.positions, limits, &mut times)?;
        WaypointReference::new(self.n, times, self.positions.clone(), None, None)
    }

    /// The trajectory over this data (checked when it was made, so always
    /// `Some`, and not checked again: sampling costs no pass over it).
    pub fn slices(&self) -> Option<WaypointSlices<'_>> {
        Some(WaypointSlices::new_unchecked(
            self.n,
            &self.times,
            &self.positions,
            self.velocities.as_deref(),
            self.accelerations.as_deref(),
        ))
    }

    /// Joints.
    pub fn joints(&self) -> usize {
        self.n
    }

    /// Waypoint times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Joint `j` alone, as a one-joint trajectory (`None` past the last
    /// joint).
    pub fn joint(&self, j: usize) -> Option<WaypointReference> {
        if j >= self.n {
            return None;
        }
        let column = |v: &[f64]| {
            v.iter()
                .skip(j)
                .step_by(self.n)
                .copied()
                .collect::<Vec<f64>>()
        };
        WaypointReference::new(
            1,
            self.times.clone(),
            column(&self.positions),
            self.velocities.as_deref().map(column),
            self.accelerations.as_deref().map(column),
        )
        .ok()
    }

    /// The same path `c` times slower: waypoint k at `t_0 + c (t_k − t_0)`,
    /// given velocities divided by c and accelerations by c². The knot
    /// rule of [`fjctrl::waypoints`] scales the same way, so the result is
    /// exactly `q(t_0 + (t − t_0) / c)` of this trajectory.
    ///
    /// # Errors
    /// `c` is not a finite number > 0, or the scaled times no longer
    /// increase (a `c` so small that two times round to one).
    pub fn time_scaled(&self, c: f64) -> Result<WaypointReference, WaypointError> {
        if !(c.is_finite() && c > 0.0) {
            return Err(WaypointError::NotFinite {
                field: "times",
                index: 0,
            });
        }
        let t0 = self.times[0];
        let scale =
            |v: &Option<Vec<f64>>, by: f64| v.as_ref().map(|v| v.iter().map(|x| x / by).collect());
        WaypointReference::new(
            self.n,
            self.times.iter().map(|t| t0 + c * (t - t0)).collect(),
            self.positions.clone(),
            scale(&self.velocities, c),
            scale(&self.accelerations, c * c),
        )
    }

    /// Positions of waypoint `k`.
    pub fn positions(&self, k: usize) -> &[f64] {
        self.positions
            .get(k * self.n..(k + 1) * self.n)
            .unwrap_or(&[])
    }

    /// Velocities of waypoint `k`, when given.
    pub fn velocities(&self, k: usize) -> Option<&[f64]> {
        self.velocities.as_ref()?.get(k * self.n..(k + 1) * self.n)
    }

    /// Accelerations of waypoint `k`, when given.
    pub fn accelerations(&self, k: usize) -> Option<&[f64]> {
        self.accelerations
            .as_ref()?
            .get(k * self.n..(k + 1) * self.n)
    }
}

/// Seconds a waypoint run goes on after the last waypoint, holding it.
pub const HOLD_AFTER: f64 = 1.0;

impl crate::SimModel {
    /// This model tracking `w` instead of its scenario's reference: the run
    /// starts at rest on the first waypoint, the springs preloaded against
    /// gravity there (`x1 = q1 + K⁻¹ g(q1)`), and lasts until
    /// [`HOLD_AFTER`] seconds after the last waypoint.
    ///
    /// # Errors
    /// `w` has another number of joints than the model.
    pub fn with_waypoints(mut self, w: WaypointReference) -> Result<crate::SimModel, String> {
        let n = self.plant.n();
        if w.joints() != n {
            return Err(format!(
                "the trajectory has {} joints, the model {} has {n}",
                w.joints(),
                self.name
            ));
        }
        let q1 = w.positions(0).to_vec();
        let mut g = vec![0.0; n];
        self.plant.gravity(&q1, &mut g);
        let k = self.plant.stiffness();
        let x1 = (0..n).map(|i| q1[i] + g[i] / k[i]).collect();
        let end = w.times().last().copied().unwrap_or(0.0);
        self.scenario.duration = end + HOLD_AFTER;
        self.scenario.q1 = q1;
        self.scenario.x1 = x1;
        self.scenario.dq1 = vec![0.0; n];
        self.scenario.x2 = vec![0.0; n];
        self.waypoints = Some(std::sync::Arc::new(w));
        self.set_points = None;
        Ok(self)
    }
}
