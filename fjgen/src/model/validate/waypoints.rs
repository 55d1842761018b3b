//! `[scenario] waypoints`: a planner's trajectory as the scenario's
//! reference, read from a file beside the model file or written inline,
//! checked by [`fjcore::check_waypoints`] (the check the controller's
//! waypoint reference and the simulator share).

use toml::Spanned;

use super::super::ScenarioWaypoints;
use super::super::diag::FileSpan;
use super::super::file::{RawVector, RawWaypoint, RawWaypoints};
use super::{HelpMut, Params, Validator};
use crate::trajectory_file;

impl Validator<'_> {
    /// The scenario's waypoints, for an arm of `n` joints (checked only
    /// as far as they can be when `n` is unknown).
    pub(super) fn waypoints(
        &mut self,
        raw: &Spanned<RawWaypoints>,
        n: Option<usize>,
        params: &Params,
    ) -> Option<ScenarioWaypoints> {
        match raw.get_ref() {
            RawWaypoints::File(written) => {
                let n = n?;
                let path = super::super::urdf::resolve(self.file, written);
                match trajectory_file::read(&path, n) {
                    Ok(data) => Some(ScenarioWaypoints {
                        data,
                        file: Some(written.clone()),
                    }),
                    Err(e) => {
                        self.err(
                            raw.span(),
                            format!("cannot use the waypoints of `{written}`"),
                            e.to_string(),
                        )
                        .with_help_mut(
                            "a CSV of `t,q_0,…` rows or a ROS JointTrajectory (`.json`), \
                             relative to the model file's folder"
                                .to_owned(),
                        );
                        None
                    }
                }
            }
            RawWaypoints::Inline(points) => self.inline_waypoints(raw.span(), points, n, params),
        }
    }

    fn inline_waypoints(
        &mut self,
        span: FileSpan,
        points: &[Spanned<RawWaypoint>],
        n: Option<usize>,
        params: &Params,
    ) -> Option<ScenarioWaypoints> {
        let mut ok = true;
        let (mut times, mut q, mut dq, mut ddq) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // Whether the first waypoint gives `dq` and `ddq`: all must agree.
        let first = points
            .first()
            .map(|p| (p.get_ref().dq.is_some(), p.get_ref().ddq.is_some()));
        for (k, p) in points.iter().enumerate() {
            let w = p.get_ref();
            let what = format!("waypoint {k}'s time");
            match self.const_value(&w.t, &format!("`{what}`"), "scenario.waypoints.t", params) {
                Some((t, _)) => times.push(t),
                None => ok = false,
            }
            ok &= self.waypoint_vector(&w.q, n, k, "q", params, &mut q);
            for (name, raw, given, out) in [
                ("dq", &w.dq, first.is_some_and(|f| f.0), &mut dq),
                ("ddq", &w.ddq, first.is_some_and(|f| f.1), &mut ddq),
            ] {
                match (raw, given) {
                    (Some(raw), true) => ok &= self.waypoint_vector(raw, n, k, name, params, out),
                    (None, false) => {}
                    (Some(raw), false) => {
                        ok = false;
                        self.err(
                            raw.span(),
                            format!("waypoint {k} gives `{name}` but waypoint 0 does not"),
                            "given here only",
                        )
                        .with_help_mut(format!("give `{name}` at every waypoint or at none"));
                    }
                    (None, true) => {
                        ok = false;
                        self.err(
                            p.span(),
                            format!("waypoint {k} has no `{name}` but waypoint 0 has"),
                            format!("`{name}` missing"),
                        )
                        .with_help_mut(format!("give `{name}` at every waypoint or at none"));
                    }
                }
            }
        }
        let n = n?;
        if !ok {
            return None;
        }
        let data = fjcore::WaypointData {
            times,
            positions: q,
            velocities: first.is_some_and(|f| f.0).then_some(dq),
            accelerations: first.is_some_and(|f| f.1).then_some(ddq),
        };
        if let Err(e) = data.validate(n) {
            let at = match e {
                fjcore::WaypointError::NotIncreasing { index }
                | fjcore::WaypointError::NotFinite { index, .. } => points
                    .get(index)
                    .map_or_else(|| span.clone(), |p| p.get_ref().t.span()),
                _ => span.clone(),
            };
            self.err(at, format!("`scenario.waypoints`: {e}"), "refused here");
            return None;
        }
        Some(ScenarioWaypoints { data, file: None })
    }

    /// Waypoint `k`'s vector `name` (constant numbers, n of them)
    /// appended to `out`; false when it is refused.
    fn waypoint_vector(
        &mut self,
        raw: &RawVector,
        n: Option<usize>,
        k: usize,
        name: &str,
        params: &Params,
        out: &mut Vec<f64>,
    ) -> bool {
        let what = format!("scenario.waypoints[{k}].{name}");
        match self.numbers(raw, n, &what, params) {
            Some(v) => {
                out.extend(v);
                true
            }
            None => n.is_none(),
        }
    }
}
