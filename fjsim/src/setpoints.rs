//! A model's reference from a stream of set-points, through
//! [`fjctrl::reference_filter`]: what a controller that receives set-points
//! from a teleoperation device or a higher loop would track.
//!
//! The filter's output at a time depends only on the set-points that
//! arrived by then, so the stream is run through the filter once, in
//! order, and the filter's state after each set-point is kept. Sampling at
//! `t` reads the state kept after the last set-point at or before `t`: the
//! same numbers a controller stepping the filter live would read, at any
//! `t`, in any order (the adaptive integrator and the checks go back and
//! forth in time).

use fjctrl::reference_filter::{
    FilterError, FilterTiming, JointFilterState, JointLimits, ReferenceFilterSlices,
};

/// Set-points of `n` joints run through the reference filter, with the
/// filter's state after each (see the module docs).
#[derive(Clone, Debug)]
pub struct SetPointReference {
    n: usize,
    start: Vec<f64>,
    /// Arrival time of set-point k.
    times: Vec<f64>,
    /// The filter's timing after set-point k.
    timings: Vec<FilterTiming>,
    /// The filter's joints after set-point k: joint j at `k·n + j`.
    joints: Vec<JointFilterState>,
    /// The state before the first set-point: at rest at `start`.
    initial: (FilterTiming, Vec<JointFilterState>),
}

impl SetPointReference {
    /// The filter started at rest at `start` (one entry per joint) under
    /// `limits`, with segments from `min_duration` to `max_duration` s,
    /// fed `targets[k·n..(k+1)·n]` at `times[k]`.
    ///
    /// # Errors
    /// The filter refuses its start, its limits or a set-point (a time
    /// before the previous one, a value that is not finite, a wrong
    /// length); the error names the set-point.
    pub fn new(
        start: &[f64],
        limits: &[JointLimits],
        min_duration: f64,
        max_duration: f64,
        times: &[f64],
        targets: &[f64],
    ) -> Result<Self, (Option<usize>, FilterError)> {
        let n = start.len();
        let mut timing = FilterTiming::default();
        let mut state = vec![JointFilterState::default(); n];
        let mut filter = ReferenceFilterSlices::new(
            &mut timing,
            &mut state,
            start,
            limits,
            min_duration,
            max_duration,
        )
        .map_err(|e| (None, e))?;
        let initial = (
            *filter.timing(),
            (0..n).filter_map(|j| filter.joint(j).copied()).collect(),
        );
        if targets.len() != times.len() * n {
            return Err((
                None,
                FilterError::Length {
                    field: "targets",
                    found: targets.len(),
                    expected: times.len() * n,
                },
            ));
        }
        let mut timings = Vec::with_capacity(times.len());
        let mut joints = Vec::with_capacity(targets.len());
        for (k, &t) in times.iter().enumerate() {
            filter
                .set_point(t, &targets[k * n..(k + 1) * n])
                .map_err(|e| (Some(k), e))?;
            timings.push(*filter.timing());
            joints.extend((0..n).filter_map(|j| filter.joint(j).copied()));
        }
        Ok(SetPointReference {
            n,
            start: start.to_vec(),
            times: times.to_vec(),
            timings,
            joints,
            initial,
        })
    }

    /// Joints.
    pub fn joints(&self) -> usize {
        self.n
    }

    /// Where the filter starts, at rest.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// Set-point arrival times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// When the motion after the last set-point ends (the filter then
    /// holds the last target at rest); the start of time with no set-point.
    pub fn end(&self) -> f64 {
        self.timings
            .last()
            .map_or(0.0, |timing| timing.arrival().max(timing.segment_end()))
    }

    /// Whether every re-plan kept the limits (see
    /// [`FilterTiming::within_limits`]).
    pub fn within_limits(&self) -> bool {
        self.timings.iter().all(FilterTiming::within_limits)
    }

    /// The largest [`FilterTiming::peak_ratio`] of any re-plan.
    pub fn peak_ratio(&self) -> f64 {
        self.timings
            .iter()
            .map(FilterTiming::peak_ratio)
            .fold(0.0, f64::max)
    }

    /// Joint `j`'s reference and its four derivatives at `t` (zeros past
    /// the last joint).
    pub fn sample_joint(&self, t: f64, j: usize) -> [f64; 5] {
        if j >= self.n {
            return [0.0; 5];
        }
        // Set-points that arrived by t: the state after the last of them.
        let k = self.times.partition_point(|&tk| tk <= t);
        match k.checked_sub(1) {
            Some(k) => self.joints[k * self.n + j].sample(&self.timings[k], t),
            None => self.initial.1[j].sample(&self.initial.0, t),
        }
    }

    /// Joint `j` alone, as a one-joint reference (`None` past the last
    /// joint): the same numbers for that joint, since a joint's state and
    /// the shared timing are all its samples read.
    pub fn joint(&self, j: usize) -> Option<SetPointReference> {
        if j >= self.n {
            return None;
        }
        let column = |v: &[JointFilterState]| {
            v.iter()
                .skip(j)
                .step_by(self.n)
                .copied()
                .collect::<Vec<_>>()
        };
        Some(SetPointReference {
            n: 1,
            start: vec![self.start[j]],
            times: self.times.clone(),
            timings: self.timings.clone(),
            joints: column(&self.joints),
            initial: (self.initial.0, vec![self.initial.1[j]]),
        })
    }
}

impl crate::SimModel {
    /// This model tracking `r` instead of its scenario's reference (and
    /// instead of any waypoints): it starts at rest on `r`'s start (the
    /// spring carrying gravity, x1 = q1 + K⁻¹g) and runs until
    /// [`crate::waypoints::HOLD_AFTER`] after the last motion ends.
    ///
    /// # Errors
    /// `r` has another number of joints than the model.
    pub fn with_set_points(mut self, r: SetPointReference) -> Result<crate::SimModel, String> {
        let n = self.plant.n();
        if r.joints() != n {
            return Err(format!(
                "the set-points have {} joints, the model {} has {n}",
                r.joints(),
                self.name
            ));
        }
        let q1 = r.start().to_vec();
        let mut g = vec![0.0; n];
        self.plant.gravity(&q1, &mut g);
        let k = self.plant.stiffness();
        let x1 = (0..n).map(|i| q1[i] + g[i] / k[i]).collect();
        self.scenario.duration = r.end() + crate::waypoints::HOLD_AFTER;
        self.scenario.q1 = q1;
        self.scenario.x1 = x1;
        self.scenario.dq1 = vec![0.0; n];
        self.scenario.x2 = vec![0.0; n];
        self.waypoints = None;
        self.set_points = Some(std::sync::Arc::new(r));
        Ok(self)
    }
}
