//! `fj.ReferenceFilter`: streamed set-points, which arrive irregularly and
//! step, turned into the reference the control law needs — continuous to
//! q1d⁽⁴⁾, within per-joint velocity, acceleration and jerk limits
//! ([`fjctrl::reference_filter`]) — sampled into the (5, n) layout
//! `reference=` takes elsewhere in the module.
//!
//! The object holds the filter's plain-data state ([`FilterTiming`] and
//! one [`JointFilterState`] per joint) and runs [`ReferenceFilterSlices`]
//! over it, as the C ABI does.

use crate::errors::InputError;
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt};

use fjctrl::reference_filter::{
    DEFAULT_MAX_DURATION, DEFAULT_MIN_DURATION, FilterTiming, JointFilterState, JointLimits,
    ReferenceFilterSlices,
};

use crate::convert;

/// A streamed set-point filter: set-points in, a reference continuous to
/// its fourth derivative out.
///
/// `ReferenceFilter(start, velocity, acceleration, jerk, min_duration=0.05,
/// max_duration=60.0)`: at rest at `start` (rad, shape (n,)), which it
/// holds until the first set-point; joint i keeps |q̇1d| ≤ `velocity[i]`
/// (rad/s), |q̈1d| ≤ `acceleration[i]` (rad/s²) and |q1d⁽³⁾| ≤ `jerk[i]`
/// (rad/s³) — each limit a number for every joint or n values, finite and
/// > 0. Each set-point is reached by a segment of `min_duration` to
/// `max_duration` s; the shortest is how much the filter smooths at least.
/// Raises ValueError naming the argument and the joint for a NaN, a limit
/// ≤ 0, a wrong shape or bad durations.
#[pyclass(name = "ReferenceFilter", module = "fj")]
pub struct PyReferenceFilter {
    timing: FilterTiming,
    joints: Vec<JointFilterState>,
}

/// A limit: one number for every joint, or `n` values (finite; the filter
/// checks that they are > 0).
fn limit(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    // Only a Python number broadcasts: a one-element array is a sequence.
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(vec![convert::scalar(obj.extract()?, what)?; n]);
    }
    let v = convert::sequence(obj, what, "a number, or one per joint")?;
    if v.len() != n {
        return Err(InputError::new_err(format!(
            "{what} has {} values; start has {n} joints",
            v.len()
        )));
    }
    Ok(v)
}

impl PyReferenceFilter {
    /// Joint `j`'s sample at `t`, row k the k-th derivative, appended to
    /// `out` as a (5, n) block, row-major.
    fn push_sample(&self, t: f64, out: &mut Vec<f64>) {
        let n = self.joints.len();
        let start = out.len();
        out.resize(start + 5 * n, 0.0);
        let block = &mut out[start..];
        for (j, joint) in self.joints.iter().enumerate() {
            for (k, value) in joint.sample(&self.timing, t).into_iter().enumerate() {
                block[k * n + j] = value;
            }
        }
    }
}

