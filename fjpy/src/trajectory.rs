//! `fj.Trajectory`: a planner's waypoints as the reference the control law
//! needs, continuous to q1d⁽⁴⁾ ([`fjctrl::waypoints`]: one degree-9
//! polynomial per segment), sampled into the (5, n) layout `reference=`
//! takes elsewhere in the module, and handed to `fj.simulate` as its
//! reference (`trajectory=`).
//!
//! The waypoints are copied and checked once, into fjsim's owned
//! [`WaypointReference`] (the form `fj simulate --trajectory` runs), shared
//! by reference with every simulation given the trajectory.

use std::sync::Arc;

use crate::errors::InputError;
use pyo3::prelude::*;

use fjctrl::waypoints::WaypointSlices;
use fjsim::waypoints::WaypointReference;

use crate::convert;

/// The shape of a waypoint table, for messages.
const TABLE: &str = "(one row per waypoint time, one column per joint)";

/// A reference through waypoints, continuous to its fourth derivative.
///
/// `Trajectory(times, positions, velocities=None, accelerations=None)`:
/// waypoint k at `times[k]` (s, strictly increasing; shape (K,), K ≥ 2) has
/// the positions `positions[k]` (rad; shape (K, n), one column per joint)
/// and, when given, the velocities `velocities[k]` and accelerations
/// `accelerations[k]` (shape (K, n) each). Where not given, the velocity
/// and acceleration are zero at the first and last waypoint (the arm starts
/// and ends at rest) and, between, those of the parabola through the
/// waypoint and its two neighbours; jerk and snap are zero at every
/// waypoint. Between two waypoints the reference is the degree-9
/// polynomial matching those five values at both. Before the first
/// waypoint it holds the first position, after the last the last, at rest.
/// The arrays are copied. Raises ValueError naming the array and the
/// waypoint for a NaN or infinite value, times that do not increase, fewer
/// than two waypoints or a wrong shape.
#[pyclass(name = "Trajectory", module = "fj", frozen)]
pub struct PyTrajectory {
    waypoints: Arc<WaypointReference>,
}

impl PyTrajectory {
    /// The waypoints, for `fj.simulate`.
    pub fn waypoints(&self) -> &WaypointReference {
        &self.waypoints
    }

    /// The trajectory over the waypoints (checked when they were given, so
    /// refused here only by a bug).
    fn slices(&self) -> PyResult<WaypointSlices<'_>> {
        self.waypoints.slices().ok_or_else(|| {
            InputError::new_err("internal error: checked waypoints refused (please report it)")
        })
    }
}

/// Appends the sample at `t` to `out` as a (5, n) block, row-major: row k
/// the k-th derivative, one column per joint.
fn push_sample(w: &WaypointSlices<'_>, t: f64, out: &mut Vec<f64>) {
    let n = w.joints();
    let start = out.len();
    out.resize(start + 5 * n, 0.0);
    let block = &mut out[start..];
    for j in 0..n {
        for (k, value) in w.sample_joint(t, j).into_iter().enumerate() {
            block[k * n + j] = value;
        }
    }
}

#[pymethods]
impl PyTrajectory {
    #[new]
    #[pyo3(signature = (times, positions, velocities = None, accelerations = None))]
    fn new(
        times: &Bound<'_, PyAny>,
        positions: &Bound<'_, PyAny>,
        velocities: Option<&Bound<'_, PyAny>>,
        accelerations: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let times = convert::sequence(times, "times", "one per waypoint, s")?;
        let count = times.len();
        if count < 2 {
            return Err(InputError::new_err(format!(
                "times: a trajectory needs at least 2 waypoints, found {count}"
            )));
        }
        let (positions, n) = convert::table(positions, count, None, "positions", TABLE)?;
        let given = |obj: Option<&Bound<'_, PyAny>>, what: &str| {
            obj.filter(|o| !o.is_none())
                .map(|o| convert::table(o, count, Some(n), what, TABLE).map(|(v, _)| v))
                .transpose()
        };
        let velocities = given(velocities, "velocities")?;
        let accelerations = given(accelerations, "accelerations")?;
        let w = WaypointReference::new(n, times, positions, velocities, accelerations)
            .map_err(|e| InputError::new_err(e.to_string()))?;
        Ok(PyTrajectory {
            waypoints: Arc::new(w),
        })
    }

    /// The reference at `t` (s) as a (5, n) array: rows q1d, q̇1d, q̈1d,
    /// q1d⁽³⁾, q1d⁽⁴⁾, one column per joint — the form
    /// `Controller.step(..., reference=)` takes. Raises ValueError for a
    /// NaN or infinite `t`.
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        let t = convert::scalar(t, "t")?;
        let w = self.slices()?;
        let mut flat = Vec::with_capacity(5 * w.joints());
        push_sample(&w, t, &mut flat);
        convert::array1(py, &flat)?.call_method1("reshape", (5, w.joints()))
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
        let w = self.slices()?;
        let n = w.joints();
        let mut flat = Vec::with_capacity(ts.len() * 5 * n);
        for &t in &ts {
            push_sample(&w, t, &mut flat);
        }
        convert::array1(py, &flat)?.call_method1("reshape", (ts.len(), 5, n))
    }

    /// Number of joints, n.
    #[getter]
    fn joints(&self) -> usize {
        self.waypoints.joints()
    }

    /// The first waypoint's time, s.
    #[getter]
    fn start(&self) -> PyResult<f64> {
        Ok(self.slices()?.start())
    }

    /// The last waypoint's time, s.
    #[getter]
    fn end(&self) -> PyResult<f64> {
        Ok(self.slices()?.end())
    }

    /// The waypoint times, s (a copy, shape (K,)).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::array1(py, self.waypoints.times())
    }

    /// The waypoint positions, rad (a copy, shape (K, n)).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let w = &self.waypoints;
        let rows: Vec<Vec<f64>> = (0..w.times().len())
            .map(|k| w.positions(k).to_vec())
            .collect();
        convert::array2(py, &rows, w.joints())
    }

    /// Waypoints, K.
    fn __len__(&self) -> usize {
        self.waypoints.times().len()
    }

    fn __repr__(&self) -> PyResult<String> {
        let w = self.slices()?;
        Ok(format!(
            "fj.Trajectory(joints={}, waypoints={}, start={}, end={})",
            w.joints(),
            w.len(),
            w.start(),
            w.end()
        ))
    }
}