#[pymethods]
impl PyReferenceFilter {
    #[new]
    #[pyo3(signature = (
        start, velocity, acceleration, jerk,
        min_duration = DEFAULT_MIN_DURATION, max_duration = DEFAULT_MAX_DURATION
    ))]
    fn new(
        start: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        acceleration: &Bound<'_, PyAny>,
        jerk: &Bound<'_, PyAny>,
        min_duration: f64,
        max_duration: f64,
    ) -> PyResult<Self> {
        let start = convert::sequence(start, "start", "one position per joint, rad")?;
        let n = start.len();
        if n == 0 {
            return Err(InputError::new_err(
                "start: a reference filter needs at least one joint, got none",
            ));
        }
        let (v, a, j) = (
            limit(velocity, n, "velocity")?,
            limit(acceleration, n, "acceleration")?,
            limit(jerk, n, "jerk")?,
        );
        let limits: Vec<JointLimits> = (0..n)
            .map(|i| JointLimits {
                velocity: v[i],
                acceleration: a[i],
                jerk: j[i],
            })
            .collect();
        let mut timing = FilterTiming::default();
        let mut joints = vec![JointFilterState::default(); n];
        ReferenceFilterSlices::new(
            &mut timing,
            &mut joints,
            &start,
            &limits,
            min_duration,
            max_duration,
        )
        .map_err(|e| InputError::new_err(e.to_string()))?;
        Ok(PyReferenceFilter { timing, joints })
    }

    /// A set-point: re-plans from the reference at `t` (s) to `target`
    /// (rad, shape (n,)) at rest, so that the reference stays continuous
    /// to its fourth derivative however the set-points jump. Times must
    /// not decrease. Raises ValueError (and leaves the filter as it was)
    /// for a time before the last set-point's or not finite, a NaN target
    /// or one of another length.
    fn set_point(&mut self, t: f64, target: &Bound<'_, PyAny>) -> PyResult<()> {
        let target = convert::sequence(target, "target", "one position per joint, rad")?;
        ReferenceFilterSlices::attach(&mut self.timing, &mut self.joints)
            .set_point(t, &target)
            .map_err(|e| InputError::new_err(format!("set_point(t={t}): {e}")))
    }

    /// The reference at `t` (s) as a (5, n) array: rows q1d, q̇1d, q̈1d,
    /// q1d⁽³⁾, q1d⁽⁴⁾, one column per joint — the form
    /// `Controller.step(..., reference=)` takes, as `Trajectory.sample`
    /// gives. Before the last set-point's time it gives the state at that
    /// time; before the first set-point and once the plan has arrived, the
    /// target (the start before any) at rest. Raises ValueError for a NaN
    /// or infinite `t`.
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        let t = convert::scalar(t, "t")?;
        let mut flat = Vec::with_capacity(5 * self.joints.len());
        self.push_sample(t, &mut flat);
        convert::array1(py, &flat)?.call_method1("reshape", (5, self.joints.len()))
    }

    /// The reference at each time of `ts` (a 1-D sequence, s) as a
    /// (len(ts), 5, n) array: `sample_many(ts)[i]` is `sample(ts[i])`.
    /// Raises ValueError for a NaN or infinite time.
    fn sample_many<'py>(
        &self,
        py: Python<'py>,
        ts: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let ts = convert::sequence(ts, "ts", "sample times, s")?;
        let n = self.joints.len();
        let mut flat = Vec::with_capacity(ts.len() * 5 * n);
        for &t in &ts {
            self.push_sample(t, &mut flat);
        }
        convert::array1(py, &flat)?.call_method1("reshape", (ts.len(), 5, n))
    }

    /// Number of joints, n.
    #[getter]
    fn joints(&self) -> usize {
        self.joints.len()
    }

    /// Whether the current plan passed the filter's check of the limits
    /// (True before the first set-point). False when no plan to the last
    /// target fits them — a target that jumps while the reference moves
    /// near its limits, a step longer than `max_duration` — and the filter
    /// took the one with the smallest excess (`peak_ratio`).
    #[getter]
    fn within_limits(&self) -> bool {
        self.timing.within_limits()
    }

    /// The largest of |q̇1d|/velocity, |q̈1d|/acceleration and
    /// |q1d⁽³⁾|/jerk over all joints that the check found on the current
    /// plan: at most 1 (to rounding) when `within_limits`, 0 before the
    /// first set-point.
    #[getter]
    fn peak_ratio(&self) -> f64 {
        self.timing.peak_ratio()
    }

    /// When the current plan reaches the last target and the hold at rest
    /// begins, s (-inf before the first set-point).
    #[getter]
    fn arrival(&self) -> f64 {
        self.timing.arrival()
    }

    /// The last set-point's target (the start before any), rad (a copy,
    /// shape (n,)).
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t: Vec<f64> = self.joints.iter().map(JointFilterState::target).collect();
        convert::array1(py, &t)
    }

    fn __repr__(&self) -> String {
        format!(
            "fj.ReferenceFilter(joints={}, arrival={}, within_limits={})",
            self.joints.len(),
            self.timing.arrival(),
            if self.timing.within_limits() {
                "True"
            } else {
                "False"
            }
        )
    }
}
